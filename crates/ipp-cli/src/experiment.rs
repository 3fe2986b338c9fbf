//! `ipp run` and `ipp compare`.

use crate::ConfigArg;
use anyhow::{Context, Result, bail};
use ipp_al::compare::{CompareOptions, PlannerRuns, SeedCurve, write_comparison};
use ipp_al::prepare::{Prepared, prepare};
use ipp_al::{
    ClassLabels, ErfnetLearner, ExperimentConfig, OpenMode, Progress, RunDir, RunState,
    learning_curve, results_table,
};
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
    /// Delete an existing run folder and start over.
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
    /// Delete existing runs instead of continuing them.
    #[arg(long)]
    force: bool,
    /// CPU threads for the network.
    #[arg(long)]
    threads: Option<usize>,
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

fn set_threads(cfg: &mut ExperimentConfig, threads: Option<usize>) {
    if threads.is_some() {
        cfg.network.num_threads = threads;
    }
    cfg.network.apply_num_threads();
}

fn set_planner(cfg: &mut ExperimentConfig, name: &str) -> Result<()> {
    cfg.planner.kind = PlannerKind::parse(name)?;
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
    Ok(ipp_al::experiment::run(
        cfg,
        dir,
        mode,
        &mut sensor,
        prepared.world.palette(),
        &mut learner,
        progress,
    )?)
}

pub fn run(args: &RunArgs) -> Result<()> {
    let started = Instant::now();
    let (mut cfg, root, mode) = match &args.resume {
        Some(dir) => {
            let cfg = ExperimentConfig::from_file(&dir.join("config.yaml"))
                .with_context(|| format!("resuming {}", dir.display()))?;
            (cfg, dir.clone(), OpenMode::Resume)
        }
        None => {
            let mut cfg = args.config.load()?;
            if let Some(p) = &args.planner {
                set_planner(&mut cfg, p)?;
            }
            if let Some(s) = args.seed {
                cfg.seed = s;
            }
            if let Some(m) = args.missions {
                cfg.planner.num_missions = m;
            }
            cfg.validate().map_err(anyhow::Error::msg)?;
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
    set_threads(&mut cfg, args.threads);
    let dir = RunDir::open(&root, mode)?;
    let progress = Progress::new(args.quiet);
    let prepared = prepare(&cfg, &progress)?;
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
    let mut cfg = args.config.load()?;
    if let Some(m) = args.missions {
        cfg.planner.num_missions = m;
    }
    for p in &args.planners {
        PlannerKind::parse(p)?;
    }
    absolute_cache(&mut cfg)?;
    set_threads(&mut cfg, args.threads);
    let progress = Progress::new(args.quiet);
    let prepared = prepare(&cfg, &progress)?;
    let mut runs = Vec::new();
    for planner in &args.planners {
        let mut curves = Vec::new();
        for &seed in &args.seeds {
            let mut run_cfg = cfg.clone();
            set_planner(&mut run_cfg, planner)?;
            run_cfg.seed = seed;
            let root = run_folder(&args.out, run_cfg.planner.kind.name(), seed);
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
            planner: PlannerKind::parse(planner)?.name().to_owned(),
            runs: curves,
        });
    }
    let options = CompareOptions {
        target: args.target.map(|t| t / 100.0),
        classes: ClassLabels::of(&cfg)?,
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
