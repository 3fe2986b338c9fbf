//! Bayesian ERFNet on libtorch (through `tch` 0.26 / PyTorch 2.13): the network of
//! REFERENCE.md §1, MC-dropout inference with BALD mutual information behind
//! [`ipp_core::Segmenter`], training (pretraining and fine-tuning), safetensors checkpoints
//! with PyTorch `state_dict` names, and a speed benchmark against PyTorch.
//!
//! libtorch comes from `.venv` (see `scripts/torch-env.sh`); `.cargo/config.toml` points
//! the build at it and sets an rpath, so plain `cargo test -p ipp-seg` works after the script.
//!
//! Differences from the reference:
//! - MC dropout keeps every BatchNorm layer in eval mode (the reference's name matching
//!   flips some into train mode).
//! - MI is clamped at 0 (rounding can make it slightly negative); it is not normalised.
//! - Validation mIoU during training uses one deterministic pass (dropout off), not T samples.
//!
//! Heavy checks behind `#[ignore]`: `cargo test -p ipp-seg --release -- --ignored`.

mod bench;
mod checkpoint;
mod config;
mod data;
mod error;
mod net;
mod pytorch;
mod segmenter;
mod train;
mod uncertainty;

pub use bench::{
    BenchCase, BenchComparison, BenchOptions, BenchReport, CASES, bench_net, bench_pytorch,
    compare_with_pytorch,
};
pub use checkpoint::{
    ARCHITECTURE_KEY, load_checkpoint, load_for_finetuning, read_architecture, save_checkpoint,
};
pub use config::{Architecture, DropoutVariant, NetworkConfig, TrainingConfig};
pub use error::{Result, SegError};
pub use net::{ErfNet, Mode};
pub use pytorch::{TORCH_VERSION, check_torch, tools_dir, venv_python};
pub use segmenter::{Evaluation, McDropoutSegmenter, evaluate};
/// libtorch's device type, re-exported so callers need no `tch` dependency.
pub use tch::Device;
pub use train::{EpochStats, TrainReport, finetune, pretrain, train};
pub use uncertainty::{LOG_EPS, McAccumulator, McStatistics};

/// Taken by every libtorch test: the generator is global, so parallel test threads must not
/// draw from it in between; and one intra-op thread per test, because tests already run in
/// parallel and oversubscribed OpenMP threads spin-wait for each other.
#[cfg(test)]
pub(crate) fn torch_test_lock() -> std::sync::MutexGuard<'static, ()> {
    static LOCK: std::sync::Mutex<()> = std::sync::Mutex::new(());
    let guard = LOCK
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    tch::set_num_threads(1);
    guard
}
