use ipp_core::Rect;
use std::path::PathBuf;

/// Everything the mapper can reject or fail at; each message names the offending value or file.
#[derive(Debug, thiserror::Error)]
pub enum MapError {
    /// The mapper configuration is invalid (the key is named).
    #[error(transparent)]
    Config(#[from] ipp_core::ConfigError),
    /// A prediction's class count differs from the map's.
    #[error("prediction has {prediction} classes but the map has class_number = {map}")]
    ClassMismatch {
        /// Classes `K` of the prediction's probabilities.
        prediction: usize,
        /// The map's `class_number`.
        map: usize,
    },
    /// The semantic PNG's palette has another class count than the map.
    #[error("palette has {palette} classes but the map has class_number = {map}")]
    PaletteMismatch {
        /// Classes of the palette.
        palette: usize,
        /// The map's `class_number`.
        map: usize,
    },
    /// A prediction (or value image) without pixels.
    #[error("prediction is {height}x{width} pixels: an image must have at least one pixel")]
    EmptyPrediction {
        /// Image rows.
        height: usize,
        /// Image columns.
        width: usize,
    },
    /// The uncertainty's image size differs from the probabilities'.
    #[error(
        "prediction probabilities are {probabilities:?} (K, H, W) but its uncertainty is {uncertainty:?}"
    )]
    PredictionShape {
        /// Shape `[K, H, W]` of the probabilities.
        probabilities: [usize; 3],
        /// Shape `[H, W]` of the uncertainty.
        uncertainty: [usize; 2],
    },
    /// A pixel value the map cannot fuse (the first one found); the map is unchanged.
    #[error("prediction {what} at {index:?} is {value}, expected {expected}")]
    InvalidPrediction {
        /// `"uncertainty"` (a negative or non-finite MI) or, from a
        /// [`ValueLayer`](crate::ValueLayer), `"value"` (non-finite or below its lower bound).
        what: &'static str,
        /// Pixel index `[0, row, col]`.
        index: [usize; 3],
        /// The rejected value.
        value: f32,
        /// What the value must be.
        expected: &'static str,
    },
    /// A footprint not finite, empty or not inside the map (world metres).
    #[error("footprint {footprint} leaves the map extent {extent}")]
    FootprintOutside {
        /// The footprint given, in metres.
        footprint: Rect,
        /// The map's extent, in metres.
        extent: Rect,
    },
    /// A footprint inside the map that contains no cell centre (smaller than a cell).
    #[error("footprint {footprint} covers no map cell centre (map resolution {gsd} m/cell)")]
    EmptyFootprint {
        /// The footprint given, in metres.
        footprint: Rect,
        /// Cell size, metres per cell.
        gsd: f64,
    },
    /// The hit (or train-count) tables are full: a tile's 32-bit summed-area table holds
    /// at most `u32::MAX / TILE^2` updates, about one million images.
    #[error("the map has taken {updates} updates, the most its 32-bit hit tables can count")]
    TooManyUpdates {
        /// Updates (or labelled images) counted so far.
        updates: u64,
    },
    /// The OS refused memory for new tiles or tables; the map is unchanged.
    #[error("cannot get {values} x {value_bytes} B of memory for the map: {cause}")]
    OutOfMemory {
        /// Values requested.
        values: usize,
        /// Bytes per value.
        value_bytes: usize,
        /// The OS's error.
        cause: std::io::Error,
    },
    /// Writing an export (or creating its folder) failed.
    #[error("cannot write {}: {cause}", path.display())]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// The I/O error.
        cause: std::io::Error,
    },
    /// Encoding a PNG export failed (also a map wider or taller than `u32::MAX`).
    #[error("cannot encode PNG {}: {cause}", path.display())]
    Png {
        /// The PNG file.
        path: PathBuf,
        /// The encoder's error.
        cause: png::EncodingError,
    },
    /// Writing a `.npy` export's header failed.
    #[error("cannot write .npy header {}: {cause}", path.display())]
    Npy {
        /// The `.npy` file.
        path: PathBuf,
        /// The writer's error.
        cause: ndarray_npy::WriteNpyError,
    },
}
