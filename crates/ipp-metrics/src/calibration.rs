use crate::confusion::{check_classes, check_labels, check_same_shape};
use crate::{MetricsError, Result};
use ndarray::{Array2, ArrayView2, ArrayView3, Zip};
use serde::{Deserialize, Serialize};

/// The reference's number of ECE bins.
pub const DEFAULT_NUM_BINS: usize = 20;

/// Confidences are summed as integers in units of 2^-32 so that merging is exact
/// and the ECE does not depend on the order images or threads were merged in.
const CONFIDENCE_SCALE: f64 = 4_294_967_296.0;

/// One bin of a reliability diagram.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReliabilityBin {
    /// Exclusive lower confidence edge.
    pub lower: f64,
    /// Inclusive upper confidence edge.
    pub upper: f64,
    /// Pixels whose confidence fell in `(lower, upper]`.
    pub count: u64,
    /// Fraction of those pixels whose argmax was right (0 for an empty bin).
    pub accuracy: f64,
    /// Their mean confidence (0 for an empty bin).
    pub confidence: f64,
}

/// Per-bin accuracy and confidence for the expected calibration error, summed
/// over any number of images.
///
/// Confidence is the maximum of the (MC-mean) class probabilities, binned into
/// equal bins `(lo, hi]`, each pixel scored against its own label. Deliberate
/// differences from the reference: ground-truth pixels of the ignore class are left
/// out of the bins and of N, as they are from every other metric (the reference
/// counts them), and the reference pairs each prediction with the label at the
/// transposed pixel (predictions flattened as (b, w, h), labels as (b, h, w)), so its
/// ECE, and the paper's 53-61 %, cannot be compared with ours.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CalibrationBins {
    num_classes: usize,
    ignore_index: Option<u8>,
    count: Vec<u64>,
    correct: Vec<u64>,
    confidence_sum: Vec<u128>,
}

/// The most probable class (first one on ties, as `Prediction::argmax`) and its probability.
pub(crate) fn top1(probabilities: ArrayView3<'_, f32>) -> Result<(Array2<u8>, Array2<f32>)> {
    if !probabilities.iter().all(|p| p.is_finite()) {
        let ((class, row, col), &value) = probabilities
            .indexed_iter()
            .find(|(_, p)| !p.is_finite())
            .expect("some probability is not finite");
        return Err(MetricsError::NonFinite {
            class,
            row,
            col,
            value,
        });
    }
    let (_, h, w) = probabilities.dim();
    let mut classes = Array2::zeros((h, w));
    let mut confidences = Array2::from_elem((h, w), f32::NEG_INFINITY);
    for (class, plane) in probabilities.outer_iter().enumerate() {
        Zip::from(&mut classes)
            .and(&mut confidences)
            .and(plane)
            .for_each(|best, conf, &p| {
                if p > *conf {
                    *best = class as u8;
                    *conf = p;
                }
            });
    }
    Ok((classes, confidences))
}

impl CalibrationBins {
    /// The reference's 20 bins and ignore class 0.
    pub fn new(num_classes: usize) -> Result<Self> {
        Self::with_options(num_classes, DEFAULT_NUM_BINS, Some(0))
    }

    /// `num_bins` equal confidence bins (at least 1) and ignore class `ignore_index`
    /// (`None`: every class counts).
    pub fn with_options(
        num_classes: usize,
        num_bins: usize,
        ignore_index: Option<u8>,
    ) -> Result<Self> {
        check_classes(num_classes, ignore_index)?;
        if num_bins == 0 {
            return Err(MetricsError::NumBins(num_bins));
        }
        Ok(Self {
            num_classes,
            ignore_index,
            count: vec![0; num_bins],
            correct: vec![0; num_bins],
            confidence_sum: vec![0; num_bins],
        })
    }

    /// Classes `K` of the probabilities this accumulator takes.
    #[must_use]
    pub fn num_classes(&self) -> usize {
        self.num_classes
    }

    /// Confidence bins, equal widths over [0, 1].
    #[must_use]
    pub fn num_bins(&self) -> usize {
        self.count.len()
    }

    /// Ground-truth class whose pixels are left out; `None` when every class counts.
    #[must_use]
    pub fn ignore_index(&self) -> Option<u8> {
        self.ignore_index
    }

    /// Pixels counted so far (N of the ECE): ignore pixels are not.
    #[must_use]
    pub fn total(&self) -> u64 {
        self.count.iter().sum()
    }

    /// Adds one image: `probabilities` is `K x H x W`, `ground_truth` `H x W`.
    /// On error nothing is added.
    pub fn add(
        &mut self,
        probabilities: ArrayView3<'_, f32>,
        ground_truth: ArrayView2<'_, u8>,
    ) -> Result<()> {
        self.check_input(probabilities, ground_truth)?;
        let (prediction, confidence) = top1(probabilities)?;
        self.add_top1(ground_truth, prediction.view(), confidence.view());
        Ok(())
    }

    /// Shape, class-count and label checks shared with [`crate::Evaluator`].
    pub(crate) fn check_input(
        &self,
        probabilities: ArrayView3<'_, f32>,
        ground_truth: ArrayView2<'_, u8>,
    ) -> Result<()> {
        let (k, h, w) = probabilities.dim();
        if k != self.num_classes {
            return Err(MetricsError::ClassCount {
                expected: self.num_classes,
                got: k,
            });
        }
        check_same_shape(ground_truth, "probabilities", (h, w))?;
        check_labels(ground_truth, self.num_classes, "ground-truth")
    }

    /// Bins already validated top-1 predictions.
    pub(crate) fn add_top1(
        &mut self,
        ground_truth: ArrayView2<'_, u8>,
        prediction: ArrayView2<'_, u8>,
        confidence: ArrayView2<'_, f32>,
    ) {
        let ignore = self.ignore_index;
        Zip::from(ground_truth)
            .and(prediction)
            .and(confidence)
            .for_each(|&g, &p, &c| {
                if Some(g) == ignore {
                    return;
                }
                let bin = self.bin_of(f64::from(c));
                self.count[bin] += 1;
                self.correct[bin] += u64::from(g == p);
                self.confidence_sum[bin] +=
                    (f64::from(c).clamp(0.0, 1.0) * CONFIDENCE_SCALE).round() as u128;
            });
    }

    /// Bin `b` covers `(b/n, (b+1)/n]`; a confidence of 0 goes to the first bin
    /// and rounding above 1 to the last.
    fn bin_of(&self, confidence: f64) -> usize {
        let n = self.num_bins();
        let mut b = ((confidence * n as f64).ceil() as usize)
            .saturating_sub(1)
            .min(n - 1);
        // `ceil(c * n)` can be off by one next to an edge; settle it on the exact edges b / n.
        if b > 0 && confidence <= b as f64 / n as f64 {
            b -= 1;
        } else if b + 1 < n && confidence > (b + 1) as f64 / n as f64 {
            b += 1;
        }
        b
    }

    /// Adds another accumulator's bins; exact, so merge order does not matter.
    pub fn merge(&mut self, other: &Self) -> Result<()> {
        let differ =
            |what, left: String, right: String| MetricsError::Incompatible { what, left, right };
        if self.num_classes != other.num_classes {
            return Err(differ(
                "numbers of classes",
                self.num_classes.to_string(),
                other.num_classes.to_string(),
            ));
        }
        if self.num_bins() != other.num_bins() {
            return Err(differ(
                "numbers of bins",
                self.num_bins().to_string(),
                other.num_bins().to_string(),
            ));
        }
        if self.ignore_index != other.ignore_index {
            return Err(differ(
                "ignore indices",
                format!("{:?}", self.ignore_index),
                format!("{:?}", other.ignore_index),
            ));
        }
        for (a, b) in self.count.iter_mut().zip(&other.count) {
            *a += b;
        }
        for (a, b) in self.correct.iter_mut().zip(&other.correct) {
            *a += b;
        }
        for (a, b) in self.confidence_sum.iter_mut().zip(&other.confidence_sum) {
            *a += b;
        }
        Ok(())
    }

    /// Per-bin statistics for a reliability diagram.
    #[must_use]
    pub fn bins(&self) -> Vec<ReliabilityBin> {
        let n = self.num_bins();
        (0..n)
            .map(|b| {
                let count = self.count[b];
                let (accuracy, confidence) = if count == 0 {
                    (0.0, 0.0)
                } else {
                    (
                        self.correct[b] as f64 / count as f64,
                        self.confidence_sum[b] as f64 / CONFIDENCE_SCALE / count as f64,
                    )
                };
                ReliabilityBin {
                    lower: b as f64 / n as f64,
                    upper: (b + 1) as f64 / n as f64,
                    count,
                    accuracy,
                    confidence,
                }
            })
            .collect()
    }

    /// ECE = sum_b |acc_b - conf_b| n_b / N; 0 when nothing was counted.
    #[must_use]
    pub fn ece(&self) -> f64 {
        let total = self.total();
        if total == 0 {
            return 0.0;
        }
        self.bins()
            .iter()
            .map(|b| (b.accuracy - b.confidence).abs() * b.count as f64)
            .sum::<f64>()
            / total as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use ndarray::{Array3, arr2};

    /// K = 3, one row of 7 pixels (binary fractions, so confidences are exact):
    /// ```text
    /// pixel  probabilities        truth  argmax  conf   bin (lo, hi]
    /// a      0     .125  .875     2      2 ok    .875   17 (.85, .90]
    /// b      0     .875  .125     2      1 no    .875   17
    /// c      0     .875  .125     1      1 ok    .875   17
    /// d      .25   .75   0        1      1 ok    .75    14 (.70, .75]  <- upper edge is inside
    /// e      0     .375  .625     1      2 no    .625   12 (.60, .65]
    /// f      0     .5    .5       0      1 (tie: first) .5 9 (.45, .50]  <- ignore pixel
    /// g      .5    .5    0        0      0       .5     9               <- ignore pixel
    /// ```
    /// Without ignore pixels N = 5: bin 17 |2/3 - 7/8| * 3 = 5/8, bin 14 |1 - .75| = 1/4,
    /// bin 12 |0 - .625| = 5/8, so ECE = 1.5 / 5 = 0.3.
    /// Counting them (the reference): bin 9 has acc 1/2, conf 1/2 (adds 0) and N = 7: 1.5 / 7.
    fn hand_case() -> (Array3<f32>, ndarray::Array2<u8>) {
        let rows = [
            [0.0, 0.125, 0.875],
            [0.0, 0.875, 0.125],
            [0.0, 0.875, 0.125],
            [0.25, 0.75, 0.0],
            [0.0, 0.375, 0.625],
            [0.0, 0.5, 0.5],
            [0.5, 0.5, 0.0],
        ];
        let probs = Array3::from_shape_fn((3, 1, 7), |(k, _, x)| rows[x][k]);
        (probs, arr2(&[[2u8, 2, 1, 1, 1, 0, 0]]))
    }

    #[test]
    fn ece_hand_case_excludes_ignore_pixels() {
        let (probs, gt) = hand_case();
        let mut bins = CalibrationBins::new(3).unwrap();
        bins.add(probs.view(), gt.view()).unwrap();
        assert_eq!(bins.total(), 5);
        assert_relative_eq!(bins.ece(), 0.3, epsilon = 1e-9);
        let b = bins.bins();
        assert_eq!(b.len(), 20);
        assert_eq!(
            (b[17].count, b[14].count, b[12].count, b[9].count),
            (3, 1, 1, 0)
        );
        assert_relative_eq!(b[17].accuracy, 2.0 / 3.0);
        assert_relative_eq!(b[17].confidence, 0.875, epsilon = 1e-9);
        assert_relative_eq!(b[14].upper, 0.75);
        assert_eq!(b[0].lower, 0.0);
        assert_eq!(b[19].upper, 1.0);
    }

    #[test]
    fn ece_hand_case_counting_ignore_pixels_like_the_reference() {
        let (probs, gt) = hand_case();
        let mut bins = CalibrationBins::with_options(3, 20, None).unwrap();
        bins.add(probs.view(), gt.view()).unwrap();
        assert_eq!(bins.total(), 7);
        let b = bins.bins();
        assert_eq!(b[9].count, 2);
        assert_relative_eq!(b[9].accuracy, 0.5);
        assert_relative_eq!(bins.ece(), 1.5 / 7.0, epsilon = 1e-9);
    }

    #[test]
    fn bins_are_open_below_closed_above() {
        let bins = CalibrationBins::new(2).unwrap();
        assert_eq!(bins.bin_of(0.0), 0);
        assert_eq!(bins.bin_of(0.05), 0);
        assert_eq!(bins.bin_of(0.050_000_1), 1);
        assert_eq!(bins.bin_of(0.5), 9);
        assert_eq!(bins.bin_of(0.7), 13);
        assert_eq!(bins.bin_of(f64::from(0.7f32)), 13); // 0.699999988...
        assert_eq!(bins.bin_of(0.95), 18);
        assert_eq!(bins.bin_of(1.0), 19);
        assert_eq!(bins.bin_of(1.000_001), 19);
        for b in 0..20 {
            let edge = b as f64 / 20.0;
            if b > 0 {
                assert_eq!(bins.bin_of(edge), b - 1, "edge {edge}");
            }
            assert_eq!(bins.bin_of(edge + 1e-9), b, "just above {edge}");
        }
    }

    #[test]
    fn perfectly_calibrated_and_empty_give_zero() {
        // Two pixels at confidence .5: one right, one wrong.
        let probs = Array3::from_shape_fn((2, 1, 2), |_| 0.5f32);
        let mut bins = CalibrationBins::with_options(2, 20, None).unwrap();
        bins.add(probs.view(), arr2(&[[0u8, 1]]).view()).unwrap();
        assert_eq!(bins.ece(), 0.0);
        assert_eq!(CalibrationBins::new(2).unwrap().ece(), 0.0);
    }

    #[test]
    fn bad_input_is_rejected() {
        let mut bins = CalibrationBins::new(3).unwrap();
        let (mut probs, gt) = hand_case();
        assert!(matches!(
            bins.add(probs.slice(ndarray::s![..2, .., ..]), gt.view()),
            Err(MetricsError::ClassCount {
                expected: 3,
                got: 2
            })
        ));
        assert!(matches!(
            bins.add(probs.slice(ndarray::s![.., .., ..3]), gt.view()),
            Err(MetricsError::ShapeMismatch {
                other_name: "probabilities",
                ..
            })
        ));
        probs[(2, 0, 4)] = f32::NAN;
        assert!(matches!(
            bins.add(probs.view(), gt.view()),
            Err(MetricsError::NonFinite {
                class: 2,
                row: 0,
                col: 4,
                ..
            })
        ));
        let (probs, _) = hand_case();
        assert!(matches!(
            bins.add(probs.view(), arr2(&[[2u8, 2, 1, 3, 1, 0, 0]]).view()),
            Err(MetricsError::LabelOutOfRange {
                label: 3,
                col: 3,
                ..
            })
        ));
        assert_eq!(bins.total(), 0);
        assert!(matches!(
            CalibrationBins::with_options(3, 0, None),
            Err(MetricsError::NumBins(0))
        ));
        let other = CalibrationBins::with_options(3, 10, Some(0)).unwrap();
        assert!(matches!(
            bins.merge(&other),
            Err(MetricsError::Incompatible { .. })
        ));
    }
}
