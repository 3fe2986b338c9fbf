use crate::CellRect;
use ndarray::{Array2, ArrayView2};

/// Summed-area table: the sum of any axis-aligned block in O(1).
/// Accumulates in f64 so that a 6000x6000 f32 layer loses no precision.
#[derive(Debug, Clone)]
pub struct SummedAreaTable {
    /// `(h+1) x (w+1)`, zero first row and column.
    table: Array2<f64>,
}

impl SummedAreaTable {
    /// The table of `values` (`rows x cols`), built in one pass.
    #[must_use]
    pub fn new<T: Copy + Into<f64>>(values: ArrayView2<'_, T>) -> Self {
        let (h, w) = values.dim();
        let mut table = Array2::<f64>::zeros((h + 1, w + 1));
        for r in 0..h {
            let mut row_sum = 0.0;
            for c in 0..w {
                row_sum += values[(r, c)].into();
                table[(r + 1, c + 1)] = table[(r, c + 1)] + row_sum;
            }
        }
        Self { table }
    }

    /// Shape `(rows, cols)` of the summed layer.
    #[must_use]
    pub fn dim(&self) -> (usize, usize) {
        let (h, w) = self.table.dim();
        (h - 1, w - 1)
    }

    /// Sum over `block`, which must lie inside the layer (clamped otherwise).
    #[must_use]
    pub fn sum(&self, block: &CellRect) -> f64 {
        let (h, w) = self.dim();
        let (r0, r1) = (block.r0.min(h), block.r1.min(h));
        let (c0, c1) = (block.c0.min(w), block.c1.min(w));
        if r1 <= r0 || c1 <= c0 {
            return 0.0;
        }
        let t = &self.table;
        t[(r1, c1)] - t[(r0, c1)] - t[(r1, c0)] + t[(r0, c0)]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn block_sums_match_brute_force(
            h in 1usize..12, w in 1usize..12, seed in 0u64..1000,
            r0 in 0usize..12, r1 in 0usize..13, c0 in 0usize..12, c1 in 0usize..13,
        ) {
            let values = Array2::from_shape_fn((h, w), |(r, c)| ((r * 31 + c * 17 + seed as usize) % 7) as f32 * 0.5);
            let sat = SummedAreaTable::new(values.view());
            let block = CellRect { r0, c0, r1, c1 };
            let mut expected = 0.0f64;
            for r in r0..r1.min(h) {
                for c in c0..c1.min(w) {
                    expected += f64::from(values[(r, c)]);
                }
            }
            prop_assert!((sat.sum(&block) - expected).abs() < 1e-9);
        }
    }
}
