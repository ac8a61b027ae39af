#!/usr/bin/env bash
# As run on 2026-12-17: the run in /work/runs_hand/rotate_z-s0, the binary copied to /tmp/wb-hand.
# Deterministic evaluation of each snapshot: a run directory made of the run's config and the
# snapshot's policy, evaluated by `workbench eval` (20 episodes, the run's evaluation seeds).
set -euo pipefail
cd /work/runs_hand
out=snap_eval.jsonl
for f in $(ls snapshots/it*.safetensors | sort -V); do
  it=$(basename $f .safetensors); it=${it#it}
  grep -q "\"iteration\": $it," $out 2>/dev/null && continue
  d=snaprun/it$it; mkdir -p $d
  cp rotate_z-s0/config.toml $d/config.toml; cp $f $d/model.safetensors
  steps=$(awk -v it=$it '$1==it {print $2}' snapshots/index.txt)
  WORKBENCH_THREADS=${THREADS:-1} /tmp/wb-hand eval $d --episodes ${EPISODES:-20} --json \
    | python3 -c "import json,sys; d=json.load(sys.stdin); print(json.dumps({'iteration': $it, 'steps': $steps, 'return': d['return_mean'], 'sm': d['sm_mean'], 'sm_sd': d['sm_std'], **d['task_metrics']}))" >> $out
done
