//! `ipp sweep`: the runs of `ipp compare` and the cells of the network studies as
//! independent jobs in one sweep folder (see [`ipp_sweep`]), run by separate local
//! processes or by Slurm ([`ipp_sweep::backend`]). Here the arguments become a backend
//! and its command lines, and the jobs themselves run, with the network.

use crate::experiment::{
    Readout, RunGrid, absolute_cache, collect_and_print, job_config, run_one, stop_on_sigterm,
    warn_prepared,
};
use crate::{ConfigArg, Overrides, RunnerArgs, finish_config, positive};
use anyhow::{Context, Result, bail};
use clap::Subcommand;
use ipp_al::experiment::EXIT_STOPPED;
use ipp_al::{AlError, OpenMode, Progress, RunDir};
use ipp_al_erfnet::ExperimentConfig;
use ipp_al_erfnet::prepare::prepare;
use ipp_al_erfnet::studies::{
    StudyData, ablation, ablation_cell, ablation_cell_kept, mc_samples, mc_samples_seed,
    mc_samples_seed_kept, study_data, write_ablation, write_mc_samples,
};
use ipp_seg::{DeviceChoice, DropoutVariant};
use ipp_sweep::backend::slurm::{SlurmOptions, requests_gpu};
use ipp_sweep::backend::{CommandLine, Dispatch, LocalProcesses, Slurm, SweepBackend};
use ipp_sweep::{Job, JobStatus, StudyCells, Sweep, SweepError};
use ipp_world::SplitCounts;
use std::collections::BTreeMap;
use std::ffi::OsStr;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

#[derive(Subcommand, Debug)]
pub enum SweepCommand {
    /// Write the sweep folder (job list, configuration) and run its jobs: here, N at a
    /// time, or as Slurm jobs (preparation, a job array of the jobs, collect).
    Run(Box<SweepRunArgs>),
    /// The preparation job: build the shared cache (worlds, datasets, pretrained network).
    Prepare {
        dir: PathBuf,
        #[arg(long, short)]
        quiet: bool,
    },
    /// One job: its id (run/<planner>/seed_<seed>, ablation/<variant>/p_<p>,
    /// mc-samples/seed_<seed>) or index (the array task id). Resumes a journaled run;
    /// a finished job exits at once.
    Job {
        dir: PathBuf,
        job: String,
        #[arg(long, short)]
        quiet: bool,
    },
    /// Compare the finished runs (compare.png/.md/.json/.csv), write the tables of the
    /// studies whose cells are all done; list the unfinished jobs in missing.txt.
    Collect {
        dir: PathBuf,
        #[command(flatten)]
        readout: Readout,
    },
    /// Each job's state: pending, started, done or failed, with Slurm's where it was submitted.
    Status { dir: PathBuf },
}

#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum Backend {
    /// Separate `ipp sweep job` processes on this machine.
    Local,
    /// sbatch scripts in <out>/slurm/, submitted as a dependency chain.
    Slurm,
}

#[derive(clap::Args, Debug)]
pub struct SweepRunArgs {
    #[command(flatten)]
    config: ConfigArg,
    /// Sweep folder; each run goes to <out>/<planner>/seed_<seed>.
    #[arg(long, short)]
    out: PathBuf,
    #[command(flatten)]
    grid: RunGrid,
    #[command(flatten)]
    runner: RunnerArgs,
    #[arg(long, value_enum, default_value_t = Backend::Local)]
    backend: Backend,
    /// Local backend: jobs run at once.
    #[arg(long, default_value_t = 1, value_parser = positive)]
    jobs: usize,
    #[command(flatten)]
    studies: StudyArgs,
    #[command(flatten)]
    slurm: SlurmArgs,
}

/// The network studies a sweep runs as jobs, one per trained network (the options
/// of `ipp experiment ablation` and `mc-samples`).
#[derive(clap::Args, Debug)]
struct StudyArgs {
    /// Studies whose cells are jobs too: ablation, mc-samples [default: none].
    #[arg(long, value_delimiter = ',', value_parser = ["ablation", "mc-samples"])]
    studies: Vec<String>,
    /// Training / validation / test images of the studies' dataset.
    #[arg(long, value_delimiter = ',', default_value = "400,60,150")]
    images: Vec<usize>,
    /// Ablation: dropout placements.
    #[arg(long, value_delimiter = ',', default_value = "standard,center,classifier,all", value_parser = crate::studies::parse_variant)]
    variants: Vec<DropoutVariant>,
    /// Ablation: dropout probabilities.
    #[arg(long, value_delimiter = ',', default_value = "0.1,0.3,0.5")]
    probs: Vec<f64>,
    /// Ablation: MC samples at evaluation.
    #[arg(long, default_value_t = 50)]
    ablation_samples: usize,
    /// MC-samples study: training seeds.
    #[arg(long, value_delimiter = ',', default_value = "0,1,2")]
    mc_seeds: Vec<u64>,
    /// MC-samples study: the sample counts T.
    #[arg(long, value_delimiter = ',', default_value = "2,5,10,15,20,30,50")]
    mc_samples: Vec<usize>,
}

impl StudyArgs {
    /// The cells asked for; `None` without `--studies`.
    fn cells(&self) -> Result<Option<StudyCells>> {
        if self.studies.is_empty() {
            return Ok(None);
        }
        let Ok(images) = <[usize; 3]>::try_from(self.images.as_slice()) else {
            bail!(
                "--images takes three counts: training,validation,test (got {:?})",
                self.images
            );
        };
        let with = |study: &str| self.studies.iter().any(|s| s == study);
        let (ablation, mc) = (with("ablation"), with("mc-samples"));
        Ok(Some(StudyCells {
            images,
            ablation_variants: if ablation {
                self.variants.iter().map(|v| v.name().to_owned()).collect()
            } else {
                Vec::new()
            },
            ablation_probs: self.probs.clone(),
            ablation_samples: self.ablation_samples,
            mc_seeds: if mc {
                self.mc_seeds.clone()
            } else {
                Vec::new()
            },
            mc_samples: self.mc_samples.clone(),
        }))
    }
}

/// Options of the Slurm backend (sbatch's names).
#[derive(clap::Args, Debug)]
struct SlurmArgs {
    /// Partition(s), comma-separated [default: the cluster's].
    #[arg(long)]
    partition: Option<String>,
    /// Time limit of each job (Slurm's formats: MM, HH:MM:SS, D-HH:MM, ...).
    #[arg(long, default_value = "1-00:00:00")]
    time: String,
    /// CPUs of each preparation and run job (also their network threads, unless --threads).
    #[arg(long, default_value_t = 1)]
    cpus_per_task: usize,
    /// Memory per job, e.g. 16G.
    #[arg(long)]
    mem: Option<String>,
    /// Generic resources of the preparation and run jobs, e.g. gpu:1.
    #[arg(long)]
    gres: Option<String>,
    /// Account the jobs are charged to.
    #[arg(long)]
    account: Option<String>,
    /// Seconds before the time limit at which a run is asked to stop and requeued.
    #[arg(long, default_value_t = 300)]
    signal_before: u64,
    /// A further sbatch option for every job, e.g. --sbatch-option=--qos=long (repeatable).
    #[arg(long = "sbatch-option", allow_hyphen_values = true)]
    extra: Vec<String>,
    /// Print the scripts and the sbatch commands; write and submit nothing.
    #[arg(long)]
    dry_run: bool,
}

impl SlurmArgs {
    fn options(&self) -> SlurmOptions {
        SlurmOptions {
            partition: self.partition.clone(),
            time: self.time.clone(),
            cpus_per_task: self.cpus_per_task,
            mem: self.mem.clone(),
            gres: self.gres.clone(),
            account: self.account.clone(),
            signal_before: self.signal_before,
            extra: self.extra.clone(),
        }
    }
}

/// The base configuration every job of a sweep starts from.
const SWEEP_CONFIG: &str = "config.yaml";

pub fn sweep(cmd: &SweepCommand) -> Result<()> {
    match cmd {
        SweepCommand::Run(args) => run(args),
        SweepCommand::Prepare { dir, quiet } => {
            let cfg = sweep_config(dir)?;
            prepare_all(&cfg, &Sweep::load(dir)?, &Progress::new(*quiet))
        }
        SweepCommand::Job { dir, job, quiet } => run_job(dir, job, *quiet),
        SweepCommand::Collect { dir, readout } => {
            let sweep = Sweep::load_or_discover(dir)?;
            collect_sweep(dir, &sweep, readout).map(|_| ())
        }
        SweepCommand::Status { dir } => status(dir),
    }
}

/// The sweep's base configuration, as `ipp sweep run` wrote it.
fn sweep_config(dir: &Path) -> Result<ExperimentConfig> {
    let path = dir.join(SWEEP_CONFIG);
    let cfg = ExperimentConfig::read_file(&path)?;
    finish_config(cfg, &path, &Overrides::default())
}

/// The cache of the runs and, with studies, the studies' dataset.
fn prepare_all(cfg: &ExperimentConfig, sweep: &Sweep, progress: &Progress) -> Result<()> {
    let prepared = prepare(cfg, progress)?;
    warn_prepared(&prepared);
    if let Some(cells) = &sweep.studies {
        study_dataset(cfg, cells)?;
    }
    Ok(())
}

/// The studies' dataset (rendered once, cached).
fn study_dataset(cfg: &ExperimentConfig, cells: &StudyCells) -> Result<StudyData> {
    Ok(study_data(cfg, study_counts(cells))?)
}

fn study_counts(cells: &StudyCells) -> SplitCounts {
    let [training_set, validation_set, test_set] = cells.images;
    SplitCounts {
        training_set,
        validation_set,
        test_set,
    }
}

/// `job`'s status, where a study cell is done only while its rows for `cfg` are kept:
/// a cell finished by a version that kept other rows is pending again (its exit file
/// alone would call it done).
fn job_status(
    dir: &Path,
    sweep: &Sweep,
    cfg: &ExperimentConfig,
    job: &Job,
) -> Result<JobStatus, SweepError> {
    let status = sweep.status(dir, job)?;
    let Some(cells) = sweep.studies.as_ref().filter(|_| status == JobStatus::Done) else {
        return Ok(status);
    };
    let counts = study_counts(cells);
    let kept = match job {
        Job::Run(_) => true,
        Job::Ablation { variant, p, case } => ablation_cell_kept(
            cfg,
            &counts,
            crate::studies::parse_variant(variant).map_err(SweepError::Invalid)?,
            *p,
            *case,
            cells.ablation_samples,
            &dir.join("ablation"),
        )?,
        Job::McSamples { seed } => mc_samples_seed_kept(
            cfg,
            &counts,
            *seed,
            &cells.mc_samples,
            &dir.join("mc-samples"),
        )?,
    };
    Ok(if kept { status } else { JobStatus::Pending })
}

fn parse_variants(names: &[String]) -> Result<Vec<DropoutVariant>> {
    names
        .iter()
        .map(|n| crate::studies::parse_variant(n).map_err(anyhow::Error::msg))
        .collect()
}

/// The runs' comparison, and the tables of every study whose cells are all done
/// (their kept rows: nothing is trained); returns the number of unfinished jobs.
fn collect_sweep(dir: &Path, sweep: &Sweep, readout: &Readout) -> Result<usize> {
    let cfg = if dir.join(SWEEP_CONFIG).is_file() {
        sweep_config(dir)?
    } else {
        // A comparison folder of `ipp compare` has no base configuration: its runs'
        // tell the classes.
        let path = sweep
            .runs()
            .iter()
            .map(|run| run.folder(dir).join("config.yaml"))
            .find(|path| path.is_file())
            .with_context(|| {
                format!(
                    "{} holds no {SWEEP_CONFIG}, nor does any run in it",
                    dir.display()
                )
            })?;
        let cfg = ExperimentConfig::read_file(&path)?;
        finish_config(cfg, &path, &Overrides::default())?
    };
    let options = readout.options(cfg.class_labels()?);
    let missing = collect_and_print(dir, sweep, &options, |j| job_status(dir, sweep, &cfg, j))?;
    let Some(cells) = &sweep.studies else {
        return Ok(missing);
    };
    let done = |study: fn(&Job) -> bool| -> Result<bool> {
        let jobs: Vec<Job> = sweep.jobs().into_iter().filter(study).collect();
        Ok(!jobs.is_empty()
            && jobs
                .iter()
                .map(|j| job_status(dir, sweep, &cfg, j))
                .collect::<Result<Vec<_>, _>>()?
                .iter()
                .all(|s| *s == JobStatus::Done))
    };
    let quiet = Progress::new(true);
    if done(|j| matches!(j, Job::Ablation { .. }))? {
        let data = study_dataset(&cfg, cells)?;
        let out = dir.join("ablation");
        let variants = parse_variants(&cells.ablation_variants)?;
        let rows = ablation(
            &cfg,
            &data,
            &variants,
            &cells.ablation_probs,
            cells.ablation_samples,
            &out,
            &quiet,
        )?;
        println!("\n{}", write_ablation(&out, &rows)?);
    }
    if done(|j| matches!(j, Job::McSamples { .. }))? {
        let data = study_dataset(&cfg, cells)?;
        let out = dir.join("mc-samples");
        let rows = mc_samples(
            &cfg,
            &data,
            &cells.mc_seeds,
            &cells.mc_samples,
            &out,
            &quiet,
        )?;
        println!("\n{}", write_mc_samples(&out, &rows)?);
    }
    Ok(missing)
}

fn run(args: &SweepRunArgs) -> Result<()> {
    if args.backend == Backend::Local && args.slurm.dry_run {
        bail!("--dry-run prints the Slurm scripts: it needs --backend slurm");
    }
    let slurm = args.slurm.options();
    let threads = args.runner.threads.unwrap_or(match args.backend {
        Backend::Local => {
            let cpus = std::thread::available_parallelism().map_or(1, usize::from);
            (cpus / args.jobs).max(1)
        }
        Backend::Slurm => slurm.cpus_per_task,
    });
    let mut cfg = args.config.load(&Overrides {
        missions: args.grid.missions,
        threads: Some(threads),
        ..args.runner.overrides()
    })?;
    absolute_cache(&mut cfg)?;
    let mut sweep = args.grid.sweep(&cfg)?;
    if let Some(cells) = args.studies.cells()? {
        sweep = sweep.with_studies(cells)?;
    }
    // Every job's configuration is checked before anything is written.
    for job in sweep.runs() {
        job_config(&cfg, args.config.origin(), &job)?;
    }
    if args.backend == Backend::Slurm {
        slurm.validate()?;
        check_device(&cfg, &slurm)?;
    }
    let yaml = cfg.to_yaml()?;
    let out = absolute(&args.out)?;
    if args.backend == Backend::Slurm && args.slurm.dry_run {
        print!("{}", slurm_backend(&out, slurm)?.dry_run(&sweep, &out)?);
        return Ok(());
    }
    write_sweep(&out, &sweep, &yaml)?;
    let dispatch = match args.backend {
        Backend::Local => run_local(&out, &sweep, &cfg, args.jobs, args.runner.quiet)?,
        Backend::Slurm => slurm_backend(&out, slurm)?.run(&out, &sweep)?,
    };
    match dispatch {
        Dispatch::Submitted { summary } => {
            println!(
                "submitted: {summary}; `ipp sweep status {}` follows them",
                out.display()
            );
            Ok(())
        }
        Dispatch::Ran { stopped, .. } => collect_ran(&out, &sweep, stopped),
    }
}

fn absolute(path: &Path) -> Result<PathBuf> {
    Ok(if path.is_absolute() {
        path.to_path_buf()
    } else {
        std::env::current_dir()?.join(path)
    })
}

/// A GPU asked of Slurm must be one the network uses, and a network that must
/// run on CUDA needs one asked for.
fn check_device(cfg: &ExperimentConfig, slurm: &SlurmOptions) -> Result<()> {
    let gpu = slurm.gres.as_deref().is_some_and(requests_gpu);
    match cfg.network.device {
        DeviceChoice::Cpu if gpu => bail!(
            "--gres {} asks for a GPU, but network.device is cpu: set network.device to cuda or auto, or drop --gres",
            slurm.gres.as_deref().unwrap_or_default()
        ),
        DeviceChoice::Cuda if !gpu => bail!(
            "network.device is cuda, but no GPU is requested: add --gres gpu:1 (or set network.device to auto or cpu)"
        ),
        _ => Ok(()),
    }
}

/// Writes `sweep.json` and the base `config.yaml`; a folder holding another
/// sweep or configuration is refused. A configuration an earlier version wrote
/// counts as the same when it reads as `yaml` with this version's defaults (see
/// [`ExperimentConfig::canonical_yaml`]), and takes the current text.
fn write_sweep(out: &Path, sweep: &Sweep, yaml: &str) -> Result<()> {
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let path = out.join(SWEEP_CONFIG);
    let write = match std::fs::read_to_string(&path) {
        Ok(existing) if existing == yaml => false,
        Ok(existing)
            if ExperimentConfig::canonical_yaml(&existing, &path)
                .is_ok_and(|existing| existing == yaml) =>
        {
            true
        }
        Ok(_) => bail!(
            "{} holds another configuration: continue that sweep with its own options, or choose another folder",
            path.display()
        ),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => true,
        Err(e) => return Err(e).with_context(|| format!("reading {}", path.display())),
    };
    if write {
        ipp_core::fsutil::write_atomic_bytes(&path, yaml.as_bytes())
            .with_context(|| format!("writing {}", path.display()))?;
    }
    Ok(sweep.save(out)?)
}

/// `ipp sweep WORDS... DIR` of the `ipp` binary at `exe`: a backend appends the job.
fn ipp_command(exe: &Path, words: &[&str], dir: &Path) -> CommandLine {
    let words = words.iter().map(OsStr::new);
    CommandLine::new(exe, words.chain([dir.as_os_str()]))
}

/// Prepares the cache here, then runs `jobs` job processes at a time. A SIGTERM is
/// passed on to the running jobs, which stop after their next journaled step (as on
/// Slurm), and no further job starts.
fn run_local(
    out: &Path,
    sweep: &Sweep,
    cfg: &ExperimentConfig,
    jobs: usize,
    quiet: bool,
) -> Result<Dispatch> {
    prepare_all(cfg, sweep, &Progress::new(quiet))?;
    let exe = std::env::current_exe().context("locating the ipp binary")?;
    let stop = Arc::new(AtomicBool::new(false));
    signal_hook::flag::register(signal_hook::consts::SIGTERM, Arc::clone(&stop))
        .context("cannot install the SIGTERM handler")?;
    let job = ipp_command(&exe, &["sweep", "job", "--quiet"], out);
    Ok(LocalProcesses::new(job, jobs, &stop, quiet).run(out, sweep)?)
}

/// Collects the jobs that ran here. A sweep `stopped` on request exits with
/// [`EXIT_STOPPED`], so running it again continues every job.
fn collect_ran(out: &Path, sweep: &Sweep, stopped: bool) -> Result<()> {
    let missing = collect_sweep(out, sweep, &Readout::default())?;
    let all = sweep.jobs().len();
    if stopped {
        // main reports a stop with its own exit status.
        return Err(anyhow::Error::new(AlError::Stopped).context(format!(
            "{missing} of {all} jobs not finished; the same `ipp sweep run` continues them"
        )));
    }
    if missing > 0 {
        bail!(
            "{missing} of {all} jobs did not finish (listed in {}; logs in {})",
            out.join("missing.txt").display(),
            out.join("logs").display()
        );
    }
    Ok(())
}

/// One job of the sweep in `dir`; its exit status is recorded for `ipp sweep status`.
fn run_job(dir: &Path, id: &str, quiet: bool) -> Result<()> {
    let sweep = Sweep::load(dir)?;
    let job = sweep.job(id)?;
    // A configuration that does not read is the job's failure, recorded in its exit file
    // below; only a job whose exit file says done needs it to be told finished.
    let finished = sweep.status(dir, &job)? == JobStatus::Done
        && match sweep_config(dir) {
            Ok(cfg) => job_status(dir, &sweep, &cfg, &job)? == JobStatus::Done,
            Err(_) => false,
        };
    if finished {
        if !quiet {
            println!("{}: finished already", job.id());
        }
        return Ok(());
    }
    let result = (|| {
        let base = sweep_config(dir)?;
        let run = match &job {
            Job::Run(run) => run,
            cell => {
                // A cell trains one network without a journal: on SIGTERM it exits at
                // once with the stop status, and its requeued task trains it again.
                let always = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(true));
                signal_hook::flag::register_conditional_shutdown(
                    signal_hook::consts::SIGTERM,
                    EXIT_STOPPED,
                    always,
                )
                .context("cannot install the SIGTERM handler")?;
                return run_cell(dir, &sweep, &base, cell, quiet);
            }
        };
        let cfg = job_config(&base, &dir.join(SWEEP_CONFIG), run)?;
        let folder = run.folder(dir);
        // Without a journal the folder holds nothing to keep (at most a start cut
        // short before its first commit): start over.
        let mode = if folder.join("state.json").is_file() {
            OpenMode::Resume
        } else {
            OpenMode::Force
        };
        let run_dir = RunDir::open(&folder, mode)?;
        let progress = Progress::new(quiet);
        let prepared = prepare(&cfg, &progress)?;
        let stop = stop_on_sigterm()?;
        run_one(&cfg, &run_dir, mode, &prepared, &progress, &stop, false).map(|_| ())
    })();
    let code = match &result {
        Ok(()) => 0,
        Err(e)
            if e.chain()
                .any(|c| matches!(c.downcast_ref(), Some(AlError::Stopped))) =>
        {
            EXIT_STOPPED
        }
        Err(_) => 1,
    };
    let exit = job.exit_file(dir);
    if let Some(parent) = exit.parent() {
        std::fs::create_dir_all(parent)?;
    }
    std::fs::write(&exit, format!("{code}\n"))
        .with_context(|| format!("writing {}", exit.display()))?;
    result.with_context(|| job.id())
}

/// One study cell: trains its network and keeps its rows in the study's folder.
fn run_cell(
    dir: &Path,
    sweep: &Sweep,
    cfg: &ExperimentConfig,
    cell: &Job,
    quiet: bool,
) -> Result<()> {
    let cells = sweep.studies.as_ref().context("the sweep has no studies")?;
    let data = study_dataset(cfg, cells)?;
    let progress = Progress::new(quiet);
    match cell {
        Job::Ablation { variant, p, case } => {
            let variant = parse_variants(std::slice::from_ref(variant))?[0];
            let out = dir.join("ablation");
            ablation_cell(
                cfg,
                &data,
                variant,
                *p,
                *case,
                cells.ablation_samples,
                &out,
                &progress,
            )?;
        }
        Job::McSamples { seed } => {
            let out = dir.join("mc-samples");
            mc_samples_seed(cfg, &data, *seed, &cells.mc_samples, &out, &progress)?;
        }
        Job::Run(run) => bail!("{} is a run, not a study cell", run.id()),
    }
    Ok(())
}

/// The Slurm backend of the sweep in `out`, running this `ipp` binary (by its
/// canonical path, which every node resolves alike).
fn slurm_backend(out: &Path, options: SlurmOptions) -> Result<Slurm> {
    let exe = std::env::current_exe()
        .and_then(std::fs::canonicalize)
        .context("locating the ipp binary")?;
    Ok(Slurm {
        options,
        prepare: ipp_command(&exe, &["sweep", "prepare"], out),
        job: ipp_command(&exe, &["sweep", "job"], out),
        collect: ipp_command(&exe, &["sweep", "collect"], out),
    })
}

fn status(dir: &Path) -> Result<()> {
    let sweep = Sweep::load_or_discover(dir)?;
    let queue = Slurm::queue(dir, &sweep);
    // Only a sweep with study cells needs its configuration to tell their status.
    let cfg = match &sweep.studies {
        Some(_) => Some(sweep_config(dir)?),
        None => None,
    };
    let mut counts = BTreeMap::<&str, usize>::new();
    for (index, job) in sweep.jobs().iter().enumerate() {
        let state = match &cfg {
            Some(cfg) => job_status(dir, &sweep, cfg, job)?,
            None => sweep.status(dir, job)?,
        };
        if let (JobStatus::Pending, Some(reason)) = (&state, &queue.not_submitted) {
            *counts.entry("not submitted").or_default() += 1;
            println!("{}\tnot submitted: {reason}", job.id());
            continue;
        }
        *counts
            .entry(match state {
                JobStatus::Pending => "pending",
                JobStatus::Started { .. } => "started",
                JobStatus::Failed { .. } => "failed",
                JobStatus::Done => "done",
            })
            .or_default() += 1;
        let slurm = queue
            .jobs
            .get(&index)
            .map(|q| format!("  [slurm: {q}]"))
            .unwrap_or_default();
        println!("{}\t{state}{slurm}", job.id());
    }
    for (what, q) in &queue.others {
        println!("{what}\t[slurm: {q}]");
    }
    let summary: Vec<String> = counts.iter().map(|(k, n)| format!("{n} {k}")).collect();
    println!("{} jobs: {}", sweep.jobs().len(), summary.join(", "));
    Ok(())
}
