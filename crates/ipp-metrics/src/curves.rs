//! Learning curves over seeds: their mean ± std ([`mean_std`]) and charts of them, one
//! panel per metric, one line per planner or case, with a shaded ±1 std band when
//! several seeds stand behind a line. A single run plots one line, a comparison of
//! planners one per planner, a network study one per case; all go through [`plot_curves`].

use crate::MetricsError;
use crate::plot::{FONT_FAMILY, render_png};
use plotters::prelude::*;
use std::path::Path;

/// One line: `(labelled images, mean, std)` points in increasing x.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// Its legend entry (a planner, a study's case).
    pub name: String,
    /// `(x, mean, std)`, mean and std in percent; the ±1 std band is drawn only when
    /// some std is positive.
    pub points: Vec<(f64, f64, f64)>,
}

/// One chart: a metric (in percent) against `x_label` (labelled images, MC samples, ...).
#[derive(Debug, Clone, PartialEq)]
pub struct Panel {
    /// The x axis's caption.
    pub x_label: String,
    /// The y axis's caption (its range lies within 0 to 100).
    pub y_label: String,
    /// The lines, coloured in order (eight colours, then repeating).
    pub series: Vec<Series>,
}

const COLOURS: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
];

/// Draws the panels side by side into a PNG at `path`.
pub fn plot_curves(path: &Path, title: &str, panels: &[Panel]) -> Result<(), MetricsError> {
    let width = 560 * panels.len().max(1) as u32;
    render_png(path, (width, 460), |root| {
        root.fill(&WHITE)?;
        let root = root.titled(title, (FONT_FAMILY, 22))?;
        let areas = root.split_evenly((1, panels.len().max(1)));
        for (panel, area) in panels.iter().zip(areas) {
            let points = || panel.series.iter().flat_map(|s| s.points.iter());
            let x_max = points().map(|p| p.0).fold(1.0, f64::max);
            let (lo, hi) = points().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
                (lo.min(p.1 - p.2), hi.max(p.1 + p.2))
            });
            let (lo, hi) = if lo.is_finite() {
                (lo, hi)
            } else {
                (0.0, 100.0)
            };
            let pad = ((hi - lo) * 0.08).max(1.0);
            let mut chart = ChartBuilder::on(&area)
                .margin(12)
                .x_label_area_size(40)
                .y_label_area_size(52)
                .build_cartesian_2d(
                    0.0..x_max * 1.03,
                    (lo - pad).max(0.0)..(hi + pad).min(100.0),
                )?;
            chart
                .configure_mesh()
                .x_desc(panel.x_label.as_str())
                .y_desc(panel.y_label.as_str())
                .label_style((FONT_FAMILY, 14))
                .axis_desc_style((FONT_FAMILY, 15))
                .draw()?;
            for (i, series) in panel.series.iter().enumerate() {
                let colour = COLOURS[i % COLOURS.len()];
                if series.points.iter().any(|p| p.2 > 0.0) {
                    let upper = series.points.iter().map(|p| (p.0, p.1 + p.2));
                    let lower = series.points.iter().rev().map(|p| (p.0, p.1 - p.2));
                    chart.draw_series(std::iter::once(Polygon::new(
                        upper.chain(lower).collect::<Vec<_>>(),
                        colour.mix(0.18).filled(),
                    )))?;
                }
                chart
                    .draw_series(LineSeries::new(
                        series.points.iter().map(|p| (p.0, p.1)),
                        colour.stroke_width(2),
                    ))?
                    .label(series.name.as_str())
                    .legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 18, y)], colour.stroke_width(2))
                    });
                chart.draw_series(
                    series
                        .points
                        .iter()
                        .map(|p| Circle::new((p.0, p.1), 3, colour.filled())),
                )?;
            }
            chart
                .configure_series_labels()
                .position(SeriesLabelPosition::LowerRight)
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK.mix(0.4))
                .label_font((FONT_FAMILY, 14))
                .draw()?;
        }
        Ok(())
    })
}

/// Mean and (population) standard deviation.
#[must_use]
pub fn mean_std(values: &[f64]) -> (f64, f64) {
    if values.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    let n = values.len() as f64;
    let mean = values.iter().sum::<f64>() / n;
    let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n;
    (mean, var.sqrt())
}

/// [`mean_std`] of each column of equally long rows (per-class IoU over seeds).
#[must_use]
pub fn mean_std_columns(rows: &[&[f64]]) -> Vec<(f64, f64)> {
    let columns = rows.first().map_or(0, |r| r.len());
    (0..columns)
        .map(|c| {
            mean_std(
                &rows
                    .iter()
                    .filter_map(|r| r.get(c).copied())
                    .collect::<Vec<_>>(),
            )
        })
        .collect()
}

/// A fraction's mean ± std in percent with two decimals; `-` when undefined.
pub fn percent_pm((mean, std): (f64, f64)) -> String {
    if mean.is_finite() {
        format!("{:.2} ± {:.2}", 100.0 * mean, 100.0 * std)
    } else {
        "-".into()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn writes_a_decodable_png() {
        let tmp = tempfile::tempdir().unwrap();
        let path = tmp.path().join("curve.png");
        let series = |name: &str, off: f64, std: f64| Series {
            name: name.into(),
            points: (0..5)
                .map(|i| (i as f64 * 20.0, 40.0 + off + i as f64 * 3.0, std))
                .collect(),
        };
        let panels = [
            Panel {
                x_label: "labelled images".into(),
                y_label: "mIoU [%]".into(),
                series: vec![series("a", 0.0, 2.0), series("b", 5.0, 0.0)],
            },
            Panel {
                x_label: "labelled images".into(),
                y_label: "accuracy [%]".into(),
                series: vec![series("a", 20.0, 1.0)],
            },
        ];
        plot_curves(&path, "test", &panels).unwrap();
        let img = image::open(&path).unwrap();
        assert_eq!(img.width(), 1120);
    }

    #[test]
    fn mean_and_std() {
        let (m, s) = mean_std(&[1.0, 3.0]);
        assert!((m - 2.0).abs() < 1e-12 && (s - 1.0).abs() < 1e-12);
    }
}
