use crate::config::{AnnoFormat, GenericConfig, SimulatorConfig, SyntheticConfig, WorldKind};
use crate::{Result, WorldError, potsdam, synth};
use image::codecs::png::{CompressionType, FilterType as PngFilter, PngEncoder};
use image::{GrayImage, ImageEncoder, RgbImage};
use ipp_core::fsutil::{write_atomic_bytes, write_atomic_with};
use ipp_core::{Grid, Palette, Rect};
use serde::Serialize;
use std::path::{Path, PathBuf};

/// An orthomosaic with its class-index label raster: the terrain the simulated
/// camera flies over and the oracle's ground truth.
#[derive(Debug, Clone, PartialEq)]
pub struct World {
    rgb: RgbImage,
    labels: GrayImage,
    gsd: f64,
    palette: Palette,
    /// Label pixels whose colour was outside the palette when loaded (now class 0).
    off_palette_pixels: u64,
}

/// File names the writer uses inside a world folder.
pub const WORLD_RGB: &str = "rgb.png";
pub const WORLD_LABELS: &str = "labels.png";
pub const WORLD_YAML: &str = "world.yaml";

impl World {
    /// Checks that the two rasters agree in size and every label index is a class.
    pub fn new(rgb: RgbImage, labels: GrayImage, gsd: f64, palette: Palette) -> Result<Self> {
        if rgb.dimensions() != labels.dimensions() {
            return Err(WorldError::SizeMismatch {
                path: PathBuf::from("<label raster>"),
                found: labels.dimensions().into(),
                expected: rgb.dimensions().into(),
                expected_from: "the orthomosaic".into(),
            });
        }
        check_indices(&labels, &palette, Path::new("<label raster>"))?;
        Grid::new(gsd, rgb.width() as usize, rgb.height() as usize)?;
        Ok(Self {
            rgb,
            labels,
            gsd,
            palette,
            off_palette_pixels: 0,
        })
    }

    /// Records how many label pixels the loader mapped to ignore (off-palette colours).
    #[must_use]
    pub(crate) fn with_off_palette_pixels(self, off_palette_pixels: u64) -> Self {
        Self {
            off_palette_pixels,
            ..self
        }
    }

    /// Loads (or generates) the world `cfg.name` selects and checks its size
    /// against `world_range`.
    pub fn load(cfg: &SimulatorConfig) -> Result<Self> {
        cfg.validate()?;
        let world = match cfg.name {
            WorldKind::Potsdam => {
                potsdam::load(&cfg.potsdam, cfg.gsd, cfg.max_off_palette_fraction)?
            }
            WorldKind::Generic => {
                load_generic(&cfg.generic, cfg.gsd, cfg.max_off_palette_fraction)?
            }
            WorldKind::Synthetic => {
                let grid = Grid::new(cfg.gsd, cfg.world_range[0], cfg.world_range[1])?;
                synth::generate_world(&cfg.synthetic, grid)
            }
        };
        let size = [world.width(), world.height()];
        if size != cfg.world_range {
            return Err(WorldError::config(
                "simulator.world_range",
                format!(
                    "{:?} px, but the loaded world is {size:?} px",
                    cfg.world_range
                ),
            ));
        }
        Ok(world)
    }

    /// Opens a world folder's `world.yaml` (or any YAML `simulator` section);
    /// relative paths are taken from the YAML's folder.
    pub fn open(yaml: &Path) -> Result<Self> {
        let yaml = if yaml.is_dir() {
            yaml.join(WORLD_YAML)
        } else {
            yaml.to_owned()
        };
        if !yaml.exists() {
            return Err(WorldError::MissingFile {
                what: "world description",
                path: yaml,
            });
        }
        Self::load(&SimulatorConfig::from_yaml_file(&yaml)?)
    }

    /// Writes `rgb.png`, a colour `labels.png` and a `world.yaml` that
    /// [`World::open`] reads back through the generic loader. `provenance` records
    /// the generator settings of a synthetic world. Returns the YAML's path.
    pub fn write(&self, dir: &Path, provenance: Option<&SyntheticConfig>) -> Result<PathBuf> {
        std::fs::create_dir_all(dir).map_err(WorldError::io(dir))?;
        write_png_rgb(&self.rgb, &dir.join(WORLD_RGB))?;
        write_png_rgb(&self.palette.encode(&self.labels)?, &dir.join(WORLD_LABELS))?;
        #[derive(Serialize)]
        struct Manifest<'a> {
            name: WorldKind,
            gsd: f64,
            world_range: [usize; 2],
            generic: GenericConfig,
            #[serde(skip_serializing_if = "Option::is_none")]
            synthetic: Option<&'a SyntheticConfig>,
        }
        let manifest = Manifest {
            name: WorldKind::Generic,
            gsd: self.gsd,
            world_range: [self.width(), self.height()],
            generic: GenericConfig {
                path_to_orthomosaic: WORLD_RGB.into(),
                path_to_anno: WORLD_LABELS.into(),
                anno_format: AnnoFormat::Colour,
                palette: Some(self.palette.entries().to_vec()),
            },
            synthetic: provenance,
        };
        let yaml = dir.join(WORLD_YAML);
        let text = serde_yaml_ng::to_string(&manifest).map_err(WorldError::yaml(&yaml))?;
        write_atomic_bytes(&yaml, text.as_bytes()).map_err(WorldError::io(&yaml))?;
        Ok(yaml)
    }

    #[must_use]
    pub fn rgb(&self) -> &RgbImage {
        &self.rgb
    }

    /// Class indices into [`World::palette`].
    #[must_use]
    pub fn labels(&self) -> &GrayImage {
        &self.labels
    }

    /// Metres per world pixel.
    #[must_use]
    pub fn gsd(&self) -> f64 {
        self.gsd
    }

    #[must_use]
    pub fn palette(&self) -> &Palette {
        &self.palette
    }

    /// Label pixels whose colour was in no palette entry when the world was loaded:
    /// they are class 0 (ignore) now. Worth a warning when not 0.
    #[must_use]
    pub fn off_palette_pixels(&self) -> u64 {
        self.off_palette_pixels
    }

    #[must_use]
    pub fn width(&self) -> usize {
        self.rgb.width() as usize
    }

    #[must_use]
    pub fn height(&self) -> usize {
        self.rgb.height() as usize
    }

    /// The world's own pixel grid.
    #[must_use]
    pub fn grid(&self) -> Grid {
        Grid {
            gsd: self.gsd,
            width: self.width(),
            height: self.height(),
        }
    }

    /// The world rectangle in metres, origin top-left.
    #[must_use]
    pub fn extent(&self) -> Rect {
        self.grid().extent()
    }

    /// Share of pixels per class, indexed like the palette.
    #[must_use]
    pub fn class_fractions(&self) -> Vec<f64> {
        let mut counts = vec![0u64; self.palette.len()];
        for p in self.labels.as_raw() {
            counts[usize::from(*p)] += 1;
        }
        let total = self.labels.len() as f64;
        counts.into_iter().map(|c| c as f64 / total).collect()
    }
}

/// Reads an RGB image + label image pair (`simulator.generic`). Up to
/// `max_off_palette_fraction` of the label pixels may have colours outside the
/// palette; they become class 0 (ignore), counted in [`World::off_palette_pixels`].
pub fn load_generic(cfg: &GenericConfig, gsd: f64, max_off_palette_fraction: f64) -> Result<World> {
    let palette = cfg.palette()?;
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

pub(crate) fn open_image(path: &Path, what: &'static str) -> Result<image::DynamicImage> {
    if !path.is_file() {
        return Err(WorldError::MissingFile {
            what,
            path: path.to_owned(),
        });
    }
    image::ImageReader::open(path)
        .map_err(WorldError::io(path))?
        .with_guessed_format()
        .map_err(WorldError::io(path))?
        .decode()
        .map_err(WorldError::image(path))
}

pub(crate) fn read_rgb(path: &Path, what: &'static str) -> Result<RgbImage> {
    Ok(open_image(path, what)?.into_rgb8())
}

/// A label image as class indices and its number of off-palette pixels: colours
/// decoded through the palette (colours outside it become class 0; more than
/// `max_off_fraction` of them is an error), or indices checked against it.
pub(crate) fn read_labels(
    path: &Path,
    format: AnnoFormat,
    palette: &Palette,
    max_off_fraction: f64,
) -> Result<(GrayImage, u64)> {
    let img = open_image(path, "label image")?;
    decode_labels(img, format, palette, path, max_off_fraction)
}

/// A label image whose encoding follows from its channels: single-channel images
/// hold class indices (as the collected pairs of a run), others palette colours.
pub(crate) fn read_labels_any(
    path: &Path,
    palette: &Palette,
    max_off_fraction: f64,
) -> Result<(GrayImage, u64)> {
    let img = open_image(path, "label image")?;
    let format = if img.color().channel_count() == 1 {
        AnnoFormat::Index
    } else {
        AnnoFormat::Colour
    };
    decode_labels(img, format, palette, path, max_off_fraction)
}

fn decode_labels(
    img: image::DynamicImage,
    format: AnnoFormat,
    palette: &Palette,
    path: &Path,
    max_off_fraction: f64,
) -> Result<(GrayImage, u64)> {
    match format {
        AnnoFormat::Colour => {
            let (labels, off) = palette.decode(&img.into_rgb8());
            if off.fraction() > max_off_fraction {
                return Err(WorldError::OffPalette {
                    path: path.to_owned(),
                    found: off,
                    limit: max_off_fraction,
                });
            }
            Ok((labels, off.pixels))
        }
        AnnoFormat::Index => {
            let labels = img.into_luma8();
            check_indices(&labels, palette, path)?;
            Ok((labels, 0))
        }
    }
}

fn check_indices(labels: &GrayImage, palette: &Palette, path: &Path) -> Result<()> {
    let classes = palette.len();
    let bad: Vec<u8> = labels
        .as_raw()
        .iter()
        .copied()
        .filter(|&v| usize::from(v) >= classes)
        .collect();
    match bad.iter().max() {
        None => Ok(()),
        Some(&index) => Err(WorldError::LabelIndex {
            path: path.to_owned(),
            index,
            count: bad.len() as u64,
            classes,
        }),
    }
}

/// PNG with fast compression (worlds are large and written often), written atomically.
pub(crate) fn write_png_rgb(img: &RgbImage, path: &Path) -> Result<()> {
    write_atomic_with(
        path,
        |file| {
            PngEncoder::new_with_quality(file, CompressionType::Fast, PngFilter::Adaptive)
                .write_image(
                    img.as_raw(),
                    img.width(),
                    img.height(),
                    image::ExtendedColorType::Rgb8,
                )
                .map_err(WorldError::image(path))
        },
        WorldError::io(path),
    )
}

/// Nearest-neighbour resize that samples the source pixel under each target
/// pixel's centre: labels must never be blended.
#[must_use]
pub(crate) fn resize_nearest(src: &GrayImage, width: u32, height: u32) -> GrayImage {
    let pick = |i: u32, dst: u32, src_len: u32| {
        (((f64::from(i) + 0.5) * f64::from(src_len) / f64::from(dst)) as u32).min(src_len - 1)
    };
    GrayImage::from_fn(width, height, |x, y| {
        *src.get_pixel(pick(x, width, src.width()), pick(y, height, src.height()))
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use image::{Luma, Rgb};

    fn tiny_world() -> World {
        let rgb = RgbImage::from_fn(6, 4, |x, y| Rgb([x as u8 * 40, y as u8 * 60, 7]));
        let labels = GrayImage::from_fn(6, 4, |x, y| Luma([((x + 2 * y) % 7) as u8]));
        World::new(rgb, labels, 0.5, Palette::potsdam()).unwrap()
    }

    #[test]
    fn geometry_follows_gsd() {
        let w = tiny_world();
        assert_eq!(w.extent(), Rect::new(0.0, 0.0, 3.0, 2.0));
        assert_eq!(w.grid().width, 6);
        let f = w.class_fractions();
        assert!((f.iter().sum::<f64>() - 1.0).abs() < 1e-12);
    }

    #[test]
    fn write_then_open_round_trips_through_the_generic_loader() {
        let w = tiny_world();
        let dir = tempfile::tempdir().unwrap();
        let cfg = SyntheticConfig::default();
        let yaml = w.write(dir.path(), Some(&cfg)).unwrap();
        let text = std::fs::read_to_string(&yaml).unwrap();
        assert!(
            text.contains("name: generic") && text.contains("seed: 1"),
            "{text}"
        );
        assert_eq!(World::open(dir.path()).unwrap(), w);
        assert_eq!(World::open(&yaml).unwrap(), w);
    }

    #[test]
    fn index_labels_and_their_errors() {
        let dir = tempfile::tempdir().unwrap();
        let rgb_path = dir.path().join("a.png");
        let anno = dir.path().join("l.png");
        tiny_world().rgb().save(&rgb_path).unwrap();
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

    #[test]
    fn nearest_resize_never_invents_values() {
        let src = GrayImage::from_fn(6, 6, |x, _| Luma([(x / 3) as u8 * 5]));
        let small = resize_nearest(&src, 2, 3);
        assert_eq!(small.as_raw(), &vec![0, 5, 0, 5, 0, 5]);
        let big = resize_nearest(&src, 12, 1);
        assert!(big.as_raw().iter().all(|v| *v == 0 || *v == 5));
    }
}
