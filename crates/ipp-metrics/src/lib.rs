//! Segmentation metrics as the reference defines them: confusion matrix (rows = ground
//! truth, columns = prediction, summed over the test set), accuracy, mIoU, per-class IoU,
//! precision/recall/F1, ECE (20 equal confidence bins), a test loss (cross-entropy), a JSON
//! report, and the confusion matrix as a PNG heat map.
//!
//! Feed every test image to an [`Evaluator`] (or to [`ConfusionMatrix`] and
//! [`CalibrationBins`] separately), merge per-thread accumulators with `merge`,
//! then build a [`SegmentationReport`]:
//!
//! ```
//! use ndarray::{Array3, arr2};
//! # fn main() -> Result<(), ipp_metrics::MetricsError> {
//! let mut eval = ipp_metrics::Evaluator::new(3)?; // ignore class 0
//! let mut probs = Array3::<f32>::zeros((3, 1, 2));
//! probs[(1, 0, 0)] = 0.9;
//! probs[(2, 0, 0)] = 0.1;
//! probs[(2, 0, 1)] = 1.0;
//! let truth = arr2(&[[1u8, 1]]);
//! eval.add(probs.view(), truth.view())?;
//! let report = eval.report(None)?;
//! assert_eq!(report.accuracy, 0.5);
//! # Ok(()) }
//! ```
//!
//! Ignore class: ground-truth pixels of the ignore class (default 0, Potsdam's
//! "boundary") are dropped from IoU, precision, recall, F1 and the ECE; accuracy
//! also drops pixels *predicted* as the ignore class (the reference's
//! "row and column removed"); macro means (mIoU, macro P/R/F1) run over all other
//! classes, classes absent from the test set counting as 0; the test loss is the mean
//! of -ln(p_true + 1e-8) over the other pixels.
//!
//! Deliberate differences in the ECE: the reference counts ignore pixels, we do not; and
//! the reference pairs each prediction with the label at the transposed pixel (it
//! flattens predictions as (b, w, h) and labels as (b, h, w)), while we score each pixel
//! against its own label. The paper's ECEs of 53-61 % come from that pairing and cannot
//! be compared with ours.
//!
//! Plots: see [`plot`] for the embedded font that other crates reuse; [`curves`] draws
//! learning curves (mean ± std over seeds) for runs, comparisons and network studies.

mod calibration;
mod confusion;
pub mod curves;
mod error;
mod loss;
pub mod plot;
mod report;

pub use calibration::{CalibrationBins, DEFAULT_NUM_BINS, ReliabilityBin};
pub use confusion::ConfusionMatrix;
pub use error::{MetricsError, Result};
pub use report::{Evaluator, SegmentationReport};
