#!/usr/bin/env bash
# Keep a copy of each checkpoint's policy of the run RUN in SNAP, named by its iteration, until
# the run writes its final model. As run on 2026-12-17:
#   RUN=/work/runs_hand/bounds-s0 SNAP=/work/runs_hand/bounds-snapshots ./watch.sh
set -u
: "${RUN:?the run directory}" "${SNAP:?where the snapshots go}"
mkdir -p "$SNAP"
while true; do
  s=$RUN/checkpoint/state.json
  if [ -f "$s" ]; then
    set -- $(python3 -c "import json;d=json.load(open('$s'));print(d['iteration'],d['timesteps'])" 2>/dev/null)
    if [ -n "${1:-}" ] && [ ! -f "$SNAP/it$1.safetensors" ]; then
      cp "$RUN/checkpoint/policy.safetensors" "$SNAP/it$1.safetensors.tmp" && mv "$SNAP/it$1.safetensors.tmp" "$SNAP/it$1.safetensors"
      echo "$1 $2 $(date +%T)" >> "$SNAP/index.txt"
    fi
  fi
  [ -f "$RUN/model.safetensors" ] && break
  sleep 15
done
