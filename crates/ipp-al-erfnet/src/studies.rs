//! The paper's two network studies on a labelled dataset of the mission world:
//! the dropout ablation (Table I: variant x p, plus the standard variant's
//! non-Bayesian evaluation) and the number of MC samples (Fig. 5: mIoU, ECE and
//! inference time vs T, the "all" network against itself evaluated with one
//! deterministic pass, the paper's non-Bayesian baseline). Each of their networks
//! is trained from scratch with the `pretraining.training` schedule; results go to
//! Markdown, CSV and (for T) a plot.
//!
//! A third study measures the noise floor of planner comparisons: the retraining
//! after a mission repeated on one fixed labelled set with different seeds, from
//! the pretrained checkpoint through the active-learning [`Learner`] itself.
//!
//! Every trained network's rows are kept as soon as they exist, so an interrupted
//! study resumes where it stopped.

use crate::ExperimentConfig;
use crate::learner::how_training_ended;
use crate::prepare::{digest, load, obtain_dataset, short_hex};
use ipp_al::experiment::retraining_seeds;
use ipp_al::seeds::{Stream, derive};
use ipp_al::{
    AlError, ClassLabels, Learner, Pair, Progress, Retrained, StartWeights, TrainingSet,
    optional_cell, write_class_csv,
};
use ipp_core::TrainingEnd;
use ipp_core::fsutil::write_atomic;
use ipp_metrics::curves::{Panel, Series, mean_std, mean_std_columns, percent_pm, plot_curves};
use ipp_seg::{BayesianSegmenter, DropoutVariant, ErfNet, evaluate, pretrain};
use ipp_world::{SplitCounts, SplitFractions};
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Training, validation and test pairs from disjoint bands of the mission world.
pub struct StudyData {
    /// Images asked per split; part of the key of every kept row.
    pub counts: SplitCounts,
    /// Training pairs (image, class-index label) of the 50 % band.
    pub train: Vec<Pair>,
    /// Validation pairs of the 20 % band: early stopping of each training.
    pub val: Vec<Pair>,
    /// Test pairs of the 30 % band: every reported score.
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
/// determines them (configuration, the training data in `data_key`, `settings`),
/// so a rerun after an interruption skips finished networks and never reuses
/// another setting's.
fn once<T: Serialize + DeserializeOwned>(
    dir: &Path,
    name: &str,
    cfg: &ExperimentConfig,
    data_key: &impl Serialize,
    settings: &impl Serialize,
    compute: impl FnOnce() -> Result<Vec<T>, AlError>,
) -> Result<Vec<T>, AlError> {
    let path = kept_path(dir, name, cfg, data_key, settings)?;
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

/// Where [`once`] keeps the rows of `name` computed with these inputs.
fn kept_path(
    dir: &Path,
    name: &str,
    cfg: &ExperimentConfig,
    data_key: &impl Serialize,
    settings: &impl Serialize,
) -> Result<PathBuf, AlError> {
    // What cannot change the rows stays out of the key, as in the cache's keys: the
    // progress switch, the cache folder and the paths of unselected world sources.
    let mut key_cfg = cfg.clone();
    key_cfg.pretraining.training.progress = false;
    key_cfg.cache_dir = PathBuf::new();
    for sim in [
        &mut key_cfg.simulator,
        &mut key_cfg.evaluation.simulator,
        &mut key_cfg.pretraining.simulator,
    ] {
        *sim = sim.selected_source_only();
    }
    Ok(dir.join("partial").join(format!(
        "{name}-{}.json",
        digest(&(key_cfg, data_key, settings))?
    )))
}

/// Part of the kept rows' key of the ablation and the MC-samples study: rows kept
/// before they held the test loss and the training's end are computed again.
const ROWS_WITH_LOSS: &str = "rows with test loss and epochs run";

/// Trains one network of the study from scratch; returns it with how its training ended
/// (kept in its rows: a best epoch at the cap says the network was still improving).
fn train_variant(
    cfg: &ExperimentConfig,
    data: &StudyData,
    variant: DropoutVariant,
    p: f64,
    seed: u64,
    progress: &Progress,
) -> Result<(ErfNet, Retrained), AlError> {
    let mut arch = cfg.network.architecture();
    arch.epistemic_version = variant;
    arch.dropout_prob = p;
    let mut training = cfg.pretraining.training.with_progress(!progress.is_quiet());
    training.seed = seed;
    let (net, report) = pretrain(
        arch,
        &cfg.network.backend().map_err(seg_error)?,
        &data.train,
        &data.val,
        &training,
    )
    .map_err(seg_error)?;
    Ok((net, how_training_ended(std::slice::from_ref(&report))))
}

/// Scores `net` with `samples` MC samples; returns it with the evaluation and ms per image.
fn score(
    net: ErfNet,
    samples: usize,
    mc_batch: usize,
    test: &[Pair],
    seed: u64,
) -> Result<(ErfNet, ipp_seg::Evaluation, f64), AlError> {
    let mut seg = BayesianSegmenter::new(net, samples, mc_batch).map_err(seg_error)?;
    ipp_core::Segmenter::reseed(&mut seg, seed);
    let t = Instant::now();
    let e = evaluate(&mut seg, test, Some(0)).map_err(seg_error)?;
    let ms = t.elapsed().as_secs_f64() * 1e3 / test.len().max(1) as f64;
    Ok((seg.into_net(), e, ms))
}

/// One row of the ablation table.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct AblationRow {
    /// Dropout variant, as `network.epistemic_version` spells it (`standard`, `center`,
    /// `classifier`, `all`).
    pub variant: String,
    /// Dropout probability `p` the network was trained and evaluated with.
    pub dropout_prob: f64,
    /// MC samples at evaluation (1 = the non-Bayesian deterministic pass).
    pub samples: usize,
    /// Test pixel accuracy, class 0 (ignore) left out, in `[0, 1]`.
    pub accuracy: f64,
    /// Test mean IoU over the classes but class 0, in `[0, 1]`.
    pub miou: f64,
    /// Test expected calibration error, in `[0, 1]`.
    pub ece: f64,
    /// Mean uncertainty of the correctly classified test pixels, class 0 left out:
    /// BALD mutual information when `samples > 1` and `p > 0`, else predictive
    /// entropy (nats); `NaN` when there are none.
    pub mean_mi_correct: f64,
    /// The same over the misclassified test pixels.
    pub mean_mi_wrong: f64,
    /// Test loss: mean cross-entropy of the evaluated distribution (nats).
    pub loss: Option<f64>,
    /// How the network's training ended (best epoch, epochs run, whether it
    /// converged).
    #[serde(flatten)]
    pub training: TrainingEnd,
}

/// The columns of `ablation.csv`, [`AblationRow`]'s fields in order.
const ABLATION_COLUMNS: [&str; 12] = [
    "variant",
    "dropout_prob",
    "samples",
    "accuracy",
    "miou",
    "ece",
    "mean_mi_correct",
    "mean_mi_wrong",
    "loss",
    TrainingEnd::COLUMNS[0],
    TrainingEnd::COLUMNS[1],
    TrainingEnd::COLUMNS[2],
];

/// Table I: every variant x p, evaluated with `samples` MC samples; the standard
/// variant is also evaluated with one deterministic pass ("non-Bayesian").
/// Finished networks' rows are kept under `dir/partial/`, so a rerun skips them.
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
        rows.extend(ablation_cell(
            cfg, data, variant, p, case, samples, dir, progress,
        )?);
    }
    Ok(rows)
}

/// One network of [`ablation`]: `case`, its place in the variant x p grid, seeds
/// it, so a cell trained alone (a sweep's job) keeps the rows the whole study reuses.
#[allow(clippy::too_many_arguments)]
pub fn ablation_cell(
    cfg: &ExperimentConfig,
    data: &StudyData,
    variant: DropoutVariant,
    p: f64,
    case: usize,
    samples: usize,
    dir: &Path,
    progress: &Progress,
) -> Result<Vec<AblationRow>, AlError> {
    let name = variant.name();
    let (kept_name, settings) = ablation_key(variant, p, case, samples);
    once(dir, &kept_name, cfg, &data.counts, &settings, || {
        progress.message(&format!("ablation: training {name} p = {p}"));
        let seed = derive(cfg.seed, Stream::Training, case, 0);
        let (net, trained) = train_variant(cfg, data, variant, p, seed, progress)?;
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
                variant: name.to_owned(),
                dropout_prob: p,
                samples: t,
                accuracy: e.report.accuracy,
                miou: e.report.miou,
                ece: e.report.ece,
                mean_mi_correct: e.mean_uncertainty_correct,
                mean_mi_wrong: e.mean_uncertainty_wrong,
                loss: e.report.loss,
                training: trained.end,
            });
        }
        Ok(out)
    })
}

/// The name and settings an ablation cell's rows are kept under.
fn ablation_key(
    variant: DropoutVariant,
    p: f64,
    case: usize,
    samples: usize,
) -> (String, impl Serialize) {
    let name = variant.name();
    (
        format!("ablation-{name}-p{p}"),
        (name, p, samples, case, ROWS_WITH_LOSS),
    )
}

/// Whether [`ablation_cell`]'s rows for these inputs are kept under `dir`: a cell
/// finished by a version whose rows differ counts as not done.
pub fn ablation_cell_kept(
    cfg: &ExperimentConfig,
    counts: &SplitCounts,
    variant: DropoutVariant,
    p: f64,
    case: usize,
    samples: usize,
    dir: &Path,
) -> Result<bool, AlError> {
    let (name, settings) = ablation_key(variant, p, case, samples);
    Ok(kept_path(dir, &name, cfg, counts, &settings)?.is_file())
}

/// Writes `ablation.md` and `ablation.csv`; returns the Markdown table.
pub fn write_ablation(dir: &Path, rows: &[AblationRow]) -> Result<String, AlError> {
    let mut md = String::from(
        "| variant | p | T | accuracy [%] | mIoU [%] | ECE [%] | test loss | mean uncertainty right / wrong | best epoch / run |\n|---|---|---|---|---|---|---|---|---|\n",
    );
    for r in rows {
        let _ = writeln!(
            md,
            "| {}{} | {} | {} | {:.2} | {:.2} | {:.2} | {} | {:.4} / {:.4} | {} |",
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
            r.loss.map_or("-".into(), |l| format!("{l:.4}")),
            r.mean_mi_correct,
            r.mean_mi_wrong,
            r.training.kept_of_run(),
        );
    }
    write_csv(&dir.join("ablation.csv"), &ABLATION_COLUMNS, rows)?;
    let path = dir.join("ablation.md");
    write_atomic(&path, |w| w.write_all(md.as_bytes())).map_err(|e| AlError::io(&path, e))?;
    Ok(md)
}

/// Writes `rows` as CSV with the columns `header`, in that order. Each row is taken
/// as the JSON object it serialises to (the csv crate cannot write the flattened
/// [`TrainingEnd`]); a row whose fields are not exactly the header's is an error, so a
/// column cannot go missing or slip in unnoticed.
fn write_csv<T: Serialize>(path: &Path, header: &[&str], rows: &[T]) -> Result<(), AlError> {
    use serde_json::Value;
    let other = |text: String| std::io::Error::other(text);
    let cells = |row: &T| -> std::io::Result<Vec<String>> {
        let Value::Object(fields) = serde_json::to_value(row)? else {
            return Err(other("a CSV row must be a struct".into()));
        };
        if fields.len() != header.len() {
            let names: Vec<_> = fields.keys().collect();
            return Err(other(format!(
                "a row has the fields {names:?}, the header the columns {header:?}"
            )));
        }
        let cell = |name: &&str| match fields.get(*name) {
            Some(Value::Null) => Ok(String::new()),
            Some(Value::String(s)) => Ok(s.clone()),
            Some(v @ (Value::Number(_) | Value::Bool(_))) => Ok(v.to_string()),
            _ => Err(other(format!("a row has no scalar field `{name}`"))),
        };
        header.iter().map(cell).collect()
    };
    write_atomic(path, |w| {
        let mut out = csv::Writer::from_writer(w);
        out.write_record(header)?;
        for r in rows {
            out.write_record(cells(r)?)?;
        }
        out.flush()
    })
    .map_err(|e| AlError::io(path, e))
}

/// One evaluation of the MC-samples study.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct SamplesRow {
    /// `bayesian-all`, or `non-bayesian`: the same network's deterministic pass (its
    /// numbers repeat for every T).
    pub model: String,
    /// The training seed (one network per seed).
    pub seed: u64,
    /// MC samples `T` of this evaluation.
    pub samples: usize,
    /// Test mean IoU over the classes but class 0, in `[0, 1]`.
    pub miou: f64,
    /// Test expected calibration error, in `[0, 1]`.
    pub ece: f64,
    /// Test loss: mean cross-entropy of the evaluated distribution (nats).
    pub loss: Option<f64>,
    /// Wall time of the test evaluation per image, milliseconds (this machine).
    pub ms_per_image: f64,
    /// How the seed's training ended, the same for every row of a seed.
    #[serde(flatten)]
    pub training: TrainingEnd,
}

/// The columns of `mc_samples.csv`, [`SamplesRow`]'s fields in order.
const SAMPLES_COLUMNS: [&str; 10] = [
    "model",
    "seed",
    "samples",
    "miou",
    "ece",
    "loss",
    "ms_per_image",
    TrainingEnd::COLUMNS[0],
    TrainingEnd::COLUMNS[1],
    TrainingEnd::COLUMNS[2],
];

/// Fig. 5: per seed, trains the Bayesian "all" network (p = `network.dropout_prob`)
/// and evaluates it for every T, and once more with one deterministic pass (T = 1,
/// dropout off): the paper's non-Bayesian baseline is the same network without MC
/// sampling, not another dropout variant. Finished seeds' rows are kept under `dir`.
pub fn mc_samples(
    cfg: &ExperimentConfig,
    data: &StudyData,
    seeds: &[u64],
    samples: &[usize],
    dir: &Path,
    progress: &Progress,
) -> Result<Vec<SamplesRow>, AlError> {
    let mut rows = Vec::new();
    for &seed in seeds {
        rows.extend(mc_samples_seed(cfg, data, seed, samples, dir, progress)?);
    }
    Ok(rows)
}

/// One training seed of [`mc_samples`], its rows kept under `dir`.
pub fn mc_samples_seed(
    cfg: &ExperimentConfig,
    data: &StudyData,
    seed: u64,
    samples: &[usize],
    dir: &Path,
    progress: &Progress,
) -> Result<Vec<SamplesRow>, AlError> {
    let p = cfg.network.dropout_prob;
    let (name, settings) = mc_samples_key(seed, samples);
    once(dir, &name, cfg, &data.counts, &settings, || {
        progress.message(&format!("MC samples: training seed {seed}"));
        let (mut net, trained) = train_variant(
            cfg,
            data,
            DropoutVariant::All,
            p,
            derive(seed, Stream::Training, 0, 0),
            progress,
        )?;
        let row = |model: &str, t: usize, e: &ipp_seg::Evaluation, ms: f64| SamplesRow {
            model: model.into(),
            seed,
            samples: t,
            miou: e.report.miou,
            ece: e.report.ece,
            loss: e.report.loss,
            ms_per_image: ms,
            training: trained.end,
        };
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
            out.push(row("bayesian-all", t, &e, ms));
        }
        let (_, e, ms) = score(net, 1, cfg.network.mc_batch_size, &data.test, 0)?;
        out.extend(samples.iter().map(|&t| row("non-bayesian", t, &e, ms)));
        Ok(out)
    })
}

/// The name and settings an MC-samples seed's rows are kept under. The baseline's
/// definition is part of the key: rows computed with an earlier baseline (a separately
/// trained standard network) are not reused.
fn mc_samples_key(seed: u64, samples: &[usize]) -> (String, impl Serialize + '_) {
    (
        format!("mc-samples-seed{seed}"),
        (
            seed,
            samples,
            "non-bayesian: all network, T = 1",
            ROWS_WITH_LOSS,
        ),
    )
}

/// Whether [`mc_samples_seed`]'s rows for these inputs are kept under `dir`.
pub fn mc_samples_seed_kept(
    cfg: &ExperimentConfig,
    counts: &SplitCounts,
    seed: u64,
    samples: &[usize],
    dir: &Path,
) -> Result<bool, AlError> {
    let (name, settings) = mc_samples_key(seed, samples);
    Ok(kept_path(dir, &name, cfg, counts, &settings)?.is_file())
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
    let mut md = String::from(
        "| model | T | mIoU [%] | ECE [%] | test loss | ms per image |\n|---|---|---|---|---|---|\n",
    );
    for m in &models {
        for &t in &ts {
            let (mi, ms) = stat(m, t, |r| r.miou);
            let (ece, es) = stat(m, t, |r| r.ece);
            let (loss, ls) = stat(m, t, |r| r.loss.unwrap_or(f64::NAN));
            let (time, _) = stat(m, t, |r| r.ms_per_image);
            let _ = writeln!(
                md,
                "| {m} | {t} | {:.2} ± {:.2} | {:.2} ± {:.2} | {loss:.4} ± {ls:.4} | {time:.1} |",
                100.0 * mi,
                100.0 * ms,
                100.0 * ece,
                100.0 * es
            );
        }
    }
    write_csv(&dir.join("mc_samples.csv"), &SAMPLES_COLUMNS, rows)?;
    let path = dir.join("mc_samples.md");
    write_atomic(&path, |w| w.write_all(md.as_bytes())).map_err(|e| AlError::io(&path, e))?;
    Ok(md)
}

/// One retraining of the noise-floor study: the fixed labelled set retrained as
/// after mission 0 of a run with this seed, then scored on the test set.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct RetrainRow {
    /// The run seed the retraining's training and evaluation seeds derive from.
    pub seed: u64,
    /// Size of the fixed labelled set.
    pub labelled_images: usize,
    /// How the retraining ended (best epoch, epochs run, whether it converged).
    #[serde(flatten)]
    pub training: TrainingEnd,
    /// Test mean IoU over the classes but the ignore class, in `[0, 1]`.
    pub miou: f64,
    /// Test pixel accuracy without the ignore class, in `[0, 1]`.
    pub accuracy: f64,
    /// Test expected calibration error, in `[0, 1]`.
    pub ece: f64,
    /// Test loss: mean cross-entropy (nats), when the evaluation computed it.
    pub loss: Option<f64>,
    /// Test IoU per class, indexed like the palette (the ignore class included).
    pub per_class_iou: Vec<f64>,
}

/// Short digest of the pixels of `pairs`: kept rows belong to this very labelled set.
fn pairs_digest(pairs: &[Pair]) -> String {
    let mut hash = Sha256::new();
    for (image, label) in pairs {
        hash.update(image.width().to_le_bytes());
        hash.update(image.height().to_le_bytes());
        hash.update(image.as_raw());
        hash.update(label.as_raw());
    }
    short_hex(&hash.finalize())
}

/// The retraining noise floor: retrains `pairs` once per seed from the learner's
/// pretrained weights, exactly as the active-learning loop does after mission 0 of a
/// run with that seed (same [`Learner`], same training and evaluation seeds), and
/// scores each retraining on the learner's test set. Differences between planners
/// smaller than the spread of these rows are retraining noise, not planning.
/// Finished seeds' rows are kept under `dir/partial/`, so a rerun skips them.
pub fn retrain_noise(
    cfg: &ExperimentConfig,
    learner: &mut dyn Learner,
    pairs: &[Pair],
    seeds: &[u64],
    dir: &Path,
    progress: &Progress,
) -> Result<Vec<RetrainRow>, AlError> {
    // A progress bar does not change a result.
    let mut key_cfg = cfg.clone();
    key_cfg.training.progress = false;
    let data_key = (pairs.len(), pairs_digest(pairs));
    let mut rows = Vec::new();
    for &seed in seeds {
        rows.extend(once(
            dir,
            &format!("retrain-noise-seed{seed}"),
            &key_cfg,
            &data_key,
            &seed,
            || {
                progress.message(&format!(
                    "retraining on {} labelled images, seed {seed}",
                    pairs.len()
                ));
                let (train_seed, eval_seed) = retraining_seeds(seed, 0);
                let retrained =
                    learner.retrain(TrainingSet::labelled(pairs), train_seed, StartWeights::Pretrained)?;
                let r = learner.evaluate(eval_seed)?.ok_or_else(|| {
                    AlError::Learner(
                        "the retraining-noise study scores every retraining: it needs a test set (evaluation.enabled: true)".into(),
                    )
                })?;
                Ok(vec![RetrainRow {
                    seed,
                    labelled_images: pairs.len(),
                    training: retrained.end,
                    miou: r.miou,
                    accuracy: r.accuracy,
                    ece: r.ece,
                    loss: r.loss,
                    per_class_iou: r.per_class_iou,
                }])
            },
        )?);
    }
    Ok(rows)
}

/// Writes `retrain_noise.md`, `.csv` and `.json` (mean ± std over seeds and every
/// seed's row); returns the Markdown.
pub fn write_retrain_noise(
    dir: &Path,
    rows: &[RetrainRow],
    classes: &ClassLabels,
) -> Result<String, AlError> {
    let stat = |f: fn(&RetrainRow) -> Option<f64>| {
        mean_std(&rows.iter().filter_map(f).collect::<Vec<_>>())
    };
    let (miou, accuracy, ece, loss) = (
        stat(|r| Some(r.miou)),
        stat(|r| Some(r.accuracy)),
        stat(|r| Some(r.ece)),
        stat(|r| r.loss),
    );
    let ious: Vec<&[f64]> = rows.iter().map(|r| r.per_class_iou.as_slice()).collect();
    let per_class = mean_std_columns(&ious);
    let columns = classes.columns(per_class.len());
    let labelled = rows.first().map_or(0, |r| r.labelled_images);

    let mut md = format!(
        "Retraining noise floor: one labelled set of {labelled} images retrained {} times from \
         the pretrained network, as after a mission (same schedule, weight decay and \
         evaluation as the active-learning loop), with different seeds. Mean ± population \
         std over seeds; a planner difference in `ipp compare` within this spread is not a \
         planning effect.\n\n| metric | mean ± std |\n|---|---|\n| test mIoU [%] | {} |\n\
         | accuracy [%] | {} |\n| ECE [%] | {} |\n| test loss [nats] | {} |\n",
        rows.len(),
        percent_pm(miou),
        percent_pm(accuracy),
        percent_pm(ece),
        if loss.0.is_finite() {
            format!("{:.4} ± {:.4}", loss.0, loss.1)
        } else {
            "-".into()
        },
    );
    for (c, name) in &columns {
        let _ = writeln!(md, "| IoU {name} [%] | {} |", percent_pm(per_class[*c]));
    }
    let _ = writeln!(
        md,
        "\n| seed | best epoch / run | stopped by | mIoU [%] | accuracy [%] | ECE [%] | loss |{}\n|---|---|---|---|---|---|---|{}",
        columns
            .iter()
            .map(|(_, name)| format!(" {name} |"))
            .collect::<String>(),
        "---|".repeat(columns.len())
    );
    for r in rows {
        let cells: String = columns
            .iter()
            .map(|&(c, _)| {
                let iou = r.per_class_iou.get(c);
                format!(
                    " {} |",
                    iou.map_or("-".into(), |v| format!("{:.2}", 100.0 * v))
                )
            })
            .collect();
        let _ = writeln!(
            md,
            "| {} | {} / {} | {} | {:.2} | {:.2} | {:.2} | {} |{cells}",
            r.seed,
            r.training.best_epoch,
            r.training.epochs_run,
            if r.training.stopped_on_plateau {
                "plateau"
            } else {
                "cap"
            },
            100.0 * r.miou,
            100.0 * r.accuracy,
            100.0 * r.ece,
            r.loss.map_or("-".into(), |l| format!("{l:.4}")),
        );
    }

    let csv_rows: Vec<_> = rows
        .iter()
        .map(|r| {
            let fixed = vec![
                r.seed.to_string(),
                r.labelled_images.to_string(),
                r.training.best_epoch.to_string(),
                r.training.epochs_run.to_string(),
                r.training.stopped_on_plateau.to_string(),
                r.miou.to_string(),
                r.accuracy.to_string(),
                r.ece.to_string(),
                optional_cell(r.loss),
            ];
            (fixed, r.per_class_iou.clone())
        })
        .collect();
    write_class_csv(
        &dir.join("retrain_noise.csv"),
        &[
            "seed",
            "labelled_images",
            TrainingEnd::COLUMNS[0],
            TrainingEnd::COLUMNS[1],
            TrainingEnd::COLUMNS[2],
            "miou",
            "accuracy",
            "ece",
            "loss",
        ],
        &csv_rows,
    )?;
    let doc = serde_json::json!({
        "labelled_images": labelled,
        "seeds": rows.len(),
        "miou": miou,
        "accuracy": accuracy,
        "ece": ece,
        "loss": loss,
        "per_class_iou": per_class,
        "rows": rows,
    });
    let path = dir.join("retrain_noise.json");
    write_atomic(&path, |w| {
        serde_json::to_writer_pretty(w, &doc).map_err(std::io::Error::other)
    })
    .map_err(|e| AlError::io(&path, e))?;
    let path = dir.join("retrain_noise.md");
    let page = format!("# Retraining noise\n\n{md}");
    write_atomic(&path, |w| w.write_all(page.as_bytes())).map_err(|e| AlError::io(&path, e))?;
    Ok(md)
}

#[cfg(test)]
mod tests {
    use super::*;
    use ipp_metrics::{Evaluator, SegmentationReport};

    /// A learner whose test mIoU is set by the seed it was last retrained with.
    struct SeededLearner {
        trained_with: Option<u64>,
        retrainings: usize,
    }

    impl ipp_core::Segmenter for SeededLearner {
        fn num_classes(&self) -> usize {
            3
        }

        fn segment(
            &mut self,
            _: &image::RgbImage,
        ) -> Result<ipp_core::Prediction, ipp_core::SegmentError> {
            unreachable!("the study never flies a mission")
        }
    }

    impl Learner for SeededLearner {
        fn segmenter(&mut self) -> &mut dyn ipp_core::Segmenter {
            self
        }

        fn retrain(
            &mut self,
            _: TrainingSet<'_>,
            seed: u64,
            _: StartWeights<'_>,
        ) -> Result<Retrained, AlError> {
            self.trained_with = Some(seed);
            self.retrainings += 1;
            Ok(Retrained {
                end: TrainingEnd {
                    best_epoch: 3,
                    epochs_run: 5,
                    stopped_on_plateau: true,
                },
                ..Retrained::default()
            })
        }

        fn evaluate(&mut self, _: u64) -> Result<Option<SegmentationReport>, AlError> {
            // Pixel 0 (class 1) right when the training seed is even, pixel 1 (class 2)
            // always right: mIoU 1 or 1/4 ((0 + 1/2) / 2).
            let good = self.trained_with.expect("retrained first") & 1 == 0;
            let probs = ndarray::Array3::from_shape_fn((3, 1, 2), |(k, _, x)| match (x, k, good) {
                (0, 1, true) | (0, 2, false) | (1, 2, _) => 1.0f32,
                _ => 0.0,
            });
            let mut eval = Evaluator::new(3)?;
            eval.add(probs.view(), ndarray::arr2(&[[1u8, 2]]).view())?;
            Ok(Some(eval.report(None)?))
        }

        fn keep_pretrained(&mut self, _: &Path) -> Result<(), AlError> {
            unreachable!("the study runs no experiment")
        }

        fn save(&self, _: &Path) -> Result<(), AlError> {
            Ok(())
        }

        fn load(&mut self, _: &Path) -> Result<(), AlError> {
            Ok(())
        }

        fn describe(&self) -> String {
            "a learner scored by its training seed".into()
        }

        fn ignore_class(&self) -> Option<u8> {
            Some(0)
        }

        fn precision(&self) -> String {
            "none".into()
        }
    }

    #[test]
    fn study_rows_write_their_columns_and_older_kept_rows_still_read() {
        let row = SamplesRow {
            model: "bayesian-all".into(),
            seed: 3,
            samples: 10,
            miou: 0.5,
            ece: 0.25,
            loss: None,
            ms_per_image: 1.5,
            training: TrainingEnd {
                best_epoch: 7,
                epochs_run: 9,
                stopped_on_plateau: true,
            },
        };
        let tmp = tempfile::tempdir().unwrap();
        let path = tmp.path().join("rows.csv");
        write_csv(&path, &SAMPLES_COLUMNS, std::slice::from_ref(&row)).unwrap();
        assert_eq!(
            std::fs::read_to_string(&path).unwrap(),
            "model,seed,samples,miou,ece,loss,ms_per_image,best_epoch,epochs_run,stopped_on_plateau\n\
             bayesian-all,3,10,0.5,0.25,,1.5,7,9,true\n"
        );
        // A header that does not name every field is refused, not written short.
        assert!(write_csv(&path, &SAMPLES_COLUMNS[..9], std::slice::from_ref(&row)).is_err());
        // Rows kept before the plateau flag was recorded read with it off.
        let kept = r#"[{"model":"bayesian-all","seed":3,"samples":10,"miou":0.5,"ece":0.25,
            "loss":null,"ms_per_image":1.5,"best_epoch":7,"epochs_run":9}]"#;
        let back: Vec<SamplesRow> = serde_json::from_str(kept).unwrap();
        assert!(!back[0].training.stopped_on_plateau);
        assert_eq!(back[0].training.best_epoch, 7);
    }

    #[test]
    fn retrain_noise_keeps_each_seed_and_summarises() {
        let cfg = ExperimentConfig::demo().unwrap();
        let pairs = vec![(
            image::RgbImage::new(8, 8),
            image::GrayImage::from_pixel(8, 8, image::Luma([1])),
        )];
        let tmp = tempfile::tempdir().unwrap();
        let progress = Progress::new(true);
        let mut learner = SeededLearner {
            trained_with: None,
            retrainings: 0,
        };
        // Seeds whose derived training seeds differ in parity, so the rows differ.
        let seeds: Vec<u64> = (0..20)
            .filter(|&s| retraining_seeds(s, 0).0 & 1 == 0)
            .take(1)
            .chain(
                (0..20)
                    .filter(|&s| retraining_seeds(s, 0).0 & 1 == 1)
                    .take(1),
            )
            .collect();
        assert_eq!(seeds.len(), 2);
        let rows =
            retrain_noise(&cfg, &mut learner, &pairs, &seeds, tmp.path(), &progress).unwrap();
        assert_eq!(learner.retrainings, 2);
        assert_eq!((rows[0].miou, rows[1].miou), (1.0, 0.25));
        assert_eq!(rows[1].per_class_iou, vec![0.0, 0.0, 0.5]);
        assert_eq!(rows[0].labelled_images, 1);

        // Rerun: every seed's row is kept, nothing is retrained.
        let again =
            retrain_noise(&cfg, &mut learner, &pairs, &seeds, tmp.path(), &progress).unwrap();
        assert_eq!((again, learner.retrainings), (rows.clone(), 2));
        // Another labelled set is another study.
        let other = vec![(pairs[0].0.clone(), image::GrayImage::new(8, 8))];
        retrain_noise(
            &cfg,
            &mut learner,
            &other,
            &seeds[..1],
            tmp.path(),
            &progress,
        )
        .unwrap();
        assert_eq!(learner.retrainings, 3);

        let classes = ClassLabels {
            names: vec!["ignore".into(), "road".into(), "roof".into()],
            ignore_index: Some(0),
        };
        let md = write_retrain_noise(tmp.path(), &rows, &classes).unwrap();
        // mIoU 1 and .25: mean .625, std .375.
        assert!(md.contains("| test mIoU [%] | 62.50 ± 37.50 |"), "{md}");
        assert!(md.contains("| IoU roof [%] | 75.00 ± 25.00 |"), "{md}");
        assert!(!md.contains("IoU ignore"), "{md}");
        let csv = std::fs::read_to_string(tmp.path().join("retrain_noise.csv")).unwrap();
        assert_eq!(csv.lines().count(), 1 + 2);
        let json: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(tmp.path().join("retrain_noise.json")).unwrap(),
        )
        .unwrap();
        assert_eq!(json["miou"][1], 0.375);
        assert_eq!(json["rows"].as_array().unwrap().len(), 2);
        assert!(tmp.path().join("retrain_noise.md").is_file());
    }
}
