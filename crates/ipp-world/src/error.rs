use ipp_core::{CoreError, LabelDecodeError};
use std::path::PathBuf;

/// Everything that can go wrong while loading, generating, writing or sampling a
/// world. Every variant names the file, key or value at fault.
#[derive(Debug, thiserror::Error)]
pub enum WorldError {
    #[error("{what} not found: {}", path.display())]
    MissingFile { what: &'static str, path: PathBuf },
    #[error("cannot access {}: {source}", path.display())]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("cannot read or write image {}: {source}", path.display())]
    Image {
        path: PathBuf,
        source: image::ImageError,
    },
    #[error("label image {}: {source}", path.display())]
    LabelColours {
        path: PathBuf,
        source: LabelDecodeError,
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
    #[error("invalid config key `{key}`: {message}")]
    Config { key: String, message: String },
    #[error("cannot parse YAML {}: {source}", path.display())]
    Yaml {
        path: PathBuf,
        source: serde_yaml_ng::Error,
    },
    #[error("output folder {} is not empty (pass force to overwrite it)", path.display())]
    NotEmpty { path: PathBuf },
    #[error(transparent)]
    Core(#[from] CoreError),
}

pub type Result<T, E = WorldError> = std::result::Result<T, E>;

impl WorldError {
    pub(crate) fn config(key: impl Into<String>, message: impl Into<String>) -> Self {
        Self::Config {
            key: key.into(),
            message: message.into(),
        }
    }

    pub(crate) fn io(path: impl Into<PathBuf>) -> impl FnOnce(std::io::Error) -> Self {
        let path = path.into();
        move |source| Self::Io { path, source }
    }

    pub(crate) fn image(path: impl Into<PathBuf>) -> impl FnOnce(image::ImageError) -> Self {
        let path = path.into();
        move |source| Self::Image { path, source }
    }
}
