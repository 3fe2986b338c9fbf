use ipp_core::Rect;
use std::path::PathBuf;

/// Everything the mapper can reject or fail at; each message names the offending value or file.
#[derive(Debug, thiserror::Error)]
pub enum MapError {
    #[error(transparent)]
    Config(#[from] ipp_core::ConfigError),
    #[error("prediction has {prediction} classes but the map has class_number = {map}")]
    ClassMismatch { prediction: usize, map: usize },
    #[error("palette has {palette} classes but the map has class_number = {map}")]
    PaletteMismatch { palette: usize, map: usize },
    #[error("prediction is {height}x{width} pixels: an image must have at least one pixel")]
    EmptyPrediction { height: usize, width: usize },
    #[error(
        "prediction probabilities are {probabilities:?} (K, H, W) but its uncertainty is {uncertainty:?}"
    )]
    PredictionShape {
        probabilities: [usize; 3],
        uncertainty: [usize; 2],
    },
    #[error("prediction {what} at {index:?} is {value}, expected {expected}")]
    InvalidPrediction {
        /// `"probability"` (index `[class, row, col]`) or `"uncertainty"` (index `[0, row, col]`).
        what: &'static str,
        index: [usize; 3],
        value: f32,
        expected: &'static str,
    },
    #[error("footprint {footprint} leaves the map extent {extent}")]
    FootprintOutside { footprint: Rect, extent: Rect },
    #[error("footprint {footprint} covers no map cell centre (map resolution {gsd} m/cell)")]
    EmptyFootprint { footprint: Rect, gsd: f64 },
    #[error("the map has taken {updates} updates, the most its 32-bit hit tables can count")]
    TooManyUpdates { updates: u64 },
    #[error("cannot get {values} x {value_bytes} B of memory for the map: {cause}")]
    OutOfMemory {
        values: usize,
        value_bytes: usize,
        cause: std::io::Error,
    },
    #[error("cannot write {}: {cause}", path.display())]
    Io {
        path: PathBuf,
        cause: std::io::Error,
    },
    #[error("cannot encode PNG {}: {cause}", path.display())]
    Png {
        path: PathBuf,
        cause: png::EncodingError,
    },
    #[error("cannot write .npy header {}: {cause}", path.display())]
    Npy {
        path: PathBuf,
        cause: ndarray_npy::WriteNpyError,
    },
}
