//! AdamW as one fused libtorch kernel over every parameter (`csrc/fused_adamw.cpp`), the
//! update of PyTorch's `torch.optim.AdamW(fused=True)`. tch's optimiser wraps the C++
//! `torch::optim::AdamW`, which runs about ten small ops per parameter tensor: for ERFNet's
//! 226 tensors 3.4 ms of a 45 ms demo training step on an AMD EPYC (Zen 5) against 1.3 ms
//! fused (docs/PERFORMANCE.md).
#![allow(
    unsafe_code,
    reason = "the fused kernel is a C++ call through the shim; each unsafe block states its contract"
)]

use crate::{Result, SegError};
use std::ffi::{c_int, c_void};
use tch::nn::VarStore;
use tch::{Kind, Tensor};

unsafe extern "C" {
    fn ipp_fused_adamw(
        params: *const *mut c_void,
        grads: *const *mut c_void,
        exp_avgs: *const *mut c_void,
        exp_avg_sqs: *const *mut c_void,
        steps: *const *mut c_void,
        n: c_int,
        lr: f64,
        beta1: f64,
        beta2: f64,
        weight_decay: f64,
        eps: f64,
    ) -> c_int;
    fn ipp_clear_grads(tensors: *const *mut c_void, n: c_int) -> c_int;
}

/// The shim's message after a failed call, as an error.
fn shim_error() -> SegError {
    SegError::Optimizer(crate::shim::last_error())
}

/// The C handles of `tensors`, picked by `indices`.
fn handles(tensors: &[Tensor], indices: impl Iterator<Item = usize>) -> Vec<*mut c_void> {
    indices
        .map(|i| tensors[i].as_ptr().cast_mut().cast())
        .collect()
}

fn c_len(n: usize) -> Result<c_int> {
    c_int::try_from(n)
        .map_err(|_| SegError::Optimizer("more parameter tensors than a C int".into()))
}

/// AdamW (decoupled weight decay, no amsgrad) over a [`VarStore`]'s trainable variables,
/// with PyTorch's defaults: betas (0.9, 0.999), eps 1e-8.
#[derive(Debug)]
pub struct AdamW {
    params: Vec<Tensor>,
    exp_avgs: Vec<Tensor>,
    exp_avg_sqs: Vec<Tensor>,
    /// The step count, one f32 scalar the kernel reads for every parameter (they all step
    /// together), incremented before each update.
    step: Tensor,
    lr: f64,
    weight_decay: f64,
}

impl AdamW {
    const BETA1: f64 = 0.9;
    const BETA2: f64 = 0.999;
    const EPS: f64 = 1e-8;

    /// Zero moments for every trainable variable of `vs`.
    pub fn new(vs: &VarStore, lr: f64, weight_decay: f64) -> Result<Self> {
        let params = vs.trainable_variables();
        let zeros = |p: &Tensor| p.f_zeros_like();
        Ok(Self {
            exp_avgs: params.iter().map(zeros).collect::<Result<_, _>>()?,
            exp_avg_sqs: params.iter().map(zeros).collect::<Result<_, _>>()?,
            step: Tensor::f_zeros([], (Kind::Float, vs.device()))?,
            params,
            lr,
            weight_decay,
        })
    }

    /// The learning rate of the following steps (a schedule sets it per step).
    pub fn set_lr(&mut self, lr: f64) {
        self.lr = lr;
    }

    /// Drops the gradients that the last backward pass left (PyTorch's
    /// `zero_grad(set_to_none=True)`): the next backward pass writes fresh ones.
    pub fn zero_grad(&mut self) -> Result<()> {
        let params = handles(&self.params, 0..self.params.len());
        // SAFETY: every handle points at a live `at::Tensor` of `self.params`, which outlives
        // the call; the shim catches every C++ exception.
        let rc = unsafe { ipp_clear_grads(params.as_ptr(), c_len(params.len())?) };
        if rc == 0 { Ok(()) } else { Err(shim_error()) }
    }

    /// One update of every parameter from its gradient (a parameter without one, which
    /// the loss did not reach, keeps its value and moments).
    pub fn step(&mut self) -> Result<()> {
        let grads: Vec<Tensor> = self.params.iter().map(Tensor::grad).collect();
        let with_grad: Vec<usize> = (0..grads.len()).filter(|&i| grads[i].defined()).collect();
        if with_grad.is_empty() {
            return Ok(());
        }
        let _ = tch::no_grad(|| self.step.f_add_scalar_(1.0))?;
        let picked = |tensors: &[Tensor]| handles(tensors, with_grad.iter().copied());
        let steps = vec![self.step.as_ptr().cast_mut().cast::<c_void>(); with_grad.len()];
        let (params, grad_ptrs) = (picked(&self.params), picked(&grads));
        let (exp_avgs, exp_avg_sqs) = (picked(&self.exp_avgs), picked(&self.exp_avg_sqs));
        let n = c_len(with_grad.len())?;
        // SAFETY: every handle points at a live `at::Tensor` owned by `self` or `grads`, which
        // outlive the call; the five lists have `n` entries; the shim catches every C++
        // exception and only reads the handles.
        let rc = unsafe {
            ipp_fused_adamw(
                params.as_ptr(),
                grad_ptrs.as_ptr(),
                exp_avgs.as_ptr(),
                exp_avg_sqs.as_ptr(),
                steps.as_ptr(),
                n,
                self.lr,
                Self::BETA1,
                Self::BETA2,
                self.weight_decay,
                Self::EPS,
            )
        };
        if rc == 0 { Ok(()) } else { Err(shim_error()) }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use tch::nn::OptimizerConfig;
    use tch::{Device, Reduction};

    /// The fused update and tch's per-tensor C++ AdamW take the same steps.
    #[test]
    fn matches_the_per_tensor_adamw_of_tch() {
        let _torch = crate::torch_test_lock();
        let make = || {
            tch::manual_seed(3);
            let vs = VarStore::new(Device::Cpu);
            let root = vs.root();
            let w = root.randn("w", &[4, 3], 0.0, 1.0);
            let b = root.randn("b", &[4], 0.0, 1.0);
            (vs, w, b)
        };
        let x = Tensor::randn([16, 3], (Kind::Float, Device::Cpu));
        let y = Tensor::randint(4, [16], (Kind::Int64, Device::Cpu));
        let loss = |w: &Tensor, b: &Tensor| {
            x.matmul(&w.tr())
                .f_add(b)
                .unwrap()
                .cross_entropy_loss::<Tensor>(&y, None, Reduction::Mean, -100, 0.0)
        };
        let (vs_ref, w_ref, b_ref) = make();
        let mut reference = tch::nn::AdamW {
            wd: 0.05,
            ..tch::nn::AdamW::default()
        }
        .build(&vs_ref, 0.01)
        .unwrap();
        let (vs, w, b) = make();
        let mut fused = AdamW::new(&vs, 0.01, 0.05).unwrap();
        for step in 0..5 {
            let lr = 0.01 / f64::from(step + 1);
            reference.set_lr(lr);
            fused.set_lr(lr);
            reference.zero_grad();
            loss(&w_ref, &b_ref).backward();
            reference.step();
            fused.zero_grad().unwrap();
            loss(&w, &b).backward();
            fused.step().unwrap();
        }
        for (a, b) in [(&w, &w_ref), (&b, &b_ref)] {
            let gap = (a - b).abs().max().double_value(&[]);
            assert!(gap < 1e-6, "fused and per-tensor AdamW differ by {gap}");
        }
        assert_ne!(w.double_value(&[0, 0]), {
            let (_, fresh, _) = make();
            fresh.double_value(&[0, 0])
        });
    }
}
