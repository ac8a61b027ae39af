#!/usr/bin/env bash
# Execute the notebooks in notebooks/ headless with the evcxr (Rust) Jupyter kernel.
# Installs what it needs into ignored folders of the repository: evcxr_jupyter (cargo install,
# about 10 minutes the first time) into vendor/tools, and nbclient/ipykernel into a Python venv
# vendor/nbenv — nothing into the system Python. Exit 0 when every notebook ran without error.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$root"
scripts/setup-mujoco.sh

tools="$root/vendor/tools"
# Reuse an evcxr_jupyter 0.22.0 already installed by `cargo install` (it has no --version;
# cargo's install list says which version it is).
if [[ ! -x $tools/bin/evcxr_jupyter ]] && command -v evcxr_jupyter >/dev/null \
  && cargo install --list 2>/dev/null | grep -q '^evcxr_jupyter v0.22.0'; then
  mkdir -p "$tools/bin" && ln -sf "$(command -v evcxr_jupyter)" "$tools/bin/evcxr_jupyter"
fi
if [[ ! -x $tools/bin/evcxr_jupyter ]]; then
  echo "notebooks: installing evcxr_jupyter 0.22.0 (first time only, about 10 minutes)..." >&2
  cargo install --quiet --locked --root "$tools" evcxr_jupyter@0.22.0
fi
venv="$root/vendor/nbenv"
if [[ ! -x $venv/bin/python ]]; then
  echo "notebooks: creating the Python venv for nbclient..." >&2
  python3 -m venv "$venv"
  "$venv/bin/pip" install --quiet nbclient nbformat jupyter_client ipykernel
fi
# Register the kernel in a private Jupyter data dir (evcxr writes kernels/rust/kernel.json).
export JUPYTER_DATA_DIR="$root/vendor/jupyter"
export JUPYTER_PATH="$JUPYTER_DATA_DIR"
# The kernel spec `evcxr_jupyter --install` would write, pointing at our copy.
mkdir -p "$JUPYTER_DATA_DIR/kernels/rust"
cat > "$JUPYTER_DATA_DIR/kernels/rust/kernel.json" <<JSON
{"argv": ["$tools/bin/evcxr_jupyter", "--control_file", "{connection_file}"],
 "display_name": "Rust", "language": "rust", "interrupt_mode": "message"}
JSON
# The kernel compiles the workbench crate in its own folder: it needs the library's location
# (mujoco-rs reads it at build time; our build script bakes it into the rpath).
# evcxr dlopens the cell's code as a cdylib, which carries no rpath of ours: the loader finds
# libmujoco through LD_LIBRARY_PATH, read when the kernel starts.
export MUJOCO_DYNAMIC_LINK_DIR="$root/vendor/mujoco/lib"
export LD_LIBRARY_PATH="$MUJOCO_DYNAMIC_LINK_DIR${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}"
export RAYON_NUM_THREADS=1
export PATH="$tools/bin:$PATH"
exec "$venv/bin/python" "$root/scripts/run_notebooks.py" "$root/notebooks" "$@"
