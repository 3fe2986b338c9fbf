//! The learning side of the loop: retrain (from the pretrained checkpoint, or the
//! previous mission's network, see [`RetrainFrom`](crate::RetrainFrom)) on all
//! labelled pairs, evaluate on the test set, persist weights. The missions see
//! the network only as a [`Segmenter`]; this trait is what the experiment needs
//! on top, so the loop needs no deep-learning framework and tests drive it with a
//! cheap stand-in.

use crate::{AlError, StartWeights};
use image::{GrayImage, RgbImage};
use ipp_core::{Segmenter, TrainingEnd};
use ipp_metrics::SegmentationReport;
use std::path::Path;

/// An `(image, class-index label)` pair.
pub type Pair = (RgbImage, GrayImage);

/// What one retraining trains on: the annotator's labelled pairs (everything labelled
/// so far) and the pseudo-labelled pairs of the last mission's map, which the learner
/// mixes into its batches (`annotations.pseudo`; empty without pseudo labels).
#[derive(Debug, Clone, Copy)]
pub struct TrainingSet<'a> {
    /// The annotator's labels; unlabelled pixels are the ignore class.
    pub labelled: &'a [Pair],
    /// Pseudo labels; pixels without one are the ignore class.
    pub pseudo: &'a [Pair],
    /// Per pseudo-labelled pair (same order), the `H x W` uncertainty its labels were
    /// rendered with, for uncertainty-aware label smoothing; empty without pseudo labels.
    pub pseudo_uncertainty: &'a [ndarray::Array2<f32>],
}

impl<'a> TrainingSet<'a> {
    /// The annotator's labels alone.
    #[must_use]
    pub const fn labelled(pairs: &'a [Pair]) -> Self {
        Self {
            labelled: pairs,
            pseudo: &[],
            pseudo_uncertainty: &[],
        }
    }
}

/// The network as the experiment trains, scores and keeps it ([`experiment::run`]); a
/// mission sees only its [`Learner::segmenter`]. `ipp-al-erfnet` implements it for the
/// Bayesian ERFNet; tests implement it with stand-ins that need no framework.
///
/// [`experiment::run`]: crate::experiment::run
pub trait Learner {
    /// The current network, as missions use it.
    fn segmenter(&mut self) -> &mut dyn Segmenter;

    /// Retrains from `start` on `data` (everything labelled so far, and any pseudo
    /// labels); afterwards [`Learner::segmenter`] uses the new weights.
    fn retrain(
        &mut self,
        data: TrainingSet<'_>,
        seed: u64,
        start: StartWeights<'_>,
    ) -> Result<Retrained, AlError>;

    /// Scores the current network on the held-out test set; `None` when there is none
    /// (a survey without a test set): the run then journals its trainings unevaluated.
    fn evaluate(&mut self, seed: u64) -> Result<Option<SegmentationReport>, AlError>;

    /// Keeps the pretrained network at `path`, the run's `models/pretrained.safetensors`
    /// (its folder may not exist yet): writes it there unless the file exists (the loop
    /// removes a copy it has not journaled), then starts the missions before the first
    /// retraining, and every retraining from the pretrained network, from that file.
    fn keep_pretrained(&mut self, path: &Path) -> Result<(), AlError>;

    /// Writes the current weights to `path`, the run's `models/mission_NN.safetensors`
    /// (its folder may not exist yet). Files beside it named `mission_NN.*.safetensors`
    /// (an ensemble's further members) are journaled with it.
    fn save(&self, path: &Path) -> Result<(), AlError>;

    /// Makes the weights [`Learner::save`] wrote to `path` the current ones (a resume
    /// continues from the last trained mission's).
    fn load(&mut self, path: &Path) -> Result<(), AlError>;

    /// The learner as the run summary (`summary.md`) names it: one phrase, such as
    /// the network's size.
    fn describe(&self) -> String;

    /// The label value that training skips (no loss, no gradient), if any: a mission
    /// whose labels hold nothing else teaches the network nothing.
    fn ignore_class(&self) -> Option<u8>;

    /// The arithmetic the network actually runs in on this machine (such as `f32` or
    /// `bf16`), recorded beside every wall time in `timings.csv`.
    fn precision(&self) -> String;
}

/// How a retraining ended, and what it cost.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Retrained {
    /// The epoch whose weights were kept, the epochs run and whether the plateau
    /// stopped it (journaled with the evaluation).
    pub end: TrainingEnd,
    /// Wall seconds of all epochs' optimiser steps (every member's, for an ensemble), as
    /// the run's `timings.csv` records them.
    pub train_s: f64,
    /// Wall seconds of all epochs' validation passes, summed as `train_s` is.
    pub validation_s: f64,
}
