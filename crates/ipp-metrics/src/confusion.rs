use crate::{MetricsError, Result};
use ndarray::{Array2, ArrayView2, Zip};

/// Checks a class count and ignore index shared by both accumulators.
pub(crate) fn check_classes(num_classes: usize, ignore_index: Option<u8>) -> Result<()> {
    if !(1..=256).contains(&num_classes) {
        return Err(MetricsError::NumClasses(num_classes));
    }
    match ignore_index {
        Some(ignore) if usize::from(ignore) >= num_classes => Err(MetricsError::IgnoreIndex {
            ignore,
            num_classes,
        }),
        _ => Ok(()),
    }
}

/// Finds the first label `>= num_classes` so the error can say where it is.
pub(crate) fn check_labels(
    labels: ArrayView2<'_, u8>,
    num_classes: usize,
    what: &'static str,
) -> Result<()> {
    // Fast path: one max over the image, the position is searched only on failure.
    let max = labels.iter().copied().max().unwrap_or(0);
    if usize::from(max) < num_classes {
        return Ok(());
    }
    let ((row, col), &label) = labels
        .indexed_iter()
        .find(|&(_, &l)| usize::from(l) >= num_classes)
        .expect("the maximum label is out of range, so some label is");
    Err(MetricsError::LabelOutOfRange {
        what,
        label,
        row,
        col,
        num_classes,
    })
}

pub(crate) fn check_same_shape(
    ground_truth: ArrayView2<'_, u8>,
    other_name: &'static str,
    other: (usize, usize),
) -> Result<()> {
    if ground_truth.dim() == other {
        Ok(())
    } else {
        Err(MetricsError::ShapeMismatch {
            ground_truth: ground_truth.dim(),
            other_name,
            other,
        })
    }
}

/// `K x K` pixel counts, rows = ground truth, columns = prediction, summed over
/// any number of images, as the reference's. All pixels are counted, the ignore
/// class included; each metric drops the ignore class the way the reference does.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ConfusionMatrix {
    counts: Array2<u64>,
    ignore_index: Option<u8>,
}

/// Per-class pixel counts with ground-truth pixels of the ignore class dropped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct ClassCounts {
    tp: u64,
    fp: u64,
    fn_: u64,
}

/// `num / den`, 0 where the denominator is 0 (the reference's convention for empty classes).
fn ratio(num: u64, den: u64) -> f64 {
    if den == 0 {
        0.0
    } else {
        num as f64 / den as f64
    }
}

impl ConfusionMatrix {
    /// An empty matrix with the reference's ignore class 0 (Potsdam "boundary").
    pub fn new(num_classes: usize) -> Result<Self> {
        Self::with_ignore_index(num_classes, Some(0))
    }

    /// An empty matrix; `None` evaluates every class.
    pub fn with_ignore_index(num_classes: usize, ignore_index: Option<u8>) -> Result<Self> {
        check_classes(num_classes, ignore_index)?;
        Ok(Self {
            counts: Array2::zeros((num_classes, num_classes)),
            ignore_index,
        })
    }

    /// Rebuilds a matrix from stored counts (e.g. a report's `confusion_matrix`).
    pub fn from_counts(counts: Array2<u64>, ignore_index: Option<u8>) -> Result<Self> {
        let (rows, cols) = counts.dim();
        if rows != cols {
            return Err(MetricsError::NotSquare { rows, cols });
        }
        check_classes(rows, ignore_index)?;
        Ok(Self {
            counts,
            ignore_index,
        })
    }

    /// Classes `K`: the matrix is `K x K`.
    #[must_use]
    pub fn num_classes(&self) -> usize {
        self.counts.nrows()
    }

    /// Class every metric leaves out; `None` when every class counts.
    #[must_use]
    pub fn ignore_index(&self) -> Option<u8> {
        self.ignore_index
    }

    /// Raw counts, `[ground truth, prediction]`.
    #[must_use]
    pub fn counts(&self) -> ArrayView2<'_, u64> {
        self.counts.view()
    }

    /// Number of pixels added, ignore class included.
    #[must_use]
    pub fn total(&self) -> u64 {
        self.counts.sum()
    }

    /// Adds one image. Both label maps are `H x W` class indices; on error the
    /// matrix is unchanged.
    pub fn add(
        &mut self,
        ground_truth: ArrayView2<'_, u8>,
        prediction: ArrayView2<'_, u8>,
    ) -> Result<()> {
        check_same_shape(ground_truth, "prediction", prediction.dim())?;
        let k = self.num_classes();
        check_labels(ground_truth, k, "ground-truth")?;
        check_labels(prediction, k, "predicted")?;
        Zip::from(ground_truth)
            .and(prediction)
            .for_each(|&g, &p| self.counts[(usize::from(g), usize::from(p))] += 1);
        Ok(())
    }

    /// Adds another matrix's counts (e.g. from another thread or test split).
    pub fn merge(&mut self, other: &Self) -> Result<()> {
        if self.num_classes() != other.num_classes() {
            return Err(MetricsError::Incompatible {
                what: "numbers of classes",
                left: self.num_classes().to_string(),
                right: other.num_classes().to_string(),
            });
        }
        if self.ignore_index != other.ignore_index {
            return Err(MetricsError::Incompatible {
                what: "ignore indices",
                left: format!("{:?}", self.ignore_index),
                right: format!("{:?}", other.ignore_index),
            });
        }
        self.counts += &other.counts;
        Ok(())
    }

    fn is_ignored(&self, class: usize) -> bool {
        self.ignore_index.is_some_and(|i| usize::from(i) == class)
    }

    /// Classes the macro averages run over: all but the ignore class.
    fn evaluated_classes(&self) -> impl Iterator<Item = usize> + '_ {
        (0..self.num_classes()).filter(|&c| !self.is_ignored(c))
    }

    fn class_counts(&self, class: usize) -> ClassCounts {
        if self.is_ignored(class) {
            // Its ground-truth row is dropped, so it has no true positives or misses;
            // every prediction of it on an evaluated pixel is a false positive.
            let fp = self
                .evaluated_classes()
                .map(|r| self.counts[(r, class)])
                .sum();
            return ClassCounts { tp: 0, fp, fn_: 0 };
        }
        let tp = self.counts[(class, class)];
        let predicted: u64 = self
            .evaluated_classes()
            .map(|r| self.counts[(r, class)])
            .sum();
        let actual: u64 = self.counts.row(class).sum();
        ClassCounts {
            tp,
            fp: predicted - tp,
            fn_: actual - tp,
        }
    }

    fn per_class(&self, metric: impl Fn(ClassCounts) -> f64) -> Vec<f64> {
        (0..self.num_classes())
            .map(|c| metric(self.class_counts(c)))
            .collect()
    }

    /// Mean over all classes but the ignore class, empty classes counting as 0
    /// (as the reference's mIoU over classes 1..6).
    fn macro_mean(&self, per_class: &[f64]) -> f64 {
        let (sum, n) = self
            .evaluated_classes()
            .fold((0.0, 0usize), |(s, n), c| (s + per_class[c], n + 1));
        if n == 0 { 0.0 } else { sum / n as f64 }
    }

    /// trace / sum with the ignore class's row and column removed; 0 when empty.
    #[must_use]
    pub fn accuracy(&self) -> f64 {
        let (mut correct, mut total) = (0, 0);
        for r in self.evaluated_classes() {
            correct += self.counts[(r, r)];
            total += self
                .evaluated_classes()
                .map(|c| self.counts[(r, c)])
                .sum::<u64>();
        }
        ratio(correct, total)
    }

    /// IoU_c = tp / (tp + fp + fn) per class (index = class), ground-truth ignore
    /// pixels dropped, 0 where the union is 0. The ignore class's entry is 0.
    #[must_use]
    pub fn iou(&self) -> Vec<f64> {
        self.per_class(|c| ratio(c.tp, c.tp + c.fp + c.fn_))
    }

    /// Mean IoU over all classes but the ignore class.
    #[must_use]
    pub fn mean_iou(&self) -> f64 {
        self.macro_mean(&self.iou())
    }

    /// tp / (tp + fp) per class, 0 where nothing was predicted as the class.
    #[must_use]
    pub fn precision(&self) -> Vec<f64> {
        self.per_class(|c| ratio(c.tp, c.tp + c.fp))
    }

    /// tp / (tp + fn) per class, 0 where the class does not occur.
    #[must_use]
    pub fn recall(&self) -> Vec<f64> {
        self.per_class(|c| ratio(c.tp, c.tp + c.fn_))
    }

    /// 2 tp / (2 tp + fp + fn) per class (= harmonic mean of precision and recall), 0 where undefined.
    #[must_use]
    pub fn f1(&self) -> Vec<f64> {
        self.per_class(|c| ratio(2 * c.tp, 2 * c.tp + c.fp + c.fn_))
    }

    /// Mean precision over all classes but the ignore class, undefined ones counting 0.
    #[must_use]
    pub fn macro_precision(&self) -> f64 {
        self.macro_mean(&self.precision())
    }

    /// Mean recall over all classes but the ignore class, absent ones counting 0.
    #[must_use]
    pub fn macro_recall(&self) -> f64 {
        self.macro_mean(&self.recall())
    }

    /// Mean F1 over all classes but the ignore class, undefined ones counting 0.
    #[must_use]
    pub fn macro_f1(&self) -> f64 {
        self.macro_mean(&self.f1())
    }

    /// Counts divided by their row sum (rows with no pixels stay 0): row c is
    /// where ground-truth pixels of class c went, the diagonal is the recall.
    #[must_use]
    pub fn row_normalised(&self) -> Array2<f64> {
        let mut out = self.counts.mapv(|v| v as f64);
        for mut row in out.rows_mut() {
            let sum = row.sum();
            if sum > 0.0 {
                row /= sum;
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use ndarray::{Array2, arr2};

    /// K = 3, ignore class 0 (rows = ground truth, columns = prediction):
    /// ```text
    ///        p0 p1 p2
    ///   g0 [  5  1  2 ]   <- ground-truth ignore row: dropped everywhere
    ///   g1 [  1  6  3 ]
    ///   g2 [  0  2  4 ]
    /// ```
    fn hand_matrix() -> ConfusionMatrix {
        ConfusionMatrix::from_counts(arr2(&[[5, 1, 2], [1, 6, 3], [0, 2, 4]]), Some(0)).unwrap()
    }

    #[test]
    fn accuracy_drops_ignore_row_and_column() {
        // Rows/columns 1..2: [[6, 3], [2, 4]]: trace 10 / sum 15.
        assert_relative_eq!(hand_matrix().accuracy(), 10.0 / 15.0);
    }

    #[test]
    fn iou_precision_recall_f1_by_hand() {
        let m = hand_matrix();
        // class 1: tp 6, fp = (6 + 2) - 6 = 2 (g0 row dropped), fn = (1 + 6 + 3) - 6 = 4
        // class 2: tp 4, fp = (3 + 4) - 4 = 3, fn = (0 + 2 + 4) - 4 = 2
        let expect = |got: Vec<f64>, want: [f64; 3]| {
            for (g, w) in got.iter().zip(want) {
                assert_relative_eq!(*g, w, epsilon = 1e-12);
            }
        };
        expect(m.iou(), [0.0, 6.0 / 12.0, 4.0 / 9.0]);
        expect(m.precision(), [0.0, 6.0 / 8.0, 4.0 / 7.0]);
        expect(m.recall(), [0.0, 6.0 / 10.0, 4.0 / 6.0]);
        expect(m.f1(), [0.0, 12.0 / 18.0, 8.0 / 13.0]);
        assert_relative_eq!(m.mean_iou(), (0.5 + 4.0 / 9.0) / 2.0, epsilon = 1e-12);
        assert_relative_eq!(m.macro_precision(), 37.0 / 56.0, epsilon = 1e-12);
        assert_relative_eq!(m.macro_recall(), 19.0 / 30.0, epsilon = 1e-12);
        assert_relative_eq!(m.macro_f1(), 25.0 / 39.0, epsilon = 1e-12);
    }

    #[test]
    fn empty_classes_count_as_zero_in_macro_means() {
        // The hand matrix padded with class 3, never seen; class 4 only predicted once (on g1).
        let mut counts = Array2::zeros((5, 5));
        counts
            .slice_mut(ndarray::s![..3, ..3])
            .assign(&hand_matrix().counts());
        counts[(1, 4)] = 1;
        let m = ConfusionMatrix::from_counts(counts, Some(0)).unwrap();
        let iou = m.iou();
        assert_eq!((iou[3], iou[4]), (0.0, 0.0));
        assert_eq!(
            (m.precision()[3], m.recall()[3], m.f1()[3]),
            (0.0, 0.0, 0.0)
        );
        assert_eq!(m.precision()[4], 0.0); // predicted once, wrongly
        // class 1 gains a miss: fn 5, IoU 6 / 13; class 2 unchanged.
        assert_relative_eq!(iou[1], 6.0 / 13.0);
        assert_relative_eq!(
            m.mean_iou(),
            (6.0 / 13.0 + 4.0 / 9.0) / 4.0,
            epsilon = 1e-12
        );
        // The pixel predicted as class 4 is outside rows/columns removed by accuracy: 10 / 16.
        assert_relative_eq!(m.accuracy(), 10.0 / 16.0);
    }

    #[test]
    fn without_ignore_class_every_class_counts() {
        // [[3, 1], [2, 4]]: IoU0 = 3 / (3 + 2 + 1), IoU1 = 4 / (4 + 1 + 2)
        let m = ConfusionMatrix::from_counts(arr2(&[[3, 1], [2, 4]]), None).unwrap();
        assert_relative_eq!(m.accuracy(), 0.7);
        assert_relative_eq!(m.mean_iou(), (0.5 + 4.0 / 7.0) / 2.0, epsilon = 1e-12);
    }

    #[test]
    fn empty_matrix_gives_zeros() {
        let m = ConfusionMatrix::new(7).unwrap();
        assert_eq!((m.accuracy(), m.mean_iou(), m.macro_f1()), (0.0, 0.0, 0.0));
        let only_ignore = ConfusionMatrix::new(1).unwrap();
        assert_eq!(only_ignore.mean_iou(), 0.0);
    }

    #[test]
    fn add_counts_pixels_rows_truth_columns_prediction() {
        let mut m = ConfusionMatrix::new(3).unwrap();
        let gt = arr2(&[[0u8, 1, 2], [1, 1, 2]]);
        let pred = arr2(&[[1u8, 1, 0], [2, 1, 2]]);
        m.add(gt.view(), pred.view()).unwrap();
        assert_eq!(m.counts(), arr2(&[[0, 1, 0], [0, 2, 1], [1, 0, 1]]));
        assert_eq!(m.total(), 6);
        // Adding the transposed view works too (strided input).
        m.add(gt.t(), pred.t()).unwrap();
        assert_eq!(m.total(), 12);
    }

    #[test]
    fn bad_input_is_rejected_and_leaves_counts_unchanged() {
        let mut m = ConfusionMatrix::new(3).unwrap();
        let gt = arr2(&[[0u8, 1], [1, 2]]);
        let err = m.add(gt.view(), arr2(&[[0u8, 1, 2]]).view()).unwrap_err();
        assert!(matches!(
            err,
            MetricsError::ShapeMismatch {
                ground_truth: (2, 2),
                other: (1, 3),
                ..
            }
        ));
        let err = m
            .add(gt.view(), arr2(&[[0u8, 1], [7, 2]]).view())
            .unwrap_err();
        assert!(
            matches!(
                err,
                MetricsError::LabelOutOfRange {
                    label: 7,
                    row: 1,
                    col: 0,
                    ..
                }
            ),
            "{err}"
        );
        assert_eq!(m.total(), 0);
        assert!(matches!(
            ConfusionMatrix::new(0),
            Err(MetricsError::NumClasses(0))
        ));
        assert!(matches!(
            ConfusionMatrix::new(257),
            Err(MetricsError::NumClasses(257))
        ));
        assert!(matches!(
            ConfusionMatrix::with_ignore_index(3, Some(3)),
            Err(MetricsError::IgnoreIndex {
                ignore: 3,
                num_classes: 3
            })
        ));
        assert!(matches!(
            ConfusionMatrix::from_counts(Array2::zeros((2, 3)), None),
            Err(MetricsError::NotSquare { rows: 2, cols: 3 })
        ));
    }

    #[test]
    fn merge_sums_and_checks_compatibility() {
        let mut a = hand_matrix();
        a.merge(&hand_matrix()).unwrap();
        assert_eq!(a.counts(), hand_matrix().counts().mapv(|v| 2 * v));
        let other_k = ConfusionMatrix::new(4).unwrap();
        assert!(matches!(
            a.merge(&other_k),
            Err(MetricsError::Incompatible { .. })
        ));
        let other_ignore = ConfusionMatrix::with_ignore_index(3, None).unwrap();
        assert!(matches!(
            a.merge(&other_ignore),
            Err(MetricsError::Incompatible { .. })
        ));
    }

    #[test]
    fn row_normalised_rows_sum_to_one() {
        let n = hand_matrix().row_normalised();
        assert_relative_eq!(n[(1, 1)], 0.6);
        for row in n.rows() {
            assert_relative_eq!(row.sum(), 1.0, epsilon = 1e-12);
        }
        assert_eq!(ConfusionMatrix::new(2).unwrap().row_normalised().sum(), 0.0);
    }
}
