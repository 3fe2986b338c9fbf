//! Plot output without system fonts or a second `image` version.
//!
//! The workspace builds plotters with its `ab_glyph` text backend (not `ttf`,
//! which needs fontconfig and system fonts) and without `bitmap_encoder` (which
//! pulls in image 0.24). Text therefore needs a registered font: [`register_font`]
//! registers the embedded DejaVu Sans subset, and [`render_png`] does so itself,
//! draws into a pixel buffer and encodes it with the workspace's image 0.25.
//! Other crates plot the same way:
//!
//! ```
//! use plotters::prelude::*;
//! # fn main() -> Result<(), ipp_metrics::MetricsError> {
//! let path = std::env::temp_dir().join("ipp_metrics_doc_example.png");
//! ipp_metrics::plot::render_png(&path, (320, 200), |root| {
//!     root.fill(&WHITE)?;
//!     let mut chart = ChartBuilder::on(&root)
//!         .caption("loss", (ipp_metrics::plot::FONT_FAMILY, 20))
//!         .x_label_area_size(30)
//!         .y_label_area_size(40)
//!         .build_cartesian_2d(0.0..10.0, 0.0..1.0)?;
//!     chart.configure_mesh().draw()?;
//!     chart.draw_series(LineSeries::new((0..10).map(|x| (x as f64, 1.0 / (1.0 + x as f64))), &BLUE))?;
//!     Ok(())
//! })?;
//! # Ok(()) }
//! ```
//!
//! Do not enable plotters' `ttf` feature anywhere in the workspace: it takes
//! precedence over `ab_glyph` and brings back the system-font dependency.

use crate::report::check_names;
use crate::{ConfusionMatrix, MetricsError, Result};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use plotters::style::{FontStyle, register_font as plotters_register_font};
use std::path::Path;
use std::sync::OnceLock;

/// DejaVu Sans, cut to Latin-1, Greek and a few symbols (35 KB); licence in
/// `fonts/LICENSE-DejaVu.txt`, regeneration command in `fonts/README.md`.
pub const FONT_TTF: &[u8] = include_bytes!("../fonts/DejaVuSans-subset.ttf");

/// Family name to use in plotters text styles, e.g. `(FONT_FAMILY, 16)`. The font
/// is also registered as plotters' default `"sans-serif"` so chart labels work.
pub const FONT_FAMILY: &str = "DejaVu Sans";

/// Registers [`FONT_TTF`] with plotters under [`FONT_FAMILY`] and `"sans-serif"`
/// (all styles fall back to it). Idempotent and cheap after the first call.
pub fn register_font() -> Result<()> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let ok = *REGISTERED.get_or_init(|| {
        [FONT_FAMILY, "sans-serif"]
            .iter()
            .all(|name| plotters_register_font(name, FontStyle::Normal, FONT_TTF).is_ok())
    });
    if ok {
        Ok(())
    } else {
        Err(MetricsError::Font { name: FONT_FAMILY })
    }
}

/// Draws `width x height` pixels with `draw` and writes them to `path` as an RGB PNG.
/// Registers the font first; create font descriptors inside `draw` (or after
/// [`register_font`]): plotters resolves the family when a descriptor is made.
pub fn render_png<F>(path: &Path, (width, height): (u32, u32), draw: F) -> Result<()>
where
    F: FnOnce(
        DrawingArea<BitMapBackend<'_>, Shift>,
    ) -> std::result::Result<(), Box<dyn std::error::Error + '_>>,
{
    register_font()?;
    let plot_error = |message: String| MetricsError::Plot {
        path: path.to_path_buf(),
        message,
    };
    let mut buffer = vec![255u8; width as usize * height as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut buffer, (width, height)).into_drawing_area();
        draw(root.clone()).map_err(|e| plot_error(e.to_string()))?;
        root.present().map_err(|e| plot_error(e.to_string()))?;
    }
    let image = image::RgbImage::from_raw(width, height, buffer)
        .ok_or_else(|| plot_error(format!("buffer does not hold {width}x{height} RGB pixels")))?;
    // Atomic, like every result file: a kill never leaves half a PNG.
    ipp_core::fsutil::write_png(path, &image).map_err(|e| plot_error(e.to_string()))
}

/// White (0) to dark blue (1), like matplotlib's "Blues".
fn blues(value: f64) -> RGBColor {
    let t = value.clamp(0.0, 1.0);
    let lerp = |a: f64, b: f64| (a + (b - a) * t).round() as u8;
    RGBColor(lerp(247.0, 8.0), lerp(251.0, 48.0), lerp(255.0, 107.0))
}

/// Pixel size of one matrix cell.
const CELL: i32 = 64;
/// Font size of the class labels.
const LABEL_SIZE: u32 = 15;

/// Writes the row-normalised confusion matrix as a PNG heat map: rows = ground
/// truth (each row sums to 1, so the diagonal is the recall), columns =
/// prediction, every cell labelled with its fraction. `class_names` default to
/// the class indices; the ignore class is marked "(ignored)".
pub fn write_confusion_png(
    confusion: &ConfusionMatrix,
    class_names: Option<&[String]>,
    path: &Path,
) -> Result<()> {
    let k = confusion.num_classes();
    if let Some(names) = class_names {
        check_names(names, k)?;
    }
    let labels: Vec<String> = (0..k)
        .map(|c| {
            let name = class_names.map_or_else(|| c.to_string(), |n| n[c].clone());
            if confusion
                .ignore_index()
                .is_some_and(|i| usize::from(i) == c)
            {
                format!("{name} (ignored)")
            } else {
                name
            }
        })
        .collect();
    let fractions = confusion.row_normalised();
    let counts = confusion.counts();

    register_font()?;
    let label_width = labels
        .iter()
        .map(|l| {
            (FONT_FAMILY, LABEL_SIZE)
                .into_font()
                .box_size(l)
                .map_or(0, |(w, _)| w)
        })
        .max()
        .unwrap_or(0) as i32;
    let kk = k as i32;
    let left = label_width + 20;
    let top = 60;
    let bottom = label_width + 50;
    let right = 20;
    let size = (
        (left + kk * CELL + right).max(460) as u32,
        (top + kk * CELL + bottom) as u32,
    );
    render_png(path, size, |root| {
        // Font descriptors look the font up when created, so only after registration.
        let value_font = (FONT_FAMILY, 16).into_font();
        let label_font = TextStyle::from((FONT_FAMILY, LABEL_SIZE).into_font());
        root.fill(&WHITE)?;
        root.draw(&Text::new(
            "Confusion matrix (rows: ground truth, row-normalised)",
            (10, 12),
            (FONT_FAMILY, 18).into_font(),
        ))?;
        for (r, row_label) in labels.iter().enumerate() {
            let y0 = top + r as i32 * CELL;
            for c in 0..k {
                let x0 = left + c as i32 * CELL;
                let value = fractions[(r, c)];
                root.draw(&Rectangle::new(
                    [(x0, y0), (x0 + CELL, y0 + CELL)],
                    blues(value).filled(),
                ))?;
                let colour = if value > 0.5 { WHITE } else { BLACK };
                let text = if counts[(r, c)] == 0 {
                    "0".to_owned()
                } else {
                    format!("{value:.2}")
                };
                root.draw(&Text::new(
                    text,
                    (x0 + CELL / 2, y0 + CELL / 2),
                    value_font
                        .clone()
                        .color(&colour)
                        .pos(Pos::new(HPos::Center, VPos::Center)),
                ))?;
            }
            root.draw(&Text::new(
                row_label.clone(),
                (left - 8, y0 + CELL / 2),
                label_font.clone().pos(Pos::new(HPos::Right, VPos::Center)),
            ))?;
        }
        let grid_bottom = top + kk * CELL;
        for (c, label) in labels.iter().enumerate() {
            root.draw(&Text::new(
                label.clone(),
                (left + c as i32 * CELL + CELL / 2, grid_bottom + 8),
                label_font
                    .transform(FontTransform::Rotate270)
                    .pos(Pos::new(HPos::Right, VPos::Center)),
            ))?;
        }
        root.draw(&Rectangle::new(
            [(left, top), (left + kk * CELL, grid_bottom)],
            BLACK.stroke_width(1),
        ))?;
        root.draw(&Text::new(
            "prediction",
            (left + kk * CELL / 2, size.1 as i32 - 18),
            label_font.clone().pos(Pos::new(HPos::Center, VPos::Center)),
        ))?;
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::arr2;

    fn potsdam_like() -> ConfusionMatrix {
        ConfusionMatrix::from_counts(
            arr2(&[
                [50, 10, 5, 5, 5, 0, 2],
                [3, 800, 40, 10, 5, 2, 20],
                [1, 30, 900, 5, 5, 0, 5],
                [2, 20, 10, 600, 90, 0, 10],
                [0, 10, 10, 100, 500, 0, 5],
                [0, 5, 2, 0, 0, 40, 3],
                [1, 20, 5, 10, 10, 0, 0],
            ]),
            Some(0),
        )
        .unwrap()
    }

    fn names() -> Vec<String> {
        [
            "boundary",
            "impervious",
            "building",
            "low veg.",
            "tree",
            "car",
            "clutter",
        ]
        .map(String::from)
        .to_vec()
    }

    #[test]
    fn heat_map_png_is_written_with_cell_colours_and_text() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("confusion.png");
        let m = potsdam_like();
        write_confusion_png(&m, Some(&names()), &path).unwrap();
        let img = image::open(&path).unwrap().to_rgb8();
        // Layout: labels on the left (as wide as the longest name), 7 cells, 20 px margin.
        let left = img.width() - 20 - 7 * 64;
        assert!((100..300).contains(&left), "label column {left} px");
        assert!(img.height() > 60 + 7 * 64 + left);
        // Top-left corner of cell (row 2, col 2) has its row-normalised colour.
        let fraction = m.row_normalised()[(2, 2)];
        let RGBColor(r, g, b) = blues(fraction);
        assert_eq!(
            img.get_pixel(left + 2 * 64 + 2, 60 + 2 * 64 + 2).0,
            [r, g, b]
        );
        // The label column holds rendered glyphs (dark pixels), so the embedded font works.
        let dark_labels = (0..left - 2)
            .flat_map(|x| (60..60 + 7 * 64).map(move |y| (x, y)))
            .filter(|&(x, y)| img.get_pixel(x, y).0.iter().all(|&c| c < 100))
            .count();
        assert!(dark_labels > 200, "only {dark_labels} dark label pixels");
        // An empty matrix (all rows without pixels) still renders, at the minimum width.
        let empty = ConfusionMatrix::new(2).unwrap();
        write_confusion_png(&empty, None, &path).unwrap();
        assert_eq!(image::open(&path).unwrap().width(), 460);
    }

    #[test]
    fn heat_map_rejects_wrong_name_count() {
        let path = std::env::temp_dir().join("never_written.png");
        let err = write_confusion_png(&potsdam_like(), Some(&names()[..3]), &path).unwrap_err();
        assert!(matches!(
            err,
            MetricsError::ClassNames {
                expected: 7,
                got: 3
            }
        ));
    }
}
