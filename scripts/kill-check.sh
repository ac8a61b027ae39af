#!/usr/bin/env bash
# SIGKILL at the writing of each file kind of a sweep cell, then a resume (issue #15): the
# results must be byte-identical to a sweep that was never killed.
#
#   scripts/kill-check.sh [WORKBENCH_BINARY] [INSTANTS]   (defaults: target/release/workbench, 20)
#
# For each file kind, a first traced run lists the system calls that touch its files (open,
# write, fsync, rename, unlink, mkdir, close); INSTANTS of them, spread evenly, are each the
# moment of a kill: strace's fault injection delivers SIGKILL as that call is entered, to the
# cell process or to `bench` itself. Then `bench` runs again, untraced, and the sweep's
# results.csv and the cell's config, weights, evaluation and metrics (less the wall-clock fps
# column) are compared with the reference. Prints a table (Markdown); exits 1 if a case
# differs or was not killed, 3 (with `SKIP: ...`) without strace.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
wb=$(realpath "${1:-$root/target/release/workbench}")
instants=${2:-20}
command -v strace >/dev/null || { echo "SKIP: strace is not installed"; exit 3; }

work=$(mktemp -d /tmp/kill-check.XXXXXX)
trap 'rm -rf "$work"' EXIT
cat >"$work/sweep.toml" <<'EOF'
methods = ["vanilla"]
tasks = ["pendulum"]
seeds = [0]
eval_episodes = 2
set = ["ppo.n_steps=256", "checkpoint_every=1"]
[budgets]
pendulum = 2048
EOF
bench() { "$wb" bench --sweep "$work/sweep.toml" --out "$1" --jobs 1 >/dev/null 2>&1; }
bench "$work/reference"

# What must come out the same: the table, and the cell's files (fps is wall clock).
fingerprint() { # fingerprint SWEEP_DIR
  local cell=$1/cells/pendulum/vanilla/s0
  sha256sum <"$1/results.csv"
  for f in config.toml model.safetensors eval.json; do sha256sum <"$cell/$f"; done
  cut -d, -f1-15,17- "$cell/metrics.csv" | sha256sum
}
want=$(fingerprint "$work/reference")

syscalls=openat,write,fsync,fdatasync,rename,renameat,renameat2,unlink,unlinkat,mkdir,mkdirat,close
# paths KIND SWEEP_DIR: the files of a kind, as -P arguments (the temporary names too).
paths() {
  local s=$2 c=$2/cells/pendulum/vanilla/s0.partial
  case $1 in
    config) echo "$c/config.toml $c/config.toml.partial" ;;
    metrics) echo "$c/metrics.csv $c/metrics.csv.partial" ;;
    checkpoint) echo "$c/checkpoint.new $c/checkpoint.new/policy.safetensors $c/checkpoint.new/state.json $c/checkpoint.new/manifest.json $c/checkpoint.new/manifest.json.partial $c/checkpoint $c/checkpoint.old" ;;
    model) echo "$c/model.safetensors $c/model.safetensors.partial" ;;
    eval) echo "$c/eval.json $c/eval.json.partial" ;;
    manifest) echo "$c/manifest.json $c/manifest.json.partial" ;;
    cell) echo "$c $s/cells/pendulum/vanilla/s0 $s/cells/pendulum/vanilla/s0.lock" ;;
    report) echo "$s/results.csv $s/results.csv.partial $s/results.json $s/results.json.partial $s/report.md $s/report.md.partial" ;;
  esac
}
# (Not --seccomp-bpf: strace 6.1 then misses the injections.)
traced() { # traced SWEEP_DIR KIND LOG [strace options...]: bench under strace on the kind's files
  local dir=$1 kind=$2 log=$3; shift 3
  local -a p=()
  for f in $(paths "$kind" "$dir"); do p+=(-P "$f"); done
  (strace -f -qq -o "$log" "${p[@]}" "$@" \
    "$wb" bench --sweep "$work/sweep.toml" --out "$dir" --jobs 1 >/dev/null 2>&1 || true) 2>/dev/null
}

echo "| file kind | calls that touch it | kills | resumed to the same bytes | differ | not killed |"
echo "|---|---|---|---|---|---|"
bad=0
for kind in config metrics checkpoint model eval manifest cell report; do
  traced "$work/trace-run" "$kind" "$work/trace.log" -e trace="$syscalls"
  rm -rf "$work/trace-run"
  # One call per line: "pid name(...". The k-th call of a name is its strace `when=k`.
  mapfile -t calls < <(sed -nE 's/^[0-9]+ +([a-z0-9_]+)\(.*/\1/p' "$work/trace.log")
  n=${#calls[@]}
  same=0 differ=0 missed=0 kills=0
  for ((j = 0; j < instants && j < n; j++)); do
    i=$((j * n / (instants < n ? instants : n)))
    name=${calls[$i]}
    k=0
    for ((m = 0; m <= i; m++)); do [[ ${calls[$m]} == "$name" ]] && k=$((k + 1)); done
    dir="$work/run-$kind-$j"
    traced "$dir" "$kind" "$work/kill.log" -e trace="$name" -e inject="$name:signal=KILL:when=$k"
    kills=$((kills + 1))
    if ! grep -q "killed by SIGKILL" "$work/kill.log"; then
      missed=$((missed + 1)); echo "not killed: $kind at $name #$k" >&2
    fi
    bench "$dir" || true
    if [[ -f $dir/results.csv && $(fingerprint "$dir" 2>/dev/null) == "$want" ]]; then
      same=$((same + 1))
    else
      differ=$((differ + 1)); echo "differs: $kind killed at $name #$k ($dir kept)" >&2
      cp -r "$dir" "/tmp/kill-check-differs-$kind-$j" 2>/dev/null || true
    fi
    rm -rf "$dir"
  done
  echo "| $kind | $n | $kills | $same | $differ | $missed |"
  bad=$((bad + differ + missed))
done
[[ $bad == 0 ]]
