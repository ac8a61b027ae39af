#!/usr/bin/env bash
# A full disk, a read-only folder and a missing permission, each met by `train` and `bench`
# (issue #15, deliverable 3). Every case must end with exit status 74, an error that names the
# path and the cause, no partial file, and the finished results byte-identical to before; a
# sweep stopped half way by a full disk must then resume, once there is room, to the same
# results as a sweep that never stopped.
#
#   scripts/storage-check.sh [WORKBENCH_BINARY]     (default: target/release/workbench)
#
# Needs root, for tmpfs mounts, which live in a private mount namespace (`unshare -m`) and
# vanish with this script; the permission case runs the binary as `nobody`. Without root it
# prints `SKIP: ...` and exits 3. Prints one line per case; exits 1 if any case fails.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
bin=$(realpath "${1:-$root/target/release/workbench}")
if [[ $(id -u) != 0 ]] || ! command -v unshare >/dev/null || ! command -v setpriv >/dev/null; then
  echo "SKIP: needs root, unshare and setpriv (tmpfs mounts, and a run as nobody)"
  exit 3
fi
if [[ -z ${STORAGE_CHECK_INSIDE:-} ]]; then
  STORAGE_CHECK_INSIDE=1 exec unshare --mount --propagation private "$0" "$bin"
fi

work=$(mktemp -d /tmp/storage-check.XXXXXX)
trap 'umount "$work/disk" 2>/dev/null || true; rm -rf "$work"' EXIT
mkdir -p "$work/disk"
# The binary and MuJoCo where `nobody` may read them.
mkdir -p "$work/bin"
cp "$bin" "$work/bin/workbench"
cp -r "$root/vendor" "$work/vendor"
chmod -R a+rX "$work"
wb="$work/bin/workbench"
export LD_LIBRARY_PATH="$work/vendor/mujoco/lib${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}"

cat >"$work/sweep.toml" <<'EOF'
methods = ["vanilla", "caps"]
tasks = ["pendulum"]
seeds = [0, 1, 2]
eval_episodes = 2
set = ["ppo.n_steps=256"]
[budgets]
pendulum = 1024
EOF

failures=0
pass() { printf 'ok    %s\n' "$1"; }
fail() { printf 'FAIL  %s: %s\n' "$1" "$2"; failures=$((failures + 1)); }
mount_disk() { # mount_disk SIZE: an empty tmpfs of SIZE at $work/disk
  umount "$work/disk" 2>/dev/null || true
  mount -t tmpfs -o "size=$1" tmpfs "$work/disk"
}
# The sha256 of every file under a folder, for "byte-identical" (lock files are 0-byte markers).
digest() { (cd "$1" && find . -type f ! -name '*.lock' -print0 | sort -z | xargs -0 -r sha256sum); }
partials() { find "$1" \( -name '*.failed' -o -name '*.partial' -o -name '*.partial-*' -o -name '*.config-*' -o -name checkpoint.new \) -print; }
# check CASE RC OUTPUT CAUSE PATH_PREFIX: exit 74, the cause and a path under the folder named
check() {
  local name=$1 rc=$2 out=$3 cause=$4 path=$5
  if [[ $rc != 74 ]]; then fail "$name" "exit status $rc, not 74: $out"; return 1; fi
  if ! grep -q "$cause" <<<"$out"; then fail "$name" "no '$cause' in: $out"; return 1; fi
  if ! grep -qF "$path" <<<"$out"; then fail "$name" "the error names no path under $path: $out"; return 1; fi
  if grep -q "panicked" <<<"$out"; then fail "$name" "panicked: $out"; return 1; fi
  local left
  left=$(partials "$work/disk")
  if [[ -n $left ]]; then fail "$name" "partial files left: $left"; return 1; fi
}

# The reference: the whole sweep on an ordinary disk, and a copy with two finished cells.
"$wb" bench --sweep "$work/sweep.toml" --out "$work/reference" --jobs 1 >/dev/null 2>&1
sed 's/seeds = \[0, 1, 2\]/seeds = [0]/' "$work/sweep.toml" >"$work/two.toml"
"$wb" bench --sweep "$work/two.toml" --out "$work/two-src" --jobs 1 >/dev/null 2>&1
cell_kb=$(du -sk "$work/two-src/cells/pendulum/vanilla/s0" | cut -f1)

# 1. train on a disk with less room than one run needs.
mount_disk 24k
rc=0; out=$("$wb" train --task pendulum --method vanilla --out "$work/disk/run" --set total_timesteps=2048 2>&1) || rc=$?
check "train, disk smaller than a run" "$rc" "$out" "No space left on device" "$work/disk" &&
  if [[ -n $(find "$work/disk" -mindepth 1) ]]; then fail "train, disk smaller than a run" "left $(find "$work/disk" -mindepth 1)"; else pass "train, disk smaller than a run: exit 74, names the path, leaves nothing"; fi

# 2. bench resuming a sweep with two finished cells, with less room than one more cell.
# The 2-cell sweep's cells, taken into the 6-cell sweep (its sweep.toml and report left out).
mount_disk 8m
mkdir -p "$work/disk/sweep"
cp -r "$work/two-src/cells" "$work/disk/sweep/"
used_kb=$(df --output=used -k "$work/disk" | tail -1)
mount -o remount,size="$((used_kb + cell_kb / 2))k" "$work/disk"
before=$(digest "$work/disk/sweep/cells")
rc=0; out=$("$wb" bench --sweep "$work/sweep.toml" --out "$work/disk/sweep" --jobs 1 2>&1) || rc=$?
if check "bench, room for less than one cell" "$rc" "$out" "No space left on device" "$work/disk/sweep"; then
  if [[ $(digest "$work/disk/sweep/cells") != "$before" ]]; then
    fail "bench, room for less than one cell" "the finished cells changed"
  elif ! "$wb" verify "$work/disk/sweep" --quiet >/dev/null 2>&1; then
    fail "bench, room for less than one cell" "verify finds damage"
  else
    pass "bench, room for less than one cell: exit 74, names the path, no partial file, finished cells byte-identical"
  fi
fi

# 3. bench filling a fresh disk half way, then resuming once there is room.
mount_disk "$((cell_kb * 3 + 40))k"
rc=0; out=$("$wb" bench --sweep "$work/sweep.toml" --out "$work/disk/half" --jobs 2 2>&1) || rc=$?
if check "bench, disk full half way" "$rc" "$out" "No space left on device" "$work/disk/half"; then
  done_cells=$(find "$work/disk/half/cells" -name manifest.json -path '*/s[0-9]/manifest.json' | wc -l)
  if [[ $done_cells -lt 1 || $done_cells -ge 6 ]]; then
    fail "bench, disk full half way" "$done_cells cells finished, expected some but not all"
  elif ! "$wb" verify "$work/disk/half" --quiet >/dev/null 2>&1; then
    fail "bench, disk full half way" "verify finds damage"
  else
    mount -o remount,size=4m "$work/disk"
    rc=0; again=$("$wb" bench --sweep "$work/sweep.toml" --out "$work/disk/half" --jobs 2 2>&1) || rc=$?
    if [[ $rc != 0 ]]; then
      fail "bench, disk full half way" "the resume with room failed ($rc): $again"
    elif ! diff -q "$work/disk/half/results.csv" "$work/reference/results.csv" >/dev/null; then
      fail "bench, disk full half way" "results.csv after the resume differs from the unstopped sweep's"
    else
      pass "bench, disk full half way: $done_cells of 6 cells kept; with room, the resume gives the unstopped sweep's results.csv"
    fi
  fi
fi

# 4. a read-only folder: the finished sweep of case 2, remounted read-only.
mount_disk 8m
mkdir -p "$work/disk/sweep"
cp -r "$work/two-src/cells" "$work/disk/sweep/"
before=$(digest "$work/disk/sweep")
mount -o remount,ro "$work/disk"
rc=0; out=$("$wb" bench --sweep "$work/sweep.toml" --out "$work/disk/sweep" --jobs 1 2>&1) || rc=$?
if check "bench, read-only folder" "$rc" "$out" "Read-only file system" "$work/disk/sweep"; then
  [[ $(digest "$work/disk/sweep") == "$before" ]] && pass "bench, read-only folder: exit 74, names the path, nothing changed" ||
    fail "bench, read-only folder" "files changed"
fi
rc=0; out=$("$wb" train --task pendulum --method vanilla --out "$work/disk/run" --set total_timesteps=2048 2>&1) || rc=$?
check "train, read-only folder" "$rc" "$out" "Read-only file system" "$work/disk/run" &&
  pass "train, read-only folder: exit 74, names the path"

# 5. no permission: root's finished sweep, resumed by nobody.
mount -o remount,rw "$work/disk"
chmod -R go-w "$work/disk/sweep"
chmod a+rx "$work/disk"
before=$(digest "$work/disk/sweep")
rc=0; out=$(setpriv --reuid=65534 --regid=65534 --clear-groups "$wb" bench --sweep "$work/sweep.toml" --out "$work/disk/sweep" --jobs 1 2>&1) || rc=$?
if check "bench, no permission" "$rc" "$out" "Permission denied" "$work/disk/sweep"; then
  [[ $(digest "$work/disk/sweep") == "$before" ]] && pass "bench, no permission: exit 74, names the path, nothing changed" ||
    fail "bench, no permission" "files changed"
fi
rc=0; out=$(setpriv --reuid=65534 --regid=65534 --clear-groups "$wb" train --task pendulum --method vanilla --out "$work/disk/sweep/run" --set total_timesteps=2048 2>&1) || rc=$?
check "train, no permission" "$rc" "$out" "Permission denied" "$work/disk/sweep/run" && pass "train, no permission: exit 74, names the path"

echo "$failures case(s) failed"
[[ $failures == 0 ]]
