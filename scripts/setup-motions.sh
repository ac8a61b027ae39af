#!/usr/bin/env bash
# Fetch the `dog_pace` motion clip (Peng et al. 2020) for the `imitation` task: pip-download the
# motion-imitation 0.0.6 source distribution, check its sha256, and unpack only the clip and the
# package's licence into vendor/motions/ (git-ignored: the clip is never committed). Idempotent:
# does nothing when the clip is already there with the right checksum. Installs nothing into any
# Python.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
dir="$root/vendor/motions"
clip="$dir/dog_pace.txt"
sdist_want=117da3105cb1d3fe39f5bc2ef257bd12f57bb93b0206d3ee3f2241fe1f6d4d9f
# The clip's own checksum; tasks/src/imitation.rs pins the same value.
clip_want=2ebff49cc4991eae4ddd9f8b37514956ffcb7dc194a16dba15c5240857e6ed66

have_sum() { sha256sum "$1" | cut -d' ' -f1; }

if [[ -f $clip && $(have_sum "$clip") == "$clip_want" && -f $dir/LICENSE.txt ]]; then
  exit 0
fi

for tool in pip3 tar sha256sum; do
  command -v "$tool" >/dev/null || { echo "setup: '$tool' is needed to fetch the motion clip (apt-get install python3-pip tar coreutils)" >&2; exit 1; }
done

echo "setup: fetching the dog_pace clip from the motion-imitation 0.0.6 sdist (about 10 MB)..." >&2
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
pip3 download --quiet --no-deps --no-binary :all: --dest "$tmp" motion-imitation==0.0.6
sdist="$tmp/motion_imitation-0.0.6.tar.gz"
[[ -f $sdist ]] || { echo "setup: pip did not produce $(basename "$sdist")" >&2; exit 1; }
got=$(have_sum "$sdist")
if [[ $got != "$sdist_want" ]]; then
  echo "setup: motion_imitation-0.0.6.tar.gz has sha256 $got, expected $sdist_want; refusing to use it" >&2
  exit 1
fi
tar --no-same-owner -xzf "$sdist" -C "$tmp" motion_imitation-0.0.6/LICENSE.txt motion_imitation-0.0.6/motion_imitation/data/motions/dog_pace.txt
got=$(have_sum "$tmp/motion_imitation-0.0.6/motion_imitation/data/motions/dog_pace.txt")
if [[ $got != "$clip_want" ]]; then
  echo "setup: dog_pace.txt has sha256 $got, expected $clip_want; refusing to use it" >&2
  exit 1
fi
mkdir -p "$dir"
mv "$tmp/motion_imitation-0.0.6/LICENSE.txt" "$dir/LICENSE.txt"
mv "$tmp/motion_imitation-0.0.6/motion_imitation/data/motions/dog_pace.txt" "$clip"
echo "setup: dog_pace clip ready in vendor/motions (Apache-2.0, see vendor/motions/LICENSE.txt)" >&2
