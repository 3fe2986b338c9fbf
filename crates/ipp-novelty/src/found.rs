//! [`Found`]: what every search engine of the scorer returns (exact, inverted file,
//! HNSW), in a module of its own so that the engines depend on it and not on the
//! scorer that uses them.

/// The neighbours of one query, best (largest key) first.
pub(crate) struct Found {
    pub(crate) keys: Vec<f32>,
    pub(crate) rows: Vec<usize>,
}
