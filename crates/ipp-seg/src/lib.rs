//! Bayesian ERFNet on libtorch (through `tch` 0.26 / PyTorch 2.13): the network of
//! REFERENCE.md §1, MC-dropout inference with BALD mutual information behind
//! [`ipp_core::Segmenter`], training (pretraining and fine-tuning), safetensors checkpoints
//! with PyTorch `state_dict` names.
//!
//! # libtorch
//! `scripts/torch-env.sh` makes `.venv` with PyPI's `torch==2.13.0` (the version `tch`
//! 0.26 is built for). Its default CPU mode skips the ~3.5 GB of nvidia-* wheels: libtorch's
//! CPU library needs only libcudart and libcupti, Rust links libtorch_cpu alone, and the
//! other CUDA libraries that Python's `import torch` opens are tiny stubs
//! (`tools/cuda_stubs.py`). `TORCH_ENV_MODE=full` installs the complete CUDA build.
//! `.cargo/config.toml` sets `LIBTORCH` and an rpath, so plain `cargo build/test/run` work
//! without `LD_LIBRARY_PATH` (a `RUSTFLAGS` variable replaces that rpath: extend it instead).
//! This crate runs on the CPU: a CUDA binary would also have to load libtorch_cuda.so,
//! which rustc's `--as-needed` linking drops (not done here).
//!
//! # Speed
//! `ipp bench net` (crate `ipp-bench`) times three cases with this network and in PyTorch
//! (`tools/bench_erfnet.py`, same net and shapes), alternating rounds in one run. Both
//! engines use channels-last f32 unless bf16 is asked for. Tests pin libtorch to one thread
//! per test process.
//!
//! Measured on the 2-core dev machine (AVX-512), best round's median of 7 (ms), shared with
//! other builds (a loaded round shows up 3-20x slower; the table keeps the best round):
//!
//! | threads, layout | fwd 8x3x128² MC | fwd 1x3x400² | train step bs8 128² |
//! |---|---|---|---|
//! | 2, channels-last: ours / PyTorch | 79.1 / 97.1 (0.82) | 94.2 / 95.4 (0.99) | 313 / 314 (1.00) |
//! | 1, channels-last: ours / PyTorch | 135 / 174 (0.78) | 167 / 180 (0.93) | 521 / 546 (0.95) |
//! | 1, NCHW: ours / PyTorch | 158 / 253 (0.62) | 213 / 315 (0.68) | 832 / 854 (0.97) |
//!
//! # Precision
//! `network.precision: bf16` runs every forward pass under libtorch's autocast
//! ([`Autocast`], switched through `csrc/autocast.cpp` because tch 0.26 wraps only the CUDA
//! switch): convolutions in bf16 on bf16 copies of the f32 weights, f32 logits out, so the
//! loss, softmax, BatchNorm statistics and AdamW's master weights stay f32, as PyTorch's
//! `torch.autocast("cpu", torch.bfloat16)`.
//!
//! # Differences from the reference
//! - MC dropout keeps every BatchNorm layer in eval mode (the reference's name matching
//!   flips some into train mode).
//! - MI is clamped at 0 (rounding can make it slightly negative); it is not normalised.
//! - Validation mIoU during training uses one deterministic pass (dropout off), not T samples.
//! - `num_batches_tracked` is counted per training forward, as PyTorch does; it is stored
//!   as float inside the network and as int64 in checkpoints.

mod checkpoint;
mod config;
mod data;
mod error;
mod net;
mod precision;
mod pytorch;
mod segmenter;
mod train;
mod uncertainty;

pub use checkpoint::{
    ARCHITECTURE_KEY, load_checkpoint, load_for_finetuning, read_architecture, save_checkpoint,
};
pub use config::{
    Architecture, Augmentation, Backend, DeviceChoice, DropoutVariant, NetworkConfig,
    TrainingConfig,
};
pub use error::{Result, SegError};
pub use net::{ErfNet, Mode};
pub use precision::{Autocast, Precision, cpu_has_native_bf16};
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
