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

pub trait Learner {
    /// The current network, as missions use it.
    fn segmenter(&mut self) -> &mut dyn Segmenter;

    /// Retrains from `start` on `pairs` (everything labelled so far); afterwards
    /// [`Learner::segmenter`] uses the new weights.
    fn retrain(
        &mut self,
        pairs: &[Pair],
        seed: u64,
        start: StartWeights<'_>,
    ) -> Result<Retrained, AlError>;

    /// Scores the current network on the held-out test set.
    fn evaluate(&mut self, seed: u64) -> Result<SegmentationReport, AlError>;

    fn save(&self, path: &Path) -> Result<(), AlError>;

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
    pub end: TrainingEnd,
    /// Wall seconds of all epochs' optimiser steps and of their validation passes (every
    /// member's, for an ensemble): the run's `timings.csv`.
    pub train_s: f64,
    pub validation_s: f64,
}
