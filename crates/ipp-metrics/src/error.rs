use std::path::PathBuf;

/// Everything that can go wrong while accumulating, reporting or plotting metrics.
#[derive(Debug, thiserror::Error)]
pub enum MetricsError {
    /// A class count outside `1..=256` (labels are `u8`).
    #[error("number of classes must be in 1..=256 (labels are u8), got {0}")]
    NumClasses(usize),
    /// An ignore class that is not one of the classes.
    #[error("ignore index {ignore} is not a class index (number of classes = {num_classes})")]
    IgnoreIndex {
        /// The ignore class given.
        ignore: u8,
        /// Classes of the accumulator.
        num_classes: usize,
    },
    /// Zero calibration bins.
    #[error("number of calibration bins must be at least 1, got {0}")]
    NumBins(usize),
    /// A prediction or probabilities of another image size than the ground truth.
    #[error(
        "shape mismatch: ground truth is {ground_truth:?} (H, W) but {other_name} is {other:?}"
    )]
    ShapeMismatch {
        /// `(H, W)` of the ground truth.
        ground_truth: (usize, usize),
        /// `"prediction"` or `"probabilities"`.
        other_name: &'static str,
        /// `(H, W)` of that array.
        other: (usize, usize),
    },
    /// Probabilities with another class count `K` than the accumulator's.
    #[error("probabilities have {got} classes but the accumulator was made for {expected}")]
    ClassCount {
        /// The accumulator's class count.
        expected: usize,
        /// `K` of the probabilities.
        got: usize,
    },
    /// A label that is not a class index (the first one found); nothing was added.
    #[error(
        "{what} label {label} at (row {row}, col {col}) is not a class index (number of classes = {num_classes})"
    )]
    LabelOutOfRange {
        /// `"ground-truth"` or `"predicted"`.
        what: &'static str,
        /// The label found.
        label: u8,
        /// Its pixel row.
        row: usize,
        /// Its pixel column.
        col: usize,
        /// Classes of the accumulator.
        num_classes: usize,
    },
    /// A NaN or infinite class probability (the first one found); nothing was added.
    #[error("probability of class {class} at (row {row}, col {col}) is {value}, not finite")]
    NonFinite {
        /// Its class.
        class: usize,
        /// Its pixel row.
        row: usize,
        /// Its pixel column.
        col: usize,
        /// The value.
        value: f32,
    },
    /// Two accumulators (or a confusion matrix and calibration bins) that count
    /// differently: class counts, bin counts or ignore classes differ.
    #[error("cannot combine accumulators with different {what}: {left} vs {right}")]
    Incompatible {
        /// The setting that differs.
        what: &'static str,
        /// Its value on the left (`self`).
        left: String,
        /// Its value on the right (`other`).
        right: String,
    },
    /// Stored counts that are not a `K x K` matrix.
    #[error("confusion matrix counts must be square, got {rows}x{cols}")]
    NotSquare {
        /// Rows given.
        rows: usize,
        /// Columns (of a stored report: those of its first row of another length).
        cols: usize,
    },
    /// Class names not one per class.
    #[error("{got} class names given for {expected} classes")]
    ClassNames {
        /// Classes of the matrix or report.
        expected: usize,
        /// Names given.
        got: usize,
    },
    /// The embedded font could not be registered with plotters.
    #[error("font {name} could not be parsed")]
    Font {
        /// The font family.
        name: &'static str,
    },
    /// Drawing or writing a plot failed.
    #[error("plotting {path} failed: {message}")]
    Plot {
        /// The PNG file.
        path: PathBuf,
        /// The drawing backend's or writer's message.
        message: String,
    },
    /// Reading or writing a report file failed.
    #[error("writing {path} failed: {cause}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        cause: std::io::Error,
    },
    /// A report that does not (de)serialise as JSON, such as an unknown field.
    #[error("JSON for {path}: {cause}")]
    Json {
        /// The file.
        path: PathBuf,
        /// The JSON error.
        cause: serde_json::Error,
    },
}

/// The crate's result type.
pub type Result<T, E = MetricsError> = std::result::Result<T, E>;
