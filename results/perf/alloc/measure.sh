#!/bin/sh
# The figures of results/perf/NOTES.md §9: the old binary (2c79afc) against the new, side by side.
# Binaries: /work/bin/workbench-old and /work/bin/workbench-new. Output: this folder.
set -eu
d=$(dirname "$0"); old=/work/bin/workbench-old; new=/work/bin/workbench-new
# velocity: `workbench perf`'s training and rollout rates, old then new, five rounds.
: > "$d/perf-velocity.jsonl"
for r in 1 2 3 4 5; do for b in old new; do
  printf '{"round": %s, "binary": "%s", "load": %s, "perf": ' "$r" "$b" "$(cut -d' ' -f1 /proc/loadavg)" >> "$d/perf-velocity.jsonl"
  /work/bin/workbench-$b perf --task velocity --iterations 4 2>/dev/null | tr -d '\n ' >> "$d/perf-velocity.jsonl"; echo "}" >> "$d/perf-velocity.jsonl"
done; done
# shadow_hand: the same, three rounds.
: > "$d/perf-shadow.jsonl"
for r in 1 2 3; do for b in old new; do
  printf '{"round": %s, "binary": "%s", "load": %s, "perf": ' "$r" "$b" "$(cut -d' ' -f1 /proc/loadavg)" >> "$d/perf-shadow.jsonl"
  /work/bin/workbench-$b perf --task shadow_hand --iterations 3 2>/dev/null | tr -d '\n ' >> "$d/perf-shadow.jsonl"; echo "}" >> "$d/perf-shadow.jsonl"
done; done
# Pendulum, 20480 steps, Vanilla: whole-process wall time.
farm-bench -n 9 --timeout 300 --vs "sh -c 'rm -rf /tmp/fp-old; exec $old train --task pendulum --method vanilla --steps 20480 --out /tmp/fp-old'" \
  -- sh -c "rm -rf /tmp/fp-new; exec $new train --task pendulum --method vanilla --steps 20480 --out /tmp/fp-new" > "$d/fb-pendulum.txt" 2>&1
# velocity, whole process (61440 steps and one evaluation episode).
farm-bench -n 5 --timeout 600 --vs "sh -c 'rm -rf /tmp/fb-old; exec $old train --task velocity --method vanilla --steps 61440 --episodes 1 --out /tmp/fb-old'" \
  -- sh -c "rm -rf /tmp/fb-new; exec $new train --task velocity --method vanilla --steps 61440 --episodes 1 --out /tmp/fb-new" > "$d/fb-velocity.txt" 2>&1
# the update of every method against the measured peak, 2 learner threads (the old binary has
# one learner thread and no peak: its figures are in ../final/uc-old.json).
$new perf --task velocity --update-cost --iterations 3 --set ppo.learner_threads=2 > "$d/uc-new.json" 2>/dev/null
# against PyTorch, at 1 and 2 threads (base = the commit before this change).
BINS="new" "$d/../blocks/run.sh" 3 "$d/peer.jsonl"
