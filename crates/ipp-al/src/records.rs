//! Metrics keyed by number of labelled images, as `metrics.json` and `metrics.csv`
//! (one row per evaluation: the pretrained network, then one per mission).

use crate::AlError;
use crate::state::RunState;
use ipp_core::fsutil::write_atomic;
use serde::Serialize;
use std::path::Path;

/// A flat row of the learning curve.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CurvePoint {
    /// Mission after which the network was trained; `None` for the pretrained network.
    pub mission: Option<usize>,
    pub labelled_images: usize,
    pub accuracy: f64,
    pub miou: f64,
    pub ece: f64,
    pub macro_f1: f64,
    pub per_class_iou: Vec<f64>,
}

/// The learning curve of a run, in evaluation order.
#[must_use]
pub fn learning_curve(state: &RunState) -> Vec<CurvePoint> {
    state
        .evaluations()
        .map(|(mission, r)| CurvePoint {
            mission,
            labelled_images: r.labelled_images,
            accuracy: r.report.accuracy,
            miou: r.report.miou,
            ece: r.report.ece,
            macro_f1: r.report.macro_f1,
            per_class_iou: r.report.per_class_iou.clone(),
        })
        .collect()
}

/// Writes `metrics.json` (full reports) and `metrics.csv` (flat rows) into `dir`.
pub fn write_metrics(dir: &Path, state: &RunState) -> Result<(), AlError> {
    let json_path = dir.join("metrics.json");
    let rows: Vec<_> = state
        .evaluations()
        .map(|(mission, r)| {
            serde_json::json!({
                "mission": mission,
                "labelled_images": r.labelled_images,
                "best_epoch": r.best_epoch,
                "epochs_run": r.epochs_run,
                "stopped_on_plateau": r.stopped_on_plateau,
                "report": r.report,
            })
        })
        .collect();
    write_atomic(&json_path, |w| {
        serde_json::to_writer_pretty(w, &rows).map_err(std::io::Error::other)
    })
    .map_err(|e| AlError::io(&json_path, e))?;

    let csv_path = dir.join("metrics.csv");
    let curve = learning_curve(state);
    let classes = curve.first().map_or(0, |p| p.per_class_iou.len());
    write_atomic(&csv_path, |w| {
        let mut out = csv::Writer::from_writer(w);
        let mut header: Vec<String> = [
            "mission",
            "labelled_images",
            "accuracy",
            "miou",
            "ece",
            "macro_f1",
        ]
        .map(String::from)
        .to_vec();
        header.extend((0..classes).map(|c| format!("iou_{c}")));
        out.write_record(&header)?;
        for p in &curve {
            let mut row = vec![
                p.mission
                    .map_or(String::from("pretrained"), |m| m.to_string()),
                p.labelled_images.to_string(),
                p.accuracy.to_string(),
                p.miou.to_string(),
                p.ece.to_string(),
                p.macro_f1.to_string(),
            ];
            row.extend(p.per_class_iou.iter().map(f64::to_string));
            out.write_record(&row)?;
        }
        out.flush()
    })
    .map_err(|e| AlError::io(&csv_path, e))
}
