//! Bayesian inference behind [`ipp_core::Segmenter`]: MC dropout or a deep ensemble.

use crate::data::{check_pairs, image_u8, to_unit_float};
use crate::net::Mode;
use crate::uncertainty::{McAccumulator, McStatistics};
use crate::{ErfNet, NetworkConfig, Result, SegError, checkpoint};
use image::{GrayImage, RgbImage};
use ipp_core::config_error::at_least;
use ipp_core::{Prediction, SegmentError, Segmenter};
use ipp_metrics::{Evaluator, SegmentationReport};
use ndarray::{Array2, Array3, Zip};
use std::path::{Path, PathBuf};
use tch::{Device, Kind, Tensor};

/// Bayesian ERFNet. With one network: T dropout samples per image, run as batches of
/// `mc_batch_size` copies of the image (BatchNorm in eval, dropout sampling); with T = 1,
/// or a network without dropout, a single deterministic pass whose uncertainty is the
/// entropy. With an ensemble (T-RO `network.ensemble_model`): one deterministic pass per
/// member, the members taking the place of the MC samples in the mean, the BALD mutual
/// information and the features.
#[derive(Debug)]
pub struct BayesianSegmenter {
    /// One network, or the ensemble's members.
    members: Vec<ErfNet>,
    samples: usize,
    batch: usize,
    pending_seed: Option<u64>,
    /// Return the encoder features too ([`Segmenter::set_features`]).
    features: bool,
}

impl BayesianSegmenter {
    /// MC dropout with `samples` (T) per image. `samples` and `mc_batch_size` must be at
    /// least 1; the errors name the `network` keys they come from.
    pub fn new(net: ErfNet, samples: usize, mc_batch_size: usize) -> Result<Self> {
        at_least("network.num_mc_epistemic", samples, 1)?;
        at_least("network.mc_batch_size", mc_batch_size, 1)?;
        Ok(Self {
            members: vec![net],
            samples,
            batch: mc_batch_size,
            pending_seed: None,
            features: false,
        })
    }

    /// A deep ensemble of at least 2 members of one architecture.
    pub fn ensemble(members: Vec<ErfNet>) -> Result<Self> {
        at_least("network.num_models", members.len(), 2)?;
        if members
            .iter()
            .any(|m| m.architecture() != members[0].architecture())
        {
            return Err(SegError::Shape {
                what: "ensemble members of different architectures".into(),
                expected: vec![],
                actual: vec![],
            });
        }
        Ok(Self {
            members,
            samples: 1,
            batch: 1,
            pending_seed: None,
            features: false,
        })
    }

    /// The networks `cfg` describes, loaded from `path` (an ensemble's members from
    /// [`checkpoint::member_path`]s of it), on `cfg`'s backend.
    pub fn load(cfg: &NetworkConfig, path: &Path) -> Result<Self> {
        Self::load_members(cfg, path, |m| checkpoint::member_path(path, m))
    }

    /// [`Self::load`] from one network's checkpoint: an ensemble starts as copies of
    /// it (so its members agree and the mutual information is 0 until they are
    /// retrained apart).
    pub fn load_copies(cfg: &NetworkConfig, path: &Path) -> Result<Self> {
        Self::load_members(cfg, path, |_| path.to_path_buf())
    }

    fn load_members(
        cfg: &NetworkConfig,
        path: &Path,
        member: impl Fn(usize) -> PathBuf,
    ) -> Result<Self> {
        let backend = cfg.backend()?;
        if cfg.ensemble_model {
            let members = (0..cfg.num_models)
                .map(|m| checkpoint::load_checkpoint(&member(m), &backend))
                .collect::<Result<Vec<_>>>()?;
            Self::ensemble(members)
        } else {
            let net = checkpoint::load_checkpoint(path, &backend)?;
            Self::new(net, cfg.num_mc_epistemic, cfg.mc_batch_size)
        }
    }

    /// Builds the network of `cfg` (loading `path_to_checkpoint` when set; the checkpoint's
    /// architecture then wins) on `cfg.device()` and applies `num_threads`.
    pub fn from_config(cfg: &NetworkConfig) -> Result<Self> {
        cfg.validate()?;
        cfg.apply_num_threads();
        match &cfg.path_to_checkpoint {
            Some(path) => Self::load(cfg, path),
            None if cfg.ensemble_model => Self::ensemble(
                (0..cfg.num_models)
                    .map(|_| ErfNet::new(cfg.architecture(), &cfg.backend()?))
                    .collect::<Result<Vec<_>>>()?,
            ),
            None => Self::new(
                ErfNet::new(cfg.architecture(), &cfg.backend()?)?,
                cfg.num_mc_epistemic,
                cfg.mc_batch_size,
            ),
        }
    }

    /// The network (an ensemble's first member).
    #[must_use]
    pub fn net(&self) -> &ErfNet {
        &self.members[0]
    }

    /// The network, or the ensemble's members in order.
    #[must_use]
    pub fn members(&self) -> &[ErfNet] {
        &self.members
    }

    /// The network (an ensemble's first member).
    #[must_use]
    pub fn into_net(self) -> ErfNet {
        self.members
            .into_iter()
            .next()
            .expect("at least one network")
    }

    /// Saves the network to `path`, an ensemble's member `m` to [`checkpoint::member_path`].
    pub fn save(&self, path: &Path) -> Result<()> {
        for (m, net) in self.members.iter().enumerate() {
            checkpoint::save_checkpoint(net, &checkpoint::member_path(path, m))?;
        }
        Ok(())
    }

    /// True when the uncertainty is BALD mutual information: an ensemble, or T > 1 with
    /// some dropout.
    #[must_use]
    pub fn is_bayesian(&self) -> bool {
        self.members.len() > 1 || (self.samples > 1 && self.net().architecture().dropout_prob > 0.0)
    }

    /// Mean probabilities `K x H x W` and uncertainty `H x W` of one image, and the
    /// encoder features `C x H/8 x W/8` averaged over the samples when asked for.
    pub fn predict(&mut self, image: &RgbImage) -> Result<Prediction> {
        if let Some(seed) = self.pending_seed.take() {
            tch::manual_seed(seed as i64);
        }
        let x =
            to_unit_float(&image_u8(image)?.f_unsqueeze(0)?)?.f_to_device(self.net().device())?;
        self.net().check_input(&x)?;
        let (stats, features) = tch::no_grad(|| self.statistics(&x))?;
        let uncertainty = if self.is_bayesian() {
            &stats.mutual_information
        } else {
            &stats.entropy
        };
        let probabilities: Array3<f32> = to_array(&stats.mean)?
            .into_dimensionality()
            .map_err(|e| shape_error("mean probabilities", &stats.mean, e))?;
        let uncertainty: Array2<f32> = to_array(uncertainty)?
            .into_dimensionality()
            .map_err(|e| shape_error("uncertainty", uncertainty, e))?;
        let shape = |e: ipp_core::CoreError| SegError::Shape {
            what: e.to_string(),
            expected: vec![],
            actual: vec![],
        };
        let prediction = Prediction::new(probabilities, uncertainty).map_err(shape)?;
        match features {
            Some(f) => {
                let f: Array3<f32> = to_array(&f)?
                    .into_dimensionality()
                    .map_err(|e| shape_error("features", &f, e))?;
                prediction.with_features(f).map_err(shape)
            }
            None => Ok(prediction),
        }
    }

    /// The statistics over the samples (MC dropout) or the members (ensemble) and, when
    /// features are on, their mean encoder output (`C x h x w`).
    fn statistics(&self, x: &Tensor) -> Result<(McStatistics, Option<Tensor>)> {
        let mut acc = McAccumulator::new();
        let mut features: Option<Tensor> = None;
        let mc = self.members.len() == 1 && self.is_bayesian();
        let (mode, samples) = if mc {
            (Mode::McDropout, self.samples)
        } else {
            (Mode::Eval, 1)
        };
        for net in &self.members {
            let mut drawn = 0;
            while drawn < samples {
                let n = self.batch.min(samples - drawn);
                let batch = x.f_expand([n as i64, -1, -1, -1], false)?;
                let logits = if self.features {
                    let (logits, f) = net.forward_with_features(&batch, mode)?;
                    let sum = f.f_sum_dim_intlist([0i64].as_slice(), false, Kind::Float)?;
                    features = Some(match features.take() {
                        None => sum,
                        Some(acc) => acc.f_add(&sum)?,
                    });
                    logits
                } else {
                    net.forward(&batch, mode)?
                };
                acc.add(&logits.f_softmax(1, Kind::Float)?)?;
                drawn += n;
            }
        }
        let passes = acc.samples() as f64;
        let features = features.map(|f| f.f_div_scalar(passes)).transpose()?;
        Ok((
            acc.finish()?.expect("at least one sample was added"),
            features,
        ))
    }
}

impl Segmenter for BayesianSegmenter {
    fn num_classes(&self) -> usize {
        self.net().num_classes()
    }

    fn segment(&mut self, image: &RgbImage) -> Result<Prediction, SegmentError> {
        Ok(self.predict(image)?)
    }

    fn reseed(&mut self, seed: u64) {
        self.pending_seed = Some(seed);
    }

    fn set_features(&mut self, enabled: bool) -> Result<(), SegmentError> {
        self.features = enabled;
        Ok(())
    }
}

/// Metrics of a test set plus the uncertainty split the paper's claim needs.
#[derive(Debug, Clone)]
pub struct Evaluation {
    /// Accuracy, mIoU, per-class IoU, P/R/F1, ECE, confusion matrix (ipp-metrics).
    pub report: SegmentationReport,
    /// Mean uncertainty over non-ignored pixels whose argmax is right / wrong (`NaN` if none).
    pub mean_uncertainty_correct: f64,
    /// The same over the pixels whose argmax is wrong.
    pub mean_uncertainty_wrong: f64,
}

/// Runs `segmenter` over `(image, class-index label)` pairs and scores the T-sample mean.
pub fn evaluate(
    segmenter: &mut BayesianSegmenter,
    pairs: &[(RgbImage, GrayImage)],
    ignore_index: Option<u8>,
) -> Result<Evaluation> {
    check_pairs(pairs, "evaluation set")?;
    let mut evaluator = Evaluator::with_ignore_index(segmenter.num_classes(), ignore_index)?;
    let mut sums = [(0.0f64, 0u64); 2]; // [correct, wrong]
    for (image, label) in pairs {
        let pred = segmenter.predict(image)?;
        let truth = Array2::from_shape_vec(
            (label.height() as usize, label.width() as usize),
            label.as_raw().clone(),
        )
        .expect("GrayImage buffers are height x width");
        evaluator.add(pred.probabilities.view(), truth.view())?;
        Zip::from(&truth)
            .and(&pred.argmax())
            .and(&pred.uncertainty)
            .for_each(|&t, &p, &u| {
                if Some(t) != ignore_index {
                    let s = &mut sums[usize::from(t != p)];
                    s.0 += f64::from(u);
                    s.1 += 1;
                }
            });
    }
    let mean = |(sum, n): (f64, u64)| if n == 0 { f64::NAN } else { sum / n as f64 };
    Ok(Evaluation {
        report: evaluator.report(None)?,
        mean_uncertainty_correct: mean(sums[0]),
        mean_uncertainty_wrong: mean(sums[1]),
    })
}

fn to_array(t: &Tensor) -> Result<ndarray::ArrayD<f32>> {
    let t = t.f_to_device(Device::Cpu)?.f_contiguous()?;
    let shape: Vec<usize> = t.size().iter().map(|&d| d as usize).collect();
    let data = Vec::<f32>::try_from(t.f_flatten(0, -1)?)?;
    Ok(ndarray::ArrayD::from_shape_vec(shape, data).expect("size matches the tensor's numel"))
}

fn shape_error(what: &str, t: &Tensor, e: ndarray::ShapeError) -> SegError {
    SegError::Shape {
        what: format!("{what} ({e})"),
        expected: vec![],
        actual: t.size(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Architecture, DropoutVariant};

    fn segmenter(samples: usize, dropout_prob: f64) -> BayesianSegmenter {
        tch::manual_seed(11);
        let arch = Architecture {
            num_classes: 3,
            width_multiplier: 0.25,
            dropout_prob,
            epistemic_version: DropoutVariant::All,
        };
        BayesianSegmenter::new(
            ErfNet::new(arch, &crate::Backend::cpu()).unwrap(),
            samples,
            3,
        )
        .unwrap()
    }

    fn image() -> RgbImage {
        RgbImage::from_fn(16, 24, |x, y| {
            image::Rgb([(x * 15) as u8, (y * 10) as u8, 128])
        })
    }

    #[test]
    fn mc_prediction_is_seeded_normalised_and_bounded() {
        let _torch = crate::torch_test_lock();
        let mut seg = segmenter(7, 0.5);
        assert!(seg.is_bayesian());
        seg.reseed(5);
        let a = seg.segment(&image()).unwrap();
        assert_eq!(a.probabilities.dim(), (3, 24, 16));
        for s in a.probabilities.sum_axis(ndarray::Axis(0)) {
            assert!((s - 1.0).abs() < 1e-5);
        }
        assert!(
            a.uncertainty
                .iter()
                .all(|&u| (0.0..=3f32.ln() + 1e-5).contains(&u))
        );
        assert!(a.uncertainty.iter().any(|&u| u > 0.0));
        seg.reseed(5);
        assert_eq!(seg.segment(&image()).unwrap(), a, "same seed, same masks");
        seg.reseed(6);
        assert_ne!(seg.segment(&image()).unwrap(), a);
    }

    #[test]
    fn single_sample_is_a_deterministic_entropy_pass() {
        let _torch = crate::torch_test_lock();
        let mut seg = segmenter(1, 0.5);
        assert!(!seg.is_bayesian());
        let a = seg.predict(&image()).unwrap();
        let b = seg.predict(&image()).unwrap();
        assert_eq!(a, b);
        // Uncertainty = entropy of the (single) distribution.
        let p = a
            .probabilities
            .index_axis(ndarray::Axis(2), 0)
            .index_axis(ndarray::Axis(1), 0)
            .to_owned();
        let h: f32 = p.iter().map(|&q| -q * (q + 1e-8).ln()).sum();
        assert!((a.uncertainty[(0, 0)] - h).abs() < 1e-5);
    }

    #[test]
    fn features_are_the_encoder_output_averaged_over_the_samples() {
        let _torch = crate::torch_test_lock();
        let mut seg = segmenter(4, 0.5);
        seg.reseed(3);
        let plain = seg.segment(&image()).unwrap();
        assert!(plain.features.is_none());
        seg.set_features(true).unwrap();
        seg.reseed(3);
        let with = seg.segment(&image()).unwrap();
        assert_eq!(
            with.probabilities, plain.probabilities,
            "same masks, same output"
        );
        let f = with.features.unwrap();
        // A quarter-width encoder ends in 32 channels at 1/8 of the 24 x 16 image.
        assert_eq!(f.dim(), (32, 3, 2));
        // The mean of the 4 dropout samples drawn with the same masks.
        assert!(f.iter().all(|v| v.is_finite()) && f.iter().any(|&v| v != 0.0));
        tch::manual_seed(3);
        let x = to_unit_float(&image_u8(&image()).unwrap().unsqueeze(0)).unwrap();
        let (_, samples) = seg
            .net()
            .forward_with_features(&x.expand([3, -1, -1, -1], false), Mode::McDropout)
            .unwrap();
        let (_, last) = seg
            .net()
            .forward_with_features(&x, Mode::McDropout)
            .unwrap();
        let mean = (samples.sum_dim_intlist([0i64].as_slice(), false, Kind::Float)
            + last.squeeze_dim(0))
            / 4.0;
        let mean: Array3<f32> = to_array(&mean).unwrap().into_dimensionality().unwrap();
        assert!(f.iter().zip(&mean).all(|(a, b)| (a - b).abs() < 1e-5));
    }

    #[test]
    fn an_ensemble_takes_the_members_as_samples() {
        let _torch = crate::torch_test_lock();
        let arch = |p| Architecture {
            num_classes: 3,
            width_multiplier: 0.25,
            dropout_prob: p,
            epistemic_version: DropoutVariant::All,
        };
        let net = |seed| {
            tch::manual_seed(seed);
            ErfNet::new(arch(0.5), &crate::Backend::cpu()).unwrap()
        };
        // Identical members agree: the mean is the member's eval pass, MI is 0.
        let single = BayesianSegmenter::new(net(1), 1, 1)
            .unwrap()
            .predict(&image())
            .unwrap();
        let mut same = BayesianSegmenter::ensemble(vec![net(1), net(1)]).unwrap();
        same.set_features(true).unwrap();
        let p = same.predict(&image()).unwrap();
        assert!(
            p.probabilities
                .iter()
                .zip(&single.probabilities)
                .all(|(a, b)| (a - b).abs() < 1e-6)
        );
        assert!(p.uncertainty.iter().all(|&u| u < 1e-5));
        assert_eq!(p.features.unwrap().dim(), (32, 3, 2));
        // Different members disagree, deterministically (no dropout sampling at inference).
        let mut diverse = BayesianSegmenter::ensemble(vec![net(1), net(2)]).unwrap();
        let a = diverse.predict(&image()).unwrap();
        assert!(a.uncertainty.iter().any(|&u| u > 1e-4));
        assert_eq!(diverse.predict(&image()).unwrap(), a);
        let err = BayesianSegmenter::ensemble(vec![net(1)]).unwrap_err();
        assert!(err.to_string().contains("network.num_models"), "{err}");
        let mixed = vec![
            net(1),
            ErfNet::new(arch(0.1), &crate::Backend::cpu()).unwrap(),
        ];
        assert!(BayesianSegmenter::ensemble(mixed).is_err());
    }

    #[test]
    fn wrong_size_image_is_a_typed_error() {
        let _torch = crate::torch_test_lock();
        let mut seg = segmenter(2, 0.5);
        let err = seg.segment(&RgbImage::new(20, 16)).unwrap_err();
        assert!(err.to_string().contains("20"), "{err}");
    }

    #[test]
    fn zero_samples_is_a_config_error_naming_the_key() {
        let _torch = crate::torch_test_lock();
        let net = || segmenter(2, 0.5).into_net();
        let err = BayesianSegmenter::new(net(), 0, 3).unwrap_err();
        assert_eq!(
            err.to_string(),
            "config error: network.num_mc_epistemic = 0: must be at least 1"
        );
        let err = BayesianSegmenter::new(net(), 4, 0).unwrap_err();
        assert!(
            err.to_string().contains("network.mc_batch_size = 0"),
            "{err}"
        );
    }

    #[test]
    fn evaluation_splits_uncertainty_by_correctness() {
        let _torch = crate::torch_test_lock();
        let mut seg = segmenter(4, 0.5);
        let pairs = vec![(
            image(),
            GrayImage::from_fn(16, 24, |x, _| image::Luma([(x % 3) as u8])),
        )];
        let eval = evaluate(&mut seg, &pairs, Some(0)).unwrap();
        assert!((0.0..=1.0).contains(&eval.report.miou));
        assert!(
            eval.mean_uncertainty_correct.is_finite() || eval.mean_uncertainty_wrong.is_finite()
        );
    }
}
