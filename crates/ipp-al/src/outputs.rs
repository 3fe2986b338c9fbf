//! Files a person looks at: the flown path over the semantic map, the learning
//! curve, `metrics.{json,csv}` and `summary.md` linking them.

use crate::records::{learning_curve, write_metrics};
use crate::{AlError, LoopConfig, MissionLog, RetrainFrom, RunDir, RunState};
use image::{Rgb, RgbImage, imageops};
use imageproc::drawing::{draw_filled_circle_mut, draw_hollow_rect_mut, draw_line_segment_mut};
use imageproc::rect::Rect as PixelRect;
use ipp_core::fsutil::{write_atomic, write_png};
use ipp_core::{Camera, Grid};
use ipp_metrics::curves::{Panel, Series, plot_curves};
use std::fmt::Write as _;
use std::path::Path;

/// Longest side of the path plot, pixels.
const PATH_PLOT_SIZE: u32 = 1000;

/// Draws the mission's footprints, path and start over the semantic map PNG
/// `semantic_png` and writes `path.png` beside it.
pub fn write_path_png(
    semantic_png: &Path,
    log: &MissionLog,
    grid: &Grid,
    camera: &Camera,
) -> Result<(), AlError> {
    let map = image::open(semantic_png)
        .map_err(|cause| AlError::Image {
            path: semantic_png.to_path_buf(),
            cause,
        })?
        .to_rgb8();
    let scale = f64::from(PATH_PLOT_SIZE) / f64::from(map.width().max(map.height()));
    let (w, h) = (
        (f64::from(map.width()) * scale).round().max(1.0) as u32,
        (f64::from(map.height()) * scale).round().max(1.0) as u32,
    );
    let mut img: RgbImage = imageops::resize(&map, w, h, imageops::FilterType::Nearest);
    let px = |x: f64, y: f64| ((x / grid.gsd * scale) as f32, (y / grid.gsd * scale) as f32);
    let ink = Rgb([20, 20, 20]);
    for s in &log.steps {
        let fp = camera.footprint(&s.pose);
        let (x0, y0) = px(fp.x0, fp.y0);
        let (x1, y1) = px(fp.x1, fp.y1);
        let rect = PixelRect::at(x0 as i32, y0 as i32)
            .of_size(((x1 - x0) as u32).max(1), ((y1 - y0) as u32).max(1));
        draw_hollow_rect_mut(&mut img, rect, Rgb([255, 140, 0]));
    }
    for pair in log.steps.windows(2) {
        let a = px(pair[0].pose.x, pair[0].pose.y);
        let b = px(pair[1].pose.x, pair[1].pose.y);
        draw_line_segment_mut(&mut img, a, b, ink);
        draw_line_segment_mut(&mut img, (a.0 + 1.0, a.1), (b.0 + 1.0, b.1), ink);
    }
    for (i, s) in log.steps.iter().enumerate() {
        let (x, y) = px(s.pose.x, s.pose.y);
        let colour = if i == 0 { Rgb([0, 200, 0]) } else { ink };
        draw_filled_circle_mut(
            &mut img,
            (x as i32, y as i32),
            if i == 0 { 7 } else { 3 },
            colour,
        );
    }
    let path = semantic_png.with_file_name("path.png");
    write_png(&path, &img).map_err(|e| AlError::io(&path, e))
}

/// Rewrites the run-level outputs from the journal: metrics, learning curve (once a
/// network is evaluated: a run without a test set has none), summary
/// (`about_learner` is [`Learner::describe`](crate::Learner::describe)).
pub fn write_run_outputs(
    dir: &RunDir,
    state: &RunState,
    cfg: &LoopConfig<'_>,
    about_learner: &str,
) -> Result<(), AlError> {
    write_metrics(dir.root(), state)?;
    let curve = learning_curve(state);
    if !curve.is_empty() {
        let series = |f: fn(&crate::CurvePoint) -> f64| Series {
            name: cfg.planner.kind.name().to_owned(),
            points: curve
                .iter()
                .map(|p| (p.labelled_images as f64, 100.0 * f(p), 0.0))
                .collect(),
        };
        let panels = [
            Panel {
                x_label: "labelled images".into(),
                y_label: "mIoU [%]".into(),
                series: vec![series(|p| p.miou)],
            },
            Panel {
                x_label: "labelled images".into(),
                y_label: "accuracy [%]".into(),
                series: vec![series(|p| p.accuracy)],
            },
        ];
        plot_curves(
            &dir.file("learning_curve.png"),
            &format!("{} planner, seed {}", cfg.planner.kind.name(), cfg.seed),
            &panels,
        )?;
    }
    let summary = dir.file("summary.md");
    let text = summary_markdown(state, cfg, about_learner, !curve.is_empty());
    write_atomic(&summary, |w| w.write_all(text.as_bytes())).map_err(|e| AlError::io(&summary, e))
}

/// The results table as Markdown rows (also printed at the end of `ipp run`): one row
/// per training, its test scores where there is a test set.
#[must_use]
pub fn results_table(state: &RunState) -> String {
    let mut t = String::from(
        "| after | labelled images | mIoU [%] | accuracy [%] | ECE [%] | macro F1 [%] |\n|---|---|---|---|---|---|\n",
    );
    for (mission, r) in state.evaluations() {
        let after = mission.map_or("pretraining".to_owned(), |m| format!("mission {m}"));
        let scores = r.report.as_ref().map_or_else(
            || "not evaluated | | | ".to_owned(),
            |p| {
                format!(
                    "{:.2} | {:.2} | {:.2} | {:.2}",
                    100.0 * p.miou,
                    100.0 * p.accuracy,
                    100.0 * p.ece,
                    100.0 * p.macro_f1
                )
            },
        );
        let _ = writeln!(t, "| {after} | {} | {scores} |", r.labelled_images);
    }
    t
}

fn summary_markdown(
    state: &RunState,
    cfg: &LoopConfig<'_>,
    about_learner: &str,
    evaluated: bool,
) -> String {
    let curve = if evaluated {
        "![learning curve](learning_curve.png)"
    } else {
        "No test set (`evaluation.enabled: false`): each retraining ran its epoch cap and kept its last weights, and no network was scored."
    };
    let mut s = format!(
        "# Active-learning run\n\nPlanner `{}`, seed {}, {} missions of {:.0} s, each followed by a retraining \
         from {}; world {}x{} px at {} m/px; {about_learner}. Full configuration: [config.yaml](config.yaml).\n\n\
         {curve}\n\n{}\n\
         Metrics per evaluation: [metrics.csv](metrics.csv), [metrics.json](metrics.json).\n\n## Missions\n\n",
        cfg.planner.kind.name(),
        cfg.seed,
        cfg.active_learning.num_missions,
        cfg.active_learning.budget,
        match cfg.active_learning.retrain_from {
            RetrainFrom::Pretrained => "the pretrained network",
            RetrainFrom::PreviousMission => "the previous mission's network",
        },
        cfg.simulator.world_range[0],
        cfg.simulator.world_range[1],
        cfg.simulator.gsd,
        results_table(state),
    );
    for m in state.missions.iter().filter(|m| m.flown) {
        let d = format!("missions/mission_{:02}", m.mission);
        let _ = write!(
            s,
            "### Mission {}: {} images\n\n| path | semantic map | uncertainty (MI) |\n|---|---|---|\n\
             | ![path]({d}/path.png) | ![semantic]({d}/semantic.png) | ![uncertainty]({d}/uncertainty.png) |\n\n\
             Arrays: `{d}/semantic_mean.npy` (K x H x W), `{d}/variance.npy`, `{d}/uncertainty.npy`, `{d}/hits.npy`, poses in \
             `{d}/poses.npy` / `{d}/poses.csv`.\n\n",
            m.mission,
            m.steps.len()
        );
    }
    s
}
