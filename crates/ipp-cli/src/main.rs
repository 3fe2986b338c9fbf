//! `ipp`: the command-line edge of the system. Every command but `ipp bench` and the
//! imports (`ipp config import`, `ipp checkpoint import`) reads the
//! experiment YAML (the embedded demo when `--config` is absent; `run --resume` the
//! run folder's `config.yaml`), applies its command-line overrides, validates the
//! result before any long work, and reports errors as one line with a non-zero exit.

mod bench;
mod data;
mod experiment;
mod import;
mod network;
mod studies;
mod sweep;

use anyhow::{Result, anyhow};
use clap::{Parser, Subcommand};
use ipp_al_erfnet::{DEMO_YAML, ExperimentConfig};
use ipp_plan::PlannerArm;
use std::path::{Path, PathBuf};

#[derive(Parser)]
#[command(
    name = "ipp",
    version,
    about = "Informative path planning for active learning in UAV-based semantic mapping"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run an active-learning experiment (with no --config: the embedded demo, end to end).
    Run(experiment::RunArgs),
    /// Run the experiment for several planners and seeds and plot the comparison.
    Compare(experiment::CompareArgs),
    /// Planner x seed runs (and study cells) as independent jobs: run here or on Slurm, status, collect.
    #[command(subcommand)]
    Sweep(sweep::SweepCommand),
    /// Synthetic worlds.
    #[command(subcommand)]
    World(data::WorldCommand),
    /// Train / validation / test datasets.
    #[command(subcommand)]
    Dataset(data::DatasetCommand),
    /// Pretrain the network on the source world (the config's `pretraining` section).
    Pretrain(network::PretrainArgs),
    /// Fine-tune a checkpoint on a dataset folder.
    Train(network::TrainArgs),
    /// Evaluate a checkpoint on a dataset split: metrics JSON and a confusion-matrix PNG.
    Eval(network::EvalArgs),
    /// Segment one image: class map, uncertainty heat map.
    Predict(network::PredictArgs),
    /// Speed benchmarks.
    #[command(subcommand)]
    Bench(bench::BenchCommand),
    /// The paper's network studies: dropout ablation, MC samples.
    #[command(subcommand)]
    Experiment(studies::StudyCommand),
    /// Experiment configurations: import one of the reference code.
    #[command(subcommand)]
    Config(import::ConfigCommand),
    /// Checkpoints: import the reference's released Lightning weights.
    #[command(subcommand)]
    Checkpoint(import::CheckpointCommand),
}

/// Command-line values that replace configuration keys. They are applied before
/// validation ([`finish_config`]), so every command checks what it will run.
#[derive(Debug, Default, Clone)]
pub(crate) struct Overrides<'a> {
    /// `planner.type`, and `planner.objective_fn` for an arm such as
    /// `fixed-horizon+representation`.
    pub planner: Option<&'a str>,
    /// `seed`.
    pub seed: Option<u64>,
    /// `active_learning.num_missions`.
    pub missions: Option<usize>,
    /// `network.num_threads`.
    pub threads: Option<usize>,
    /// `network.num_mc_epistemic`.
    pub samples: Option<usize>,
    /// `network.precision`.
    pub precision: Option<ipp_seg::Precision>,
}

/// Applies `overrides` to `cfg` (read from `origin`), validates the result and sets
/// libtorch's thread count, recording it in the configuration (results depend on
/// it): the one way a command gets its final configuration.
pub(crate) fn finish_config(
    mut cfg: ExperimentConfig,
    origin: &Path,
    overrides: &Overrides<'_>,
) -> Result<ExperimentConfig> {
    if let Some(name) = overrides.planner {
        PlannerArm::parse(name)?.apply(&mut cfg.planner);
    }
    if let Some(seed) = overrides.seed {
        cfg.seed = seed;
    }
    if let Some(missions) = overrides.missions {
        cfg.active_learning.num_missions = missions;
    }
    if let Some(threads) = overrides.threads {
        cfg.network.num_threads = Some(threads);
    }
    if let Some(samples) = overrides.samples {
        cfg.network.num_mc_epistemic = samples;
    }
    if let Some(precision) = overrides.precision {
        cfg.network.precision = precision;
    }
    cfg.validate()
        .map_err(|e| anyhow!("{}: {e}", origin.display()))?;
    cfg.network.pin_num_threads();
    warn_emulated_bf16(&cfg.network)?;
    Ok(cfg)
}

/// Says once per process that a forced `precision: bf16` is emulated on this CPU.
fn warn_emulated_bf16(network: &ipp_seg::NetworkConfig) -> Result<()> {
    static WARNED: std::sync::Once = std::sync::Once::new();
    let warning = network
        .precision
        .emulation_warning(network.device()?, ipp_core::CpuInfo::this_machine());
    if let Some(warning) = warning {
        WARNED.call_once(|| eprintln!("{warning}"));
    }
    Ok(())
}

/// Shared `--config` option.
#[derive(clap::Args, Debug, Clone)]
pub(crate) struct ConfigArg {
    /// Experiment YAML (see configs/; `extends: demo` or `extends: FILE` to change only
    /// some keys); default: the embedded demo (configs/demo.yaml).
    #[arg(long, short)]
    config: Option<PathBuf>,
}

impl ConfigArg {
    /// The file named in errors: `--config` or the embedded demo.
    pub(crate) fn origin(&self) -> &Path {
        self.config
            .as_deref()
            .unwrap_or(Path::new("<embedded demo.yaml>"))
    }

    /// `--config FILE` or the embedded demo, with `overrides` applied, validated.
    pub(crate) fn load(&self, overrides: &Overrides<'_>) -> Result<ExperimentConfig> {
        let cfg = match &self.config {
            Some(p) => ExperimentConfig::read_file(p)?,
            None => ExperimentConfig::parse(DEMO_YAML, self.origin())?,
        };
        finish_config(cfg, self.origin(), overrides)
    }
}

/// The one-line warning for label pixels a loader mapped to class 0 (ignore).
pub(crate) fn warn_off_palette(what: &str, pixels: u64) {
    if pixels > 0 {
        eprintln!(
            "warning: {what}: {pixels} label pixels match no palette colour (or class_merge row) and count as class 0 (ignore)"
        );
    }
}

/// How a command that runs the network runs it: the same three options, with the same
/// meaning, in every such command.
#[derive(clap::Args, Debug, Clone, Copy, Default)]
pub(crate) struct RunnerArgs {
    /// CPU threads for the network (overrides network.num_threads; `ipp sweep run`: of
    /// each job, by default the CPUs / --jobs locally and --cpus-per-task on Slurm).
    #[arg(long, value_parser = thread_count)]
    pub threads: Option<usize>,
    /// Network arithmetic: f32, bf16 (autocast) or auto (overrides network.precision).
    #[arg(long, value_parser = parse_precision)]
    pub precision: Option<ipp_seg::Precision>,
    /// No progress bars or progress lines, the network's training's included; warnings
    /// and errors are still printed.
    #[arg(long, short)]
    pub quiet: bool,
}

impl RunnerArgs {
    /// The configuration keys these options replace.
    pub(crate) fn overrides(&self) -> Overrides<'static> {
        Overrides {
            threads: self.threads,
            precision: self.precision,
            ..Overrides::default()
        }
    }

    /// `training` as this command runs it: without its progress bar under `--quiet`.
    /// The configuration itself keeps the key, so a run resumed with or without
    /// `--quiet` is the same run.
    pub(crate) fn training(&self, training: &ipp_seg::TrainingConfig) -> ipp_seg::TrainingConfig {
        training.with_progress(!self.quiet)
    }
}

fn parse_precision(s: &str) -> Result<ipp_seg::Precision, String> {
    match s {
        "f32" => Ok(ipp_seg::Precision::F32),
        "bf16" => Ok(ipp_seg::Precision::Bf16),
        "auto" => Ok(ipp_seg::Precision::Auto),
        _ => Err("expected f32, bf16 or auto".to_owned()),
    }
}

/// `clap` parser for `--device`, with `network.device`'s names.
pub(crate) fn parse_device(s: &str) -> Result<ipp_seg::DeviceChoice, String> {
    match s {
        "auto" => Ok(ipp_seg::DeviceChoice::Auto),
        "cpu" => Ok(ipp_seg::DeviceChoice::Cpu),
        "cuda" => Ok(ipp_seg::DeviceChoice::Cuda),
        _ => Err("expected auto, cpu or cuda".to_owned()),
    }
}

/// `clap` parser for a thread count on this machine: 1 to [`ipp_seg::max_num_threads`].
pub(crate) fn thread_count(s: &str) -> Result<usize, String> {
    let n = positive(s)?;
    let most = ipp_seg::max_num_threads();
    if n > most {
        return Err(format!(
            "must be at most {most}, 4 x this machine's logical CPUs"
        ));
    }
    Ok(n)
}

/// `clap` parser for counts that must be at least 1 (threads, repetitions, samples).
pub(crate) fn positive(s: &str) -> Result<usize, String> {
    match s.parse::<usize>() {
        Ok(0) => Err("must be at least 1".to_owned()),
        Ok(n) => Ok(n),
        Err(e) => Err(e.to_string()),
    }
}

fn main() {
    ipp_seg::allocator::keep_freed_memory();
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Run(a) => experiment::run(&a),
        Command::Compare(a) => experiment::compare(&a),
        Command::Sweep(c) => sweep::sweep(&c),
        Command::World(c) => data::world(&c),
        Command::Dataset(c) => data::dataset(&c),
        Command::Pretrain(a) => network::pretrain(&a),
        Command::Train(a) => network::train(&a),
        Command::Eval(a) => network::eval(&a),
        Command::Predict(a) => network::predict(&a),
        Command::Bench(c) => bench::bench(&c),
        Command::Experiment(c) => studies::study(&c),
        Command::Config(c) => import::config(&c),
        Command::Checkpoint(c) => import::checkpoint(&c),
    };
    if let Err(e) = result {
        // Not failures, each with its own status: a stop on request (SIGTERM: the journal
        // is committed, a scheduler requeues), and a survey that waits for a person's
        // labels or for a real flight (the mission is journaled, its files handed over).
        let pause = e.chain().find_map(|c| match c.downcast_ref() {
            Some(ipp_al::AlError::Stopped) => Some(("stopped", ipp_al::experiment::EXIT_STOPPED)),
            Some(ipp_al::AlError::AwaitingLabels { .. }) => Some((
                "waiting for labels",
                ipp_al::annotation::EXIT_AWAITING_LABELS,
            )),
            Some(ipp_al::AlError::AwaitingFlight { .. }) => Some((
                "waiting for the flight",
                ipp_al::flights::EXIT_AWAITING_FLIGHT,
            )),
            _ => None,
        });
        if let Some((what, status)) = pause {
            eprintln!("{what}: {e:#}");
            std::process::exit(status);
        }
        eprintln!("error: {e:#}");
        std::process::exit(1);
    }
}
