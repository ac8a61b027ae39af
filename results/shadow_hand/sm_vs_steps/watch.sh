#!/usr/bin/env bash
# As run on 2026-12-17: the run in /work/runs_hand/rotate_z-s0, the binary copied to /tmp/wb-hand.
# Keep a copy of each checkpoint's policy, named by its iteration.
run=/work/runs_hand/rotate_z-s0
mkdir -p /work/runs_hand/snapshots
while true; do
  s=$run/checkpoint/state.json
  if [ -f "$s" ]; then
    it=$(python3 -c "import json;d=json.load(open('$s'));print(d['iteration'],d['timesteps'])" 2>/dev/null)
    set -- $it
    if [ -n "$1" ] && [ ! -f /work/runs_hand/snapshots/it$1.safetensors ]; then
      cp $run/checkpoint/policy.safetensors /work/runs_hand/snapshots/it$1.safetensors.tmp && mv /work/runs_hand/snapshots/it$1.safetensors.tmp /work/runs_hand/snapshots/it$1.safetensors
      echo "$1 $2 $(date +%T)" >> /work/runs_hand/snapshots/index.txt
    fi
  fi
  [ -f $run/model.safetensors ] && break
  sleep 15
done
