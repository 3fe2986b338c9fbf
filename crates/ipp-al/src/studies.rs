//! The paper's two network studies on a labelled dataset of the mission world:
//! the dropout ablation (Table I: variant x p, plus the non-Bayesian evaluation)
//! and the number of MC samples (Fig. 5: mIoU, ECE and inference time vs T).
//! Each network is trained from scratch with the `pretraining.training`
//! schedule; results go to Markdown, CSV and (for T) a plot. Every trained
//! network's rows are kept as soon as they exist, so an interrupted study
//! resumes where it stopped.

use crate::plots::{Panel, Series, mean_std, plot_curves};
use crate::prepare::{digest, load, obtain_dataset};
use crate::seeds::{Stream, derive};
use crate::{AlError, ExperimentConfig, Pair, Progress};
use ipp_core::fsutil::write_atomic;
use ipp_seg::{DropoutVariant, ErfNet, McDropoutSegmenter, evaluate, pretrain};
use ipp_world::{SplitCounts, SplitFractions};
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;
use std::path::Path;
use std::time::Instant;

/// Training, validation and test pairs from disjoint bands of the mission world.
pub struct StudyData {
    pub counts: SplitCounts,
    pub train: Vec<Pair>,
    pub val: Vec<Pair>,
    pub test: Vec<Pair>,
}

/// Renders (once, cached) a dataset of the mission world with `counts` images from
/// bands of 50 / 20 / 30 % of the world.
pub fn study_data(cfg: &ExperimentConfig, counts: SplitCounts) -> Result<StudyData, AlError> {
    let mut dataset = cfg.evaluation.dataset.clone();
    dataset.counts = counts;
    dataset.fractions = SplitFractions {
        training_set: 0.5,
        validation_set: 0.2,
        test_set: 0.3,
    };
    let dir = obtain_dataset(&cfg.simulator, &dataset, &cfg.cache_dir)?;
    // Rendered from the world: its labels are exact palette colours.
    let load = |split: &str| load(&dir, split, &cfg.simulator).map(|s| s.pairs);
    Ok(StudyData {
        counts,
        train: load("training_set")?,
        val: load("validation_set")?,
        test: load("test_set")?,
    })
}

fn seg_error(e: ipp_seg::SegError) -> AlError {
    AlError::Learner(Box::new(e))
}

/// The rows of one trained network, computed once: they are kept in
/// `<dir>/partial/<name>-<digest>.json`, the digest covering everything that
/// determines them (configuration, dataset sizes, `settings`), so a rerun after
/// an interruption skips finished networks and never reuses another setting's.
fn once<T: Serialize + DeserializeOwned>(
    dir: &Path,
    name: &str,
    cfg: &ExperimentConfig,
    data: &StudyData,
    settings: &impl Serialize,
    compute: impl FnOnce() -> Result<Vec<T>, AlError>,
) -> Result<Vec<T>, AlError> {
    let mut key_cfg = cfg.clone();
    key_cfg.network.num_threads = None;
    key_cfg.pretraining.training.progress = false;
    let path = dir.join("partial").join(format!(
        "{name}-{}.json",
        digest(&(key_cfg, data.counts, settings))?
    ));
    if let Ok(text) = std::fs::read_to_string(&path) {
        return serde_json::from_str(&text).map_err(|e| AlError::io(&path, e.into()));
    }
    let rows = compute()?;
    let parent = path.parent().unwrap_or(dir);
    std::fs::create_dir_all(parent).map_err(|e| AlError::io(parent, e))?;
    write_atomic(&path, |w| {
        serde_json::to_writer_pretty(w, &rows).map_err(Into::into)
    })
    .map_err(|e| AlError::io(&path, e))?;
    Ok(rows)
}

/// Trains one network of the study from scratch.
fn train_variant(
    cfg: &ExperimentConfig,
    data: &StudyData,
    variant: DropoutVariant,
    p: f64,
    seed: u64,
) -> Result<(ErfNet, usize), AlError> {
    let mut arch = cfg.network.architecture();
    arch.epistemic_version = variant;
    arch.dropout_prob = p;
    let mut training = cfg.pretraining.training.clone();
    training.seed = seed;
    let (net, report) = pretrain(
        arch,
        cfg.network.device().map_err(seg_error)?,
        cfg.network.channels_last,
        &data.train,
        &data.val,
        &training,
    )
    .map_err(seg_error)?;
    Ok((net, report.best_epoch))
}

/// Scores `net` with `samples` MC samples; returns it with the evaluation and ms per image.
fn score(
    net: ErfNet,
    samples: usize,
    mc_batch: usize,
    test: &[Pair],
    seed: u64,
) -> Result<(ErfNet, ipp_seg::Evaluation, f64), AlError> {
    let mut seg = McDropoutSegmenter::new(net, samples, mc_batch);
    ipp_core::Segmenter::reseed(&mut seg, seed);
    let t = Instant::now();
    let e = evaluate(&mut seg, test, Some(0)).map_err(seg_error)?;
    let ms = t.elapsed().as_secs_f64() * 1e3 / test.len().max(1) as f64;
    Ok((seg.into_net(), e, ms))
}

/// One row of the ablation table.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct AblationRow {
    pub variant: String,
    pub dropout_prob: f64,
    /// MC samples at evaluation (1 = the non-Bayesian deterministic pass).
    pub samples: usize,
    pub accuracy: f64,
    pub miou: f64,
    pub ece: f64,
    pub mean_mi_correct: f64,
    pub mean_mi_wrong: f64,
    pub best_epoch: usize,
}

/// Table I: every variant x p, evaluated with `samples` MC samples; the standard
/// variant is also evaluated with one deterministic pass ("non-Bayesian").
/// Finished networks' rows are kept under `dir` (see [`once`]).
pub fn ablation(
    cfg: &ExperimentConfig,
    data: &StudyData,
    variants: &[DropoutVariant],
    probs: &[f64],
    samples: usize,
    dir: &Path,
    progress: &Progress,
) -> Result<Vec<AblationRow>, AlError> {
    let mut rows = Vec::new();
    let cases = variants
        .iter()
        .flat_map(|&v| probs.iter().map(move |&p| (v, p)));
    for (case, (variant, p)) in cases.enumerate() {
        let name = format!("{variant:?}").to_lowercase();
        let settings = (&name, p, samples, case);
        rows.extend(once(
            dir,
            &format!("ablation-{name}-p{p}"),
            cfg,
            data,
            &settings,
            || {
                progress.message(&format!("ablation: training {name} p = {p}"));
                let seed = derive(cfg.seed, Stream::Training, case, 0);
                let (net, best_epoch) = train_variant(cfg, data, variant, p, seed)?;
                let eval_seed = derive(cfg.seed, Stream::Evaluation, case, 0);
                let passes: &[usize] = if variant == DropoutVariant::Standard {
                    &[samples, 1]
                } else {
                    &[samples]
                };
                let mut net = Some(net);
                let mut out = Vec::new();
                for &t in passes {
                    let (back, e, _) = score(
                        net.take().expect("net returned"),
                        t,
                        cfg.network.mc_batch_size,
                        &data.test,
                        eval_seed,
                    )?;
                    net = Some(back);
                    out.push(AblationRow {
                        variant: name.clone(),
                        dropout_prob: p,
                        samples: t,
                        accuracy: e.report.accuracy,
                        miou: e.report.miou,
                        ece: e.report.ece,
                        mean_mi_correct: e.mean_uncertainty_correct,
                        mean_mi_wrong: e.mean_uncertainty_wrong,
                        best_epoch,
                    });
                }
                Ok(out)
            },
        )?);
    }
    Ok(rows)
}

/// Writes `ablation.md` and `ablation.csv`; returns the Markdown table.
pub fn write_ablation(dir: &Path, rows: &[AblationRow]) -> Result<String, AlError> {
    let mut md = String::from(
        "| variant | p | T | accuracy [%] | mIoU [%] | ECE [%] | mean uncertainty right / wrong |\n|---|---|---|---|---|---|---|\n",
    );
    for r in rows {
        let _ = writeln!(
            md,
            "| {}{} | {} | {} | {:.2} | {:.2} | {:.2} | {:.4} / {:.4} |",
            r.variant,
            if r.samples == 1 {
                " (non-Bayesian)"
            } else {
                ""
            },
            r.dropout_prob,
            r.samples,
            100.0 * r.accuracy,
            100.0 * r.miou,
            100.0 * r.ece,
            r.mean_mi_correct,
            r.mean_mi_wrong
        );
    }
    write_csv(&dir.join("ablation.csv"), rows)?;
    let path = dir.join("ablation.md");
    write_atomic(&path, |w| w.write_all(md.as_bytes())).map_err(|e| AlError::io(&path, e))?;
    Ok(md)
}

fn write_csv<T: Serialize>(path: &Path, rows: &[T]) -> Result<(), AlError> {
    write_atomic(path, |w| {
        let mut out = csv::Writer::from_writer(w);
        for r in rows {
            out.serialize(r).map_err(std::io::Error::other)?;
        }
        out.flush()
    })
    .map_err(|e| AlError::io(path, e))
}

/// One evaluation of the MC-samples study.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct SamplesRow {
    /// `bayesian-all` or `non-bayesian`.
    pub model: String,
    pub seed: u64,
    pub samples: usize,
    pub miou: f64,
    pub ece: f64,
    pub ms_per_image: f64,
}

/// Fig. 5: per seed, trains the Bayesian "all" network (p = `network.dropout_prob`)
/// and the standard one (same p) and evaluates the first for every T, the second
/// with one deterministic pass. Finished seeds' rows are kept under `dir`.
pub fn mc_samples(
    cfg: &ExperimentConfig,
    data: &StudyData,
    seeds: &[u64],
    samples: &[usize],
    dir: &Path,
    progress: &Progress,
) -> Result<Vec<SamplesRow>, AlError> {
    let p = cfg.network.dropout_prob;
    let mut rows = Vec::new();
    for &seed in seeds {
        let settings = (seed, samples);
        rows.extend(once(
            dir,
            &format!("mc-samples-seed{seed}"),
            cfg,
            data,
            &settings,
            || {
                progress.message(&format!("MC samples: training seed {seed}"));
                let (mut net, _) = train_variant(
                    cfg,
                    data,
                    DropoutVariant::All,
                    p,
                    derive(seed, Stream::Training, 0, 0),
                )?;
                let mut out = Vec::new();
                for &t in samples {
                    let (back, e, ms) = score(
                        net,
                        t,
                        cfg.network.mc_batch_size,
                        &data.test,
                        derive(seed, Stream::Evaluation, t, 0),
                    )?;
                    net = back;
                    out.push(SamplesRow {
                        model: "bayesian-all".into(),
                        seed,
                        samples: t,
                        miou: e.report.miou,
                        ece: e.report.ece,
                        ms_per_image: ms,
                    });
                }
                let (standard, _) = train_variant(
                    cfg,
                    data,
                    DropoutVariant::Standard,
                    p,
                    derive(seed, Stream::Training, 1, 0),
                )?;
                let (_, e, ms) = score(standard, 1, 1, &data.test, 0)?;
                out.extend(samples.iter().map(|&t| SamplesRow {
                    model: "non-bayesian".into(),
                    seed,
                    samples: t,
                    miou: e.report.miou,
                    ece: e.report.ece,
                    ms_per_image: ms,
                }));
                Ok(out)
            },
        )?);
    }
    Ok(rows)
}

/// Writes `mc_samples.csv`, `mc_samples.md` and `mc_samples.png` (mean ± std over seeds).
pub fn write_mc_samples(dir: &Path, rows: &[SamplesRow]) -> Result<String, AlError> {
    // Each model once, in order of appearance (rows come seed by seed).
    let mut models: Vec<&str> = Vec::new();
    for r in rows {
        if !models.contains(&r.model.as_str()) {
            models.push(&r.model);
        }
    }
    let mut ts: Vec<usize> = rows.iter().map(|r| r.samples).collect();
    ts.sort_unstable();
    ts.dedup();
    let stat = |model: &str, t: usize, f: fn(&SamplesRow) -> f64| {
        mean_std(
            &rows
                .iter()
                .filter(|r| r.model == model && r.samples == t)
                .map(f)
                .collect::<Vec<_>>(),
        )
    };
    let series = |f: fn(&SamplesRow) -> f64| -> Vec<Series> {
        models
            .iter()
            .map(|m| Series {
                name: (*m).to_owned(),
                points: ts
                    .iter()
                    .map(|&t| {
                        let (a, b) = stat(m, t, f);
                        (t as f64, 100.0 * a, 100.0 * b)
                    })
                    .collect(),
            })
            .collect()
    };
    plot_curves(
        &dir.join("mc_samples.png"),
        "MC-dropout samples T (mean ± std over seeds)",
        &[
            Panel {
                x_label: "MC samples T".into(),
                y_label: "mIoU [%]".into(),
                series: series(|r| r.miou),
            },
            Panel {
                x_label: "MC samples T".into(),
                y_label: "ECE [%]".into(),
                series: series(|r| r.ece),
            },
        ],
    )?;
    let mut md =
        String::from("| model | T | mIoU [%] | ECE [%] | ms per image |\n|---|---|---|---|---|\n");
    for m in &models {
        for &t in &ts {
            let (mi, ms) = stat(m, t, |r| r.miou);
            let (ece, es) = stat(m, t, |r| r.ece);
            let (time, _) = stat(m, t, |r| r.ms_per_image);
            let _ = writeln!(
                md,
                "| {m} | {t} | {:.2} ± {:.2} | {:.2} ± {:.2} | {time:.1} |",
                100.0 * mi,
                100.0 * ms,
                100.0 * ece,
                100.0 * es
            );
        }
    }
    write_csv(&dir.join("mc_samples.csv"), rows)?;
    let path = dir.join("mc_samples.md");
    write_atomic(&path, |w| w.write_all(md.as_bytes())).map_err(|e| AlError::io(&path, e))?;
    Ok(md)
}
