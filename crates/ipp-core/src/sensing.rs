use crate::{CoreError, Pose, Rect};
use image::{GrayImage, RgbImage};
use ndarray::{Array2, Array3, Axis};

type BoxError = Box<dyn std::error::Error + Send + Sync>;

/// An image taken at a pose.
#[derive(Debug, Clone)]
pub struct Capture {
    /// Where the image was taken.
    pub pose: Pose,
    /// Ground rectangle covered by the image, metres.
    pub footprint: Rect,
    /// The image at the camera's resolution; row 0 lies at the footprint's `y0` edge.
    pub image: RgbImage,
    /// Effective metres per image pixel `[x, y]`.
    pub gsd: [f64; 2],
}

/// Failure of a sensor: a pose it cannot serve or a device/IO problem.
#[derive(Debug, thiserror::Error)]
pub enum SensorError {
    /// A pose the sensor cannot serve (invalid, or its footprint leaves the world).
    #[error(transparent)]
    Geometry(#[from] CoreError),
    /// The camera or its data failed (I/O, a device error).
    #[error("sensor failure: {0}")]
    Device(BoxError),
}

/// A nadir camera over terrain: the simulated one renders from an orthomosaic,
/// a real UAV would trigger its camera. `label` is the oracle (human annotator
/// in the real loop); a real UAV without one returns `None`.
pub trait Sensor {
    /// The image seen from `pose`.
    fn capture(&mut self, pose: &Pose) -> Result<Capture, SensorError>;

    /// Ground-truth class indices for the capture at `pose`, at image resolution; `None`
    /// (the default) for a real camera, which no oracle flies along with.
    fn label(&mut self, _pose: &Pose) -> Result<Option<GrayImage>, SensorError> {
        Ok(None)
    }

    /// The mission's route has ended: a vehicle in the loop is told so (nothing to do
    /// for a simulated or replayed camera).
    fn mission_over(&mut self) -> Result<(), SensorError> {
        Ok(())
    }
}

/// Failure of a segmenter (framework or shape errors), boxed to keep this trait
/// framework-free. The message holds the cause; it is not also `source()`, so a
/// `{:#}` chain prints it once.
#[derive(Debug, thiserror::Error)]
#[error("segmentation failed: {0}")]
pub struct SegmentError(pub BoxError);

impl From<BoxError> for SegmentError {
    fn from(e: BoxError) -> Self {
        Self(e)
    }
}

/// Per-pixel class probabilities and model uncertainty for one image.
#[derive(Debug, Clone, PartialEq)]
pub struct Prediction {
    /// `K x H x W`, each pixel's column sums to 1.
    pub probabilities: Array3<f32>,
    /// `H x W`: BALD mutual information (nats) for Bayesian models, predictive
    /// entropy for a deterministic pass.
    pub uncertainty: Array2<f32>,
    /// `C x h x w` encoder features (mean over the samples), present when they were
    /// asked for ([`Segmenter::set_features`]): novelty acquisition compares them with
    /// the features of the labelled images. Cell `(i, j)` covers the pixels whose
    /// `(row * h / H, col * w / W)` is `(i, j)`.
    pub features: Option<Array3<f32>>,
}

impl Prediction {
    /// Checks the two arrays agree in `H x W`.
    pub fn new(probabilities: Array3<f32>, uncertainty: Array2<f32>) -> Result<Self, CoreError> {
        let (_, h, w) = probabilities.dim();
        if uncertainty.dim() != (h, w) {
            return Err(CoreError::Shape(format!(
                "probabilities are {h}x{w} but uncertainty is {:?}",
                uncertainty.dim()
            )));
        }
        Ok(Self {
            probabilities,
            uncertainty,
            features: None,
        })
    }

    /// Attaches encoder features `C x h x w`; their grid must be non-empty and no finer
    /// than the image.
    pub fn with_features(mut self, features: Array3<f32>) -> Result<Self, CoreError> {
        let (c, h, w) = features.dim();
        let (height, width) = self.dim();
        if c == 0 || h == 0 || w == 0 || h > height || w > width {
            return Err(CoreError::Shape(format!(
                "features are {c}x{h}x{w}, which is no feature grid of a {height}x{width} image"
            )));
        }
        self.features = Some(features);
        Ok(self)
    }

    /// Classes `K`.
    #[must_use]
    pub fn num_classes(&self) -> usize {
        self.probabilities.dim().0
    }

    /// `(H, W)`.
    #[must_use]
    pub fn dim(&self) -> (usize, usize) {
        self.uncertainty.dim()
    }

    /// Most probable class per pixel ([`most_probable_class`]).
    #[must_use]
    pub fn argmax(&self) -> Array2<u8> {
        most_probable_class(&self.probabilities)
    }
}

/// The most probable class of each pixel of `K x H x W` probabilities; a tie goes to the
/// lower class.
#[must_use]
pub fn most_probable_class(probabilities: &Array3<f32>) -> Array2<u8> {
    probabilities.map_axis(Axis(0), |p| {
        let mut best = 0;
        for (k, &v) in p.iter().enumerate() {
            if v > p[best] {
                best = k;
            }
        }
        best as u8
    })
}

/// Any network that segments an image and says how unsure it is. The mapper,
/// planners and missions see the network only through this trait.
pub trait Segmenter {
    /// Classes `K` of every prediction.
    fn num_classes(&self) -> usize;

    /// Class probabilities and uncertainty of `image`, at its resolution.
    fn segment(&mut self, image: &RgbImage) -> Result<Prediction, SegmentError>;

    /// Seeds the randomness of the next `segment` calls (MC-dropout masks).
    /// Missions call it before every image with a seed derived from the run seed,
    /// mission and step, so a resumed run repeats exactly the masks it would have
    /// drawn. Deterministic segmenters ignore it.
    fn reseed(&mut self, _seed: u64) {}

    /// Asks for [`Prediction::features`] in every following prediction (novelty
    /// acquisition) or stops asking. A segmenter without features refuses to start.
    fn set_features(&mut self, enabled: bool) -> Result<(), SegmentError> {
        if enabled {
            Err(SegmentError(
                "this segmenter returns no encoder features (planner.objective_fn: representation needs them)".into(),
            ))
        } else {
            Ok(())
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn argmax_and_shape_check() {
        let mut p = Array3::<f32>::zeros((3, 2, 2));
        p[(2, 0, 0)] = 1.0;
        p[(1, 0, 1)] = 1.0;
        p[(0, 1, 0)] = 1.0;
        p[(1, 1, 1)] = 0.6;
        p[(2, 1, 1)] = 0.4;
        let pred = Prediction::new(p.clone(), Array2::zeros((2, 2))).unwrap();
        assert_eq!(pred.argmax(), ndarray::arr2(&[[2u8, 1], [0, 1]]));
        assert!(Prediction::new(p.clone(), Array2::zeros((2, 3))).is_err());
        let pred = Prediction::new(p, Array2::zeros((2, 2))).unwrap();
        assert!(
            pred.clone()
                .with_features(Array3::zeros((4, 3, 1)))
                .is_err()
        );
        assert!(
            pred.clone()
                .with_features(Array3::zeros((0, 1, 1)))
                .is_err()
        );
        let with = pred.with_features(Array3::ones((4, 1, 2))).unwrap();
        assert_eq!(with.features.unwrap().dim(), (4, 1, 2));
    }
}
