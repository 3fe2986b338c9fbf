use std::path::PathBuf;

/// Everything that can go wrong in the network crate; every message names the offending value.
#[derive(Debug, thiserror::Error)]
pub enum SegError {
    /// An invalid `network` or `training` value (the key is named).
    #[error(transparent)]
    Config(#[from] ipp_core::ConfigError),
    /// An image whose sides are not multiples of 8 (ERFNet downsamples three times).
    #[error("input is {height}x{width} px, but ERFNet needs height and width divisible by 8")]
    InputSize {
        /// Image rows.
        height: usize,
        /// Image columns.
        width: usize,
    },
    /// A tensor, image or stored weight of the wrong shape.
    #[error("shape mismatch for {what}: expected {expected:?}, got {actual:?}")]
    Shape {
        /// What was checked (an input, a named checkpoint tensor).
        what: String,
        /// The shape required.
        expected: Vec<i64>,
        /// The shape found.
        actual: Vec<i64>,
    },
    /// A label pixel that is not a class index (the first one found).
    #[error("label value {value} at pixel ({x}, {y}) is not a class index below {num_classes}")]
    Label {
        /// The label found.
        value: u8,
        /// Its pixel column.
        x: u32,
        /// Its pixel row.
        y: u32,
        /// Classes of the network.
        num_classes: usize,
    },
    /// A training, validation or test set without images (which one is named).
    #[error("empty {0}: at least one image is needed")]
    EmptyDataset(&'static str),
    /// A checkpoint that cannot be read, written or used (such as non-finite weights or
    /// another architecture).
    #[error("checkpoint {path}: {reason}")]
    Checkpoint {
        /// The checkpoint file.
        path: PathBuf,
        /// What is wrong with it.
        reason: String,
    },
    /// A reference checkpoint that could not be converted (`ipp checkpoint import`).
    #[error("converting {}: {reason}", path.display())]
    Convert {
        /// The reference checkpoint.
        path: PathBuf,
        /// The converter's message.
        reason: String,
    },
    /// A checkpoint without a tensor the network needs.
    #[error("checkpoint {path} has no tensor named {name}")]
    MissingTensor {
        /// The checkpoint file.
        path: PathBuf,
        /// The tensor's name.
        name: String,
    },
    /// Reading or writing a file failed.
    #[error("{path}: {cause}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        cause: std::io::Error,
    },
    /// Computing evaluation metrics failed.
    #[error(transparent)]
    Metrics(#[from] ipp_metrics::MetricsError),
    /// bf16 autocast could not be switched on (the message says why).
    #[error("autocast: {0}")]
    Autocast(String),
    /// The fused AdamW kernel failed (the message is its exception's).
    #[error("fused AdamW: {0}")]
    Optimizer(String),
    /// A libtorch call failed.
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
