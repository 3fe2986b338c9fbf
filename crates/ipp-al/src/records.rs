//! Metrics keyed by number of labelled images, as `metrics.json` and `metrics.csv`
//! (one row per evaluation: the pretrained network, then one per mission), with the
//! human-labelled and pseudo-labelled images and pixels behind each.

use crate::AlError;
use crate::state::RunState;
use ipp_core::TrainingEnd;
use ipp_core::fsutil::write_atomic;
use serde::Serialize;
use std::path::Path;

/// A flat row of the learning curve.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CurvePoint {
    /// Mission after which the network was trained; `None` for the pretrained network.
    pub mission: Option<usize>,
    /// Labelled images the evaluated network was trained on (0 for the pretrained one).
    pub labelled_images: usize,
    /// Their labelled pixels (`None` in journals that predate the record).
    pub labelled_pixels: Option<u64>,
    /// Pseudo-labelled images it was trained on besides (`annotations.pseudo`).
    pub pseudo_images: usize,
    /// Their pseudo-labelled pixels.
    pub pseudo_pixels: u64,
    /// Test pixel accuracy, in [0, 1] (the ignore class left out).
    pub accuracy: f64,
    /// Test mean IoU over the classes but the ignore class, in [0, 1].
    pub miou: f64,
    /// Test expected calibration error, in [0, 1].
    pub ece: f64,
    /// Test F1 averaged over the classes but the ignore class.
    pub macro_f1: f64,
    /// Test loss; `None` for evaluations journaled before it was recorded.
    pub loss: Option<f64>,
    /// Test IoU per class, indexed by class (the ignore class's is 0).
    pub per_class_iou: Vec<f64>,
    /// How the retraining behind this evaluation ended (`None` for the pretrained network
    /// and in journals that predate the record).
    pub retraining: Option<TrainingEnd>,
}

/// The learning curve of a run, in evaluation order; a run without a test set has none.
#[must_use]
pub fn learning_curve(state: &RunState) -> Vec<CurvePoint> {
    state
        .evaluations()
        .filter_map(|(mission, r)| {
            let report = r.report.as_ref()?;
            Some(CurvePoint {
                mission,
                labelled_images: r.labelled_images,
                labelled_pixels: r.labelled_pixels,
                pseudo_images: r.pseudo_images,
                pseudo_pixels: r.pseudo_pixels,
                accuracy: report.accuracy,
                miou: report.miou,
                ece: report.ece,
                macro_f1: report.macro_f1,
                loss: report.loss,
                per_class_iou: report.per_class_iou.clone(),
                retraining: r.training.ran().then_some(r.training),
            })
        })
        .collect()
}

/// Writes `metrics.json` (every training's end and full report, `null` where there is no
/// test set) and `metrics.csv` (flat rows of the evaluated ones) into `dir`.
pub fn write_metrics(dir: &Path, state: &RunState) -> Result<(), AlError> {
    let json_path = dir.join("metrics.json");
    let rows: Vec<_> = state
        .evaluations()
        .map(|(mission, r)| {
            serde_json::json!({
                "mission": mission,
                "labelled_images": r.labelled_images,
                "labelled_pixels": r.labelled_pixels,
                "pseudo_images": r.pseudo_images,
                "pseudo_pixels": r.pseudo_pixels,
                "best_epoch": r.training.best_epoch,
                "epochs_run": r.training.epochs_run,
                "stopped_on_plateau": r.training.stopped_on_plateau,
                "report": r.report,
            })
        })
        .collect();
    write_atomic(&json_path, |w| {
        serde_json::to_writer_pretty(w, &rows).map_err(std::io::Error::other)
    })
    .map_err(|e| AlError::io(&json_path, e))?;

    let rows: Vec<_> = learning_curve(state)
        .into_iter()
        .map(|p| {
            let fixed = vec![
                p.mission
                    .map_or(String::from("pretrained"), |m| m.to_string()),
                p.labelled_images.to_string(),
                p.labelled_pixels
                    .map_or_else(String::new, |n| n.to_string()),
                p.accuracy.to_string(),
                p.miou.to_string(),
                p.ece.to_string(),
                p.macro_f1.to_string(),
                optional_cell(p.loss),
                p.pseudo_images.to_string(),
                p.pseudo_pixels.to_string(),
            ];
            (fixed, p.per_class_iou)
        })
        .collect();
    write_class_csv(
        &dir.join("metrics.csv"),
        &[
            "mission",
            "labelled_images",
            "labelled_pixels",
            "accuracy",
            "miou",
            "ece",
            "macro_f1",
            "loss",
            "pseudo_images",
            "pseudo_pixels",
        ],
        &rows,
    )
}

/// Class names and the ignore class, for the per-class columns of result tables.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct ClassLabels {
    /// Display names by class index; classes past its end are called `class <c>`.
    pub names: Vec<String>,
    /// Left out of the tables: its IoU is 0 by definition.
    pub ignore_index: Option<u8>,
}

impl ClassLabels {
    /// `(class, name)` of the columns for `num_classes` per-class values, the ignore
    /// class left out; unnamed classes are called `class <c>`.
    #[must_use]
    pub fn columns(&self, num_classes: usize) -> Vec<(usize, String)> {
        (0..num_classes)
            .filter(|&c| self.ignore_index.map(usize::from) != Some(c))
            .map(|c| {
                let name = self.names.get(c).cloned();
                (c, name.unwrap_or_else(|| format!("class {c}")))
            })
            .collect()
    }
}

/// A CSV cell for a value that may be missing (empty when it is).
pub fn optional_cell(value: Option<f64>) -> String {
    value.map_or_else(String::new, |v| v.to_string())
}

/// Writes a CSV table: the `header` columns, then one `iou_<class>` column per entry
/// of the first row's per-class IoU (rows of one table share the class count).
pub fn write_class_csv(
    path: &Path,
    header: &[&str],
    rows: &[(Vec<String>, Vec<f64>)],
) -> Result<(), AlError> {
    let classes = rows.first().map_or(0, |(_, iou)| iou.len());
    write_atomic(path, |w| {
        let mut out = csv::Writer::from_writer(w);
        let names = header.iter().map(|h| (*h).to_owned());
        out.write_record(names.chain((0..classes).map(|c| format!("iou_{c}"))))?;
        for (fixed, iou) in rows {
            let cells = fixed.iter().cloned().chain(iou.iter().map(f64::to_string));
            out.write_record(cells)?;
        }
        out.flush()
    })
    .map_err(|e| AlError::io(path, e))
}
