//! `ipp compare`: the same experiment for several planners and seeds, then one
//! plot of mIoU and accuracy against labelled images (mean ± std over seeds, one
//! line per planner; mIoU against labelled pixels too where every run records them),
//! the labels each planner needs to reach a target mIoU (by
//! default the coverage planner's final mIoU, as the paper reads its Fig. 6), the
//! area under each learning curve, the final per-class IoU, and a paired
//! comparison of every planner with the lawnmower over the same seeds.
//!
//! **AUC.** Runs end at different label counts (each planner collects as many
//! images as its budget allows), so the area is taken over a range common to all
//! runs of the comparison: with L = the smallest final labelled-image count of any
//! run (or the L asked for in [`CompareOptions::auc_labels`]; a run that ends before it
//! has no AUC), AUC = (1/L) ∫₀ᴸ mIoU(n) dn, integrated over the (labelled images, mIoU)
//! evaluations by the trapezoid rule, the curve interpolated linearly at L. It
//! reads as "mean mIoU over the first L labels", in the units of mIoU. The
//! **paired** comparison takes, per seed, AUC(planner) - AUC(lawnmower), then the
//! mean ± std of these differences and the number of seeds the planner wins: the
//! seed fixes the retraining's randomness for both, so pairing removes part of it.
//! Every ± is the population standard deviation over seeds.
//!
//! **Fair ranges.** The AUC from 0 rewards retraining sooner: a planner whose first
//! mission collects 74 images has no point before 74 labels, so its area there is a
//! straight line up from the pretrained score, while one with 33 images per mission
//! is measured at 33. The comparison therefore also reports the AUC over [F, L], F =
//! the largest first-mission label count of the compared runs
//! ([`CompareOptions::auc_from`]), where every run has measured points, and the mIoU
//! of each planner at equal label counts in that range (F, the middle, L). Claims
//! about data efficiency rest on those two; the AUC from 0 adds how early the first
//! retraining comes.
//!
//! **Cost axis.** "Labels" count labelled images by default. Under sparse labels a
//! run labels a few pixels of each image, so runs are fairly compared by labelled
//! pixels instead: with [`CostAxis::Pixels`] in [`CompareOptions::axis`] every
//! quantity above (L, F, the AUCs, labels to reach, the equal label counts) is read
//! against labelled pixels, and a run whose journal predates their record is an error.

use crate::SweepError;
use ipp_al::{ClassLabels, CurvePoint, optional_cell, write_class_csv};
use ipp_core::fsutil::write_atomic;
use ipp_metrics::curves::{Panel, Series, mean_std, mean_std_columns, percent_pm, plot_curves};
use ipp_plan::PlannerKind;
use serde::Serialize;
use std::fmt::{self, Write as _};
use std::path::Path;

/// The labelling cost a comparison reads its learning curves against.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum CostAxis {
    /// Labelled images, as the paper counts labels.
    #[default]
    Images,
    /// Labelled pixels: the fair cost under sparse labels, where a run labels only a few
    /// pixels of each image.
    Pixels,
}

impl CostAxis {
    /// Every axis, in the order a command line lists them.
    pub const ALL: [Self; 2] = [Self::Images, Self::Pixels];

    /// Its name on a command line and in `compare.json`: `images` or `pixels`.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::Images => "images",
            Self::Pixels => "pixels",
        }
    }

    /// What it counts, in headings and plot axes: `labelled images` or `labelled pixels`.
    #[must_use]
    pub fn caption(self) -> &'static str {
        match self {
            Self::Images => "labelled images",
            Self::Pixels => "labelled pixels",
        }
    }

    /// The unit of the tables' headings: `labels` (images, as the paper's tables say) or
    /// `pixels`.
    fn unit(self) -> &'static str {
        match self {
            Self::Images => "labels",
            Self::Pixels => "pixels",
        }
    }

    /// The labelling cost behind `point` on this axis; `None` for pixels in a journal
    /// written before they were recorded.
    #[must_use]
    pub fn cost(self, point: &CurvePoint) -> Option<f64> {
        match self {
            Self::Images => Some(point.labelled_images as f64),
            Self::Pixels => point.labelled_pixels.map(|n| n as f64),
        }
    }
}

impl fmt::Display for CostAxis {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// One seed's learning curve.
#[derive(Debug, Clone)]
pub struct SeedCurve {
    /// The run's seed; runs of different planners with the same seed are paired.
    pub seed: u64,
    /// The run's evaluations in order: the pretrained network, then one per mission.
    pub curve: Vec<CurvePoint>,
}

/// One planner's curves over seeds.
#[derive(Debug, Clone)]
pub struct PlannerRuns {
    /// The planner arm's canonical name; the runs named `lawnmower` are the baseline
    /// of the paired comparison.
    pub planner: String,
    /// One curve per seed; each needs as many evaluations as the longest curve of the
    /// comparison.
    pub runs: Vec<SeedCurve>,
}

/// What the tables of [`write_comparison`] show besides the runs.
#[derive(Debug, Clone, Default)]
pub struct CompareOptions {
    /// What "labels" count: L, F, the AUCs and "labels to reach" are on this axis.
    pub axis: CostAxis,
    /// Target mIoU (fraction) for "labels to reach"; `None`: the lawnmower's final mIoU.
    pub target: Option<f64>,
    /// The AUC's range L on the axis; `None`: the smallest final count of any run. Runs
    /// that end before L have no AUC (a planner that collects few images is then left
    /// out of the AUC columns instead of shortening them for all).
    pub auc_labels: Option<f64>,
    /// Start F of the second AUC's range [F, L] on the axis; `None`: the largest
    /// first-mission count of any run.
    pub auc_from: Option<f64>,
    /// Columns of the per-class table.
    pub classes: ClassLabels,
}

/// Mean ± std over seeds at each evaluation (pretrained, after mission 0, 1, ...).
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct AggregatePoint {
    /// The evaluation's place in the curve: 0 for the pretrained network, `m + 1`
    /// after mission `m`.
    pub evaluation: usize,
    /// Labelled images behind the evaluated network, (mean, std).
    pub labelled_images: (f64, f64),
    /// Their labelled pixels, (mean, std); `None` unless every seed's evaluation records
    /// them.
    pub labelled_pixels: Option<(f64, f64)>,
    /// Test mIoU, a fraction, (mean, std).
    pub miou: (f64, f64),
    /// Test pixel accuracy, a fraction, (mean, std).
    pub accuracy: (f64, f64),
    /// Test expected calibration error, (mean, std).
    pub ece: (f64, f64),
}

impl AggregatePoint {
    /// The labelling cost on `axis`, (mean, std); `None` for pixels unless every seed
    /// records them.
    #[must_use]
    pub fn cost(&self, axis: CostAxis) -> Option<(f64, f64)> {
        match axis {
            CostAxis::Images => Some(self.labelled_images),
            CostAxis::Pixels => self.labelled_pixels,
        }
    }
}

/// Every run of the comparison with its planner.
fn each_run(planners: &[PlannerRuns]) -> impl Iterator<Item = (&PlannerRuns, &SeedCurve)> {
    planners
        .iter()
        .flat_map(|p| p.runs.iter().map(move |r| (p, r)))
}

/// Every run of a comparison flies the same missions, so a curve shorter than the
/// longest is an unfinished run: an error naming it rather than a mean silently cut
/// to the shortest seed. A curve needs at least one evaluation.
fn check_complete(planners: &[PlannerRuns]) -> Result<(), SweepError> {
    let expected = each_run(planners)
        .map(|(_, r)| r.curve.len())
        .max()
        .unwrap_or(0)
        .max(1);
    match each_run(planners).find(|(_, r)| r.curve.len() != expected) {
        Some((p, r)) => Err(SweepError::IncompleteRun {
            planner: p.planner.clone(),
            seed: r.seed,
            evaluations: r.curve.len(),
            expected,
        }),
        None => Ok(()),
    }
}

/// Every evaluation needs its cost on `axis`: a run journaled before pixel counts
/// were recorded is an error naming it, not a curve that silently loses points.
fn check_costs(planners: &[PlannerRuns], axis: CostAxis) -> Result<(), SweepError> {
    let lacking = |r: &SeedCurve| r.curve.iter().any(|p| axis.cost(p).is_none());
    match each_run(planners).find(|(_, r)| lacking(r)) {
        Some((p, r)) => Err(SweepError::NoPixelCounts {
            planner: p.planner.clone(),
            seed: r.seed,
        }),
        None => Ok(()),
    }
}

/// Mean ± std over seeds at each evaluation; a seed with fewer evaluations than
/// the others is a [`SweepError::IncompleteRun`].
pub fn aggregate(runs: &PlannerRuns) -> Result<Vec<AggregatePoint>, SweepError> {
    check_complete(std::slice::from_ref(runs))?;
    let n = runs.runs.first().map_or(0, |r| r.curve.len());
    Ok((0..n)
        .map(|i| {
            let stat = |f: fn(&CurvePoint) -> f64| {
                mean_std(&runs.runs.iter().map(|r| f(&r.curve[i])).collect::<Vec<_>>())
            };
            let pixels: Option<Vec<f64>> = runs
                .runs
                .iter()
                .map(|r| CostAxis::Pixels.cost(&r.curve[i]))
                .collect();
            AggregatePoint {
                evaluation: i,
                labelled_images: stat(|p| p.labelled_images as f64),
                labelled_pixels: pixels.map(|p| mean_std(&p)),
                miou: stat(|p| p.miou),
                accuracy: stat(|p| p.accuracy),
                ece: stat(|p| p.ece),
            }
        })
        .collect())
}

/// The cost on `axis` at which the mean mIoU curve first reaches `target` (linear
/// interpolation between evaluations); `None` if it never does, or if the curve lacks
/// the axis's costs.
#[must_use]
pub fn labels_to_reach(curve: &[AggregatePoint], axis: CostAxis, target: f64) -> Option<f64> {
    let xy: Vec<(f64, f64)> = curve
        .iter()
        .map(|p| Some((p.cost(axis)?.0, p.miou.0)))
        .collect::<Option<_>>()?;
    let &(x_first, y_first) = xy.first()?;
    if y_first >= target {
        return Some(x_first);
    }
    xy.windows(2).find_map(|w| {
        let ((x0, y0), (x1, y1)) = (w[0], w[1]);
        (y1 >= target).then(|| x0 + (target - y0) / (y1 - y0) * (x1 - x0))
    })
}

/// (cost on `axis`, mIoU) of each evaluation; `None` if one lacks its cost.
fn polyline(curve: &[CurvePoint], axis: CostAxis) -> Option<Vec<(f64, f64)>> {
    curve
        .iter()
        .map(|p| Some((axis.cost(p)?, p.miou)))
        .collect()
}

/// Mean mIoU over the first `labels` of the cost on `axis`: [`auc_between`] from 0 to
/// `labels`. `None` unless the curve starts at 0 (the pretrained network), reaches
/// `labels`, and `labels` is positive.
#[must_use]
pub fn auc(curve: &[CurvePoint], axis: CostAxis, labels: f64) -> Option<f64> {
    auc_between(curve, axis, 0.0, labels)
}

/// Mean mIoU from `from` to `to` of the cost on `axis`: the trapezoid-rule area under
/// (cost, mIoU), the curve interpolated linearly at both ends, divided by `to - from`.
/// `None` unless `from < to` and the curve's evaluations, all with their cost, cover the
/// range.
#[must_use]
pub fn auc_between(curve: &[CurvePoint], axis: CostAxis, from: f64, to: f64) -> Option<f64> {
    let xy = polyline(curve, axis)?;
    let (&(x_first, _), &(x_last, _)) = (xy.first()?, xy.last()?);
    if from >= to || x_first > from || x_last < to {
        return None;
    }
    let mut area = 0.0;
    for w in xy.windows(2) {
        let ((x0, y0), (x1, y1)) = (w[0], w[1]);
        let (a, b) = (x0.max(from), x1.min(to));
        if b <= a {
            continue;
        }
        // x0 <= a < b <= x1 here, so the segment has positive width.
        let at = |x: f64| y0 + (y1 - y0) * (x - x0) / (x1 - x0);
        area += 0.5 * (at(a) + at(b)) * (b - a);
    }
    Some(area / (to - from))
}

/// The curve's mIoU at `labels` of the cost on `axis`, interpolated linearly between
/// evaluations; `None` outside the evaluated range or if the curve lacks the costs.
#[must_use]
pub fn miou_at(curve: &[CurvePoint], axis: CostAxis, labels: f64) -> Option<f64> {
    let xy = polyline(curve, axis)?;
    let (&(x_first, y_first), &(x_last, _)) = (xy.first()?, xy.last()?);
    if labels < x_first || labels > x_last {
        return None;
    }
    xy.windows(2)
        .find_map(|w| {
            let ((x0, y0), (x1, y1)) = (w[0], w[1]);
            (labels >= x0 && labels <= x1 && x1 > x0)
                .then(|| y0 + (y1 - y0) * (labels - x0) / (x1 - x0))
        })
        .or_else(|| (labels == x_first).then_some(y_first))
}

/// The end of one run, as a row of `compare.csv`.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct RunSummary {
    /// The run's seed.
    pub seed: u64,
    /// Labelled images behind the run's last evaluation.
    pub final_labelled_images: usize,
    /// Their labelled pixels; `None` in a journal written before they were recorded.
    pub final_labelled_pixels: Option<u64>,
    /// Test mIoU (fraction) of the run's last evaluation.
    pub final_miou: f64,
    /// See [`auc`]; `None` where it is undefined.
    pub auc: Option<f64>,
    /// [`auc_between`] F and L (see [`CompareOptions::auc_from`]).
    pub auc_from: Option<f64>,
    /// Test IoU per class of the run's last evaluation, indexed by class.
    pub per_class_iou: Vec<f64>,
}

impl RunSummary {
    /// The labelling cost behind the run's last evaluation on `axis`.
    #[must_use]
    pub fn final_cost(&self, axis: CostAxis) -> Option<f64> {
        match axis {
            CostAxis::Images => Some(self.final_labelled_images as f64),
            CostAxis::Pixels => self.final_labelled_pixels.map(|n| n as f64),
        }
    }
}

/// Per seed AUC(planner) - AUC(baseline) over the seeds both have, with their mean,
/// std and the number of seeds where the planner is better.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct PairedAuc {
    /// The baseline planner's name.
    pub baseline: String,
    /// The seeds both have, in the planner's run order.
    pub seeds: Vec<u64>,
    /// AUC(planner) - AUC(baseline) per seed, in mIoU units, in the order of `seeds`.
    pub differences: Vec<f64>,
    /// Mean of `differences`.
    pub mean: f64,
    /// Population standard deviation of `differences`.
    pub std: f64,
    /// Seeds whose difference is positive (the planner's AUC is higher).
    pub wins: usize,
}

/// Pairs `runs` with `baseline` by seed on the AUC that `area` picks ([`RunSummary::auc`]
/// or [`RunSummary::auc_from`]); `None` when no seed has both.
#[must_use]
pub fn paired_auc(
    baseline: &str,
    base: &[RunSummary],
    runs: &[RunSummary],
    area: fn(&RunSummary) -> Option<f64>,
) -> Option<PairedAuc> {
    let (seeds, differences): (Vec<u64>, Vec<f64>) = runs
        .iter()
        .filter_map(|r| {
            let b = base.iter().find(|b| b.seed == r.seed)?;
            Some((r.seed, area(r)? - area(b)?))
        })
        .unzip();
    if seeds.is_empty() {
        return None;
    }
    let (mean, std) = mean_std(&differences);
    Some(PairedAuc {
        baseline: baseline.to_owned(),
        wins: differences.iter().filter(|&&d| d > 0.0).count(),
        seeds,
        differences,
        mean,
        std,
    })
}

/// Everything the outputs say about one planner.
#[derive(Debug, Serialize)]
struct PlannerSummary {
    planner: String,
    curve: Vec<AggregatePoint>,
    labels_to_reach_target: Option<f64>,
    auc: (f64, f64),
    auc_from: (f64, f64),
    /// Mean ± std over seeds of the mIoU at each of the equal label counts.
    miou_at_equal_labels: Vec<(f64, f64)>,
    final_per_class_iou: Vec<(f64, f64)>,
    runs: Vec<RunSummary>,
    paired_vs_lawnmower: Option<PairedAuc>,
    paired_vs_lawnmower_from: Option<PairedAuc>,
    retrainings: RetrainingEnds,
}

/// The ranges a comparison reads its curves over.
#[derive(Debug, Clone, Copy)]
struct Ranges {
    /// L: the end of both AUCs.
    labels: Option<f64>,
    /// F: the start of the second AUC.
    from: Option<f64>,
}

impl Ranges {
    /// The equal label counts at which every planner's mIoU is compared: F, the
    /// middle of [F, L] and L.
    fn equal_labels(&self) -> Vec<f64> {
        match (self.from, self.labels) {
            (Some(f), Some(l)) if f < l => vec![f, 0.5 * (f + l), l],
            (_, Some(l)) => vec![l],
            _ => Vec::new(),
        }
    }
}

/// Upper edges of the first classes of best epoch / epochs run in [`RetrainingEnds`];
/// above the last edge come the retrainings whose best epoch was not their last, then
/// those whose best epoch was their last, i.e. that were still improving when they stopped.
const BEST_OVER_RUN_EDGES: [f64; 3] = [0.5, 0.75, 0.9];

/// How the retrainings of one planner's runs ended: whether the schedule lets them
/// converge (stop on the validation plateau) or cuts them off while still improving.
#[derive(Debug, Clone, Serialize, PartialEq, Eq)]
pub struct RetrainingEnds {
    /// Retrainings counted: the evaluations whose retraining is recorded (the
    /// pretrained network has none).
    pub retrainings: usize,
    /// Retrainings the validation plateau stopped before the epoch cap.
    pub stopped_on_plateau: usize,
    /// Retrainings by best epoch / epochs run: <= 50 %, <= 75 %, <= 90 %, < 100 %,
    /// and the last epoch.
    pub best_over_run: [usize; 5],
    /// The most epochs any of them ran.
    pub max_epochs_run: usize,
}

impl RetrainingEnds {
    fn of<'a>(curves: impl IntoIterator<Item = &'a CurvePoint>) -> Self {
        let mut ends = Self {
            retrainings: 0,
            stopped_on_plateau: 0,
            best_over_run: [0; 5],
            max_epochs_run: 0,
        };
        for end in curves.into_iter().filter_map(|p| p.retraining) {
            ends.retrainings += 1;
            ends.stopped_on_plateau += usize::from(end.stopped_on_plateau);
            ends.max_epochs_run = ends.max_epochs_run.max(end.epochs_run);
            let class = if end.best_epoch >= end.epochs_run {
                4
            } else {
                let ratio = end.best_epoch as f64 / end.epochs_run as f64;
                BEST_OVER_RUN_EDGES
                    .iter()
                    .position(|&edge| ratio <= edge)
                    .unwrap_or(BEST_OVER_RUN_EDGES.len())
            };
            ends.best_over_run[class] += 1;
        }
        ends
    }
}

fn summarise(runs: &PlannerRuns, axis: CostAxis, ranges: Ranges) -> Vec<RunSummary> {
    runs.runs
        .iter()
        .filter_map(|r| {
            let last = r.curve.last()?;
            Some(RunSummary {
                seed: r.seed,
                final_labelled_images: last.labelled_images,
                final_labelled_pixels: last.labelled_pixels,
                final_miou: last.miou,
                auc: ranges.labels.and_then(|l| auc(&r.curve, axis, l)),
                auc_from: ranges
                    .from
                    .zip(ranges.labels)
                    .and_then(|(f, l)| auc_between(&r.curve, axis, f, l)),
                per_class_iou: last.per_class_iou.clone(),
            })
        })
        .collect()
}

/// Writes `compare.png`, `compare.json`, `compare.csv` and `compare.md` into `dir`;
/// returns the Markdown body. A run with fewer evaluations than the others is an
/// [`SweepError::IncompleteRun`]; one without pixel counts, compared on
/// [`CostAxis::Pixels`], a [`SweepError::NoPixelCounts`].
pub fn write_comparison(
    dir: &Path,
    runs: &[PlannerRuns],
    options: &CompareOptions,
) -> Result<String, SweepError> {
    check_complete(runs)?;
    let axis = options.axis;
    check_costs(runs, axis)?;
    let baseline = PlannerKind::Lawnmower.name();
    let labels = options.auc_labels.or_else(|| {
        runs.iter()
            .flat_map(|p| &p.runs)
            .filter_map(|r| axis.cost(r.curve.last()?))
            .reduce(f64::min)
    });
    // The first mission's evaluation is each curve's second point.
    let from = options.auc_from.or_else(|| {
        runs.iter()
            .flat_map(|p| &p.runs)
            .filter_map(|r| axis.cost(r.curve.get(1)?))
            .reduce(f64::max)
    });
    let ranges = Ranges { labels, from };
    let equal_labels = ranges.equal_labels();
    let mut summaries = Vec::new();
    for r in runs {
        let per_run = summarise(r, axis, ranges);
        let aucs: Vec<f64> = per_run.iter().filter_map(|s| s.auc).collect();
        let aucs_from: Vec<f64> = per_run.iter().filter_map(|s| s.auc_from).collect();
        let ious: Vec<&[f64]> = per_run.iter().map(|s| s.per_class_iou.as_slice()).collect();
        let miou_at_equal_labels = equal_labels
            .iter()
            .map(|&n| {
                let at: Vec<f64> = r
                    .runs
                    .iter()
                    .filter_map(|run| miou_at(&run.curve, axis, n))
                    .collect();
                mean_std(&at)
            })
            .collect();
        summaries.push(PlannerSummary {
            planner: r.planner.clone(),
            curve: aggregate(r)?,
            labels_to_reach_target: None,
            auc: mean_std(&aucs),
            auc_from: mean_std(&aucs_from),
            miou_at_equal_labels,
            final_per_class_iou: mean_std_columns(&ious),
            runs: per_run,
            paired_vs_lawnmower: None,
            paired_vs_lawnmower_from: None,
            retrainings: RetrainingEnds::of(r.runs.iter().flat_map(|run| &run.curve)),
        });
    }
    let target = options.target.or_else(|| {
        summaries
            .iter()
            .find(|s| s.planner == baseline)
            .and_then(|s| s.curve.last().map(|p| p.miou.0))
    });
    let base_runs = summaries
        .iter()
        .find(|s| s.planner == baseline)
        .map(|s| s.runs.clone());
    for s in &mut summaries {
        s.labels_to_reach_target = target.and_then(|t| labels_to_reach(&s.curve, axis, t));
        if let Some(base) = base_runs.as_ref().filter(|_| s.planner != baseline) {
            s.paired_vs_lawnmower = paired_auc(baseline, base, &s.runs, |r| r.auc);
            s.paired_vs_lawnmower_from = paired_auc(baseline, base, &s.runs, |r| r.auc_from);
        }
    }

    plot(dir, &summaries, runs)?;
    let all_retrainings =
        RetrainingEnds::of(runs.iter().flat_map(|p| &p.runs).flat_map(|r| &r.curve));
    let md = markdown(&summaries, &all_retrainings, target, ranges, options);
    let cost = axis.caption();
    let doc = serde_json::json!({
        "axis": axis.name(),
        "target_miou": target,
        "auc_labels": labels,
        "auc_from": from,
        "equal_labels": equal_labels,
        "auc_from_definition": format!("mean mIoU over [auc_from, auc_labels] {cost} (trapezoid rule, interpolated at both ends); auc_from = --auc-from, else the largest first-mission count of {cost} of all runs, so every run has measured points in the range"),
        "retrainings": all_retrainings,
        "auc_definition": format!("mean mIoU over the first auc_labels {cost}: trapezoid-rule area under ({cost}, mIoU) on [0, auc_labels], linearly interpolated at auc_labels, divided by auc_labels; auc_labels = --auc-labels, else the smallest final count of {cost} of all runs; a run that ends before auc_labels has no auc"),
        "planners": summaries,
    });
    let path = dir.join("compare.json");
    write_atomic(&path, |w| {
        serde_json::to_writer_pretty(w, &doc).map_err(std::io::Error::other)
    })
    .map_err(|e| SweepError::io(&path, e))?;
    let rows: Vec<_> = summaries
        .iter()
        .flat_map(|s| {
            s.runs.iter().map(|r| {
                let fixed = vec![
                    s.planner.clone(),
                    r.seed.to_string(),
                    optional_cell(r.final_cost(axis)),
                    r.final_miou.to_string(),
                    optional_cell(r.auc),
                    optional_cell(r.auc_from),
                ];
                (fixed, r.per_class_iou.clone())
            })
        })
        .collect();
    write_class_csv(
        &dir.join("compare.csv"),
        &[
            "planner",
            "seed",
            &format!("final_{}", cost.replace(' ', "_")),
            "final_miou",
            "auc",
            "auc_from",
        ],
        &rows,
    )?;
    let path = dir.join("compare.md");
    let page = format!("# Planner comparison\n\n![curves](compare.png)\n\n{md}");
    write_atomic(&path, |w| w.write_all(page.as_bytes())).map_err(|e| SweepError::io(&path, e))?;
    Ok(md)
}

/// mIoU and accuracy against labelled images, and mIoU against labelled pixels beside
/// them when every run records its pixels (whatever the comparison's axis: the plot
/// shows both costs of the same runs).
fn plot(dir: &Path, summaries: &[PlannerSummary], runs: &[PlannerRuns]) -> Result<(), SweepError> {
    type Metric = fn(&AggregatePoint) -> (f64, f64);
    // `None` when some point lacks its cost on the axis.
    let panel = |axis: CostAxis, y_label: &str, f: Metric| -> Option<Panel> {
        let series = summaries
            .iter()
            .map(|s| {
                let points = s
                    .curve
                    .iter()
                    .map(|p| Some((p.cost(axis)?.0, 100.0 * f(p).0, 100.0 * f(p).1)))
                    .collect::<Option<_>>()?;
                Some(Series {
                    name: s.planner.clone(),
                    points,
                })
            })
            .collect::<Option<_>>()?;
        Some(Panel {
            x_label: axis.caption().into(),
            y_label: y_label.into(),
            series,
        })
    };
    let (miou, accuracy): (Metric, Metric) = (|p| p.miou, |p| p.accuracy);
    let panels: Vec<Panel> = [
        (CostAxis::Images, "mIoU [%]", miou),
        (CostAxis::Pixels, "mIoU [%]", miou),
        (CostAxis::Images, "accuracy [%]", accuracy),
    ]
    .into_iter()
    .filter_map(|(axis, y_label, f)| panel(axis, y_label, f))
    .collect();
    let seeds = runs.iter().map(|r| r.runs.len()).max().unwrap_or(0);
    Ok(plot_curves(
        &dir.join("compare.png"),
        &format!("planners, mean ± std over {seeds} seed(s)"),
        &panels,
    )?)
}

fn markdown(
    summaries: &[PlannerSummary],
    all_retrainings: &RetrainingEnds,
    target: Option<f64>,
    ranges: Ranges,
    options: &CompareOptions,
) -> String {
    let labels = ranges.labels;
    let (cost, unit) = (options.axis.caption(), options.axis.unit());
    let auc_header = labels.map_or("AUC [%]".into(), |l| {
        format!("AUC, first {l:.0} {unit} [%]")
    });
    let count = |n: Option<f64>| n.map_or("-".into(), |n| format!("{n:.0}"));
    let from_header = format!("AUC, {unit} {}-{} [%]", count(ranges.from), count(labels));
    let mut md = format!(
        "| planner | seeds | final {cost} | final mIoU [%] | final accuracy [%] | {auc_header} | {from_header} | {unit} to reach target |\n|---|---|---|---|---|---|---|---|\n"
    );
    for s in summaries {
        let last = s.curve.last();
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | {} | {} | {} | {} |",
            s.planner,
            s.runs.len(),
            last.and_then(|p| p.cost(options.axis))
                .map_or("-".into(), |(mean, std)| format!("{mean:.0} ± {std:.0}")),
            last.map_or("-".into(), |p| percent_pm(p.miou)),
            last.map_or("-".into(), |p| percent_pm(p.accuracy)),
            percent_pm(s.auc),
            percent_pm(s.auc_from),
            s.labels_to_reach_target
                .map_or("not reached".into(), |x| format!("{x:.0}")),
        );
    }
    if let Some(t) = target {
        let _ = writeln!(md, "\nTarget mIoU: {:.2} %.", 100.0 * t);
    }
    let _ = writeln!(
        md,
        "\nAUC: mean mIoU over the first L = {} {cost}, {}: the trapezoid-rule area \
         under ({cost}, mIoU) on [0, L], the curve interpolated linearly at L, divided \
         by L. ± is the population standard deviation over seeds; every run's numbers are in \
         [compare.csv](compare.csv).",
        labels.map_or("-".into(), |l| format!("{l:.0}")),
        if options.auc_labels.is_some() {
            "as asked for (`--auc-labels`); runs that end before L have none".into()
        } else {
            format!("L being the smallest final count of {cost} of all runs")
        }
    );
    let _ = writeln!(
        md,
        "\nThe AUC from 0 also rewards retraining sooner: a planner whose first mission \
         collects many images has no point before them, and its curve there is a straight \
         line up from the pretrained score. The AUC over {unit} F-L, F = {} ({}), compares \
         only where every run has measured points; so does the mIoU at equal label counts \
         below. Claims about which planner learns more from the same number of labels rest \
         on these two.",
        count(ranges.from),
        if options.auc_from.is_some() {
            "as asked for, `--auc-from`".into()
        } else {
            format!("the largest first-mission count of {cost} of all runs")
        }
    );
    let equal_labels = ranges.equal_labels();
    if !equal_labels.is_empty() {
        let _ = writeln!(
            md,
            "\n## mIoU at equal label counts [%]\n\n| planner |{}\n|---|{}",
            equal_labels
                .iter()
                .map(|n| format!(" {n:.0} {unit} |"))
                .collect::<String>(),
            "---|".repeat(equal_labels.len())
        );
        for s in summaries {
            let cells: String = s
                .miou_at_equal_labels
                .iter()
                .map(|&m| format!(" {} |", percent_pm(m)))
                .collect();
            let _ = writeln!(md, "| {} |{cells}", s.planner);
        }
        let _ = writeln!(
            md,
            "\nEach run's curve interpolated linearly between its evaluations; mean ± std over seeds."
        );
    }

    let baseline = PlannerKind::Lawnmower.name();
    let _ = writeln!(md, "\n## Paired with the {baseline} over the same seeds\n");
    if summaries.iter().all(|s| s.paired_vs_lawnmower.is_none()) {
        let _ = writeln!(md, "No planner shares a seed with a {baseline} run here.");
    } else {
        let _ = writeln!(
            md,
            "| planner | seeds | AUC - {baseline} AUC [points] | wins | AUC over {unit} {}-{} - {baseline}'s [points] | wins |\n|---|---|---|---|---|---|",
            count(ranges.from),
            count(labels)
        );
    }
    let paired = |p: Option<&PairedAuc>| {
        p.map_or(" - | - |".into(), |p| {
            format!(
                " {:+.2} ± {:.2} | {} of {} |",
                100.0 * p.mean,
                100.0 * p.std,
                p.wins,
                p.seeds.len()
            )
        })
    };
    for s in summaries {
        if let Some(p) = &s.paired_vs_lawnmower {
            let _ = writeln!(
                md,
                "| {} | {} |{}{}",
                s.planner,
                p.seeds.len(),
                paired(Some(p)),
                paired(s.paired_vs_lawnmower_from.as_ref())
            );
        }
    }
    let _ = writeln!(
        md,
        "\nPer seed, the planner's AUC minus the {baseline}'s (from 0, and over {unit} F-L); \
         mean ± std of these differences and the seeds where the planner's is higher. Read every difference against the \
         retraining noise floor: `ipp experiment retrain-noise` retrains one fixed labelled set \
         with different seeds, and a difference within its mIoU spread is not a planner effect."
    );

    let num_classes = summaries
        .iter()
        .map(|s| s.final_per_class_iou.len())
        .max()
        .unwrap_or(0);
    let columns = options.classes.columns(num_classes);
    let _ = writeln!(
        md,
        "\n## Per-class IoU at the end [%]\n\n| planner |{}\n|---|{}",
        columns
            .iter()
            .map(|(_, name)| format!(" {name} |"))
            .collect::<String>(),
        "---|".repeat(columns.len())
    );
    for s in summaries {
        let cells: String = columns
            .iter()
            .map(|&(c, _)| {
                let v = s.final_per_class_iou.get(c).copied();
                format!(" {} |", v.map_or("-".into(), percent_pm))
            })
            .collect();
        let _ = writeln!(md, "| {} |{cells}", s.planner);
    }

    let _ = writeln!(
        md,
        "\n## How the retrainings ended\n\n| planner | retrainings | stopped on the plateau | \
         best epoch / epochs run: <= 50 % | <= 75 % | <= 90 % | < 100 % | the last | most epochs run |\n\
         |---|---|---|---|---|---|---|---|---|"
    );
    for (name, r) in summaries
        .iter()
        .map(|s| (s.planner.as_str(), &s.retrainings))
        .chain([("all", all_retrainings)])
    {
        let _ = writeln!(
            md,
            "| {name} | {} | {} | {} | {} |",
            r.retrainings,
            r.stopped_on_plateau,
            r.best_over_run.map(|n| n.to_string()).join(" | "),
            r.max_epochs_run
        );
    }
    let _ = writeln!(
        md,
        "\nA retraining that stops on the validation plateau has converged; one whose best \
         epoch is its last was still improving when the epoch cap ended it, and its curve \
         point measures the schedule more than the labelled data."
    );
    md
}

#[cfg(test)]
mod tests {
    use super::*;
    use ipp_core::TrainingEnd;

    fn point(labelled: usize, miou: f64) -> CurvePoint {
        CurvePoint {
            mission: None,
            labelled_images: labelled,
            labelled_pixels: None,
            pseudo_images: 0,
            pseudo_pixels: 0,
            accuracy: miou,
            miou,
            ece: 0.0,
            macro_f1: 0.0,
            loss: None,
            per_class_iou: vec![0.0, miou, 1.0 - miou],
            retraining: None,
        }
    }

    #[test]
    fn retraining_ends_by_plateau_and_best_epoch_share() {
        let ended = |best_epoch, epochs_run, stopped_on_plateau| CurvePoint {
            retraining: Some(TrainingEnd {
                best_epoch,
                epochs_run,
                stopped_on_plateau,
            }),
            ..point(10, 0.5)
        };
        let curve = [
            point(0, 0.2),
            ended(5, 10, true),
            ended(7, 10, true),
            ended(9, 10, true),
            ended(14, 15, false),
            ended(15, 15, false),
        ];
        let ends = RetrainingEnds::of(&curve);
        assert_eq!(ends.retrainings, 5, "the pretrained point is no retraining");
        assert_eq!(ends.stopped_on_plateau, 3);
        assert_eq!(ends.best_over_run, [1, 1, 1, 1, 1]);
        assert_eq!(ends.max_epochs_run, 15);
    }

    fn planner(name: &str, curves: Vec<Vec<CurvePoint>>) -> PlannerRuns {
        PlannerRuns {
            planner: name.into(),
            runs: curves
                .into_iter()
                .enumerate()
                .map(|(seed, curve)| SeedCurve {
                    seed: seed as u64,
                    curve,
                })
                .collect(),
        }
    }

    #[test]
    fn aggregates_and_interpolates() {
        let runs = planner(
            "x",
            vec![
                vec![point(0, 0.2), point(10, 0.4), point(20, 0.6)],
                vec![point(0, 0.2), point(30, 0.6), point(40, 0.8)],
            ],
        );
        let a = aggregate(&runs).unwrap();
        assert_eq!(a.len(), 3);
        assert!((a[1].labelled_images.0 - 20.0).abs() < 1e-12);
        assert!((a[1].miou.0 - 0.5).abs() < 1e-12 && (a[1].miou.1 - 0.1).abs() < 1e-12);
        // Between (20, 0.5) and (30, 0.7): 0.6 is reached at 25 images.
        assert!((labels_to_reach(&a, CostAxis::Images, 0.6).unwrap() - 25.0).abs() < 1e-9);
        assert_eq!(labels_to_reach(&a, CostAxis::Images, 0.9), None);
        assert_eq!(labels_to_reach(&a, CostAxis::Images, 0.1), Some(0.0));
    }

    #[test]
    fn a_shorter_seed_is_an_error_naming_it() {
        let mut runs = planner(
            "frontier",
            vec![
                vec![point(0, 0.2), point(10, 0.4), point(20, 0.6)],
                vec![point(0, 0.2), point(30, 0.6), point(40, 0.8)],
            ],
        );
        runs.runs[1].curve.pop();
        let err = aggregate(&runs).unwrap_err();
        assert!(
            matches!(
                &err,
                SweepError::IncompleteRun { planner, seed: 1, evaluations: 2, expected: 3 }
                    if planner == "frontier"
            ),
            "{err}"
        );
        assert!(err.to_string().contains("seed 1"), "{err}");
        // Across planners too: every run of a comparison flies the same missions.
        let full = planner("lawnmower", vec![vec![point(0, 0.2), point(10, 0.3)]]);
        let short = planner("random", vec![vec![point(0, 0.2)]]);
        let tmp = tempfile::tempdir().unwrap();
        let err =
            write_comparison(tmp.path(), &[full, short], &CompareOptions::default()).unwrap_err();
        assert!(err.to_string().contains("planner random, seed 0"), "{err}");
    }

    #[test]
    fn auc_of_a_known_polyline_with_interpolation_at_l() {
        // (0, .2) -> (10, .4) -> (30, .8): on [0, 30] the area is
        // 10 * .3 + 20 * .6 = 15, so the mean mIoU is 15 / 30 = .5.
        let curve = [point(0, 0.2), point(10, 0.4), point(30, 0.8)];
        assert!((auc(&curve, CostAxis::Images, 30.0).unwrap() - 0.5).abs() < 1e-12);
        // L = 20 cuts the second segment: mIoU(20) = .6, area 3 + 10 * .5 = 8, / 20 = .4.
        assert!((auc(&curve, CostAxis::Images, 20.0).unwrap() - 0.4).abs() < 1e-12);
        // L on the first segment: mIoU(5) = .3, area 5 * .25 = 1.25, / 5 = .25.
        assert!((auc(&curve, CostAxis::Images, 5.0).unwrap() - 0.25).abs() < 1e-12);
        // A mission with no new image (zero-width segment) adds nothing.
        let flat = [
            point(0, 0.2),
            point(10, 0.4),
            point(10, 0.5),
            point(30, 0.9),
        ];
        assert!(
            (auc(&flat, CostAxis::Images, 30.0).unwrap() - (3.0 + 20.0 * 0.7) / 30.0).abs() < 1e-12
        );
        assert_eq!(
            auc(&curve, CostAxis::Images, 31.0),
            None,
            "beyond the curve"
        );
        assert_eq!(auc(&curve, CostAxis::Images, 0.0), None);
        assert_eq!(
            auc(&curve[1..], CostAxis::Images, 20.0),
            None,
            "must start at 0 labels"
        );
    }

    #[test]
    fn paired_differences_by_seed() {
        let run = |seed, auc| RunSummary {
            seed,
            final_labelled_images: 10,
            final_labelled_pixels: None,
            final_miou: 0.0,
            auc: Some(auc),
            auc_from: None,
            per_class_iou: vec![],
        };
        let base = [run(0, 0.50), run(1, 0.40), run(2, 0.45)];
        // Seed 3 has no baseline run and is left out.
        let other = [run(2, 0.55), run(0, 0.52), run(1, 0.36), run(3, 0.9)];
        let p = paired_auc("lawnmower", &base, &other, |r| r.auc).unwrap();
        assert_eq!(paired_auc("lawnmower", &base, &other, |r| r.auc_from), None);
        assert_eq!(p.seeds, vec![2, 0, 1]);
        let expected = [0.10, 0.02, -0.04];
        for (d, e) in p.differences.iter().zip(expected) {
            assert!((d - e).abs() < 1e-12);
        }
        // Mean .08 / 3; population std of the three differences.
        let mean = 0.08 / 3.0;
        let var = expected.iter().map(|d| (d - mean).powi(2)).sum::<f64>() / 3.0;
        assert!((p.mean - mean).abs() < 1e-12 && (p.std - var.sqrt()).abs() < 1e-12);
        assert_eq!(p.wins, 2);
        assert_eq!(
            paired_auc("lawnmower", &base, &[run(7, 0.5)], |r| r.auc),
            None
        );
    }

    /// The lawnmower's first mission ends at 4 labels, fixed-horizon's at 6: the second
    /// AUC and the equal-count mIoU read both curves on [6, 8] only.
    #[test]
    fn the_second_auc_starts_where_every_run_has_points() {
        let lawnmower = vec![point(0, 0.1), point(4, 0.3), point(8, 0.5)];
        let fixed_horizon = vec![point(0, 0.1), point(6, 0.5), point(12, 0.6)];
        assert!(
            (auc_between(&lawnmower, CostAxis::Images, 6.0, 8.0).unwrap() - 0.45).abs() < 1e-12
        );
        let fh = (0.5 + 0.5 + 0.1 * 2.0 / 6.0) / 2.0;
        assert!(
            (auc_between(&fixed_horizon, CostAxis::Images, 6.0, 8.0).unwrap() - fh).abs() < 1e-12
        );
        assert_eq!(
            auc_between(&lawnmower, CostAxis::Images, 6.0, 9.0),
            None,
            "beyond the curve"
        );
        assert_eq!(auc_between(&lawnmower, CostAxis::Images, 8.0, 6.0), None);
        assert_eq!(miou_at(&lawnmower, CostAxis::Images, 6.0), Some(0.4));
        assert_eq!(miou_at(&lawnmower, CostAxis::Images, 0.0), Some(0.1));
        assert_eq!(miou_at(&lawnmower, CostAxis::Images, 9.0), None);

        let tmp = tempfile::tempdir().unwrap();
        let runs = [
            planner("lawnmower", vec![lawnmower]),
            planner("fixed-horizon", vec![fixed_horizon]),
        ];
        let md = write_comparison(tmp.path(), &runs, &CompareOptions::default()).unwrap();
        assert!(md.contains("AUC, labels 6-8 [%]"), "{md}");
        assert!(md.contains("F = 6 (the largest first-mission"), "{md}");
        assert!(
            md.contains("| planner | 6 labels | 7 labels | 8 labels |"),
            "{md}"
        );
        let json: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(tmp.path().join("compare.json")).unwrap(),
        )
        .unwrap();
        assert_eq!(json["auc_from"], 6.0);
        let fh_json = &json["planners"][1];
        assert!((fh_json["auc_from"][0].as_f64().unwrap() - fh).abs() < 1e-12);
        let at = fh_json["miou_at_equal_labels"].as_array().unwrap();
        assert!((at[0][0].as_f64().unwrap() - 0.5).abs() < 1e-12);
        assert!((at[2][0].as_f64().unwrap() - (0.5 + 0.1 / 3.0)).abs() < 1e-12);
        let diff = fh_json["paired_vs_lawnmower_from"]["differences"][0]
            .as_f64()
            .unwrap();
        assert!((diff - (fh - 0.45)).abs() < 1e-12);
        // Asked for explicitly, F is said to be.
        let asked = CompareOptions {
            auc_from: Some(7.0),
            ..CompareOptions::default()
        };
        let md = write_comparison(tmp.path(), &runs, &asked).unwrap();
        assert!(md.contains("F = 7 (as asked for, `--auc-from`)"), "{md}");
    }

    /// A point that also records its labelled pixels.
    fn pixelled(labelled: usize, pixels: u64, miou: f64) -> CurvePoint {
        CurvePoint {
            labelled_pixels: Some(pixels),
            ..point(labelled, miou)
        }
    }

    /// The width of a PNG (its IHDR's first field): `plot_curves` draws 560 px per panel.
    fn png_width(path: &Path) -> u32 {
        let bytes = std::fs::read(path).unwrap();
        u32::from_be_bytes(bytes[16..20].try_into().unwrap())
    }

    #[test]
    fn auc_labels_to_reach_and_the_aggregate_on_the_pixel_axis() {
        // Images (0, 10, 30) but pixels (0, 1000, 1500): on [0, 1500] pixels the area is
        // 1000 * .3 + 500 * .6 = 600, the mean mIoU 600 / 1500 = .4 (.5 over images).
        let curve = [
            pixelled(0, 0, 0.2),
            pixelled(10, 1000, 0.4),
            pixelled(30, 1500, 0.8),
        ];
        assert!((auc(&curve, CostAxis::Pixels, 1500.0).unwrap() - 0.4).abs() < 1e-12);
        assert!((auc(&curve, CostAxis::Images, 30.0).unwrap() - 0.5).abs() < 1e-12);
        // L = 500 cuts the first segment: mIoU(500) = .3, area 500 * .25, / 500 = .25.
        assert!((auc(&curve, CostAxis::Pixels, 500.0).unwrap() - 0.25).abs() < 1e-12);
        let between = auc_between(&curve, CostAxis::Pixels, 1000.0, 1500.0).unwrap();
        assert!((between - 0.6).abs() < 1e-12);
        assert!((miou_at(&curve, CostAxis::Pixels, 1250.0).unwrap() - 0.6).abs() < 1e-12);
        assert_eq!(
            auc(&curve, CostAxis::Pixels, 1501.0),
            None,
            "beyond the curve"
        );
        // A curve journaled before pixel counts has none on that axis.
        let unrecorded = [point(0, 0.2), point(10, 0.4)];
        assert_eq!(auc(&unrecorded, CostAxis::Pixels, 5.0), None);
        assert_eq!(miou_at(&unrecorded, CostAxis::Pixels, 0.0), None);

        let runs = planner(
            "x",
            vec![
                vec![
                    pixelled(0, 0, 0.2),
                    pixelled(10, 1000, 0.4),
                    pixelled(20, 1500, 0.6),
                ],
                vec![
                    pixelled(0, 0, 0.2),
                    pixelled(30, 3000, 0.6),
                    pixelled(40, 4500, 0.8),
                ],
            ],
        );
        let a = aggregate(&runs).unwrap();
        assert_eq!(a[1].labelled_pixels, Some((2000.0, 1000.0)));
        assert_eq!(a[2].cost(CostAxis::Pixels), Some((3000.0, 1500.0)));
        assert_eq!(a[2].cost(CostAxis::Images), Some((30.0, 10.0)));
        // Between (2000, .5) and (3000, .7): .6 is reached at 2500 pixels (25 images).
        let reach = labels_to_reach(&a, CostAxis::Pixels, 0.6).unwrap();
        assert!((reach - 2500.0).abs() < 1e-9);
        let reach = labels_to_reach(&a, CostAxis::Images, 0.6).unwrap();
        assert!((reach - 25.0).abs() < 1e-9);
        assert_eq!(labels_to_reach(&a, CostAxis::Pixels, 0.1), Some(0.0));
        // One seed without pixel counts: the mean has none.
        let mut mixed = runs.clone();
        mixed.runs[1].curve[2].labelled_pixels = None;
        let a = aggregate(&mixed).unwrap();
        assert_eq!(a[2].labelled_pixels, None);
        assert_eq!(a[1].labelled_pixels, Some((2000.0, 1000.0)));
        assert_eq!(labels_to_reach(&a, CostAxis::Pixels, 0.6), None);
    }

    #[test]
    fn a_run_without_pixel_counts_is_an_error_on_the_pixel_axis() {
        let tmp = tempfile::tempdir().unwrap();
        let runs = [
            planner(
                "lawnmower",
                vec![vec![pixelled(0, 0, 0.2), pixelled(10, 900, 0.3)]],
            ),
            planner(
                "random",
                vec![
                    vec![pixelled(0, 0, 0.2), pixelled(10, 800, 0.4)],
                    vec![pixelled(0, 0, 0.2), point(10, 0.4)],
                ],
            ),
        ];
        let pixels = CompareOptions {
            axis: CostAxis::Pixels,
            ..CompareOptions::default()
        };
        let err = write_comparison(tmp.path(), &runs, &pixels).unwrap_err();
        assert!(
            matches!(&err, SweepError::NoPixelCounts { planner, seed: 1 } if planner == "random"),
            "{err}"
        );
        let text = err.to_string();
        assert!(
            text.contains("planner random, seed 1")
                && text.contains("written before pixel counts were recorded"),
            "{text}"
        );
        assert!(!tmp.path().join("compare.md").exists(), "nothing written");
        // On images the same runs compare, plotted without the pixel panel.
        write_comparison(tmp.path(), &runs, &CompareOptions::default()).unwrap();
        assert_eq!(png_width(&tmp.path().join("compare.png")), 2 * 560);
    }

    /// The lawnmower labels (0, 400, 1200) pixels, fixed-horizon (0, 600, 1000): on the
    /// pixel axis L = 1000, F = 600 and every table reads pixels.
    #[test]
    fn writes_the_outputs_on_the_pixel_axis() {
        let tmp = tempfile::tempdir().unwrap();
        let runs = [
            planner(
                "lawnmower",
                vec![vec![
                    pixelled(0, 0, 0.2),
                    pixelled(4, 400, 0.4),
                    pixelled(8, 1200, 0.6),
                ]],
            ),
            planner(
                "fixed-horizon",
                vec![vec![
                    pixelled(0, 0, 0.2),
                    pixelled(6, 600, 0.5),
                    pixelled(12, 1000, 0.7),
                ]],
            ),
        ];
        let options = CompareOptions {
            axis: CostAxis::Pixels,
            ..CompareOptions::default()
        };
        let md = write_comparison(tmp.path(), &runs, &options).unwrap();
        for heading in [
            "| planner | seeds | final labelled pixels | final mIoU [%] |",
            "| AUC, first 1000 pixels [%] | AUC, pixels 600-1000 [%] | pixels to reach target |",
            "| planner | 600 pixels | 800 pixels | 1000 pixels |",
            "AUC over pixels 600-1000 - lawnmower's [points]",
            "L = 1000 labelled pixels, L being the smallest final count of labelled pixels",
            "F = 600 (the largest first-mission count of labelled pixels",
        ] {
            assert!(md.contains(heading), "{heading}: {md}");
        }
        // The target is the lawnmower's final .6: fixed-horizon reaches it between
        // (600, .5) and (1000, .7), at 800 pixels.
        assert!(md.contains("| lawnmower | 1 | 1200 ± 0 |"), "{md}");
        let fh_row = md.lines().find(|l| l.starts_with("| fixed-horizon | 1 |"));
        assert!(fh_row.unwrap().ends_with("| 800 |"), "{md}");

        let csv = std::fs::read_to_string(tmp.path().join("compare.csv")).unwrap();
        let lines: Vec<&str> = csv.lines().collect();
        assert_eq!(
            lines[0],
            "planner,seed,final_labelled_pixels,final_miou,auc,auc_from,iou_0,iou_1,iou_2"
        );
        let cells: Vec<&str> = lines[2].split(',').collect();
        assert_eq!(cells[..4], ["fixed-horizon", "0", "1000", "0.7"]);
        // Fixed-horizon over [0, 1000]: (600 * .35 + 400 * .6) / 1000 = .45; over [600, 1000]: .6.
        assert!((cells[4].parse::<f64>().unwrap() - 0.45).abs() < 1e-12);
        assert!((cells[5].parse::<f64>().unwrap() - 0.6).abs() < 1e-12);

        let json: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(tmp.path().join("compare.json")).unwrap(),
        )
        .unwrap();
        assert_eq!(json["axis"], "pixels");
        assert_eq!(json["auc_labels"], 1000.0);
        assert_eq!(json["auc_from"], 600.0);
        assert_eq!(
            json["equal_labels"],
            serde_json::json!([600.0, 800.0, 1000.0])
        );
        let (lm, fh) = (&json["planners"][0], &json["planners"][1]);
        assert_eq!(
            lm["curve"][2]["labelled_pixels"],
            serde_json::json!([1200.0, 0.0])
        );
        assert_eq!(lm["runs"][0]["final_labelled_pixels"], 1200);
        // Lawnmower over [0, 1000]: mIoU(1000) = .55, (400 * .3 + 600 * .475) / 1000 = .405;
        // at 800 pixels .5, fixed-horizon's .6.
        let lm_auc = lm["runs"][0]["auc"].as_f64().unwrap();
        assert!((lm_auc - 0.405).abs() < 1e-12);
        let diff = fh["paired_vs_lawnmower"]["differences"][0]
            .as_f64()
            .unwrap();
        assert!((diff - (0.45 - 0.405)).abs() < 1e-12);
        let at = |s: &serde_json::Value| s["miou_at_equal_labels"][1][0].as_f64().unwrap();
        assert!((at(lm) - 0.5).abs() < 1e-12 && (at(fh) - 0.6).abs() < 1e-12);
        assert!((fh["labels_to_reach_target"].as_f64().unwrap() - 800.0).abs() < 1e-9);
        // Every run records its pixels: mIoU against them is a third panel.
        assert_eq!(png_width(&tmp.path().join("compare.png")), 3 * 560);

        // `--auc-labels` counts pixels too: lawnmower over [0, 500], mIoU(500) = .425,
        // (400 * .3 + 100 * .4125) / 500 = .3225.
        let asked = CompareOptions {
            auc_labels: Some(500.0),
            ..options
        };
        let md = write_comparison(tmp.path(), &runs, &asked).unwrap();
        assert!(md.contains("L = 500 labelled pixels, as asked for"), "{md}");
        let json: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(tmp.path().join("compare.json")).unwrap(),
        )
        .unwrap();
        let lm_auc = json["planners"][0]["runs"][0]["auc"].as_f64().unwrap();
        assert!((lm_auc - 0.3225).abs() < 1e-12);
    }

    #[test]
    fn writes_all_outputs() {
        let tmp = tempfile::tempdir().unwrap();
        let runs = [
            planner(
                "lawnmower",
                vec![
                    vec![point(0, 0.2), point(10, 0.4)],
                    vec![point(0, 0.2), point(12, 0.3)],
                ],
            ),
            planner(
                "fixed-horizon",
                vec![
                    vec![point(0, 0.2), point(8, 0.5)],
                    vec![point(0, 0.2), point(9, 0.4)],
                ],
            ),
        ];
        let options = CompareOptions {
            axis: CostAxis::Images,
            target: None,
            auc_labels: None,
            auc_from: None,
            classes: ClassLabels {
                names: vec!["ignore".into(), "road".into(), "roof".into()],
                ignore_index: Some(0),
            },
        };
        let md = write_comparison(tmp.path(), &runs, &options).unwrap();
        assert!(md.contains("| fixed-horizon | 2 |"), "{md}");
        for f in ["compare.png", "compare.json", "compare.md", "compare.csv"] {
            assert!(tmp.path().join(f).is_file(), "{f}");
        }
        // L = 8. Lawnmower seed 0: mIoU(8) = .36, AUC = (.2 + .36) / 2 = .28; seed 1:
        // mIoU(8) = .2 + .1 * 8 / 12, AUC = .2 + .05 * 8 / 12. Fixed-horizon seed 0:
        // (.2 + .5) / 2 = .35; seed 1: mIoU(8) = .2 + .2 * 8 / 9, AUC = .2 + .1 * 8 / 9.
        let json: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(tmp.path().join("compare.json")).unwrap(),
        )
        .unwrap();
        assert_eq!(json["auc_labels"], 8.0);
        let fh = &json["planners"][1];
        let aucs: Vec<f64> = fh["runs"]
            .as_array()
            .unwrap()
            .iter()
            .map(|r| r["auc"].as_f64().unwrap())
            .collect();
        let lm = [0.28, 0.2 + 0.05 * 8.0 / 12.0];
        let fhe = [0.35, 0.2 + 0.1 * 8.0 / 9.0];
        assert!((aucs[0] - fhe[0]).abs() < 1e-12 && (aucs[1] - fhe[1]).abs() < 1e-12);
        let diffs: Vec<f64> = fh["paired_vs_lawnmower"]["differences"]
            .as_array()
            .unwrap()
            .iter()
            .map(|d| d.as_f64().unwrap())
            .collect();
        assert!((diffs[0] - (fhe[0] - lm[0])).abs() < 1e-12);
        assert!((diffs[1] - (fhe[1] - lm[1])).abs() < 1e-12);
        assert_eq!(fh["paired_vs_lawnmower"]["wins"], 2);
        assert!(json["planners"][0]["paired_vs_lawnmower"].is_null());
        // Final per-class IoU over seeds: class 1 = final mIoU of each seed (.5, .4).
        let class1 = &fh["final_per_class_iou"][1];
        assert!((class1[0].as_f64().unwrap() - 0.45).abs() < 1e-12);
        assert!((class1[1].as_f64().unwrap() - 0.05).abs() < 1e-12);

        let csv = std::fs::read_to_string(tmp.path().join("compare.csv")).unwrap();
        let lines: Vec<&str> = csv.lines().collect();
        assert_eq!(
            lines[0],
            "planner,seed,final_labelled_images,final_miou,auc,auc_from,iou_0,iou_1,iou_2"
        );
        assert_eq!(lines.len(), 1 + 4);
        assert!(lines[3].starts_with("fixed-horizon,0,8,0.5,0.35"), "{csv}");
        let page = std::fs::read_to_string(tmp.path().join("compare.md")).unwrap();
        assert!(
            page.contains("| planner | road | roof |"),
            "ignore class left out: {page}"
        );
        assert!(page.contains("| fixed-horizon | 2 | +"), "{page}");
        assert!(page.contains("retrain-noise"), "{page}");
        assert!(
            page.contains("| all | 0 | 0 | 0 | 0 | 0 | 0 | 0 | 0 |"),
            "no retraining recorded in these curves: {page}"
        );

        // A range beyond some runs' ends: the lawnmower's two runs reach L = 10
        // (AUCs .3 and .2 + .05 * 10 / 12), fixed-horizon's end at 8 and 9 and have none.
        let longer = CompareOptions {
            auc_labels: Some(10.0),
            ..options
        };
        let md = write_comparison(tmp.path(), &runs, &longer).unwrap();
        assert!(md.contains("L = 10 labelled images, as asked for"), "{md}");
        let json: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(tmp.path().join("compare.json")).unwrap(),
        )
        .unwrap();
        assert_eq!(json["auc_labels"], 10.0);
        let lawnmower: Vec<f64> = json["planners"][0]["runs"]
            .as_array()
            .unwrap()
            .iter()
            .map(|r| r["auc"].as_f64().unwrap())
            .collect();
        assert!((lawnmower[0] - 0.3).abs() < 1e-12);
        assert!((lawnmower[1] - (0.2 + 0.05 * 10.0 / 12.0)).abs() < 1e-12);
        let fh = &json["planners"][1];
        assert!(
            fh["runs"]
                .as_array()
                .unwrap()
                .iter()
                .all(|r| r["auc"].is_null())
        );
        assert!(fh["paired_vs_lawnmower"].is_null());
        let row = md
            .lines()
            .find(|l| l.starts_with("| fixed-horizon | 2 |"))
            .unwrap();
        assert!(row.contains("| - |"), "no AUC: {row}");
    }
}
