//! `ipp run` and `ipp compare`.

use crate::{ConfigArg, Overrides, RunnerArgs, finish_config, warn_off_palette};
use anyhow::{Context, Result, bail};
use ipp_al::{FlightSource, LoopConfig};
use ipp_al::{OpenMode, Progress, RunDir, RunState, results_table};
use ipp_al_erfnet::prepare::{Prepared, prepare};
use ipp_al_erfnet::{ErfnetLearner, ExperimentConfig};
use ipp_core::Sensor;
use ipp_sweep::backend::{InProcess, SweepBackend};
use ipp_sweep::compare::{CompareOptions, CostAxis};
use ipp_sweep::{Job, JobStatus, RunJob, Sweep, SweepError, collect};
use ipp_world::{OnlineVehicle, SimulatedCamera};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::AtomicBool;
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
    /// Planner (overrides planner.type): lawnmower, random, image, image-gradient, frontier, fixed-horizon, mcts, global-random, local-random, ssl-frontier; `NAME+representation` or `NAME+uncertainty` also sets planner.objective_fn.
    #[arg(long)]
    planner: Option<String>,
    /// Run seed (overrides `seed`).
    #[arg(long)]
    seed: Option<u64>,
    /// Number of missions (overrides active_learning.num_missions).
    #[arg(long)]
    missions: Option<usize>,
    /// With `annotations.annotator: person`: train on the images a person labelled and
    /// leave the others out (recorded in the journal), instead of refusing a partial set.
    #[arg(long, requires = "resume")]
    partial_labels: bool,
    #[command(flatten)]
    runner: RunnerArgs,
}

/// How a comparison reads its runs (`ipp compare`, `ipp sweep collect`).
#[derive(Debug, Default, clap::Args)]
pub struct Readout {
    /// What labels count: images, or pixels (fair under sparse labels, where a run labels
    /// a few pixels per image); the AUCs, their ranges `--auc-labels` and `--auc-from`,
    /// and labels to reach are read on it.
    #[arg(long, default_value_t = CostAxis::Images, value_parser = parse_axis)]
    axis: CostAxis,
    /// Target mIoU in percent for the "labels to reach" table [default: the lawnmower's final mIoU].
    #[arg(long)]
    target: Option<f64>,
    /// The AUC's range in labelled images (pixels with `--axis pixels`) [default: the
    /// smallest final count of any run]; runs that end before it get no AUC.
    #[arg(long, value_parser = positive_f64)]
    auc_labels: Option<f64>,
    /// Start of the second AUC's range, in labelled images (pixels with `--axis pixels`)
    /// [default: the largest first-mission count of the compared runs, so every run has
    /// measured points there].
    #[arg(long, value_parser = positive_f64)]
    auc_from: Option<f64>,
}

impl Readout {
    pub(crate) fn options(&self, classes: ipp_al::ClassLabels) -> CompareOptions {
        CompareOptions {
            axis: self.axis,
            target: self.target.map(|t| t / 100.0),
            auc_labels: self.auc_labels,
            auc_from: self.auc_from,
            classes,
        }
    }
}

fn positive_f64(text: &str) -> Result<f64, String> {
    match text.parse::<f64>() {
        Ok(v) if v.is_finite() && v > 0.0 => Ok(v),
        Ok(_) => Err("must be a positive number of labelled images (or pixels)".into()),
        Err(e) => Err(e.to_string()),
    }
}

/// `clap` parser for `--axis`, with [`CostAxis::name`]'s names.
fn parse_axis(text: &str) -> Result<CostAxis, String> {
    CostAxis::ALL
        .into_iter()
        .find(|axis| axis.name() == text)
        .ok_or_else(|| {
            let names: Vec<&str> = CostAxis::ALL.iter().map(|a| a.name()).collect();
            format!("expected {}", names.join(" or "))
        })
}

/// The runs of a comparison or a sweep: every planner with every seed.
#[derive(Debug, clap::Args)]
pub struct RunGrid {
    /// Planners of the runs; `NAME+representation` / `NAME+uncertainty` also sets the
    /// objective (planner.objective_fn), so objectives compare like planners.
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "lawnmower,image,frontier,fixed-horizon"
    )]
    pub planners: Vec<String>,
    /// Seeds of the runs.
    #[arg(long, value_delimiter = ',', default_value = "0,1,2")]
    pub seeds: Vec<u64>,
    /// Missions per run (overrides active_learning.num_missions).
    #[arg(long)]
    pub missions: Option<usize>,
}

impl RunGrid {
    /// The job list of these runs with `cfg`'s missions per run.
    pub fn sweep(&self, cfg: &ExperimentConfig) -> Result<Sweep> {
        Ok(Sweep::new(
            &self.planners,
            &self.seeds,
            cfg.active_learning.num_missions,
        )?)
    }
}

#[derive(clap::Args, Debug)]
pub struct CompareArgs {
    #[command(flatten)]
    config: ConfigArg,
    /// Comparison folder; each run goes to <out>/<planner>/seed_<seed>.
    #[arg(long, short, default_value = "runs/compare")]
    out: PathBuf,
    #[command(flatten)]
    grid: RunGrid,
    #[command(flatten)]
    readout: Readout,
    /// Delete earlier runs instead of continuing them (only folders this tool created).
    #[arg(long)]
    force: bool,
    #[command(flatten)]
    runner: RunnerArgs,
}

/// A flag that SIGTERM sets: the run stops after its next journaled step (see
/// [`ipp_al::experiment::run`]), so a cluster's warning before a kill loses nothing.
/// A second SIGTERM ends the process at once (the journal is safe at any moment).
/// Installed once the data is prepared: until then SIGTERM ends the process as usual.
pub(crate) fn stop_on_sigterm() -> Result<Arc<AtomicBool>> {
    use signal_hook::consts::SIGTERM;
    let stop = Arc::new(AtomicBool::new(false));
    // Handlers run in the order registered: the shutdown sees the flag of the first signal.
    signal_hook::flag::register_conditional_shutdown(SIGTERM, 128 + SIGTERM, Arc::clone(&stop))
        .and_then(|_| signal_hook::flag::register(SIGTERM, Arc::clone(&stop)))
        .context("cannot install the SIGTERM handler")?;
    Ok(stop)
}

/// Makes the cache folder absolute, so a resumed run finds it from any directory.
pub(crate) fn absolute_cache(cfg: &mut ExperimentConfig) -> Result<()> {
    if cfg.cache_dir.is_relative() {
        cfg.cache_dir = std::env::current_dir()?.join(&cfg.cache_dir);
    }
    Ok(())
}

/// Flies the experiment of `cfg` in `dir` with already prepared data, until done
/// or until `stop` is set; `partial_labels` lets a person's partial labelling of a
/// mission be trained on (`ipp run --resume DIR --partial-labels`).
pub(crate) fn run_one(
    cfg: &ExperimentConfig,
    dir: &RunDir,
    mode: OpenMode,
    prepared: &Prepared,
    progress: &Progress,
    stop: &AtomicBool,
    partial_labels: bool,
) -> Result<RunState> {
    // A vehicle in the loop talks on standard input and output (see ipp_world's
    // OnlineVehicle); every other source starts from the simulated camera.
    let mut simulated;
    let mut online;
    let sensor: &mut dyn Sensor = if cfg.flights.source == FlightSource::Online {
        let camera = ipp_core::Camera::new(&cfg.simulator.sensor)?;
        let stdin = std::io::stdin().lock();
        online = OnlineVehicle::new(stdin, std::io::stdout(), camera, cfg.geo);
        &mut online
    } else {
        simulated = SimulatedCamera::new(prepared.world.clone(), &cfg.simulator.sensor)?;
        &mut simulated
    };
    // The journaled configuration keeps `training.progress`: a resume with or without
    // `--quiet` is the same run.
    let mut learner = ErfnetLearner::new(
        &cfg.network,
        &cfg.training.with_progress(!progress.is_quiet()),
        &prepared.pretrained,
        prepared.validation.clone(),
        prepared.test.clone(),
    )?;
    let yaml = cfg.to_yaml()?;
    if mode == OpenMode::Resume {
        adopt_journaled_config(dir, &yaml)?;
    }
    Ok(ipp_al::experiment::run(
        &LoopConfig {
            partial_labels,
            ..cfg.loop_config(&yaml, prepared.world.palette())
        },
        dir,
        mode,
        sensor,
        &mut learner,
        progress,
        stop,
    )?)
}

/// A journal that an earlier version wrote holds the configuration as that version
/// wrote it. When it is the same configuration in this version's words (keys added
/// since, at their defaults), the journal and `config.yaml` take the current text, so
/// the loop's exact check accepts the resume; any other difference is left for the
/// loop to refuse.
fn adopt_journaled_config(dir: &RunDir, yaml: &str) -> Result<()> {
    let path = dir.state();
    // The loop checks the journal in full; only a journal about to be re-sealed here
    // is checked first.
    let mut state = RunState::load_unsealed(&path)?;
    if state.config_yaml != yaml
        && ExperimentConfig::canonical_yaml(&state.config_yaml, &dir.config())
            .is_ok_and(|journaled| journaled == yaml)
    {
        state.check_seal(&path)?;
        ipp_core::fsutil::write_atomic_bytes(&dir.config(), yaml.as_bytes())
            .with_context(|| format!("writing {}", dir.config().display()))?;
        state.config_yaml = yaml.to_owned();
        state.commit(&path)?;
    }
    Ok(())
}

/// Warns about label pixels the mission world's loader mapped to ignore.
pub(crate) fn warn_prepared(prepared: &Prepared) {
    warn_off_palette("mission world", prepared.world.off_palette_pixels());
}

pub fn run(args: &RunArgs) -> Result<()> {
    let started = Instant::now();
    let (cfg, root, mode) = match &args.resume {
        Some(dir) => {
            let path = dir.join("config.yaml");
            let overrides = Overrides {
                threads: args.runner.threads,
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
                ..args.runner.overrides()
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
    let progress = Progress::new(args.runner.quiet);
    let prepared = prepare(&cfg, &progress)?;
    warn_prepared(&prepared);
    let stop = stop_on_sigterm()?;
    let state = run_one(
        &cfg,
        &dir,
        mode,
        &prepared,
        &progress,
        &stop,
        args.partial_labels,
    )?;
    // Online, standard output carries the protocol only.
    if !args.runner.quiet && cfg.flights.source != FlightSource::Online {
        println!("\n{}", results_table(&state));
        println!(
            "run folder: {} (summary.md, learning_curve.png, metrics.csv); {:.0} s",
            dir.root().display(),
            started.elapsed().as_secs_f64()
        );
    }
    Ok(())
}

/// The configuration of `job`: the sweep's `base` (read from `origin`) with the
/// job's planner and seed, validated. A person cannot label the runs of a comparison
/// between their missions, so only the oracle annotates them.
pub(crate) fn job_config(
    base: &ExperimentConfig,
    origin: &Path,
    job: &RunJob,
) -> Result<ExperimentConfig> {
    base.require_test_set("a comparison")
        .map_err(|e| anyhow::anyhow!("{}: {e}", origin.display()))?;
    if base.annotations.annotator == ipp_al::Annotator::Person {
        bail!(
            "{}: annotations.annotator = person: a comparison or sweep runs its missions unattended; label by hand in `ipp run`",
            origin.display()
        );
    }
    let overrides = Overrides {
        planner: Some(&job.planner),
        seed: Some(job.seed),
        ..Overrides::default()
    };
    finish_config(base.clone(), origin, &overrides)
}

/// How a job opens its run folder: over an earlier run with `force`, else a
/// journaled run resumes and anything else starts.
fn job_mode(folder: &Path, force: bool) -> OpenMode {
    if force {
        OpenMode::Force
    } else if folder.join("state.json").is_file() {
        OpenMode::Resume
    } else {
        OpenMode::New
    }
}

/// Writes the comparison of the finished runs in `root` and prints it; an
/// unfinished run is named (and listed in `missing.txt`) instead of compared.
pub(crate) fn collect_and_print(
    root: &Path,
    sweep: &Sweep,
    options: &CompareOptions,
    status: impl Fn(&Job) -> Result<JobStatus, SweepError>,
) -> Result<usize> {
    let collected = collect(root, sweep, options, status)?;
    if let Some(md) = &collected.markdown {
        println!("\n{md}");
        println!(
            "comparison: {} (compare.png, compare.md, compare.json, compare.csv)",
            root.display()
        );
    }
    for (job, status) in &collected.missing {
        eprintln!("not finished: {} ({status})", job.id());
    }
    Ok(collected.missing.len())
}

pub fn compare(args: &CompareArgs) -> Result<()> {
    let started = Instant::now();
    let mut cfg = args.config.load(&Overrides {
        missions: args.grid.missions,
        ..args.runner.overrides()
    })?;
    absolute_cache(&mut cfg)?;
    let sweep = args.grid.sweep(&cfg)?;
    // Every run's configuration is checked before the first one starts.
    let plan = sweep
        .runs()
        .into_iter()
        .map(|job| Ok((job_config(&cfg, args.config.origin(), &job)?, job)))
        .collect::<Result<Vec<_>>>()?;
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    sweep.replace(&args.out)?;
    let progress = Progress::new(args.runner.quiet);
    let prepared = prepare(&cfg, &progress)?;
    warn_prepared(&prepared);
    let stop = stop_on_sigterm()?;
    let mut in_process = InProcess::new(|job: &Job| -> Result<()> {
        let planned = match job {
            Job::Run(run) => plan.iter().find(|(_, planned)| planned == run),
            Job::Ablation { .. } | Job::McSamples { .. } => None,
        };
        let (run_cfg, job) =
            planned.with_context(|| format!("{} is not a run of this comparison", job.id()))?;
        let root = job.folder(&args.out);
        let mode = job_mode(&root, args.force);
        if !args.runner.quiet {
            eprintln!(
                "== {}, seed {} -> {}",
                job.planner,
                job.seed,
                root.display()
            );
        }
        let dir = RunDir::open(&root, mode)?;
        run_one(run_cfg, &dir, mode, &prepared, &progress, &stop, false)?;
        Ok(())
    });
    in_process.run(&args.out, &sweep)?;
    let options = args.readout.options(cfg.class_labels()?);
    // Every run has just finished: nothing is missing.
    collect_and_print(&args.out, &sweep, &options, |j| sweep.status(&args.out, j))?;
    println!("{:.0} s", started.elapsed().as_secs_f64());
    Ok(())
}
