//! `ipp compare`: the same experiment for several planners and seeds, then one
//! plot of mIoU and accuracy against labelled images (mean ± std over seeds, one
//! line per planner) and the table of labels each planner needs to reach a
//! target mIoU (by default the coverage planner's final mIoU, as the paper reads
//! its Fig. 6).

use crate::plots::{Panel, Series, mean_std, plot_curves};
use crate::{AlError, CurvePoint};
use ipp_core::fsutil::write_atomic;
use serde::Serialize;
use std::fmt::Write as _;
use std::path::Path;

/// One planner's curves over seeds.
#[derive(Debug, Clone)]
pub struct PlannerRuns {
    pub planner: String,
    /// One learning curve per seed.
    pub curves: Vec<Vec<CurvePoint>>,
}

/// Mean ± std over seeds at each evaluation (pretrained, after mission 0, 1, ...).
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct AggregatePoint {
    pub evaluation: usize,
    pub labelled_images: (f64, f64),
    pub miou: (f64, f64),
    pub accuracy: (f64, f64),
    pub ece: (f64, f64),
}

#[must_use]
pub fn aggregate(runs: &PlannerRuns) -> Vec<AggregatePoint> {
    let n = runs.curves.iter().map(Vec::len).min().unwrap_or(0);
    (0..n)
        .map(|i| {
            let stat = |f: fn(&CurvePoint) -> f64| {
                mean_std(&runs.curves.iter().map(|c| f(&c[i])).collect::<Vec<_>>())
            };
            AggregatePoint {
                evaluation: i,
                labelled_images: stat(|p| p.labelled_images as f64),
                miou: stat(|p| p.miou),
                accuracy: stat(|p| p.accuracy),
                ece: stat(|p| p.ece),
            }
        })
        .collect()
}

/// Labelled images at which the mean mIoU curve first reaches `target`
/// (linear interpolation between evaluations); `None` if it never does.
#[must_use]
pub fn labels_to_reach(curve: &[AggregatePoint], target: f64) -> Option<f64> {
    let first = curve.first()?;
    if first.miou.0 >= target {
        return Some(first.labelled_images.0);
    }
    curve.windows(2).find_map(|w| {
        let (a, b) = (&w[0], &w[1]);
        (b.miou.0 >= target).then(|| {
            let t = (target - a.miou.0) / (b.miou.0 - a.miou.0);
            a.labelled_images.0 + t * (b.labelled_images.0 - a.labelled_images.0)
        })
    })
}

/// Writes `compare.png`, `compare.json` and `compare.md` into `dir`; returns the Markdown.
pub fn write_comparison(
    dir: &Path,
    runs: &[PlannerRuns],
    target: Option<f64>,
) -> Result<String, AlError> {
    let aggregates: Vec<_> = runs.iter().map(|r| (r, aggregate(r))).collect();
    let target = target.or_else(|| {
        aggregates
            .iter()
            .find(|(r, _)| r.planner == "lawnmower" || r.planner == "coverage")
            .and_then(|(_, a)| a.last().map(|p| p.miou.0))
    });
    let series = |f: fn(&AggregatePoint) -> (f64, f64)| -> Vec<Series> {
        aggregates
            .iter()
            .map(|(r, a)| Series {
                name: r.planner.clone(),
                points: a
                    .iter()
                    .map(|p| (p.labelled_images.0, 100.0 * f(p).0, 100.0 * f(p).1))
                    .collect(),
            })
            .collect()
    };
    let seeds = runs.iter().map(|r| r.curves.len()).max().unwrap_or(0);
    plot_curves(
        &dir.join("compare.png"),
        &format!("planners, mean ± std over {seeds} seed(s)"),
        &[
            Panel {
                x_label: "labelled images".into(),
                y_label: "mIoU [%]".into(),
                series: series(|p| p.miou),
            },
            Panel {
                x_label: "labelled images".into(),
                y_label: "accuracy [%]".into(),
                series: series(|p| p.accuracy),
            },
        ],
    )?;

    let mut md = String::from(
        "| planner | seeds | final labelled images | final mIoU [%] | final accuracy [%] | labels to reach target |\n|---|---|---|---|---|---|\n",
    );
    let mut json = Vec::new();
    for (r, a) in &aggregates {
        let last = a.last();
        let reach = target.and_then(|t| labels_to_reach(a, t));
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | {} | {} |",
            r.planner,
            r.curves.len(),
            last.map_or("-".into(), |p| format!(
                "{:.0} ± {:.0}",
                p.labelled_images.0, p.labelled_images.1
            )),
            last.map_or("-".into(), |p| format!(
                "{:.2} ± {:.2}",
                100.0 * p.miou.0,
                100.0 * p.miou.1
            )),
            last.map_or("-".into(), |p| format!(
                "{:.2} ± {:.2}",
                100.0 * p.accuracy.0,
                100.0 * p.accuracy.1
            )),
            reach.map_or("not reached".into(), |x| format!("{x:.0}")),
        );
        json.push(serde_json::json!({ "planner": r.planner, "curve": a, "labels_to_reach_target": reach }));
    }
    if let Some(t) = target {
        let _ = writeln!(md, "\nTarget mIoU: {:.2} %.", 100.0 * t);
    }
    let doc = serde_json::json!({ "target_miou": target, "planners": json });
    let path = dir.join("compare.json");
    write_atomic(&path, |w| {
        serde_json::to_writer_pretty(w, &doc).map_err(std::io::Error::other)
    })
    .map_err(|e| AlError::io(&path, e))?;
    let path = dir.join("compare.md");
    let page = format!("# Planner comparison\n\n![curves](compare.png)\n\n{md}");
    write_atomic(&path, |w| w.write_all(page.as_bytes())).map_err(|e| AlError::io(&path, e))?;
    Ok(md)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn point(labelled: usize, miou: f64) -> CurvePoint {
        CurvePoint {
            mission: None,
            labelled_images: labelled,
            accuracy: miou,
            miou,
            ece: 0.0,
            macro_f1: 0.0,
            per_class_iou: vec![],
        }
    }

    #[test]
    fn aggregates_and_interpolates() {
        let runs = PlannerRuns {
            planner: "x".into(),
            curves: vec![
                vec![point(0, 0.2), point(10, 0.4), point(20, 0.6)],
                vec![point(0, 0.2), point(30, 0.6), point(40, 0.8)],
            ],
        };
        let a = aggregate(&runs);
        assert_eq!(a.len(), 3);
        assert!((a[1].labelled_images.0 - 20.0).abs() < 1e-12);
        assert!((a[1].miou.0 - 0.5).abs() < 1e-12 && (a[1].miou.1 - 0.1).abs() < 1e-12);
        // Between (20, 0.5) and (30, 0.7): 0.6 is reached at 25 images.
        assert!((labels_to_reach(&a, 0.6).unwrap() - 25.0).abs() < 1e-9);
        assert_eq!(labels_to_reach(&a, 0.9), None);
        assert_eq!(labels_to_reach(&a, 0.1), Some(0.0));
    }

    #[test]
    fn writes_all_outputs() {
        let tmp = tempfile::tempdir().unwrap();
        let runs = [
            PlannerRuns {
                planner: "lawnmower".into(),
                curves: vec![vec![point(0, 0.2), point(10, 0.4)]],
            },
            PlannerRuns {
                planner: "fixed-horizon".into(),
                curves: vec![vec![point(0, 0.2), point(8, 0.5)]],
            },
        ];
        let md = write_comparison(tmp.path(), &runs, None).unwrap();
        assert!(md.contains("| fixed-horizon | 1 |"));
        for f in ["compare.png", "compare.json", "compare.md"] {
            assert!(tmp.path().join(f).is_file(), "{f}");
        }
    }
}
