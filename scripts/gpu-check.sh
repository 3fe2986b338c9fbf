#!/usr/bin/env bash
# The check of the CUDA path, in one run on a machine with an NVIDIA GPU and its own PyTorch but
# no Rust toolchain (see scripts/device-build.sh, which makes .device/ipp-device.tar.xz here):
#   1. the test binaries of ipp-seg and ipp-bench with the GPU visible (tests/cuda.rs runs);
#   2. `ipp bench net --paper-scale` on the GPU, ours against PyTorch on the same GPU, f32 and bf16;
#   3. the paper-scale timing run (configs/paper-timing.yaml) and from it the wall time of
#      configs/paper.yaml on this GPU (`ipp experiment wall-time`);
#   4. the same experiments with network.device cuda and cpu, metrics side by side: the tiny
#      end-to-end test config (seconds), then one mission of the coarse demo.
# Each step has its own time limit, so a slow one costs its own figures only; STEPS picks the
# steps to run (a rerun after a failure needs only the failed ones). The runs go to
# /tmp/gpu-check; the log and at most eight small result files to $OUT (or ./gpu-check).
#
#   bash scripts/gpu-check.sh
#   STEPS="3 4" TORCH_LIB=/path/to/torch/lib PYTHON=python3 bash scripts/gpu-check.sh
set -uo pipefail

root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
out="${OUT:-$root/gpu-check}"
runs=/tmp/gpu-check
mkdir -p "$out" "$runs"
exec > >(tee -a "$out/gpu-check.log") 2>&1
python="${PYTHON:-python3}"
steps="${STEPS:-1 2 3 4}"
say() { echo "== $(date +%T) $*"; }
wanted() { [[ " $steps " == *" $1 "* ]]; }

bundle="$root/.device/ipp-device.tar.xz"
[[ -f "$bundle" ]] || { echo "no $bundle: run scripts/device-build.sh where Rust is installed"; exit 2; }
bin=/tmp/ipp-device
rm -rf "$bin" && mkdir -p "$bin" && tar -C "$bin" -xJf "$bundle"
lib="${TORCH_LIB:-$("$python" -c 'import os, torch; print(os.path.join(os.path.dirname(torch.__file__), "lib"))')}"
export LD_LIBRARY_PATH="$lib${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}"
export IPP_PYTHON="$(command -v "$python")" IPP_TOOLS_DIR="$root/tools"
ipp="$bin/bin/ipp"
say "bundle built for torch $(cat "$bin/TORCH_VERSION"); this machine's: $("$python" -c 'import torch; print(torch.__version__, torch.cuda.get_device_name(0) if torch.cuda.is_available() else "no GPU")')"
nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader || true

if wanted 1; then
say "1. tests"
(cd "$root/crates/ipp-seg" && timeout -k 10 60 "$bin/tests/cuda" --nocapture 2>&1 |
    grep -E "GPU|bf16 (true|false)|skipped|panicked|test result")
for t in "$bin"/tests/*; do
    [[ "$(basename "$t")" == cuda ]] && continue
    say "test binary $(basename "$t")"
    # A unit-test binary reads its fixtures relative to its crate (ipp_seg -> crates/ipp-seg).
    (cd "$root/crates/$(basename "$t" | tr _ -)" 2>/dev/null || cd "$root"
     timeout -k 10 90 "$t" --test-threads 8 2>&1 | grep -E "FAILED|panicked|failures:|test result" | head -30)
done
fi

if wanted 2; then
say "2. ipp bench net on the GPU against PyTorch (paper-scale cases included)"
timeout -k 10 150 "$ipp" bench net --device cuda --paper-scale --rounds 2 --reps 5 | tee "$out/bench-net.md"
fi

cd "$root"
if wanted 3; then
say "3. paper-scale timing run and the wall-time estimate of configs/paper.yaml"
timeout -k 10 170 "$ipp" run --config configs/paper-timing.yaml --out "$runs/paper-timing" --force -q
cp "$runs/paper-timing/timings.csv" "$out/paper-timings.csv" && cat "$out/paper-timings.csv"
"$ipp" experiment wall-time --timed "$runs/paper-timing" --config configs/paper.yaml | tee "$out/wall-time.md"
fi

if wanted 4; then
say "4. the same runs on the GPU and on the CPU"
for name in tiny demo-coarse; do
    for device in cuda cpu; do
        run="$name-$device"
        base="$root/configs/$name.yaml"
        [[ "$name" == tiny ]] && base="$root/crates/ipp-cli/tests/tiny.yaml"
        printf 'extends: %s\nnetwork: { device: %s }\n' "$base" "$device" >"$runs/$run.yaml"
        limit=30
        [[ "$name" == tiny ]] || limit=150
        timeout -k 10 "$limit" "$ipp" run --config "$runs/$run.yaml" --out "$runs/$run" --missions 1 \
            --threads "$(nproc)" --force -q
        [[ -f "$runs/$run/metrics.csv" ]] || { echo "$run: no metrics (failed or out of time)"; continue; }
        cp "$runs/$run/metrics.csv" "$out/$run-metrics.csv"
        echo "-- $run"; cat "$out/$run-metrics.csv" "$runs/$run/timings.csv"
    done
done
fi
say "done"
