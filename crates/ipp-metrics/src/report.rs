use crate::calibration::{ReliabilityBin, top1};
use crate::loss::CrossEntropy;
use crate::{CalibrationBins, ConfusionMatrix, MetricsError, Result};
use ndarray::{Array2, ArrayView1, ArrayView2, ArrayView3};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// All test-set metrics of one evaluation, as written to `metrics.json`.
/// Per-class vectors are indexed by class; the ignore class's entries are 0.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SegmentationReport {
    /// Classes `K`, the ignore class included.
    pub num_classes: usize,
    /// Class left out of every metric (`null`: none).
    pub ignore_index: Option<u8>,
    /// Optional display names, one per class.
    pub class_names: Option<Vec<String>>,
    /// Pixels evaluated for the ECE (ground-truth ignore pixels excluded).
    pub evaluated_pixels: u64,
    /// Pixel accuracy without the ignore class's row and column
    /// ([`ConfusionMatrix::accuracy`]), in [0, 1].
    pub accuracy: f64,
    /// Mean IoU over the classes but the ignore class, absent classes counting 0.
    pub miou: f64,
    /// IoU per class.
    pub per_class_iou: Vec<f64>,
    /// Precision per class.
    pub precision: Vec<f64>,
    /// Recall per class.
    pub recall: Vec<f64>,
    /// F1 per class.
    pub f1: Vec<f64>,
    /// Mean precision over the classes but the ignore class.
    pub macro_precision: f64,
    /// Mean recall over the classes but the ignore class.
    pub macro_recall: f64,
    /// Mean F1 over the classes but the ignore class.
    pub macro_f1: f64,
    /// Expected calibration error over the [`DEFAULT_NUM_BINS`](crate::DEFAULT_NUM_BINS)
    /// confidence bins, in [0, 1] (not comparable with the paper's, see the crate docs).
    pub ece: f64,
    /// Test loss: mean -ln(p_true + 1e-8) of the evaluated distribution over the pixels
    /// whose ground truth is not the ignore class. `None` in a report rebuilt from counts
    /// alone and in reports written before the loss was recorded (older run journals).
    #[serde(default)]
    pub loss: Option<f64>,
    /// Reliability diagram, one entry per ECE bin.
    pub reliability: Vec<ReliabilityBin>,
    /// Raw counts, `confusion_matrix[ground truth][prediction]`.
    pub confusion_matrix: Vec<Vec<u64>>,
}

impl SegmentationReport {
    /// Computes every metric from the two accumulators of one evaluation; the loss
    /// needs the probabilities themselves, so only [`Evaluator::report`] sets it.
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
            loss: None,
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

    /// Writes the report as pretty JSON, atomically.
    pub fn write_json(&self, path: &Path) -> Result<()> {
        ipp_core::fsutil::write_atomic_with(
            path,
            |file| {
                serde_json::to_writer_pretty(file, self).map_err(|cause| MetricsError::Json {
                    path: path.to_path_buf(),
                    cause,
                })
            },
            |cause| MetricsError::Io {
                path: path.to_path_buf(),
                cause,
            },
        )
    }

    /// Reads a report written by [`Self::write_json`].
    pub fn read_json(path: &Path) -> Result<Self> {
        let file = std::fs::File::open(path).map_err(|cause| MetricsError::Io {
            path: path.to_path_buf(),
            cause,
        })?;
        serde_json::from_reader(std::io::BufReader::new(file)).map_err(|cause| MetricsError::Json {
            path: path.to_path_buf(),
            cause,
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

/// The accumulators of every metric fed from one call per test image, with the
/// argmax computed once.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Evaluator {
    confusion: ConfusionMatrix,
    calibration: CalibrationBins,
    loss: CrossEntropy,
}

impl Evaluator {
    /// Reference settings: ignore class 0, 20 ECE bins.
    pub fn new(num_classes: usize) -> Result<Self> {
        Self::with_ignore_index(num_classes, Some(0))
    }

    /// The accumulators with ignore class `ignore_index` (`None`: every class counts)
    /// and 20 ECE bins.
    pub fn with_ignore_index(num_classes: usize, ignore_index: Option<u8>) -> Result<Self> {
        Ok(Self {
            confusion: ConfusionMatrix::with_ignore_index(num_classes, ignore_index)?,
            calibration: CalibrationBins::with_options(
                num_classes,
                crate::calibration::DEFAULT_NUM_BINS,
                ignore_index,
            )?,
            loss: CrossEntropy::new(num_classes, ignore_index)?,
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
        self.loss.add_checked(probabilities, ground_truth);
        Ok(())
    }

    /// Adds another evaluator's counts (such as another thread's); exact, so merge
    /// order does not matter. Fails when the class counts or ignore classes differ.
    pub fn merge(&mut self, other: &Self) -> Result<()> {
        self.confusion.merge(&other.confusion)?;
        self.calibration.merge(&other.calibration)?;
        self.loss.merge(&other.loss)
    }

    /// The confusion matrix so far.
    #[must_use]
    pub fn confusion(&self) -> &ConfusionMatrix {
        &self.confusion
    }

    /// The calibration bins so far.
    #[must_use]
    pub fn calibration(&self) -> &CalibrationBins {
        &self.calibration
    }

    /// Every metric of the images added so far, the test loss included (`None` before
    /// any pixel outside the ignore class); `class_names`, when given, one per class.
    pub fn report(&self, class_names: Option<Vec<String>>) -> Result<SegmentationReport> {
        let mut report = SegmentationReport::new(&self.confusion, &self.calibration, class_names)?;
        report.loss = self.loss.mean();
        Ok(report)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use ndarray::{Array3, arr2};
    use proptest::prelude::*;

    /// K = 3, ignore 0, one row of 4 pixels:
    /// ```text
    /// probabilities (p0 p1 p2)  truth  argmax  conf  bin
    /// .25 .75  0                1      1 ok    .75   14
    /// 0   .5   .5               2      1 no    .5    9   (tie: first class)
    /// 0   .125 .875             2      2 ok    .875  17
    /// 1   0    0                0      0       1     19  <- ignore pixel
    /// ```
    /// Confusion matrix (rows truth): g0 [1 0 0], g1 [0 1 0], g2 [0 1 1].
    /// accuracy 2/3; IoU1 = 1/(1+1+0) = 1/2, IoU2 = 1/(1+0+1) = 1/2, mIoU 1/2;
    /// ECE = (|1-.75| + |0-.5| + |1-.875|) / 3 = .875 / 3.
    fn hand_image() -> Image {
        let rows = [
            [0.25, 0.75, 0.0],
            [0.0, 0.5, 0.5],
            [0.0, 0.125, 0.875],
            [1.0, 0.0, 0.0],
        ];
        let probs = Array3::from_shape_fn((3, 1, 4), |(k, _, x)| rows[x][k]);
        (probs, arr2(&[[1u8, 2, 2, 0]]))
    }

    fn names() -> Vec<String> {
        vec!["ignore".into(), "road".into(), "roof".into()]
    }

    #[test]
    fn evaluator_report_by_hand() {
        let (probs, gt) = hand_image();
        let mut eval = Evaluator::new(3).unwrap();
        eval.add(probs.view(), gt.view()).unwrap();
        assert_eq!(
            eval.confusion().counts(),
            arr2(&[[1, 0, 0], [0, 1, 0], [0, 1, 1]])
        );
        let r = eval.report(Some(names())).unwrap();
        assert_eq!(r.evaluated_pixels, 3);
        assert_relative_eq!(r.accuracy, 2.0 / 3.0);
        assert_relative_eq!(r.miou, 0.5);
        assert_eq!(r.per_class_iou, vec![0.0, 0.5, 0.5]);
        assert_eq!(r.precision, vec![0.0, 0.5, 1.0]);
        assert_eq!(r.recall, vec![0.0, 1.0, 0.5]);
        assert_relative_eq!(r.f1[1], 2.0 / 3.0);
        assert_relative_eq!(r.macro_f1, 2.0 / 3.0);
        assert_relative_eq!(r.ece, 0.875 / 3.0, epsilon = 1e-9);
        // Loss over the three non-ignored pixels: p_true = .75, .5, .875.
        let loss = ((4.0f64 / 3.0).ln() + 2.0f64.ln() + (8.0f64 / 7.0).ln()) / 3.0;
        assert_relative_eq!(r.loss.unwrap(), loss, epsilon = 1e-7);
        assert_eq!(r.reliability.len(), 20);
        assert_eq!(
            r.confusion_matrix,
            vec![vec![1, 0, 0], vec![0, 1, 0], vec![0, 1, 1]]
        );
    }

    #[test]
    fn loss_counts_a_zero_probability_as_ln_1e8_and_skips_ignore_pixels() {
        // Truth 1 with p = 0 (18.42 nats), truth 2 with p = 1 (0 nats), ignore pixel.
        let probs = Array3::from_shape_fn((3, 1, 3), |(k, _, x)| match (x, k) {
            (0, 2) | (1, 2) | (2, 1) => 1.0,
            _ => 0.0,
        });
        let truth = arr2(&[[1u8, 2, 0]]);
        let mut eval = Evaluator::new(3).unwrap();
        eval.add(probs.view(), truth.view()).unwrap();
        let expected = -(1e-8f64).ln() / 2.0;
        assert_relative_eq!(
            eval.report(None).unwrap().loss.unwrap(),
            expected,
            epsilon = 1e-8
        );
        let mut none = Evaluator::with_ignore_index(3, None).unwrap();
        none.add(probs.view(), truth.view()).unwrap();
        // Without an ignore class the third pixel (truth 0, p = 0) counts too.
        assert_relative_eq!(
            none.report(None).unwrap().loss.unwrap(),
            -2.0 * (1e-8f64).ln() / 3.0,
            epsilon = 1e-8
        );
        let empty = Evaluator::new(3).unwrap();
        assert_eq!(empty.report(None).unwrap().loss, None);
    }

    #[test]
    fn report_without_a_loss_field_still_reads() {
        let (probs, gt) = hand_image();
        let mut eval = Evaluator::new(3).unwrap();
        eval.add(probs.view(), gt.view()).unwrap();
        let mut value = serde_json::to_value(eval.report(None).unwrap()).unwrap();
        value.as_object_mut().unwrap().remove("loss").unwrap();
        let old: SegmentationReport = serde_json::from_value(value).unwrap();
        assert_eq!(old.loss, None);
        assert_relative_eq!(old.miou, 0.5);
    }

    #[test]
    fn report_json_round_trip_and_strict_keys() {
        let (probs, gt) = hand_image();
        let mut eval = Evaluator::new(3).unwrap();
        eval.add(probs.view(), gt.view()).unwrap();
        let report = eval.report(Some(names())).unwrap();
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("metrics.json");
        report.write_json(&path).unwrap();
        let back = SegmentationReport::read_json(&path).unwrap();
        assert_eq!(back, report);
        assert_eq!(&back.confusion().unwrap(), eval.confusion());

        let mut value = serde_json::to_value(&report).unwrap();
        value["surprise"] = serde_json::json!(1);
        let err = serde_json::from_value::<SegmentationReport>(value).unwrap_err();
        assert!(err.to_string().contains("surprise"), "{err}");
        let missing = SegmentationReport::read_json(&dir.path().join("missing.json")).unwrap_err();
        assert!(missing.to_string().contains("missing.json"), "{missing}");
    }

    #[test]
    fn mismatches_are_rejected() {
        let (probs, gt) = hand_image();
        let mut eval = Evaluator::new(3).unwrap();
        assert!(matches!(
            eval.report(Some(names()[..2].to_vec())),
            Err(MetricsError::ClassNames {
                expected: 3,
                got: 2
            })
        ));
        let bad_truth = arr2(&[[1u8, 2, 9, 0]]);
        assert!(matches!(
            eval.add(probs.view(), bad_truth.view()),
            Err(MetricsError::LabelOutOfRange {
                label: 9,
                col: 2,
                ..
            })
        ));
        assert_eq!(
            eval,
            Evaluator::new(3).unwrap(),
            "a failed add changes nothing"
        );
        let cm = ConfusionMatrix::new(3).unwrap();
        let cal = CalibrationBins::with_options(3, 20, None).unwrap();
        assert!(matches!(
            SegmentationReport::new(&cm, &cal, None),
            Err(MetricsError::Incompatible { .. })
        ));
        let mut other = Evaluator::with_ignore_index(3, None).unwrap();
        other.add(probs.view(), gt.view()).unwrap();
        assert!(eval.merge(&other).is_err());
        let mut report = eval.report(None).unwrap();
        report.confusion_matrix[1].pop();
        assert!(matches!(
            report.confusion(),
            Err(MetricsError::NotSquare { rows: 3, cols: 2 })
        ));
    }

    /// One test image: `K x H x W` probabilities and `H x W` truth.
    type Image = (Array3<f32>, ndarray::Array2<u8>);

    /// Small random images: `(K, ignore, images)` with softmax-like probabilities.
    fn images() -> impl Strategy<Value = (usize, Option<u8>, Vec<Image>)> {
        (2usize..5, any::<bool>()).prop_flat_map(|(k, ignore)| {
            let image = (1usize..5, 1usize..5).prop_flat_map(move |(h, w)| {
                (
                    proptest::collection::vec(0.0f32..1.0, k * h * w),
                    proptest::collection::vec(0..k as u8, h * w),
                )
                    .prop_map(move |(raw, labels)| {
                        let mut p = Array3::from_shape_vec((k, h, w), raw).unwrap();
                        // Normalise each pixel's column; quantised values make ties likely.
                        p.mapv_inplace(|v| (v * 4.0).round() + 0.5);
                        for mut column in p.lanes_mut(ndarray::Axis(0)) {
                            let s = column.sum();
                            column /= s;
                        }
                        (p, ndarray::Array2::from_shape_vec((h, w), labels).unwrap())
                    })
            });
            (
                Just(k),
                Just(ignore.then_some(0u8)),
                proptest::collection::vec(image, 1..6),
            )
        })
    }

    proptest! {
        #[test]
        fn merging_equals_accumulating_at_once((k, ignore, imgs) in images(), split in 0usize..6) {
            let split = split.min(imgs.len());
            let mut all = Evaluator::with_ignore_index(k, ignore).unwrap();
            let mut first = all.clone();
            let mut second = all.clone();
            for (i, (p, g)) in imgs.iter().enumerate() {
                all.add(p.view(), g.view()).unwrap();
                let part = if i < split { &mut first } else { &mut second };
                part.add(p.view(), g.view()).unwrap();
            }
            // Merge in the other order too: integer sums make it exact.
            second.merge(&first).unwrap();
            prop_assert_eq!(&second, &all);
            prop_assert_eq!(second.report(None).unwrap(), all.report(None).unwrap());
        }

        #[test]
        fn ece_matches_a_direct_per_pixel_computation((k, ignore, imgs) in images()) {
            let mut eval = Evaluator::with_ignore_index(k, ignore).unwrap();
            // The reference's loop: for each bin, the pixels with lo < conf <= hi.
            let mut pixels = Vec::new(); // (confidence, correct)
            for (p, g) in &imgs {
                eval.add(p.view(), g.view()).unwrap();
                for ((y, x), &truth) in g.indexed_iter() {
                    if Some(truth) == ignore {
                        continue;
                    }
                    let column = p.slice(ndarray::s![.., y, x]);
                    let best = (0..k).fold(0, |b, c| if column[c] > column[b] { c } else { b });
                    pixels.push((f64::from(column[best]), best == usize::from(truth)));
                }
            }
            let mut ece = 0.0;
            for b in 0..20 {
                let (lo, hi) = (b as f64 / 20.0, (b + 1) as f64 / 20.0);
                let inside: Vec<_> = pixels.iter().filter(|(c, _)| *c > lo && *c <= hi).collect();
                if !inside.is_empty() {
                    let n = inside.len() as f64;
                    let acc = inside.iter().filter(|(_, ok)| *ok).count() as f64 / n;
                    let conf = inside.iter().map(|(c, _)| c).sum::<f64>() / n;
                    ece += (acc - conf).abs() * n / pixels.len() as f64;
                }
            }
            prop_assert!((eval.calibration().ece() - ece).abs() < 1e-9, "{} vs {}", eval.calibration().ece(), ece);
        }

        #[test]
        fn metrics_are_bounded_and_consistent((k, ignore, imgs) in images()) {
            let mut eval = Evaluator::with_ignore_index(k, ignore).unwrap();
            for (p, g) in &imgs {
                eval.add(p.view(), g.view()).unwrap();
            }
            let r = eval.report(None).unwrap();
            let pixels: usize = imgs.iter().map(|(_, g)| g.len()).sum();
            prop_assert_eq!(eval.confusion().total(), pixels as u64);
            let ignored: usize = imgs
                .iter()
                .map(|(_, g)| g.iter().filter(|&&l| Some(l) == ignore).count())
                .sum();
            prop_assert_eq!(r.evaluated_pixels, (pixels - ignored) as u64);
            for v in [r.accuracy, r.miou, r.ece, r.macro_precision, r.macro_recall, r.macro_f1] {
                prop_assert!((0.0..=1.0).contains(&v), "{}", v);
            }
            let ln_eps = -(1e-8f64).ln();
            prop_assert!(r.loss.is_none_or(|l| (0.0..=ln_eps).contains(&l)), "{:?}", r.loss);
            for c in 0..k {
                let (p, rc, f, iou) = (r.precision[c], r.recall[c], r.f1[c], r.per_class_iou[c]);
                let harmonic = if p + rc > 0.0 { 2.0 * p * rc / (p + rc) } else { 0.0 };
                prop_assert!((f - harmonic).abs() < 1e-12);
                // IoU = F1 / (2 - F1) for every class.
                prop_assert!((iou - f / (2.0 - f)).abs() < 1e-12);
            }
        }
    }
}
