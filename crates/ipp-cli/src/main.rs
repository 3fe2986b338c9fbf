//! `ipp`: the command-line edge of the system. Every subcommand reads the same
//! experiment YAML (the embedded demo when `--config` is absent), validates it
//! before any long work, and reports errors as one line with a non-zero exit.

mod bench;
mod data;
mod experiment;
mod network;
mod studies;

use anyhow::Result;
use clap::{Parser, Subcommand};
use ipp_al::ExperimentConfig;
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
}

/// `--config FILE` or the embedded demo.
pub(crate) fn load_config(path: Option<&Path>) -> Result<ExperimentConfig> {
    Ok(match path {
        Some(p) => ExperimentConfig::from_file(p)?,
        None => ExperimentConfig::demo()?,
    })
}

/// Shared `--config` option.
#[derive(clap::Args, Debug, Clone)]
pub(crate) struct ConfigArg {
    /// Experiment YAML (see configs/); default: the embedded demo (configs/demo.yaml).
    #[arg(long, short)]
    config: Option<PathBuf>,
}

impl ConfigArg {
    pub(crate) fn load(&self) -> Result<ExperimentConfig> {
        load_config(self.config.as_deref())
    }
}

fn main() {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Run(a) => experiment::run(&a),
        Command::Compare(a) => experiment::compare(&a),
        Command::World(c) => data::world(&c),
        Command::Dataset(c) => data::dataset(&c),
        Command::Pretrain(a) => network::pretrain(&a),
        Command::Train(a) => network::train(&a),
        Command::Eval(a) => network::eval(&a),
        Command::Predict(a) => network::predict(&a),
        Command::Bench(c) => bench::bench(&c),
        Command::Experiment(c) => studies::study(&c),
    };
    if let Err(e) = result {
        eprintln!("error: {e:#}");
        std::process::exit(1);
    }
}
