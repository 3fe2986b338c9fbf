//! `ipp bench plan` and `ipp bench net`: speed figures printed as a table or JSON.

use anyhow::Result;
use clap::Subcommand;
use ipp_plan::bench::{BenchConfig, BenchScale, bench_plan};

#[derive(Subcommand, Debug)]
pub enum BenchCommand {
    /// One network-free mission per planner with seeded synthetic predictions:
    /// replan and map-update medians, steps, peak RSS.
    Plan {
        /// paper (6000^2 cells, 400^2 images) or demo.
        #[arg(long, value_enum, default_value = "paper")]
        scale: Scale,
        /// Only these planners (comma-separated names).
        #[arg(long, value_delimiter = ',')]
        planners: Vec<String>,
        /// Print JSON instead of a table.
        #[arg(long)]
        json: bool,
    },
    /// ERFNet speed (MC forward 8x3x128^2, forward 1x3x400^2, train step 8x3x128^2) in f32
    /// and bf16, side by side with the same net in PyTorch when the venv's torch is importable.
    Net(NetArgs),
}

#[derive(clap::Args, Debug)]
pub struct NetArgs {
    /// Intra-op threads for both engines [default: libtorch's].
    #[arg(long, value_parser = crate::positive)]
    threads: Option<usize>,
    /// Timed repetitions per case and round.
    #[arg(long, default_value_t = 7, value_parser = crate::positive)]
    reps: usize,
    /// Comparison rounds (the best round's median counts per case).
    #[arg(long, default_value_t = 3, value_parser = crate::positive)]
    rounds: usize,
    /// NCHW instead of channels-last, for both engines.
    #[arg(long)]
    nchw: bool,
    /// Precisions to time (comma-separated: f32, bf16).
    #[arg(long, value_delimiter = ',', default_value = "f32,bf16")]
    precision: Vec<BenchPrecision>,
    /// Channel multiplier of the network (1 = the paper's ERFNet, the demo uses 0.25).
    #[arg(long, default_value_t = 1.0)]
    width: f64,
    /// Time only our network.
    #[arg(long)]
    no_pytorch: bool,
    /// Print JSON instead of a table.
    #[arg(long)]
    json: bool,
}

#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
enum BenchPrecision {
    F32,
    Bf16,
}

#[derive(clap::ValueEnum, Clone, Copy, Debug)]
pub enum Scale {
    Paper,
    Demo,
}

/// One precision's timings: ours, and PyTorch's when it ran.
#[derive(serde::Serialize)]
struct PrecisionRun {
    bf16: bool,
    ours: ipp_seg::BenchReport,
    pytorch: Option<ipp_seg::BenchComparison>,
}

impl PrecisionRun {
    fn label(&self) -> &'static str {
        if self.bf16 { "bf16" } else { "f32" }
    }
}

fn bench_net(args: &NetArgs) -> Result<()> {
    let python = ipp_seg::venv_python();
    let pytorch = if args.no_pytorch {
        Err("--no-pytorch".to_owned())
    } else {
        ipp_seg::check_torch(&python)
    };
    if let Err(reason) = &pytorch {
        eprintln!("PyTorch not timed ({reason})");
    }
    let mut runs = Vec::new();
    for &precision in &args.precision {
        let opts = ipp_seg::BenchOptions {
            num_threads: args.threads,
            reps: args.reps,
            rounds: args.rounds,
            channels_last: !args.nchw,
            bf16: precision == BenchPrecision::Bf16,
            width_multiplier: args.width,
            ..ipp_seg::BenchOptions::default()
        };
        runs.push(match pytorch {
            Ok(()) => {
                let c = ipp_seg::compare_with_pytorch(&python, &opts)?;
                PrecisionRun {
                    bf16: opts.bf16,
                    ours: c.ours.clone(),
                    pytorch: Some(c),
                }
            }
            Err(_) => PrecisionRun {
                bf16: opts.bf16,
                ours: ipp_seg::bench_net(&opts)?,
                pytorch: None,
            },
        });
    }
    if args.json {
        println!("{}", serde_json::to_string_pretty(&runs)?);
        return Ok(());
    }
    let Some(first) = runs.first() else {
        anyhow::bail!("--precision names no precision");
    };
    println!(
        "torch {}, {} threads, {}, width {}; best-round medians over {} rounds of {}",
        first.ours.torch_version,
        first.ours.num_threads,
        if first.ours.channels_last {
            "channels-last"
        } else {
            "NCHW"
        },
        args.width,
        args.rounds,
        args.reps
    );
    println!(
        "| case | precision | ours [ms] | PyTorch [ms] | ours / PyTorch |\n|---|---|---|---|---|"
    );
    for run in &runs {
        for (i, ours) in run.ours.cases.iter().enumerate() {
            let (theirs, ratio) = match &run.pytorch {
                Some(c) => (
                    format!("{:.1}", c.pytorch.cases[i].median_ms),
                    format!("{:.2}", c.ratios[i].1),
                ),
                None => ("-".into(), "-".into()),
            };
            println!(
                "| {} | {} | {:.1} | {theirs} | {ratio} |",
                ours.name,
                run.label(),
                ours.median_ms
            );
        }
    }
    if let (Some(f32_run), Some(bf16_run)) =
        (runs.iter().find(|r| !r.bf16), runs.iter().find(|r| r.bf16))
    {
        println!("\n| case | ours bf16 / f32 | PyTorch bf16 / f32 |\n|---|---|---|");
        for (i, case) in f32_run.ours.cases.iter().enumerate() {
            let theirs = match (&f32_run.pytorch, &bf16_run.pytorch) {
                (Some(a), Some(b)) => format!(
                    "{:.2}",
                    b.pytorch.cases[i].median_ms / a.pytorch.cases[i].median_ms
                ),
                _ => "-".into(),
            };
            println!(
                "| {} | {:.2} | {theirs} |",
                case.name,
                bf16_run.ours.cases[i].median_ms / case.median_ms
            );
        }
    }
    Ok(())
}

pub fn bench(cmd: &BenchCommand) -> Result<()> {
    match cmd {
        BenchCommand::Net(args) => bench_net(args),
        BenchCommand::Plan {
            scale,
            planners,
            json,
        } => {
            let mut cfg = BenchConfig::preset(match scale {
                Scale::Paper => BenchScale::Paper,
                Scale::Demo => BenchScale::Demo,
            });
            if !planners.is_empty() {
                cfg.planners = planners
                    .iter()
                    .map(|p| ipp_plan::PlannerKind::parse(p))
                    .collect::<Result<_, _>>()?;
            }
            let report = bench_plan(&cfg)?;
            if *json {
                println!("{}", serde_json::to_string_pretty(&report)?);
                return Ok(());
            }
            print!("{}", report.to_markdown());
            Ok(())
        }
    }
}
