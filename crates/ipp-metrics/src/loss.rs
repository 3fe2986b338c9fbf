use crate::confusion::check_classes;
use crate::{MetricsError, Result};
use ndarray::{ArrayView2, ArrayView3, Zip};

/// Added to the true class's probability before the log, as in the uncertainty
/// measures, so a zero probability costs a finite -ln(1e-8) = 18.4 nats.
pub(crate) const LOSS_EPS: f64 = 1e-8;

/// Per-pixel losses are summed as integers in units of 2^-32 nats, so that merging
/// is exact and the loss does not depend on the order images were merged in.
const LOSS_SCALE: f64 = 4_294_967_296.0;

/// Test loss: mean cross-entropy -ln(p_true + 1e-8) of the predicted distribution
/// (the T-sample mean) over the pixels whose ground truth is not the ignore class,
/// the loss the reference logs beside the other test metrics.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct CrossEntropy {
    ignore_index: Option<u8>,
    sum: u128,
    pixels: u64,
}

impl CrossEntropy {
    pub(crate) fn new(num_classes: usize, ignore_index: Option<u8>) -> Result<Self> {
        check_classes(num_classes, ignore_index)?;
        Ok(Self {
            ignore_index,
            sum: 0,
            pixels: 0,
        })
    }

    /// Adds one image already validated by the caller (class count, shape, labels in
    /// range). Probabilities are clamped into [0, 1], as for the ECE.
    pub(crate) fn add_checked(
        &mut self,
        probabilities: ArrayView3<'_, f32>,
        ground_truth: ArrayView2<'_, u8>,
    ) {
        let ignore = self.ignore_index;
        Zip::indexed(ground_truth).for_each(|(y, x), &g| {
            if Some(g) == ignore {
                return;
            }
            let p = f64::from(probabilities[(usize::from(g), y, x)]).clamp(0.0, 1.0);
            let loss = (-(p + LOSS_EPS).ln()).max(0.0);
            self.sum += (loss * LOSS_SCALE).round() as u128;
            self.pixels += 1;
        });
    }

    pub(crate) fn merge(&mut self, other: &Self) -> Result<()> {
        if self.ignore_index != other.ignore_index {
            return Err(MetricsError::Incompatible {
                what: "ignore indices (loss)",
                left: format!("{:?}", self.ignore_index),
                right: format!("{:?}", other.ignore_index),
            });
        }
        self.sum += other.sum;
        self.pixels += other.pixels;
        Ok(())
    }

    /// Mean loss in nats; `None` before any non-ignored pixel.
    #[must_use]
    pub(crate) fn mean(&self) -> Option<f64> {
        (self.pixels > 0).then(|| self.sum as f64 / LOSS_SCALE / self.pixels as f64)
    }
}
