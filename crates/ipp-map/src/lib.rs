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
//! exist only as their SAT (a cell is a 4-entry difference). Chunks are resident as a
//! whole (see below), so memory is allocated tiles x 43 B plus the chunk being filled
//! and two spares, not observed cells x 43 B. The dense band tables of the block sums
//! add 0.75 B per map cell (27 MB at paper scale), resident from init up to maps of
//! about 11 500 x 11 500 cells (larger maps fault them in when written).
//!
//! Fresh pages cost 1-2 us each to fault in on this VM, and an image over all-new ground
//! needs about 2700 of them (11 MB of chunks) plus about 600 band-table pages. So the
//! map faults them in where it chooses: the band tables at init (6-11 ms at paper
//! scale), the chunks on a background thread after each update, which maps the next
//! spare chunks with `MAP_POPULATE` (`slab` and `memory` modules); an update that opens
//! a chunk takes a resident one.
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
//! `cargo run --release -p ipp-bench --example map_bench -- paper IMAGES STEP_M [PAUSE_MS]`:
//! a boustrophedon sweep of 400 x 400 images with 60 m footprints (1:1) over the
//! 6000 x 6000 x 7 map, synthetic predictions, updates back to back unless `PAUSE_MS`.
//! Three builds: ac8e8ce (a Kalman pass by tile rows, then a table pass by tiles),
//! fb70af1 (one fused task per tile) and now (resident memory, below). 85 images; each
//! pair of builds was run three times, interleaved, in one session (the two sessions'
//! fb70af1 figures show how much this machine drifts); ranges of the medians:
//!
//! | sweep                    | pause | ac8e8ce      | fb70af1, session 9 | fb70af1, session 10 | now          | peak RSS now |
//! |--------------------------|-------|--------------|--------------------|---------------------|--------------|--------------|
//! | 1 m steps (no new cells) | 0     | 2.53-2.67 ms | 1.02-1.05 ms       | 1.08-1.44 ms        | 1.16-1.40 ms | 82 MiB       |
//! | 30 m (half new)          | 0     | 3.12-3.82 ms | 1.77-1.86 ms       | 2.06-2.65 ms        | 1.56-1.97 ms | 267 MiB      |
//! | 70 m (all new)           | 0     | 5.36-5.85 ms | 5.44-6.20 ms       | 5.53-6.90 ms        | 4.82-5.16 ms | 800 MiB      |
//! | 1 m steps                | 20 ms | 4.13-4.49 ms | 1.85-2.24 ms       | 2.05-2.31 ms        | 2.17-2.38 ms |              |
//! | 30 m                     | 20 ms | 4.76-5.70 ms | 1.86-2.17 ms       | 2.29-2.41 ms        | 2.06-2.34 ms |              |
//! | 70 m                     | 20 ms | 6.33-6.61 ms | 1.94-2.47 ms       | 2.46-2.49 ms        | 2.13-2.60 ms |              |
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
//!   spawned during it (new ground after a pause: 5.6 -> 2.9 ms for the tile tasks);
//! - spare chunks mapped with `MAP_POPULATE` and band tables resident from init: the
//!   random planner's jumps to all-new ground in `plan_bench` had waited 2-3 ms per
//!   image for the prefault thread (which touched pages at 1.6-6 us each) and faulted
//!   band pages in the band shift (0.7-1.5 ms, now 0.22-0.47 ms); its mission median
//!   went 3.0-3.7 -> 1.5-2.0 ms, and the first update of a mission about 20-30 -> 5 ms
//!   (timers in the update, one run each).
//!
//! Each update moves about 20 MB (7 MB of records read and written, 5 MB of
//! prediction read). Back to back over all-new ground with nothing in between, as in
//! the 70 m sweep, stays at about 5 ms: each image needs about 11 MB of fresh chunks,
//! more than the prefault thread maps while the update runs, so the update waits for it
//! (faulting pages in the update itself, beside that thread, was slower: 9.5 instead of
//! 6.2 ms, measured before `MAP_POPULATE`). In a mission the network and the planner run
//! in between. After a 20 ms pause, the idle vCPUs resume late and the update runs on
//! one core for its first milliseconds.
//!
//! Tried and dropped: 12 instead of 2 spare chunks (no gain, +55 MiB); transparent huge
//! pages (`MADV_HUGEPAGE`: faults 3-6x cheaper on memory the VM has used before, but the
//! first 64 MB took 230 ms, 14 us per 4 KiB, and 190 ms in the session before); `rayon::join` of the three band shifts
//! (slower: the worker has gone back to sleep); prefetching the uncertainty table's rows
//! or the band rows of the shifts (no gain); waking every worker instead of one
//! (`rayon::spawn_broadcast`: 1 m steps after a pause 2.6-2.8 instead of 1.8-2.3 ms);
//! reading the band tables through the `memory` module's mapping type (queries about
//! 20 % slower: they stay plain vectors, written once per page at init).
//!
//! Init 8-11 ms (was 0.17-0.25 ms before the band tables were made resident). Block
//! query (`footprint_stats`, three sums; median of 15 batches of 10 000) varies with
//! the run and the sweep: fb70af1 43-284 ns, now 45-353 ns over the runs of the table
//! above, no difference beyond that noise (replans in the README agree).
//! Whole missions: see `ipp bench plan` in the README. `demo` scale (600 x 600 cells,
//! 64 x 64 images): update 0.10-0.14 ms (fb70af1 0.13-0.14 ms, same session).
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
