//! MC-dropout statistics as the reference computes them: predictive mean, predictive entropy
//! `-sum_c mean ln(mean + 1e-8)` and BALD mutual information (entropy minus the mean
//! per-sample entropy, natural log, not normalised), accumulated over chunks of samples so
//! T need not fit in one batch.

use crate::Result;
use tch::{Kind, Tensor};

/// The `+ eps` inside every logarithm, as the reference.
pub const LOG_EPS: f64 = 1e-8;

/// Running sums over MC samples of one image: `sum_t p_t` and `sum_t H[p_t]`.
#[derive(Debug)]
pub struct McAccumulator {
    sum_probs: Option<Tensor>,
    sum_entropy: Option<Tensor>,
    samples: i64,
}

/// Result of [`McAccumulator::finish`], all on the accumulator's device.
#[derive(Debug)]
pub struct McStatistics {
    /// `K x H x W` mean of the softmax samples.
    pub mean: Tensor,
    /// `H x W` entropy of the mean, `-sum_c mean ln(mean + eps)` (nats).
    pub entropy: Tensor,
    /// `H x W` BALD mutual information: entropy minus the mean per-sample entropy, clamped at 0
    /// (it is >= 0 in exact arithmetic; rounding can dip below by ~1e-7).
    pub mutual_information: Tensor,
}

/// Entropy over dim `dim` of probabilities `p`, natural log.
fn entropy(p: &Tensor, dim: i64) -> Result<Tensor> {
    let plogp = p.f_mul(&p.f_add_scalar(LOG_EPS)?.f_log()?)?;
    Ok(plogp
        .f_sum_dim_intlist([dim].as_slice(), false, Kind::Float)?
        .f_neg()?)
}

impl McAccumulator {
    /// An accumulator without samples.
    #[must_use]
    pub fn new() -> Self {
        Self {
            sum_probs: None,
            sum_entropy: None,
            samples: 0,
        }
    }

    /// Adds softmax samples `S x K x H x W` (S >= 1) of the same image.
    pub fn add(&mut self, probs: &Tensor) -> Result<()> {
        let s = probs.size()[0];
        let sum_p = probs.f_sum_dim_intlist([0i64].as_slice(), false, Kind::Float)?;
        let sum_h = entropy(probs, 1)?.f_sum_dim_intlist([0i64].as_slice(), false, Kind::Float)?;
        self.sum_probs = Some(match self.sum_probs.take() {
            None => sum_p,
            Some(acc) => acc.f_add(&sum_p)?,
        });
        self.sum_entropy = Some(match self.sum_entropy.take() {
            None => sum_h,
            Some(acc) => acc.f_add(&sum_h)?,
        });
        self.samples += s;
        Ok(())
    }

    /// Samples added so far.
    #[must_use]
    pub fn samples(&self) -> i64 {
        self.samples
    }

    /// Mean, entropy and mutual information; `None` before the first sample.
    pub fn finish(self) -> Result<Option<McStatistics>> {
        let (Some(sum_p), Some(sum_h)) = (self.sum_probs, self.sum_entropy) else {
            return Ok(None);
        };
        let t = self.samples as f64;
        let mean = sum_p.f_div_scalar(t)?;
        let entropy = entropy(&mean, 0)?;
        let mutual_information = entropy.f_sub(&sum_h.f_div_scalar(t)?)?.f_clamp_min(0.0)?;
        Ok(Some(McStatistics {
            mean,
            entropy,
            mutual_information,
        }))
    }
}

impl Default for McAccumulator {
    fn default() -> Self {
        Self::new()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_abs_diff_eq;
    use proptest::prelude::*;

    /// Samples `T x K x 1 x 1` from a list of per-sample distributions.
    fn samples(p: &[&[f32]]) -> Tensor {
        let k = p[0].len() as i64;
        let flat: Vec<f32> = p.iter().flat_map(|s| s.iter().copied()).collect();
        Tensor::from_slice(&flat).reshape([p.len() as i64, k, 1, 1])
    }

    fn stats(p: &[&[f32]]) -> (Vec<f32>, f64, f64) {
        let mut acc = McAccumulator::new();
        acc.add(&samples(p)).unwrap();
        let s = acc.finish().unwrap().unwrap();
        let mean = Vec::<f32>::try_from(s.mean.flatten(0, -1)).unwrap();
        (
            mean,
            s.entropy.double_value(&[0, 0]),
            s.mutual_information.double_value(&[0, 0]),
        )
    }

    #[test]
    fn hand_computed_cases() {
        let _torch = crate::torch_test_lock();
        // Two confident samples that disagree: mean uniform, H = ln 2, each sample H = 0.
        let (mean, h, mi) = stats(&[&[1.0, 0.0], &[0.0, 1.0]]);
        assert_eq!(mean, [0.5, 0.5]);
        assert_abs_diff_eq!(h, 2f64.ln(), epsilon = 1e-6);
        assert_abs_diff_eq!(mi, 2f64.ln(), epsilon = 1e-6);
        // Identical samples: no epistemic uncertainty, H of one sample.
        let (_, h, mi) = stats(&[&[0.2, 0.3, 0.5], &[0.2, 0.3, 0.5]]);
        let expect = -(0.2f64 * 0.2f64.ln() + 0.3 * 0.3f64.ln() + 0.5 * 0.5f64.ln());
        assert_abs_diff_eq!(h, expect, epsilon = 1e-6);
        assert_abs_diff_eq!(mi, 0.0, epsilon = 1e-6);
        // p1 = (0.9, 0.1), p2 = (0.5, 0.5): mean (0.7, 0.3).
        let (_, h, mi) = stats(&[&[0.9, 0.1], &[0.5, 0.5]]);
        let hb = |p: f64| -(p * p.ln() + (1.0 - p) * (1.0 - p).ln());
        assert_abs_diff_eq!(h, hb(0.7), epsilon = 1e-6);
        assert_abs_diff_eq!(mi, hb(0.7) - (hb(0.9) + hb(0.5)) / 2.0, epsilon = 1e-6);
    }

    #[test]
    fn empty_accumulator_has_no_statistics() {
        let _torch = crate::torch_test_lock();
        assert!(McAccumulator::new().finish().unwrap().is_none());
    }

    proptest! {
        #[test]
        fn chunking_does_not_change_the_result(
            logits in proptest::collection::vec(-4.0f32..4.0, 7 * 3 * 4),
            split in 1usize..7,
        ) {
            let _torch = crate::torch_test_lock();
            let all = Tensor::from_slice(&logits).reshape([7, 3, 2, 2]).softmax(1, Kind::Float);
            let mut one = McAccumulator::new();
            one.add(&all).unwrap();
            let mut two = McAccumulator::new();
            two.add(&all.narrow(0, 0, split as i64)).unwrap();
            two.add(&all.narrow(0, split as i64, 7 - split as i64)).unwrap();
            let (a, b) = (one.finish().unwrap().unwrap(), two.finish().unwrap().unwrap());
            prop_assert!(a.mean.allclose(&b.mean, 1e-5, 1e-6, false));
            prop_assert!(a.mutual_information.allclose(&b.mutual_information, 1e-4, 1e-5, false));
            let mi_max = Vec::<f32>::try_from(b.mutual_information.flatten(0, -1)).unwrap();
            // 0 <= MI <= ln K.
            prop_assert!(mi_max.iter().all(|&m| (0.0..=3f32.ln() + 1e-5).contains(&m)));
        }
    }
}
