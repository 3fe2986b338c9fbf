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
pub use train::{EpochStats, TrainReport, finetune, pretrain, train};
pub use uncertainty::{LOG_EPS, McAccumulator, McStatistics};

/// libtorch's generator is global: tests that seed it hold this lock so that parallel test
/// threads do not draw from it in between.
#[cfg(test)]
pub(crate) fn rng_lock() -> std::sync::MutexGuard<'static, ()> {
    static LOCK: std::sync::Mutex<()> = std::sync::Mutex::new(());
    LOCK.lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner)
}
