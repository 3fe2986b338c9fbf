//! Region impurity (how mixed the predicted classes are around a pixel) and the
//! `k x k` box sum of a map, both with the zero padding of the reference's convolution:
//! at the image's edges only the in-image pixels of a window count.

use crate::AnnotateError;
use crate::config::validate_kernel_size;
use crate::input::{check_map, check_probs};
use ndarray::{Array2, ArrayView2, ArrayView3, Axis};
use std::ops::{Add, Range, Sub};

/// Offset of the reference's `log(p + 1e-6)`, which keeps an absent class's term at 0.
const LOG_OFFSET: f64 = 1e-6;

/// Region impurity of every pixel: with `n_c` the pixels of predicted class `c` (argmax
/// of `probs`, ties to the lowest class) in the `kernel_size` window around the pixel,
/// `p_c = n_c / sum_c n_c` and `RI = -sum_c p_c ln(p_c + 1e-6)`. 0 (to -1e-6) in a
/// window of one class, up to about `ln K` where the classes are evenly mixed. `probs`
/// is `K x H x W`; errors: `K = 0`, an empty image, a non-finite probability, an even or
/// zero `kernel_size`. Time `O(K H W)` whatever the kernel, memory `O(H W)` besides `probs`.
pub fn region_impurity(
    probs: ArrayView3<'_, f32>,
    kernel_size: usize,
) -> Result<Array2<f32>, AnnotateError> {
    check_probs(probs)?;
    validate_kernel_size(kernel_size)?;
    Ok(impurity_of_valid(probs, kernel_size))
}

/// Sum of `map` over the `kernel_size` window around every pixel (unnormalised: edge
/// windows hold fewer pixels, as the reference's convolution of ones). Errors: an empty
/// or non-finite map, an even or zero `kernel_size`. Time `O(H W)` whatever the kernel.
pub fn box_sum(map: ArrayView2<'_, f32>, kernel_size: usize) -> Result<Array2<f32>, AnnotateError> {
    check_map("map (H x W)", map)?;
    validate_kernel_size(kernel_size)?;
    Ok(box_sum_of_valid(map, kernel_size))
}

/// [`region_impurity`] of probabilities and a kernel already checked.
pub(crate) fn impurity_of_valid(probs: ArrayView3<'_, f32>, kernel_size: usize) -> Array2<f32> {
    let (classes, height, width) = probs.dim();
    let predicted = argmax(probs);
    let radius = kernel_size / 2;
    let rows: Vec<usize> = (0..height).map(|r| span(r, radius, height).len()).collect();
    let cols: Vec<usize> = (0..width).map(|c| span(c, radius, width).len()).collect();
    // Most windows are whole: their terms come from a table of the same values.
    let full = kernel_size.min(height) * kernel_size.min(width);
    let full_terms: Vec<f64> = (0..=full).map(|n| term(n, full)).collect();
    let mut present = vec![false; classes];
    for &class in &predicted {
        present[class] = true;
    }
    let mut impurity = vec![0.0f64; height * width];
    let mut one_hot = vec![0usize; height * width];
    for class in (0..classes).filter(|&c| present[c]) {
        for (hot, &c) in one_hot.iter_mut().zip(&predicted) {
            *hot = usize::from(c == class);
        }
        let counts = window_sums(&one_hot, width, radius);
        let lines = impurity
            .chunks_exact_mut(width)
            .zip(counts.chunks_exact(width));
        for (row, (impurity_line, count_line)) in lines.enumerate() {
            for ((ri, &count), &col) in impurity_line.iter_mut().zip(count_line).zip(&cols) {
                if count > 0 {
                    let area = rows[row] * col;
                    *ri += if area == full {
                        full_terms[count]
                    } else {
                        term(count, area)
                    };
                }
            }
        }
    }
    Array2::from_shape_fn((height, width), |(r, c)| impurity[r * width + c] as f32)
}

/// One class's share of the impurity: `-p ln(p + 1e-6)` with `p = count / area`.
fn term(count: usize, area: usize) -> f64 {
    let p = count as f64 / area as f64;
    -p * (p + LOG_OFFSET).ln()
}

/// [`box_sum`] of a non-empty map and a kernel already checked, summed in `f64`.
pub(crate) fn box_sum_of_valid(map: ArrayView2<'_, f32>, kernel_size: usize) -> Array2<f32> {
    let (height, width) = map.dim();
    let values: Vec<f64> = map.iter().map(|&v| f64::from(v)).collect();
    let sums = window_sums(&values, width, kernel_size / 2);
    Array2::from_shape_fn((height, width), |(r, c)| sums[r * width + c] as f32)
}

/// Predicted class of every pixel, row-major: the argmax over the classes of finite
/// `probs` (`K >= 1`), the lowest class on ties.
pub(crate) fn argmax(probs: ArrayView3<'_, f32>) -> Vec<usize> {
    let mut best: Vec<f32> = probs.index_axis(Axis(0), 0).iter().copied().collect();
    let mut predicted = vec![0; best.len()];
    for (class, layer) in probs.outer_iter().enumerate().skip(1) {
        for ((best, predicted), &p) in best.iter_mut().zip(&mut predicted).zip(&layer) {
            if p > *best {
                *best = p;
                *predicted = class;
            }
        }
    }
    predicted
}

/// Sum of `values` (row-major, `width > 0` columns) over the in-image part of each
/// pixel's window of `radius`: running sums along every row, then along every column of
/// those (exact for integers).
fn window_sums<T>(values: &[T], width: usize, radius: usize) -> Vec<T>
where
    T: Copy + Default + Add<Output = T> + Sub<Output = T>,
{
    let mut across = vec![T::default(); values.len()];
    for (line, out) in values
        .chunks_exact(width)
        .zip(across.chunks_exact_mut(width))
    {
        // Before pixel i is written, `sum` holds the window of i without its last pixel.
        let mut sum = line[..radius.min(width)]
            .iter()
            .fold(T::default(), |sum, &v| sum + v);
        for (i, out) in out.iter_mut().enumerate() {
            if let Some(&entering) = line.get(i.saturating_add(radius)) {
                sum = sum + entering;
            }
            *out = sum;
            if let Some(leaving) = i.checked_sub(radius) {
                sum = sum - line[leaving];
            }
        }
    }
    // The same along the columns, a whole row at a time.
    let rows: Vec<&[T]> = across.chunks_exact(width).collect();
    let mut sum = vec![T::default(); width];
    for row in &rows[..radius.min(rows.len())] {
        add_row(&mut sum, row, Add::add);
    }
    let mut sums = Vec::with_capacity(values.len());
    for i in 0..rows.len() {
        if let Some(entering) = rows.get(i.saturating_add(radius)) {
            add_row(&mut sum, entering, Add::add);
        }
        sums.extend_from_slice(&sum);
        if let Some(leaving) = i.checked_sub(radius) {
            add_row(&mut sum, rows[leaving], Sub::sub);
        }
    }
    sums
}

/// `sum[c] = op(sum[c], row[c])` for every column.
fn add_row<T: Copy>(sum: &mut [T], row: &[T], op: impl Fn(T, T) -> T) {
    for (s, &v) in sum.iter_mut().zip(row) {
        *s = op(*s, v);
    }
}

/// The in-image part `[i - radius, i + radius]` of an axis of `len` pixels.
fn span(i: usize, radius: usize, len: usize) -> Range<usize> {
    i.saturating_sub(radius)..i.saturating_add(radius).saturating_add(1).min(len)
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use ndarray::{Array3, array};
    use proptest::prelude::*;

    /// One-hot probabilities (`K x H x W`) of a label image.
    pub(crate) fn one_hot(labels: &Array2<usize>, classes: usize) -> Array3<f32> {
        let (h, w) = labels.dim();
        Array3::from_shape_fn((classes, h, w), |(c, r, col)| {
            f32::from(u8::from(labels[(r, col)] == c))
        })
    }

    fn close(a: f32, b: f64) -> bool {
        (f64::from(a) - b).abs() < 1e-6
    }

    #[test]
    fn hand_computed_impurity_of_a_3x3_image() {
        let labels = array![[0, 0, 1], [0, 2, 1], [1, 1, 1]];
        let ri = region_impurity(one_hot(&labels, 3).view(), 3).unwrap();
        // Centre: the whole image, 3 x class 0, 5 x class 1, 1 x class 2.
        assert!(close(ri[(1, 1)], 0.936_885_307_545_915_9), "{}", ri[(1, 1)]);
        // Corner (0, 0): rows 0-1, columns 0-1: 0 0 / 0 2, counts (3, 1) of 4.
        assert!(close(ri[(0, 0)], 0.562_333_144_621_475), "{}", ri[(0, 0)]);
        // Edge (0, 1): rows 0-1, columns 0-2: 0 0 1 / 0 2 1, counts (3, 2, 1) of 6.
        assert!(close(ri[(0, 1)], 1.011_401_264_712_851_6), "{}", ri[(0, 1)]);
        // Corner (2, 2): 2 1 / 1 1, counts (1, 3) of 4.
        assert!(close(ri[(2, 2)], 0.562_333_144_621_475), "{}", ri[(2, 2)]);
        // Edge (2, 1): 0 2 1 / 1 1 1, counts (1, 4, 1) of 6.
        let p = [1.0 / 6.0, 4.0 / 6.0, 1.0 / 6.0];
        let expected: f64 = p.iter().map(|p| -p * (p + 1e-6f64).ln()).sum();
        assert!(close(ri[(2, 1)], expected), "{} vs {expected}", ri[(2, 1)]);
    }

    #[test]
    fn hand_computed_impurity_of_a_4x4_image_with_a_5x5_window() {
        // Two columns of class 0, two of class 1 (class 2 absent).
        let labels = array![[0, 0, 1, 1], [0, 0, 1, 1], [0, 0, 1, 1], [0, 0, 1, 1]];
        let probs = one_hot(&labels, 3);
        let ri = region_impurity(probs.view(), 5).unwrap();
        // (1, 1): rows 0-3, columns 0-3: 8 and 8 of 16.
        assert!(close(ri[(1, 1)], 0.693_145_180_561_945_3));
        // (0, 0): rows 0-2, columns 0-2: 6 x class 0, 3 x class 1.
        let p: [f64; 2] = [6.0 / 9.0, 3.0 / 9.0];
        let expected: f64 = p.iter().map(|p| -p * (p + 1e-6).ln()).sum();
        assert!(close(ri[(0, 0)], expected));
        // A 1 x 1 window holds one class: -ln(1 + 1e-6).
        let pure = region_impurity(probs.view(), 1).unwrap();
        assert!(pure.iter().all(|&v| close(v, -9.999_994_999_180_668e-7)));
    }

    proptest! {
        #[test]
        fn window_sums_match_brute_force(
            h in 1usize..14, w in 1usize..14, classes in 1usize..5,
            k in prop::sample::select(vec![1usize, 3, 5, 7, 9, 31]), seed in 0u64..10_000,
        ) {
            let labels = Array2::from_shape_fn((h, w), |(r, c)| {
                ((r * 7 + c * 13 + r * c + seed as usize) / 3) % classes
            });
            let uncertainty = labels.mapv(|l| l as f32 * 0.3 + 0.1);
            let ri = region_impurity(one_hot(&labels, classes).view(), k).unwrap();
            let summed = box_sum(uncertainty.view(), k).unwrap();
            let radius = k / 2;
            for ((r, c), &got) in ri.indexed_iter() {
                let mut counts = vec![0usize; classes];
                let mut sum = 0.0f64;
                for wr in r.saturating_sub(radius)..(r + radius + 1).min(h) {
                    for wc in c.saturating_sub(radius)..(c + radius + 1).min(w) {
                        counts[labels[(wr, wc)]] += 1;
                        sum += f64::from(uncertainty[(wr, wc)]);
                    }
                }
                let area: usize = counts.iter().sum();
                let expected: f64 = counts
                    .iter()
                    .filter(|&&n| n > 0)
                    .map(|&n| {
                        let p = n as f64 / area as f64;
                        -p * (p + 1e-6).ln()
                    })
                    .sum();
                prop_assert!(close(got, expected), "({r}, {c}): {got} vs {expected}");
                prop_assert!((f64::from(summed[(r, c)]) - sum).abs() < 1e-5);
            }
        }
    }

    #[test]
    fn argmax_ties_go_to_the_lowest_class() {
        let mut probs = Array3::<f32>::zeros((3, 1, 3));
        // Pixel 0: classes 1 and 2 tie; pixel 1: all tie; pixel 2: class 2 wins.
        probs[(1, 0, 0)] = 0.5;
        probs[(2, 0, 0)] = 0.5;
        probs[(2, 0, 2)] = 0.1;
        assert_eq!(argmax(probs.view()), [1, 0, 2]);
    }

    #[test]
    fn box_sum_counts_only_in_image_pixels() {
        let ones = Array2::<f32>::ones((3, 3));
        assert_eq!(
            box_sum(ones.view(), 3).unwrap(),
            array![[4.0, 6.0, 4.0], [6.0, 9.0, 6.0], [4.0, 6.0, 4.0]]
        );
        let map = array![[1.0f32, 2.0], [3.0, 4.0]];
        assert_eq!(box_sum(map.view(), 1).unwrap(), map);
        // A window wider than the image covers all of it.
        assert_eq!(
            box_sum(map.view(), 7).unwrap(),
            Array2::from_elem((2, 2), 10.0)
        );
    }

    #[test]
    fn bad_input_is_an_error() {
        let probs = Array3::<f32>::zeros((2, 2, 2));
        assert!(matches!(
            region_impurity(probs.view(), 2),
            Err(AnnotateError::Config(e)) if e.key == "kernel_size"
        ));
        assert_eq!(
            region_impurity(Array3::<f32>::zeros((0, 2, 2)).view(), 3),
            Err(AnnotateError::NoClasses)
        );
        let mut nan = probs.clone();
        nan[(0, 1, 0)] = f32::NAN;
        assert!(matches!(
            region_impurity(nan.view(), 3),
            Err(AnnotateError::NonFinite { position, .. }) if position == [0, 1, 0]
        ));
        assert!(matches!(
            box_sum(Array2::<f32>::zeros((2, 0)).view(), 3),
            Err(AnnotateError::EmptyImage {
                height: 2,
                width: 0
            })
        ));
        assert!(box_sum(array![[f32::NEG_INFINITY]].view(), 3).is_err());
        assert!(box_sum(array![[1.0f32]].view(), 0).is_err());
    }
}
