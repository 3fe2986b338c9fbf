//! Speed of the network against PyTorch on the same machine, f32 or bf16 autocast:
//! an 8-image MC-dropout forward at 128², a single 400² forward and an AdamW training step
//! on 8 images at 128². `tools/bench_erfnet.py` runs the same cases in PyTorch and prints the
//! same JSON, so one command can time both and report the ratio.

use crate::net::Mode;
use crate::{Architecture, Backend, ErfNet, Result, SegError, pytorch};
use serde::{Deserialize, Serialize};
use std::path::Path;
use std::time::Instant;
use tch::nn::OptimizerConfig;
use tch::{Device, Kind, Reduction, Tensor};

/// What to run; the same options go to the PyTorch script.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BenchOptions {
    /// Timed repetitions per case (the median is reported).
    pub reps: usize,
    /// Untimed repetitions first (allocator and oneDNN warm-up).
    pub warmup: usize,
    /// Comparison rounds, each timing ours then PyTorch; per case the best round's median
    /// counts, so a burst of load from other processes hits one round, not the result.
    pub rounds: usize,
    /// Intra-op threads for both engines; unset = libtorch's default.
    pub num_threads: Option<usize>,
    /// Channels-last layout for both engines.
    pub channels_last: bool,
    /// bf16 autocast for both engines (`torch.autocast("cpu", torch.bfloat16)` in PyTorch).
    pub bf16: bool,
    pub num_classes: usize,
    pub width_multiplier: f64,
}

impl Default for BenchOptions {
    fn default() -> Self {
        Self {
            reps: 7,
            warmup: 2,
            rounds: 3,
            num_threads: None,
            channels_last: true,
            bf16: false,
            num_classes: 7,
            width_multiplier: 1.0,
        }
    }
}

/// Timing of one case, milliseconds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BenchCase {
    pub name: String,
    pub median_ms: f64,
    pub min_ms: f64,
    pub max_ms: f64,
}

/// One engine's timings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BenchReport {
    /// "ipp-seg (tch)" or "pytorch".
    pub engine: String,
    pub torch_version: String,
    pub num_threads: usize,
    pub channels_last: bool,
    #[serde(default)]
    pub bf16: bool,
    pub cases: Vec<BenchCase>,
}

/// Both engines and ours / PyTorch per case.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BenchComparison {
    /// Per case the round with the lowest median.
    pub ours: BenchReport,
    pub pytorch: BenchReport,
    /// `(case, ours / pytorch)` of those best medians.
    pub ratios: Vec<(String, f64)>,
    /// Every round's medians `[ours, pytorch]` per case, in [`CASES`] order: the noise.
    pub round_medians_ms: Vec<[Vec<f64>; 2]>,
}

/// The case names, in order, shared with `tools/bench_erfnet.py`.
pub const CASES: [&str; 3] = [
    "fwd_mc_8x3x128x128",
    "fwd_eval_1x3x400x400",
    "train_step_8x3x128x128",
];

/// Times the three cases with this crate's network.
pub fn bench_net(opts: &BenchOptions) -> Result<BenchReport> {
    if let Some(n) = opts.num_threads {
        tch::set_num_threads(n as i32);
    }
    tch::manual_seed(0);
    let arch = Architecture {
        num_classes: opts.num_classes,
        width_multiplier: opts.width_multiplier,
        ..Architecture::default()
    };
    let backend = Backend {
        channels_last: opts.channels_last,
        bf16: opts.bf16,
        ..Backend::cpu()
    };
    let net = ErfNet::new(arch, &backend)?;
    let opt_cpu = (Kind::Float, Device::Cpu);
    let small = Tensor::f_rand([8, 3, 128, 128], opt_cpu)?;
    let large = Tensor::f_rand([1, 3, 400, 400], opt_cpu)?;
    let labels = Tensor::f_randint(
        opts.num_classes as i64,
        [8, 128, 128],
        (Kind::Int64, Device::Cpu),
    )?;
    let mut adamw = tch::nn::AdamW {
        wd: 1e-3,
        ..tch::nn::AdamW::default()
    }
    .build(net.var_store(), 1e-4)?;
    let fwd_mc = time(opts, || {
        tch::no_grad(|| net.forward(&small, Mode::McDropout)).map(drop)
    })?;
    let fwd_eval = time(opts, || {
        tch::no_grad(|| net.forward(&large, Mode::Eval)).map(drop)
    })?;
    let step = time(opts, || {
        let loss = net
            .forward(&small, Mode::Train)?
            .f_cross_entropy_loss::<Tensor>(&labels, None, Reduction::Mean, 0, 0.0)?;
        adamw.zero_grad();
        loss.f_backward()?;
        adamw.step();
        Ok(())
    })?;
    Ok(BenchReport {
        engine: "ipp-seg (tch)".into(),
        torch_version: pytorch::TORCH_VERSION.into(),
        num_threads: tch::get_num_threads() as usize,
        channels_last: opts.channels_last,
        bf16: opts.bf16,
        cases: [fwd_mc, fwd_eval, step]
            .into_iter()
            .zip(CASES)
            .map(|(t, name)| t.named(name))
            .collect(),
    })
}

/// Runs `tools/bench_erfnet.py` with `python` and the same options.
pub fn bench_pytorch(python: &Path, opts: &BenchOptions) -> Result<BenchReport> {
    let script = pytorch::tools_dir().join("bench_erfnet.py");
    let mut cmd = std::process::Command::new(python);
    cmd.arg(&script)
        .args([
            "--reps",
            &opts.reps.to_string(),
            "--warmup",
            &opts.warmup.to_string(),
        ])
        .args(["--classes", &opts.num_classes.to_string()])
        .args(["--width", &opts.width_multiplier.to_string()]);
    if let Some(n) = opts.num_threads {
        cmd.args(["--threads", &n.to_string()]);
    }
    if opts.channels_last {
        cmd.arg("--channels-last");
    }
    if opts.bf16 {
        cmd.arg("--bf16");
    }
    let out = cmd.output().map_err(|e| SegError::io(python, e))?;
    if !out.status.success() {
        return Err(SegError::Python {
            script,
            reason: String::from_utf8_lossy(&out.stderr).trim().to_owned(),
        });
    }
    serde_json::from_slice(&out.stdout).map_err(|e| SegError::Python {
        script,
        reason: format!(
            "unreadable JSON ({e}): {}",
            String::from_utf8_lossy(&out.stdout)
        ),
    })
}

/// `opts.rounds` rounds of ours then PyTorch in one run, with the ratio per case.
pub fn compare_with_pytorch(python: &Path, opts: &BenchOptions) -> Result<BenchComparison> {
    let mut best: Option<(BenchReport, BenchReport)> = None;
    let mut round_medians_ms = Vec::new();
    for _ in 0..opts.rounds.max(1) {
        let ours = bench_net(opts)?;
        let theirs = bench_pytorch(python, opts)?;
        let medians = |r: &BenchReport| r.cases.iter().map(|c| c.median_ms).collect::<Vec<_>>();
        round_medians_ms.push([medians(&ours), medians(&theirs)]);
        best = Some(match best {
            None => (ours, theirs),
            Some((a, b)) => (keep_faster(a, ours), keep_faster(b, theirs)),
        });
    }
    let (ours, pytorch) = best.expect("at least one round");
    let ratios = ours
        .cases
        .iter()
        .filter_map(|c| {
            let theirs = pytorch.cases.iter().find(|p| p.name == c.name)?;
            Some((c.name.clone(), c.median_ms / theirs.median_ms))
        })
        .collect();
    Ok(BenchComparison {
        ours,
        pytorch,
        ratios,
        round_medians_ms,
    })
}

/// Per case, the timing with the lower median.
fn keep_faster(mut best: BenchReport, new: BenchReport) -> BenchReport {
    for (b, n) in best.cases.iter_mut().zip(new.cases) {
        if n.median_ms < b.median_ms {
            *b = n;
        }
    }
    best
}

struct Timing(Vec<f64>);

impl Timing {
    fn named(mut self, name: &str) -> BenchCase {
        self.0.sort_by(f64::total_cmp);
        let v = &self.0;
        BenchCase {
            name: name.into(),
            median_ms: v[v.len() / 2],
            min_ms: v[0],
            max_ms: v[v.len() - 1],
        }
    }
}

fn time(opts: &BenchOptions, mut f: impl FnMut() -> Result<()>) -> Result<Timing> {
    for _ in 0..opts.warmup {
        f()?;
    }
    let mut ms = Vec::with_capacity(opts.reps.max(1));
    for _ in 0..opts.reps.max(1) {
        let start = Instant::now();
        f()?;
        ms.push(start.elapsed().as_secs_f64() * 1e3);
    }
    Ok(Timing(ms))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tiny_bench_reports_the_three_cases() {
        let _torch = crate::torch_test_lock();
        let opts = BenchOptions {
            reps: 1,
            warmup: 0,
            width_multiplier: 0.25,
            ..BenchOptions::default()
        };
        for bf16 in [false, true] {
            let report = bench_net(&BenchOptions {
                bf16,
                ..opts.clone()
            })
            .unwrap();
            assert_eq!(report.bf16, bf16);
            let names: Vec<_> = report.cases.iter().map(|c| c.name.as_str()).collect();
            assert_eq!(names, CASES);
            assert!(
                report
                    .cases
                    .iter()
                    .all(|c| c.min_ms > 0.0 && c.min_ms <= c.median_ms)
            );
        }
    }
}
