//! One image's checked input to the samplers: its class probabilities, uncertainty and
//! sampling mask, of one shape and finite, so no sampler meets a NaN or a mismatch.

use crate::AnnotateError;
use ndarray::{ArrayView, ArrayView2, ArrayView3, Dimension, IntoDimension};

/// The segmenter's output for one image and the pixels that may be labelled, checked
/// once by [`ImageScores::new`].
#[derive(Debug, Clone, Copy)]
pub struct ImageScores<'a> {
    probs: ArrayView3<'a, f32>,
    uncertainty: ArrayView2<'a, f32>,
    sampling_mask: ArrayView2<'a, bool>,
}

impl<'a> ImageScores<'a> {
    /// Checks and wraps `probs` (`K x H x W`), `uncertainty` (`H x W`, e.g. the BALD
    /// mutual information) and `sampling_mask` (`H x W`, true where a pixel may be
    /// chosen). Errors: `K = 0`, an empty image, a shape mismatch, or a non-finite
    /// probability or uncertainty (naming its index).
    pub fn new(
        probs: ArrayView3<'a, f32>,
        uncertainty: ArrayView2<'a, f32>,
        sampling_mask: ArrayView2<'a, bool>,
    ) -> Result<Self, AnnotateError> {
        check_probs(probs)?;
        let (_, height, width) = probs.dim();
        check_shape("uncertainty (H x W)", uncertainty.shape(), &[height, width])?;
        check_shape(
            "sampling mask (H x W)",
            sampling_mask.shape(),
            &[height, width],
        )?;
        check_finite("uncertainty (H x W)", uncertainty)?;
        Ok(Self {
            probs,
            uncertainty,
            sampling_mask,
        })
    }

    /// The class probabilities, `K x H x W`.
    #[must_use]
    pub fn probs(&self) -> ArrayView3<'a, f32> {
        self.probs
    }

    /// The per-pixel uncertainty, `H x W`.
    #[must_use]
    pub fn uncertainty(&self) -> ArrayView2<'a, f32> {
        self.uncertainty
    }

    /// The pixels that may be chosen, `H x W`.
    #[must_use]
    pub fn sampling_mask(&self) -> ArrayView2<'a, bool> {
        self.sampling_mask
    }

    /// `(H, W)`.
    #[must_use]
    pub fn dim(&self) -> (usize, usize) {
        self.uncertainty.dim()
    }
}

/// Probabilities must have a class, a pixel and only finite values.
pub(crate) fn check_probs(probs: ArrayView3<'_, f32>) -> Result<(), AnnotateError> {
    let (classes, height, width) = probs.dim();
    if classes == 0 {
        return Err(AnnotateError::NoClasses);
    }
    if height == 0 || width == 0 {
        return Err(AnnotateError::EmptyImage { height, width });
    }
    check_finite("probabilities (K x H x W)", probs)
}

/// A map (uncertainty) must have a pixel and only finite values.
pub(crate) fn check_map(what: &'static str, map: ArrayView2<'_, f32>) -> Result<(), AnnotateError> {
    let (height, width) = map.dim();
    if height == 0 || width == 0 {
        return Err(AnnotateError::EmptyImage { height, width });
    }
    check_finite(what, map)
}

/// [`AnnotateError::Shape`] unless `found == expected`.
pub(crate) fn check_shape(
    what: &'static str,
    found: &[usize],
    expected: &[usize],
) -> Result<(), AnnotateError> {
    if found == expected {
        Ok(())
    } else {
        Err(AnnotateError::Shape {
            what,
            found: found.to_vec(),
            expected: expected.to_vec(),
        })
    }
}

/// [`AnnotateError::NonFinite`] at the first NaN or infinity, in logical order.
fn check_finite<D: Dimension>(
    what: &'static str,
    values: ArrayView<'_, f32, D>,
) -> Result<(), AnnotateError> {
    // The fast scan first; the indexed one (slower) only to name the bad value.
    if values.iter().all(|v| v.is_finite()) {
        return Ok(());
    }
    match values.indexed_iter().find(|(_, v)| !v.is_finite()) {
        None => Ok(()),
        Some((index, _)) => Err(AnnotateError::NonFinite {
            what,
            position: index.into_dimension().slice().to_vec(),
            shape: values.shape().to_vec(),
        }),
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use ndarray::{Array2, Array3};

    /// Owned arrays of one test image; each test module adds its own constructors.
    pub(crate) struct Image {
        pub(crate) probs: Array3<f32>,
        pub(crate) uncertainty: Array2<f32>,
        pub(crate) mask: Array2<bool>,
    }

    impl Image {
        pub(crate) fn scores(&self) -> ImageScores<'_> {
            ImageScores::new(self.probs.view(), self.uncertainty.view(), self.mask.view()).unwrap()
        }
    }

    #[test]
    fn bad_shapes_and_values_are_errors() {
        let probs = Array3::<f32>::from_elem((2, 3, 4), 0.5);
        let u = Array2::<f32>::zeros((3, 4));
        let mask = Array2::from_elem((3, 4), true);
        assert!(ImageScores::new(probs.view(), u.view(), mask.view()).is_ok());

        let none = Array3::<f32>::zeros((0, 3, 4));
        assert_eq!(
            ImageScores::new(none.view(), u.view(), mask.view()).unwrap_err(),
            AnnotateError::NoClasses
        );
        let empty = Array3::<f32>::zeros((2, 0, 4));
        let (u0, m0) = (
            Array2::<f32>::zeros((0, 4)),
            Array2::from_elem((0, 4), true),
        );
        assert_eq!(
            ImageScores::new(empty.view(), u0.view(), m0.view()).unwrap_err(),
            AnnotateError::EmptyImage {
                height: 0,
                width: 4
            }
        );
        let transposed = Array2::<f32>::zeros((4, 3));
        let err = ImageScores::new(probs.view(), transposed.view(), mask.view()).unwrap_err();
        assert_eq!(
            err.to_string(),
            "uncertainty (H x W): shape [4, 3], expected [3, 4]"
        );
        let small_mask = Array2::from_elem((3, 3), true);
        assert!(matches!(
            ImageScores::new(probs.view(), u.view(), small_mask.view()),
            Err(AnnotateError::Shape {
                what: "sampling mask (H x W)",
                ..
            })
        ));

        let mut nan_probs = probs.clone();
        nan_probs[(1, 2, 3)] = f32::NAN;
        let err = ImageScores::new(nan_probs.view(), u.view(), mask.view()).unwrap_err();
        assert_eq!(
            err.to_string(),
            "probabilities (K x H x W): non-finite value at [1, 2, 3] (shape [2, 3, 4])"
        );
        let mut inf_u = u.clone();
        inf_u[(0, 1)] = f32::INFINITY;
        inf_u[(2, 0)] = f32::NAN;
        assert_eq!(
            ImageScores::new(probs.view(), inf_u.view(), mask.view()).unwrap_err(),
            AnnotateError::NonFinite {
                what: "uncertainty (H x W)",
                position: vec![0, 1],
                shape: vec![3, 4],
            }
        );
    }
}
