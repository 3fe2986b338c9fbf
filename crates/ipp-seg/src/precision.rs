//! Mixed precision: libtorch's autocast, as PyTorch's `torch.autocast(device, torch.bfloat16)`.
//! Inside an [`Autocast`] region convolutions (and libtorch's other low-precision ops) run in
//! bf16 on bf16 copies of the f32 weights; everything else (BatchNorm statistics, the loss,
//! the optimiser's master weights) stays f32. tch 0.26 only wraps the CUDA switch, so
//! `csrc/autocast.cpp` (built by `build.rs` against the same libtorch) provides the
//! device-generic one.
#![allow(
    unsafe_code,
    reason = "the autocast switch is a C++ call through the shim; each unsafe block states its contract"
)]

use crate::{Result, SegError};
use ipp_core::CpuInfo;
use serde::{Deserialize, Serialize};
use std::marker::PhantomData;
use tch::Device;

/// `network.precision`: the arithmetic of the network's forward passes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Precision {
    /// Everything in f32, as the reference.
    F32,
    /// bf16 autocast (f32 weights, loss and BatchNorm statistics).
    Bf16,
    /// bf16 on CUDA and on CPUs with native bf16 arithmetic (AVX512-BF16, which every AMX
    /// CPU has), else f32: the default, because forced bf16 is emulated on other CPUs at
    /// 6-15x the f32 time (docs/PERFORMANCE.md).
    #[default]
    Auto,
}

impl Precision {
    /// Whether forward passes on `device` run under bf16 autocast on this machine.
    #[must_use]
    pub fn uses_bf16(self, device: Device) -> bool {
        self.uses_bf16_with(device, cpu_has_native_bf16())
    }

    /// The rule of [`Precision::uses_bf16`] for a CPU that has (or lacks) native bf16.
    #[must_use]
    pub fn uses_bf16_with(self, device: Device, native_bf16_cpu: bool) -> bool {
        match self {
            Self::F32 => false,
            Self::Bf16 => true,
            Self::Auto => device.is_cuda() || native_bf16_cpu,
        }
    }

    /// The one-line warning for bf16 forced on a CPU that emulates it, naming `auto`;
    /// `None` where the choice is sound. `cpu` names the machine in the message.
    #[must_use]
    pub fn emulation_warning(self, device: Device, cpu: &CpuInfo) -> Option<String> {
        (self == Self::Bf16 && !device.is_cuda() && !cpu.has_native_bf16()).then(|| {
            format!(
                "warning: network.precision: bf16 is emulated on this CPU ({}: no AVX512-BF16 or AMX) \
                 and runs several times slower than f32; use precision: auto (f32 here, bf16 where the \
                 hardware has it)",
                cpu.summary()
            )
        })
    }
}

/// The CPU executes bf16 dot products natively (oneDNN then uses AVX512-BF16 or AMX).
#[must_use]
pub fn cpu_has_native_bf16() -> bool {
    CpuInfo::this_machine().has_native_bf16()
}

unsafe extern "C" {
    fn ipp_autocast_enter_bf16(device: i32, prev_enabled: *mut i32, prev_dtype: *mut i32) -> i32;
    fn ipp_autocast_exit(device: i32, prev_enabled: i32, prev_dtype: i32) -> i32;
    fn ipp_autocast_is_enabled(device: i32) -> i32;
}

/// libtorch's autocast device code (the shim's 0 CPU, 1 CUDA).
fn device_code(device: Device) -> i32 {
    i32::from(device.is_cuda())
}

/// bf16 autocast on one device for this guard's lifetime; dropping it restores the state it
/// found, so regions nest. Autocast state is per thread in libtorch, hence `!Send`.
#[derive(Debug)]
#[must_use = "autocast ends when the guard is dropped"]
pub struct Autocast {
    device: i32,
    prev_enabled: i32,
    prev_dtype: i32,
    _thread_bound: PhantomData<*const ()>,
}

impl Autocast {
    /// Starts bf16 autocast for `device`'s device type on this thread.
    pub fn bf16(device: Device) -> Result<Self> {
        let code = device_code(device);
        let (mut prev_enabled, mut prev_dtype) = (0, 0);
        // SAFETY: the shim only writes through the two pointers, which outlive the call, and
        // catches every C++ exception.
        let rc = unsafe { ipp_autocast_enter_bf16(code, &mut prev_enabled, &mut prev_dtype) };
        if rc != 0 {
            return Err(SegError::Autocast(format!(
                "libtorch refused to enable bf16 autocast on {device:?}"
            )));
        }
        Ok(Self {
            device: code,
            prev_enabled,
            prev_dtype,
            _thread_bound: PhantomData,
        })
    }

    /// Whether autocast is on for `device` on this thread.
    #[must_use]
    pub fn is_enabled(device: Device) -> bool {
        // SAFETY: reads thread-local libtorch state; no pointers.
        unsafe { ipp_autocast_is_enabled(device_code(device)) == 1 }
    }
}

impl Drop for Autocast {
    fn drop(&mut self) {
        // SAFETY: plain integers; the shim catches every C++ exception. It cannot fail for the
        // device code that `bf16` accepted, so the status is not checked.
        unsafe {
            ipp_autocast_exit(self.device, self.prev_enabled, self.prev_dtype);
        }
    }
}

/// Runs `f` under bf16 autocast on `device` when `bf16` is set, else as it is.
pub fn maybe_bf16<T>(bf16: bool, device: Device, f: impl FnOnce() -> Result<T>) -> Result<T> {
    let _guard = bf16.then(|| Autocast::bf16(device)).transpose()?;
    f()
}

#[cfg(test)]
mod tests {
    use super::*;
    use tch::{Kind, Tensor};

    #[test]
    fn guard_switches_cpu_autocast_and_restores_it_when_nested() {
        let _torch = crate::torch_test_lock();
        assert!(!Autocast::is_enabled(Device::Cpu));
        let x = Tensor::ones([1, 2, 8, 8], (Kind::Float, Device::Cpu));
        let w = Tensor::ones([3, 2, 3, 3], (Kind::Float, Device::Cpu));
        {
            let _outer = Autocast::bf16(Device::Cpu).unwrap();
            assert!(Autocast::is_enabled(Device::Cpu));
            assert_eq!(
                x.conv2d::<Tensor>(&w, None, 1, 1, 1, 1).kind(),
                Kind::BFloat16
            );
            {
                let _inner = Autocast::bf16(Device::Cpu).unwrap();
                assert!(Autocast::is_enabled(Device::Cpu));
            }
            assert!(
                Autocast::is_enabled(Device::Cpu),
                "inner exit keeps the outer region"
            );
        }
        assert!(!Autocast::is_enabled(Device::Cpu));
        assert_eq!(x.conv2d::<Tensor>(&w, None, 1, 1, 1, 1).kind(), Kind::Float);
    }

    #[test]
    fn precision_resolves_per_device_and_kind_of_cpu() {
        for native in [false, true] {
            assert!(!Precision::F32.uses_bf16_with(Device::Cpu, native));
            assert!(Precision::Bf16.uses_bf16_with(Device::Cpu, native));
            assert!(Precision::Auto.uses_bf16_with(Device::Cuda(0), native));
            assert_eq!(Precision::Auto.uses_bf16_with(Device::Cpu, native), native);
        }
        assert_eq!(
            Precision::Auto.uses_bf16(Device::Cpu),
            cpu_has_native_bf16()
        );
        assert_eq!(Precision::default(), Precision::Auto);
        let parsed: Precision = serde_yaml_ng::from_str("bf16").unwrap();
        assert_eq!(parsed, Precision::Bf16);
        assert!(serde_yaml_ng::from_str::<Precision>("fp8").is_err());
    }

    #[test]
    fn forced_bf16_warns_only_where_it_is_emulated() {
        let avx2 = CpuInfo::from_cpuinfo("model name : AMD EPYC 7B13\nflags : avx2 fma\n");
        let amx = CpuInfo::from_cpuinfo("model name : Xeon\nflags : avx2 avx512_bf16 amx_bf16\n");
        let warning = Precision::Bf16
            .emulation_warning(Device::Cpu, &avx2)
            .expect("bf16 on an AVX2-only CPU is emulated");
        assert!(warning.starts_with("warning: "), "{warning}");
        assert!(warning.contains("AMD EPYC 7B13") && warning.contains("precision: auto"));
        assert_eq!(warning.lines().count(), 1);
        assert_eq!(Precision::Bf16.emulation_warning(Device::Cpu, &amx), None);
        assert_eq!(
            Precision::Bf16.emulation_warning(Device::Cuda(0), &avx2),
            None
        );
        for quiet in [Precision::F32, Precision::Auto] {
            assert_eq!(quiet.emulation_warning(Device::Cpu, &avx2), None);
        }
    }
}
