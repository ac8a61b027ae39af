#!/usr/bin/env bash
# How much of each robot cell's Sm is its answer to the observation noise it is evaluated with
# (issue #16 deliverable 5: our absolute Sm is 2-12x the paper's on every robot task). Each
# cell whose weights are on this machine (they are not in git) is evaluated deterministically,
# 20 episodes, three ways: as in the table (the training dynamics, DR on: eval.json), with all
# observation noise off, and with the task's DR off. One JSON line per evaluation into
# evals.jsonl here; cells already there are skipped.
#   results/robotics/eval_noise/run.sh WORKBENCH_BINARY CELL_DIR...
#   e.g. run.sh target/release/workbench results/robotics/cells/imitation/*/s0
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
wb=${1:?usage: run.sh WORKBENCH_BINARY CELL_DIR...}
shift
out=$here/evals.jsonl
no_obs_noise=()
for k in gravity_noise lin_vel_noise ang_vel_noise joint_pos_noise joint_vel_noise; do
  no_obs_noise+=(--set "task.domain_randomization.$k=0.0")
done
for cell in "$@"; do
  [ -f "$cell/model.safetensors" ] || { echo "skip $cell: no weights on this machine" >&2; continue; }
  name=$(python3 -c "import sys, pathlib; p = pathlib.Path(sys.argv[1]).resolve(); print('/'.join(p.parts[-3:]))" "$cell")
  for label in as_trained obs_noise_off dr_off; do
    grep -q "\"cell\": \"$name\", \"eval\": \"$label\"" "$out" 2>/dev/null && continue
    case $label in
      as_trained) args=() ;;
      obs_noise_off) args=("${no_obs_noise[@]}") ;;
      dr_off) args=(--set task.domain_randomization=false) ;;
    esac
    "$wb" eval "$cell" --episodes 20 --json "${args[@]}" | python3 -c "
import json, sys
d = json.load(sys.stdin)
print(json.dumps({'cell': '$name', 'eval': '$label', 'return': d['return_mean'], 'sm': d['sm_mean'],
                  'sm_sd': d['sm_std'], **d['task_metrics']}))" >> "$out"
  done
done
