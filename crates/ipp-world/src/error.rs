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
        path: PathBuf,
        found: OffPalette,
        limit: f64,
    },
    #[error("cannot read TIFF {}: {cause}", path.display())]
    Tiff {
        path: PathBuf,
        cause: tiff::TiffError,
    },
    /// A pixel layout the band reader does not take (float or 32-bit samples, ...).
    #[error("{}: {reason}", path.display())]
    Samples { path: PathBuf, reason: String },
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
        path: PathBuf,
        found: Unmerged,
        limit: f64,
    },
    #[error(
        "index label image {}: {count} pixels have class index {index} but the palette has only {classes} classes",
        path.display()
    )]
    LabelIndex {
        path: PathBuf,
        index: u8,
        count: u64,
        classes: usize,
    },
    #[error("{}: size {}x{} differs from {expected_from} ({}x{})", path.display(), found[0], found[1], expected[0], expected[1])]
    SizeMismatch {
        path: PathBuf,
        found: [u32; 2],
        expected: [u32; 2],
        expected_from: String,
    },
    #[error(transparent)]
    Config(#[from] ConfigError),
    #[error("cannot parse or write YAML {}: {cause}", path.display())]
    Yaml {
        path: PathBuf,
        cause: serde_yaml_ng::Error,
    },
    #[error(transparent)]
    OutputDir(#[from] OutputDirError),
    #[error(transparent)]
    UnknownClass(#[from] UnknownClass),
    #[error(transparent)]
    Core(#[from] CoreError),
}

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
