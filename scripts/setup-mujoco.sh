#!/usr/bin/env bash
# Fetch libmujoco.so.3.17.0 from the PyPI wheel mujoco==3.17.0 into vendor/mujoco/lib,
# check its sha256, and link libmujoco.so beside it. Idempotent: does nothing when the
# library is already there with the right checksum. Installs nothing into any Python.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
lib_dir="$root/vendor/mujoco/lib"
lib="$lib_dir/libmujoco.so.3.17.0"
want=23496b023ee80fb61ab71167e94bc649f9941710fde96b18bb8204fb332523ad

have_sum() { sha256sum "$1" | cut -d' ' -f1; }

if [[ -f $lib && $(have_sum "$lib") == "$want" && -L $lib_dir/libmujoco.so ]]; then
  exit 0
fi

for tool in pip3 unzip sha256sum; do
  command -v "$tool" >/dev/null || { echo "setup: '$tool' is needed to fetch MuJoCo (apt-get install python3-pip unzip coreutils)" >&2; exit 1; }
done

echo "setup: fetching MuJoCo 3.17.0 from the PyPI wheel (about 26 MB)..." >&2
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
# The shared library is the same in every CPython wheel of a release; pin one platform so the
# download does not depend on the local Python version.
pip3 download --quiet --no-deps --only-binary=:all: --python-version 3.11 \
  --platform manylinux_2_28_x86_64 --dest "$tmp" mujoco==3.17.0
unzip -q -j -o "$tmp"/mujoco-3.17.0-*.whl 'mujoco/libmujoco.so.3.17.0' -d "$tmp"
got=$(have_sum "$tmp/libmujoco.so.3.17.0")
if [[ $got != "$want" ]]; then
  echo "setup: libmujoco.so.3.17.0 has sha256 $got, expected $want; refusing to use it" >&2
  exit 1
fi
mkdir -p "$lib_dir"
mv "$tmp/libmujoco.so.3.17.0" "$lib"
ln -sf libmujoco.so.3.17.0 "$lib_dir/libmujoco.so"
echo "setup: MuJoCo 3.17.0 ready in vendor/mujoco/lib" >&2
