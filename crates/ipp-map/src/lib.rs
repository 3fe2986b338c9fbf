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
//! # Figures (2-core shared VM, `--release`, medians)
//! `cargo run --release -p ipp-map --example map_bench -- paper IMAGES STEP_M [PAUSE_MS]`:
//! a boustrophedon sweep of 400 x 400 images with 60 m footprints (1:1) over the
//! 6000 x 6000 x 7 map, synthetic predictions, updates back to back unless `PAUSE_MS`.
//! Medians of 3 runs each, taken alternately with the previous build while other
//! engineers' jobs kept the load average at 3-4 on the 2 cores (so +-30 % noise):
//!
//! | sweep (85 images)        | update before | update now | peak RSS before | now     |
//! |--------------------------|---------------|------------|-----------------|---------|
//! | 1 m steps (no new cells) | 2.6 ms        | 2.8-3.9 ms | 45 MiB          | 59 MiB  |
//! | 30 m (half new)          | 4.6 ms        | 6.1 ms*    | 271 MiB         | 255 MiB |
//! | 70 m (all new)           | 8.8 ms        | 7.9 ms     | 847 MiB         | 792 MiB |
//!
//! (*: with `PAUSE_MS` 20.) Init 0.17-0.18 ms. Block query (`footprint_stats`, three
//! sums): 60-340 ns. The RSS now includes the spare chunks (about 13 MiB); 24-bit
//! means alone gave 758 MiB at 70 m. Whole missions, `ipp bench plan --scale paper`
//! (medians of 3, same load): map memory of the largest missions 515 -> 447 MiB
//! (image) and 521 -> 452 MiB (mcts), peak RSS 625 -> 579-585 and 607 -> 588 MiB, of
//! which about 118 MiB is the `ipp` process before any mission (libtorch loaded).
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
