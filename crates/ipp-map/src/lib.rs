//! Terrain mapping: Kalman-filtered (or log-odds) semantic map, running-mean uncertainty
//! map, hit map.
//!
//! One [`TerrainMap`] per mission, built by [`TerrainMap::new`] from a [`MapperConfig`]
//! (reference keys `map_boundary: [w, h]` cells, `ground_resolution: [gx, gy]` m/cell,
//! `class_number`, plus `prior_variance`, default 0.1, and `fusion`, `kalman` (default)
//! or `log_odds`). Each image's
//! [`Prediction`](ipp_core::Prediction) is fused at its camera footprint with
//! [`TerrainMap::update`]; planners read O(1) block sums
//! ([`TerrainMap::footprint_stats`]) and a finished mission is written with
//! [`TerrainMap::export`].
//!
//! ```
//! use ipp_core::{Prediction, Rect};
//! use ipp_map::{MapperConfig, TerrainMap};
//! use ndarray::{Array2, Array3};
//!
//! // 20 m x 20 m of 1 m cells, 2 classes (prior mean 1/2, prior variance 0.1).
//! let config = MapperConfig {
//!     map_boundary: [20, 20],
//!     ground_resolution: [1.0, 1.0],
//!     class_number: 2,
//!     ..MapperConfig::default()
//! };
//! let mut map = TerrainMap::new(&config)?;
//! // A 4 x 4 px image over [0, 4) x [0, 4) m: class 0 at p = 0.9, uncertainty 0.3.
//! let probabilities = Array3::from_shape_fn((2, 4, 4), |(k, _, _)| [0.9, 0.1][k]);
//! let prediction = Prediction::new(probabilities, Array2::from_elem((4, 4), 0.3))?;
//! let block = map.update(&prediction, &Rect::new(0.0, 0.0, 4.0, 4.0))?;
//! // Kalman gain 0.1 / (0.1 + 0.3) = 0.25: the mean moves a quarter of the way to 0.9.
//! assert!(map.mean(0, 1, 1).is_some_and(|m| (m - 0.6).abs() < 1e-6));
//! assert_eq!(map.mean(0, 10, 10), Some(0.5));
//! // The block sums a planner scores footprints with: 16 cells, each hit once.
//! let stats = map.footprint_stats(&block);
//! assert_eq!((stats.cells, stats.hits, stats.unknown), (16, 16, 0));
//! assert!((stats.uncertainty - 16.0 * 0.3).abs() < 1e-5);
//! assert_eq!(map.unknown_count(&map.grid().all()), 20 * 20 - 16);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! # Update rules
//! Each cell of `grid.cells_of(footprint)` gets exactly one update per image, with
//! measurement `z_k` = mean probability of class `k` over the cell's pixels and
//! measurement variance `MI` = their mean uncertainty:
//! `g = P/(P + MI + 1e-8)`, `mu_k += g (z_k - mu_k)`, `P = (1 - g) P`.
//! Every class has the same prior variance and measurement variance, so `P` is the
//! same for all classes: ONE variance layer serves them all. It is stored in
//! information form, `1/P - 1/P0` (the same recursion: `1/P' = 1/P + 1/(MI + 1e-8)`),
//! which makes zero the prior. The uncertainty map is the true running mean of MI
//! (`u += (MI - u)/n`), the hit map counts updates.
//!
//! `fusion: log_odds` ([`SemanticFusion::LogOdds`], the T-RO successor's rule) replaces
//! the Kalman filter by per-class binary log-odds: with `l0 = ln(p0/(1 - p0))`,
//! `p0 = 1/K`, every cell starts at `l_k = l0`; each measurement is clipped into
//! `[1e-6, 1 - 1e-6]` (NaN as 1e-6), renormalised over the classes, and
//! `l_k += ln(z_k/(1 - z_k)) - l0`. The fused probability of class `k` is
//! `sigmoid(l_k)` (per class: the K values need not sum to 1; unobserved cells hold
//! 1/K), the class map its argmax. MI is not used by the semantic map (the uncertainty
//! and hit maps are the same under both rules), and the variance layer holds the
//! constant `prior_variance`. Clipping and the log terms are in f64 (near `1 - 1e-6`
//! f32 resolves `1 - z` only to a few per cent), the sums `l_k - l0` stored in f32.
//!
//! # Projection
//! See the `projection` module: pixels go to the cell containing their centre
//! (clamped into the block); several pixels per cell are averaged into one
//! update; a cell without a pixel centre (map finer than the image) takes the
//! nearest pixel. 1:1 is exact and uses the image rows in place.
//!
//! # Storage (why it fits in memory)
//! Dense layers would be 7 x 36 M f32 = 1 GB at paper scale. Instead the map is cut
//! into [`TILE`] x [`TILE`] tiles allocated on first observation, from zeroed
//! 32-tile chunks in observation order; zero is the prior (means are stored as
//! `mu - 1/K`), so unobserved tiles cost nothing. Per tile cell: the K class means in
//! 24-bit fixed point (`codec` module: 3 B each, rounding 1.2e-7 per update), two f32
//! planes (precision, uncertainty) and three local summed-area tables (uncertainty
//! f64, hits u32, observed u16): 43 B for K = 7 (f32 means would make it 50 B).
//! Log-odds sums are unbounded, so that rule keeps K f32 planes `l_k - l0` and the
//! uncertainty plane instead (no precision plane): 46 B for K = 7. Hit counts
//! exist only as their SAT (a cell is a 4-entry difference). Chunks are resident as a
//! whole (see below), so memory is allocated tiles x 43 B plus the chunk being filled
//! and two spares, not observed cells x 43 B. The dense band tables of the block sums
//! add 0.75 B per map cell (27 MB at paper scale), resident from init up to maps of
//! about 11 500 x 11 500 cells (larger maps fault them in when written).
//!
//! Fresh pages cost 1-2 us each to fault in (on a 2-core Intel Xeon VM,
//! docs/PERFORMANCE.md), and an image over all-new ground needs about 2700 of them
//! (11 MB of chunks) plus about 600 band-table pages. So the
//! map faults them in where it chooses: the band tables at init (6-11 ms at paper
//! scale), the chunks on a background thread after each update, which maps the next
//! spare chunks with `MAP_POPULATE` (`slab` and `memory` modules); an update that opens
//! a chunk takes a resident one.
//!
//! # Train counts
//! [`TerrainMap::add_train_count`] counts a labelled image over its footprint's cells
//! (the T-RO train-data count layer: labelled images per cell, which the T-RO planner
//! values divide by). Like the hits it exists only as a tiled summed-area table, so
//! [`TerrainMap::train_count_sum`] is O(1) and exact; its tables are made with the first
//! labelled image (a map that never gets one pays nothing) and count in
//! [`TerrainMap::memory`].
//!
//! # Block sums for planners
//! [`TerrainMap::footprint_stats`] / `uncertainty_sum` / `hits_sum` /
//! `unknown_count` are O(1) (four prefix lookups of four terms each; see the `sums`
//! module) and exact (integers exactly, uncertainty in f64). Each update refreshes
//! the touched tiles' SATs and shifts the band tables by the change of their edge
//! sums, so the tables are always current: no rebuild, no full-map temporary.
//!
//! # Exports
//! [`TerrainMap::export`] writes `semantic.png` (argmax through a palette,
//! [`UNOBSERVED_COLOUR`] where never observed), `uncertainty.png` ([`viridis`]),
//! `hits.png` and `train_count.png` (grey), and `semantic_mean.npy` (K, H, W) f32 (the Kalman means, or
//! under log-odds the per-class `sigmoid(l_k)`), `variance.npy` (under log-odds the
//! constant `prior_variance`), `uncertainty.npy` (H, W) f32, `hits.npy` and `train_count.npy` (H, W) u32
//! ([`TerrainMap::export_with_suffix`] appends a suffix to every name). Rows are streamed (header
//! by `ndarray_npy::write_zeroed_npy`), so no full-size buffer is built; each file
//! is written to a temporary and renamed.
//!
//! # Parallel update
//! Tiles are independent, so an update is one task per tile, taken from a shared queue
//! by the calling thread and the other rayon pool threads at once (the caller is awake
//! at once, pool workers may resume late on a virtual machine), each done start to finish while
//! the tile's records are in cache: the Kalman (or log-odds) and
//! running-mean pass over the block's rows in the tile (prefetching a few rows ahead,
//! see the `prefetch` module), then the tile's hit, observed-count and uncertainty
//! tables, recording how their edges change. Only the band/coarse shift by those
//! changes (`TiledSums::shift`) stays serial. Each tile is computed exactly as alone,
//! so results do not depend on the thread count. The kernel is compiled twice (baseline
//! x86-64 and AVX2 + FMA, picked at run time by `multiversion`) with bit-identical
//! results.
//!
//! # Performance
//! `cargo run --release -p ipp-bench --example map_bench -- [paper|demo] [IMAGES] [STEP_M]
//! [PAUSE_MS] [kalman|log_odds]` times init, updates and block queries on a boustrophedon
//! sweep; `ipp bench plan` (or the torch-free `cargo run --release -p ipp-bench --example
//! plan_bench`) times whole network-free missions. At paper scale an update takes about
//! 1.2-2.6 ms (about 5 ms back to back over all-new ground, where fresh memory cannot be
//! mapped in time), init 8-11 ms, a block query well under 1 us; a log-odds update takes
//! 3-7 times as long as a Kalman one (an f64 logarithm per cell and class). The figures,
//! with the machine, date and command, and what each part of the update's design is worth,
//! are in `docs/PERFORMANCE.md`.
//!
//! # Differences from the reference
//! - Uncertainty is a true running mean (the reference computes `(old + new)/n`).
//! - Every cell of the footprint gets exactly one update per image; the reference's
//!   fancy-index assignment keeps only one of duplicate cells' pixels.
//! - f32 storage, one shared variance layer, lazily allocated tiles (the reference
//!   holds dense float64 layers, 288 MB each).
//! - Probabilities are clamped into [0, 1] (NaN as 0) in the update; the
//!   uncertainty is validated (finite, >= 0) and rejected with its pixel index.
//! - Log-odds fusion (`fusion: log_odds`) is the T-RO rule; there the semantic map
//!   has no variance, and our variance layer (`variance.npy`) holds the constant
//!   `prior_variance` so that both rules export the same files.
//!
//! Tests: `cargo test -p ipp-map` (all fast; the proptest checks the map against a
//! dense brute-force model).

mod codec;
mod config;
mod error;
mod export;
mod map;
mod memory;
mod prefetch;
mod projection;
mod render;
mod slab;
mod sums;
mod value_layer;

pub use config::{MapperConfig, SemanticFusion, StreamSpacing};
pub use error::MapError;
pub use export::{MapFiles, UNOBSERVED_COLOUR, viridis};
pub use map::{FootprintStats, MemoryUsage, TerrainMap};
pub use render::FootprintView;
pub use sums::TILE;
pub use value_layer::ValueLayer;

#[cfg(test)]
mod tests;
