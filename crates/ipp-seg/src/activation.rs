//! The exact (erf) GELU of ERFNet's blocks. On the CPU it runs the shim's kernels
//! (`csrc/gelu.cpp`: one exponential serves the erf and the density, vectorised for AVX2 and
//! AVX-512, picked at run time), which agree with libtorch's `gelu` to within 1e-6 in f32
//! and made the demo's training step about a tenth faster (docs/PERFORMANCE.md); on other
//! devices it is libtorch's own.
#![allow(
    unsafe_code,
    reason = "the CPU kernel is a C++ call through the shim; the unsafe blocks state their contract"
)]

use crate::{Result, SegError};
use std::ffi::{c_int, c_void};
use tch::{Device, Tensor};

unsafe extern "C" {
    fn ipp_gelu(x: *mut c_void, out: *mut *mut c_void) -> c_int;
    #[cfg(test)]
    fn ipp_gelu_variants_differ(
        x: *const f32,
        grad: *const f32,
        n: i64,
        max_diff: *mut f32,
        variants: *mut c_int,
    ) -> c_int;
}

/// `x * Phi(x)`, differentiable, in any layout; dtypes other than f32 and bf16 go to
/// libtorch's kernel inside the same autograd function.
pub(crate) fn gelu(x: &Tensor) -> Result<Tensor> {
    if x.device() != Device::Cpu {
        return Ok(x.f_gelu("none")?);
    }
    let mut out: *mut c_void = std::ptr::null_mut();
    // SAFETY: `x`'s handle points at a live `at::Tensor` that the shim only reads; on success
    // `out` holds a new `at::Tensor*`, allocated with `new` as tch's own handles are, whose
    // ownership passes to the returned `Tensor` (freed by tch's drop); the shim catches every
    // C++ exception.
    let rc = unsafe { ipp_gelu(x.as_ptr().cast_mut().cast(), &mut out) };
    if rc == 0 && !out.is_null() {
        // SAFETY: see above: `out` is a fresh, owned tensor handle.
        Ok(unsafe { Tensor::from_ptr(out.cast()) })
    } else {
        Err(SegError::Torch(tch::TchError::Torch(format!(
            "gelu: {}",
            crate::shim::last_error()
        ))))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use tch::Kind;

    /// Values over GELU's whole shape (the tails, the bend near zero, signed zeros) plus
    /// random ones, as a 4-D batch.
    fn inputs(kind: Kind) -> Tensor {
        let grid = Tensor::linspace(-12.0, 12.0, 4001, (Kind::Float, Device::Cpu));
        let special = Tensor::from_slice(&[0.0f32, -0.0, 1e-30, -1e-30, 40.0, -40.0, 1e4, -1e4]);
        // 2 x 4 x 33 x 31 = 8,184 values in all.
        let random = Tensor::randn([8184 - 4001 - 8], (Kind::Float, Device::Cpu)) * 3.0;
        Tensor::cat(&[grid, special, random], 0)
            .reshape([2, 4, 33, 31])
            .to_kind(kind)
    }

    /// Output and input gradient for the upstream gradient `upstream` (of the output's shape),
    /// by `f`.
    fn forward_backward(
        f: impl Fn(&Tensor) -> Tensor,
        x: &Tensor,
        upstream: &Tensor,
    ) -> (Tensor, Tensor) {
        let x = x.detach().set_requires_grad(true);
        let y = f(&x);
        (&y * upstream).sum(Kind::Double).backward();
        (y.detach(), x.grad())
    }

    fn max_scaled_diff(a: &Tensor, b: &Tensor) -> f64 {
        let (a, b) = (a.to_kind(Kind::Double), b.to_kind(Kind::Double));
        let scale = b.abs().clamp_min(1.0);
        ((a - &b).abs() / scale).max().double_value(&[])
    }

    fn ours(x: &Tensor) -> Tensor {
        gelu(x).unwrap()
    }

    fn libtorch(x: &Tensor) -> Tensor {
        x.gelu("none")
    }

    /// Checks ours against libtorch's forward and backward on `x` (and an upstream gradient
    /// in `x`'s layout unless `upstream` is given) within `tolerance`, relative to max(1, |v|).
    fn agrees(x: &Tensor, upstream: Option<Tensor>, tolerance: f64) {
        tch::manual_seed(3);
        let upstream = upstream.unwrap_or_else(|| x.rand_like() * 2.0 - 1.0);
        let (y, dx) = forward_backward(ours, x, &upstream);
        let (y_ref, dx_ref) = forward_backward(libtorch, x, &upstream);
        assert_eq!(y.size(), y_ref.size());
        assert_eq!(y.kind(), y_ref.kind());
        assert_eq!(
            y.stride(),
            y_ref.stride(),
            "output keeps the input's layout"
        );
        let (fwd, bwd) = (max_scaled_diff(&y, &y_ref), max_scaled_diff(&dx, &dx_ref));
        assert!(fwd <= tolerance, "forward differs by {fwd}");
        assert!(bwd <= tolerance, "backward differs by {bwd}");
    }

    #[test]
    fn f32_matches_libtorch_in_every_layout() {
        tch::manual_seed(0);
        let x = inputs(Kind::Float);
        agrees(&x, None, 1e-6);
        let channels_last = x.permute([0, 2, 3, 1]).contiguous().permute([0, 3, 1, 2]);
        agrees(&channels_last, None, 1e-6);
        // A strided view: the kernels run over the runs TensorIterator finds in it.
        agrees(&x.transpose(2, 3).narrow(3, 1, 20), None, 1e-6);
        // An upstream gradient whose strides differ from the input's.
        let upstream = x.rand_like().contiguous();
        assert_ne!(upstream.stride(), channels_last.stride());
        agrees(&channels_last, Some(upstream), 1e-6);
    }

    #[test]
    fn bf16_matches_libtorch_to_its_rounding() {
        tch::manual_seed(1);
        // At most one bf16 step (2^-8 relative), where the two round f32 values that differ
        // in their last bits to different neighbours.
        agrees(&inputs(Kind::BFloat16), None, 1.0 / 256.0);
    }

    #[test]
    fn other_dtypes_use_libtorch_exactly() {
        tch::manual_seed(2);
        let x = inputs(Kind::Double);
        agrees(&x, None, 0.0);
    }

    /// The same values on every CPU: +inf stays +inf (GELU's limit), NaN stays NaN, and -inf
    /// becomes NaN (-inf times a CDF of 0), so a diverging network is never masked by finite
    /// activations. libtorch's kernel is not a fixed reference here: on AVX2 it gives the
    /// same, but its AVX-512 kernel (an AMD EPYC of the Zen 5 kind) turns +inf into NaN.
    #[test]
    fn non_finite_inputs_give_the_same_values_on_every_cpu() {
        let x = Tensor::from_slice(&[f32::INFINITY, f32::NEG_INFINITY, f32::NAN, 3.0]);
        let y = Vec::<f32>::try_from(ours(&x)).unwrap();
        assert_eq!(y[0], f32::INFINITY);
        assert!(y[1].is_nan() && y[2].is_nan(), "{y:?}");
        let finite = Vec::<f32>::try_from(libtorch(&x.narrow(0, 3, 1))).unwrap();
        assert!(
            (y[3] - finite[0]).abs() <= 1e-6 * finite[0],
            "{} vs {}",
            y[3],
            finite[0]
        );
    }

    #[test]
    fn every_instruction_set_variant_agrees() {
        let x: Vec<f32> = (0..=24_000).map(|i| -12.0 + i as f32 * 1e-3).collect();
        let grad: Vec<f32> = x.iter().map(|v| (v * 7.0).sin()).collect();
        let (mut max_diff, mut variants) = (f32::NAN, 0);
        // SAFETY: both slices hold `n` values and outlive the call; the outputs are plain
        // locals; the shim catches every C++ exception.
        let rc = unsafe {
            ipp_gelu_variants_differ(
                x.as_ptr(),
                grad.as_ptr(),
                x.len() as i64,
                &mut max_diff,
                &mut variants,
            )
        };
        assert_eq!(rc, 0, "{}", crate::shim::last_error());
        assert!(variants >= 1);
        // Only fused multiply-adds round differently.
        assert!(max_diff <= 1e-6, "{variants} variants differ by {max_diff}");
    }

    #[test]
    fn a_saved_input_changed_in_place_is_an_error_not_a_wrong_gradient() {
        let x = inputs(Kind::Float).set_requires_grad(true);
        let mut hidden = &x * 1.0;
        let y = ours(&hidden).sum(Kind::Float);
        let _ = tch::no_grad(|| hidden.f_add_scalar_(1.0)).unwrap();
        let err = Tensor::f_run_backward(&[&y], &[&x], false, false).unwrap_err();
        assert!(err.to_string().contains("inplace"), "{err}");
    }

    #[test]
    fn inference_records_no_graph() {
        let x = inputs(Kind::Float).set_requires_grad(true);
        let y = tch::no_grad(|| ours(&x));
        assert!(!y.requires_grad());
        assert!(ours(&x).requires_grad());
    }
}
