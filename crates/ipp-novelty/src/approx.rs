//! The approximate option: an HNSW graph (usearch) over the unit bank vectors, searched
//! by inner product, so "nearest" = largest `q.b`. A query whose key orientation is
//! reversed (the `k` smallest similarities) is searched as `-q`.

use crate::NoveltyError;
use crate::config::{ApproximateConfig, Quantization};
use crate::found::Found;
use rayon::prelude::*;
use usearch::{Index, IndexOptions, MetricKind, ScalarKind};

/// A built HNSW index of the bank's unit rows (keys = row numbers).
pub(crate) struct ApproxIndex {
    index: Index,
}

impl std::fmt::Debug for ApproxIndex {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ApproxIndex")
            .field("size", &self.index.size())
            .field("memory_bytes", &self.index.memory_usage())
            .finish()
    }
}

fn index_error(e: impl std::fmt::Display) -> NoveltyError {
    NoveltyError::Index(e.to_string())
}

impl ApproxIndex {
    /// Builds the graph over `rows` (`n x d`, unit or zero rows), inserting in parallel.
    /// `k` is the number of neighbours every search asks for.
    pub(crate) fn build(
        config: &ApproximateConfig,
        rows: &[f32],
        d: usize,
        k: usize,
    ) -> Result<Self, NoveltyError> {
        let options = IndexOptions {
            dimensions: d,
            metric: MetricKind::IP,
            quantization: match config.quantization {
                Quantization::F32 => ScalarKind::F32,
                Quantization::Bf16 => ScalarKind::BF16,
                Quantization::F16 => ScalarKind::F16,
                Quantization::I8 => ScalarKind::I8,
            },
            connectivity: config.connectivity,
            expansion_add: config.expansion_add,
            expansion_search: config.expansion_search.max(k),
            multi: false,
        };
        let index = Index::new(&options).map_err(index_error)?;
        let n = rows.len() / d;
        index
            .reserve_capacity_and_threads(n, rayon::current_num_threads())
            .map_err(index_error)?;
        rows.par_chunks(d)
            .enumerate()
            .try_for_each(|(key, row)| index.add(key as u64, row).map_err(index_error))?;
        Ok(Self { index })
    }

    /// The (up to) `k` approximate nearest bank rows of each query row (`n x d`, prepared:
    /// unit and signed) by inner product, largest first.
    pub(crate) fn search(
        &self,
        queries: &[f32],
        d: usize,
        k: usize,
    ) -> Result<Vec<Found>, NoveltyError> {
        queries
            .par_chunks(d)
            .map(|q| {
                let found = self.index.search(q, k).map_err(index_error)?;
                if found.keys.is_empty() {
                    return Err(NoveltyError::Index("a search found no neighbour".into()));
                }
                Ok(Found {
                    // usearch's IP distance is 1 - q.b.
                    keys: found.distances.iter().map(|dist| 1.0 - dist).collect(),
                    rows: found.keys.iter().map(|&key| key as usize).collect(),
                })
            })
            .collect()
    }

    /// The search breadth from now on (at least `k`); the graph stays as built.
    pub(crate) fn set_expansion_search(&self, expansion: usize, k: usize) {
        self.index.change_expansion_search(expansion.max(k));
    }

    pub(crate) fn memory_bytes(&self) -> usize {
        self.index.memory_usage()
    }
}
