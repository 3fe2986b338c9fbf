use crate::{Precision, Result};
use ipp_core::ConfigError;
use ipp_core::config_error::{at_least, ensure};

use serde::{Deserialize, Serialize};
use std::path::PathBuf;

/// Where the dropout layers sit (the reference's `epistemic_version`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum DropoutVariant {
    /// Encoder: p/10 in the 64-channel blocks, p in both 128-channel groups; decoder none.
    Standard,
    /// Second 128-channel encoder group and the 64-channel decoder blocks.
    Center,
    /// Only the last 16-channel decoder block, right before the classifier.
    Classifier,
    /// Every non-bottleneck block (the paper's choice with p = 0.5).
    #[default]
    All,
}

impl DropoutVariant {
    /// Every variant, in the reference's order.
    pub const ALL: [Self; 4] = [Self::Standard, Self::Center, Self::Classifier, Self::All];

    /// The configuration name (`epistemic_version` value), as serde spells it.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::Standard => "standard",
            Self::Center => "center",
            Self::Classifier => "classifier",
            Self::All => "all",
        }
    }

    /// Dropout probabilities `[enc64, enc128 group 1, group 2, dec64, dec16 #1, dec16 #2]`.
    #[must_use]
    pub fn probabilities(self, p: f64) -> [f64; 6] {
        match self {
            Self::Standard => [p / 10.0, p, p, 0.0, 0.0, 0.0],
            Self::Center => [0.0, 0.0, p, p, 0.0, 0.0],
            Self::Classifier => [0.0, 0.0, 0.0, 0.0, 0.0, p],
            Self::All => [p; 6],
        }
    }
}

/// What fixes the network's tensors: stored in every checkpoint's metadata.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Architecture {
    /// Output classes K, the ignore class included (7 for Potsdam).
    pub num_classes: usize,
    /// Dropout placement.
    pub epistemic_version: DropoutVariant,
    /// Dropout probability p.
    pub dropout_prob: f64,
    /// Channel multiplier on ERFNet's 16/64/128 channels (1.0 = the paper's network).
    pub width_multiplier: f64,
}

impl Default for Architecture {
    fn default() -> Self {
        Self {
            num_classes: 7,
            epistemic_version: DropoutVariant::All,
            dropout_prob: 0.5,
            width_multiplier: 1.0,
        }
    }
}

impl Architecture {
    /// Channels of the three ERFNet stages `[16, 64, 128] * width`, rounded, at least 4.
    #[must_use]
    pub fn channels(&self) -> [i64; 3] {
        [16.0, 64.0, 128.0].map(|c: f64| ((c * self.width_multiplier).round() as i64).max(4))
    }

    /// Checks the class count, dropout and width; keys as in the `network` section.
    pub fn validate(&self) -> Result<(), ConfigError> {
        ensure(
            (2..=255).contains(&self.num_classes),
            "num_classes",
            self.num_classes,
            "must lie in 2..=255 (labels are u8)",
        )?;
        ensure(
            (0.0..1.0).contains(&self.dropout_prob),
            "dropout_prob",
            self.dropout_prob,
            "must lie in [0, 1)",
        )?;
        ensure(
            self.width_multiplier > 0.0 && self.width_multiplier <= 4.0,
            "width_multiplier",
            self.width_multiplier,
            "must lie in (0, 4]",
        )?;
        let [c1, c2, c3] = self.channels();
        // Each downsampler concatenates a conv branch of out-in channels with the pooled input.
        ensure(
            3 < c1 && c1 < c2 && c2 < c3,
            "width_multiplier",
            self.width_multiplier,
            "gives stage channels that do not grow",
        )
    }
}

/// The most intra-op threads a network may be given: 4 x this machine's logical CPUs. More
/// only oversubscribes the cores, and a count like 100,000 exhausts the process's thread
/// limit inside the thread pools, which then abort.
#[must_use]
pub fn max_num_threads() -> usize {
    4 * std::thread::available_parallelism().map_or(1, std::num::NonZero::get)
}

/// The network as the system uses it (YAML section `network`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct NetworkConfig {
    /// Output classes K including the ignore class 0.
    pub num_classes: usize,
    /// Dropout placement: standard, center, classifier or all (alias `dropout_variant`).
    #[serde(alias = "dropout_variant")]
    pub epistemic_version: DropoutVariant,
    /// Dropout probability p.
    pub dropout_prob: f64,
    /// Channel multiplier (1.0 = paper; the demo scale uses a narrower net).
    pub width_multiplier: f64,
    /// MC-dropout samples T per image; 1 = a deterministic pass with entropy as uncertainty.
    pub num_mc_epistemic: usize,
    /// MC samples per forward pass: T samples run as ceil(T / this) batches to bound memory.
    pub mc_batch_size: usize,
    /// Checkpoint to start from (safetensors written by this crate or converted from PyTorch).
    pub path_to_checkpoint: Option<PathBuf>,
    /// libtorch intra-op threads; unset = libtorch's default (all cores).
    pub num_threads: Option<usize>,
    /// Run convolutions in channels-last (NHWC) memory layout: faster on x86 CPUs.
    pub channels_last: bool,
    /// Where the network runs: `auto` (CUDA when libtorch sees a GPU, else CPU), `cpu` or `cuda`.
    pub device: DeviceChoice,
    /// Arithmetic of the forward passes: `f32`, `bf16` (autocast) or `auto` (the default:
    /// bf16 where the device computes it natively, else f32).
    pub precision: Precision,
    /// A deep ensemble instead of MC dropout (T-RO): `num_models` networks fine-tuned from
    /// the same checkpoint, each with a fresh output layer and its own data order, run
    /// deterministically; their spread gives the mutual information.
    pub ensemble_model: bool,
    /// Members of the ensemble (at least 2; read only with `ensemble_model`).
    pub num_models: usize,
}

/// Where and how a network computes: fixed when it is built or loaded.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Backend {
    /// Where tensors live and kernels run.
    pub device: tch::Device,
    /// NHWC convolutions (faster on x86 CPUs).
    pub channels_last: bool,
    /// Forward passes under bf16 autocast.
    pub bf16: bool,
}

impl Backend {
    /// CPU, channels-last, f32.
    #[must_use]
    pub fn cpu() -> Self {
        Self {
            device: tch::Device::Cpu,
            channels_last: true,
            bf16: false,
        }
    }

    /// CPU, NCHW, f32.
    #[must_use]
    pub fn nchw_cpu() -> Self {
        Self {
            channels_last: false,
            ..Self::cpu()
        }
    }
}

/// `network.device`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum DeviceChoice {
    /// The first GPU when libtorch sees one, else the CPU.
    #[default]
    Auto,
    /// The CPU.
    Cpu,
    /// The first CUDA GPU (`cuda:0`); an error where none is visible.
    Cuda,
}

impl DeviceChoice {
    /// The libtorch device; `cuda` without a visible GPU is an error. A GPU is only
    /// visible with the full CUDA install (`TORCH_ENV_MODE=full scripts/torch-env.sh`) and
    /// an NVIDIA driver ([`crate::cuda`]); otherwise `auto` answers CPU.
    pub fn resolve(self) -> Result<tch::Device> {
        match self {
            Self::Cpu => Ok(tch::Device::Cpu),
            Self::Auto => Ok(crate::cuda::device_if_available()),
            Self::Cuda if crate::cuda::is_available() => Ok(tch::Device::Cuda(0)),
            Self::Cuda => Err(ConfigError::new(
                "network.device",
                self,
                "libtorch sees no CUDA device (CPU install, or no GPU): use auto or cpu",
            )
            .into()),
        }
    }
}

impl Default for NetworkConfig {
    fn default() -> Self {
        let arch = Architecture::default();
        Self {
            num_classes: arch.num_classes,
            epistemic_version: arch.epistemic_version,
            dropout_prob: arch.dropout_prob,
            width_multiplier: arch.width_multiplier,
            num_mc_epistemic: 50,
            mc_batch_size: 10,
            path_to_checkpoint: None,
            num_threads: None,
            channels_last: true,
            device: DeviceChoice::Auto,
            precision: Precision::Auto,
            ensemble_model: false,
            num_models: 3,
        }
    }
}

impl NetworkConfig {
    /// The network's shape: classes, dropout variant and probability, width.
    #[must_use]
    pub fn architecture(&self) -> Architecture {
        Architecture {
            num_classes: self.num_classes,
            epistemic_version: self.epistemic_version,
            dropout_prob: self.dropout_prob,
            width_multiplier: self.width_multiplier,
        }
    }

    /// The libtorch device of `device` ([`DeviceChoice::resolve`]).
    pub fn device(&self) -> Result<tch::Device> {
        self.device.resolve()
    }

    /// The resolved device, layout and precision.
    pub fn backend(&self) -> Result<Backend> {
        let device = self.device()?;
        Ok(Backend {
            device,
            channels_last: self.channels_last,
            bf16: self.precision.uses_bf16(device),
        })
    }

    /// Sets libtorch's intra-op thread count when `num_threads` is given (process-wide).
    pub fn apply_num_threads(&self) {
        if let Some(n) = self.num_threads {
            tch::set_num_threads(i32::try_from(n).unwrap_or(i32::MAX));
        }
    }

    /// Applies `num_threads` and, when it is unset, records the count libtorch chose.
    /// Results on the CPU depend on it (parallel reductions split and round
    /// differently), so a run's saved configuration and the pretraining cache name it.
    pub fn pin_num_threads(&mut self) {
        self.apply_num_threads();
        if self.num_threads.is_none() {
            self.num_threads = usize::try_from(tch::get_num_threads()).ok();
        }
    }

    /// Checks every value; keys are relative to the section.
    pub fn validate(&self) -> Result<(), ConfigError> {
        self.architecture().validate()?;
        at_least("num_mc_epistemic", self.num_mc_epistemic, 1)?;
        at_least("mc_batch_size", self.mc_batch_size, 1)?;
        if self.ensemble_model {
            at_least("num_models", self.num_models, 2)?;
        }
        ensure(
            self.num_threads != Some(0),
            "num_threads",
            0,
            "must be at least 1 or unset",
        )?;
        let most = max_num_threads();
        match self.num_threads {
            Some(n) if n > most => Err(ConfigError::new(
                "num_threads",
                n,
                format!("must be at most {most}, 4 x this machine's logical CPUs"),
            )),
            _ => Ok(()),
        }
    }
}

/// `pseudo_batch_size` of the semi-supervised reference: 2 of its 8 images per batch.
const DEFAULT_PSEUDO_BATCH_SIZE: usize = 2;

// serde's `skip_serializing_if` passes a reference.
fn is_default_pseudo_batch_size(n: &usize) -> bool {
    *n == DEFAULT_PSEUDO_BATCH_SIZE
}

fn is_zero(x: &f64) -> bool {
    *x == 0.0
}

fn is_false(b: &bool) -> bool {
    !*b
}

/// Training hyper-parameters (YAML section `train`; reference key names).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TrainingConfig {
    /// AdamW peak learning rate (the reference: constant 1e-4; see `warmup_steps` and
    /// `plateau_lr_factor` for the optional schedule).
    pub lr: f64,
    /// AdamW decoupled weight decay; active learning uses `(1 - p) / (2 N)`, see
    /// [`TrainingConfig::active_learning_weight_decay`].
    pub weight_decay: f64,
    /// Images per optimiser step.
    pub batch_size: usize,
    /// Images per forward pass of the validation after every epoch. Eval mode makes each
    /// image's output independent of its batch, so this only sets the speed: at the demo's
    /// 96 px a batch of 32 validates 150 images in about 0.4 s against 0.9 s at 8, a sixth
    /// of every epoch (docs/PERFORMANCE.md).
    pub val_batch_size: usize,
    /// Upper bound on epochs (the reference trains 500 and keeps the best).
    pub max_epoch: usize,
    /// Stop after this many epochs without a better validation mIoU (reference: 500 = never
    /// before `max_epoch`). Ignored when `patience_steps` is set.
    pub patience: usize,
    /// Stop once this many optimiser steps have passed since the best validation mIoU: a
    /// plateau rule that means the same for 17 and for 170 labelled images, unlike epochs.
    /// Checked after every epoch. Unset = epoch `patience`.
    pub patience_steps: Option<usize>,
    /// Linear learning-rate warm-up from `lr / warmup_steps` to `lr` over the first steps
    /// (0 = none, as the reference). Fine-tuning a pretrained net with a large `lr` is less
    /// likely to wreck its features in the first steps.
    pub warmup_steps: usize,
    /// Multiply the learning rate by this factor whenever `plateau_lr_patience_steps` steps
    /// pass without a better validation mIoU (1 = constant, as the reference).
    pub plateau_lr_factor: f64,
    /// Steps without improvement before each learning-rate cut.
    pub plateau_lr_patience_steps: usize,
    /// Random transforms of each training image and its label (identically): `none` (the
    /// reference), `flips` (horizontal and vertical) or `dihedral` (flips and 90-degree
    /// rotations, the eight symmetries of a square; square images only). An aerial image
    /// has no preferred orientation, so every transform is another valid sample.
    pub augmentation: Augmentation,
    /// An epoch draws at least this many images (the shuffled set repeated), so a small
    /// labelled set gets as many optimiser steps per epoch as a set of this size. 0 = one
    /// pass, as the reference; its 500 epochs train any set to convergence, a short CPU
    /// schedule does not (without it, a 17-image mission gets 45 steps in 15 epochs).
    pub min_epoch_images: usize,
    /// Shuffle the training set every epoch.
    pub train_shuffle: bool,
    /// Pseudo-labelled images in each batch of `batch_size` when the training set has
    /// pseudo labels ([`crate::TrainingSet::pseudo`]); the other `batch_size -
    /// pseudo_batch_size` are human-labelled. The semi-supervised reference draws 2 of 8
    /// (its two loaders), so the scarce human labels keep most of every step however
    /// many pseudo labels a mission adds. Ignored without pseudo labels, where every
    /// image of a batch is human-labelled; with them it must lie in `1..batch_size`,
    /// which [`TrainingConfig::validate_mixed`] and the training check. Serialized only
    /// when not 2, so configurations and cache keys written before the key existed stay
    /// byte-identical.
    #[serde(skip_serializing_if = "is_default_pseudo_batch_size")]
    pub pseudo_batch_size: usize,
    /// Label smoothing `e` of the pseudo-labelled pixels only (the reference's
    /// `uniform_label_smoothing`): their target is `(1 - e) onehot + e / K` over the K
    /// classes, so a wrong pseudo label pulls the network less than a human one. The
    /// reference adds `e` to every class, `(1 - e) onehot + e`, whose targets sum to
    /// `1 + (K - 1) e`; we use standard label smoothing, whose targets sum to 1: the same
    /// `e` therefore gives a different loss than the reference's. Human pixels keep their
    /// one-hot target. In `[0, 1)`; 0 (the default) turns it off and is not serialized,
    /// so older configurations and cache keys stay byte-identical.
    #[serde(skip_serializing_if = "is_zero")]
    pub pseudo_label_smoothing: f64,
    /// Smooth each pseudo-labelled pixel further by its own pseudo-label uncertainty `u`
    /// ([`crate::TrainingSet::pseudo_uncertainty`], the MI of the map that gave the
    /// label), the reference's `uncertainty_aware_label_smoothing`: the more uncertain the
    /// pseudo label, the closer its target is to uniform. With `w = clamp(u, 0, 1)` and
    /// `t1 = (1 - e) onehot + e / K` the target of `pseudo_label_smoothing`, the target is
    /// `t2 = (1 - w) t1 + w / K`, so the pixel's loss is `(1 - w) [(1 - e) nll + e
    /// mean_k(-log p_k)] + w mean_k(-log p_k)`. The reference computes `(1 - u) t1 + u`,
    /// which we fix twice: it adds `u` to every class, so its targets no longer sum to 1
    /// (we spread `w` over the K classes, `w / K` each, and targets sum to 1); and it
    /// takes the MI unclamped, which reaches `ln K` (1.95 for 7 classes), so `1 - u` turns
    /// negative for `u > 1` and pushes the network away from the pseudo label (we clamp
    /// `u` to `[0, 1]`: from `u = 1` on the target is uniform). Human pixels are never
    /// touched. Read only when the training set has pseudo labels, which then need one
    /// uncertainty map each; off (the default) leaves the maps unread and the training
    /// exactly as without this key, which is then not serialized, so older configurations
    /// and cache keys stay byte-identical.
    #[serde(skip_serializing_if = "is_false")]
    pub pseudo_uncertainty_smoothing: bool,
    /// Label ignored by the loss and the validation mIoU (Potsdam's boundary class).
    pub ignore_index: u8,
    /// Seeds weight init, shuffling and dropout masks.
    pub seed: u64,
    /// Draw a progress bar with loss and mIoU on a terminal.
    pub progress: bool,
}

impl Default for TrainingConfig {
    fn default() -> Self {
        Self {
            lr: 1e-4,
            weight_decay: 1e-3,
            batch_size: 8,
            val_batch_size: 32,
            max_epoch: 500,
            patience: 500,
            patience_steps: None,
            warmup_steps: 0,
            plateau_lr_factor: 1.0,
            plateau_lr_patience_steps: 0,
            augmentation: Augmentation::None,
            min_epoch_images: 0,
            train_shuffle: true,
            pseudo_batch_size: DEFAULT_PSEUDO_BATCH_SIZE,
            pseudo_label_smoothing: 0.0,
            pseudo_uncertainty_smoothing: false,
            ignore_index: 0,
            seed: 0,
            progress: true,
        }
    }
}

impl TrainingConfig {
    /// This schedule with its progress bar only where `shown` allows it (a command's
    /// `--quiet`). The bar changes nothing the training computes, so cache keys take
    /// `with_progress(false)`.
    #[must_use]
    pub fn with_progress(&self, shown: bool) -> Self {
        Self {
            progress: self.progress && shown,
            ..self.clone()
        }
    }

    /// The paper's weight decay for active-learning retraining: `(1 - p) / (2 N)` for
    /// dropout probability `p` and `N` labelled images. (The IROS code restores `N = 1`
    /// from the pretraining checkpoint, so every retraining there uses `(1 - p) / 2`.)
    #[must_use]
    pub fn active_learning_weight_decay(dropout_prob: f64, num_labelled: usize) -> f64 {
        (1.0 - dropout_prob) / (2.0 * num_labelled.max(1) as f64)
    }

    /// This schedule as active-learning retraining runs it: the weight decay replaced by
    /// [`Self::active_learning_weight_decay`].
    #[must_use]
    pub fn for_active_learning(&self, dropout_prob: f64, num_labelled: usize) -> Self {
        Self {
            weight_decay: Self::active_learning_weight_decay(dropout_prob, num_labelled),
            ..self.clone()
        }
    }

    /// Checks every value; keys are relative to the section.
    pub fn validate(&self) -> Result<(), ConfigError> {
        // AdamW's step is about `lr` per weight whatever the gradient's scale: at 1
        // and above every weight jumps by its own size each step and the run ends
        // in NaN after its first retraining; the schedules here use 1e-4 to 1e-3.
        ensure(
            self.lr > 0.0 && self.lr <= 1.0,
            "lr",
            self.lr,
            "must lie in (0, 1] (AdamW moves each weight by about lr per step; typical: 1e-4 to 1e-3)",
        )?;
        // Decoupled decay multiplies every weight by 1 - lr * weight_decay per step.
        ensure(
            self.weight_decay >= 0.0
                && self.weight_decay.is_finite()
                && self.lr * self.weight_decay < 1.0,
            "weight_decay",
            self.weight_decay,
            "must be non-negative with lr x weight_decay below 1 (each step scales the weights by 1 - lr x weight_decay)",
        )?;
        at_least("batch_size", self.batch_size, 1)?;
        at_least("val_batch_size", self.val_batch_size, 1)?;
        at_least("max_epoch", self.max_epoch, 1)?;
        ensure(
            self.patience_steps != Some(0),
            "patience_steps",
            0,
            "must be at least 1 or unset",
        )?;
        ensure(
            self.plateau_lr_factor > 0.0 && self.plateau_lr_factor <= 1.0,
            "plateau_lr_factor",
            self.plateau_lr_factor,
            "must lie in (0, 1] (1 = constant learning rate)",
        )?;
        ensure(
            self.plateau_lr_factor == 1.0 || self.plateau_lr_patience_steps > 0,
            "plateau_lr_patience_steps",
            0,
            "must be at least 1 when plateau_lr_factor < 1",
        )?;
        at_least("pseudo_batch_size", self.pseudo_batch_size, 1)?;
        ensure(
            (0.0..1.0).contains(&self.pseudo_label_smoothing),
            "pseudo_label_smoothing",
            self.pseudo_label_smoothing,
            "must lie in [0, 1) (0 = one-hot pseudo labels)",
        )
    }

    /// [`Self::validate`], and the split of every batch between human and pseudo labels
    /// that a training set with pseudo labels needs: `pseudo_batch_size` below
    /// `batch_size`, leaving at least one human-labelled image per batch. `validate`
    /// cannot ask this, as the default split (2 pseudo) does not fit the small batches
    /// that trainings without pseudo labels may use.
    pub fn validate_mixed(&self) -> Result<(), ConfigError> {
        self.validate()?;
        if self.pseudo_batch_size < self.batch_size {
            return Ok(());
        }
        Err(ConfigError::new(
            "pseudo_batch_size",
            self.pseudo_batch_size,
            format!(
                "must be below batch_size {} with pseudo labels: every batch keeps a human-labelled image",
                self.batch_size
            ),
        ))
    }
}

/// `training.augmentation`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Augmentation {
    /// The images as they are.
    #[default]
    None,
    /// Horizontal and vertical flips (4 transforms, any image shape).
    Flips,
    /// Flips and 90-degree rotations (8 transforms; needs square images).
    Dihedral,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn variants_place_dropout_as_the_reference() {
        assert_eq!(
            DropoutVariant::Standard.probabilities(0.5),
            [0.05, 0.5, 0.5, 0.0, 0.0, 0.0]
        );
        assert_eq!(
            DropoutVariant::Center.probabilities(0.5),
            [0.0, 0.0, 0.5, 0.5, 0.0, 0.0]
        );
        assert_eq!(
            DropoutVariant::Classifier.probabilities(0.5),
            [0.0, 0.0, 0.0, 0.0, 0.0, 0.5]
        );
        assert_eq!(DropoutVariant::All.probabilities(0.2), [0.2; 6]);
    }

    #[test]
    fn variant_names_are_the_config_spellings() {
        for v in DropoutVariant::ALL {
            assert_eq!(serde_yaml_ng::to_string(&v).unwrap().trim(), v.name());
        }
    }

    #[test]
    fn yaml_keys_defaults_and_unknown_keys() {
        let cfg: NetworkConfig =
            serde_yaml_ng::from_str("dropout_variant: standard\nnum_mc_epistemic: 20\n").unwrap();
        assert_eq!(cfg.epistemic_version, DropoutVariant::Standard);
        assert_eq!(cfg.num_mc_epistemic, 20);
        assert_eq!(cfg.dropout_prob, 0.5);
        let err = serde_yaml_ng::from_str::<NetworkConfig>("num_mc_epistemc: 20\n").unwrap_err();
        assert!(err.to_string().contains("num_mc_epistemc"), "{err}");
        let err = serde_yaml_ng::from_str::<TrainingConfig>("lr: 1\nepochs: 3\n").unwrap_err();
        assert!(err.to_string().contains("epochs"), "{err}");
    }

    #[test]
    fn validation_names_the_bad_key() {
        let cfg = NetworkConfig {
            dropout_prob: 1.0,
            ..NetworkConfig::default()
        };
        assert!(
            cfg.validate()
                .unwrap_err()
                .to_string()
                .contains("dropout_prob")
        );
        let cfg = NetworkConfig {
            width_multiplier: 0.05,
            ..NetworkConfig::default()
        };
        assert!(
            cfg.validate()
                .unwrap_err()
                .to_string()
                .contains("width_multiplier")
        );
        let cfg = TrainingConfig {
            batch_size: 0,
            ..TrainingConfig::default()
        };
        assert!(
            cfg.validate()
                .unwrap_err()
                .to_string()
                .contains("batch_size")
        );
        let cfg = TrainingConfig {
            val_batch_size: 0,
            ..TrainingConfig::default()
        };
        assert!(
            cfg.validate()
                .unwrap_err()
                .to_string()
                .contains("val_batch_size = 0")
        );
        for (lr, weight_decay, says) in [
            (1e30, 0.0, "lr = 1e30"),
            (0.0, 0.0, "lr = 0"),
            (0.5, 2.0, "weight_decay = 2"),
        ] {
            let cfg = TrainingConfig {
                lr,
                weight_decay,
                ..TrainingConfig::default()
            };
            let err = cfg.validate().unwrap_err().to_string();
            assert!(err.contains(says), "{err}");
        }
        NetworkConfig::default().validate().unwrap();
        TrainingConfig::default().validate().unwrap();
    }

    /// The serialized schedule is hashed into cache keys and compared on resumes: the
    /// pseudo-label keys appear only when set, so older serializations are unchanged.
    #[test]
    fn pseudo_label_keys_serialize_only_when_set() {
        let default = TrainingConfig::default();
        for text in [
            serde_yaml_ng::to_string(&default).unwrap(),
            serde_json::to_string(&default).unwrap(),
        ] {
            assert!(!text.contains("pseudo"), "{text}");
        }
        let set = TrainingConfig {
            pseudo_batch_size: 3,
            pseudo_label_smoothing: 0.1,
            pseudo_uncertainty_smoothing: true,
            ..TrainingConfig::default()
        };
        let text = serde_yaml_ng::to_string(&set).unwrap();
        assert!(
            text.contains("pseudo_batch_size: 3")
                && text.contains("pseudo_label_smoothing: 0.1")
                && text.contains("pseudo_uncertainty_smoothing: true"),
            "{text}"
        );
        assert_eq!(
            serde_yaml_ng::from_str::<TrainingConfig>(&text).unwrap(),
            set
        );
        let json = serde_json::to_string(&set).unwrap();
        assert!(
            json.contains(r#""pseudo_uncertainty_smoothing":true"#),
            "{json}"
        );
        assert_eq!(serde_json::from_str::<TrainingConfig>(&json).unwrap(), set);
        // Each key alone: the others stay out.
        let only_uncertainty = TrainingConfig {
            pseudo_uncertainty_smoothing: true,
            ..TrainingConfig::default()
        };
        let text = serde_yaml_ng::to_string(&only_uncertainty).unwrap();
        assert_eq!(text.matches("pseudo").count(), 1, "{text}");
        let back: TrainingConfig =
            serde_json::from_str(&serde_json::to_string(&default).unwrap()).unwrap();
        assert_eq!(back, default);
    }

    #[test]
    fn pseudo_label_settings_are_validated() {
        for (pseudo_batch_size, pseudo_label_smoothing, says) in [
            (0, 0.0, "pseudo_batch_size = 0"),
            (2, 1.0, "pseudo_label_smoothing = 1"),
            (2, -0.1, "pseudo_label_smoothing = -0.1"),
            (2, f64::NAN, "pseudo_label_smoothing = NaN"),
        ] {
            let cfg = TrainingConfig {
                pseudo_batch_size,
                pseudo_label_smoothing,
                ..TrainingConfig::default()
            };
            let err = cfg.validate().unwrap_err().to_string();
            assert!(err.contains(says), "{err}");
            assert!(cfg.validate_mixed().is_err());
        }
        // The split only matters with pseudo labels: a batch of 2 is fine without them.
        let small = TrainingConfig {
            batch_size: 2,
            ..TrainingConfig::default()
        };
        small.validate().unwrap();
        for batch_size in [1, 2] {
            let cfg = TrainingConfig {
                batch_size,
                ..TrainingConfig::default()
            };
            let err = cfg.validate_mixed().unwrap_err().to_string();
            assert!(
                err.contains("pseudo_batch_size = 2")
                    && err.contains(&format!("below batch_size {batch_size}")),
                "{err}"
            );
        }
        let cfg = TrainingConfig {
            batch_size: 3,
            pseudo_label_smoothing: 0.5,
            ..TrainingConfig::default()
        };
        cfg.validate_mixed().unwrap();
        TrainingConfig::default().validate_mixed().unwrap();
    }

    #[test]
    fn widths_and_active_learning_decay() {
        let arch = Architecture {
            width_multiplier: 0.25,
            ..Architecture::default()
        };
        assert_eq!(arch.channels(), [4, 16, 32]);
        assert_eq!(Architecture::default().channels(), [16, 64, 128]);
        assert_eq!(TrainingConfig::active_learning_weight_decay(0.5, 10), 0.025);
        let al = TrainingConfig::default().for_active_learning(0.5, 10);
        assert_eq!(
            (al.weight_decay, al.lr),
            (0.025, TrainingConfig::default().lr)
        );
    }
}

#[cfg(test)]
mod device_tests {
    use super::*;

    #[test]
    fn device_choice_follows_what_libtorch_sees() {
        let mut cfg = NetworkConfig {
            device: DeviceChoice::Cpu,
            ..NetworkConfig::default()
        };
        assert_eq!(cfg.device().unwrap(), tch::Device::Cpu);
        cfg.device = DeviceChoice::Auto;
        assert_eq!(cfg.device().unwrap(), crate::cuda::device_if_available());
        cfg.device = DeviceChoice::Cuda;
        match cfg.device() {
            Ok(d) => assert!(crate::cuda::is_available() && d == tch::Device::Cuda(0)),
            Err(e) => {
                assert!(!crate::cuda::is_available());
                assert!(e.to_string().contains("device"), "{e}");
            }
        }
        let yaml: NetworkConfig = serde_yaml_ng::from_str("device: cuda").unwrap();
        assert_eq!(yaml.device, DeviceChoice::Cuda);
        assert!(serde_yaml_ng::from_str::<NetworkConfig>("device: tpu").is_err());
    }
}
