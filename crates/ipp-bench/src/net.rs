//! Speed of the network against PyTorch on the same machine and device (CPU or GPU), f32 or
//! bf16 autocast: an 8-image MC-dropout forward at 128², a single 400² forward and an AdamW
//! training step on 8 images at 128² ([`CASES`]); with `paper_scale` also the paper's MC
//! forward of T = 50 samples of one 400² image and a training step of 8 images at 400²
//! ([`PAPER_CASES`]), and the demo's own two workloads at the demo's width ([`DEMO_CASES`]).
//! `tools/bench_erfnet.py` runs the same cases in PyTorch and prints the same JSON, so one
//! command can time both and report the ratio. Each case also reports its convolution
//! GFLOP/s against a GEMM probe run in the same process and precision ([`gemm_peak_gflops`]),
//! so a figure reads as a fraction of this machine's peak. [`bench_mc_samples`] times
//! MC-dropout inference of one image against the number of samples T.

use ipp_core::CpuInfo;
use ipp_core::measure::median;
use ipp_seg::{
    AdamW, Architecture, Backend, BayesianSegmenter, DeviceChoice, ErfNet, Mode, SegError,
};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::time::Instant;
use tch::{Device, Kind, Reduction, Tensor};

/// Failures of the network benchmarks.
#[derive(Debug, thiserror::Error)]
pub enum NetBenchError {
    /// The network could not be built or run (such as no CUDA device for `cuda`).
    #[error(transparent)]
    Seg(#[from] SegError),
    /// A libtorch call failed.
    #[error("libtorch: {0}")]
    Torch(#[from] tch::TchError),
    /// The Python interpreter could not be started.
    #[error("cannot run {}: {cause}", python.display())]
    Spawn {
        /// The interpreter.
        python: PathBuf,
        /// Why it did not start.
        cause: std::io::Error,
    },
    /// `tools/bench_erfnet.py` failed or printed no readable report.
    #[error("python script {}: {reason}", script.display())]
    Python {
        /// The script.
        script: PathBuf,
        /// Its standard error, or the unreadable output.
        reason: String,
    },
}

/// The result type of the network benchmarks.
pub type Result<T, E = NetBenchError> = std::result::Result<T, E>;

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
    /// Output classes of the network.
    pub num_classes: usize,
    /// ERFNet channel width multiplier of the standard and paper cases (the demo cases
    /// run at [`DEMO_WIDTH`]).
    pub width_multiplier: f64,
    /// Where both engines run (`auto`: the GPU when libtorch sees one).
    pub device: DeviceChoice,
    /// Add [`PAPER_CASES`] (seconds per repetition on a CPU).
    pub paper_scale: bool,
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
            device: DeviceChoice::Cpu,
            paper_scale: false,
        }
    }
}

/// Timing of one case, milliseconds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BenchCase {
    /// The case's name ([`Case::name`]).
    pub name: String,
    /// Median of the timed repetitions, ms.
    pub median_ms: f64,
    /// Fastest repetition, ms.
    pub min_ms: f64,
    /// Slowest repetition, ms.
    pub max_ms: f64,
    /// Convolution GFLOP of one repetition ([`Case::gflop`]; the PyTorch twin's cases get
    /// ours, the networks being the same).
    #[serde(default)]
    pub gflop: f64,
}

impl BenchCase {
    /// Achieved convolution GFLOP/s at the median.
    #[must_use]
    pub fn gflops(&self) -> f64 {
        self.gflop / (self.median_ms * 1e-3)
    }
}

/// One engine's timings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BenchReport {
    /// "ipp-seg (tch)" or "pytorch".
    pub engine: String,
    /// The libtorch or PyTorch version.
    pub torch_version: String,
    /// "cpu" or "cuda".
    #[serde(default = "cpu")]
    pub device: String,
    /// Intra-op threads the engine ran with.
    pub num_threads: usize,
    /// Whether the channels-last layout was used.
    pub channels_last: bool,
    /// Whether bf16 autocast was on.
    #[serde(default)]
    pub bf16: bool,
    /// One timing per case, in [`cases`] order.
    pub cases: Vec<BenchCase>,
    /// The CPU ([`CpuInfo::summary`]), also for GPU runs (the host).
    #[serde(default)]
    pub cpu: String,
    /// The GEMM probe's GFLOP/s in this report's precision (ours only).
    #[serde(default)]
    pub gemm_peak_gflops: Option<f64>,
}

/// Both engines and ours / PyTorch per case.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BenchComparison {
    /// Per case the round with the lowest median.
    pub ours: BenchReport,
    /// PyTorch's, chosen the same way.
    pub pytorch: BenchReport,
    /// `(case, ours / pytorch)` of those best medians.
    pub ratios: Vec<(String, f64)>,
    /// Every round's medians `[ours, pytorch]` per case, in [`cases`] order: the noise.
    pub round_medians_ms: Vec<[Vec<f64>; 2]>,
}

fn cpu() -> String {
    "cpu".into()
}

/// What a case times.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Work {
    /// BatchNorm in eval, dropout sampling, no gradients.
    McForward,
    /// Eval mode, no gradients.
    EvalForward,
    /// Train mode, cross-entropy ignoring class 0, backward, one AdamW step.
    TrainStep,
}

impl Work {
    /// The network mode of a forward-only case.
    fn forward_mode(self) -> Option<Mode> {
        match self {
            Self::McForward => Some(Mode::McDropout),
            Self::EvalForward => Some(Mode::Eval),
            Self::TrainStep => None,
        }
    }
}

/// One timed case: `batch` images of `px`² pixels.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Case {
    /// What is timed.
    pub work: Work,
    /// Batch size of one repetition (in the paper's and demo's MC cases, the T samples
    /// of one image).
    pub batch: i64,
    /// Image side, pixels.
    pub px: i64,
    /// Runs the demo's network ([`DEMO_WIDTH`]) whatever the bench's width.
    pub demo: bool,
}

/// `network.width_multiplier` of configs/demo.yaml (a CLI test checks they agree).
pub const DEMO_WIDTH: f64 = 0.5;

impl Case {
    /// The name shared with `tools/bench_erfnet.py`, e.g. `fwd_mc_8x3x128x128`.
    #[must_use]
    pub fn name(&self) -> String {
        let work = match self.work {
            Work::McForward => "fwd_mc",
            Work::EvalForward => "fwd_eval",
            Work::TrainStep => "train_step",
        };
        let prefix = if self.demo { "demo_" } else { "" };
        format!("{prefix}{work}_{}x3x{}x{}", self.batch, self.px, self.px)
    }

    /// The network width this case runs at.
    #[must_use]
    pub fn width(&self, opts: &BenchOptions) -> f64 {
        if self.demo {
            DEMO_WIDTH
        } else {
            opts.width_multiplier
        }
    }

    /// Convolution GFLOP of one repetition of `net`: forward passes, and for a training
    /// step the backward's input and weight gradients too (3 x the forward).
    #[must_use]
    pub fn gflop(&self, net: &ErfNet) -> f64 {
        let passes = match self.work {
            Work::TrainStep => 3.0,
            Work::McForward | Work::EvalForward => 1.0,
        };
        passes * self.batch as f64 * net.forward_flops(self.px, self.px) * 1e-9
    }
}

/// The standard cases, in order; `tools/bench_erfnet.py` has the same list.
pub const CASES: [Case; 3] = [
    Case {
        work: Work::McForward,
        batch: 8,
        px: 128,
        demo: false,
    },
    Case {
        work: Work::EvalForward,
        batch: 1,
        px: 400,
        demo: false,
    },
    Case {
        work: Work::TrainStep,
        batch: 8,
        px: 128,
        demo: false,
    },
];

/// `training.batch_size` of configs/demo.yaml (a CLI test checks they agree).
pub const DEMO_TRAIN_BATCH: i64 = 32;

/// The demo's workloads at its width: the MC inference of one 96² image (T = 10 samples in
/// one batch of `mc_batch_size` 10) and a training step of its batch ([`DEMO_TRAIN_BATCH`])
/// at 96².
pub const DEMO_CASES: [Case; 2] = [
    Case {
        work: Work::McForward,
        batch: 10,
        px: 96,
        demo: true,
    },
    Case {
        work: Work::TrainStep,
        batch: DEMO_TRAIN_BATCH,
        px: 96,
        demo: true,
    },
];

/// The paper's workloads: T = 50 dropout samples of one 400² image in one batch, and a
/// training step of the paper's batch of 8 at 400².
pub const PAPER_CASES: [Case; 2] = [
    Case {
        work: Work::McForward,
        batch: 50,
        px: 400,
        demo: false,
    },
    Case {
        work: Work::TrainStep,
        batch: 8,
        px: 400,
        demo: false,
    },
];

/// The cases `opts` asks for, in order.
#[must_use]
pub fn cases(opts: &BenchOptions) -> Vec<Case> {
    let paper: &[Case] = if opts.paper_scale { &PAPER_CASES } else { &[] };
    CASES
        .iter()
        .chain(&DEMO_CASES)
        .chain(paper)
        .copied()
        .collect()
}

/// Applies the thread count and seed of `opts` and returns the network it asks for.
fn setup(opts: &BenchOptions) -> Result<(Architecture, Backend)> {
    setup_width(opts, opts.width_multiplier)
}

/// [`setup`] at another width.
fn setup_width(opts: &BenchOptions, width_multiplier: f64) -> Result<(Architecture, Backend)> {
    if let Some(n) = opts.num_threads {
        tch::set_num_threads(n as i32);
    }
    tch::manual_seed(0);
    let arch = Architecture {
        num_classes: opts.num_classes,
        width_multiplier,
        ..Architecture::default()
    };
    let backend = Backend {
        device: opts.device.resolve()?,
        channels_last: opts.channels_last,
        bf16: opts.bf16,
    };
    Ok((arch, backend))
}

/// Times [`cases`] with this crate's network, then the GEMM probe.
pub fn bench_net(opts: &BenchOptions) -> Result<BenchReport> {
    let mut timed = Vec::new();
    let mut device = Device::Cpu;
    // One network (and optimiser) per width, built when a case first needs it.
    let mut nets: Vec<(f64, ErfNet, AdamW)> = Vec::new();
    for case in cases(opts) {
        let width = case.width(opts);
        let slot = match nets.iter().position(|(w, ..)| *w == width) {
            Some(slot) => slot,
            None => {
                let (arch, backend) = setup_width(opts, width)?;
                device = backend.device;
                let net = ErfNet::new(arch, &backend)?;
                let adamw = AdamW::new(net.var_store(), 1e-4, 1e-3)?;
                nets.push((width, net, adamw));
                nets.len() - 1
            }
        };
        let (_, net, adamw) = &mut nets[slot];
        let x = Tensor::f_rand([case.batch, 3, case.px, case.px], (Kind::Float, device))?;
        let timing = match case.work.forward_mode() {
            Some(mode) => time(opts, device, || {
                drop(tch::no_grad(|| net.forward(&x, mode))?);
                Ok(())
            })?,
            None => {
                let labels = Tensor::f_randint(
                    opts.num_classes as i64,
                    [case.batch, case.px, case.px],
                    (Kind::Int64, device),
                )?;
                time(opts, device, || {
                    let loss = net
                        .forward(&x, Mode::Train)?
                        .f_cross_entropy_loss::<Tensor>(&labels, None, Reduction::Mean, 0, 0.0)?;
                    adamw.zero_grad()?;
                    loss.f_backward()?;
                    adamw.step()?;
                    Ok(())
                })?
            }
        };
        let mut named = timing.named(&case.name());
        named.gflop = case.gflop(net);
        timed.push(named);
    }
    Ok(BenchReport {
        engine: "ipp-seg (tch)".into(),
        torch_version: ipp_seg::TORCH_VERSION.into(),
        device: device_name(device).into(),
        num_threads: tch::get_num_threads() as usize,
        channels_last: opts.channels_last,
        bf16: opts.bf16,
        cases: timed,
        cpu: CpuInfo::this_machine().summary(),
        gemm_peak_gflops: Some(gemm_peak_gflops(opts)?),
    })
}

/// The GEMM probe: the best GFLOP/s of a square GEMM (1024 channels in and out over
/// 32² pixels on a CPU, 4096 over 64² on a GPU) run as a channels-last 1x1 convolution, so it
/// goes through the same oneDNN (or cuDNN) kernels as the network's convolutions, in `opts`'
/// precision and thread count. libtorch's `matmul` would measure MKL instead, which runs
/// AVX2 code on AMD CPUs: 230 against oneDNN's 470 GFLOP/s on the AMD EPYC (Zen 5) of
/// docs/PERFORMANCE.md. The bf16 probe multiplies bf16 tensors, which oneDNN runs on AMX or
/// AVX512-BF16 where the CPU has them and emulates elsewhere.
pub fn gemm_peak_gflops(opts: &BenchOptions) -> Result<f64> {
    let device = setup(opts)?.1.device;
    let (channels, px): (i64, i64) = if device.is_cuda() {
        (4096, 64)
    } else {
        (1024, 32)
    };
    let kind = if opts.bf16 {
        Kind::BFloat16
    } else {
        Kind::Float
    };
    let channels_last = |t: Tensor| -> Result<Tensor> {
        Ok(t.f_to_kind(kind)?
            .f_permute([0, 2, 3, 1])?
            .f_contiguous()?
            .f_permute([0, 3, 1, 2])?)
    };
    let x = channels_last(Tensor::f_rand(
        [1, channels, px, px],
        (Kind::Float, device),
    )?)?;
    let w = channels_last(Tensor::f_rand(
        [channels, channels, 1, 1],
        (Kind::Float, device),
    )?)?;
    let probe = BenchOptions {
        warmup: 2,
        reps: 5,
        ..opts.clone()
    };
    let timing = time(&probe, device, || {
        drop(tch::no_grad(|| x.f_conv2d::<Tensor>(&w, None, 1, 0, 1, 1))?);
        Ok(())
    })?;
    let best_s = timing.named("gemm probe").min_ms * 1e-3;
    Ok(2.0 * (channels * channels * px * px) as f64 * 1e-9 / best_s)
}

fn device_name(device: Device) -> &'static str {
    if device.is_cuda() { "cuda" } else { "cpu" }
}

/// Runs `tools/bench_erfnet.py` with `python` and the same options.
pub fn bench_pytorch(python: &Path, opts: &BenchOptions) -> Result<BenchReport> {
    let script = ipp_seg::tools_dir().join("bench_erfnet.py");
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
    if opts.paper_scale {
        cmd.arg("--paper-scale");
    }
    cmd.args(["--device", device_name(opts.device.resolve()?)]);
    let out = cmd.output().map_err(|cause| NetBenchError::Spawn {
        python: python.to_owned(),
        cause,
    })?;
    if !out.status.success() {
        return Err(NetBenchError::Python {
            script,
            reason: String::from_utf8_lossy(&out.stderr).trim().to_owned(),
        });
    }
    serde_json::from_slice(&out.stdout).map_err(|e| NetBenchError::Python {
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
    let (ours, mut pytorch) = best.expect("at least one round");
    for theirs in &mut pytorch.cases {
        if let Some(c) = ours.cases.iter().find(|c| c.name == theirs.name) {
            theirs.gflop = c.gflop;
        }
    }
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

/// Repetitions of one case, ms (at least one).
struct Timing(Vec<f64>);

impl Timing {
    fn named(self, name: &str) -> BenchCase {
        let v = &self.0;
        BenchCase {
            name: name.into(),
            median_ms: median(v).unwrap_or(0.0),
            min_ms: v.iter().copied().fold(f64::INFINITY, f64::min),
            max_ms: v.iter().copied().fold(0.0, f64::max),
            gflop: 0.0,
        }
    }
}

/// MC-dropout inference of one image with `samples` samples, ms.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct McTiming {
    /// MC-dropout samples T.
    pub samples: usize,
    /// Median over the repetitions, ms.
    pub median_ms: f64,
    /// Fastest repetition, ms.
    pub min_ms: f64,
}

/// Times [`BayesianSegmenter::predict`] (the forward passes, then mean and BALD MI) of
/// one random `image_px`² image for each T in `samples`, `reps` times each after one
/// untimed call; `mc_batch_size` samples per forward pass, as in a run's config.
pub fn bench_mc_samples(
    opts: &BenchOptions,
    image_px: u32,
    samples: &[usize],
    mc_batch_size: usize,
) -> Result<Vec<McTiming>> {
    let (arch, backend) = setup(opts)?;
    let device = backend.device;
    let image = image::RgbImage::from_fn(image_px, image_px, |x, y| {
        image::Rgb([
            (x * 7 % 256) as u8,
            (y * 13 % 256) as u8,
            ((x + y) % 256) as u8,
        ])
    });
    let mut segmenter = BayesianSegmenter::new(ErfNet::new(arch, &backend)?, 1, mc_batch_size)?;
    let mut timings = Vec::with_capacity(samples.len());
    for &t in samples {
        segmenter = BayesianSegmenter::new(segmenter.into_net(), t, mc_batch_size)?;
        let warm_once = BenchOptions {
            warmup: 1,
            ..opts.clone()
        };
        let case = time(&warm_once, device, || {
            segmenter.predict(&image)?;
            Ok(())
        })?
        .named("mc");
        timings.push(McTiming {
            samples: t,
            median_ms: case.median_ms,
            min_ms: case.min_ms,
        });
    }
    Ok(timings)
}

/// `f`'s wall time; on a GPU each repetition waits for its kernels, which run
/// asynchronously.
fn time(opts: &BenchOptions, device: Device, mut f: impl FnMut() -> Result<()>) -> Result<Timing> {
    let mut run = || {
        f()?;
        if let Device::Cuda(index) = device {
            tch::Cuda::synchronize(index as i64);
        }
        Ok::<_, NetBenchError>(())
    };
    for _ in 0..opts.warmup {
        run()?;
    }
    let mut ms = Vec::with_capacity(opts.reps.max(1));
    for _ in 0..opts.reps.max(1) {
        let start = Instant::now();
        run()?;
        ms.push(start.elapsed().as_secs_f64() * 1e3);
    }
    Ok(Timing(ms))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tiny_benches_report_their_cases() {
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
            let names: Vec<_> = report.cases.iter().map(|c| c.name.clone()).collect();
            assert_eq!(
                names,
                [
                    "fwd_mc_8x3x128x128",
                    "fwd_eval_1x3x400x400",
                    "train_step_8x3x128x128",
                    "demo_fwd_mc_10x3x96x96",
                    "demo_train_step_32x3x96x96"
                ]
            );
            assert!(
                report
                    .cases
                    .iter()
                    .all(|c| c.min_ms > 0.0 && c.min_ms <= c.median_ms && c.gflops() > 0.0)
            );
            // A training step is 3 forward passes' work; the demo's net is wider than the
            // quarter-width one of the other cases.
            let gflop = |i: usize| report.cases[i].gflop;
            let per_image_128 = gflop(0) / 8.0;
            assert!((gflop(2) - 3.0 * 8.0 * per_image_128).abs() < 1e-9);
            assert!(gflop(4) / 16.0 / (96.0f64 * 96.0) > per_image_128 / (128.0 * 128.0));
            assert!(report.gemm_peak_gflops.is_some_and(|g| g > 0.0));
            assert!(!report.cpu.is_empty());
        }
        let paper = BenchOptions {
            paper_scale: true,
            ..opts.clone()
        };
        let names: Vec<_> = cases(&paper).iter().map(Case::name).collect();
        assert_eq!(
            names[5..],
            ["fwd_mc_50x3x400x400", "train_step_8x3x400x400"]
        );
        let mc = bench_mc_samples(&opts, 32, &[1, 3], 2).unwrap();
        let samples: Vec<_> = mc.iter().map(|m| m.samples).collect();
        assert_eq!(samples, [1, 3]);
        assert!(mc.iter().all(|m| m.min_ms > 0.0 && m.min_ms <= m.median_ms));
    }
}
