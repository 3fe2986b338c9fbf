//! `ipp run` and `ipp compare`.

use crate::{ConfigArg, Overrides, PrecisionArg, finish_config, warn_off_palette};
use anyhow::{Context, Result, bail};
use ipp_al::compare::{CompareOptions, PlannerRuns, SeedCurve, write_comparison};
use ipp_al::{OpenMode, Progress, RunDir, RunState, learning_curve, results_table};
use ipp_al_erfnet::prepare::{Prepared, prepare};
use ipp_al_erfnet::{ErfnetLearner, ExperimentConfig};
use ipp_plan::PlannerKind;
use ipp_world::SimulatedCamera;
use std::path::{Path, PathBuf};
use std::time::Instant;

#[derive(clap::Args, Debug)]
pub struct RunArgs {
    #[command(flatten)]
    config: ConfigArg,
    /// Run folder [default: runs/<planner>-seed<seed>].
    #[arg(long, short)]
    out: Option<PathBuf>,
    /// Continue the interrupted run in this folder (with the config stored there).
    #[arg(long, value_name = "DIR", conflicts_with_all = ["config", "out", "force", "planner", "seed", "missions"])]
    resume: Option<PathBuf>,
    /// Delete an earlier run in the run folder and start over (only a folder this
    /// tool created: one holding its `.ipp-output` marker).
    #[arg(long)]
    force: bool,
    /// Planner (overrides planner.type): lawnmower, random, image, image-gradient, frontier, fixed-horizon, mcts.
    #[arg(long)]
    planner: Option<String>,
    /// Run seed (overrides `seed`).
    #[arg(long)]
    seed: Option<u64>,
    /// Number of missions (overrides planner.num_missions).
    #[arg(long)]
    missions: Option<usize>,
    /// CPU threads for the network (overrides network.num_threads).
    #[arg(long)]
    threads: Option<usize>,
    #[command(flatten)]
    precision: PrecisionArg,
    /// No progress output.
    #[arg(long, short)]
    quiet: bool,
}

#[derive(clap::Args, Debug)]
pub struct CompareArgs {
    #[command(flatten)]
    config: ConfigArg,
    /// Comparison folder; each run goes to <out>/<planner>/seed_<seed>.
    #[arg(long, short, default_value = "runs/compare")]
    out: PathBuf,
    /// Planners to compare.
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "lawnmower,image,frontier,fixed-horizon"
    )]
    planners: Vec<String>,
    /// Run seeds.
    #[arg(long, value_delimiter = ',', default_value = "0,1,2")]
    seeds: Vec<u64>,
    /// Missions per run (overrides planner.num_missions).
    #[arg(long)]
    missions: Option<usize>,
    /// Target mIoU in percent for the "labels to reach" table [default: the lawnmower's final mIoU].
    #[arg(long)]
    target: Option<f64>,
    /// Delete earlier runs instead of continuing them (only folders this tool created).
    #[arg(long)]
    force: bool,
    /// CPU threads for the network.
    #[arg(long)]
    threads: Option<usize>,
    #[command(flatten)]
    precision: PrecisionArg,
    #[arg(long, short)]
    quiet: bool,
}

/// Makes the cache folder absolute, so a resumed run finds it from any directory.
fn absolute_cache(cfg: &mut ExperimentConfig) -> Result<()> {
    if cfg.cache_dir.is_relative() {
        cfg.cache_dir = std::env::current_dir()?.join(&cfg.cache_dir);
    }
    Ok(())
}

/// Flies the experiment of `cfg` in `dir` with already prepared data.
fn run_one(
    cfg: &ExperimentConfig,
    dir: &RunDir,
    mode: OpenMode,
    prepared: &Prepared,
    progress: &Progress,
) -> Result<RunState> {
    let mut sensor = SimulatedCamera::new(prepared.world.clone(), &cfg.simulator.sensor)?;
    let mut learner = ErfnetLearner::new(
        &cfg.network,
        &cfg.training,
        &prepared.pretrained,
        prepared.validation.clone(),
        prepared.test.clone(),
    )?;
    let yaml = cfg.to_yaml()?;
    Ok(ipp_al::experiment::run(
        &cfg.loop_config(&yaml),
        dir,
        mode,
        &mut sensor,
        prepared.world.palette(),
        &mut learner,
        progress,
    )?)
}

/// Warns about label pixels the mission world's loader mapped to ignore.
fn warn_prepared(prepared: &Prepared) {
    warn_off_palette("mission world", prepared.world.off_palette_pixels());
}

pub fn run(args: &RunArgs) -> Result<()> {
    let started = Instant::now();
    let (cfg, root, mode) = match &args.resume {
        Some(dir) => {
            let path = dir.join("config.yaml");
            let overrides = Overrides {
                threads: args.threads,
                ..Overrides::default()
            };
            let cfg = ExperimentConfig::read_file(&path)
                .map_err(anyhow::Error::from)
                .and_then(|cfg| finish_config(cfg, &path, &overrides))
                .with_context(|| format!("resuming {}", dir.display()))?;
            (cfg, dir.clone(), OpenMode::Resume)
        }
        None => {
            let mut cfg = args.config.load(&Overrides {
                planner: args.planner.as_deref(),
                seed: args.seed,
                missions: args.missions,
                threads: args.threads,
                samples: None,
                precision: args.precision.precision,
            })?;
            absolute_cache(&mut cfg)?;
            let root = args.out.clone().unwrap_or_else(|| {
                PathBuf::from("runs").join(format!("{}-seed{}", cfg.planner.kind.name(), cfg.seed))
            });
            let mode = if args.force {
                OpenMode::Force
            } else {
                OpenMode::New
            };
            (cfg, root, mode)
        }
    };
    let dir = RunDir::open(&root, mode)?;
    let progress = Progress::new(args.quiet);
    let prepared = prepare(&cfg, &progress)?;
    warn_prepared(&prepared);
    let state = run_one(&cfg, &dir, mode, &prepared, &progress)?;
    if !args.quiet {
        println!("\n{}", results_table(&state));
        println!(
            "run folder: {} (summary.md, learning_curve.png, metrics.csv); {:.0} s",
            dir.root().display(),
            started.elapsed().as_secs_f64()
        );
    }
    Ok(())
}

pub fn compare(args: &CompareArgs) -> Result<()> {
    if args.planners.is_empty() || args.seeds.is_empty() {
        bail!("--planners and --seeds must each name at least one value");
    }
    let started = Instant::now();
    let mut cfg = args.config.load(&Overrides {
        missions: args.missions,
        threads: args.threads,
        precision: args.precision.precision,
        ..Overrides::default()
    })?;
    absolute_cache(&mut cfg)?;
    // Every run's configuration is checked before the first one starts.
    let mut plan = Vec::new();
    for planner in &args.planners {
        let mut configs = Vec::new();
        for &seed in &args.seeds {
            let overrides = Overrides {
                planner: Some(planner),
                seed: Some(seed),
                ..Overrides::default()
            };
            configs.push(finish_config(
                cfg.clone(),
                args.config.origin(),
                &overrides,
            )?);
        }
        plan.push((PlannerKind::parse(planner)?, configs));
    }
    let progress = Progress::new(args.quiet);
    let prepared = prepare(&cfg, &progress)?;
    warn_prepared(&prepared);
    let mut runs = Vec::new();
    for (kind, configs) in plan {
        let mut curves = Vec::new();
        for run_cfg in configs {
            let (planner, seed) = (kind.name(), run_cfg.seed);
            let root = run_folder(&args.out, planner, seed);
            let mode = if args.force {
                OpenMode::Force
            } else if root.join("state.json").is_file() {
                OpenMode::Resume
            } else {
                OpenMode::New
            };
            if !args.quiet {
                eprintln!("== {planner}, seed {seed} -> {}", root.display());
            }
            let dir = RunDir::open(&root, mode)?;
            let state = run_one(&run_cfg, &dir, mode, &prepared, &progress)?;
            curves.push(SeedCurve {
                seed,
                curve: learning_curve(&state),
            });
        }
        runs.push(PlannerRuns {
            planner: kind.name().to_owned(),
            runs: curves,
        });
    }
    let options = CompareOptions {
        target: args.target.map(|t| t / 100.0),
        classes: cfg.class_labels()?,
    };
    let md = write_comparison(&args.out, &runs, &options)?;
    println!("\n{md}");
    println!(
        "comparison: {} (compare.png, compare.md, compare.json, compare.csv); {:.0} s",
        args.out.display(),
        started.elapsed().as_secs_f64()
    );
    Ok(())
}

fn run_folder(out: &Path, planner: &str, seed: u64) -> PathBuf {
    out.join(planner).join(format!("seed_{seed}"))
}
