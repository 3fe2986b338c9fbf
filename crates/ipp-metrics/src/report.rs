use crate::calibration::{ReliabilityBin, top1};
use crate::{CalibrationBins, ConfusionMatrix, MetricsError, Result};
use ndarray::{Array2, ArrayView1, ArrayView2, ArrayView3};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// All test-set metrics of one evaluation, as written to `metrics.json`.
/// Per-class vectors are indexed by class; the ignore class's entries are 0.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SegmentationReport {
    pub num_classes: usize,
    /// Class left out of every metric (`null`: none).
    pub ignore_index: Option<u8>,
    /// Optional display names, one per class.
    pub class_names: Option<Vec<String>>,
    /// Pixels evaluated for the ECE (ground-truth ignore pixels excluded).
    pub evaluated_pixels: u64,
    pub accuracy: f64,
    pub miou: f64,
    pub per_class_iou: Vec<f64>,
    pub precision: Vec<f64>,
    pub recall: Vec<f64>,
    pub f1: Vec<f64>,
    pub macro_precision: f64,
    pub macro_recall: f64,
    pub macro_f1: f64,
    pub ece: f64,
    /// Reliability diagram, one entry per ECE bin.
    pub reliability: Vec<ReliabilityBin>,
    /// Raw counts, `confusion_matrix[ground truth][prediction]`.
    pub confusion_matrix: Vec<Vec<u64>>,
}

impl SegmentationReport {
    /// Computes every metric from the two accumulators of one evaluation.
    pub fn new(
        confusion: &ConfusionMatrix,
        calibration: &CalibrationBins,
        class_names: Option<Vec<String>>,
    ) -> Result<Self> {
        let k = confusion.num_classes();
        if calibration.num_classes() != k {
            return Err(MetricsError::Incompatible {
                what: "numbers of classes (confusion vs calibration)",
                left: k.to_string(),
                right: calibration.num_classes().to_string(),
            });
        }
        if calibration.ignore_index() != confusion.ignore_index() {
            return Err(MetricsError::Incompatible {
                what: "ignore indices (confusion vs calibration)",
                left: format!("{:?}", confusion.ignore_index()),
                right: format!("{:?}", calibration.ignore_index()),
            });
        }
        if let Some(names) = &class_names {
            check_names(names, k)?;
        }
        Ok(Self {
            num_classes: k,
            ignore_index: confusion.ignore_index(),
            class_names,
            evaluated_pixels: calibration.total(),
            accuracy: confusion.accuracy(),
            miou: confusion.mean_iou(),
            per_class_iou: confusion.iou(),
            precision: confusion.precision(),
            recall: confusion.recall(),
            f1: confusion.f1(),
            macro_precision: confusion.macro_precision(),
            macro_recall: confusion.macro_recall(),
            macro_f1: confusion.macro_f1(),
            ece: calibration.ece(),
            reliability: calibration.bins(),
            confusion_matrix: confusion
                .counts()
                .outer_iter()
                .map(|r| r.to_vec())
                .collect(),
        })
    }

    /// The confusion matrix back as an accumulator (e.g. to re-plot a stored report).
    pub fn confusion(&self) -> Result<ConfusionMatrix> {
        let rows = self.confusion_matrix.len();
        let mut counts = Array2::zeros((rows, rows));
        for (r, row) in self.confusion_matrix.iter().enumerate() {
            if row.len() != rows {
                return Err(MetricsError::NotSquare {
                    rows,
                    cols: row.len(),
                });
            }
            counts.row_mut(r).assign(&ArrayView1::from(row.as_slice()));
        }
        ConfusionMatrix::from_counts(counts, self.ignore_index)
    }

    /// Writes the report as pretty JSON.
    pub fn write_json(&self, path: &Path) -> Result<()> {
        let file = std::fs::File::create(path).map_err(|source| MetricsError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        serde_json::to_writer_pretty(std::io::BufWriter::new(file), self).map_err(|source| {
            MetricsError::Json {
                path: path.to_path_buf(),
                source,
            }
        })
    }

    /// Reads a report written by [`Self::write_json`].
    pub fn read_json(path: &Path) -> Result<Self> {
        let file = std::fs::File::open(path).map_err(|source| MetricsError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        serde_json::from_reader(std::io::BufReader::new(file)).map_err(|source| {
            MetricsError::Json {
                path: path.to_path_buf(),
                source,
            }
        })
    }
}

pub(crate) fn check_names(names: &[String], num_classes: usize) -> Result<()> {
    if names.len() == num_classes {
        Ok(())
    } else {
        Err(MetricsError::ClassNames {
            expected: num_classes,
            got: names.len(),
        })
    }
}

/// Both accumulators fed from one call per test image, with the argmax computed once.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Evaluator {
    confusion: ConfusionMatrix,
    calibration: CalibrationBins,
}

impl Evaluator {
    /// Reference settings: ignore class 0, 20 ECE bins.
    pub fn new(num_classes: usize) -> Result<Self> {
        Self::with_ignore_index(num_classes, Some(0))
    }

    pub fn with_ignore_index(num_classes: usize, ignore_index: Option<u8>) -> Result<Self> {
        Ok(Self {
            confusion: ConfusionMatrix::with_ignore_index(num_classes, ignore_index)?,
            calibration: CalibrationBins::with_options(
                num_classes,
                crate::calibration::DEFAULT_NUM_BINS,
                ignore_index,
            )?,
        })
    }

    /// Adds one image: the prediction is the argmax of `probabilities` (`K x H x W`,
    /// the T-sample mean). On error nothing is added.
    pub fn add(
        &mut self,
        probabilities: ArrayView3<'_, f32>,
        ground_truth: ArrayView2<'_, u8>,
    ) -> Result<()> {
        self.calibration.check_input(probabilities, ground_truth)?;
        let (prediction, confidence) = top1(probabilities)?;
        self.confusion.add(ground_truth, prediction.view())?;
        self.calibration
            .add_top1(ground_truth, prediction.view(), confidence.view());
        Ok(())
    }

    pub fn merge(&mut self, other: &Self) -> Result<()> {
        self.confusion.merge(&other.confusion)?;
        self.calibration.merge(&other.calibration)
    }

    #[must_use]
    pub fn confusion(&self) -> &ConfusionMatrix {
        &self.confusion
    }

    #[must_use]
    pub fn calibration(&self) -> &CalibrationBins {
        &self.calibration
    }

    pub fn report(&self, class_names: Option<Vec<String>>) -> Result<SegmentationReport> {
        SegmentationReport::new(&self.confusion, &self.calibration, class_names)
    }
}
