//! Bayesian ERFNet on libtorch (through `tch` 0.26 / PyTorch 2.13): the segmentation
//! network of the system, with MC-dropout or ensemble inference behind [`ipp_core::Segmenter`],
//! training (pretraining and fine-tuning), safetensors checkpoints with PyTorch
//! `state_dict` names, and a speed benchmark against PyTorch. It is the only crate that
//! depends on `tch`.
//!
//! # Use
//! - [`NetworkConfig`] is the `network` config section (architecture, T, device,
//!   precision, threads); [`BayesianSegmenter::from_config`] builds the network from it
//!   (or loads `path_to_checkpoint`), and [`Segmenter::segment`](ipp_core::Segmenter::segment)
//!   turns an RGB image into the `K x H x W` mean probabilities and the `H x W` BALD
//!   mutual information of T dropout samples, or of the members of a deep ensemble
//!   (`network.ensemble_model`).
//! - [`pretrain`] trains a fresh network, [`finetune`] retrains a checkpoint (a fresh
//!   output layer when the class count differs), both with a [`TrainingConfig`] and
//!   keeping the weights of the best validation mIoU; [`finetune_network`] retrains the
//!   configured network or every ensemble member; [`evaluate`] scores a test set
//!   through `ipp-metrics`. A [`TrainingSet`] may add pseudo-labelled images to the
//!   human-labelled ones: every batch then takes a fixed share of each
//!   ([`TrainingConfig::pseudo_batch_size`], the semi-supervised successor's 2 of 8) and
//!   the loss pools all their labelled pixels alike; the pseudo targets may be smoothed
//!   uniformly ([`TrainingConfig::pseudo_label_smoothing`]) and, pixel by pixel, by the
//!   uncertainty of each pseudo label ([`TrainingConfig::pseudo_uncertainty_smoothing`]
//!   with [`TrainingSet::pseudo_uncertainty`]).
//! - [`save_checkpoint`] / [`load_checkpoint`] read and write safetensors files that
//!   `tools/erfnet_roundtrip.py` loads into a PyTorch ERFNet.
//! - [`import_lightning_checkpoint`] converts the reference's released PyTorch
//!   Lightning `.ckpt` weights (`state_dict` keys prefixed `model.`) into such a file
//!   with `tools/ckpt_to_safetensors.py` (unpickling needs torch) and loads it to check.
//!   The tensor names are those of `tools/erfnet_torch.py`, which follows
//!   bayesian_erfnet's module tree, so they are assumed to match the reference's; any
//!   missing, unexpected or misshaped tensor is refused with its name.
//!
//! # The network
//! GELU activations, BatchNorm eps 1e-3, Dropout2d, the reference's four dropout
//! placements ([`DropoutVariant`]); 2,063,411 parameters for K = 7 at width 1.0. The input
//! is the RGB image scaled to [0, 1] with no mean/std normalisation. MC dropout samples
//! only the dropout layers (BatchNorm stays in eval) and batches the T samples; with
//! T = 1 (one deterministic pass) the uncertainty is the predictive entropy.
//!
//! # libtorch and devices
//! `scripts/torch-env.sh` makes `.venv` with PyPI's `torch==2.13.0` (the version `tch`
//! 0.26 is built for). Its CPU mode (the default without an NVIDIA GPU) skips the ~3.5 GB
//! of nvidia-* wheels: libtorch's CPU library needs only libcudart and libcupti, Rust links
//! libtorch_cpu alone, and the other CUDA libraries that Python's `import torch` opens are
//! tiny stubs (`tools/cuda_stubs.py`). On a machine with an NVIDIA GPU, or with
//! `TORCH_ENV_MODE=full`, it installs the complete CUDA build. `.cargo/config.toml` sets
//! `LIBTORCH` and an rpath, so plain `cargo build/test/run` work without `LD_LIBRARY_PATH`
//! (a `RUSTFLAGS` variable replaces that rpath: extend it instead).
//!
//! The code is device-generic: `network.device` ([`DeviceChoice`]: `auto`, `cpu`, `cuda`)
//! selects the libtorch device every network, training and inference of this crate runs
//! on. libtorch sees a GPU only with the CUDA build, the NVIDIA driver, and
//! `libtorch_cuda.so` loaded: rustc's `--as-needed` linking drops that library from every
//! binary because nothing references it directly, so [`cuda::is_available`] loads it at
//! run time. Every binary, test and example therefore uses a GPU where one is visible;
//! the tests in `tests/cuda.rs` run there and skip, saying so, where none is.
//!
//! # Speed
//! `ipp bench net` (crate `ipp-bench`) times three cases with this network and in PyTorch
//! (`tools/bench_erfnet.py`, same net and shapes), alternating rounds in one run. Both
//! engines use channels-last f32 unless bf16 is asked for. Tests pin libtorch to one thread
//! per test process.
//! The measured figures, with machine, date and command, are in `docs/PERFORMANCE.md`.
//!
//! # Precision
//! `network.precision: bf16` runs every forward pass under libtorch's autocast
//! ([`Autocast`], switched through `csrc/autocast.cpp` because tch 0.26 wraps only the CUDA
//! switch): convolutions in bf16 on bf16 copies of the f32 weights, f32 logits out, so the
//! loss, softmax, BatchNorm statistics and AdamW's master weights stay f32, as PyTorch's
//! `torch.autocast("cpu", torch.bfloat16)`.
//!
//! # Differences from the reference
//! - MC dropout keeps every BatchNorm layer in eval mode. The reference picks the layers to
//!   put into train mode by name, which includes BatchNorm for its `bayesian_erfnet` model
//!   class (whose encoder name also matches) and only the Dropout2d layers for the `erfnet`
//!   class of the paper's config.
//! - A single deterministic pass (T = 1) reports the predictive entropy as its uncertainty,
//!   our choice: the reference returns the MI, which is then 0.
//! - Training and inference use the images at their own size; the reference resizes its
//!   training, validation and test images to 344 px wide but infers at 400 px in missions,
//!   and transposes mission images before inference (a quirk not copied).
//! - Active-learning retraining uses the paper's weight decay `(1 - p) / (2 N)`
//!   ([`TrainingConfig::for_active_learning`]); the IROS code restores `N = 1` from the
//!   pretraining checkpoint and so uses 0.25 in every retraining.
//! - The pseudo labels' uncertainty-aware label smoothing clamps the uncertainty to
//!   `[0, 1]` and spreads it over the K classes, so every target sums to 1
//!   ([`TrainingConfig::pseudo_uncertainty_smoothing`]); the reference adds the unclamped
//!   MI to every class.
//! - MI is clamped at 0 (rounding can make it slightly negative); it is not normalised.
//! - Validation mIoU during training uses one deterministic pass (dropout off), not T samples.
//! - `num_batches_tracked` is counted per training forward, as PyTorch does; it is stored
//!   as float inside the network and as int64 in checkpoints.
//! - Ensemble members fine-tuned from one checkpoint ([`FinetuneFrom::Checkpoint`]) always
//!   get a fresh output layer; the T-RO members get one because their checkpoint has 20
//!   Cityscapes classes. Encoder features
//!   ([`ipp_core::Segmenter::set_features`]) are the mean over the MC samples or members,
//!   as the T-RO code averages them.

mod activation;
pub mod allocator;
mod checkpoint;
mod config;
pub mod cuda;
mod data;
mod error;
mod net;
mod optim;
mod precision;
mod pytorch;
mod segmenter;
mod shim;
mod train;
mod uncertainty;

pub use checkpoint::{
    ARCHITECTURE_KEY, OutputLayer, load_checkpoint, load_for_finetuning, member_path,
    read_architecture, save_checkpoint,
};
pub use config::{
    Architecture, Augmentation, Backend, DeviceChoice, DropoutVariant, NetworkConfig,
    TrainingConfig, max_num_threads,
};
pub use error::{Result, SegError};
pub use net::{ErfNet, Mode};
pub use optim::AdamW;
pub use precision::{Autocast, Precision, cpu_has_native_bf16};
pub use pytorch::{
    ImportedCheckpoint, LightningImport, TORCH_VERSION, check_torch, import_lightning_checkpoint,
    tools_dir, venv_python,
};
pub use segmenter::{BayesianSegmenter, Evaluation, evaluate};
/// libtorch's device type, re-exported so callers need no `tch` dependency.
pub use tch::Device;
pub use train::{
    EpochStats, FinetuneFrom, TrainReport, TrainingSet, finetune, finetune_network, pretrain, train,
};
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
