//! Supervised training: cross-entropy ignoring the boundary class, AdamW, shuffled
//! mini-batches, best weights by validation mIoU (the reference's recipe), plus what a short
//! CPU schedule needs to converge: early stopping on a validation plateau counted in optimiser
//! steps, learning-rate warm-up and cuts on a plateau, and flip/rotation augmentation.
//! With pseudo labels every batch mixes human- and pseudo-labelled images in a fixed split,
//! as the semi-supervised successor (RA-L 2024) draws from its two loaders, and their
//! targets may be smoothed, uniformly and by each pixel's pseudo-label uncertainty.

use crate::data::{check_pairs, image_u8, label_tensor, to_unit_float};
use crate::net::Mode;
use crate::{
    AdamW, Architecture, Augmentation, Backend, BayesianSegmenter, ErfNet, NetworkConfig,
    OutputLayer, Result, SegError, TrainingConfig, checkpoint, member_path,
};
use image::{GrayImage, RgbImage};
use indicatif::{ProgressBar, ProgressStyle};
use ipp_core::ConfigError;
use ipp_metrics::ConfusionMatrix;
use ndarray::Array2;
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use std::path::Path;
use std::time::Instant;
use tch::{Device, Kind, Reduction, Tensor};

/// One epoch's figures.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EpochStats {
    /// 1-based.
    pub epoch: usize,
    /// Mean cross-entropy over the epoch's batches.
    pub train_loss: f64,
    /// mIoU of a deterministic pass over the validation set (`NaN` without one).
    pub val_miou: f64,
    /// Learning rate of the epoch's last step.
    #[serde(default)]
    pub lr: f64,
    /// Wall seconds of the epoch's optimiser steps and of its validation pass: what a
    /// schedule's cost scales with (training images, validation images).
    #[serde(default)]
    pub train_s: f64,
    /// Wall seconds of the epoch's validation pass.
    #[serde(default)]
    pub validation_s: f64,
}

/// What a training run did; the network ends with the weights of `best_epoch`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrainReport {
    /// Every epoch run, in order.
    pub epochs: Vec<EpochStats>,
    /// Epoch whose weights were kept (the last one without a validation set).
    pub best_epoch: usize,
    /// Validation mIoU of the kept epoch (`NaN` without a validation set).
    pub best_val_miou: f64,
    /// True when the plateau rule (`patience` or `patience_steps`) stopped the run before
    /// `max_epoch`: the run converged rather than hit the cap.
    pub stopped_early: bool,
    /// Optimiser steps taken.
    #[serde(default)]
    pub steps: usize,
    /// Optimiser steps taken when the kept weights were validated.
    #[serde(default)]
    pub best_step: usize,
}

/// The labelled images a training draws its batches from, kept apart by who labelled
/// them: the semi-supervised reference fills a fixed share of every batch from each
/// (`TrainingConfig::pseudo_batch_size`), so that the many pseudo labels a mission can
/// add do not crowd out the few human ones, and smooths only the pseudo targets
/// (`TrainingConfig::pseudo_label_smoothing`, and per pixel by `pseudo_uncertainty` with
/// `TrainingConfig::pseudo_uncertainty_smoothing`), which may be wrong.
#[derive(Debug, Clone, Copy)]
pub struct TrainingSet<'a> {
    /// Images with human (or ground-truth) labels: every batch draws from them, and a
    /// training needs at least one.
    pub human: &'a [(RgbImage, GrayImage)],
    /// Images labelled by the network's own confident predictions (unlabelled pixels at
    /// the ignore class), of the human images' size; may be empty, and then the training
    /// is the supervised one, batch for batch.
    pub pseudo: &'a [(RgbImage, GrayImage)],
    /// Each pseudo-labelled pixel's uncertainty, one `H x W` map (rows, columns) per
    /// image of `pseudo` in the same order: the uncertainty (MI) of the prediction the
    /// pseudo label was taken from. The pseudo labels are the network's own and may be
    /// wrong, more likely where it was uncertain, so with
    /// `TrainingConfig::pseudo_uncertainty_smoothing` each pseudo pixel's target is
    /// smoothed towards uniform by its value clamped to `[0, 1]`: an uncertain pseudo
    /// label pulls the network less. Read only with that option and pseudo labels (then
    /// one map per pseudo image, of the images' size, or the training refuses);
    /// otherwise ignored, and may be empty.
    pub pseudo_uncertainty: &'a [Array2<f32>],
}

impl<'a> TrainingSet<'a> {
    /// Human labels only: the supervised training of the IROS and T-RO systems.
    #[must_use]
    pub fn labelled(pairs: &'a [(RgbImage, GrayImage)]) -> Self {
        Self {
            human: pairs,
            pseudo: &[],
            pseudo_uncertainty: &[],
        }
    }
}

/// A dataset stacked once: uint8 images `N x 3 x H x W` and labels `N x H x W`, and for
/// pseudo labels under `pseudo_uncertainty_smoothing` their f32 uncertainties `N x H x W`.
struct Stacked {
    images: Tensor,
    labels: Tensor,
    uncertainty: Option<Tensor>,
}

impl Stacked {
    fn new(pairs: &[(RgbImage, GrayImage)], num_classes: usize) -> Result<Self> {
        let images = pairs
            .iter()
            .map(|(i, _)| image_u8(i))
            .collect::<Result<Vec<_>>>()?;
        let labels = pairs
            .iter()
            .map(|(_, l)| {
                label_tensor(l, num_classes)?
                    .f_to_kind(Kind::Uint8)
                    .map_err(Into::into)
            })
            .collect::<Result<Vec<_>>>()?;
        Ok(Self {
            images: Tensor::f_stack(&images, 0)?,
            labels: Tensor::f_stack(&labels, 0)?,
            uncertainty: None,
        })
    }

    /// This set with the uncertainty maps `maps` of its images, checked to be one per
    /// image, each of the images' size (`what` names the set in the errors).
    fn with_uncertainty(mut self, maps: &[Array2<f32>], what: &str) -> Result<Self> {
        let size = self.labels.size();
        let (n, h, w) = (size[0], size[1], size[2]);
        if maps.len() as i64 != n {
            return Err(SegError::Shape {
                what: format!("pseudo-label uncertainty maps of the {what} (one per image)"),
                expected: vec![n],
                actual: vec![maps.len() as i64],
            });
        }
        let mut flat = Vec::with_capacity(maps.len() * (h * w) as usize);
        for (i, map) in maps.iter().enumerate() {
            let (rows, cols) = map.dim();
            if (rows as i64, cols as i64) != (h, w) {
                return Err(SegError::Shape {
                    what: format!(
                        "pseudo-label uncertainty map #{i} of the {what} (height, width)"
                    ),
                    expected: vec![h, w],
                    actual: vec![rows as i64, cols as i64],
                });
            }
            flat.extend(map.iter().copied());
        }
        self.uncertainty = Some(Tensor::f_from_slice(&flat)?.f_reshape([n, h, w])?);
        Ok(self)
    }

    fn len(&self) -> i64 {
        self.images.size()[0]
    }

    /// Float images and int64 labels of the rows `idx`, on `device`.
    fn batch(&self, idx: &Tensor, device: Device) -> Result<(Tensor, Tensor)> {
        let x = to_unit_float(&self.images.f_index_select(0, idx)?)?.f_to_device(device)?;
        let y = self
            .labels
            .f_index_select(0, idx)?
            .f_to_kind(Kind::Int64)?
            .f_to_device(device)?;
        Ok((x, y))
    }

    /// The uncertainties of the rows `idx` on `device`, where the set has them.
    fn uncertainty(&self, idx: &Tensor, device: Device) -> Result<Option<Tensor>> {
        self.uncertainty
            .as_ref()
            .map(|u| Ok(u.f_index_select(0, idx)?.f_to_device(device)?))
            .transpose()
    }
}

/// Trains `net` in place on the human and pseudo labels of `train`, validating on `val`
/// after every epoch, and leaves it with the best weights by validation mIoU (ignore class
/// excluded).
///
/// Without pseudo labels an epoch is one pass over the human labels in batches of
/// `batch_size` (repeated up to `min_epoch_images`). With them, every step takes
/// `batch_size - pseudo_batch_size` human and `pseudo_batch_size` pseudo-labelled images;
/// an epoch lasts until the human labels (or `min_epoch_images`) are used up, as without
/// pseudo labels, and the pseudo-labelled images run through shuffled passes of their own
/// that carry over from epoch to epoch. So validation comes every `min_epoch_images`
/// images and the plateau rule counts the same validations whatever the size of the
/// pseudo set (the reference, Lightning's `max_size_cycle`, stretches each epoch to the
/// longer set, at demo scale about 5 times by the last mission, with as many times fewer
/// validations).
/// The loss pools the labelled pixels of both: each weighs the same, whoever labelled it.
/// With `pseudo_uncertainty_smoothing`, `train.pseudo_uncertainty` must hold one map per
/// pseudo-labelled image, of the images' size ([`SegError::Shape`] otherwise); each map
/// follows its image through the batches and their augmentation pixel for pixel.
pub fn train(
    net: &mut ErfNet,
    train: &TrainingSet<'_>,
    val: &[(RgbImage, GrayImage)],
    cfg: &TrainingConfig,
) -> Result<TrainReport> {
    cfg.validate()?;
    let dims = check_pairs(train.human, "training set")?;
    check_augmentation(cfg.augmentation, train.human)?;
    let mixed = !train.pseudo.is_empty();
    if mixed {
        cfg.validate_mixed()?;
        let what = "pseudo-labelled training set";
        let pseudo_dims = check_pairs(train.pseudo, what)?;
        if pseudo_dims != dims {
            return Err(SegError::Shape {
                what: format!("{what} image #0 (width, height), against the human-labelled set"),
                expected: vec![i64::from(dims.0), i64::from(dims.1)],
                actual: vec![i64::from(pseudo_dims.0), i64::from(pseudo_dims.1)],
            });
        }
        check_augmentation(cfg.augmentation, train.pseudo)?;
    }
    let smooth_by_uncertainty = mixed && cfg.pseudo_uncertainty_smoothing;
    if !val.is_empty() {
        check_pairs(val, "validation set")?;
    }
    let k = net.num_classes();
    if usize::from(cfg.ignore_index) >= k {
        return Err(ConfigError::new(
            "ignore_index",
            cfg.ignore_index,
            format!("must be a class index of the {k}-class network"),
        )
        .into());
    }
    tch::manual_seed(cfg.seed as i64);
    let human_set = Stacked::new(train.human, k)?;
    let pseudo_set = if mixed {
        let set = Stacked::new(train.pseudo, k)?;
        Some(if smooth_by_uncertainty {
            set.with_uncertainty(train.pseudo_uncertainty, "pseudo-labelled training set")?
        } else {
            set
        })
    } else {
        None
    };
    let val_set = if val.is_empty() {
        None
    } else {
        Some(Stacked::new(val, k)?)
    };
    let device = net.device();
    let mut opt = AdamW::new(net.var_store(), cfg.lr, cfg.weight_decay)?;

    let (batches, human, pseudo) = loaders(&human_set, pseudo_set.as_ref(), cfg);
    let mut pseudo_cycle = pseudo
        .as_ref()
        .map(|p| Cycle::new(p.set.len(), cfg.train_shuffle));
    let bar = progress_bar(cfg, batches as u64);
    let mut report = TrainReport {
        epochs: Vec::new(),
        best_epoch: 0,
        best_val_miou: f64::NEG_INFINITY,
        stopped_early: false,
        steps: 0,
        best_step: 0,
    };
    let mut lr = LrSchedule::new(cfg);
    let mut best: Option<HashMap<String, Tensor>> = None;
    for epoch in 1..=cfg.max_epoch {
        bar.reset();
        // Human order first, then pseudo: without pseudo labels the generator is drawn
        // exactly as before they existed.
        let human_order = human.order(cfg)?;
        let pseudo_order = pseudo
            .as_ref()
            .zip(pseudo_cycle.as_mut())
            .map(|(p, cycle)| cycle.take(p.len))
            .transpose()?;
        let (mut loss_sum, mut loss_batches) = (0.0, 0);
        let epoch_start = Instant::now();
        for b in 0..batches {
            let pseudo_step = pseudo.as_ref().zip(pseudo_order.as_ref());
            let (x, y, u) = step_batch(
                (&human, &human_order),
                pseudo_step,
                b,
                device,
                cfg.augmentation,
            )?;
            bar.inc(1);
            if !bool::try_from(y.f_ne(i64::from(cfg.ignore_index))?.f_any()?)? {
                continue; // every pixel ignored: no gradient, and the mean would be NaN
            }
            let logits = net.forward(&x, Mode::Train)?;
            let loss = if let Some(p) = &pseudo {
                pooled_loss(
                    &logits,
                    &y,
                    p.rows,
                    cfg.pseudo_label_smoothing,
                    u.as_ref(),
                    i64::from(cfg.ignore_index),
                )?
            } else {
                logits.f_cross_entropy_loss::<Tensor>(
                    &y,
                    None,
                    Reduction::Mean,
                    i64::from(cfg.ignore_index),
                    0.0,
                )?
            };
            opt.set_lr(lr.at(report.steps));
            opt.zero_grad()?;
            loss.f_backward()?;
            opt.step()?;
            report.steps += 1;
            loss_sum += loss.f_double_value(&[])?;
            loss_batches += 1;
            bar.set_message(format!(
                "epoch {epoch}/{} loss {:.4} best val mIoU {:.3} (epoch {}), plateau {}",
                cfg.max_epoch,
                loss_sum / f64::from(loss_batches),
                report.best_val_miou.max(0.0),
                report.best_epoch,
                plateau_progress(cfg, &report, epoch),
            ));
        }
        let train_s = epoch_start.elapsed().as_secs_f64();
        let validation_start = Instant::now();
        let val_miou = match &val_set {
            Some(v) => validation_miou(net, v, cfg)?,
            None => f64::NAN,
        };
        let validation_s = validation_start.elapsed().as_secs_f64();
        report.epochs.push(EpochStats {
            epoch,
            train_loss: if loss_batches == 0 {
                f64::NAN
            } else {
                loss_sum / f64::from(loss_batches)
            },
            val_miou,
            lr: lr.at(report.steps.saturating_sub(1)),
            train_s,
            validation_s,
        });
        if cfg.progress && bar.is_hidden() {
            // No terminal (a log file, a Slurm job): a plain line per epoch instead.
            eprintln!(
                "epoch {epoch}/{}: loss {:.4}, validation mIoU {:.3} (best {:.3}, epoch {}), {:.0} s",
                cfg.max_epoch,
                loss_sum / f64::from(loss_batches.max(1)),
                val_miou,
                val_miou.max(report.best_val_miou).max(0.0),
                if val_miou > report.best_val_miou {
                    epoch
                } else {
                    report.best_epoch
                },
                train_s + validation_s,
            );
        }
        if val_set.is_none() || val_miou > report.best_val_miou {
            report.best_epoch = epoch;
            report.best_step = report.steps;
            report.best_val_miou = val_miou;
            lr.improved(report.steps);
            if val_set.is_some() {
                best = Some(snapshot(net)?);
            }
        } else if on_plateau(cfg, &report, epoch) {
            report.stopped_early = epoch < cfg.max_epoch;
            break;
        } else {
            lr.no_improvement(report.steps);
        }
    }
    bar.finish_and_clear();
    if let Some(best) = best {
        restore(net, &best)?;
    }
    Ok(report)
}

/// One source of every batch's rows: `rows` of each step from `set`, `len` rows an epoch.
struct Loader<'s> {
    set: &'s Stacked,
    rows: i64,
    len: i64,
}

impl Loader<'_> {
    /// The epoch's row order ([`epoch_order`]).
    fn order(&self, cfg: &TrainingConfig) -> Result<Tensor> {
        epoch_order(self.set.len(), self.len, cfg.train_shuffle)
    }

    /// Step `step`'s images, labels and (where the set has them) uncertainties on
    /// `device`, from the epoch's `order`.
    fn batch(
        &self,
        order: &Tensor,
        step: i64,
        device: Device,
    ) -> Result<(Tensor, Tensor, Option<Tensor>)> {
        let start = step * self.rows;
        let idx = order.f_narrow(0, start, self.rows.min(self.len - start))?;
        let (x, y) = self.set.batch(&idx, device)?;
        Ok((x, y, self.set.uncertainty(&idx, device)?))
    }
}

/// Step `step`'s batch from the loaders and their epoch orders: the human rows, then the
/// pseudo rows, augmented together. Where the pseudo set has uncertainties, also those
/// of the pseudo rows (`pseudo rows x H x W`): they ride through the augmentation as a
/// map of the whole batch, zero on the human rows, flipped and transposed with the labels
/// (exact, and drawing nothing more from the generator), and are cut back to the pseudo
/// rows after it.
fn step_batch(
    (human, human_order): (&Loader<'_>, &Tensor),
    pseudo: Option<(&Loader<'_>, &Tensor)>,
    step: i64,
    device: Device,
    kind: Augmentation,
) -> Result<(Tensor, Tensor, Option<Tensor>)> {
    let (mut x, mut y, _) = human.batch(human_order, step, device)?;
    let mut uncertainty = None;
    if let Some((p, order)) = pseudo {
        let (xp, yp, up) = p.batch(order, step, device)?;
        if let Some(up) = up {
            let size = y.size();
            let zeros = Tensor::f_zeros(&size, (Kind::Float, device))?;
            uncertainty = Some((size[0], Tensor::f_cat(&[zeros, up], 0)?));
        }
        (x, y) = (Tensor::f_cat(&[x, xp], 0)?, Tensor::f_cat(&[y, yp], 0)?);
    }
    let (x, y, u) = augment(&x, &y, uncertainty.as_ref().map(|(_, u)| u), kind)?;
    let u = match (u, uncertainty) {
        (Some(u), Some((human_rows, _))) => {
            let rows = u.size()[0];
            Some(u.f_narrow(0, human_rows, rows - human_rows)?)
        }
        _ => None,
    };
    Ok((x, y, u))
}

/// Optimiser steps per epoch and the human and pseudo loaders they draw from. Without
/// pseudo labels: one loader of `batch_size` rows over at least `min_epoch_images` rows,
/// its last batch possibly short. With them: `batch_size - pseudo_batch_size` human and
/// `pseudo_batch_size` pseudo rows a step, enough steps for the human set (or
/// `min_epoch_images`), every batch full because a short human set repeats and the pseudo
/// rows come from a [`Cycle`].
fn loaders<'s>(
    human: &'s Stacked,
    pseudo: Option<&'s Stacked>,
    cfg: &TrainingConfig,
) -> (i64, Loader<'s>, Option<Loader<'s>>) {
    let bs = cfg.batch_size as i64;
    let min_images = cfg.min_epoch_images as i64;
    let Some(pseudo) = pseudo else {
        let len = human.len().max(min_images);
        let loader = Loader {
            set: human,
            rows: bs,
            len,
        };
        return (div_ceil(len, bs), loader, None);
    };
    let pb = cfg.pseudo_batch_size as i64;
    let hb = bs - pb;
    let steps = div_ceil(human.len(), hb).max(div_ceil(min_images, bs));
    let loader = |set, rows| Loader {
        set,
        rows,
        len: steps * rows,
    };
    (steps, loader(human, hb), Some(loader(pseudo, pb)))
}

fn div_ceil(a: i64, b: i64) -> i64 {
    (a + b - 1) / b
}

/// The mean cross-entropy over the labelled pixels of a mixed batch (logits `B x K x H x W`,
/// labels `B x H x W`), whose last `pseudo_rows` images carry pseudo labels: every pixel not
/// at `ignore` weighs the same, the reference's `sum(loss * mask) / sum(mask)` over the
/// concatenated batch. A pseudo pixel's target is smoothed, `(1 - e) onehot + e / K`, so its
/// loss is `(1 - e) nll + e mean_k(-log p_k)`. With the pseudo rows' uncertainties
/// `uncertainty` (`pseudo_rows x H x W`), each pseudo pixel's target is smoothed further by
/// `w = clamp(u, 0, 1)` to `(1 - w) t + w / K`, so its loss is `(1 - w) [(1 - e) nll + e
/// mean_k(-log p_k)] + w mean_k(-log p_k)`.
fn pooled_loss(
    logits: &Tensor,
    labels: &Tensor,
    pseudo_rows: i64,
    smoothing: f64,
    uncertainty: Option<&Tensor>,
    ignore: i64,
) -> Result<Tensor> {
    let log_p = logits.f_log_softmax(1, Kind::Float)?;
    let nll = log_p
        .f_gather(1, &labels.f_unsqueeze(1)?, false)?
        .f_squeeze_dim(1)?
        .f_neg()?;
    let per_pixel = if pseudo_rows > 0 && (smoothing > 0.0 || uncertainty.is_some()) {
        let human_rows = labels.size()[0] - pseudo_rows;
        let uniform = log_p
            .f_narrow(0, human_rows, pseudo_rows)?
            .f_mean_dim(1, false, Kind::Float)?
            .f_neg()?;
        let mut pseudo = nll.f_narrow(0, human_rows, pseudo_rows)?;
        if smoothing > 0.0 {
            pseudo = pseudo
                .f_mul_scalar(1.0 - smoothing)?
                .f_add(&uniform.f_mul_scalar(smoothing)?)?;
        }
        if let Some(u) = uncertainty {
            let w = u.f_clamp(0.0, 1.0)?;
            pseudo = pseudo
                .f_mul(&w.f_neg()?.f_add_scalar(1.0)?)?
                .f_add(&uniform.f_mul(&w)?)?;
        }
        Tensor::f_cat(&[nll.f_narrow(0, 0, human_rows)?, pseudo], 0)?
    } else {
        nll
    };
    // Selecting, not multiplying by the mask: an ignored pixel's loss never enters, even
    // where it is infinite.
    Ok(per_pixel
        .f_masked_select(&labels.f_ne(ignore)?)?
        .f_mean(Kind::Float)?)
}

/// How far the run is into the plateau that stops it, in the rule's own unit.
fn plateau_progress(cfg: &TrainingConfig, report: &TrainReport, epoch: usize) -> String {
    match cfg.patience_steps {
        Some(patience) => format!("{}/{patience} steps", report.steps - report.best_step),
        None => format!(
            "{}/{} epochs",
            (epoch - 1).saturating_sub(report.best_epoch),
            cfg.patience
        ),
    }
}

/// The stopping rule after an epoch without a better validation mIoU.
fn on_plateau(cfg: &TrainingConfig, report: &TrainReport, epoch: usize) -> bool {
    match cfg.patience_steps {
        Some(patience) => report.steps - report.best_step >= patience,
        None => epoch - report.best_epoch >= cfg.patience,
    }
}

/// Learning rate per optimiser step: linear warm-up, then `lr` times `plateau_lr_factor`
/// for every `plateau_lr_patience_steps` steps spent without a better validation mIoU.
#[derive(Debug, Clone)]
struct LrSchedule {
    peak: f64,
    warmup_steps: usize,
    factor: f64,
    patience_steps: usize,
    scale: f64,
    /// Step of the last improvement or the last cut.
    since: usize,
}

impl LrSchedule {
    fn new(cfg: &TrainingConfig) -> Self {
        Self {
            peak: cfg.lr,
            warmup_steps: cfg.warmup_steps,
            factor: cfg.plateau_lr_factor,
            patience_steps: cfg.plateau_lr_patience_steps,
            scale: 1.0,
            since: 0,
        }
    }

    /// The rate of 0-based step `step`.
    fn at(&self, step: usize) -> f64 {
        let warmup = if step < self.warmup_steps {
            (step + 1) as f64 / self.warmup_steps as f64
        } else {
            1.0
        };
        self.peak * self.scale * warmup
    }

    fn improved(&mut self, steps: usize) {
        self.since = steps;
    }

    fn no_improvement(&mut self, steps: usize) {
        if self.factor < 1.0 && steps - self.since >= self.patience_steps {
            self.scale *= self.factor;
            self.since = steps;
        }
    }
}

/// Dihedral augmentation rotates by 90 degrees, which only a square image survives.
fn check_augmentation(kind: Augmentation, train: &[(RgbImage, GrayImage)]) -> Result<()> {
    match train
        .iter()
        .find(|(image, _)| image.width() != image.height())
    {
        Some((image, _)) if kind == Augmentation::Dihedral => Err(ConfigError::new(
            "augmentation",
            kind,
            format!(
                "90-degree rotations need square images, not {}x{} px: use flips",
                image.width(),
                image.height()
            ),
        )
        .into()),
        _ => Ok(()),
    }
}

/// One random symmetry per image, applied to the image `B x 3 x H x W`, its label
/// `B x H x W` and, where given, its per-pixel map `u` (`B x H x W`) alike: bit 0 flips the
/// columns, bit 1 the rows, bit 2 transposes (the three generate the eight symmetries of a
/// square; `Flips` draws from the first four). The draws do not depend on `u`.
fn augment(
    x: &Tensor,
    y: &Tensor,
    u: Option<&Tensor>,
    kind: Augmentation,
) -> Result<(Tensor, Tensor, Option<Tensor>)> {
    let choices = match kind {
        Augmentation::None => {
            return Ok((
                x.shallow_clone(),
                y.shallow_clone(),
                u.map(Tensor::shallow_clone),
            ));
        }
        Augmentation::Flips => 4,
        Augmentation::Dihedral => 8,
    };
    let size = x.size();
    let codes = Vec::<i64>::try_from(Tensor::f_randint(
        choices,
        [size[0]],
        (Kind::Int64, Device::Cpu),
    )?)?;
    let (mut xs, mut ys, mut us) = (Vec::new(), Vec::new(), Vec::new());
    for (i, code) in codes.into_iter().enumerate() {
        let (mut xi, mut yi) = (x.f_select(0, i as i64)?, y.f_select(0, i as i64)?);
        let mut ui = u.map(|u| u.f_select(0, i as i64)).transpose()?;
        if code & 1 != 0 {
            (xi, yi) = (xi.f_flip([-1])?, yi.f_flip([-1])?);
            ui = ui.map(|u| u.f_flip([-1])).transpose()?;
        }
        if code & 2 != 0 {
            (xi, yi) = (xi.f_flip([-2])?, yi.f_flip([-2])?);
            ui = ui.map(|u| u.f_flip([-2])).transpose()?;
        }
        if code & 4 != 0 {
            (xi, yi) = (xi.f_transpose(-1, -2)?, yi.f_transpose(-1, -2)?);
            ui = ui.map(|u| u.f_transpose(-1, -2)).transpose()?;
        }
        xs.push(xi);
        ys.push(yi);
        us.extend(ui);
    }
    let u = if u.is_some() {
        Some(Tensor::f_stack(&us, 0)?)
    } else {
        None
    };
    Ok((Tensor::f_stack(&xs, 0)?, Tensor::f_stack(&ys, 0)?, u))
}

/// The `len` row indices of one epoch over `n` rows: whole passes (each its own
/// permutation when shuffling) concatenated and cut to `len`.
fn epoch_order(n: i64, len: i64, shuffle: bool) -> Result<Tensor> {
    let passes = (len + n - 1) / n;
    let pass = || {
        if shuffle {
            Tensor::f_randperm(n, (Kind::Int64, Device::Cpu))
        } else {
            Tensor::f_arange(n, (Kind::Int64, Device::Cpu))
        }
    };
    let order = (0..passes)
        .map(|_| pass())
        .collect::<std::result::Result<Vec<_>, _>>()?;
    Ok(Tensor::f_cat(&order, 0)?.f_narrow(0, 0, len)?)
}

/// Row indices of a set in passes that run on across epochs: each pass a fresh
/// permutation when shuffling (in order otherwise), the next begun only when one is used up,
/// so every row comes once per pass however the draws are cut.
struct Cycle {
    n: i64,
    shuffle: bool,
    pass: Vec<i64>,
    /// Where the current pass goes on.
    next: usize,
}

impl Cycle {
    fn new(n: i64, shuffle: bool) -> Self {
        Self {
            n,
            shuffle,
            pass: Vec::new(),
            next: 0,
        }
    }

    /// The next `len` indices (none of an empty set).
    fn take(&mut self, len: i64) -> Result<Tensor> {
        let len = usize::try_from(len).unwrap_or(0);
        let mut rows = Vec::with_capacity(len);
        while rows.len() < len && self.n > 0 {
            if self.next == self.pass.len() {
                self.pass = Vec::try_from(epoch_order(self.n, self.n, self.shuffle)?)?;
                self.next = 0;
            }
            let end = self.pass.len().min(self.next + len - rows.len());
            rows.extend_from_slice(&self.pass[self.next..end]);
            self.next = end;
        }
        Ok(Tensor::f_from_slice(&rows)?)
    }
}

/// Pretraining from scratch: a freshly initialised network (seeded by `cfg.seed`) on
/// `device`, trained on human labels only (the source world's ground truth).
pub fn pretrain(
    arch: Architecture,
    backend: &Backend,
    train_pairs: &[(RgbImage, GrayImage)],
    val: &[(RgbImage, GrayImage)],
    cfg: &TrainingConfig,
) -> Result<(ErfNet, TrainReport)> {
    tch::manual_seed(cfg.seed as i64);
    let mut net = ErfNet::new(arch, backend)?;
    let report = train(&mut net, &TrainingSet::labelled(train_pairs), val, cfg)?;
    Ok((net, report))
}

/// Fine-tuning from a checkpoint (a fresh output layer when the class count differs or
/// `output` asks for one).
pub fn finetune(
    checkpoint_path: &Path,
    arch: Architecture,
    backend: &Backend,
    output: OutputLayer,
    train_set: &TrainingSet<'_>,
    val: &[(RgbImage, GrayImage)],
    cfg: &TrainingConfig,
) -> Result<(ErfNet, TrainReport)> {
    tch::manual_seed(cfg.seed as i64);
    let mut net = checkpoint::load_for_finetuning(checkpoint_path, arch, backend, output)?;
    let report = train(&mut net, train_set, val, cfg)?;
    Ok((net, report))
}

/// The weights a fine-tuning ([`finetune_network`]) starts from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FinetuneFrom<'a> {
    /// One network's checkpoint, such as the pretrained one: every member of an ensemble
    /// starts from it with a fresh output layer.
    Checkpoint(&'a Path),
    /// A segmenter as [`BayesianSegmenter::save`] wrote it: every member of an ensemble
    /// continues from its own file, output layer included.
    Saved(&'a Path),
}

/// Fine-tunes the network `network` describes from `from` with `cfg`: one network, or
/// every member of an ensemble, member `m` with the seed `cfg.seed + m *
/// 0x9E37_79B9_7F4A_7C15` (its own data order, augmentation and, from a shared
/// checkpoint, output layer). Returns the segmenter and one report per network.
pub fn finetune_network(
    network: &NetworkConfig,
    from: FinetuneFrom<'_>,
    train_set: &TrainingSet<'_>,
    val: &[(RgbImage, GrayImage)],
    cfg: &TrainingConfig,
) -> Result<(BayesianSegmenter, Vec<TrainReport>)> {
    let backend = network.backend()?;
    if !network.ensemble_model {
        let (FinetuneFrom::Checkpoint(path) | FinetuneFrom::Saved(path)) = from;
        let (net, report) = finetune(
            path,
            network.architecture(),
            &backend,
            OutputLayer::FromCheckpoint,
            train_set,
            val,
            cfg,
        )?;
        let segmenter =
            BayesianSegmenter::new(net, network.num_mc_epistemic, network.mc_batch_size)?;
        return Ok((segmenter, vec![report]));
    }
    let mut members = Vec::with_capacity(network.num_models);
    let mut reports = Vec::with_capacity(network.num_models);
    for m in 0..network.num_models {
        let member_cfg = TrainingConfig {
            seed: cfg
                .seed
                .wrapping_add((m as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)),
            ..cfg.clone()
        };
        let (path, output) = match from {
            FinetuneFrom::Checkpoint(path) => (path.to_path_buf(), OutputLayer::Fresh),
            FinetuneFrom::Saved(path) => (member_path(path, m), OutputLayer::FromCheckpoint),
        };
        let (net, report) = finetune(
            &path,
            network.architecture(),
            &backend,
            output,
            train_set,
            val,
            &member_cfg,
        )?;
        members.push(net);
        reports.push(report);
    }
    Ok((BayesianSegmenter::ensemble(members)?, reports))
}

/// mIoU of the deterministic (eval-mode) pass, through ipp-metrics' confusion matrix.
fn validation_miou(net: &ErfNet, val: &Stacked, cfg: &TrainingConfig) -> Result<f64> {
    let mut cm = ConfusionMatrix::with_ignore_index(net.num_classes(), Some(cfg.ignore_index))?;
    let n = val.len();
    let bs = cfg.val_batch_size as i64;
    tch::no_grad(|| -> Result<()> {
        for start in (0..n).step_by(bs as usize) {
            let idx =
                Tensor::f_arange_start(start, (start + bs).min(n), (Kind::Int64, Device::Cpu))?;
            let (x, y) = val.batch(&idx, net.device())?;
            let pred = net.forward(&x, Mode::Eval)?.f_argmax(1, false)?;
            for (p, t) in to_u8_maps(&pred)?.iter().zip(&to_u8_maps(&y)?) {
                cm.add(t.view(), p.view())?;
            }
        }
        Ok(())
    })?;
    Ok(cm.mean_iou())
}

/// `B x H x W` int64 tensor -> B label maps.
fn to_u8_maps(t: &Tensor) -> Result<Vec<Array2<u8>>> {
    let size = t.size();
    let (h, w) = (size[1] as usize, size[2] as usize);
    let data = Vec::<u8>::try_from(
        t.f_to_kind(Kind::Uint8)?
            .f_to_device(Device::Cpu)?
            .f_flatten(0, -1)?,
    )?;
    Ok(data
        .chunks_exact(h * w)
        .map(|c| Array2::from_shape_vec((h, w), c.to_vec()).expect("chunk of h*w"))
        .collect())
}

fn snapshot(net: &ErfNet) -> Result<HashMap<String, Tensor>> {
    net.var_store()
        .variables()
        .into_iter()
        .map(|(k, v)| Ok((k, v.f_detach()?.copy())))
        .collect()
}

fn restore(net: &mut ErfNet, saved: &HashMap<String, Tensor>) -> Result<()> {
    tch::no_grad(|| {
        for (name, mut var) in net.var_store().variables() {
            var.f_copy_(&saved[&name])?;
        }
        Ok(())
    })
}

fn progress_bar(cfg: &TrainingConfig, len: u64) -> ProgressBar {
    if !cfg.progress {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::new(len);
    bar.set_style(
        ProgressStyle::with_template("{bar:30} {pos}/{len} batches {msg} [{elapsed}]")
            .expect("static template"),
    );
    bar
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{DropoutVariant, SegError};

    /// 16 x 16 px: columns left of `split` class 1 (dark), the rest class 2 (bright),
    /// top row ignored.
    fn toy_pair(split: u32) -> (RgbImage, GrayImage) {
        let img = RgbImage::from_fn(16, 16, |x, _| {
            if x < split {
                image::Rgb([20, 30, 40])
            } else {
                image::Rgb([230, 220, 210])
            }
        });
        let label = GrayImage::from_fn(16, 16, |x, y| {
            image::Luma([if y == 0 {
                0
            } else if x < split {
                1
            } else {
                2
            }])
        });
        (img, label)
    }

    /// `n` toy pairs with the edge at column 4, 8 or 12.
    fn toy_pairs(n: usize) -> Vec<(RgbImage, GrayImage)> {
        (0..n).map(|i| toy_pair(4 + (i as u32 % 3) * 4)).collect()
    }

    fn arch() -> Architecture {
        Architecture {
            num_classes: 3,
            width_multiplier: 0.25,
            dropout_prob: 0.1,
            epistemic_version: DropoutVariant::All,
        }
    }

    #[test]
    fn training_learns_a_toy_task_and_keeps_the_best_epoch() {
        let _torch = crate::torch_test_lock();
        let cfg = TrainingConfig {
            lr: 1e-2,
            batch_size: 2,
            max_epoch: 40,
            patience: 40,
            progress: false,
            ..TrainingConfig::default()
        };
        let pairs = toy_pairs(6);
        let (net, report) = pretrain(arch(), &Backend::cpu(), &pairs, &pairs[..3], &cfg).unwrap();
        assert_eq!(report.epochs.len(), 40);
        let best = report.epochs[report.best_epoch - 1].val_miou;
        assert_eq!(best, report.best_val_miou);
        assert!(report.epochs.iter().all(|e| e.val_miou <= best));
        // Chance is 0.25; over seeds 0-7 the best epoch scored 0.80-1.00, and the exact
        // figure moves with the last bits of any kernel (the GELU's moved seed 0 from 0.85 to
        // 0.80), so the bar sits below that spread.
        assert!(
            best > 0.7,
            "toy task should be learnt (chance: 0.25): {report:?}"
        );
        assert!(report.epochs.last().unwrap().train_loss < report.epochs[0].train_loss);
        // The network really holds the best epoch's weights.
        let val = Stacked::new(&pairs[..3], 3).unwrap();
        assert_eq!(validation_miou(&net, &val, &cfg).unwrap(), best);
        // The validation batch sets only the speed: one image at a time scores the same.
        let one_by_one = TrainingConfig {
            val_batch_size: 1,
            ..cfg
        };
        assert_eq!(validation_miou(&net, &val, &one_by_one).unwrap(), best);
    }

    /// 32 x 32 px: a grey ramp that turns from dark to bright over 8 columns around
    /// `edge`; class 1 left of `edge`, class 2 from it on.
    fn ramp_pair(edge: u32) -> (RgbImage, GrayImage) {
        let img = RgbImage::from_fn(32, 32, |x, _| {
            let t = ((x as f32 - edge as f32) / 8.0 + 0.5).clamp(0.0, 1.0);
            let v = (40.0 + 180.0 * t) as u8;
            image::Rgb([v, v, v])
        });
        let label = GrayImage::from_fn(32, 32, |x, _| image::Luma([if x < edge { 1 } else { 2 }]));
        (img, label)
    }

    /// The network's mistakes lie at the class edge, where the dropout masks disagree, so
    /// the mean MI of misclassified pixels exceeds that of correct ones: the uncertainty
    /// the planners steer by points at what the network gets wrong.
    #[test]
    fn mc_dropout_uncertainty_is_higher_on_misclassified_pixels() {
        let _torch = crate::torch_test_lock();
        tch::manual_seed(3);
        let cfg = TrainingConfig {
            lr: 1e-2,
            batch_size: 2,
            max_epoch: 30,
            patience: 30,
            progress: false,
            ..TrainingConfig::default()
        };
        let train: Vec<_> = (0..12).map(|i| ramp_pair(8 + (i % 6) * 3)).collect();
        let test: Vec<_> = [9, 13, 17, 21, 25].map(ramp_pair).into();
        let bayesian = Architecture {
            dropout_prob: 0.3,
            ..arch()
        };
        let (net, _) = pretrain(bayesian, &Backend::cpu(), &train, &test, &cfg).unwrap();
        let mut segmenter = crate::BayesianSegmenter::new(net, 16, 8).unwrap();
        let eval = crate::evaluate(&mut segmenter, &test, Some(0)).unwrap();
        assert!(
            eval.report.miou > 0.5 && eval.report.accuracy < 1.0,
            "the toy task is learnt, but not perfectly: {:?}",
            eval.report
        );
        // The margin is kept loose: kernels differ between libtorch releases, and with
        // libtorch 2.11 this toy run gives a ratio of 1.42.
        assert!(
            eval.mean_uncertainty_wrong > 1.25 * eval.mean_uncertainty_correct,
            "MI wrong {} vs correct {}",
            eval.mean_uncertainty_wrong,
            eval.mean_uncertainty_correct
        );
    }

    #[test]
    fn same_seed_same_run_and_patience_stops() {
        let _torch = crate::torch_test_lock();
        let cfg = TrainingConfig {
            lr: 1e-3,
            batch_size: 2,
            max_epoch: 3,
            progress: false,
            seed: 4,
            ..TrainingConfig::default()
        };
        let pairs = toy_pairs(4);
        let (_, a) = pretrain(arch(), &Backend::nchw_cpu(), &pairs, &pairs, &cfg).unwrap();
        let (_, b) = pretrain(arch(), &Backend::nchw_cpu(), &pairs, &pairs, &cfg).unwrap();
        // Everything but the wall times, which differ between identical runs.
        let figures = |mut r: TrainReport| {
            for e in &mut r.epochs {
                assert!(e.train_s > 0.0 && e.validation_s > 0.0, "{e:?}");
                (e.train_s, e.validation_s) = (0.0, 0.0);
            }
            r
        };
        assert_eq!(figures(a), figures(b));
        let stop = TrainingConfig {
            lr: 1e-12, // nothing changes, so nothing improves after epoch 1
            max_epoch: 10,
            patience: 2,
            ..cfg
        };
        let (_, r) = pretrain(arch(), &Backend::nchw_cpu(), &pairs, &pairs, &stop).unwrap();
        assert!(r.stopped_early);
        assert_eq!(r.epochs.len(), 3);
        assert_eq!(r.best_epoch, 1);
        assert_eq!(r.steps, 3 * 2, "4 images in batches of 2, 3 epochs");
    }

    #[test]
    fn an_ensemble_fine_tunes_diverse_members_that_save_and_load_together() {
        let _torch = crate::torch_test_lock();
        let cfg = TrainingConfig {
            lr: 1e-3,
            batch_size: 2,
            max_epoch: 2,
            progress: false,
            seed: 4,
            ..TrainingConfig::default()
        };
        let pairs = toy_pairs(4);
        let dir = tempfile::tempdir().unwrap();
        let pre = dir.path().join("pre.safetensors");
        let (net, _) = pretrain(arch(), &Backend::nchw_cpu(), &pairs, &pairs, &cfg).unwrap();
        checkpoint::save_checkpoint(&net, &pre).unwrap();
        let network = NetworkConfig {
            num_classes: 3,
            width_multiplier: 0.25,
            dropout_prob: 0.1,
            epistemic_version: DropoutVariant::All,
            channels_last: false,
            device: crate::DeviceChoice::Cpu,
            ensemble_model: true,
            num_models: 2,
            ..NetworkConfig::default()
        };
        let (mut seg, reports) = finetune_network(
            &network,
            FinetuneFrom::Checkpoint(&pre),
            &TrainingSet::labelled(&pairs),
            &pairs,
            &cfg,
        )
        .unwrap();
        assert_eq!(reports.len(), 2);
        assert_eq!(seg.members().len(), 2);
        assert!(seg.is_bayesian());
        let out = |s: &BayesianSegmenter| s.members()[1].var_store().variables();
        let o = "decoder.output_conv.weight";
        let (m0, m1) = (seg.members()[0].var_store().variables(), out(&seg));
        assert!(!m0[o].allclose(&m1[o], 0.0, 0.0, false), "members differ");
        let prediction = ipp_core::Segmenter::segment(&mut seg, &pairs[0].0).unwrap();
        assert!(
            prediction.uncertainty.iter().any(|&u| u > 0.0),
            "members disagree somewhere"
        );
        let saved = dir.path().join("mission_00.safetensors");
        seg.save(&saved).unwrap();
        assert!(dir.path().join("mission_00.member1.safetensors").exists());
        let mut back = BayesianSegmenter::load(&network, &saved).unwrap();
        assert_eq!(
            ipp_core::Segmenter::segment(&mut back, &pairs[0].0).unwrap(),
            prediction
        );
        // Continuing the saved ensemble: each member starts from its own file, output
        // layer included (a vanishing learning rate leaves the weights where they start).
        let still = TrainingConfig {
            lr: 1e-12,
            ..cfg.clone()
        };
        let (continued, _) = finetune_network(
            &network,
            FinetuneFrom::Saved(&saved),
            &TrainingSet::labelled(&pairs),
            &pairs,
            &still,
        )
        .unwrap();
        for m in 0..2 {
            let (was, now) = (
                seg.members()[m].var_store().variables(),
                continued.members()[m].var_store().variables(),
            );
            assert!(was[o].allclose(&now[o], 1e-5, 1e-6, false), "member {m}");
        }
        let lost = dir.path().join("lost.safetensors");
        std::fs::copy(&saved, &lost).unwrap();
        assert!(
            finetune_network(
                &network,
                FinetuneFrom::Saved(&lost),
                &TrainingSet::labelled(&pairs),
                &pairs,
                &still
            )
            .is_err(),
            "member 1 of a saved ensemble has no file beside `lost`"
        );
        let single = NetworkConfig {
            ensemble_model: false,
            ..network
        };
        let (seg, reports) = finetune_network(
            &single,
            FinetuneFrom::Checkpoint(&pre),
            &TrainingSet::labelled(&pairs),
            &pairs,
            &cfg,
        )
        .unwrap();
        assert_eq!((seg.members().len(), reports.len()), (1, 1));
    }

    #[test]
    fn small_sets_repeat_to_the_minimum_epoch_size() {
        let _torch = crate::torch_test_lock();
        let cfg = TrainingConfig {
            lr: 1e-3,
            batch_size: 2,
            max_epoch: 2,
            patience: 2,
            min_epoch_images: 7,
            progress: false,
            ..TrainingConfig::default()
        };
        let pairs = toy_pairs(3);
        let (_, r) = pretrain(arch(), &Backend::nchw_cpu(), &pairs, &pairs, &cfg).unwrap();
        assert_eq!(r.steps, 2 * 4, "7 draws per epoch in batches of 2");
        // Every image appears in every pass: the 7 draws hold each index at least twice.
        let order = epoch_order(3, 7, true).unwrap();
        let counts = order.bincount::<Tensor>(None, 3);
        assert_eq!(Vec::<i64>::try_from(&order).unwrap().len(), 7);
        assert!(
            Vec::<i64>::try_from(&counts)
                .unwrap()
                .iter()
                .all(|&c| c >= 2)
        );
        let plain = Vec::<i64>::try_from(&epoch_order(3, 7, false).unwrap()).unwrap();
        assert_eq!(plain, [0, 1, 2, 0, 1, 2, 0]);
    }

    #[test]
    fn plateau_in_steps_stops_training() {
        let _torch = crate::torch_test_lock();
        let cfg = TrainingConfig {
            lr: 1e-12, // only BatchNorm statistics move: improvements soon stop
            batch_size: 2,
            max_epoch: 50,
            patience: 1, // ignored: the step rule is set
            patience_steps: Some(5),
            progress: false,
            ..TrainingConfig::default()
        };
        let pairs = toy_pairs(4);
        let (_, r) = pretrain(arch(), &Backend::nchw_cpu(), &pairs, &pairs, &cfg).unwrap();
        // 2 steps per epoch: the first epoch end at least 5 steps after the best is 6 after.
        assert!(r.stopped_early, "{r:?}");
        assert_eq!(r.steps - r.best_step, 6, "{r:?}");
        assert_eq!(r.steps, 2 * r.epochs.len());
        assert_eq!(r.best_step, 2 * r.best_epoch);
    }

    #[test]
    fn progress_bar_counts_the_plateau_in_the_rules_unit() {
        let report = TrainReport {
            epochs: Vec::new(),
            best_epoch: 3,
            best_val_miou: 0.5,
            stopped_early: false,
            steps: 130,
            best_step: 75,
        };
        let steps = TrainingConfig {
            patience_steps: Some(200),
            ..TrainingConfig::default()
        };
        assert_eq!(plateau_progress(&steps, &report, 6), "55/200 steps");
        let epochs = TrainingConfig {
            patience: 5,
            ..TrainingConfig::default()
        };
        // In epoch 6, epochs 4 and 5 have ended without improving on epoch 3.
        assert_eq!(plateau_progress(&epochs, &report, 6), "2/5 epochs");
        assert_eq!(plateau_progress(&epochs, &report, 4), "0/5 epochs");
    }

    #[test]
    fn learning_rate_warms_up_and_is_cut_on_plateaus() {
        let cfg = TrainingConfig {
            lr: 1.0,
            warmup_steps: 4,
            plateau_lr_factor: 0.5,
            plateau_lr_patience_steps: 10,
            ..TrainingConfig::default()
        };
        let mut lr = LrSchedule::new(&cfg);
        let warm: Vec<f64> = (0..6).map(|s| lr.at(s)).collect();
        assert_eq!(warm, [0.25, 0.5, 0.75, 1.0, 1.0, 1.0]);
        lr.improved(20);
        lr.no_improvement(29);
        assert_eq!(lr.at(29), 1.0, "9 steps without improvement: no cut yet");
        lr.no_improvement(30);
        assert_eq!(lr.at(30), 0.5);
        lr.no_improvement(35);
        assert_eq!(lr.at(35), 0.5, "the patience restarts at each cut");
        lr.no_improvement(40);
        assert_eq!(lr.at(40), 0.25);
        lr.improved(41);
        lr.no_improvement(45);
        assert_eq!(lr.at(45), 0.25, "an improvement keeps the rate");
        let constant = LrSchedule::new(&TrainingConfig {
            lr: 0.1,
            ..TrainingConfig::default()
        });
        assert_eq!(constant.at(0), 0.1);
    }

    #[test]
    fn augmentation_moves_image_and_label_together() {
        let _torch = crate::torch_test_lock();
        tch::manual_seed(3);
        // Label = pixel index; channel 0 of the image holds the same number, so any
        // transform that treats both alike keeps channel 0 equal to the label.
        let (b, s) = (64, 6);
        let y = Tensor::arange(s * s, (Kind::Int64, Device::Cpu))
            .view([1, s, s])
            .repeat([b, 1, 1]);
        let x = Tensor::cat(
            &[
                y.to_kind(Kind::Float).unsqueeze(1),
                Tensor::zeros([b, 2, s, s], (Kind::Float, Device::Cpu)),
            ],
            1,
        );
        for (kind, expected) in [(Augmentation::Flips, 4), (Augmentation::Dihedral, 8)] {
            let (xa, ya, none) = augment(&x, &y, None, kind).unwrap();
            assert!(none.is_none());
            assert_eq!(ya.size(), [b, s, s]);
            assert!(xa.select(1, 0).equal(&ya.to_kind(Kind::Float)));
            let distinct: std::collections::HashSet<Vec<i64>> = (0..b)
                .map(|i| Vec::<i64>::try_from(ya.get(i).flatten(0, -1)).unwrap())
                .collect();
            assert_eq!(distinct.len(), expected, "{kind:?}: every symmetry drawn");
        }
        let (xn, yn, _) = augment(&x, &y, None, Augmentation::None).unwrap();
        assert!(xn.equal(&x) && yn.equal(&y));
        let wide = vec![(RgbImage::new(16, 8), GrayImage::new(16, 8))];
        assert!(check_augmentation(Augmentation::Flips, &wide).is_ok());
        let err = check_augmentation(Augmentation::Dihedral, &wide).unwrap_err();
        assert!(err.to_string().contains("square"), "{err}");
    }

    #[test]
    fn bad_inputs_are_typed_errors() {
        let _torch = crate::torch_test_lock();
        let cfg = TrainingConfig {
            progress: false,
            ..TrainingConfig::default()
        };
        let mut net = ErfNet::new(arch(), &Backend::nchw_cpu()).unwrap();
        assert!(matches!(
            train(&mut net, &TrainingSet::labelled(&[]), &[], &cfg),
            Err(SegError::EmptyDataset(_))
        ));
        let mut pairs = toy_pairs(1);
        pairs[0].1.put_pixel(3, 3, image::Luma([9]));
        assert!(matches!(
            train(&mut net, &TrainingSet::labelled(&pairs), &[], &cfg),
            Err(SegError::Label { value: 9, .. })
        ));
    }

    /// `n` toy pairs whose labels keep only every third pixel, the rest at the ignore
    /// class: the sparse labels a network's confident pixels give.
    fn pseudo_pairs(n: usize) -> Vec<(RgbImage, GrayImage)> {
        toy_pairs(n)
            .into_iter()
            .map(|(image, mut label)| {
                for (i, p) in label.pixels_mut().enumerate() {
                    if i % 3 != 0 {
                        p.0 = [0];
                    }
                }
                (image, label)
            })
            .collect()
    }

    /// Logits `B x K x H x W` and labels `B x H x W` in `0..K`, ignored pixels included.
    fn random_batch(b: i64, k: i64, h: i64, w: i64) -> (Tensor, Tensor) {
        let logits = Tensor::randn([b, k, h, w], (Kind::Float, Device::Cpu)) * 3.0;
        let labels = Tensor::randint(k, [b, h, w], (Kind::Int64, Device::Cpu));
        (logits, labels)
    }

    #[test]
    fn pooled_loss_without_smoothing_is_cross_entropy_over_the_batch() {
        let _torch = crate::torch_test_lock();
        tch::manual_seed(11);
        let (logits, labels) = random_batch(5, 4, 3, 6);
        assert!(bool::try_from(labels.eq(0).any()).unwrap(), "some ignored");
        let expected = logits.cross_entropy_loss::<Tensor>(&labels, None, Reduction::Mean, 0, 0.0);
        for pseudo_rows in [0, 2, 5] {
            let pooled = pooled_loss(&logits, &labels, pseudo_rows, 0.0, None, 0).unwrap();
            assert!(
                pooled.allclose(&expected, 1e-6, 1e-6, false),
                "{pseudo_rows} pseudo rows: {pooled:?} vs {expected:?}"
            );
        }
        // Smoothing touches only the pseudo rows: none, none changed.
        let smoothed = pooled_loss(&logits, &labels, 0, 0.3, None, 0).unwrap();
        assert!(smoothed.allclose(&expected, 1e-6, 1e-6, false));
    }

    #[test]
    fn pseudo_pixels_are_smoothed_to_a_target_that_sums_to_one() {
        let _torch = crate::torch_test_lock();
        // Two 1 x 2 images, K = 3: image 0 human, image 1 pseudo; pixel (0, 1) ignored.
        let raw: [[[f64; 2]; 3]; 2] = [
            [[0.5, 9.0], [2.0, -1.0], [-1.0, 0.0]],
            [[1.0, 0.2], [-0.5, 1.5], [3.0, 0.1]],
        ];
        let labels_raw = [[1_i64, 0], [2, 1]];
        let flat: Vec<f32> = raw.iter().flatten().flatten().map(|&v| v as f32).collect();
        let logits = Tensor::from_slice(&flat).view([2, 3, 1, 2]);
        let labels = Tensor::from_slice(&labels_raw.concat()).view([2, 1, 2]);
        let e = 0.2;
        // -sum_k t_k log p_k with t = (1 - e) onehot + e / K (one-hot for human pixels).
        let pixel_loss = |image: usize, x: usize, smoothing: f64| {
            let z: Vec<f64> = (0..3).map(|c| raw[image][c][x]).collect();
            let log_sum = z.iter().map(|v| v.exp()).sum::<f64>().ln();
            let label = labels_raw[image][x] as usize;
            (0..3)
                .map(|c| {
                    let onehot = if c == label { 1.0 } else { 0.0 };
                    let t = (1.0 - smoothing) * onehot + smoothing / 3.0;
                    -t * (z[c] - log_sum)
                })
                .sum::<f64>()
        };
        let expected = (pixel_loss(0, 0, 0.0) + pixel_loss(1, 0, e) + pixel_loss(1, 1, e)) / 3.0;
        let got = pooled_loss(&logits, &labels, 1, e, None, 0)
            .unwrap()
            .double_value(&[]);
        assert!((got - expected).abs() < 1e-6, "{got} vs {expected}");
        let unsmoothed =
            (pixel_loss(0, 0, 0.0) + pixel_loss(1, 0, 0.0) + pixel_loss(1, 1, 0.0)) / 3.0;
        assert!((got - unsmoothed).abs() > 1e-3, "the smoothing counts");
        // All rows pseudo: libtorch's own label smoothing, which also spreads e over K.
        tch::manual_seed(5);
        let (logits, labels) = random_batch(3, 4, 2, 5);
        let torch = logits.cross_entropy_loss::<Tensor>(&labels, None, Reduction::Mean, 0, e);
        let pooled = pooled_loss(&logits, &labels, 3, e, None, 0).unwrap();
        assert!(
            pooled.allclose(&torch, 1e-6, 1e-6, false),
            "{pooled:?} vs {torch:?}"
        );
    }

    #[test]
    fn pseudo_labels_fill_their_share_of_every_batch_of_the_human_epoch() {
        let _torch = crate::torch_test_lock();
        let cfg = TrainingConfig {
            lr: 1e-3,
            batch_size: 4,
            pseudo_batch_size: 1,
            pseudo_label_smoothing: 0.1,
            max_epoch: 2,
            patience: 2,
            progress: false,
            seed: 4,
            ..TrainingConfig::default()
        };
        let (human, pseudo) = (toy_pairs(5), pseudo_pairs(3));
        let set = TrainingSet {
            human: &human,
            pseudo: &pseudo,
            pseudo_uncertainty: &[],
        };
        let run = |set: &TrainingSet<'_>, cfg: &TrainingConfig| {
            tch::manual_seed(1); // the initial weights
            let mut net = ErfNet::new(arch(), &Backend::nchw_cpu()).unwrap();
            let mut r = train(&mut net, set, &human[..2], cfg).unwrap();
            for e in &mut r.epochs {
                assert!(e.train_loss.is_finite(), "{e:?}");
                (e.train_s, e.validation_s) = (0.0, 0.0);
            }
            r
        };
        let r = run(&set, &cfg);
        // 3 human + 1 pseudo a step: 5 human images take 2 steps, however many pseudo
        // images there are.
        assert_eq!(r.steps, 2 * 2, "{r:?}");
        assert_eq!(run(&set, &cfg), r, "same seed, same run");
        let many = pseudo_pairs(9);
        let more = TrainingSet {
            pseudo: &many,
            ..set
        };
        assert_eq!(run(&more, &cfg).steps, 2 * 2);
        // 2 human + 2 pseudo: ceil(5 / 2) = 3 steps; a minimum of 20 images makes 5.
        let even = TrainingConfig {
            pseudo_batch_size: 2,
            ..cfg.clone()
        };
        assert_eq!(run(&set, &even).steps, 2 * 3);
        let long = TrainingConfig {
            min_epoch_images: 20,
            ..even
        };
        assert_eq!(run(&set, &long).steps, 2 * 5);
        // Without pseudo labels the pseudo settings change nothing.
        let labelled = TrainingSet::labelled(&human);
        let plain = TrainingConfig {
            pseudo_batch_size: 2,
            pseudo_label_smoothing: 0.0,
            ..cfg.clone()
        };
        let supervised = run(&labelled, &plain);
        assert_eq!(supervised.steps, 2 * 2, "5 images in batches of 4");
        assert_eq!(run(&labelled, &cfg), supervised);
    }

    #[test]
    fn a_cycle_draws_every_row_once_per_pass_across_cuts() {
        let _torch = crate::torch_test_lock();
        tch::manual_seed(3);
        let mut cycle = Cycle::new(5, true);
        let mut rows = Vec::new();
        for len in [2, 4, 1, 6, 2] {
            let taken = Vec::<i64>::try_from(cycle.take(len).unwrap()).unwrap();
            assert_eq!(taken.len(), len as usize);
            rows.extend(taken);
        }
        // 15 rows: three whole passes, each a permutation of 0..5, the second and third
        // shuffled apart from the first.
        let passes: Vec<Vec<i64>> = rows.chunks(5).map(<[i64]>::to_vec).collect();
        for pass in &passes {
            let mut sorted = pass.clone();
            sorted.sort_unstable();
            assert_eq!(sorted, vec![0, 1, 2, 3, 4], "{rows:?}");
        }
        assert!(passes[1] != passes[0] || passes[2] != passes[0], "{rows:?}");
        let mut ordered = Cycle::new(3, false);
        let taken = Vec::<i64>::try_from(ordered.take(7).unwrap()).unwrap();
        assert_eq!(taken, vec![0, 1, 2, 0, 1, 2, 0]);
    }

    #[test]
    fn bad_pseudo_labelled_sets_are_typed_errors() {
        let _torch = crate::torch_test_lock();
        let cfg = TrainingConfig {
            batch_size: 4,
            progress: false,
            ..TrainingConfig::default()
        };
        let mut net = ErfNet::new(arch(), &Backend::nchw_cpu()).unwrap();
        let (human, pseudo) = (toy_pairs(2), pseudo_pairs(2));
        let no_human = TrainingSet {
            human: &[],
            pseudo: &pseudo,
            pseudo_uncertainty: &[],
        };
        assert!(matches!(
            train(&mut net, &no_human, &[], &cfg),
            Err(SegError::EmptyDataset("training set"))
        ));
        let set = TrainingSet {
            human: &human,
            pseudo: &pseudo,
            pseudo_uncertainty: &[],
        };
        for batch_size in [1, 2] {
            let small = TrainingConfig {
                batch_size,
                ..cfg.clone()
            };
            let err = train(&mut net, &set, &[], &small).unwrap_err();
            assert!(matches!(err, SegError::Config(_)), "{err}");
            assert!(err.to_string().contains("pseudo_batch_size = 2"), "{err}");
            // The same batch trains without pseudo labels.
            let one_epoch = TrainingConfig {
                max_epoch: 1,
                ..small
            };
            train(&mut net, &TrainingSet::labelled(&human), &[], &one_epoch).unwrap();
        }
        let wide = vec![(RgbImage::new(16, 8), GrayImage::new(16, 8))];
        let other_size = TrainingSet {
            human: &human,
            pseudo: &wide,
            pseudo_uncertainty: &[],
        };
        let err = train(&mut net, &other_size, &[], &cfg).unwrap_err();
        assert!(
            matches!(&err, SegError::Shape { what, .. } if what.contains("pseudo-labelled")),
            "{err}"
        );
        let mut bad = pseudo_pairs(1);
        bad[0].1.put_pixel(0, 0, image::Luma([7]));
        let bad_label = TrainingSet {
            human: &human,
            pseudo: &bad,
            pseudo_uncertainty: &[],
        };
        assert!(matches!(
            train(&mut net, &bad_label, &[], &cfg),
            Err(SegError::Label { value: 7, .. })
        ));
    }

    #[test]
    fn uncertain_pseudo_pixels_are_smoothed_towards_uniform() {
        let _torch = crate::torch_test_lock();
        // Two 1 x 4 images, K = 3: image 0 human, image 1 pseudo; pixel 3 of both ignored.
        let raw: [[[f64; 4]; 3]; 2] = [
            [
                [0.5, 9.0, 1.0, 0.3],
                [2.0, -1.0, 0.0, 2.0],
                [-1.0, 0.0, 0.5, 1.0],
            ],
            [
                [1.0, 0.2, -2.0, 5.0],
                [-0.5, 1.5, 2.5, 0.0],
                [3.0, 0.1, 0.0, -1.0],
            ],
        ];
        let labels_raw = [[1_i64, 2, 1, 0], [2, 1, 1, 0]];
        // u > 1 counts as 1, u < 0 as 0; the ignored pixel's value never enters.
        let u_raw = [0.4_f32, 1.7, -0.3, 0.9];
        let flat: Vec<f32> = raw.iter().flatten().flatten().map(|&v| v as f32).collect();
        let logits = Tensor::from_slice(&flat).view([2, 3, 1, 4]);
        let labels = Tensor::from_slice(&labels_raw.concat()).view([2, 1, 4]);
        let u = Tensor::from_slice(&u_raw).view([1, 1, 4]);
        // -sum_k t2_k log p_k, t2 = (1 - w) t1 + w / K, t1 = (1 - e) onehot + e / K.
        let pixel_loss = |image: usize, x: usize, e: f64, w: f64| {
            let z: Vec<f64> = (0..3).map(|c| raw[image][c][x]).collect();
            let log_sum = z.iter().map(|v| v.exp()).sum::<f64>().ln();
            let label = labels_raw[image][x] as usize;
            (0..3)
                .map(|c| {
                    let onehot = if c == label { 1.0 } else { 0.0 };
                    let t1 = (1.0 - e) * onehot + e / 3.0;
                    let t2 = (1.0 - w) * t1 + w / 3.0;
                    -t2 * (z[c] - log_sum)
                })
                .sum::<f64>()
        };
        let loss = |e: f64, u: Option<&Tensor>| {
            pooled_loss(&logits, &labels, 1, e, u, 0)
                .unwrap()
                .double_value(&[])
        };
        for e in [0.0, 0.2] {
            let human: f64 = (0..3).map(|x| pixel_loss(0, x, 0.0, 0.0)).sum();
            let pseudo: f64 = (0..3)
                .map(|x| pixel_loss(1, x, e, f64::from(u_raw[x]).clamp(0.0, 1.0)))
                .sum();
            let expected = (human + pseudo) / 6.0;
            let got = loss(e, Some(&u));
            assert!(
                (got - expected).abs() < 1e-6,
                "e = {e}: {got} vs {expected}"
            );
            // The same as the loss's own formula, `(1 - w) [(1 - e) nll + e U] + w U`.
            let formula: f64 = (0..3)
                .map(|x| {
                    let w = f64::from(u_raw[x]).clamp(0.0, 1.0);
                    let nll = pixel_loss(1, x, 0.0, 0.0);
                    let uniform = pixel_loss(1, x, 1.0, 0.0);
                    (1.0 - w) * ((1.0 - e) * nll + e * uniform) + w * uniform
                })
                .sum();
            assert!((pseudo - formula).abs() < 1e-9);
            // Clamped: 1.7 weighs as 1 and -0.3 as 0.
            let clamped = Tensor::from_slice(&[0.4_f32, 1.0, 0.0, 0.0]).view([1, 1, 4]);
            assert!((loss(e, Some(&clamped)) - got).abs() < 1e-7);
            assert!((got - loss(e, None)).abs() > 1e-3, "the weights count");
            // w = 0 everywhere: the uniform smoothing alone.
            let zero = Tensor::zeros([1, 1, 4], (Kind::Float, Device::Cpu));
            assert!(
                (loss(e, Some(&zero)) - loss(e, None)).abs() < 1e-7,
                "e = {e}"
            );
            // w = 1 everywhere: a uniform target whatever e.
            let one = Tensor::ones([1, 1, 4], (Kind::Float, Device::Cpu));
            let uniform: f64 = (0..3).map(|x| pixel_loss(1, x, 1.0, 0.0)).sum();
            assert!((loss(e, Some(&one)) - (human + uniform) / 6.0).abs() < 1e-6);
        }
    }

    /// `n` 8 x 8 pairs whose every label is its own: image `i`'s pixel (x, y) is labelled
    /// `64 i + 8 y + x` (a 256-class set), so a pixel found anywhere else says so.
    fn numbered_pairs(n: usize, first: usize) -> Vec<(RgbImage, GrayImage)> {
        (first..first + n)
            .map(|i| {
                let label = GrayImage::from_fn(8, 8, |x, y| {
                    image::Luma([(64 * i as u32 + 8 * y + x) as u8])
                });
                let image = RgbImage::from_fn(8, 8, |x, y| {
                    let v = label.get_pixel(x, y).0[0];
                    image::Rgb([v, v, v])
                });
                (image, label)
            })
            .collect()
    }

    #[test]
    fn uncertainty_maps_follow_their_pseudo_images_through_batches_and_augmentation() {
        let _torch = crate::torch_test_lock();
        let cfg = TrainingConfig {
            batch_size: 4,
            pseudo_batch_size: 2,
            augmentation: Augmentation::Dihedral,
            min_epoch_images: 8,
            ..TrainingConfig::default()
        };
        let (human, pseudo) = (numbered_pairs(1, 0), numbered_pairs(3, 1));
        // Each map is its image's label / 10.
        let maps: Vec<Array2<f32>> = pseudo
            .iter()
            .map(|(_, label)| {
                Array2::from_shape_fn((8, 8), |(r, c)| {
                    f32::from(label.get_pixel(c as u32, r as u32).0[0]) / 10.0
                })
            })
            .collect();
        let human_set = Stacked::new(&human, 256).unwrap();
        let plain = Stacked::new(&pseudo, 256).unwrap();
        let with_maps = Stacked::new(&pseudo, 256)
            .unwrap()
            .with_uncertainty(&maps, "pseudo-labelled training set")
            .unwrap();
        let (steps, human_loader, pseudo_loader) = loaders(&human_set, Some(&with_maps), &cfg);
        let pseudo_loader = pseudo_loader.unwrap();
        let (_, _, plain_loader) = loaders(&human_set, Some(&plain), &cfg);
        let plain_loader = plain_loader.unwrap();
        assert_eq!(steps, 2, "8 images an epoch, 4 a step");
        let mut moved = 0;
        for epoch in 0..8 {
            tch::manual_seed(epoch);
            let human_order = human_loader.order(&cfg).unwrap();
            let order = pseudo_loader.order(&cfg).unwrap();
            for step in 0..steps {
                let seed = tch::Tensor::randint(1 << 30, [1], (Kind::Int64, Device::Cpu))
                    .int64_value(&[0]);
                tch::manual_seed(seed);
                let (x, y, u) = step_batch(
                    (&human_loader, &human_order),
                    Some((&pseudo_loader, &order)),
                    step,
                    Device::Cpu,
                    cfg.augmentation,
                )
                .unwrap();
                let u = u.unwrap();
                assert_eq!(u.size(), [2, 8, 8]);
                let pseudo_labels = y.narrow(0, 2, 2).to_kind(Kind::Float);
                assert!(
                    u.allclose(&(&pseudo_labels / 10.0), 0.0, 1e-5, false),
                    "epoch {epoch} step {step}: {u:?} vs {pseudo_labels:?}"
                );
                // The maps draw nothing: without them the same batch comes out.
                tch::manual_seed(seed);
                let (xp, yp, none) = step_batch(
                    (&human_loader, &human_order),
                    Some((&plain_loader, &order)),
                    step,
                    Device::Cpu,
                    cfg.augmentation,
                )
                .unwrap();
                assert!(none.is_none() && xp.equal(&x) && yp.equal(&y));
                // Pixel (0, 0) of image i is labelled 64 i: a row where it is not was moved.
                moved += (0..4)
                    .filter(|&r| y.int64_value(&[r, 0, 0]) % 64 != 0)
                    .count();
            }
        }
        assert!(moved > 0, "the augmentation moved pixels");
    }

    /// `n` maps of 16 x 16 px with values from 0 to 2.2, some above 1, image by image
    /// different.
    fn uncertainty_maps(n: usize) -> Vec<Array2<f32>> {
        (0..n)
            .map(|i| {
                Array2::from_shape_fn((16, 16), |(r, c)| ((r * 16 + c + 7 * i) % 23) as f32 / 10.0)
            })
            .collect()
    }

    #[test]
    fn uncertainty_smoothing_trains_reproducibly_and_is_ignored_when_off() {
        let _torch = crate::torch_test_lock();
        let off = TrainingConfig {
            lr: 1e-3,
            batch_size: 4,
            pseudo_batch_size: 2,
            pseudo_label_smoothing: 0.1,
            augmentation: Augmentation::Dihedral,
            max_epoch: 2,
            patience: 2,
            progress: false,
            seed: 4,
            ..TrainingConfig::default()
        };
        let on = TrainingConfig {
            pseudo_uncertainty_smoothing: true,
            ..off.clone()
        };
        let (human, pseudo) = (toy_pairs(3), pseudo_pairs(5));
        let maps = uncertainty_maps(5);
        let set = |pseudo_uncertainty| TrainingSet {
            human: &human,
            pseudo: &pseudo,
            pseudo_uncertainty,
        };
        let run = |set: &TrainingSet<'_>, cfg: &TrainingConfig| {
            tch::manual_seed(1); // the initial weights
            let mut net = ErfNet::new(arch(), &Backend::nchw_cpu()).unwrap();
            let mut r = train(&mut net, set, &human[..2], cfg).unwrap();
            for e in &mut r.epochs {
                assert!(e.train_loss.is_finite(), "{e:?}");
                (e.train_s, e.validation_s) = (0.0, 0.0);
            }
            let out = net.var_store().variables()["decoder.output_conv.weight"].copy();
            (r, out)
        };
        let (r, weights) = run(&set(&maps), &on);
        assert_eq!(r.steps, 2 * 2, "3 human images, 2 a step");
        let (again, again_weights) = run(&set(&maps), &on);
        assert_eq!(again, r, "same seed, same run");
        assert!(again_weights.equal(&weights));
        // Off: the maps are not read, whatever they hold.
        let (plain, plain_weights) = run(&set(&[]), &off);
        let odd = [Array2::zeros((3, 5))];
        for ignored in [&maps[..], &odd[..], &maps[..2]] {
            let (r, w) = run(&set(ignored), &off);
            assert_eq!(r, plain);
            assert!(w.equal(&plain_weights), "bit-identical");
        }
        assert_ne!(
            r.epochs[0].train_loss, plain.epochs[0].train_loss,
            "the uncertainty smooths the targets"
        );
        // Without pseudo labels there is nothing to smooth: the option changes nothing.
        let labelled = TrainingSet::labelled(&human);
        assert_eq!(run(&labelled, &on).0, run(&labelled, &off).0);
    }

    #[test]
    fn bad_uncertainty_maps_are_typed_errors() {
        let _torch = crate::torch_test_lock();
        let cfg = TrainingConfig {
            batch_size: 4,
            max_epoch: 1,
            pseudo_uncertainty_smoothing: true,
            progress: false,
            ..TrainingConfig::default()
        };
        let mut net = ErfNet::new(arch(), &Backend::nchw_cpu()).unwrap();
        let (human, pseudo) = (toy_pairs(2), pseudo_pairs(2));
        let maps = uncertainty_maps(2);
        let wide = [maps[0].clone(), Array2::zeros((16, 8))];
        for (given, expected, actual, says) in [
            (&maps[..1], vec![2], vec![1], "one per image"),
            (&[][..], vec![2], vec![0], "one per image"),
            (&wide[..], vec![16, 16], vec![16, 8], "map #1"),
        ] {
            let set = TrainingSet {
                human: &human,
                pseudo: &pseudo,
                pseudo_uncertainty: given,
            };
            let err = train(&mut net, &set, &[], &cfg).unwrap_err();
            match &err {
                SegError::Shape {
                    what,
                    expected: e,
                    actual: a,
                } => {
                    assert!(what.contains("pseudo-labelled training set"), "{err}");
                    assert!(what.contains(says), "{err}");
                    assert_eq!((e, a), (&expected, &actual), "{err}");
                }
                other => panic!("{other}"),
            }
        }
        let set = TrainingSet {
            human: &human,
            pseudo: &pseudo,
            pseudo_uncertainty: &maps,
        };
        train(&mut net, &set, &[], &cfg).unwrap();
    }
}
