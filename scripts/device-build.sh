#!/usr/bin/env bash
# Builds `ipp` and the test binaries that have a CUDA branch for a GPU machine that has its own
# PyTorch but no Rust toolchain and no network (this workplace's GPU machines: PyTorch 2.11.0
# built for CUDA 13.0 under /opt/torch/.venv), and packs them into .device/ipp-device.tar.xz
# (about 15 MB) for scripts/gpu-check.sh to run there against that PyTorch's libraries.
#
#   scripts/device-build.sh                       # for PyTorch 2.11.0
#   DEVICE_TORCH_VERSION=2.12.0 scripts/device-build.sh
#
# How: PyPI's CUDA wheel of that torch version gives the headers and libraries to compile and link
# against (target/device/torch-<version>); the CUDA libraries its libtorch_cuda.so needs are
# replaced by link-time stubs (tools/cuda_stubs.py), since the binaries load the real ones there.
# tch 0.26's generated C++ wrapper names a few ops that the target libtorch lacks or declares
# otherwise; a copy of torch-sys 0.26 (target/device/torch-sys, tools/torch_sys_for.py) makes
# exactly the wrappers that do not compile return an error instead, and the build uses it through a [patch] of a copy of the source tree
# (target/device/src), so the checkout's Cargo.lock stays as it is. Later runs rebuild only what
# changed.
set -euo pipefail

version="${DEVICE_TORCH_VERSION:-2.11.0}"
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
work="$root/target/device"
torch="$work/torch-$version"
log() { echo "device-build: $*" >&2; }

# The CPU venv: its Python downloads the wheel, its libcudart/libcupti satisfy the linker.
bash "$root/scripts/torch-env.sh"
py="$root/.venv/bin/python"
cu13="$root/.venv/lib/python3.11/site-packages/nvidia/cu13/lib"

mkdir -p "$work/wheels"
wheel=$(ls "$work/wheels"/torch-"$version"-*.whl 2>/dev/null | head -1 || true)
if [[ -z "$wheel" ]]; then
    log "downloading torch==$version (PyPI's CUDA wheel, about 0.5 GB)"
    "$py" -m pip download --quiet --disable-pip-version-check --no-deps --only-binary=:all: \
        --python-version 3.12 --implementation cp --platform manylinux_2_28_x86_64 \
        -d "$work/wheels" "torch==$version"
    wheel=$(ls "$work/wheels"/torch-"$version"-*.whl | head -1)
fi

if [[ ! -f "$torch/.done" ]]; then
    log "unpacking $(basename "$wheel")"
    rm -rf "$torch"
    mkdir -p "$torch/unpacked" "$torch/libtorch/lib" "$torch/stubs"
    (cd "$torch/unpacked" && unzip -q "$wheel" 'torch/lib/*' 'torch/include/*')
    ln -s ../unpacked/torch/include "$torch/libtorch/include"
    for lib in "$torch"/unpacked/torch/lib/*.so*; do ln -s "../../unpacked/torch/lib/$(basename "$lib")" "$torch/libtorch/lib/"; done
    "$py" "$root/tools/cuda_stubs.py" "$torch/unpacked/torch/lib" "$torch/stubs" >/dev/null
    touch "$torch/.done"
fi

# torch-sys 0.26 with the wrappers that do not compile against this libtorch turned into errors.
registry_src=$(ls -d "${CARGO_HOME:-$HOME/.cargo}"/registry/src/*/torch-sys-0.26.0 2>/dev/null | head -1 || true)
if [[ -z "$registry_src" ]]; then
    (cd "$root" && cargo fetch --quiet)
    registry_src=$(ls -d "${CARGO_HOME:-$HOME/.cargo}"/registry/src/*/torch-sys-0.26.0 | head -1)
fi
if [[ ! -f "$work/torch-sys/.done-$version" ]]; then
    log "checking tch's C++ wrapper against libtorch $version (one compile per pass)"
    log "$("$py" "$root/tools/torch_sys_for.py" "$registry_src" "$work/torch-sys" "$torch/libtorch/include")"
    touch "$work/torch-sys/.done-$version"
fi

# A copy of the tracked and new files, mtimes kept, so unchanged crates are not rebuilt.
mkdir -p "$work/src"
(cd "$root" && git ls-files -co --exclude-standard -z | xargs -0 cp -a --parents -u -t "$work/src")
cp -a -u "$root/.cargo" "$work/src/"

export LIBTORCH="$torch/libtorch" LIBTORCH_BYPASS_VERSION_CHECK=1
# RUSTFLAGS replaces .cargo/config.toml's rpath into the checkout's venv, which the GPU machine
# lacks: there LD_LIBRARY_PATH names its PyTorch's lib folder.
export RUSTFLAGS="-C link-arg=-Wl,-rpath-link,$torch/stubs -C link-arg=-Wl,-rpath-link,$cu13"
patch=(--config "patch.crates-io.torch-sys.path=\"$work/torch-sys\"")
cd "$work/src"
log "building ipp and the test binaries against libtorch $version"
cargo build "${patch[@]}" --release -p ipp-cli --target-dir "$work/target"
tests=$(cargo test "${patch[@]}" --release --no-run -p ipp-seg -p ipp-bench --features ipp-bench/net \
    --target-dir "$work/target" --message-format=json 2>/dev/null |
    "$py" -c 'import json, sys
for line in sys.stdin:
    m = json.loads(line)
    if m.get("reason") == "compiler-artifact" and m.get("executable") and m["profile"]["test"]:
        print(m["executable"])')

pack="$work/pack"
rm -rf "$pack"
mkdir -p "$pack/bin" "$pack/tests"
cp "$work/target/release/ipp" "$pack/bin/"
for t in $tests; do
    # ipp_seg-0123abcd -> ipp_seg, cuda-4567ef01 -> cuda
    cp "$t" "$pack/tests/$(basename "$t" | sed 's/-[0-9a-f]*$//')"
done
strip "$pack"/bin/* "$pack"/tests/*
echo "$version" >"$pack/TORCH_VERSION"
mkdir -p "$root/.device"
tar -C "$pack" -cJf "$root/.device/ipp-device.tar.xz" .
log "packed $(ls "$pack/tests" | tr '\n' ' ')and ipp: $(du -h "$root/.device/ipp-device.tar.xz" | cut -f1) in .device/ipp-device.tar.xz"
