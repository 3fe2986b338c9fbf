#!/usr/bin/env bash
# The semi-supervised study (RA-L 2024 at demo scale): full-image labels
# (configs/ssl-demo-full.yaml), sparse human labels (configs/ssl-demo-sparse.yaml) and
# sparse plus map pseudo labels (configs/ssl-demo.yaml), each under the fixed-horizon and
# the SSL frontier planner, seeds 0-2: 18 demo runs, about half an hour each on a 2-core CPU.
#   scripts/ssl-study.sh [out-folder]      (default runs/ssl-study)
# Runs go to OUT/<arm>/<planner>/seed_<seed>, one seed of every cell before the next seed,
# so that a partial study already compares every cell. Every step resumes: rerun the same
# command after an interruption. SEEDS (default 0,1,2), THREADS (network threads per run,
# default 1); PLANNERS (default fixed-horizon,ssl-frontier) and ARMS (default
# full,sparse,pseudo) pick cells, so that two runners can share the cells of one seed; IPP
# names a prebuilt binary (default: build and use target/release/ipp).
# A finished run's small files (metrics, timings, summary, configuration) are copied to
# KEEP/<arm>/<planner>/seed_<seed> (default docs/results/ssl-study, committed), and a cell
# kept there is not run again: the study adds up over sessions and machines, while the run
# folders (images, checkpoints) stay in OUT. The kept cells ran with one network thread,
# two runs side by side (SEEDS=0 and SEEDS=1 at once); another thread count (or precision)
# pretrains another network, so keep to the default. The tables at the end come from
# tools/ssl_study_table.py KEEP, the curves against human-labelled pixels from
# `ipp sweep collect OUT/<arm> --axis pixels` over this machine's run folders.
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-runs/ssl-study}
threads=${THREADS:-1}
seeds=${SEEDS:-0,1,2}
planners=${PLANNERS:-fixed-horizon,ssl-frontier}
arms=${ARMS:-full,sparse,pseudo}
keep=${KEEP:-docs/results/ssl-study}
if [[ -z ${IPP:-} ]]; then
  cargo build --release -q -p ipp-cli
  IPP=target/release/ipp
fi
declare -A configs=([full]=configs/ssl-demo-full.yaml [sparse]=configs/ssl-demo-sparse.yaml
  [pseudo]=configs/ssl-demo.yaml)
for arm in ${arms//,/ }; do
  if [[ -z ${configs[$arm]:-} ]]; then
    echo "ssl-study: unknown arm '$arm' in ARMS (full, sparse, pseudo)" >&2
    exit 2
  fi
done
for seed in ${seeds//,/ }; do
  for planner in ${planners//,/ }; do
    for arm in ${arms//,/ }; do
      run=$out/$arm/$planner/seed_$seed
      kept=$keep/$arm/$planner/seed_$seed
      partial=$keep/$arm/$planner/.seed_$seed.partial   # outside the table's seed_* glob
      # A cell is kept only whole (copied aside, then renamed), after its run finished.
      if [[ -d $kept ]]; then
        echo "kept: $kept"
        continue
      elif [[ -f $run/state.json ]]; then
        "$IPP" run --resume "$run" -q
      else
        mkdir -p "$(dirname "$run")"
        "$IPP" run --config "${configs[$arm]}" --planner "$planner" --seed "$seed" \
          --threads "$threads" --out "$run" --force -q
      fi
      rm -rf "$partial" && mkdir -p "$partial"
      cp "$run"/{metrics.csv,metrics.json,timings.csv,summary.md,config.yaml} "$partial"/
      mv "$partial" "$kept"
      echo "done: $run (kept in $kept)"
    done
  done
done
for arm in full sparse pseudo; do
  if [[ -d $out/$arm ]]; then
    "$IPP" sweep collect "$out/$arm" --axis pixels > /dev/null
  fi
done
python3 tools/ssl_study_table.py "$keep" | tee "$keep/study.md"
