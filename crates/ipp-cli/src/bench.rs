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
}

#[derive(clap::ValueEnum, Clone, Copy, Debug)]
pub enum Scale {
    Paper,
    Demo,
}

pub fn bench(cmd: &BenchCommand) -> Result<()> {
    match cmd {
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
            println!(
                "map {}x{} cells, {} classes, {}x{} px images",
                report.map_cells[0],
                report.map_cells[1],
                report.classes,
                report.image_pixels[0],
                report.image_pixels[1]
            );
            println!(
                "| planner | images | replan median [ms] | replan max [ms] | map update median [ms] | map init [ms] | peak RSS [MiB] |"
            );
            println!("|---|---|---|---|---|---|---|");
            for p in &report.planners {
                println!(
                    "| {} | {} | {:.3} | {:.3} | {:.3} | {:.1} | {} |",
                    p.planner.name(),
                    p.images,
                    p.replan_ms_median,
                    p.replan_ms_max,
                    p.map_update_ms_median,
                    p.map_init_ms,
                    p.peak_rss_mib.map_or("n/a".into(), |m| format!("{m:.0}"))
                );
            }
            Ok(())
        }
    }
}
