//! The world type: an orthomosaic with its label raster, and how it is written.
//! Loading lives in `load` (which loader a configuration selects) and the loaders'
//! modules, image reading and writing in `image_io`.

use crate::config::{AnnoFormat, GenericConfig, SyntheticConfig, WorldKind};
use crate::image_io::{check_indices, write_png_rgb};
use crate::{Result, WorldError};
use image::{GrayImage, RgbImage};
use ipp_core::fsutil::write_atomic_bytes;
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
    /// Label pixels whose colour was outside the palette (or in no merge row) when
    /// loaded (now class 0).
    off_palette_pixels: u64,
}

/// The orthomosaic of a world folder ([`World::write`]): an 8-bit RGB PNG.
pub const WORLD_RGB: &str = "rgb.png";
/// The labels of a world folder: a colour PNG in the world's palette.
pub const WORLD_LABELS: &str = "labels.png";
/// The description of a world folder: a `simulator` section (`name: generic`) that
/// [`World::open`] loads, its paths relative to the folder.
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
        check_indices(&labels, palette.len(), Path::new("<label raster>"))?;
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
                ..GenericConfig::default()
            },
            synthetic: provenance,
        };
        let yaml = dir.join(WORLD_YAML);
        let text = serde_yaml_ng::to_string(&manifest).map_err(WorldError::yaml(&yaml))?;
        write_atomic_bytes(&yaml, text.as_bytes()).map_err(WorldError::io(&yaml))?;
        Ok(yaml)
    }

    /// The orthomosaic, one pixel per label pixel.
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

    /// The classes: colour and name of each label index.
    #[must_use]
    pub fn palette(&self) -> &Palette {
        &self.palette
    }

    /// Label pixels whose colour was in no palette entry (or, under a class merge, whose
    /// label was in no merge row) when the world was loaded: they are class 0 (ignore)
    /// now. Worth a warning when not 0.
    #[must_use]
    pub fn off_palette_pixels(&self) -> u64 {
        self.off_palette_pixels
    }

    /// Width in world pixels (x, columns).
    #[must_use]
    pub fn width(&self) -> usize {
        self.rgb.width() as usize
    }

    /// Height in world pixels (y, rows).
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
}
