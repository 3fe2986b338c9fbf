//! ISPRS Potsdam: a grid of RGB and colour-label TIFF tiles stitched into one world.

use crate::config::{AnnoFormat, PotsdamConfig};
use crate::image_io::{read_labels, read_rgb, resize_nearest};
use crate::{Result, World, WorldError};
use image::imageops::{self, FilterType};
use image::{GrayImage, RgbImage};
use ipp_core::{ConfigError, Palette};
use std::path::{Path, PathBuf};

/// The public ISPRS release's names first, then the reference code's.
const PREFIXES: [&str; 2] = ["top_potsdam_", "potsdam_"];

/// Finds `{prefix}{id}_{kind}.tif` in `dir`, or names the file expected.
fn tile_path(dir: &Path, id: &str, kind: &str) -> Result<PathBuf> {
    let candidates: Vec<PathBuf> = PREFIXES
        .iter()
        .map(|p| dir.join(format!("{p}{id}_{kind}.tif")))
        .collect();
    candidates
        .iter()
        .find(|p| p.is_file())
        .cloned()
        .ok_or_else(|| WorldError::MissingFile {
            what: if kind == "RGB" {
                "RGB tile"
            } else {
                "label tile"
            },
            path: candidates[0].clone(),
        })
}

/// Loads and stitches the tiles of `cfg.orth_tile_list` (row by row). Each tile is
/// resized to `cfg.resize` when `resize_flag` is set: RGB with a triangle filter
/// whose support widens with the scale (area-like when shrinking), labels decoded
/// to class indices at full resolution and then resized by nearest neighbour. All
/// tiles must share the first tile's size. Each label tile may have up to
/// `max_off_fraction` off-palette pixels (class 0 then, counted in the world).
pub fn load(cfg: &PotsdamConfig, gsd: f64, max_off_fraction: f64) -> Result<World> {
    let palette = Palette::potsdam();
    let mut off_palette = 0;
    let rows = cfg.orth_tile_list.len();
    let cols = cfg.orth_tile_list.first().map_or(0, Vec::len);
    let mut tile_size: Option<([u32; 2], PathBuf)> = None;
    let mut world_rgb: Option<RgbImage> = None;
    let mut world_labels: Option<GrayImage> = None;
    for (r, row) in cfg.orth_tile_list.iter().enumerate() {
        if row.len() != cols {
            return Err(ConfigError::new(
                "simulator.potsdam.orth_tile_list",
                &cfg.orth_tile_list,
                format!("row {r} has {} tiles, row 0 has {cols}", row.len()),
            )
            .into());
        }
        for (c, id) in row.iter().enumerate() {
            let rgb_path = tile_path(&cfg.path_to_orthomosaic, id, "RGB")?;
            let anno_path = tile_path(&cfg.path_to_anno, id, "label")?;
            let rgb = read_rgb(&rgb_path, "RGB tile")?;
            let (labels, off) =
                read_labels(&anno_path, AnnoFormat::Colour, &palette, max_off_fraction)?;
            off_palette += off;
            let size: [u32; 2] = rgb.dimensions().into();
            if labels.dimensions() != rgb.dimensions() {
                return Err(WorldError::SizeMismatch {
                    path: anno_path,
                    found: labels.dimensions().into(),
                    expected: size,
                    expected_from: rgb_path.display().to_string(),
                });
            }
            match &tile_size {
                None => tile_size = Some((size, rgb_path.clone())),
                Some((first, first_path)) if *first != size => {
                    return Err(WorldError::SizeMismatch {
                        path: rgb_path,
                        found: size,
                        expected: *first,
                        expected_from: first_path.display().to_string(),
                    });
                }
                Some(_) => {}
            }
            let (rgb, labels) = if cfg.resize_flag && size != cfg.resize {
                let [w, h] = cfg.resize;
                (
                    imageops::resize(&rgb, w, h, FilterType::Triangle),
                    resize_nearest(&labels, w, h),
                )
            } else {
                (rgb, labels)
            };
            let (tw, th) = rgb.dimensions();
            let out_rgb =
                world_rgb.get_or_insert_with(|| RgbImage::new(tw * cols as u32, th * rows as u32));
            let out_labels = world_labels
                .get_or_insert_with(|| GrayImage::new(tw * cols as u32, th * rows as u32));
            let (x, y) = (i64::from(tw) * c as i64, i64::from(th) * r as i64);
            imageops::replace(out_rgb, &rgb, x, y);
            imageops::replace(out_labels, &labels, x, y);
        }
    }
    match (world_rgb, world_labels) {
        (Some(rgb), Some(labels)) => {
            Ok(World::new(rgb, labels, gsd, palette)?.with_off_palette_pixels(off_palette))
        }
        _ => Err(ConfigError::new(
            "simulator.potsdam.orth_tile_list",
            &cfg.orth_tile_list,
            "lists no tiles",
        )
        .into()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use image::Rgb;

    /// Writes a `w x h` tile pair whose left half is building, right half road;
    /// the RGB carries the tile's grid position so stitching order is visible.
    fn write_tile(dir: &Path, name: &str, w: u32, h: u32, tag: u8) {
        let p = Palette::potsdam();
        let rgb = RgbImage::from_fn(w, h, |_, _| Rgb([tag, 100, 200]));
        let label = RgbImage::from_fn(w, h, |x, _| {
            Rgb(p.colour(if x < w / 2 { 2 } else { 1 }).unwrap())
        });
        rgb.save(dir.join(format!("{name}_RGB.tif"))).unwrap();
        label.save(dir.join(format!("{name}_label.tif"))).unwrap();
    }

    fn cfg(dir: &Path, ids: &[&[&str]], resize: Option<[u32; 2]>) -> PotsdamConfig {
        PotsdamConfig {
            path_to_orthomosaic: dir.to_owned(),
            path_to_anno: dir.to_owned(),
            orth_tile_list: ids
                .iter()
                .map(|r| r.iter().map(|s| (*s).to_owned()).collect())
                .collect(),
            resize_flag: resize.is_some(),
            resize: resize.unwrap_or([1, 1]),
        }
    }

    #[test]
    fn stitches_both_naming_schemes_and_resizes_labels_by_nearest() {
        let dir = tempfile::tempdir().unwrap();
        write_tile(dir.path(), "top_potsdam_2_10", 30, 20, 10);
        write_tile(dir.path(), "potsdam_2_11", 30, 20, 20);
        write_tile(dir.path(), "top_potsdam_3_10", 30, 20, 30);
        write_tile(dir.path(), "top_potsdam_3_11", 30, 20, 40);
        let ids: &[&[&str]] = &[&["2_10", "2_11"], &["3_10", "3_11"]];
        let w = load(&cfg(dir.path(), ids, Some([15, 10])), 0.15, 0.0).unwrap();
        assert_eq!((w.width(), w.height()), (30, 20));
        // Tile order: row-major, tags 10, 20 / 30, 40.
        assert_eq!(w.rgb().get_pixel(3, 3)[0], 10);
        assert_eq!(w.rgb().get_pixel(18, 3)[0], 20);
        assert_eq!(w.rgb().get_pixel(3, 13)[0], 30);
        assert_eq!(w.rgb().get_pixel(29, 19)[0], 40);
        // Labels stay pure classes: 7 building columns then 8 road columns per tile.
        let row: Vec<u8> = (0..15).map(|x| w.labels().get_pixel(x, 0)[0]).collect();
        assert_eq!(row, [vec![2; 7], vec![1; 8]].concat());
        let f = w.class_fractions();
        assert!((f[1] - 8.0 / 15.0).abs() < 1e-12 && (f[2] - 7.0 / 15.0).abs() < 1e-12);
        // Without resizing, the full tiles are stitched.
        let w = load(&cfg(dir.path(), ids, None), 0.05, 0.0).unwrap();
        assert_eq!((w.width(), w.height()), (60, 40));
    }

    #[test]
    fn errors_name_the_file() {
        let dir = tempfile::tempdir().unwrap();
        write_tile(dir.path(), "top_potsdam_2_10", 8, 8, 1);
        write_tile(dir.path(), "top_potsdam_2_11", 8, 6, 1);
        let err = load(&cfg(dir.path(), &[&["2_10", "2_12"]], None), 0.1, 0.0)
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("RGB tile not found") && err.contains("top_potsdam_2_12_RGB.tif"),
            "{err}"
        );
        let err = load(&cfg(dir.path(), &[&["2_10", "2_11"]], None), 0.1, 0.0)
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("top_potsdam_2_11_RGB.tif") && err.contains("8x6"),
            "{err}"
        );

        let mut bad = RgbImage::from_pixel(8, 8, Rgb([255, 255, 255]));
        bad.put_pixel(0, 0, Rgb([128, 128, 128]));
        bad.put_pixel(1, 0, Rgb([128, 128, 128]));
        bad.save(dir.path().join("top_potsdam_2_10_label.tif"))
            .unwrap();
        let err = load(&cfg(dir.path(), &[&["2_10"]], None), 0.1, 0.01)
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("2 of 64 label pixels")
                && err.contains("(128,128,128) x2")
                && err.contains("2_10_label.tif"),
            "{err}"
        );
        // Within the tolerance the stray pixels load as ignore and are counted.
        let w = load(&cfg(dir.path(), &[&["2_10"]], None), 0.1, 0.05).unwrap();
        assert_eq!(w.off_palette_pixels(), 2);
        assert_eq!(w.labels().get_pixel(0, 0).0[0], 0);
    }
}
