//! Configuration of the simulator (`simulator` section) and of dataset generation.
//! Defaults are the paper-scale reference values.

use crate::merge::MergeTable;
use crate::{Result, WorldError};
use ipp_core::config_error::{ensure, positive};
use ipp_core::{CameraConfig, ConfigError, Palette, PaletteEntry, WithinSection};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Which world the simulator flies over (`simulator.name`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum WorldKind {
    /// ISPRS Potsdam tiles, `simulator.potsdam`.
    Potsdam,
    /// Any RGB + label image pair, `simulator.generic`.
    Generic,
    /// The built-in procedural town, `simulator.synthetic`. The default because the
    /// Potsdam data cannot be shipped.
    #[default]
    Synthetic,
}

/// The longest side, in pixels, of a world and of any image this tool reads.
pub const MAX_IMAGE_SIDE: u32 = 1 << 16;

/// The `simulator` section (reference keys `name`, `gsd`, `world_range`, `sensor`,
/// `potsdam.*`). Unlike the reference, `gsd`, `world_range` and `sensor` sit once at
/// this level instead of inside each world's section.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SimulatorConfig {
    /// Which world to load.
    pub name: WorldKind,
    /// Metres per world pixel.
    pub gsd: f64,
    /// World size `[width, height]` in pixels; a loaded world of another size is an error.
    pub world_range: [usize; 2],
    /// The simulated camera.
    pub sensor: CameraConfig,
    /// ISPRS Potsdam tiles.
    pub potsdam: PotsdamConfig,
    /// Generic image + label pair.
    pub generic: GenericConfig,
    /// Procedural world.
    pub synthetic: SyntheticConfig,
    /// Largest share of a colour label image's pixels that may have a colour outside
    /// the palette (resampled, compressed or hand-edited labels); those pixels become
    /// class 0 (ignore) and are counted. A larger share stops loading: the palette is
    /// probably wrong.
    pub max_off_palette_fraction: f64,
}

impl Default for SimulatorConfig {
    fn default() -> Self {
        Self {
            name: WorldKind::default(),
            gsd: 0.15,
            world_range: [6000, 6000],
            sensor: CameraConfig::default(),
            potsdam: PotsdamConfig::default(),
            generic: GenericConfig::default(),
            synthetic: SyntheticConfig::default(),
            max_off_palette_fraction: 0.05,
        }
    }
}

impl SimulatorConfig {
    /// The selected world's class palette, known without loading the world
    /// (Potsdam and synthetic worlds use the Potsdam classes). An invalid generic
    /// palette names `simulator.generic.palette`.
    pub fn palette(&self) -> Result<Palette> {
        match self.name {
            WorldKind::Generic => Ok(self.generic.palette().within("simulator.generic")?),
            WorldKind::Potsdam | WorldKind::Synthetic => Ok(Palette::potsdam()),
        }
    }

    /// This configuration with the sections of the unselected world sources and the
    /// sensor stream's frequency at their defaults: what decides the world's and the
    /// images' pixels, so cache keys built from it do not change with paths that are never
    /// read (relative paths resolve against the config file's folder, so the same world
    /// configured from two folders differed) or with when the stream takes its images.
    #[must_use]
    pub fn selected_source_only(&self) -> Self {
        let defaults = Self::default();
        Self {
            potsdam: if self.name == WorldKind::Potsdam {
                self.potsdam.clone()
            } else {
                defaults.potsdam
            },
            generic: if self.name == WorldKind::Generic {
                self.generic.clone()
            } else {
                defaults.generic
            },
            synthetic: if self.name == WorldKind::Synthetic {
                self.synthetic
            } else {
                defaults.synthetic
            },
            sensor: CameraConfig {
                frequency: CameraConfig::default().frequency,
                ..self.sensor.clone()
            },
            ..self.clone()
        }
    }

    /// Checks values that serde cannot: positive sizes, a valid camera, the selected
    /// world's own section. Keys are relative to this section (`gsd`, `sensor.angle`).
    pub fn validate(&self) -> Result<(), ConfigError> {
        positive("gsd", self.gsd)?;
        ensure(
            self.world_range
                .iter()
                .all(|&v| (1..=MAX_IMAGE_SIDE as usize).contains(&v)),
            "world_range",
            self.world_range,
            "both sizes must lie in 1..=65536 px",
        )?;
        ensure(
            (0.0..=1.0).contains(&self.max_off_palette_fraction),
            "max_off_palette_fraction",
            self.max_off_palette_fraction,
            "must lie in [0, 1]",
        )?;
        self.sensor.validate().within("sensor")?;
        match self.name {
            WorldKind::Potsdam => self.potsdam.validate(self.world_range),
            WorldKind::Generic => self.generic.validate().within("generic"),
            WorldKind::Synthetic => Ok(()),
        }
    }

    /// Reads a YAML file holding just this section (e.g. a `world.yaml`); relative
    /// paths inside it are resolved against the file's folder.
    pub fn from_yaml_file(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(WorldError::io(path))?;
        let mut cfg: Self = serde_yaml_ng::from_str(&text).map_err(WorldError::yaml(path))?;
        let base = path.parent().unwrap_or(Path::new("."));
        cfg.rebase(base);
        Ok(cfg)
    }

    /// Resolves relative data paths against `base`.
    pub fn rebase(&mut self, base: &Path) {
        for p in [
            &mut self.potsdam.path_to_orthomosaic,
            &mut self.potsdam.path_to_anno,
            &mut self.generic.path_to_orthomosaic,
            &mut self.generic.path_to_anno,
        ] {
            if p.is_relative() && !p.as_os_str().is_empty() {
                *p = base.join(&*p);
            }
        }
    }
}

/// ISPRS Potsdam tiles (`simulator.potsdam`, reference key names).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PotsdamConfig {
    /// Folder with `top_potsdam_{id}_RGB.tif` (or the reference's `potsdam_{id}_RGB.tif`).
    pub path_to_orthomosaic: PathBuf,
    /// Folder with `top_potsdam_{id}_label.tif` (or `potsdam_{id}_label.tif`).
    pub path_to_anno: PathBuf,
    /// Tile ids, one list per row of the stitched world, left to right.
    pub orth_tile_list: Vec<Vec<String>>,
    /// Resize each tile to `resize` (RGB: area/bilinear, labels: nearest).
    pub resize_flag: bool,
    /// Size `[width, height]` of each tile after resizing, pixels.
    pub resize: [u32; 2],
}

impl Default for PotsdamConfig {
    fn default() -> Self {
        let rows = (2..=4)
            .map(|r| (10..=12).map(|c| format!("{r}_{c}")).collect())
            .collect();
        Self {
            path_to_orthomosaic: PathBuf::from("data/potsdam/2_Ortho_RGB"),
            path_to_anno: PathBuf::from("data/potsdam/5_Labels_all"),
            orth_tile_list: rows,
            resize_flag: true,
            resize: [2000, 2000],
        }
    }
}

impl PotsdamConfig {
    /// Checks the tile grid and, when resizing, that the tiles make up `world_range`.
    /// Keys are relative to the `simulator` section: the size check names
    /// `world_range`, which sits there.
    fn validate(&self, world_range: [usize; 2]) -> Result<(), ConfigError> {
        let key = "potsdam.orth_tile_list";
        let tiles = &self.orth_tile_list;
        let cols = tiles.first().map_or(0, Vec::len);
        ensure(cols > 0, key, tiles, "needs at least one row with one tile")?;
        if let Some(row) = tiles.iter().find(|r| r.len() != cols) {
            return Err(ConfigError::new(
                key,
                tiles,
                format!("row {row:?} has {} tiles, the first row {cols}", row.len()),
            ));
        }
        if let Some(id) = tiles.iter().flatten().find(|id| {
            id.is_empty()
                || id.contains(['/', '\\'])
                || !id.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
        }) {
            return Err(ConfigError::new(
                key,
                tiles,
                format!("tile id {id:?} must look like `2_10`"),
            ));
        }
        if self.resize_flag {
            ensure(
                !self.resize.contains(&0),
                "potsdam.resize",
                self.resize,
                "both sizes must be positive",
            )?;
            let size = [
                self.resize[0] as usize * cols,
                self.resize[1] as usize * tiles.len(),
            ];
            ensure(
                size == world_range,
                "world_range",
                world_range,
                &format!(
                    "differs from {cols} x {} tiles of {:?} px = {size:?} px",
                    tiles.len(),
                    self.resize
                ),
            )?;
        }
        Ok(())
    }
}

/// How a label image encodes classes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum AnnoFormat {
    /// RGB image, one palette colour per class (as Potsdam).
    #[default]
    Colour,
    /// Single-channel image whose values are class indices.
    Index,
}

impl AnnoFormat {
    /// The name as the configuration writes it.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::Colour => "colour",
            Self::Index => "index",
        }
    }
}

/// One row of `simulator.generic.class_merge`: the labels of the source label image that
/// become our class `class`, so a dataset with more (or other) classes than the palette
/// (RIT-18's 19) loads onto the palette's classes. An index label image lists `values`
/// (8- or 16-bit grey values), a colour one `colours`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ClassMerge {
    /// Our class index into the palette (0 = ignore).
    pub class: u8,
    /// Grey values of an `index` label image.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub values: Vec<u16>,
    /// RGB colours of a `colour` label image.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub colours: Vec<[u8; 3]>,
}

/// Any orthomosaic with a label image of the same size (`simulator.generic`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GenericConfig {
    /// Image file (PNG or TIFF; a TIFF may have any number of 8- or 16-bit bands).
    pub path_to_orthomosaic: PathBuf,
    /// Label image file of the same size.
    pub path_to_anno: PathBuf,
    /// `colour` (palette colours) or `index` (class indices).
    pub anno_format: AnnoFormat,
    /// Classes and label colours, class 0 = ignore; the Potsdam palette when absent.
    pub palette: Option<Vec<PaletteEntry>>,
    /// The orthomosaic's bands (0-based) that become red, green and blue, for a
    /// multispectral image whose bands are not RGB in that order. Absent: the first three
    /// (a grey image's one band three times). Left out of the YAML when absent, so the
    /// cache keys of existing configurations do not change.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub bands: Option<[usize; 3]>,
    /// Source label -> class rows; absent: the labels are palette colours or class
    /// indices themselves. With a table, labels in no row become class 0 (ignore) and
    /// count against `simulator.max_off_palette_fraction`, as off-palette colours do.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub class_merge: Option<Vec<ClassMerge>>,
}

impl Default for GenericConfig {
    fn default() -> Self {
        Self {
            path_to_orthomosaic: PathBuf::new(),
            path_to_anno: PathBuf::new(),
            anno_format: AnnoFormat::Colour,
            palette: None,
            bands: None,
            class_merge: None,
        }
    }
}

impl GenericConfig {
    /// Checks the image paths, the palette and the merge table; keys relative to this
    /// section. Band indices are checked against the image when it is read.
    fn validate(&self) -> Result<(), ConfigError> {
        for (key, p) in [
            ("path_to_orthomosaic", &self.path_to_orthomosaic),
            ("path_to_anno", &self.path_to_anno),
        ] {
            ensure(!p.as_os_str().is_empty(), key, p, "must name an image file")?;
        }
        let palette = self.palette()?;
        self.merge_table(&palette).map(|_| ())
    }

    /// The configured merge table checked against the label format and `palette`
    /// (keys relative to this section); `None` without one.
    pub(crate) fn merge_table(&self, palette: &Palette) -> Result<Option<MergeTable>, ConfigError> {
        self.class_merge
            .as_deref()
            .map(|rows| MergeTable::new(rows, self.anno_format, palette))
            .transpose()
    }

    /// The configured palette, validated.
    pub fn palette(&self) -> Result<Palette, ConfigError> {
        match &self.palette {
            None => Ok(Palette::potsdam()),
            Some(entries) => Palette::new(entries.clone()).map_err(|reason| {
                let names: Vec<&str> = entries.iter().map(|e| e.name.as_str()).collect();
                ConfigError::new("palette", names, reason)
            }),
        }
    }
}

/// Appearance and layout family of a synthetic world.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Style {
    /// Potsdam-like target domain: red tile roofs, axis-aligned streets, lush lawns.
    #[default]
    Potsdam,
    /// Pretraining source domain: other roof and vegetation colours, lighting, sun
    /// direction, street grid rotation and district mix.
    Source,
}

/// The procedural world (`simulator.synthetic`); its size and gsd come from
/// `simulator.world_range` and `simulator.gsd`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SyntheticConfig {
    /// Seed of the layout and textures; the same seed gives the same world.
    pub seed: u64,
    /// `potsdam` (target domain) or `source` (pretraining domain).
    pub style: Style,
    /// How the kinds of clutter are placed.
    pub clutter: ClutterPlacement,
}

impl Default for SyntheticConfig {
    fn default() -> Self {
        Self::new(1, Style::Potsdam)
    }
}

impl SyntheticConfig {
    /// Town `seed` in `style`, each kind of clutter in it.
    #[must_use]
    pub fn new(seed: u64, style: Style) -> Self {
        Self {
            seed,
            style,
            clutter: ClutterPlacement::EveryKind,
        }
    }
}

/// How a synthetic town places its clutter (building sites, storage and container
/// yards, ponds, garden items).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ClutterPlacement {
    /// Every world holds each kind at least once, and a building site covers at most
    /// 40 m x 40 m: the clutter shares of towns stay close to one another's (2.5-7 %
    /// of the pixels of the 288 m towns of seeds 1-12), so what one town teaches as
    /// clutter is what another calls clutter.
    #[default]
    EveryKind,
    /// Each kind by chance alone, a building site as large as its block (0.2-12.9 %
    /// of the pixels of those towns, some without a pond or a site): the towns of the
    /// figures that docs/RESULTS.md marks as measured on `by_chance` towns.
    ByChance,
}

/// Image counts per split, keyed by the folder names.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SplitCounts {
    /// Images of the training band.
    pub training_set: usize,
    /// Images of the validation band.
    pub validation_set: usize,
    /// Images of the test band.
    pub test_set: usize,
}

/// Fractions of the world given to each split, keyed by the folder names.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SplitFractions {
    /// Share of the training band, first along the axis, in `[0, 1]`.
    pub training_set: f64,
    /// Share of the validation band, in `[0, 1]`.
    pub validation_set: f64,
    /// Share of the test band, last along the axis, in `[0, 1]` (the band runs to the
    /// world's edge).
    pub test_set: f64,
}

/// Axis along which the world is cut into the split bands.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SplitAxis {
    /// Vertical bands, left to right: training, validation, test.
    #[default]
    X,
    /// Horizontal bands, top to bottom.
    Y,
}

/// Dataset generation (`dataset` section). The world is cut into three disjoint
/// bands (training | validation | test) and every footprint lies wholly inside
/// its band; image size = `simulator.sensor.resolution`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DatasetConfig {
    /// Survey altitude of every pose, metres.
    pub altitude: f64,
    /// Images per split (paper: 4000 / 1000 / 3500).
    pub counts: SplitCounts,
    /// Share of the world per split along `split_axis`; must sum to 1. A split with
    /// 0 images may have fraction 0.
    pub fractions: SplitFractions,
    /// Direction of the cut.
    pub split_axis: SplitAxis,
    /// Seed of the pose sampling.
    pub seed: u64,
}

impl Default for DatasetConfig {
    fn default() -> Self {
        Self {
            altitude: 30.0,
            counts: SplitCounts {
                training_set: 4000,
                validation_set: 1000,
                test_set: 3500,
            },
            fractions: SplitFractions {
                training_set: 0.5,
                validation_set: 0.15,
                test_set: 0.35,
            },
            split_axis: SplitAxis::X,
            seed: 0,
        }
    }
}

impl DatasetConfig {
    /// Checks altitude, fractions (non-negative, summing to 1, zero only for an
    /// empty split). Band widths are checked against the footprint at generation.
    pub fn validate(&self) -> Result<(), ConfigError> {
        positive("altitude", self.altitude)?;
        let f = &self.fractions;
        let parts = [
            ("training_set", f.training_set, self.counts.training_set),
            (
                "validation_set",
                f.validation_set,
                self.counts.validation_set,
            ),
            ("test_set", f.test_set, self.counts.test_set),
        ];
        for (name, frac, count) in parts {
            ensure(
                (0.0..=1.0).contains(&frac) && (frac > 0.0 || count == 0),
                &format!("fractions.{name}"),
                frac,
                &format!("must lie in [0, 1] and be > 0 when {count} images are asked"),
            )?;
        }
        let sum: f64 = parts.iter().map(|p| p.1).sum();
        ensure(
            (sum - 1.0).abs() <= 1e-6,
            "fractions",
            parts.map(|p| p.1),
            &format!("sum to {sum}, not 1"),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_the_selected_source_decides_the_world() {
        let synthetic = SimulatorConfig::default();
        let mut elsewhere = synthetic.clone();
        elsewhere.potsdam.path_to_orthomosaic = PathBuf::from("/another/folder/ortho");
        elsewhere.generic.path_to_anno = PathBuf::from("/another/folder/labels.png");
        assert_ne!(synthetic, elsewhere);
        assert_eq!(
            synthetic.selected_source_only(),
            elsewhere.selected_source_only()
        );
        let mut other_town = synthetic.clone();
        other_town.synthetic.seed += 1;
        assert_ne!(
            synthetic.selected_source_only(),
            other_town.selected_source_only()
        );
        let mut streaming = synthetic.clone();
        streaming.sensor.frequency = 1.0;
        assert_eq!(
            synthetic.selected_source_only(),
            streaming.selected_source_only()
        );
        // A Potsdam world keeps its paths.
        let potsdam = SimulatorConfig {
            name: WorldKind::Potsdam,
            ..elsewhere.clone()
        };
        assert_eq!(potsdam.selected_source_only().potsdam, elsewhere.potsdam);
    }

    #[test]
    fn defaults_are_paper_scale_and_valid() {
        let c = SimulatorConfig::default();
        assert_eq!(c.world_range, [6000, 6000]);
        assert_eq!(c.potsdam.orth_tile_list[2][2], "4_12");
        c.validate().unwrap();
        SimulatorConfig {
            name: WorldKind::Potsdam,
            ..c
        }
        .validate()
        .unwrap();
        DatasetConfig::default().validate().unwrap();
    }

    #[test]
    fn unknown_key_is_named() {
        let err = serde_yaml_ng::from_str::<SimulatorConfig>(
            "name: potsdam\npotsdam:\n  resise: [1, 1]\n",
        )
        .unwrap_err()
        .to_string();
        assert!(err.contains("resise"), "{err}");
        let ok: SimulatorConfig = serde_yaml_ng::from_str(
            "name: synthetic\ngsd: 0.6\nworld_range: [1500, 1500]\nsensor: {resolution: [100, 100], angle: [45, 45]}\nsynthetic: {seed: 3, style: source}\n",
        )
        .unwrap();
        assert_eq!(ok.synthetic.style, Style::Source);
        assert_eq!(ok.sensor.resolution, [100, 100]);
    }

    #[test]
    fn bad_values_are_rejected_with_their_key() {
        let mut c = SimulatorConfig {
            name: WorldKind::Potsdam,
            ..SimulatorConfig::default()
        };
        c.world_range = [5000, 6000];
        assert!(
            c.validate()
                .unwrap_err()
                .to_string()
                .contains("world_range")
        );
        c.world_range = [6000, 6000];
        c.potsdam.orth_tile_list[1].pop();
        assert!(
            c.validate()
                .unwrap_err()
                .to_string()
                .contains("orth_tile_list")
        );
        let c = SimulatorConfig {
            name: WorldKind::Generic,
            ..SimulatorConfig::default()
        };
        assert!(
            c.validate()
                .unwrap_err()
                .to_string()
                .contains("path_to_orthomosaic")
        );
        for bad in [-0.1, 1.5, f64::NAN] {
            let c = SimulatorConfig {
                max_off_palette_fraction: bad,
                ..SimulatorConfig::default()
            };
            let err = c.validate().unwrap_err().to_string();
            assert!(err.contains("max_off_palette_fraction"), "{err}");
        }
        let mut d = DatasetConfig::default();
        d.fractions.test_set = 0.5;
        assert!(d.validate().unwrap_err().to_string().contains("sum to"));
        d.fractions.test_set = 0.0;
        d.fractions.training_set = 0.85;
        assert!(
            d.validate()
                .unwrap_err()
                .to_string()
                .contains("fractions.test_set")
        );
    }
}
