//! `ipp experiment ablation` and `ipp experiment mc-samples`: the paper's network
//! studies (Table I, Fig. 5) on a dataset of the configured mission world;
//! `ipp experiment retrain-noise`: the retraining noise floor of planner comparisons.

use crate::{ConfigArg, Overrides, RunnerArgs};
use anyhow::{Context, Result, bail};
use clap::Subcommand;
use ipp_al::Progress;
use ipp_al_erfnet::ErfnetLearner;
use ipp_al_erfnet::studies::{
    ablation, mc_samples, retrain_noise, study_data, write_ablation, write_mc_samples,
    write_retrain_noise,
};
use ipp_al_erfnet::wall_time::{estimate, unit_costs};
use ipp_seg::DropoutVariant;
use ipp_world::SplitCounts;
use std::path::PathBuf;
use std::time::Instant;

#[derive(clap::Args, Debug)]
pub struct StudyArgs {
    #[command(flatten)]
    config: ConfigArg,
    /// Output folder.
    #[arg(long, short)]
    out: PathBuf,
    /// Training / validation / test images rendered from the mission world's disjoint bands.
    #[arg(long, value_delimiter = ',', default_value = "400,60,150")]
    images: Vec<usize>,
    #[command(flatten)]
    runner: RunnerArgs,
}

#[derive(Subcommand, Debug)]
pub enum StudyCommand {
    /// Table I: dropout variants x p (trained from scratch), evaluated with T samples,
    /// plus the standard variant's non-Bayesian (T = 1) evaluation.
    Ablation {
        #[command(flatten)]
        args: StudyArgs,
        /// Dropout placements.
        #[arg(long, value_delimiter = ',', default_value = "standard,center,classifier,all", value_parser = parse_variant)]
        variants: Vec<DropoutVariant>,
        /// Dropout probabilities.
        #[arg(long, value_delimiter = ',', default_value = "0.1,0.3,0.5")]
        probs: Vec<f64>,
        /// MC samples at evaluation.
        #[arg(long, default_value_t = 50)]
        samples: usize,
    },
    /// Fig. 5: mIoU, ECE and time per image against T for Bayesian-all vs non-Bayesian
    /// (the same network evaluated with one deterministic pass).
    McSamples {
        #[command(flatten)]
        args: StudyArgs,
        /// Training seeds.
        #[arg(long, value_delimiter = ',', default_value = "0,1,2")]
        seeds: Vec<u64>,
        /// MC sample counts T.
        #[arg(long, value_delimiter = ',', default_value = "2,5,10,15,20,30,50")]
        samples: Vec<usize>,
    },
    /// The noise floor of planner comparisons: one fixed labelled set retrained from the
    /// pretrained network with several seeds, exactly as after a mission, and scored on
    /// the run's test set; mean ± std of test mIoU, accuracy, per-class IoU.
    RetrainNoise {
        #[command(flatten)]
        config: ConfigArg,
        /// Folder with training_set/ (a dataset folder, or a run folder's collected images).
        #[arg(long)]
        dataset: PathBuf,
        /// Training seeds (each retrains as mission 0 of a run with that seed).
        #[arg(long, value_delimiter = ',', default_value = "0,1,2")]
        seeds: Vec<u64>,
        /// Output folder: retrain_noise.md, .csv, .json.
        #[arg(long, short)]
        out: PathBuf,
        #[command(flatten)]
        runner: RunnerArgs,
    },
    /// The wall time of the `--config` experiment on this machine, from the timings.csv of
    /// a short run of the same network and images here (configs/paper-timing.yaml for
    /// configs/paper.yaml): pretraining, flights, retrainings (to the epoch cap), evaluations.
    WallTime {
        /// The finished short run's folder.
        #[arg(long)]
        timed: PathBuf,
        #[command(flatten)]
        config: ConfigArg,
        /// Print JSON instead of a table.
        #[arg(long)]
        json: bool,
    },
}

pub(crate) fn parse_variant(s: &str) -> Result<DropoutVariant, String> {
    DropoutVariant::ALL
        .into_iter()
        .find(|v| v.name() == s)
        .ok_or_else(|| format!("unknown dropout variant '{s}' (standard, center, classifier, all)"))
}

fn setup(
    args: &StudyArgs,
) -> Result<(
    ipp_al_erfnet::ExperimentConfig,
    ipp_al_erfnet::studies::StudyData,
    Progress,
)> {
    let [train, val, test] = args.images[..] else {
        bail!(
            "--images takes three counts: training,validation,test (got {:?})",
            args.images
        );
    };
    if train == 0 || val == 0 || test == 0 {
        bail!("--images counts must all be positive (got {train},{val},{test})");
    }
    let cfg = args.config.load(&args.runner.overrides())?;
    std::fs::create_dir_all(&args.out)?;
    let progress = Progress::new(args.runner.quiet);
    let counts = SplitCounts {
        training_set: train,
        validation_set: val,
        test_set: test,
    };
    let data = study_data(&cfg, counts)?;
    Ok((cfg, data, progress))
}

pub fn study(cmd: &StudyCommand) -> Result<()> {
    let started = Instant::now();
    let (md, out) = match cmd {
        StudyCommand::Ablation {
            args,
            variants,
            probs,
            samples,
        } => {
            if probs.iter().any(|p| !(0.0..1.0).contains(p)) {
                bail!("--probs must lie in [0, 1) (got {probs:?})");
            }
            let (cfg, data, progress) = setup(args)?;
            let rows = ablation(&cfg, &data, variants, probs, *samples, &args.out, &progress)?;
            (write_ablation(&args.out, &rows)?, &args.out)
        }
        StudyCommand::McSamples {
            args,
            seeds,
            samples,
        } => {
            if samples.contains(&0) {
                bail!("--samples must be positive (got {samples:?})");
            }
            let (cfg, data, progress) = setup(args)?;
            let rows = mc_samples(&cfg, &data, seeds, samples, &args.out, &progress)?;
            (write_mc_samples(&args.out, &rows)?, &args.out)
        }
        StudyCommand::RetrainNoise {
            config,
            dataset,
            seeds,
            out,
            runner,
        } => (noise(config, dataset, seeds, out, runner)?, out),
        StudyCommand::WallTime {
            timed,
            config,
            json,
        } => return wall_time(timed, config, *json),
    };
    println!("{md}");
    println!(
        "written to {} in {:.0} s",
        out.display(),
        started.elapsed().as_secs_f64()
    );
    Ok(())
}

/// `ipp experiment retrain-noise`: the learner of `ipp run`, built from the same
/// prepared (cached) pretrained network and validation/test sets.
fn noise(
    config: &ConfigArg,
    dataset: &std::path::Path,
    seeds: &[u64],
    out: &std::path::Path,
    runner: &RunnerArgs,
) -> Result<String> {
    if seeds.is_empty() {
        bail!("--seeds must name at least one seed");
    }
    if let Some(s) = seeds
        .iter()
        .enumerate()
        .find_map(|(i, s)| seeds[..i].contains(s).then_some(s))
    {
        bail!("--seeds names seed {s} twice");
    }
    let cfg = config.load(&runner.overrides())?;
    cfg.require_test_set("the retraining-noise study")?;
    let split = dataset.join("training_set");
    let loaded = ipp_al_erfnet::prepare::load(dataset, "training_set", &cfg.simulator)
        .with_context(|| format!("loading {}", split.display()))?;
    crate::warn_off_palette(&split.display().to_string(), loaded.off_palette_pixels);
    let pairs = loaded.pairs;
    if pairs.is_empty() {
        bail!("{} holds no labelled images", split.display());
    }
    std::fs::create_dir_all(out)?;
    let progress = Progress::new(runner.quiet);
    let prepared = ipp_al_erfnet::prepare::prepare(&cfg, &progress)?;
    let mut learner = ErfnetLearner::new(
        &cfg.network,
        &runner.training(&cfg.training),
        &prepared.pretrained,
        prepared.validation,
        prepared.test,
    )?;
    let rows = retrain_noise(&cfg, &mut learner, &pairs, seeds, out, &progress)?;
    Ok(write_retrain_noise(out, &rows, &cfg.class_labels()?)?)
}

/// `ipp experiment wall-time`.
fn wall_time(timed: &std::path::Path, config: &ConfigArg, json: bool) -> Result<()> {
    let (unit, short) = unit_costs(timed)?;
    let target = config.load(&Overrides::default())?;
    let w = estimate(unit, &short, &target, config.origin())?;
    if json {
        println!("{}", serde_json::to_string_pretty(&w)?);
        return Ok(());
    }
    let hours = |s: f64| format!("{:.1} h", s / 3600.0);
    println!(
        "Measured by {}: a flight {:.1} s ({:.0} images), per image {:.2} ms of training \
         steps, {:.2} ms of validation, {:.1} ms of test evaluation.\n",
        timed.display(),
        unit.flight_s,
        unit.images_per_mission,
        unit.train_image_s * 1e3,
        unit.validation_image_s * 1e3,
        unit.test_image_s * 1e3
    );
    println!("| {} | wall time |\n|---|---|", config.origin().display());
    for (phase, s) in [
        ("pretraining", w.pretraining_s),
        ("flights", w.flights_s),
        ("retrainings (to the epoch cap)", w.retraining_s),
        ("test evaluations", w.evaluations_s),
    ] {
        println!("| {phase} | {} |", hours(s));
    }
    println!(
        "| **total** | **{} = {:.1} days** |",
        hours(w.total_s),
        w.total_s / 86_400.0
    );
    Ok(())
}
