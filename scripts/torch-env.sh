#!/usr/bin/env bash
# Sets up .venv in the repository root with the libtorch that the `tch` crate 0.26.0 builds and
# runs against (PyPI torch==2.13.0), and checks it. Idempotent: a second run that finds a working
# environment of the requested mode returns in about a second.
#
#   scripts/torch-env.sh            # mode "auto": "full" when an NVIDIA GPU is visible, else "cpu"
#   TORCH_ENV_MODE=cpu  scripts/torch-env.sh
#   TORCH_ENV_MODE=full scripts/torch-env.sh
#
# Modes:
#   cpu   ~1.3 GB. PyPI only ships the CUDA build of torch for Linux; its nvidia-* dependencies
#         make a 4.7 GB venv. libtorch_cpu.so itself needs only libcudart and libcupti, so this
#         mode installs torch with --no-deps plus those two wheels and torch's small pure-Python
#         dependencies. For Python's `import torch` (tools/*.py) the other CUDA libraries that
#         libtorch_cuda.so links are replaced by tiny stubs (tools/cuda_stubs.py) that a CPU run
#         never calls. Rust links libtorch_cpu only (see .venv/libtorch below).
#   full  the plain `pip install torch==2.13.0` with every CUDA library: use it where a GPU exists.
#
# After this script, plain `cargo build/test/run` work: .cargo/config.toml points LIBTORCH at
# .venv/libtorch and adds an rpath to the venv's torch/lib, so no LD_LIBRARY_PATH is needed.
# .venv/libtorch is the link view of libtorch: in cpu mode include/ plus lib/ holding only the
# CPU libraries (torch-sys links libtorch_cuda whenever that file is in LIBTORCH/lib); in full
# mode a symlink to the venv's torch package.
set -euo pipefail

TORCH_VERSION=2.13.0
CUDART="nvidia-cuda-runtime==13.0.96.*"
CUPTI="nvidia-cuda-cupti==13.0.85.*"
PY_DEPS=("setuptools>=77.0.3" typing-extensions filelock "sympy>=1.13.3" "networkx>=2.5.1" jinja2 "fsspec>=0.8.5"
         "numpy>=1.26,<3" "safetensors>=0.4,<1"
         # MAVLink's own waypoint-file parser, which the flight-plan test reads our files with.
         "pymavlink>=2.4,<3"
         # PNG and YAML readers for the tools that read run folders (tools/ssl_pseudo_labels.py).
         "pillow>=10,<14" "pyyaml>=6,<7")

root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
venv="$root/.venv"
site="$venv/lib/python3.11/site-packages"
torch_dir="$site/torch"
stamp="$venv/.torch-env"

mode="${TORCH_ENV_MODE:-auto}"
if [[ "$mode" == auto ]]; then
    if [[ -e /dev/nvidia0 ]] || command -v nvidia-smi >/dev/null 2>&1; then mode=full; else mode=cpu; fi
fi
case "$mode" in cpu | full) ;; *) echo "torch-env: TORCH_ENV_MODE must be auto, cpu or full, got '$mode'" >&2; exit 2 ;; esac

log() { echo "torch-env: $*" >&2; }

find_python() {
    for py in "${PYTHON:-}" python3.11 /root/.pyenv/versions/3.11*/bin/python3.11 python3; do
        [[ -n "$py" ]] || continue
        if command -v "$py" >/dev/null 2>&1 &&
            "$py" -c 'import sys; sys.exit(sys.version_info[:2] != (3, 11))' 2>/dev/null; then
            command -v "$py"
            return
        fi
    done
    log "no CPython 3.11 found (set PYTHON=/path/to/python3.11)"
    exit 1
}

# The check that decides whether the environment is usable: Python imports torch and runs a conv.
verify() {
    [[ -x "$venv/bin/python" && -f "$stamp" && "$(cat "$stamp")" == "$mode $TORCH_VERSION" ]] || return 1
    [[ -e "$venv/libtorch/include" && -e "$venv/libtorch/lib/libtorch_cpu.so" ]] || return 1
    "$venv/bin/python" - <<EOF >/dev/null 2>&1
import torch, safetensors, numpy, pymavlink, PIL, yaml
assert torch.__version__.split("+")[0] == "$TORCH_VERSION", torch.__version__
y = torch.nn.functional.conv2d(torch.ones(1, 3, 8, 8), torch.ones(2, 3, 3, 3), padding=1)
assert float(y[0, 0, 4, 4]) == 27.0
EOF
}

if verify; then
    log "ok ($mode mode, torch $TORCH_VERSION, $venv)"
    exit 0
fi

start=$SECONDS
if [[ -f "$stamp" && "$(cat "$stamp")" != "$mode $TORCH_VERSION" ]]; then
    log "switching from '$(cat "$stamp")' to '$mode $TORCH_VERSION': recreating $venv"
    rm -rf "$venv"
fi
[[ -x "$venv/bin/python" ]] || "$(find_python)" -m venv "$venv"
pip=("$venv/bin/python" -m pip install --quiet --disable-pip-version-check)

rm -rf "$venv/libtorch"
if [[ "$mode" == full ]]; then
    "${pip[@]}" "torch==$TORCH_VERSION" "${PY_DEPS[@]}"
    ln -s "lib/python3.11/site-packages/torch" "$venv/libtorch"
else
    "${pip[@]}" "${PY_DEPS[@]}"
    # pip would list the CUDA wheels left out here as unmet requirements: that is the point.
    "${pip[@]}" --no-deps "torch==$TORCH_VERSION" "$CUDART" "$CUPTI" 2>&1 |
        grep -v -e "dependency resolver" -e "which is not installed" >&2 || true
    # Stubs go where libtorch_cuda.so's RUNPATH ($ORIGIN/../../nvidia/cu13/lib) looks.
    "$venv/bin/python" "$root/tools/cuda_stubs.py" "$torch_dir/lib" "$site/nvidia/cu13/lib" >/dev/null
    mkdir -p "$venv/libtorch/lib"
    # Relative links, so the venv survives moving the repository.
    rel=../../lib/python3.11/site-packages
    ln -s "../lib/python3.11/site-packages/torch/include" "$venv/libtorch/include"
    for lib in libtorch_cpu.so libc10.so libgomp.so.1; do ln -s "$rel/torch/lib/$lib" "$venv/libtorch/lib/$lib"; done
    # torch-sys always links -ltorch; libtorch.so would pull in libtorch_cuda.so, so the link view
    # resolves -ltorch to libtorch_cpu.so (the binary records its soname, libtorch_cpu.so).
    ln -s "$rel/torch/lib/libtorch_cpu.so" "$venv/libtorch/lib/libtorch.so"
    # The linker checks libtorch_cpu.so's own dependencies: let it find them.
    for lib in libcudart.so.13 libcupti.so.13; do ln -s "$rel/nvidia/cu13/lib/$lib" "$venv/libtorch/lib/$lib"; done
fi
echo "$mode $TORCH_VERSION" >"$stamp"

if ! verify; then
    log "installed, but the check failed; the error:"
    "$venv/bin/python" -c "import torch, safetensors, numpy; print(torch.__version__)" >&2 || true
    exit 1
fi
log "installed $mode mode in $((SECONDS - start)) s: $(du -sh "$venv" | cut -f1) in $venv"
