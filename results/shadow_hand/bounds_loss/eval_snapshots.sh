#!/usr/bin/env bash
# Deterministic evaluation of each snapshot of watch.sh: a run directory made of the run's
# config and the snapshot's policy, evaluated by `workbench eval` (20 episodes, the run's
# evaluation seeds), one JSON line per checkpoint. As run on 2026-12-17:
#   RUN=/work/runs_hand/bounds-s0 SNAP=/work/runs_hand/bounds-snapshots WB=/tmp/wb-bounds \
#     OUT=results/shadow_hand/bounds_loss/snap_eval.jsonl ./eval_snapshots.sh
set -euo pipefail
: "${RUN:?}" "${SNAP:?}" "${WB:?the workbench binary}" "${OUT:?the jsonl to append to}"
for f in $(ls "$SNAP"/it*.safetensors | sort -V); do
  it=$(basename "$f" .safetensors); it=${it#it}
  grep -q "\"iteration\": $it," "$OUT" 2>/dev/null && continue
  d=$SNAP/run/it$it; mkdir -p "$d"
  cp "$RUN/config.toml" "$d/config.toml"; cp "$f" "$d/model.safetensors"
  steps=$(awk -v it="$it" '$1==it {print $2}' "$SNAP/index.txt")
  WORKBENCH_THREADS=${THREADS:-1} "$WB" eval "$d" --episodes "${EPISODES:-20}" --json \
    | python3 -c "import json,sys; d=json.load(sys.stdin); print(json.dumps({'iteration': $it, 'steps': $steps, 'return': d['return_mean'], 'sm': d['sm_mean'], 'sm_sd': d['sm_std'], **d['task_metrics']}))" >> "$OUT"
done
