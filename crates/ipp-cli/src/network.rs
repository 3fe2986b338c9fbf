//! `ipp pretrain`, `ipp train`, `ipp eval`, `ipp predict`.

use crate::{ConfigArg, Overrides, RunnerArgs, warn_off_palette};
use anyhow::{Context, Result, bail};
use image::{GrayImage, Rgb, RgbImage};
use ipp_al_erfnet::ExperimentConfig;
use ipp_core::fsutil::{claim_output_dir, claim_output_file, open_output_dir, write_png};
use ipp_core::{Palette, Segmenter};
use ipp_seg::{
    BayesianSegmenter, FinetuneFrom, TrainingSet, evaluate, finetune_network, save_checkpoint,
};
use ipp_world::SimulatorConfig;
use std::path::{Path, PathBuf};
use std::time::Instant;

#[derive(clap::Args, Debug)]
pub struct PretrainArgs {
    #[command(flatten)]
    config: ConfigArg,
    #[command(flatten)]
    runner: RunnerArgs,
    /// Where to write the checkpoint (safetensors).
    #[arg(long, short)]
    out: PathBuf,
    /// Replace an earlier output of this tool at --out (never a file or folder it did not write).
    #[arg(long)]
    force: bool,
}

#[derive(clap::Args, Debug)]
pub struct TrainArgs {
    #[command(flatten)]
    config: ConfigArg,
    #[command(flatten)]
    runner: RunnerArgs,
    /// Dataset folder with training_set/ and validation_set/.
    #[arg(long)]
    dataset: PathBuf,
    /// Checkpoint to fine-tune (its output layer is replaced if the class count differs).
    #[arg(long)]
    from: PathBuf,
    /// Where to write the fine-tuned checkpoint.
    #[arg(long, short)]
    out: PathBuf,
    /// Replace an earlier output of this tool at --out (never a file or folder it did not write).
    #[arg(long)]
    force: bool,
}

/// What `ipp eval` and `ipp predict` share: the network to run and how.
#[derive(clap::Args, Debug)]
pub struct CheckpointArgs {
    // Palette and class count (`simulator`), device, T and MC batch size (`network`).
    #[command(flatten)]
    config: ConfigArg,
    #[command(flatten)]
    runner: RunnerArgs,
    /// Checkpoint (safetensors).
    #[arg(long)]
    checkpoint: PathBuf,
    /// MC-dropout samples T, 1 = deterministic pass (overrides network.num_mc_epistemic).
    #[arg(long)]
    samples: Option<usize>,
    /// Replace an earlier output of this tool at --out (never a file or folder it did not write).
    #[arg(long)]
    force: bool,
}

#[derive(clap::Args, Debug)]
pub struct EvalArgs {
    #[command(flatten)]
    network: CheckpointArgs,
    /// Dataset folder.
    #[arg(long)]
    dataset: PathBuf,
    /// Split to score.
    #[arg(long, default_value = "test_set")]
    split: String,
    /// Folder for metrics.json and confusion.png.
    #[arg(long, short)]
    out: Option<PathBuf>,
}

#[derive(clap::Args, Debug)]
pub struct PredictArgs {
    #[command(flatten)]
    network: CheckpointArgs,
    /// RGB image; its sides must be divisible by 8.
    #[arg(long)]
    image: PathBuf,
    /// Output folder: segmentation.png, uncertainty.png, uncertainty.npy.
    #[arg(long, short)]
    out: PathBuf,
}

/// A split of `dataset`, its label colours read with the palette of `world`; label
/// pixels outside the palette are reported on stderr.
fn split(
    dataset: &Path,
    name: &str,
    world: &SimulatorConfig,
) -> Result<Vec<(RgbImage, GrayImage)>> {
    let dir = dataset.join(name);
    let loaded = ipp_al_erfnet::prepare::load(dataset, name, world)
        .with_context(|| format!("loading {}", dir.display()))?;
    warn_off_palette(&dir.display().to_string(), loaded.off_palette_pixels);
    Ok(loaded.pairs)
}

/// Refuses `path` as the `--out` of a command that writes a checkpoint unless it is
/// absent or, with `force`, a checkpoint this tool wrote; checked before any work.
pub(crate) fn claim_checkpoint_out(path: &Path, force: bool) -> Result<()> {
    claim_output_file(path, force, |p| {
        ipp_seg::read_architecture(p).map(drop).map_err(|_| {
            format!(
                "it is not a checkpoint of this tool (no '{}' entry in a safetensors header)",
                ipp_seg::ARCHITECTURE_KEY
            )
        })
    })?;
    Ok(())
}

pub fn pretrain(args: &PretrainArgs) -> Result<()> {
    claim_checkpoint_out(&args.out, args.force)?;
    let cfg = args.config.load(&args.runner.overrides())?;
    let pre = &cfg.pretraining;
    let data =
        ipp_al_erfnet::prepare::obtain_dataset(&pre.simulator, &pre.dataset, &cfg.cache_dir)?;
    let (train, val) = (
        split(&data, "training_set", &pre.simulator)?,
        split(&data, "validation_set", &pre.simulator)?,
    );
    let t = Instant::now();
    let (net, report) = ipp_seg::pretrain(
        cfg.network.architecture(),
        &cfg.network.backend()?,
        &train,
        &val,
        &args.runner.training(&pre.training),
    )?;
    save_checkpoint(&net, &args.out)?;
    finish_training("pretrained", &[report], train.len(), t, &args.out);
    Ok(())
}

pub fn train(args: &TrainArgs) -> Result<()> {
    claim_checkpoint_out(&args.out, args.force)?;
    let cfg = args.config.load(&args.runner.overrides())?;
    let (train, val) = (
        split(&args.dataset, "training_set", &cfg.simulator)?,
        split(&args.dataset, "validation_set", &cfg.simulator)?,
    );
    let t = Instant::now();
    let (segmenter, reports) = finetune_network(
        &cfg.network,
        FinetuneFrom::Checkpoint(&args.from),
        &TrainingSet::labelled(&train),
        &val,
        // `training` is the retraining of active learning, weight decay included.
        &args
            .runner
            .training(&cfg.training)
            .for_active_learning(cfg.network.dropout_prob, train.len()),
    )?;
    segmenter.save(&args.out)?;
    finish_training("trained", &reports, train.len(), t, &args.out);
    Ok(())
}

/// Prints one line about the training of the saved network (per ensemble member).
fn finish_training(
    what: &str,
    reports: &[ipp_seg::TrainReport],
    images: usize,
    started: Instant,
    out: &Path,
) {
    let best: Vec<String> = reports
        .iter()
        .map(|r| format!("{} ({:.2} %)", r.best_epoch, 100.0 * r.best_val_miou))
        .collect();
    println!(
        "{what} on {images} images in {:.0} s: best epoch (validation mIoU) {} -> {}",
        started.elapsed().as_secs_f64(),
        best.join(", "),
        out.display()
    );
}

/// The configuration of `--config` with `--samples` applied, the mission world's
/// palette, and the checkpoint as a segmenter on the configured device; a checkpoint
/// whose class count differs from the palette's is refused.
fn segmenter(args: &CheckpointArgs) -> Result<(ExperimentConfig, Palette, BayesianSegmenter)> {
    let CheckpointArgs {
        config, checkpoint, ..
    } = args;
    let cfg = config.load(&Overrides {
        samples: args.samples,
        ..args.runner.overrides()
    })?;
    let palette = cfg.simulator.palette()?;
    let mut seg = BayesianSegmenter::load(&cfg.network, checkpoint)?;
    if seg.num_classes() != palette.len() {
        bail!(
            "checkpoint {} has {} classes but the palette of {} (simulator) has {}",
            checkpoint.display(),
            seg.num_classes(),
            config.origin().display(),
            palette.len()
        );
    }
    seg.reseed(0);
    Ok((cfg, palette, seg))
}

pub fn eval(args: &EvalArgs) -> Result<()> {
    if let Some(out) = &args.out {
        claim_output_dir(out, args.network.force)?;
    }
    let (cfg, palette, mut seg) = segmenter(&args.network)?;
    let pairs = split(&args.dataset, &args.split, &cfg.simulator)?;
    let t = Instant::now();
    let e = evaluate(&mut seg, &pairs, Some(0))?;
    let r = &e.report;
    println!(
        "{} images, {}: accuracy {:.2} %, mIoU {:.2} %, ECE {:.2} %, macro F1 {:.2} % ({:.1} s)",
        pairs.len(),
        if cfg.network.ensemble_model {
            format!("{} ensemble members", seg.members().len())
        } else {
            format!("T = {}", cfg.network.num_mc_epistemic)
        },
        100.0 * r.accuracy,
        100.0 * r.miou,
        100.0 * r.ece,
        100.0 * r.macro_f1,
        t.elapsed().as_secs_f64()
    );
    println!(
        "mean uncertainty on correct pixels {:.4}, on misclassified pixels {:.4}",
        e.mean_uncertainty_correct, e.mean_uncertainty_wrong
    );
    if let Some(out) = &args.out {
        open_output_dir(out, "eval", args.network.force)?;
        r.write_json(&out.join("metrics.json"))?;
        let names: Vec<String> = palette.entries().iter().map(|e| e.name.clone()).collect();
        ipp_metrics::plot::write_confusion_png(
            &r.confusion()?,
            Some(&names),
            &out.join("confusion.png"),
        )?;
        println!("wrote {}/metrics.json and confusion.png", out.display());
    }
    Ok(())
}

pub fn predict(args: &PredictArgs) -> Result<()> {
    claim_output_dir(&args.out, args.network.force)?;
    let (_, palette, mut seg) = segmenter(&args.network)?;
    let image = image::open(&args.image)
        .with_context(|| format!("reading {}", args.image.display()))?
        .to_rgb8();
    let pred = seg.segment(&image)?;
    open_output_dir(&args.out, "prediction", args.network.force)?;
    let classes = pred.argmax();
    let (h, w) = pred.dim();
    let classes = GrayImage::from_fn(w as u32, h as u32, |x, y| {
        image::Luma([classes[(y as usize, x as usize)]])
    });
    write_png(
        &args.out.join("segmentation.png"),
        &palette.encode(&classes)?,
    )?;
    let lut = ipp_map::viridis();
    let max = pred.uncertainty.iter().copied().fold(1e-12f32, f32::max);
    let unc_png = RgbImage::from_fn(w as u32, h as u32, |x, y| {
        let v = pred.uncertainty[(y as usize, x as usize)] / max;
        Rgb(lut[(v.clamp(0.0, 1.0) * 255.0) as usize])
    });
    write_png(&args.out.join("uncertainty.png"), &unc_png)?;
    ndarray_npy::write_npy(args.out.join("uncertainty.npy"), &pred.uncertainty)?;
    println!(
        "wrote segmentation.png, uncertainty.png (scaled to max {max:.3} nats), uncertainty.npy to {}",
        args.out.display()
    );
    Ok(())
}
