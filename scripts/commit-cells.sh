#!/usr/bin/env bash
# Commit a sweep's newly finished cells (what its results/<sweep>/.gitignore lets in), with the
# metrics gzipped, so that the sweep resumes from the repository on any clone.
#   scripts/commit-cells.sh results/robotics
set -euo pipefail
dir=${1:?usage: scripts/commit-cells.sh <sweep directory in the repository>}
[ -d "$dir/cells" ] || { echo "$dir has no cells/ yet; nothing to commit" >&2; exit 0; }
new=()
while IFS= read -r eval; do
  cell=$(dirname "$eval")
  # Finished cells carry their manifest (model.sha256 in cells from before manifests).
  [ -f "$cell/manifest.json" ] || [ -f "$cell/model.sha256" ] || continue
  if [ -f "$cell/metrics.csv" ] && [ ! -f "$cell/metrics.csv.gz" ]; then
    gzip -9 -n -c "$cell/metrics.csv" > "$cell/metrics.csv.gz"
  fi
  git add -- "$cell"
  git diff --cached --quiet -- "$cell" || new+=("${cell#"$dir"/cells/}")
done < <(find "$dir/cells" -name eval.json -path '*/s[0-9]*/eval.json' -not -path '*.partial/*' | sort)
git add -- "$dir"/sweep.toml "$dir"/.gitignore 2>/dev/null || true
if [ ${#new[@]} -eq 0 ]; then echo "no new cells"; exit 0; fi
git commit -q -m "$dir: ${#new[@]} finished cell(s): ${new[*]}" -- "$dir"
echo "committed ${new[*]}"
