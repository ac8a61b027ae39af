#!/usr/bin/env bash
# A refactor changes no output. This trains, evaluates, deploys, exports and sweeps a fixed set of
# small runs with one workbench binary and writes the sha256 of every file they produced; run it
# with the binaries before and after a refactoring change and compare:
#
#   scripts/refactor-check.sh run OUT [BINARY]     # BINARY defaults to target/release/workbench
#   scripts/refactor-check.sh compare OUT_BEFORE OUT_AFTER
#
# The set covers every method on Pendulum, all 12 architecture × regulariser pairs, each family
# once more on another Gymnasium task, Lunar's Vanilla, every robot task (trained, evaluated,
# deployed) and a two-cell sweep with its report. Only wall-clock figures are left out of the
# comparison: the `fps` column of metrics.csv and the timing lines of bench's log. Runs are deterministic per seed, so the same
# binary gives the same sums on any load.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."

usage() { sed -n '2,9p' "$0" >&2; exit 2; }

run() {
  local out=${1:?$(usage)} wb=${2:-target/release/workbench}
  [[ -x $wb ]] || { echo "no workbench binary at $wb (build it: cargo build --release)" >&2; exit 1; }
  wb=$(realpath "$wb")
  # Outputs name their paths (the ONNX file records its run), so every check works in the same
  # folder and moves the result to OUT at the end.
  local final=$out
  out=${TMPDIR:-/tmp}/refactor-check-work-$(id -u)
  rm -rf "$out" "$final"; mkdir -p "$out"
  local runs=$out/runs
  train() { # train NAME TASK METHOD STEPS [--set ...]
    local name=$1 task=$2 method=$3 steps=$4; shift 4
    "$wb" train --task "$task" --method "$method" --steps "$steps" --seed 3 --out "$runs/$name" "$@" >/dev/null 2>"$out/$name.stderr"
    "$wb" eval "$runs/$name" --episodes 3 --json > "$out/$name.eval.json"
  }
  for m in vanilla caps l2c2 local_sn liu_lipschitz lipsnet lipsnet_caps lipsnet_l2c2; do
    train "pendulum-$m" pendulum "$m" 4096
  done
  train reacher-lipsnet+l2c2 reacher lipsnet+l2c2 2048
  train ant-local_sn+caps ant local_sn+caps 2048
  train lunar-liu_lipschitz+l2c2 lunar liu_lipschitz+l2c2 2048
  # The two architecture × regulariser pairs no preset or line above trains, and Lunar's Vanilla.
  train pendulum-local_sn+l2c2 pendulum local_sn+l2c2 2048
  train pendulum-liu_lipschitz+caps pendulum liu_lipschitz+caps 2048
  train lunar-vanilla lunar vanilla 2048
  local robot=(--set ppo.n_envs=16 --set ppo.n_steps=24)
  train velocity-vanilla velocity vanilla 768 "${robot[@]}"
  train handstand-lipsnet_caps handstand lipsnet_caps 768 "${robot[@]}"
  train imitation-caps imitation caps 768 "${robot[@]}"
  train shadow_hand-l2c2 shadow_hand l2c2 768 "${robot[@]}"
  for r in velocity-vanilla handstand-lipsnet_caps imitation-caps; do
    "$wb" deploy "$runs/$r" --episodes 2 --json > "$out/$r.deploy.json"
  done
  for r in pendulum-lipsnet_l2c2 ant-local_sn+caps velocity-vanilla; do
    "$wb" export "$runs/$r" --out "$out/$r.onnx" --check 64 --json > "$out/$r.export.json"
  done
  cat > "$out/sweep.toml" <<'EOF'
methods = ["vanilla", "lipsnet_caps"]
tasks = ["pendulum"]
seeds = [1]
eval_episodes = 3
[budgets]
pendulum = 2048
EOF
  "$wb" bench --sweep "$out/sweep.toml" --out "$out/sweep" --jobs 1 >/dev/null 2>"$out/sweep.stderr"
  rm -rf "$out/sweep/logs"
  # metrics.csv without its wall-clock column `fps`.
  find "$out" -name metrics.csv | while read -r f; do
    awk -F, -v OFS=, 'NR == 1 { for (i = 1; i <= NF; i++) if ($i == "fps") c = i }
                      { if (c) { for (i = c; i < NF; i++) $i = $(i + 1); NF-- } print }' "$f" > "$f.nofps"
    mv "$f.nofps" "$f"
  done
  # A manifest hashes metrics.csv as written, fps and all: its other entries are compared.
  find "$out" -name manifest.json | while read -r f; do grep -v '"metrics.csv"' "$f" > "$f.nofps"; mv "$f.nofps" "$f"; done
  (cd "$out" && find . -type f ! -name SHA256SUMS ! -name '*.stderr' | LC_ALL=C sort | xargs sha256sum) > "$out/SHA256SUMS"
  mkdir -p "$(dirname "$final")"; mv "$out" "$final"
  echo "$(wc -l < "$final/SHA256SUMS") files hashed into $final/SHA256SUMS"
}

compare() {
  local a=${1:?$(usage)} b=${2:?$(usage)}
  if diff <(cat "$a/SHA256SUMS") <(cat "$b/SHA256SUMS") >/dev/null; then
    echo "identical: $(wc -l < "$a/SHA256SUMS") files"
    return 0
  fi
  echo "DIFFERENT:" >&2
  diff <(awk '{print $2, $1}' "$a/SHA256SUMS") <(awk '{print $2, $1}' "$b/SHA256SUMS") | grep '^[<>]' >&2 || true
  return 1
}

case "${1:-}" in
  run) shift; run "$@" ;;
  compare) shift; compare "$@" ;;
  *) usage ;;
esac
