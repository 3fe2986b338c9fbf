//! The generic world: any RGB orthomosaic with a label image of the same size.

use crate::config::GenericConfig;
use crate::image_io::{read_labels, read_rgb};
use crate::{Result, World, WorldError};
use ipp_core::WithinSection;

/// Reads an RGB image + label image pair (`simulator.generic`). Up to
/// `max_off_palette_fraction` of the label pixels may have colours outside the
/// palette; they become class 0 (ignore), counted in [`World::off_palette_pixels`].
pub fn load_generic(cfg: &GenericConfig, gsd: f64, max_off_palette_fraction: f64) -> Result<World> {
    let palette = cfg.palette().within("simulator.generic")?;
    let rgb = read_rgb(&cfg.path_to_orthomosaic, "orthomosaic")?;
    let (labels, off) = read_labels(
        &cfg.path_to_anno,
        cfg.anno_format,
        &palette,
        max_off_palette_fraction,
    )?;
    if labels.dimensions() != rgb.dimensions() {
        return Err(WorldError::SizeMismatch {
            path: cfg.path_to_anno.clone(),
            found: labels.dimensions().into(),
            expected: rgb.dimensions().into(),
            expected_from: cfg.path_to_orthomosaic.display().to_string(),
        });
    }
    Ok(World::new(rgb, labels, gsd, palette)?.with_off_palette_pixels(off))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::AnnoFormat;
    use image::{GrayImage, Luma, Rgb, RgbImage};
    use ipp_core::Palette;
    use std::path::Path;

    fn tiny_rgb() -> RgbImage {
        RgbImage::from_fn(6, 4, |x, y| Rgb([x as u8 * 40, y as u8 * 60, 7]))
    }

    #[test]
    fn index_labels_and_their_errors() {
        let dir = tempfile::tempdir().unwrap();
        let rgb_path = dir.path().join("a.png");
        let anno = dir.path().join("l.png");
        tiny_rgb().save(&rgb_path).unwrap();
        let mut labels = GrayImage::from_pixel(6, 4, Luma([2]));
        labels.save(&anno).unwrap();
        let cfg = GenericConfig {
            path_to_orthomosaic: rgb_path.clone(),
            path_to_anno: anno.clone(),
            anno_format: AnnoFormat::Index,
            palette: None,
        };
        assert_eq!(
            load_generic(&cfg, 1.0, 0.0).unwrap().class_fractions()[2],
            1.0
        );
        labels.put_pixel(0, 0, Luma([9]));
        labels.put_pixel(1, 0, Luma([8]));
        labels.save(&anno).unwrap();
        let err = load_generic(&cfg, 1.0, 0.0).unwrap_err().to_string();
        assert!(
            err.contains("2 pixels have class index 9") && err.contains("l.png"),
            "{err}"
        );
        GrayImage::new(5, 4).save(&anno).unwrap();
        let err = load_generic(&cfg, 1.0, 0.0).unwrap_err().to_string();
        assert!(err.contains("5x4") && err.contains("6x4"), "{err}");
        let missing = GenericConfig {
            path_to_orthomosaic: dir.path().join("nope.png"),
            ..cfg
        };
        let err = load_generic(&missing, 1.0, 0.0).unwrap_err().to_string();
        assert!(
            err.contains("orthomosaic not found") && err.contains("nope.png"),
            "{err}"
        );
    }

    /// A 480 x 480 colour label image (half building, half road) with `stray`
    /// off-palette pixels, and the generic config that loads it.
    fn stray_pixel_world(dir: &Path, stray: u32) -> GenericConfig {
        let p = Palette::potsdam();
        let mut labels = RgbImage::from_fn(480, 480, |x, _| {
            Rgb(p.colour(if x < 240 { 2 } else { 1 }).unwrap())
        });
        for i in 0..stray {
            labels.put_pixel(i % 480, i / 480, Rgb([128, 64, 32]));
        }
        let (rgb, anno) = (dir.join("rgb.png"), dir.join("labels.png"));
        RgbImage::new(480, 480).save(&rgb).unwrap();
        labels.save(&anno).unwrap();
        GenericConfig {
            path_to_orthomosaic: rgb,
            path_to_anno: anno,
            ..GenericConfig::default()
        }
    }

    #[test]
    fn a_few_off_palette_pixels_become_ignore_too_many_are_refused() {
        let dir = tempfile::tempdir().unwrap();
        let cfg = stray_pixel_world(dir.path(), 4);
        let w = load_generic(&cfg, 0.25, 0.05).unwrap();
        assert_eq!(w.off_palette_pixels(), 4);
        assert_eq!(w.labels().get_pixel(3, 0).0[0], 0, "stray pixel -> ignore");
        assert_eq!(w.labels().get_pixel(4, 0).0[0], 2);
        // No tolerance at all: the same 4 pixels are refused.
        assert!(load_generic(&cfg, 0.25, 0.0).is_err());

        let cfg = stray_pixel_world(dir.path(), 480 * 48);
        let err = load_generic(&cfg, 0.25, 0.05).unwrap_err().to_string();
        for needle in [
            "labels.png",
            "23040 of 230400",
            "(10.00 %)",
            "(128,64,32)",
            "simulator.max_off_palette_fraction",
        ] {
            assert!(err.contains(needle), "'{needle}' not in: {err}");
        }
    }
}
