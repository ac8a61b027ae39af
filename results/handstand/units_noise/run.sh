#!/usr/bin/env bash
# Handstand's Sm gap to the paper (issue #16 deliverable 5): is it the action units, or the
# observation noise the evaluation runs with? The robot table's Vanilla cell config
# (results/robotics/cells/handstand/vanilla/s0, 2.4 M steps) trained at three action scales,
# each policy then evaluated deterministically (20 episodes) as trained, over 6 s, with the
# task's DR off, with all observation noise off, and with each noise term off alone. One JSON
# line per evaluation into evals.jsonl here. Trains what RUNS_DIR lacks; re-evaluates nothing
# already in evals.jsonl.
#   results/handstand/units_noise/run.sh RUNS_DIR WORKBENCH_BINARY
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
runs=${1:?usage: run.sh RUNS_DIR WORKBENCH_BINARY}
wb=${2:?usage: run.sh RUNS_DIR WORKBENCH_BINARY}
cell=$here/../../robotics/cells/handstand/vanilla/s0/config.toml
out=$here/evals.jsonl
noise=(gravity_noise lin_vel_noise ang_vel_noise joint_pos_noise joint_vel_noise)
no_obs_noise=()
for k in "${noise[@]}"; do no_obs_noise+=(--set "task.domain_randomization.$k=0.0"); done

evaluate() {  # run dir, scale, label, eval args...
  local run=$1 scale=$2 label=$3
  shift 3
  grep -q "\"scale\": $scale, \"eval\": \"$label\"" "$out" 2>/dev/null && return 0
  "$wb" eval "$run" --episodes 20 --json "$@" | python3 -c "
import json, sys
d = json.load(sys.stdin)
print(json.dumps({'scale': $scale, 'eval': '$label', 'return': d['return_mean'], 'sm': d['sm_mean'],
                  'sm_sd': d['sm_std'], **d['task_metrics']}))" >> "$out"
}

for scale in 0.25 0.5 1.0; do
  run=$runs/hs-scale$scale
  if [ -f "$run/checkpoint/state.json" ] && [ ! -f "$run/model.safetensors" ]; then
    "$wb" train --resume "$run" > "$run.log" 2>&1
  elif [ ! -d "$run" ]; then
    "$wb" train --config "$cell" --set task.actuation.action_scale=$scale --out "$run" > "$run.log" 2>&1
  fi
  evaluate "$run" $scale as_trained
  evaluate "$run" $scale 6s --set task.episode_s=6.0
  evaluate "$run" $scale dr_off --set task.domain_randomization=false
  evaluate "$run" $scale obs_noise_off "${no_obs_noise[@]}"
  for k in "${noise[@]}"; do
    evaluate "$run" $scale "${k}_off" --set "task.domain_randomization.$k=0.0"
  done
done
