use std::path::PathBuf;

/// Everything that can go wrong in the network crate; every message names the offending value.
#[derive(Debug, thiserror::Error)]
pub enum SegError {
    #[error(transparent)]
    Config(#[from] ipp_core::ConfigError),
    #[error("input is {height}x{width} px, but ERFNet needs height and width divisible by 8")]
    InputSize { height: usize, width: usize },
    #[error("shape mismatch for {what}: expected {expected:?}, got {actual:?}")]
    Shape {
        what: String,
        expected: Vec<i64>,
        actual: Vec<i64>,
    },
    #[error("label value {value} at pixel ({x}, {y}) is not a class index below {num_classes}")]
    Label {
        value: u8,
        x: u32,
        y: u32,
        num_classes: usize,
    },
    #[error("empty {0}: at least one image is needed")]
    EmptyDataset(&'static str),
    #[error("checkpoint {path}: {reason}")]
    Checkpoint { path: PathBuf, reason: String },
    /// A reference checkpoint that could not be converted (`ipp checkpoint import`).
    #[error("converting {}: {reason}", path.display())]
    Convert { path: PathBuf, reason: String },
    #[error("checkpoint {path} has no tensor named {name}")]
    MissingTensor { path: PathBuf, name: String },
    #[error("{path}: {cause}")]
    Io {
        path: PathBuf,
        cause: std::io::Error,
    },
    #[error(transparent)]
    Metrics(#[from] ipp_metrics::MetricsError),
    #[error("autocast: {0}")]
    Autocast(String),
    #[error("fused AdamW: {0}")]
    Optimizer(String),
    #[error("libtorch: {0}")]
    Torch(tch::TchError),
}

/// By hand, not `#[from]`: that would also expose the error as `source()`, and a
/// `{:#}` chain would print it twice (it is in the message already).
impl From<tch::TchError> for SegError {
    fn from(e: tch::TchError) -> Self {
        Self::Torch(e)
    }
}

/// Result alias of this crate.
pub type Result<T, E = SegError> = std::result::Result<T, E>;

impl SegError {
    pub(crate) fn io(path: impl Into<PathBuf>, cause: std::io::Error) -> Self {
        Self::Io {
            path: path.into(),
            cause,
        }
    }

    pub(crate) fn checkpoint(path: impl Into<PathBuf>, reason: impl std::fmt::Display) -> Self {
        Self::Checkpoint {
            path: path.into(),
            reason: reason.to_string(),
        }
    }
}

impl From<SegError> for ipp_core::SegmentError {
    fn from(e: SegError) -> Self {
        Self(Box::new(e))
    }
}
