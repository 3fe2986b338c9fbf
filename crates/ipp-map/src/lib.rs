//! Terrain mapping: Kalman-filtered semantic map, running-mean uncertainty map, hit map.
//!
//! One [`TerrainMap`] per mission, built from a [`MapperConfig`] (reference keys
//! `map_boundary: [w, h]` cells, `ground_resolution: [gx, gy]` m/cell, `class_number`,
//! plus `prior_variance`, default 0.1).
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
//! f64, hits u32, observed u16): 43 B for K = 7 (was 50 B with f32 means). Hit counts
//! exist only as their SAT (a cell is a 4-entry difference). Pages of allocated tiles
//! end up resident almost entirely (row pages span the tile width, SAT rows below a
//! footprint change too), so memory is tiles x 43 B, not observed cells x 43 B.
//!
//! Fresh pages cost 1.3-2.3 us each to fault in on this VM (about 4 ms per image over
//! new ground); the `slab` module makes the next chunks resident on background
//! threads so that cost leaves the update's thread.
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
//! `hits.png` (grey), and `semantic_mean.npy` (K, H, W) f32, `variance.npy`,
//! `uncertainty.npy` (H, W) f32, `hits.npy` (H, W) u32. Rows are streamed (header
//! by `ndarray_npy::write_zeroed_npy`), so no full-size buffer is built; each file
//! is written to a temporary and renamed.
//!
//! # Parallel update
//! Tiles are independent, so an update is one task per tile on the rayon pool, each
//! done start to finish while the tile's records are in cache: the Kalman and
//! running-mean pass over the block's rows in the tile (prefetching a few rows ahead,
//! see the `prefetch` module), then the tile's hit, observed-count and uncertainty
//! tables, recording how their edges change. Only the band/coarse shift by those
//! changes (`TiledSums::shift`) stays serial. Each tile is computed exactly as alone,
//! so results do not depend on the thread count. The kernel is compiled twice (baseline
//! x86-64 and AVX2 + FMA, picked at run time by `multiversion`) with bit-identical
//! results.
//!
//! # Figures (2-core shared VM, `--release`, medians)
//! `cargo run --release -p ipp-map --example map_bench -- paper IMAGES STEP_M [PAUSE_MS]`:
//! a boustrophedon sweep of 400 x 400 images with 60 m footprints (1:1) over the
//! 6000 x 6000 x 7 map, synthetic predictions, updates back to back unless `PAUSE_MS`.
//! Serial (before) and parallel update, same session, other jobs stopped, 85 images,
//! ranges over the runs (serial without pause: one run):
//!
//! | sweep                    | serial, no pause | parallel, no pause | serial, 20 ms pause | parallel, 20 ms pause | peak RSS |
//! |--------------------------|------------------|--------------------|---------------------|-----------------------|----------|
//! | 1 m steps (no new cells) | 3.7 ms           | 2.4-2.6 ms         | 3.3-4.0 ms          | 3.3-4.9 ms            | 59 MiB   |
//! | 30 m (half new)          | 4.2 ms           | 3.2-3.5 ms         | 3.7-4.3 ms          | 4.1-4.9 ms            | 255 MiB  |
//! | 70 m (all new)           | 5.0 ms           | 5.1-5.5 ms         | 5.3-9.3 ms          | 5.5-6.5 ms            | 792 MiB  |
//!
//! So the parallel passes pay off only back to back over ground already seen.
//! A pause slows the next update even over old ground: on this VM an idle vCPU is
//! descheduled and the caches go cold (in a mission, the network runs in between and
//! has the same effect). Over new ground more spare chunks did not help (12 instead of
//! 2: same times, +55 MiB), so the extra cost there is cold memory and the new tiles'
//! observed-count tables rather than page faults; transparent huge pages
//! (`MADV_HUGEPAGE`, THP in `madvise` mode here) made it slower (compaction at fault
//! time) and were dropped. Init 0.17-0.18 ms. Block query (`footprint_stats`, three
//! sums): 60-340 ns. Whole missions: see `ipp bench plan` in the README.
//! `demo` scale (600 x 600 cells, 64 x 64 images): update 0.08 ms.
//!
//! # Differences from the reference
//! - Uncertainty is a true running mean (the reference computes `(old + new)/n`).
//! - Every cell of the footprint gets exactly one update per image; the reference's
//!   fancy-index assignment keeps only one of duplicate cells' pixels.
//! - f32 storage, one shared variance layer, lazily allocated tiles (the reference
//!   holds dense float64 layers, 288 MB each).
//! - Probabilities are clamped into [0, 1] (NaN as 0) in the update; the
//!   uncertainty is validated (finite, >= 0) and rejected with its pixel index.
//!
//! Tests: `cargo test -p ipp-map` (all fast; the proptest checks the map against a
//! dense brute-force model).

pub mod bench;
mod codec;
mod config;
mod error;
mod export;
mod map;
mod prefetch;
mod projection;
mod slab;
mod sums;

pub use config::MapperConfig;
pub use error::MapError;
pub use export::{MapFiles, UNOBSERVED_COLOUR, viridis};
pub use map::{FootprintStats, MemoryUsage, TerrainMap};
pub use sums::TILE;

#[cfg(test)]
mod tests;
