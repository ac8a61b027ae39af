#!/usr/bin/env bash
# Sm against training steps on the hind-leg handstand (issue #16 deliverable 5): the robot
# table's Vanilla cell (results/robotics/cells/handstand/vanilla/s0) trained on to STEPS, with
# every EVERY-th iteration's checkpointed policy evaluated deterministically, EPISODES episodes,
# into snap_eval.jsonl here. The first 2.4 M steps are the cell's bitwise (adaptive-KL learning
# rate: nothing depends on the budget), so the 2.4 M snapshot must give the cell's eval.json.
# SET adds one more --set to the training (e.g. SET=ppo.ent_coef=0.0), OUT names the file.
#   results/handstand/sm_vs_steps/run.sh RUN_DIR WORKBENCH_BINARY
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
run=${1:?usage: run.sh RUN_DIR WORKBENCH_BINARY}
wb=${2:?usage: run.sh RUN_DIR WORKBENCH_BINARY}
steps=${STEPS:-9600000}
every=${EVERY:-100}
episodes=${EPISODES:-20}
out=${OUT:-$here/snap_eval.jsonl}
extra=()
[ -n "${SET:-}" ] && extra=(--set "$SET")
cell=$here/../../robotics/cells/handstand/vanilla/s0/config.toml
if [ -f "$run/checkpoint/state.json" ] && [ ! -f "$run/model.safetensors" ]; then
  "$wb" train --resume "$run" > "$run.log" 2>&1 &
elif [ ! -d "$run" ]; then
  "$wb" train --config "$cell" --set total_timesteps=$steps "${extra[@]}" --out "$run" > "$run.log" 2>&1 &
fi
trainer=${!:-}
mkdir -p "$run.snapshots"
evaluate() {  # iteration, steps, policy file
  grep -q "\"iteration\": $1," "$out" 2>/dev/null && return 0
  local d=$run.snapshots/it$1
  mkdir -p "$d"
  cp "$run/config.toml" "$d/config.toml"
  cp "$3" "$d/model.safetensors"
  "$wb" eval "$d" --episodes "$episodes" --json | python3 -c "
import json, sys
d = json.load(sys.stdin)
print(json.dumps({'iteration': $1, 'steps': $2, 'return': d['return_mean'], 'sm': d['sm_mean'], 'sm_sd': d['sm_std'],
                  'saturation': d['saturation'], **d['task_metrics']}))" >> "$out"
  rm -f "$d/model.safetensors"
}
while true; do
  s=$run/checkpoint/state.json
  if [ -f "$s" ]; then
    read -r it ts < <(python3 -c "import json; d = json.load(open('$s')); print(d['iteration'], d['timesteps'])" 2>/dev/null || echo "")
    if [ -n "${it:-}" ] && [ $((it % every)) -eq 0 ]; then
      cp "$run/checkpoint/policy.safetensors" "$run.snapshots/policy.tmp" && evaluate "$it" "$ts" "$run.snapshots/policy.tmp"
    fi
  fi
  [ -f "$run/model.safetensors" ] && break
  if [ -n "$trainer" ] && ! kill -0 "$trainer" 2>/dev/null && [ ! -f "$run/model.safetensors" ]; then
    echo "the training stopped; see $run.log" >&2; exit 1
  fi
  sleep 5
done
echo "done: $(wc -l < "$out") snapshots in $out"
