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
//! Fresh pages cost 1.0-2.3 us each to fault in on this VM (about 3-5 ms per image over
//! new ground); the `slab` module makes the next chunks resident on a background
//! thread after each update, so that cost leaves the update.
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
//! Tiles are independent, so an update is one task per tile, taken from a shared queue
//! by the calling thread and the other rayon pool threads at once (the caller is awake
//! at once, pool workers may resume late on this VM), each done start to finish while
//! the tile's records are in cache: the Kalman and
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
//! Before (commit ac8e8ce: a Kalman pass by tile rows, then a table pass by tiles) and
//! now, 85 images, three runs each, interleaved in one session, ranges of the medians:
//!
//! | sweep                    | before, no pause | now, no pause | before, 20 ms pause | now, 20 ms pause | peak RSS |
//! |--------------------------|------------------|---------------|---------------------|------------------|----------|
//! | 1 m steps (no new cells) | 2.53-2.67 ms     | 1.02-1.05 ms  | 4.13-4.49 ms        | 1.85-2.24 ms     | 59 MiB   |
//! | 30 m (half new)          | 3.12-3.82 ms     | 1.77-1.86 ms  | 4.76-5.70 ms        | 1.86-2.17 ms     | 255 MiB  |
//! | 70 m (all new)           | 5.36-5.85 ms     | 5.44-6.20 ms  | 6.33-6.61 ms        | 1.94-2.47 ms     | 792 MiB  |
//!
//! What made the difference, each measured on its own (figures in the code where it
//! is done):
//! - one task per tile instead of two passes, so the tile's records are reused from cache;
//! - the AVX2 clone of the kernel (1.54 -> 1.07 ms for the tile tasks back to back);
//! - prefetching two rows ahead (3.6-3.8 -> 2.5-2.7 ms after a pause);
//! - waking a pool worker at the start of the update: after idle time a vCPU of this
//!   VM takes about 2 ms to resume a woken thread (2.5-2.6 -> 1.65-1.74 ms);
//! - the calling thread working the tile queue instead of parking in `par_iter`: in a
//!   `plan_bench` fixed-horizon mission one thread had done every tile in 26 of 48
//!   updates (missions 2.2-2.3 -> 1.6-1.7 ms, see `run_here_and_on_pool`);
//! - preparing spare chunks after the update on one thread instead of on 12 threads
//!   spawned during it (new ground after a pause: 5.6 -> 2.9 ms for the tile tasks).
//!
//! Each update moves about 20 MB (7 MB of records read and written, 5 MB of
//! prediction read). Back to back over all-new ground stays at 5-6 ms: each image needs
//! about 10 MB of fresh pages at 1.0-1.3 us per 4 KiB page, which the prefault thread
//! cannot fault in between updates that follow each other at once, so the update
//! waits for it (faulting them in the update itself, beside that thread, was slower:
//! 9.5 instead of 6.2 ms). In a mission the network and the planner run in between.
//!
//! Tried and dropped: 12 instead of 2 spare chunks (no gain, +55 MiB); transparent huge
//! pages (`MADV_HUGEPAGE`: faults 3x cheaper once free huge pages exist, but the first
//! compaction took 190 ms per 64 MB); `MADV_POPULATE_WRITE` (pages 20 % cheaper, not
//! worth an unsafe call); `rayon::join` of the three band shifts (slower: the worker has
//! gone back to sleep); prefetching the uncertainty table's rows or the band rows of the
//! shifts (no gain); waking every worker instead of one (`rayon::spawn_broadcast`: 1 m
//! steps after a pause 2.6-2.8 instead of 1.8-2.3 ms).
//!
//! Init 0.17-0.25 ms. Block query (`footprint_stats`, three sums): 200-270 ns. Whole
//! missions: see `ipp bench plan` in the README. `demo` scale (600 x 600 cells,
//! 64 x 64 images): update 0.15-0.18 ms.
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
mod memory;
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
