//! Novelty scores of the T-RO framework's "representation" acquisition: how far each
//! image cell's encoder feature lies from the features of every labelled image.
//!
//! - [`FeatureBank`]: every feature vector (one per spatial cell) of every labelled image.
//! - [`NoveltyScorer`]: the bank prepared for one [`ScoreFnConfig`] (T-RO
//!   `planner.score_fn`), scoring query rows or a whole `C x h x w` feature image.
//!
//! Values (T-RO): cosine distance `1 - q.b / (|q| |b|)`, cosine similarity
//! `q.b / (|q| |b|)`, Euclidean distance `|q - b|`. Modes: `density`, the mean of the `k =
//! min(knn_number, |B| - 1)` smallest values (largest when `distance_based` is false);
//! `maximum` and `mean` over the whole bank.
//!
//! # Speed
//! At paper scale (2,500 x 128 queries against 625,000 bank vectors) exact scoring is
//! 4e11 FLOP per image. The exact path multiplies L2-normalised queries and bank chunks
//! with `gemm`'s AVX-512 kernels (feature `x86-v4`, picked at run time; AVX2 + FMA or
//! scalar elsewhere) and folds each product row into a streaming top-k whose threshold
//! test is vectorised, so the full product never exists ([`NoveltyScorer::score`] states the memory
//! bound). Two approximate options trade recall for time: `index: !approximate {..}`, an
//! HNSW graph from `usearch`, and `index: !inverted_file {..}`, k-means lists whose probed
//! rows go through the exact path's kernel. docs/PERFORMANCE.md has the measured figures.
//!
//! # Differences from the reference
//! - A bank of one vector scores against that vector (`k` = 1): the reference's `k =
//!   |B| - 1 = 0` averages nothing into NaN.
//! - Zero-norm vectors have cosine 0 with everything (distance 1) instead of NaN;
//!   non-finite features are an error ([`NoveltyError::NonFinite`]) instead of NaN scores.
//! - The Euclidean distance is computed as `sqrt(max(0, |q|^2 + |b|^2 - 2 q.b))` in f32:
//!   for near-identical vectors it has the cancellation of that expansion (about `1e-3`
//!   absolute at unit scale) where the reference subtracts first.
//! - Mode `mean` of the cosine names uses `mean(q^.b^) = q^.mean(b^)`: equal in exact
//!   arithmetic, O(d) per query instead of O(|B| d).
//! - `distance_based` acts only in mode density; `maximum` is always the largest value.
//! - `index` (exact, approximate or inverted file) is ours; the reference is exact (in f64).

mod approx;
mod bank;
mod config;
mod exact;
mod found;
mod ivf;
mod scorer;

pub use bank::FeatureBank;
pub use config::{
    ApproximateConfig, IndexConfig, InvertedFileConfig, Quantization, ScoreFnConfig, ScoreMode,
    ScoreName, ScoreParams,
};
pub use scorer::NoveltyScorer;

/// What building a bank or scoring against one can fail with.
#[derive(Debug, thiserror::Error)]
pub enum NoveltyError {
    /// An array whose feature axis disagrees with the bank's dimension.
    #[error("{what} of shape {shape:?} do not match the bank's {dim}-d vectors")]
    Dimension {
        /// The array, such as `"queries (n x d)"`.
        what: &'static str,
        /// Its shape.
        shape: Vec<usize>,
        /// The bank's vector dimension.
        dim: usize,
    },
    /// A NaN or infinite feature (or a squared norm that overflows f32).
    #[error("{what} hold a non-finite value in row {row}")]
    NonFinite {
        /// The array, such as `"bank rows (n x d)"`.
        what: &'static str,
        /// The first offending row (for an image: cell `y * w + x`).
        row: usize,
    },
    /// A bank of 0-dimensional vectors cannot be scored.
    #[error("the bank's vectors have dimension 0")]
    ZeroDimension,
    /// An invalid `score_fn` value (the key is named under `planner.score_fn`).
    #[error(transparent)]
    Config(#[from] ipp_core::ConfigError),
    /// Mode mean averages over the whole bank: it has no neighbours to list.
    #[error("mode mean has no nearest neighbours")]
    NoNeighbours,
    /// The approximate index (usearch) failed.
    #[error("approximate index: {0}")]
    Index(String),
}
