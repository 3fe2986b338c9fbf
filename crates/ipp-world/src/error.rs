use crate::merge::Unmerged;
use ipp_core::fsutil::OutputDirError;
use ipp_core::{ConfigError, CoreError, OffPalette, UnknownClass};
use std::path::PathBuf;

/// Everything that can go wrong while loading, generating, writing or sampling a
/// world. Every variant names the file, key or value at fault. A message states its
/// cause itself (fields are named `cause`, not `source`), so a chain printed with
/// `{:#}` shows each cause once.
#[derive(Debug, thiserror::Error)]
pub enum WorldError {
    /// An input file or folder does not exist (a tile, an image, a dataset's `image/`
    /// folder, a `world.yaml`).
    #[error("{what} not found: {}", path.display())]
    MissingFile {
        /// What the file was to be, e.g. `"RGB tile"` or `"label image"`.
        what: &'static str,
        /// The path looked for (for a Potsdam tile, its public-release name).
        path: PathBuf,
    },
    /// A sparse label's mask of labelled pixels that cannot be read or does not fit
    /// its label.
    #[error("labelled-pixel mask {}: {reason}", path.display())]
    LabelMask {
        /// The mask (`anno_mask/gt_mask_NNNNN.npy`).
        path: PathBuf,
        /// What is wrong with it.
        reason: String,
    },
    /// An image refused before decoding: a side over
    /// [`MAX_IMAGE_SIDE`](crate::config::MAX_IMAGE_SIDE) px, or more bytes than the
    /// memory available now holds.
    #[error("{}: {reason}", path.display())]
    TooLarge {
        /// The image.
        path: PathBuf,
        /// Its size and the limit it exceeds.
        reason: String,
    },
    /// A replayed flight's pose table that cannot be used.
    #[error("flight {}: {reason}", path.display())]
    Flight {
        /// The flight's `poses.csv`.
        path: PathBuf,
        /// What is wrong with it.
        reason: String,
    },
    /// A file or folder that exists but cannot be read, written or listed.
    #[error("cannot access {}: {cause}", path.display())]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// The operating system's error.
        cause: std::io::Error,
    },
    /// An image the image crate cannot decode or encode (unknown format, corrupt data).
    #[error("cannot read or write image {}: {cause}", path.display())]
    Image {
        /// The image.
        path: PathBuf,
        /// The image crate's error.
        cause: image::ImageError,
    },
    /// A colour label image with a larger share of colours outside the palette than
    /// `simulator.max_off_palette_fraction`: the palette is probably wrong.
    #[error(
        "label image {}: {found}, more than the {:.2} % that `simulator.max_off_palette_fraction` = {limit} allows (off-palette pixels count as class 0, ignore)",
        path.display(),
        100.0 * limit
    )]
    OffPalette {
        /// The label image.
        path: PathBuf,
        /// Its off-palette pixels and most frequent colours.
        found: OffPalette,
        /// `simulator.max_off_palette_fraction`, a share in `[0, 1]`.
        limit: f64,
    },
    /// A TIFF orthomosaic the tiff crate cannot open or decode.
    #[error("cannot read TIFF {}: {cause}", path.display())]
    Tiff {
        /// The TIFF.
        path: PathBuf,
        /// The tiff crate's error.
        cause: tiff::TiffError,
    },
    /// GeoTIFF tags that do not place the raster on the Earth in a way this reader
    /// follows (another projection, a rotated raster, malformed tags).
    #[error("GeoTIFF {}: {reason}", path.display())]
    GeoTiff {
        /// The GeoTIFF.
        path: PathBuf,
        /// What is wrong with its tags.
        reason: String,
    },
    /// A pixel layout the band reader does not take (float or 32-bit samples, ...).
    #[error("{}: {reason}", path.display())]
    Samples {
        /// The orthomosaic.
        path: PathBuf,
        /// The sample type or count found.
        reason: String,
    },
    /// A band of `simulator.generic.bands` that the orthomosaic lacks.
    #[error(
        "orthomosaic {}: band {band} of `simulator.generic.bands` does not exist: the image has {count} band(s), 0..={}",
        path.display(),
        count.saturating_sub(1)
    )]
    BandOutOfRange {
        /// The orthomosaic.
        path: PathBuf,
        /// The 0-based band asked for.
        band: usize,
        /// Bands the image has.
        count: usize,
    },
    /// A label image under `simulator.generic.class_merge` with a larger share of
    /// labels in no merge row than `simulator.max_off_palette_fraction`.
    #[error(
        "label image {}: {}, more than the {:.2} % that `simulator.max_off_palette_fraction` = {limit} allows (those pixels count as class 0, ignore)",
        path.display(),
        found.describe("have a label in no row of `simulator.generic.class_merge`", ToString::to_string),
        100.0 * limit
    )]
    Unmerged {
        /// The label image.
        path: PathBuf,
        /// Its unmerged pixels and most frequent labels.
        found: Unmerged,
        /// `simulator.max_off_palette_fraction`, a share in `[0, 1]`.
        limit: f64,
    },
    /// A class-index label image (or label raster) holding an index past the palette.
    #[error(
        "index label image {}: {count} pixels have class index {index} but the palette has only {classes} classes",
        path.display()
    )]
    LabelIndex {
        /// The label image (`<label raster>` for one given in memory).
        path: PathBuf,
        /// The largest offending index.
        index: u8,
        /// Pixels with an index past the palette.
        count: u64,
        /// Classes of the palette.
        classes: usize,
    },
    /// Two rasters that must be the same size are not: an image and its labels, or a
    /// Potsdam tile and the first tile.
    #[error("{}: size {}x{} differs from {expected_from} ({}x{})", path.display(), found[0], found[1], expected[0], expected[1])]
    SizeMismatch {
        /// The file of the wrong size.
        path: PathBuf,
        /// Its size `[width, height]` px.
        found: [u32; 2],
        /// The size `[width, height]` px it must have.
        expected: [u32; 2],
        /// The file (or raster) the expected size comes from.
        expected_from: String,
    },
    /// An invalid configuration value; the key is named.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// A YAML file that cannot be parsed (a world or simulator description) or a
    /// summary that cannot be serialised.
    #[error("cannot parse or write YAML {}: {cause}", path.display())]
    Yaml {
        /// The YAML file.
        path: PathBuf,
        /// The YAML library's error.
        cause: serde_yaml_ng::Error,
    },
    /// An output folder refused: not empty and no `force` given, or not made by this
    /// tool (no `.ipp-output` marker).
    #[error(transparent)]
    OutputDir(#[from] OutputDirError),
    /// A label raster to be written with a class index the palette has no colour for.
    #[error(transparent)]
    UnknownClass(#[from] UnknownClass),
    /// A geometry error: an invalid world grid (gsd, size) or a pose whose footprint
    /// leaves the world.
    #[error(transparent)]
    Core(#[from] CoreError),
}

/// The result type of this crate, [`WorldError`] by default.
pub type Result<T, E = WorldError> = std::result::Result<T, E>;

impl WorldError {
    pub(crate) fn io(path: impl Into<PathBuf>) -> impl FnOnce(std::io::Error) -> Self {
        let path = path.into();
        move |cause| Self::Io { path, cause }
    }

    pub(crate) fn yaml(path: impl Into<PathBuf>) -> impl FnOnce(serde_yaml_ng::Error) -> Self {
        let path = path.into();
        move |cause| Self::Yaml { path, cause }
    }

    pub(crate) fn tiff(path: impl Into<PathBuf>) -> impl FnOnce(tiff::TiffError) -> Self {
        let path = path.into();
        move |cause| Self::Tiff { path, cause }
    }

    pub(crate) fn image(path: impl Into<PathBuf>) -> impl FnOnce(image::ImageError) -> Self {
        let path = path.into();
        move |cause| Self::Image { path, cause }
    }
}
