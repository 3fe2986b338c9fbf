//! The feature bank: every encoder feature vector of every labelled image.

use crate::NoveltyError;
use ndarray::{ArrayView2, ArrayView3, Axis};

/// All feature vectors (rows, dimension `d`) of all labelled images, row-major in one
/// buffer: `len() x dim()` f32, the layout the exact path multiplies directly.
#[derive(Debug, Clone, PartialEq)]
pub struct FeatureBank {
    dim: usize,
    rows: Vec<f32>,
}

impl FeatureBank {
    /// An empty bank of `dim`-dimensional vectors.
    #[must_use]
    pub fn new(dim: usize) -> Self {
        Self {
            dim,
            rows: Vec::new(),
        }
    }

    /// Adds one image's features: `features` is `C x h x w` (`C = dim`), one vector per
    /// spatial cell, as the segmenter returns it; cells are added row-major (`y`, then `x`),
    /// the order [`crate::NoveltyScorer::score_image`] scores them in.
    pub fn push_image(&mut self, features: ArrayView3<f32>) -> Result<(), NoveltyError> {
        image_rows(features, self.dim, |rows| self.push_rows(rows))
    }

    /// Adds the rows of `rows` (`n x dim`), one vector each.
    pub fn push_rows(&mut self, rows: ArrayView2<f32>) -> Result<(), NoveltyError> {
        check_rows("bank rows (n x d)", rows, self.dim)?;
        self.rows.reserve(rows.len());
        for row in rows.axis_iter(Axis(0)) {
            self.rows.extend(row.iter());
        }
        Ok(())
    }

    /// Number of vectors.
    #[must_use]
    pub fn len(&self) -> usize {
        self.rows.len().checked_div(self.dim).unwrap_or(0)
    }

    /// Whether the bank holds no vector (every score is then 0).
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.rows.is_empty()
    }

    /// Dimension of every vector.
    #[must_use]
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// Bytes of the stored vectors (`4 x len x dim`); the paper's 250 images of 2,500
    /// 128-d cells take 320 MB.
    #[must_use]
    pub fn memory_bytes(&self) -> usize {
        self.rows.len() * size_of::<f32>()
    }

    /// The vectors, row-major `len x dim`.
    #[must_use]
    pub fn as_slice(&self) -> &[f32] {
        &self.rows
    }

    pub(crate) fn into_rows(self) -> Vec<f32> {
        self.rows
    }
}

/// `rows` must be `n x dim` and finite (a NaN would poison every score it touches).
pub(crate) fn check_rows(
    what: &'static str,
    rows: ArrayView2<f32>,
    dim: usize,
) -> Result<(), NoveltyError> {
    if rows.ncols() != dim {
        return Err(NoveltyError::Dimension {
            what,
            shape: rows.shape().to_vec(),
            dim,
        });
    }
    if let Some((row, _)) = rows
        .axis_iter(Axis(0))
        .enumerate()
        .find(|(_, r)| r.iter().any(|v| !v.is_finite()))
    {
        return Err(NoveltyError::NonFinite { what, row });
    }
    Ok(())
}

/// The `C x h x w` features as `h w x C` rows, cells row-major.
pub(crate) fn image_rows<R>(
    features: ArrayView3<f32>,
    dim: usize,
    f: impl FnOnce(ArrayView2<f32>) -> Result<R, NoveltyError>,
) -> Result<R, NoveltyError> {
    let (c, h, w) = features.dim();
    if c != dim {
        return Err(NoveltyError::Dimension {
            what: "image features (C x h x w)",
            shape: vec![c, h, w],
            dim,
        });
    }
    // Borrowed when already standard layout, else one copy.
    let standard = features.as_standard_layout();
    let cells = standard
        .view()
        .into_shape_with_order((c, h * w))
        .expect("a standard-layout array reshapes");
    f(cells.reversed_axes())
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::{Array3, array};

    #[test]
    fn push_image_adds_cells_row_major() {
        // C = 2, h = 2, w = 3: cell (y, x) holds (10 y + x, -(10 y + x)).
        let f = Array3::from_shape_fn((2, 2, 3), |(c, y, x)| {
            let v = (10 * y + x) as f32;
            if c == 0 { v } else { -v }
        });
        let mut bank = FeatureBank::new(2);
        assert!(bank.is_empty());
        bank.push_image(f.view()).unwrap();
        // The same cells from a non-standard (permuted) layout.
        let permuted = f.view().permuted_axes([0, 2, 1]).to_owned();
        let permuted = permuted.view().permuted_axes([0, 2, 1]);
        bank.push_image(permuted).unwrap();
        let once = [0., 0., 1., -1., 2., -2., 10., -10., 11., -11., 12., -12.];
        assert_eq!(bank.as_slice(), [once, once].concat());
        assert_eq!((bank.len(), bank.dim(), bank.memory_bytes()), (12, 2, 96));
    }

    #[test]
    fn wrong_shapes_and_non_finite_values_are_errors() {
        let mut bank = FeatureBank::new(3);
        let e = bank
            .push_image(Array3::zeros((2, 4, 5)).view())
            .unwrap_err();
        assert_eq!(
            e.to_string(),
            "image features (C x h x w) of shape [2, 4, 5] do not match the bank's 3-d vectors"
        );
        let e = bank
            .push_rows(array![[0.0, 1.0, 2.0], [0.0, f32::NAN, 1.0]].view())
            .unwrap_err();
        assert_eq!(
            e.to_string(),
            "bank rows (n x d) hold a non-finite value in row 1"
        );
        assert!(bank.is_empty(), "a rejected push adds nothing");
    }
}
