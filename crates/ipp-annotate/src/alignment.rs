//! Distribution alignment of pseudo labels: class-wise uncertainty thresholds, set once
//! over all of a mission's images, so the pseudo-labelled pixels follow the prior class
//! frequencies instead of the network's favourite (most confident) classes.

use crate::impurity::argmax;
use crate::input::check_shape;
use crate::{AnnotateError, ImageScores};
use ndarray::Array2;

/// How far the prior class frequencies may sum from 1 (they come from pixel counts).
const FREQUENCY_SUM_TOLERANCE: f64 = 1e-6;

/// The pseudo-label masks of a set of images and, for the record, each class's quota
/// and threshold.
#[derive(Debug, Clone, PartialEq)]
#[must_use]
pub struct Alignment {
    /// Per image (`H x W`), true at each pseudo-labelled pixel.
    pub masks: Vec<Array2<bool>>,
    /// Per class, in class order.
    pub classes: Vec<ClassAlignment>,
}

/// One class's share of the pseudo labels.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClassAlignment {
    /// Prior frequency `f_c` as used: 0 for the ignore class.
    pub frequency: f64,
    /// Pixels the class should get, `N_c = floor(alpha * total * f_c)`.
    pub quota: usize,
    /// Pixels of all images predicted as the class.
    pub predicted: usize,
    /// `tau_c`: the `N_c`-th smallest uncertainty among those pixels; -infinity when
    /// `N_c = 0` (no pixel), +infinity when `N_c` exceeds them (every one).
    pub threshold: f32,
    /// Pixels labelled: those predicted as the class with an uncertainty `<= tau_c`
    /// inside the sampling masks; more than `N_c` when uncertainties tie at `tau_c`,
    /// fewer where the sampling masks leave some out.
    pub labelled: usize,
}

/// Pseudo labels for `images` aligned to the prior `class_frequencies` (`K` values summing
/// to 1, e.g. a validation set's label counts): with `alpha = pixels_per_image / (H W)`
/// and `total = images * H * W`, class `c` gets the quota `N_c = floor(alpha * total *
/// f_c)` and the threshold `tau_c` ([`ClassAlignment::threshold`]) over all pixels of all
/// images whose argmax is `c`; then every pixel in an image's sampling mask whose argmax
/// is `c` and whose uncertainty is `<= tau_c` is labelled, with no per-image cap. The
/// `ignore_class` (the reference uses 0) gets frequency 0, without renormalising the
/// others. Errors: no image, images of different `K`, `H` or `W`, frequencies of the
/// wrong length, negative, non-finite or not summing to 1, an ignore class out of range.
/// Time `O(K P)` for the `P` pixels of all images, memory `O(P)`.
pub fn align_distribution(
    images: &[ImageScores<'_>],
    pixels_per_image: usize,
    class_frequencies: &[f64],
    ignore_class: Option<usize>,
) -> Result<Alignment, AnnotateError> {
    let first = images.first().ok_or(AnnotateError::NoImages)?;
    let shape = first.probs().shape().to_vec();
    for (index, image) in images.iter().enumerate() {
        check_shape("probabilities (K x H x W)", image.probs().shape(), &shape).map_err(
            |source| AnnotateError::Image {
                index,
                source: Box::new(source),
            },
        )?;
    }
    let (classes, height, width) = first.probs().dim();
    let frequencies = checked_frequencies(class_frequencies, classes, ignore_class)?;

    let pixels = height * width;
    let alpha = pixels_per_image as f64 / pixels as f64;
    let total = (images.len() * pixels) as f64;
    let mut by_class: Vec<Vec<f32>> = vec![Vec::new(); classes];
    for image in images {
        for (&class, &u) in argmax(image.probs()).iter().zip(image.uncertainty()) {
            by_class[class].push(u);
        }
    }
    let mut aligned: Vec<ClassAlignment> = frequencies
        .iter()
        .zip(&mut by_class)
        .map(|(&frequency, uncertainties)| {
            let quota = (alpha * total * frequency).floor() as usize;
            ClassAlignment {
                frequency,
                quota,
                predicted: uncertainties.len(),
                threshold: threshold(uncertainties, quota),
                labelled: 0,
            }
        })
        .collect();

    let masks = images
        .iter()
        .map(|image| {
            let mut mask = Array2::from_elem((height, width), false);
            let pixels = argmax(image.probs());
            let pixels = pixels
                .iter()
                .zip(image.uncertainty())
                .zip(image.sampling_mask());
            for (labelled, ((&class, &u), &allowed)) in mask.iter_mut().zip(pixels) {
                let class = &mut aligned[class];
                // A -infinity threshold labels nothing: uncertainties are finite.
                if allowed && u <= class.threshold {
                    *labelled = true;
                    class.labelled += 1;
                }
            }
            mask
        })
        .collect();
    Ok(Alignment {
        masks,
        classes: aligned,
    })
}

/// The `quota`-th smallest of `uncertainties` (reordered), -infinity for 0 and
/// +infinity beyond their number.
fn threshold(uncertainties: &mut [f32], quota: usize) -> f32 {
    if quota == 0 {
        f32::NEG_INFINITY
    } else if quota > uncertainties.len() {
        f32::INFINITY
    } else {
        *uncertainties
            .select_nth_unstable_by(quota - 1, f32::total_cmp)
            .1
    }
}

/// The frequencies as used (the ignore class's set to 0), after checking their length
/// against `classes`, their values and the ignore class.
fn checked_frequencies(
    frequencies: &[f64],
    classes: usize,
    ignore_class: Option<usize>,
) -> Result<Vec<f64>, AnnotateError> {
    check_shape("class frequencies (K)", &[frequencies.len()], &[classes])?;
    let refuse = |reason| AnnotateError::Frequencies {
        frequencies: frequencies.to_vec(),
        reason,
    };
    if !frequencies.iter().all(|f| f.is_finite() && *f >= 0.0) {
        return Err(refuse("must be finite and non-negative"));
    }
    if (frequencies.iter().sum::<f64>() - 1.0).abs() > FREQUENCY_SUM_TOLERANCE {
        return Err(refuse("must sum to 1"));
    }
    let mut used = frequencies.to_vec();
    if let Some(class) = ignore_class {
        *used
            .get_mut(class)
            .ok_or(AnnotateError::IgnoreClass { class, classes })? = 0.0;
    }
    Ok(used)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::impurity::tests::one_hot;
    use crate::input::tests::Image;
    use ndarray::array;

    impl Image {
        fn new(labels: Array2<usize>, uncertainty: Array2<f32>) -> Self {
            let mask = Array2::from_elem(labels.dim(), true);
            Self {
                probs: one_hot(&labels, 3),
                uncertainty,
                mask,
            }
        }
    }

    /// Two 2 x 2 images of classes 0 (ignored), 1 and 2.
    fn two_images() -> [Image; 2] {
        [
            Image::new(array![[1, 1], [2, 0]], array![[0.1, 0.5], [0.3, 0.0]]),
            Image::new(array![[1, 2], [2, 1]], array![[0.2, 0.4], [0.6, 0.05]]),
        ]
    }

    fn align(images: &[Image], n: usize, frequencies: &[f64]) -> Result<Alignment, AnnotateError> {
        let scores: Vec<ImageScores<'_>> = images.iter().map(Image::scores).collect();
        align_distribution(&scores, n, frequencies, Some(0))
    }

    #[test]
    fn hand_computed_quotas_and_thresholds() {
        // alpha = 2 / 4, total = 8: N = floor(4 f) = [0 (ignored), 2, 1].
        let got = align(&two_images(), 2, &[0.25, 0.5, 0.25]).unwrap();
        let quotas: Vec<usize> = got.classes.iter().map(|c| c.quota).collect();
        assert_eq!(quotas, [0, 2, 1]);
        assert_eq!(got.classes[0].frequency, 0.0);
        assert_eq!(got.classes[1].frequency, 0.5);
        // Class 0: quota 0, so -infinity, and its one pixel (uncertainty 0, the lowest
        // of all) stays unlabelled.
        assert_eq!(got.classes[0].threshold, f32::NEG_INFINITY);
        // Class 1: 0.05, 0.1, 0.2, 0.5; the 2nd smallest is 0.1.
        assert_eq!(got.classes[1].threshold, 0.1);
        // Class 2: 0.3, 0.4, 0.6; the smallest is 0.3.
        assert_eq!(got.classes[2].threshold, 0.3);
        let predicted: Vec<usize> = got.classes.iter().map(|c| c.predicted).collect();
        assert_eq!(predicted, [1, 4, 3]);
        let labelled: Vec<usize> = got.classes.iter().map(|c| c.labelled).collect();
        assert_eq!(labelled, [0, 2, 1]);
        assert_eq!(got.masks[0], array![[true, false], [true, false]]);
        assert_eq!(got.masks[1], array![[false, false], [false, true]]);
    }

    #[test]
    fn a_quota_beyond_the_class_labels_all_of_it() {
        // n = 3: alpha = 3 / 4, N = floor(6 f) = [0, 1, 4]; class 2 has 3 pixels, so
        // +infinity.
        let got = align(&two_images(), 3, &[0.0, 0.25, 0.75]).unwrap();
        let quotas: Vec<usize> = got.classes.iter().map(|c| c.quota).collect();
        assert_eq!(quotas, [0, 1, 4]);
        assert_eq!(got.classes[1].threshold, 0.05);
        assert_eq!(got.classes[2].threshold, f32::INFINITY);
        assert_eq!(got.classes[2].labelled, 3);
        assert_eq!(got.masks[0], array![[false, false], [true, false]]);
        assert_eq!(got.masks[1], array![[false, true], [true, true]]);
        // Without an ignore class, class 0 keeps its (here zero) frequency.
        let images = two_images();
        let scores: Vec<ImageScores<'_>> = images.iter().map(Image::scores).collect();
        let got = align_distribution(&scores, 2, &[0.25, 0.5, 0.25], None).unwrap();
        assert_eq!(got.classes[0].quota, 1);
        assert_eq!(got.classes[0].threshold, 0.0);
        assert!(got.masks[0][(1, 1)]);
    }

    #[test]
    fn ties_at_the_threshold_are_all_labelled_and_masks_still_apply() {
        let mut images = two_images();
        images[1].uncertainty[(0, 0)] = 0.1; // class 1 now 0.05, 0.1, 0.1, 0.5
        images[0].mask[(1, 0)] = false; // class 2's one labelled pixel
        let got = align(&images, 2, &[0.25, 0.5, 0.25]).unwrap();
        assert_eq!(got.classes[1].threshold, 0.1);
        assert_eq!(got.classes[1].labelled, 3);
        // The threshold is set over all pixels; the mask only withholds the label.
        assert_eq!(got.classes[2].threshold, 0.3);
        assert_eq!(got.classes[2].labelled, 0);
        assert_eq!(got.masks[0], array![[true, false], [false, false]]);
        assert_eq!(got.masks[1], array![[true, false], [false, true]]);
    }

    #[test]
    fn bad_sets_and_frequencies_are_errors() {
        assert_eq!(
            align_distribution(&[], 2, &[1.0], None),
            Err(AnnotateError::NoImages)
        );
        let mut images = two_images().into_iter().collect::<Vec<_>>();
        images.push(Image::new(array![[1, 1, 1]], array![[0.0, 0.0, 0.0]]));
        let err = align(&images, 2, &[0.25, 0.5, 0.25]).unwrap_err();
        assert_eq!(
            err.to_string(),
            "image 2: probabilities (K x H x W): shape [3, 1, 3], expected [3, 2, 2]"
        );
        let images = two_images();
        assert!(matches!(
            align(&images, 2, &[0.5, 0.5]),
            Err(AnnotateError::Shape {
                what: "class frequencies (K)",
                ..
            })
        ));
        for bad in [[-0.5, 1.0, 0.5], [f64::NAN, 0.5, 0.5]] {
            assert!(matches!(
                align(&images, 2, &bad),
                Err(AnnotateError::Frequencies {
                    reason: "must be finite and non-negative",
                    ..
                })
            ));
        }
        assert!(matches!(
            align(&images, 2, &[0.2, 0.5, 0.25]),
            Err(AnnotateError::Frequencies {
                reason: "must sum to 1",
                ..
            })
        ));
        let scores: Vec<ImageScores<'_>> = images.iter().map(Image::scores).collect();
        assert_eq!(
            align_distribution(&scores, 2, &[0.25, 0.5, 0.25], Some(3)),
            Err(AnnotateError::IgnoreClass {
                class: 3,
                classes: 3
            })
        );
    }
}
