#!/bin/sh
# Rounds of: the PyTorch peer, then the base and the even-block binaries, at 1 and 2 threads.
# Usage: [BINS="base even"] run.sh ROUNDS OUT.jsonl   (binaries: /work/bin/workbench-$BIN)
set -eu
rounds=$1; out=$2; : > "$out"
py=/work/peer/venv/bin/python
for r in $(seq "$rounds"); do
  for t in 1 2; do
    printf '{"round": %s, "load": "%s", "who": "pytorch", "threads": %s, "run": ' "$r" "$(cut -d' ' -f1 /proc/loadavg)" "$t" >> "$out"
    $py scripts/peer/ppo_update.py --threads "$t" --updates 5 2>/dev/null | tr -d '\n' >> "$out"; echo "}" >> "$out"
    for b in ${BINS:-base even}; do
      printf '{"round": %s, "load": "%s", "who": "%s", "threads": %s, "run": ' "$r" "$(cut -d' ' -f1 /proc/loadavg)" "$b" "$t" >> "$out"
      /work/bin/workbench-$b perf --task velocity --update-cost --method vanilla --iterations 5 \
        --set ppo.learner_threads="$t" 2>/dev/null | tr -d '\n' >> "$out"; echo "}" >> "$out"
    done
  done
done
