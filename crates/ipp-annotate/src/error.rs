//! What choosing pixels can fail with: bad input is an error, never a panic or a
//! silently odd mask.

/// Why a sampler, the region impurity or the distribution alignment refused its input.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum AnnotateError {
    /// An array whose shape disagrees with the image's (or, in a set, with the first
    /// image's).
    #[error("{what}: shape {found:?}, expected {expected:?}")]
    Shape {
        /// The array, such as `"uncertainty (H x W)"`.
        what: &'static str,
        /// Its shape.
        found: Vec<usize>,
        /// The shape it must have.
        expected: Vec<usize>,
    },
    /// Probabilities over no class (`K = 0`) have no argmax.
    #[error("the probabilities have no class (K = 0)")]
    NoClasses,
    /// An image without pixels has nothing to rank or label.
    #[error("the image is empty ({height} x {width} pixels)")]
    EmptyImage {
        /// Rows.
        height: usize,
        /// Columns.
        width: usize,
    },
    /// A NaN or infinite value, which no ranking or threshold can place.
    #[error("{what}: non-finite value at {position:?} (shape {shape:?})")]
    NonFinite {
        /// The array, such as `"probabilities (K x H x W)"`.
        what: &'static str,
        /// Index of the first offending value, in the array's axis order.
        position: Vec<usize>,
        /// The array's shape.
        shape: Vec<usize>,
    },
    /// An invalid `sampling_method` value (a `pixel_share` or `kernel_size` passed in, or
    /// read from the section; the key is relative to it).
    #[error(transparent)]
    Config(#[from] ipp_core::ConfigError),
    /// `distribution_alignment` sets thresholds over a set of images: it has no
    /// per-image sampler.
    #[error(
        "sampling method distribution_alignment labels a set of images at once: call align_distribution"
    )]
    SetMethod,
    /// The distribution alignment was given no image, so it has no image size.
    #[error("distribution alignment needs at least one image")]
    NoImages,
    /// Prior class frequencies that are negative, non-finite or do not sum to 1.
    #[error("class frequencies {frequencies:?} {reason}")]
    Frequencies {
        /// The frequencies as passed.
        frequencies: Vec<f64>,
        /// What they must satisfy.
        reason: &'static str,
    },
    /// An ignore class that is not one of the `K` classes.
    #[error("ignore class {class} is not one of the {classes} classes")]
    IgnoreClass {
        /// The class index passed.
        class: usize,
        /// `K`.
        classes: usize,
    },
    /// An error about one image of a set.
    #[error("image {index}: {source}")]
    Image {
        /// Position of the image in the set.
        index: usize,
        /// What is wrong with it.
        source: Box<AnnotateError>,
    },
}
