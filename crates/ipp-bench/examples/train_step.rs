//! One lever of a demo retraining at a time: the median wall time of a training step of the
//! demo's network (width 0.5, p = 0.2, 96 px) and of the optimiser's update alone, with the
//! fused AdamW that training uses (`fused`) or tch's per-tensor C++ AdamW (`tch`):
//! `cargo run --release -p ipp-bench --features net --example train_step -- [threads] [f32|bf16] [batch] [reps] [fused|tch] [nhwc|nchw]`.
//! It does not tune glibc's allocator as the `ipp` binary does, so the allocator's share shows
//! by running it again with the same thresholds as glibc tunables:
//! `GLIBC_TUNABLES=glibc.malloc.mmap_threshold=33554432:glibc.malloc.trim_threshold=1073741824`.

use ipp_bench::net::{DEMO_TRAIN_BATCH, DEMO_WIDTH};
use ipp_core::CpuInfo;
use ipp_core::measure::median;
use ipp_seg::{AdamW, Architecture, Backend, ErfNet, Mode};
use std::time::Instant;
use tch::nn::OptimizerConfig;
use tch::{Device, Kind, Reduction, Tensor};

/// The optimiser under test.
enum Optimizer {
    Fused(AdamW),
    PerTensor(tch::nn::Optimizer),
}

impl Optimizer {
    fn zero_grad(&mut self) -> Result<(), Box<dyn std::error::Error>> {
        match self {
            Self::Fused(o) => o.zero_grad()?,
            Self::PerTensor(o) => o.zero_grad(),
        }
        Ok(())
    }

    fn step(&mut self) -> Result<(), Box<dyn std::error::Error>> {
        match self {
            Self::Fused(o) => o.step()?,
            Self::PerTensor(o) => o.step(),
        }
        Ok(())
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let threads: i32 = args.next().map_or(Ok(2), |a| a.parse())?;
    let bf16 = args.next().as_deref() == Some("bf16");
    let batch: i64 = args.next().map_or(Ok(DEMO_TRAIN_BATCH), |a| a.parse())?;
    let reps: usize = args.next().map_or(Ok(40), |a| a.parse())?;
    let fused = args.next().as_deref() != Some("tch");
    let channels_last = args.next().as_deref() != Some("nchw");
    tch::set_num_threads(threads);
    tch::manual_seed(0);
    let arch = Architecture {
        num_classes: 7,
        width_multiplier: DEMO_WIDTH,
        dropout_prob: 0.2,
        ..Architecture::default()
    };
    let backend = Backend {
        device: Device::Cpu,
        channels_last,
        bf16,
    };
    let net = ErfNet::new(arch, &backend)?;
    let (lr, wd) = (1e-3, 1e-3);
    let mut opt = if fused {
        Optimizer::Fused(AdamW::new(net.var_store(), lr, wd)?)
    } else {
        Optimizer::PerTensor(
            tch::nn::AdamW {
                wd,
                ..tch::nn::AdamW::default()
            }
            .build(net.var_store(), lr)?,
        )
    };
    let x = Tensor::f_rand([batch, 3, 96, 96], (Kind::Float, Device::Cpu))?;
    let y = Tensor::f_randint(7, [batch, 96, 96], (Kind::Int64, Device::Cpu))?;
    let (mut step_ms, mut update_ms) = (Vec::new(), Vec::new());
    for rep in 0..reps + 3 {
        let start = Instant::now();
        let loss = net
            .forward(&x, Mode::Train)?
            .f_cross_entropy_loss::<Tensor>(&y, None, Reduction::Mean, 0, 0.0)?;
        opt.zero_grad()?;
        loss.f_backward()?;
        let update = Instant::now();
        opt.step()?;
        if rep >= 3 {
            update_ms.push(update.elapsed().as_secs_f64() * 1e3);
            step_ms.push(start.elapsed().as_secs_f64() * 1e3);
        }
    }
    let step = median(&step_ms).unwrap_or(f64::NAN);
    println!(
        "{}: {threads} threads, {}, batch {batch}, {} AdamW: step {step:.1} ms ({:.2} ms/image), update {:.2} ms (medians of {reps})",
        CpuInfo::this_machine().summary(),
        if bf16 { "bf16" } else { "f32" },
        if fused { "fused" } else { "per-tensor (tch)" },
        step / batch as f64,
        median(&update_ms).unwrap_or(f64::NAN),
    );
    Ok(())
}
