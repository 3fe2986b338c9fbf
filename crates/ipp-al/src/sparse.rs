//! Sparse human labels (the semi-supervised successor, RA-L 2024): after a mission, each
//! of its images gets the mask of the few pixels its annotator labels, chosen by an
//! [`ipp_annotate`] sampler from the prediction of the network that flew the mission
//! (with the MC masks the image was mapped with, so the probabilities and uncertainty
//! the mission saw) or from the mission's map over the image's footprint
//! ([`UncertaintySource`](crate::UncertaintySource)). The masks are stored beside the labels
//! (`training_set/anno_mask/gt_mask_NNNNN.npy`, journaled) and the labels are kept
//! whole; training sees a label only at its mask's pixels, the others read as the
//! ignore class.

use crate::annotation::HumanLabels;
use crate::seeds::{self, Stream};
use crate::{AlError, RunDir};
use image::{GrayImage, RgbImage};
use ipp_annotate::{ImageScores, Preference, sample};
use ipp_core::Segmenter;
use ipp_core::fsutil::write_atomic;
use ndarray::{Array2, Array3};
use ndarray_npy::WriteNpyExt;
use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::SeedableRng;
use std::path::PathBuf;

/// The images of one flown mission whose pixels are to be chosen.
#[derive(Debug, Clone, Copy)]
pub struct MissionImages {
    /// The run seed: the MC masks and the pixel draw derive from it.
    pub run_seed: u64,
    /// The mission's number.
    pub mission: usize,
    /// The pair of its first image; its images are the next `count` pairs.
    pub first_pair: usize,
    /// How many images it took.
    pub count: usize,
}

/// Chooses and stores the labelled pixels of every image of `images` under `cfg`, each
/// ranked by the class probabilities (`K x H x W`) and uncertainty (`H x W`) that
/// `scores` gives for a step; returns the mask files written, for the journal.
/// Deterministic for deterministic scores: a resume that redoes it writes the same files.
pub fn choose_pixels(
    dir: &RunDir,
    images: &MissionImages,
    cfg: &HumanLabels,
    mut scores: impl FnMut(usize) -> Result<(Array3<f32>, Array2<f32>), AlError>,
) -> Result<Vec<PathBuf>, AlError> {
    let mission = images.mission;
    let fail = |pair: usize, reason: String| AlError::Mission {
        mission,
        reason: format!("choosing the labelled pixels of pair {pair}: {reason}"),
    };
    (0..images.count)
        .map(|step| {
            let pair = images.first_pair + step;
            let (probabilities, uncertainty) = scores(step)?;
            let everywhere = Array2::from_elem(uncertainty.dim(), true);
            let ranked =
                ImageScores::new(probabilities.view(), uncertainty.view(), everywhere.view())
                    .map_err(|e| fail(pair, e.to_string()))?;
            let mut rng = ChaCha8Rng::seed_from_u64(seeds::derive(
                images.run_seed,
                Stream::Annotation,
                mission,
                step,
            ));
            let chosen = sample(
                &cfg.sampling_method,
                &ranked,
                cfg.pixels_per_image,
                Preference::MostInformative,
                &mut rng,
            )
            .map_err(|e| fail(pair, e.to_string()))?;
            let path = dir.label_mask(pair);
            if let Some(folder) = path.parent() {
                std::fs::create_dir_all(folder).map_err(|e| AlError::io(folder, e))?;
            }
            write_atomic(&path, |w| {
                chosen.mask.write_npy(w).map_err(std::io::Error::other)
            })
            .map_err(|e| AlError::io(&path, e))?;
            Ok(path)
        })
        .collect()
}

/// The prediction of `segmenter` (the network that flew) for step `step` of `images`,
/// with the MC masks the mission mapped the image with (`mission::fly`).
pub fn mission_prediction(
    segmenter: &mut dyn Segmenter,
    images: &MissionImages,
    step: usize,
    image: &RgbImage,
) -> Result<(Array3<f32>, Array2<f32>), AlError> {
    segmenter.reseed(seeds::derive(
        images.run_seed,
        Stream::Inference,
        images.mission,
        step,
    ));
    let prediction = segmenter.segment(image)?;
    Ok((prediction.probabilities, prediction.uncertainty))
}

/// The labelled-pixel mask of pair `pair`, as [`choose_pixels`] stored it, checked to be
/// `height x width`.
pub fn read_mask(
    dir: &RunDir,
    pair: usize,
    height: u32,
    width: u32,
) -> Result<Array2<bool>, AlError> {
    ipp_world::read_label_mask(&dir.label_mask(pair), height as usize, width as usize)
        .map_err(|e| AlError::World(Box::new(e)))
}

/// Labelled pixels of `label`: those not of the ignore class.
#[must_use]
pub fn labelled_pixels(label: &GrayImage, ignore: Option<u8>) -> usize {
    label.iter().filter(|&&c| Some(c) != ignore).count()
}

#[cfg(test)]
mod tests {
    use super::*;
    use image::Luma;
    use ipp_world::keep_labelled;

    #[test]
    fn only_the_masked_pixels_keep_their_label() {
        let label = GrayImage::from_fn(3, 2, |x, _| Luma([x as u8 + 1]));
        let mask = ndarray::arr2(&[[true, false, false], [false, false, true]]);
        let kept = keep_labelled(label, &mask, 0);
        assert_eq!(kept.as_raw(), &[1, 0, 0, 0, 0, 3]);
        assert_eq!(labelled_pixels(&kept, Some(0)), 2);
        assert_eq!(labelled_pixels(&kept, None), 6);
    }
}
