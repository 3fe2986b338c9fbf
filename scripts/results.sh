#!/usr/bin/env bash
# Reproduces docs/RESULTS.md: the planner comparison (paper Fig. 6), the dropout
# ablation (Table I) and the MC-samples study (Fig. 5) on the embedded demo world.
#   scripts/results.sh [config.yaml] [out-folder]
# Every step resumes: rerun the same command after an interruption.
# THREADS (default 2) sets the network's CPU threads; IMAGES (default 400,60,150) the
# training,validation,test images of the two network studies (paper: 4000,1000,3500).
set -euo pipefail
cd "$(dirname "$0")/.."
config=${1:-configs/demo.yaml}
out=${2:-runs/results}
threads=${THREADS:-2}
images=${IMAGES:-400,60,150}
cargo build --release -q -p ipp-cli
ipp=target/release/ipp
mkdir -p "$out"
timed() { local name=$1; shift; local t0=$SECONDS; "$@"; echo "$name: $((SECONDS - t0)) s" | tee -a "$out/wall_times.txt"; }
timed compare "$ipp" compare --config "$config" --out "$out/compare" --threads "$threads" \
  --planners lawnmower,image,frontier,fixed-horizon,mcts,random --seeds 0,1,2
timed ablation "$ipp" experiment ablation --config "$config" --out "$out/ablation" --threads "$threads" --images "$images"
timed mc-samples "$ipp" experiment mc-samples --config "$config" --out "$out/mc-samples" --threads "$threads" --images "$images"
