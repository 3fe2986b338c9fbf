//! Novelty acquisition in the loop (T-RO `planner.objective_fn: representation`): before
//! each mission the encoder features of every labelled image so far, from the current
//! (retrained) network, fill a [`FeatureBank`]; during the mission each image's features
//! are scored against it, the per-cell scores are spread over the image by block
//! repetition and fused into a representation map ([`ValueLayer`]) that the planners
//! maximise instead of the uncertainty map.

use crate::AlError;
use crate::seeds::{self, Stream};
use image::RgbImage;
use ipp_core::{Prediction, Rect, Segmenter};
use ipp_map::{MapperConfig, ValueLayer};
use ipp_novelty::{FeatureBank, NoveltyScorer, ScoreFnConfig};
use ndarray::Array2;
use std::path::Path;

/// Fails unless `prediction` carries encoder features.
fn features(prediction: &Prediction) -> Result<ndarray::ArrayView3<'_, f32>, AlError> {
    prediction
        .features
        .as_ref()
        .map(|f| f.view())
        .ok_or_else(|| {
            AlError::Learner(
                "planner.objective_fn is representation but the segmenter returned no features"
                    .into(),
            )
        })
}

/// The bank of mission `mission`: the features of `images` (every labelled image so
/// far, in order), each segmented with its own seed ([`Stream::FeatureBank`]). The
/// segmenter must have features switched on. An empty list gives an empty bank, whose
/// scores are 0.
pub fn feature_bank(
    segmenter: &mut dyn Segmenter,
    images: impl IntoIterator<Item = Result<RgbImage, AlError>>,
    run_seed: u64,
    mission: usize,
) -> Result<Option<FeatureBank>, AlError> {
    let mut bank: Option<FeatureBank> = None;
    for (i, image) in images.into_iter().enumerate() {
        segmenter.reseed(seeds::derive(run_seed, Stream::FeatureBank, mission, i));
        let prediction = segmenter.segment(&image?)?;
        let f = features(&prediction)?;
        bank.get_or_insert_with(|| FeatureBank::new(f.dim().0))
            .push_image(f)?;
    }
    Ok(bank)
}

/// One mission's novelty: the scorer over the bank and the representation map.
pub struct NoveltyMap {
    /// `None` until the first labelled image exists: every score is then 0.
    scorer: Option<NoveltyScorer>,
    layer: ValueLayer,
}

impl NoveltyMap {
    /// A fresh representation map on the grid of `mapper`, scoring against `bank`.
    pub fn new(
        score_fn: &ScoreFnConfig,
        bank: Option<FeatureBank>,
        mapper: &MapperConfig,
    ) -> Result<Self, AlError> {
        let scorer = bank.map(|b| NoveltyScorer::new(score_fn, b)).transpose()?;
        Ok(Self {
            scorer,
            layer: ValueLayer::new(mapper, score_fn.name.lowest_score())?,
        })
    }

    /// Scores the features of `prediction`, spreads each cell's score over its pixels
    /// (cell `(r h / H, c w / W)` of pixel `(r, c)`, the T-RO block repetition when the
    /// image is 8 cells per pixel side), fuses them at `footprint` and returns them
    /// (`H x W`): the image planners' values.
    pub fn fuse(
        &mut self,
        prediction: &Prediction,
        footprint: &Rect,
    ) -> Result<Array2<f32>, AlError> {
        let f = features(prediction)?;
        let (height, width) = prediction.dim();
        let (_, h, w) = f.dim();
        let cells = match &self.scorer {
            Some(scorer) => scorer.score_image(f)?,
            None => Array2::zeros((h, w)),
        };
        let pixels = Array2::from_shape_fn((height, width), |(r, c)| {
            cells[(r * h / height, c * w / width)]
        });
        self.layer.update(pixels.view(), footprint)?;
        Ok(pixels)
    }

    /// The representation map.
    #[must_use]
    pub fn layer(&self) -> &ValueLayer {
        &self.layer
    }

    /// Writes `representation{suffix}.png` and `.npy` into `dir`.
    pub fn export(&self, dir: &Path, suffix: &str) -> Result<(), AlError> {
        self.layer
            .write_png(&dir.join(format!("representation{suffix}.png")))?;
        self.layer
            .write_npy(&dir.join(format!("representation{suffix}.npy")))?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::{Array3, arr2};

    fn mapper() -> MapperConfig {
        MapperConfig {
            map_boundary: [8, 8],
            ground_resolution: [1.0, 1.0],
            class_number: 3,
            ..MapperConfig::default()
        }
    }

    /// A 2 x 4 px prediction whose 1 x 2 feature cells are `[1, 0]` and `[0, 1]`.
    fn prediction() -> Prediction {
        let p = Prediction::new(
            Array3::from_elem((3, 2, 4), 1.0 / 3.0),
            Array2::zeros((2, 4)),
        )
        .unwrap();
        let mut f = Array3::zeros((2, 1, 2));
        f[(0, 0, 0)] = 1.0;
        f[(1, 0, 1)] = 1.0;
        p.with_features(f).unwrap()
    }

    #[test]
    fn cell_scores_spread_over_their_pixels_and_fuse_into_the_map() {
        let mut bank = FeatureBank::new(2);
        bank.push_rows(arr2(&[[2.0f32, 0.0]]).view()).unwrap();
        let mut map = NoveltyMap::new(&ScoreFnConfig::default(), Some(bank), &mapper()).unwrap();
        let footprint = Rect::new(0.0, 0.0, 4.0, 2.0);
        let pixels = map.fuse(&prediction(), &footprint).unwrap();
        // Cosine distance to the one bank vector: 0 for the left cell, 1 for the right.
        assert_eq!(pixels, arr2(&[[0.0, 0.0, 1.0, 1.0], [0.0, 0.0, 1.0, 1.0]]));
        assert_eq!(map.layer().value(1, 1), Some(0.0));
        assert_eq!(map.layer().value(0, 3), Some(1.0));
        let all = ipp_core::CellRect {
            r0: 0,
            r1: 8,
            c0: 0,
            c1: 8,
        };
        assert!((map.layer().sum(&all) - 4.0).abs() < 1e-6);
    }

    #[test]
    fn an_empty_bank_scores_zero_and_missing_features_are_an_error() {
        let mut map = NoveltyMap::new(&ScoreFnConfig::default(), None, &mapper()).unwrap();
        let footprint = Rect::new(0.0, 0.0, 4.0, 2.0);
        assert!(
            map.fuse(&prediction(), &footprint)
                .unwrap()
                .iter()
                .all(|&v| v == 0.0)
        );
        let plain = Prediction::new(
            Array3::from_elem((3, 2, 4), 1.0 / 3.0),
            Array2::zeros((2, 4)),
        )
        .unwrap();
        let err = map.fuse(&plain, &footprint).unwrap_err().to_string();
        assert!(err.contains("no features"), "{err}");
    }
}
