use std::path::PathBuf;

/// Everything that can go wrong while accumulating, reporting or plotting metrics.
#[derive(Debug, thiserror::Error)]
pub enum MetricsError {
    #[error("number of classes must be in 1..=256 (labels are u8), got {0}")]
    NumClasses(usize),
    #[error("ignore index {ignore} is not a class index (number of classes = {num_classes})")]
    IgnoreIndex { ignore: u8, num_classes: usize },
    #[error("number of calibration bins must be at least 1, got {0}")]
    NumBins(usize),
    #[error(
        "shape mismatch: ground truth is {ground_truth:?} (H, W) but {other_name} is {other:?}"
    )]
    ShapeMismatch {
        ground_truth: (usize, usize),
        other_name: &'static str,
        other: (usize, usize),
    },
    #[error("probabilities have {got} classes but the accumulator was made for {expected}")]
    ClassCount { expected: usize, got: usize },
    #[error(
        "{what} label {label} at (row {row}, col {col}) is not a class index (number of classes = {num_classes})"
    )]
    LabelOutOfRange {
        what: &'static str,
        label: u8,
        row: usize,
        col: usize,
        num_classes: usize,
    },
    #[error("probability of class {class} at (row {row}, col {col}) is {value}, not finite")]
    NonFinite {
        class: usize,
        row: usize,
        col: usize,
        value: f32,
    },
    #[error("cannot combine accumulators with different {what}: {left} vs {right}")]
    Incompatible {
        what: &'static str,
        left: String,
        right: String,
    },
    #[error("confusion matrix counts must be square, got {rows}x{cols}")]
    NotSquare { rows: usize, cols: usize },
    #[error("{got} class names given for {expected} classes")]
    ClassNames { expected: usize, got: usize },
    #[error("font {name} could not be parsed")]
    Font { name: &'static str },
    #[error("plotting {path} failed: {message}")]
    Plot { path: PathBuf, message: String },
    #[error("writing {path} failed: {cause}")]
    Io {
        path: PathBuf,
        cause: std::io::Error,
    },
    #[error("JSON for {path}: {cause}")]
    Json {
        path: PathBuf,
        cause: serde_json::Error,
    },
}

pub type Result<T, E = MetricsError> = std::result::Result<T, E>;
