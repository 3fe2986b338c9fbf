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
    /// ERFNet speed (MC forward 8x3x128^2, forward 1x3x400^2, train step 8x3x128^2),
    /// side by side with the same net in PyTorch when the venv's torch is importable.
    Net {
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
        /// Time only our network.
        #[arg(long)]
        no_pytorch: bool,
        /// Print JSON instead of a table.
        #[arg(long)]
        json: bool,
    },
}

#[derive(clap::ValueEnum, Clone, Copy, Debug)]
pub enum Scale {
    Paper,
    Demo,
}

fn bench_net(
    threads: Option<usize>,
    reps: usize,
    rounds: usize,
    nchw: bool,
    no_pytorch: bool,
    json: bool,
) -> Result<()> {
    let opts = ipp_seg::BenchOptions {
        num_threads: threads,
        reps,
        rounds,
        channels_last: !nchw,
        ..ipp_seg::BenchOptions::default()
    };
    let python = ipp_seg::venv_python();
    let pytorch = if no_pytorch {
        Err("--no-pytorch".to_owned())
    } else {
        ipp_seg::check_torch(&python)
    };
    match pytorch {
        Ok(()) => {
            let c = ipp_seg::compare_with_pytorch(&python, &opts)?;
            if json {
                println!("{}", serde_json::to_string_pretty(&c)?);
                return Ok(());
            }
            println!(
                "torch {}, {} threads, {}; best-round medians over {rounds} rounds of {reps}",
                c.ours.torch_version,
                c.ours.num_threads,
                if c.ours.channels_last {
                    "channels-last"
                } else {
                    "NCHW"
                }
            );
            println!("| case | ours [ms] | PyTorch [ms] | ours / PyTorch |\n|---|---|---|---|");
            for ((ours, theirs), (_, ratio)) in
                c.ours.cases.iter().zip(&c.pytorch.cases).zip(&c.ratios)
            {
                println!(
                    "| {} | {:.1} | {:.1} | {ratio:.2} |",
                    ours.name, ours.median_ms, theirs.median_ms
                );
            }
        }
        Err(reason) => {
            let r = ipp_seg::bench_net(&opts)?;
            if json {
                println!("{}", serde_json::to_string_pretty(&r)?);
                return Ok(());
            }
            eprintln!("PyTorch not timed ({reason})");
            println!("| case | median [ms] | min [ms] | max [ms] |\n|---|---|---|---|");
            for case in &r.cases {
                println!(
                    "| {} | {:.1} | {:.1} | {:.1} |",
                    case.name, case.median_ms, case.min_ms, case.max_ms
                );
            }
        }
    }
    Ok(())
}

pub fn bench(cmd: &BenchCommand) -> Result<()> {
    match cmd {
        BenchCommand::Net {
            threads,
            reps,
            rounds,
            nchw,
            no_pytorch,
            json,
        } => bench_net(*threads, *reps, *rounds, *nchw, *no_pytorch, *json),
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
