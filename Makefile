# The two entry points of the README. Both first make sure the CPU libtorch
# environment (.venv, see scripts/torch-env.sh) exists; cargo finds it through
# .cargo/config.toml, so plain cargo commands work afterwards too.
.PHONY: run test setup lint bench results

setup:
	bash scripts/torch-env.sh

# The main job: the embedded demo experiment end to end (world, datasets,
# pretraining, fixed-horizon active learning), outputs under runs/<planner>-seed<seed>.
run: setup
	cargo run --release -p ipp-cli -- run

# Lints and doc tests first so that the run closes with nextest's summary of all tests.
test: setup lint
	cargo fmt --all -- --check
	cargo test --workspace --doc
	cargo nextest run --workspace --no-fail-fast

lint: setup
	cargo clippy --workspace --all-targets -- -D warnings

bench: setup
	cargo run --release -p ipp-cli -- bench plan --scale demo
	cargo run --release -p ipp-cli -- bench net

# docs/RESULTS.md: planner comparison (6 planners x 3 seeds), dropout ablation and
# MC-samples study on the demo world; resumable, hours on a 2-core CPU.
results: setup
	bash scripts/results.sh
