#!/usr/bin/env bash
# Nothing wrong read (#15): damage every file of a finished run, of a killed (checkpointed) run
# and of a finished sweep cell, five ways each (truncated, emptied, garbage, deleted, one byte
# flipped), run the commands that read them, and print one row per case:
#   - "error, names it": a non-zero exit whose message names the damaged file;
#   - "error": a non-zero exit that does not name it;
#   - "same result": success, and the output is byte-identical to the undamaged fixture's;
#   - "WRONG": success with other output (a number read from damaged data);
#   - "PANIC": a Rust panic.
#
#   scripts/damage-check.sh [BINARY] > table.md     # BINARY defaults to target/release/workbench
#
# It works in a temporary folder and changes nothing else. About 10 min on 2 cores.
set -uo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
wb=$(realpath "${1:-target/release/workbench}")
[[ -x $wb ]] || { echo "no workbench binary at $wb (build it: cargo build --release)" >&2; exit 1; }
work=$(mktemp -d "${TMPDIR:-/tmp}/damage-check.XXXXXX")
trap 'rm -rf "$work"' EXIT
robot=(--set ppo.n_envs=16 --set ppo.n_steps=24 --set task.episode_s=1.0 --set deploy.duration_s=0.5)

# Fixtures: a finished velocity run, a velocity run killed after its second checkpoint, a
# finished one-cell Pendulum sweep.
"$wb" train --task velocity --steps 768 --seed 1 --out "$work/run" --episodes 1 "${robot[@]}" >/dev/null 2>&1 \
  || { echo "fixture: train failed" >&2; exit 1; }
"$wb" train --task velocity --steps 6144 --seed 1 --out "$work/killed" --episodes 1 "${robot[@]}" \
  --set checkpoint_every=1 >/dev/null 2>&1 &
pid=$!
until [[ -f $work/killed/checkpoint/state.json ]] && (( $(wc -l < "$work/killed/metrics.csv" 2>/dev/null || echo 0) > 3 )); do
  kill -0 $pid 2>/dev/null || { echo "fixture: the run to kill ended first" >&2; exit 1; }
  sleep 0.05
done
kill -9 $pid; wait $pid 2>/dev/null
cat > "$work/sweep.toml" <<'EOF'
methods = ["vanilla"]
tasks = ["pendulum"]
seeds = [0]
eval_episodes = 2
[budgets]
pendulum = 2048
EOF
"$wb" bench --sweep "$work/sweep.toml" --out "$work/sweep" --jobs 1 >/dev/null 2>&1 || { echo "fixture: bench failed" >&2; exit 1; }
rm -rf "$work/sweep/logs"
cell=cells/pendulum/vanilla/s0

# The commands per fixture, each with the files it writes (beside its stdout); what it wrote
# is compared with what it wrote on the undamaged fixture. DIR is the damaged copy.
run_cmds=("eval DIR --episodes 2 --json" "deploy DIR --episodes 1 --json" "export DIR --out DIR.onnx --check 8 --json")
run_writes=("" "deploy.json" "../case.onnx")
killed_cmds=("train --resume DIR")
killed_writes=("model.safetensors eval.json")
sweep_cmds=("bench --sweep SWEEP --out DIR --jobs 1" "report DIR --out DIR/report-out")
# A cell's manifest, less the metrics' entry (its fps column is wall clock), stands for its
# files: the weights may be left out of a finished cell, as a results folder in git does.
sweep_writes=("$cell/eval.json $cell/manifest.json~metrics results.csv" "report-out/results.csv")

outcome_of() { # outcome_of DIR CMD WRITES -> prints "rc|digest|stderr"
  local dir=$1 cmd=${2//DIR/$1} writes=$3; cmd=${cmd//SWEEP/$work/sweep.toml}
  local out err rc
  out=$(cd "$work" && eval "\"$wb\" $cmd" 2>"$work/stderr"); rc=$?
  err=$(tr '\n' ' ' < "$work/stderr" | cut -c1-300)
  # Paths and wall-clock figures vary between the two; the numbers must not.
  local digest f
  digest=$( { printf '%s' "$out" | sed -E 's/"(fps|wall_s|seconds|steps_per_s)": [0-9.e+-]+/\1/g' | sed "s#$dir#DIR#g"
              for f in $writes; do
                if [[ $f == *~metrics ]]; then [[ -f $dir/${f%~metrics} ]] && grep -v '"metrics.csv"' "$dir/${f%~metrics}"
                elif [[ -f $dir/$f ]]; then sha256sum < "$dir/$f"; fi
              done; } | sha256sum | cut -c1-16)
  printf '%s|%s|%s' "$rc" "$digest" "$err"
}

damage() { # damage FILE MODE
  local f=$1 size; size=$(stat -c %s "$f")
  case $2 in
    truncated) truncate -s $((size / 2)) "$f" ;;
    emptied) : > "$f" ;;
    garbage) head -c "$size" /dev/urandom > "$f" ;;
    deleted) rm -f "$f" ;;
    flipped) local at=$((size / 2))
      printf "$(printf '\\%03o' $(( $(od -An -tu1 -j$at -N1 "$f") ^ 1 )))" | dd of="$f" bs=1 seek=$at conv=notrunc status=none ;;
  esac
}

echo "| fixture | file | damage | command | outcome | message |"
echo "|---|---|---|---|---|---|"
check() { # check FIXTURE_DIR NAME CMDS_ARRAY WRITES_ARRAY
  local fixture=$1 name=$2
  local -n cmds=$3 writes=$4
  local base=() i
  for i in "${!cmds[@]}"; do
    # The undamaged baseline at the same path as the cases (outputs such as the ONNX file
    # record their run's path).
    rm -rf "$work/case" "$work/case.onnx"; cp -r "$fixture" "$work/case"
    base[i]=$(outcome_of "$work/case" "${cmds[i]}" "${writes[i]}" | cut -d'|' -f1,2)
  done
  while IFS= read -r rel; do
    [[ $rel == *.onnx || $rel == */report-out/* || $rel == logs/* ]] && continue
    for mode in truncated emptied garbage deleted flipped; do
      [[ $mode == flipped && ! -s $fixture/$rel ]] && continue
      for i in "${!cmds[@]}"; do
        rm -rf "$work/case" "$work/case.onnx"; cp -r "$fixture" "$work/case"
        damage "$work/case/$rel" "$mode"
        local got rc digest err verdict
        got=$(outcome_of "$work/case" "${cmds[i]}" "${writes[i]}")
        rc=${got%%|*}; digest=$(cut -d'|' -f2 <<< "$got"); err=$(cut -d'|' -f3- <<< "$got")
        if grep -q "panicked" <<< "$err"; then verdict="PANIC"
        elif [[ $rc != 0 ]]; then
          if grep -qF "$(basename "$rel")" <<< "$err"; then verdict="error, names it"; else verdict="error"; fi
        elif [[ "$rc|$digest" == "${base[i]}" ]]; then verdict="same result"
        else verdict="WRONG"; fi
        local cmd=${cmds[i]%% *}
        echo "| $name | \`$rel\` | $mode | $cmd | $verdict | ${err//|/\\|} |"
      done
    done
  done < <(cd "$fixture" && find . -type f | sed 's#^\./##' | sort)
}
check "$work/run" run run_cmds run_writes
check "$work/killed" killed killed_cmds killed_writes
check "$work/sweep" sweep sweep_cmds sweep_writes
