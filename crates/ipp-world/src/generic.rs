//! The generic world: any orthomosaic with a label image of the same size.

use crate::config::GenericConfig;
use crate::image_io::{open_image, read_labels, read_orthomosaic};
use crate::{Result, World, WorldError};
use ipp_core::WithinSection;

/// Reads an orthomosaic + label image pair (`simulator.generic`): the configured
/// `bands` of the orthomosaic as RGB, the labels through the palette or, when set,
/// the `class_merge` table. Up to `max_off_palette_fraction` of the label pixels may
/// have colours outside the palette (or labels in no merge row); they become class 0
/// (ignore), counted in [`World::off_palette_pixels`].
pub fn load_generic(cfg: &GenericConfig, gsd: f64, max_off_palette_fraction: f64) -> Result<World> {
    let palette = cfg.palette().within("simulator.generic")?;
    let merge = cfg.merge_table(&palette).within("simulator.generic")?;
    let rgb = read_orthomosaic(&cfg.path_to_orthomosaic, cfg.bands)?;
    let (labels, off) = match merge {
        None => read_labels(
            &cfg.path_to_anno,
            cfg.anno_format,
            &palette,
            max_off_palette_fraction,
        )?,
        Some(table) => table.decode(
            open_image(&cfg.path_to_anno, "label image")?,
            &cfg.path_to_anno,
            max_off_palette_fraction,
        )?,
    };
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
    use crate::config::{AnnoFormat, ClassMerge};
    use crate::{SimulatorConfig, WorldKind, rit18_class_merge, rit18_palette};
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
            ..GenericConfig::default()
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

    /// Writes a `width` x `height` TIFF of `C`'s samples plus `extra` unspecified bands
    /// per pixel (a grey `C` with extra bands is what a multispectral mosaic looks like).
    fn write_tiff<C: tiff::encoder::colortype::ColorType>(
        path: &Path,
        width: u32,
        height: u32,
        extra: usize,
        data: &[C::Inner],
    ) where
        [C::Inner]: tiff::encoder::TiffValue,
    {
        let file = std::fs::File::create(path).unwrap();
        let mut encoder = tiff::encoder::TiffEncoder::new(file).unwrap();
        let mut image = encoder.new_image::<C>(width, height).unwrap();
        if extra > 0 {
            let unspecified = vec![tiff::tags::ExtraSamples::Unspecified; extra];
            image.extra_samples(&unspecified).unwrap();
        }
        image.write_data(data).unwrap();
    }

    /// An uncompressed little-endian TIFF of `bands` 8-bit grey planes stored one after
    /// the other (PlanarConfiguration 2), which the tiff crate's encoder does not write.
    fn planar_tiff(width: u16, height: u16, bands: u16, planes: &[u8]) -> Vec<u8> {
        let plane = u32::from(width) * u32::from(height);
        let arrays = 8 + 2 + 10 * 12 + 4;
        let data = arrays + 8 * u32::from(bands);
        let short = |tag: u16, v: u16| (tag, 3u16, 1u32, u32::from(v));
        let entries = [
            short(256, width),
            short(257, height),
            short(258, 8),
            short(259, 1),
            short(262, 1),
            (273, 4, u32::from(bands), arrays),
            short(277, bands),
            (278, 4, 1, u32::from(height)),
            (279, 4, u32::from(bands), arrays + 4 * u32::from(bands)),
            short(284, 2),
        ];
        let mut out = b"II*\0".to_vec();
        out.extend(8u32.to_le_bytes());
        out.extend((entries.len() as u16).to_le_bytes());
        for (tag, kind, count, value) in entries {
            out.extend(tag.to_le_bytes());
            out.extend(kind.to_le_bytes());
            out.extend(count.to_le_bytes());
            out.extend(value.to_le_bytes());
        }
        out.extend(0u32.to_le_bytes());
        out.extend((0..u32::from(bands)).flat_map(|b| (data + b * plane).to_le_bytes()));
        out.extend((0..bands).flat_map(|_| plane.to_le_bytes()));
        out.extend(planes);
        out
    }

    /// A generic config over `ortho` and `anno`, index labels.
    fn pair(ortho: &Path, anno: &Path) -> GenericConfig {
        GenericConfig {
            path_to_orthomosaic: ortho.to_owned(),
            path_to_anno: anno.to_owned(),
            anno_format: AnnoFormat::Index,
            ..GenericConfig::default()
        }
    }

    #[test]
    fn multiband_tiffs_give_the_configured_bands_at_8_and_16_bit() {
        let dir = tempfile::tempdir().unwrap();
        let (ortho, anno) = (dir.path().join("ortho.tif"), dir.path().join("anno.png"));
        GrayImage::from_pixel(4, 3, Luma([1])).save(&anno).unwrap();
        // Six 8-bit bands; band b of pixel i holds 40 b + i.
        let six: Vec<u8> = (0..12u8)
            .flat_map(|i| (0..6u8).map(move |b| 40 * b + i))
            .collect();
        write_tiff::<tiff::encoder::colortype::Gray8>(&ortho, 4, 3, 5, &six);
        let mut cfg = pair(&ortho, &anno);
        let first_three = load_generic(&cfg, 0.1, 0.0).unwrap();
        assert_eq!(first_three.rgb().get_pixel(1, 2).0, [9, 49, 89]);
        cfg.bands = Some([5, 3, 0]);
        let w = load_generic(&cfg, 0.1, 0.0).unwrap();
        assert_eq!((w.width(), w.height()), (4, 3));
        assert_eq!(w.rgb().get_pixel(0, 0).0, [200, 120, 0]);
        assert_eq!(w.rgb().get_pixel(3, 2).0, [211, 131, 11]);
        cfg.bands = Some([0, 6, 1]);
        let err = load_generic(&cfg, 0.1, 0.0).unwrap_err();
        assert!(matches!(
            err,
            WorldError::BandOutOfRange {
                band: 6,
                count: 6,
                ..
            }
        ));
        let msg = err.to_string();
        assert!(msg.contains("ortho.tif") && msg.contains("band 6"), "{msg}");

        // Four 16-bit bands scale onto 0..=255 as round(v / 257).
        let four: Vec<u16> = (0..12u16)
            .flat_map(|i| [65_535, 257 * i, 128, 129])
            .collect();
        write_tiff::<tiff::encoder::colortype::Gray16>(&ortho, 4, 3, 3, &four);
        cfg.bands = Some([3, 2, 1]);
        let w = load_generic(&cfg, 0.1, 0.0).unwrap();
        assert_eq!(w.rgb().get_pixel(3, 1).0, [1, 0, 7]);
        cfg.bands = None;
        assert_eq!(
            load_generic(&cfg, 0.1, 0.0)
                .unwrap()
                .rgb()
                .get_pixel(2, 0)
                .0,
            [255, 2, 0]
        );

        // One plane per band (GDAL's INTERLEAVE=BAND), 8-bit.
        let planes: Vec<u8> = (0..3u8)
            .flat_map(|b| (0..12u8).map(move |i| 10 * b + i))
            .collect();
        std::fs::write(&ortho, planar_tiff(4, 3, 3, &planes)).unwrap();
        cfg.bands = Some([2, 0, 1]);
        let w = load_generic(&cfg, 0.1, 0.0).unwrap();
        assert_eq!(w.rgb().get_pixel(1, 2).0, [29, 9, 19]);

        // 32-bit bands are refused, naming the file.
        let wide: Vec<u32> = vec![7; 12 * 3];
        write_tiff::<tiff::encoder::colortype::Gray32>(&ortho, 4, 3, 2, &wide);
        let msg = load_generic(&cfg, 0.1, 0.0).unwrap_err().to_string();
        assert!(
            msg.contains("ortho.tif") && msg.contains("32-bit") && msg.contains("8- or 16-bit"),
            "{msg}"
        );
    }

    #[test]
    fn bands_of_images_the_image_crate_reads() {
        let dir = tempfile::tempdir().unwrap();
        let (ortho, anno) = (dir.path().join("rgb.tif"), dir.path().join("anno.png"));
        GrayImage::from_pixel(6, 4, Luma([1])).save(&anno).unwrap();
        tiny_rgb().save(&ortho).unwrap();
        let mut cfg = pair(&ortho, &anno);
        assert_eq!(load_generic(&cfg, 0.1, 0.0).unwrap().rgb(), &tiny_rgb());
        cfg.bands = Some([2, 1, 0]);
        assert_eq!(
            load_generic(&cfg, 0.1, 0.0)
                .unwrap()
                .rgb()
                .get_pixel(2, 1)
                .0,
            [7, 60, 80]
        );
        // A grey image: its band three times by default, and it has no band 1.
        let grey = dir.path().join("grey.png");
        GrayImage::from_fn(6, 4, |x, _| Luma([x as u8]))
            .save(&grey)
            .unwrap();
        let mut cfg = pair(&grey, &anno);
        assert_eq!(
            load_generic(&cfg, 0.1, 0.0)
                .unwrap()
                .rgb()
                .get_pixel(5, 3)
                .0,
            [5, 5, 5]
        );
        cfg.bands = Some([0, 1, 0]);
        let msg = load_generic(&cfg, 0.1, 0.0).unwrap_err().to_string();
        assert!(
            msg.contains("grey.png") && msg.contains("1 band(s)"),
            "{msg}"
        );
    }

    /// bayesian_erfnet's `Maps.MERGE` and `Maps.CONTIGUOS`, which the reference applies
    /// one after the other to every RIT-18 label.
    const MERGE: [(u16, u16); 20] = [
        (0, 0),
        (1, 1),
        (2, 2),
        (3, 3),
        (4, 1),
        (5, 0),
        (6, 0),
        (7, 0),
        (8, 0),
        (9, 0),
        (10, 0),
        (11, 0),
        (12, 12),
        (13, 2),
        (14, 2),
        (15, 12),
        (16, 16),
        (17, 16),
        (18, 1),
        (255, 0),
    ];
    const CONTIGUOUS: [(u16, u8); 6] = [(0, 0), (1, 1), (2, 2), (3, 3), (12, 4), (16, 5)];

    #[test]
    fn rit18_labels_merge_as_the_reference_merges_them() {
        let dir = tempfile::tempdir().unwrap();
        let (ortho, anno) = (dir.path().join("ortho.tif"), dir.path().join("anno.png"));
        write_tiff::<tiff::encoder::colortype::Gray16>(&ortho, 20, 1, 5, &[300; 120]);
        let mut labels = GrayImage::from_fn(20, 1, |x, _| Luma([MERGE[x as usize].0 as u8]));
        labels.save(&anno).unwrap();
        let cfg = GenericConfig {
            palette: Some(rit18_palette()),
            class_merge: Some(rit18_class_merge()),
            ..pair(&ortho, &anno)
        };
        let w = load_generic(&cfg, 0.08, 0.0).unwrap();
        let expected: Vec<u8> = MERGE
            .iter()
            .map(|(_, merged)| CONTIGUOUS.iter().find(|c| c.0 == *merged).unwrap().1)
            .collect();
        assert_eq!(w.labels().as_raw(), &expected);
        assert_eq!((w.palette().len(), w.off_palette_pixels()), (6, 0));
        assert_eq!(
            w.rgb().get_pixel(0, 0).0,
            [1, 1, 1],
            "300 / 257 rounds to 1"
        );

        // A value the table lacks is ignore, counted, and refused past the tolerance.
        labels.put_pixel(7, 0, Luma([19]));
        labels.save(&anno).unwrap();
        let w = load_generic(&cfg, 0.08, 0.05).unwrap();
        assert_eq!(
            (w.labels().get_pixel(7, 0).0[0], w.off_palette_pixels()),
            (0, 1)
        );
        let err = load_generic(&cfg, 0.08, 0.01).unwrap_err();
        assert!(matches!(err, WorldError::Unmerged { .. }), "{err}");
        let msg = err.to_string();
        for needle in [
            "anno.png",
            "1 of 20",
            "19 x1",
            "class_merge",
            "max_off_palette_fraction",
        ] {
            assert!(msg.contains(needle), "'{needle}' not in: {msg}");
        }
        // A label image of another size names both files.
        GrayImage::new(19, 1).save(&anno).unwrap();
        let msg = load_generic(&cfg, 0.08, 0.0).unwrap_err().to_string();
        assert!(
            msg.contains("19x1") && msg.contains("20x1") && msg.contains("ortho.tif"),
            "{msg}"
        );
    }

    #[test]
    fn sixteen_bit_values_and_colours_merge_onto_the_palette() {
        let dir = tempfile::tempdir().unwrap();
        let (ortho, anno) = (dir.path().join("rgb.png"), dir.path().join("anno.png"));
        tiny_rgb().save(&ortho).unwrap();
        let deep = image::ImageBuffer::<Luma<u16>, Vec<u16>>::from_fn(6, 4, |x, _| {
            Luma([if x < 3 { 1000 } else { 40_000 }])
        });
        deep.save(&anno).unwrap();
        let row = |class, values: &[u16]| ClassMerge {
            class,
            values: values.to_vec(),
            colours: Vec::new(),
        };
        let cfg = GenericConfig {
            class_merge: Some(vec![row(4, &[1000]), row(2, &[40_000, 3])]),
            ..pair(&ortho, &anno)
        };
        let w = load_generic(&cfg, 0.1, 0.0).unwrap();
        assert_eq!(w.labels().get_pixel(0, 0).0[0], 4);
        assert_eq!(w.labels().get_pixel(5, 3).0[0], 2);

        // Colour labels: two source colours become one class.
        let colours = RgbImage::from_fn(6, 4, |x, _| {
            Rgb([[10, 20, 30], [40, 50, 60], [70, 80, 90]][x as usize % 3])
        });
        colours.save(&anno).unwrap();
        let cfg = GenericConfig {
            anno_format: AnnoFormat::Colour,
            class_merge: Some(vec![
                ClassMerge {
                    class: 3,
                    values: Vec::new(),
                    colours: vec![[10, 20, 30], [40, 50, 60]],
                },
                ClassMerge {
                    class: 6,
                    values: Vec::new(),
                    colours: vec![[70, 80, 90]],
                },
            ]),
            ..pair(&ortho, &anno)
        };
        let w = load_generic(&cfg, 0.1, 0.0).unwrap();
        let first_row: Vec<u8> = (0..6).map(|x| w.labels().get_pixel(x, 0).0[0]).collect();
        assert_eq!(first_row, [3, 3, 6, 3, 3, 6]);
    }

    #[test]
    fn bad_merge_tables_are_config_errors_naming_the_row() {
        let ok = ClassMerge {
            class: 1,
            values: vec![7],
            colours: Vec::new(),
        };
        let check = |rows: Vec<ClassMerge>, format: AnnoFormat| {
            let sim = SimulatorConfig {
                name: WorldKind::Generic,
                generic: GenericConfig {
                    anno_format: format,
                    class_merge: Some(rows),
                    ..pair(Path::new("o.tif"), Path::new("a.png"))
                },
                ..SimulatorConfig::default()
            };
            sim.validate().unwrap_err().to_string()
        };
        let bad_class = ClassMerge {
            class: 7,
            ..ok.clone()
        };
        let err = check(vec![ok.clone(), bad_class], AnnoFormat::Index);
        assert!(
            err.contains("generic.class_merge[1].class") && err.contains("0..=6"),
            "{err}"
        );
        let err = check(vec![ok.clone(), ok.clone()], AnnoFormat::Index);
        assert!(
            err.contains("class_merge[1].values") && err.contains("7 is listed"),
            "{err}"
        );
        let err = check(vec![ok.clone()], AnnoFormat::Colour);
        assert!(
            err.contains("class_merge[0].values") && err.contains("`colours`"),
            "{err}"
        );
        let empty = ClassMerge {
            values: Vec::new(),
            ..ok.clone()
        };
        assert!(check(vec![empty], AnnoFormat::Index).contains("lists no `values`"));
        assert!(check(Vec::new(), AnnoFormat::Index).contains("lists no rows"));
    }

    #[test]
    fn bands_and_merges_read_from_yaml_and_stay_out_of_it_when_unset() {
        let cfg: GenericConfig = serde_yaml_ng::from_str(
            "anno_format: index\nbands: [3, 2, 1]\nclass_merge:\n  - {class: 1, values: [7, 300]}\n",
        )
        .unwrap();
        assert_eq!(cfg.bands, Some([3, 2, 1]));
        assert_eq!(cfg.class_merge.as_ref().unwrap()[0].values, [7, 300]);
        let err = serde_yaml_ng::from_str::<GenericConfig>("class_merge: [{class: 1, value: [7]}]")
            .unwrap_err()
            .to_string();
        assert!(err.contains("value"), "{err}");
        // Unset, the new keys are not written: cache keys of older configs hold.
        let text = serde_yaml_ng::to_string(&GenericConfig::default()).unwrap();
        assert!(
            !text.contains("bands") && !text.contains("class_merge"),
            "{text}"
        );
    }
}
