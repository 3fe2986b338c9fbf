use crate::codec;
use crate::prefetch::prefetch;
use crate::projection::{Measurements, Projection, RowView};
use crate::slab::{NO_SLOT, Slab};
use crate::sums::{EDGE, TILE, TS, TileRect, TiledSums, add_one_over_block, rebuild_sat};
use crate::{MapError, MapperConfig, SemanticFusion};
use ipp_core::{CellRect, Grid, Prediction, Rect};
use multiversion::multiversion;
use ndarray::{ArrayBase, Data, Dimension};
use std::borrow::Cow;
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, Ordering};

/// Cells per tile.
const TT: usize = TILE * TILE;
/// How many rows ahead the update kernel prefetches (see the `prefetch` module).
const PREFETCH_ROWS: usize = 2;
/// Added to the measurement variance as in the reference, so a zero-uncertainty
/// measurement on a zero-variance cell gives gain 0 instead of 0/0.
const GAIN_EPS: f32 = 1e-8;
/// Log-odds fusion clips every measured probability into `[P_MIN, 1 - P_MIN]` (the
/// T-RO value), so that each log-odds term is finite.
const P_MIN: f64 = 1e-6;
/// Local hit tables are u32: a tile holds `TILE^2` cells, so at most
/// `u32::MAX / TILE^2` updates (about one million images) fit.
const MAX_UPDATES: u64 = (u32::MAX as u64) / (TT as u64);

/// A per-cell layer, for row-wise export.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Layer {
    Mean(usize),
    Variance,
    Uncertainty,
}

/// A per-cell count layer, for row-wise export.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Counts {
    /// Updates per cell.
    Hits,
    /// Labelled images per cell.
    Train,
}

/// Sums over one block of cells, the quantities the planners score footprints with.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FootprintStats {
    /// Cells in the block (after clamping to the map).
    pub cells: u64,
    /// Sum of the uncertainty map (running mean of MI) over the block.
    pub uncertainty: f64,
    /// Sum of the hit counts over the block.
    pub hits: u64,
    /// Cells of the block never observed (hit count 0).
    pub unknown: u64,
}

/// Resident memory of a map, in bytes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct MemoryUsage {
    /// Observed (allocated) tiles.
    pub tiles: usize,
    /// Class means, variance and uncertainty of the observed tiles.
    pub layers: usize,
    /// Local summed-area tables of the observed tiles (and of the train counts' tiles).
    pub tables: usize,
    /// Dense band and coarse tables (resident from init up to about 11 500^2 cells; the
    /// train counts' from the first labelled image).
    pub index: usize,
}

impl MemoryUsage {
    /// Layers, tables and index together (`tiles` is a count, not bytes).
    #[must_use]
    pub fn total(&self) -> usize {
        self.layers + self.tables + self.index
    }
}

/// The Kalman class means, per tile and all zero at the prior: `K` planes of the high
/// 16 bits of the 24-bit fixed-point offsets `mean - 1/K` (see the `codec` module) in
/// `hi`, and `K` planes of their low 8 bits in `lo` (same slot).
#[derive(Debug, Clone)]
struct FixedMeans {
    hi: Slab<u16>,
    lo: Slab<u8>,
}

impl FixedMeans {
    /// Stored offset of class `k`'s mean from the prior at `at` of a tile, in probability.
    #[inline]
    fn offset(&self, slot: u32, k: usize, at: usize) -> f32 {
        let i = k * TT + at;
        codec::decode(self.hi.get(slot)[i], self.lo.get(slot)[i]) as f32 * codec::STEP
    }
}

/// The terrain map of one mission: the semantic map (K class means fused by a Kalman
/// filter sharing one variance layer, or K log-odds), the running-mean uncertainty map
/// and the hit map, stored in lazily allocated `TILE x TILE` tiles, with O(1) block
/// sums for planners.
///
/// See the crate docs for the update rules, the memory layout and the figures.
#[derive(Debug, Clone)]
pub struct TerrainMap {
    grid: Grid,
    classes: usize,
    prior_mean: f32,
    /// `l0 = ln(p0 / (1 - p0))`, `p0 = 1/K`: the log-odds of the prior.
    log_odds_prior: f64,
    prior_variance: f32,
    prior_precision: f32,
    ntx: usize,
    /// Present exactly under Kalman fusion (log-odds keeps its state in `planes`), so
    /// it also tells the rule.
    means: Option<FixedMeans>,
    /// Per tile (same slot), all zero at the prior: the fusion's f32 state (Kalman: one
    /// plane of accumulated precision `1/P - 1/P0`; log-odds: `K` planes of `l_k - l0`),
    /// then one plane of the uncertainty running mean, the last.
    planes: Slab<f32>,
    /// Slot of each tile in the layer slabs, [`NO_SLOT`] while unobserved.
    slots: Vec<u32>,
    /// Uncertainty sums (f64: exact enough for any map size).
    unc: TiledSums<f64>,
    /// Hit counts live ONLY here; a cell's count is a 4-entry difference.
    hits: TiledSums<u32>,
    /// Observed-cell counts (hits > 0).
    seen: TiledSums<u16>,
    updates: u64,
    /// Train counts (labelled images per cell), like the hits only as their SAT. Made
    /// with the first labelled image, so a map that never gets one (the IROS loop's
    /// planners do not read it) pays nothing for its dense tables.
    train: Option<TiledSums<u32>>,
    /// Labelled images counted in `train`.
    train_updates: u64,
}

/// Everything one tile of an update writes: its layer records, its local summed-area
/// tables and the record of how their edges change (for the band shifts).
struct TileUpdate<'a> {
    id: usize,
    hi: &'a mut [u16],
    lo: &'a mut [u8],
    planes: &'a mut [f32],
    hits: &'a mut [u32],
    unc: &'a mut [f64],
    seen: &'a mut [u16],
    /// Where the kernel records the tables' edge changes ([`EDGE`] values each, zeroed).
    hits_delta: &'a mut [f64],
    seen_delta: &'a mut [f64],
    unc_delta: &'a mut [f64],
}

/// The per-image constants of the update kernel.
struct Fusion<'a> {
    meas: &'a Measurements<'a>,
    block: CellRect,
    classes: usize,
    rule: SemanticFusion,
    prior_mean: f32,
    prior_precision: f32,
    log_odds_prior: f64,
    ntx: usize,
}

/// Row-major contiguous data of an array, borrowed when it already is.
fn contiguous<S: Data<Elem = f32>, D: Dimension>(a: &ArrayBase<S, D>) -> Cow<'_, [f32]> {
    match a.as_slice() {
        Some(s) => Cow::Borrowed(s),
        None => Cow::Owned(a.iter().copied().collect()),
    }
}

/// The part of the block range `lo..hi` (cells) inside tile `t`, in tile-local cells.
#[inline]
fn tile_span(lo: usize, hi: usize, t: usize) -> (usize, usize) {
    (
        lo.max(t * TILE) - t * TILE,
        hi.min((t + 1) * TILE) - t * TILE,
    )
}

/// Hit count of local cell `(a, b)` from a local hit SAT.
#[inline]
fn hit_at(h: &[u32], a: usize, b: usize) -> u32 {
    (h[(a + 1) * TS + b + 1].wrapping_sub(h[a * TS + b + 1]))
        .wrapping_sub(h[(a + 1) * TS + b].wrapping_sub(h[a * TS + b]))
}

impl TerrainMap {
    /// A fresh map at the prior. Allocates only the dense band tables, `2 * 3 * cells /
    /// TILE` f64, made resident at once for maps up to about 11 500 x 11 500 cells (27 MB
    /// in 8-11 ms at paper scale, see `TiledSums::new`); tiles come with their first
    /// observation. Fails on a bad config.
    pub fn new(config: &MapperConfig) -> Result<Self, MapError> {
        let grid = config.grid()?;
        let (nty, ntx) = (grid.height.div_ceil(TILE), grid.width.div_ceil(TILE));
        let k = config.class_number;
        let (means, state_planes) = match config.fusion {
            SemanticFusion::Kalman => (
                Some(FixedMeans {
                    hi: Slab::new(k * TT),
                    lo: Slab::new(k * TT),
                }),
                1,
            ),
            SemanticFusion::LogOdds => (None, k),
        };
        let p0 = 1.0 / k as f64;
        Ok(Self {
            grid,
            classes: k,
            prior_mean: 1.0 / k as f32,
            log_odds_prior: (p0 / (1.0 - p0)).ln(),
            prior_variance: config.prior_variance,
            prior_precision: 1.0 / config.prior_variance,
            ntx,
            means,
            planes: Slab::new((state_planes + 1) * TT),
            slots: vec![NO_SLOT; nty * ntx],
            unc: TiledSums::new(nty, ntx),
            hits: TiledSums::new(nty, ntx),
            seen: TiledSums::new(nty, ntx),
            updates: 0,
            train: None,
            train_updates: 0,
        })
    }

    /// The map's cells: size, metres per cell, world extent.
    #[must_use]
    pub fn grid(&self) -> &Grid {
        &self.grid
    }

    /// Classes `K` (`class_number`); every prediction fused must have as many.
    #[must_use]
    pub fn num_classes(&self) -> usize {
        self.classes
    }

    /// The semantic fusion rule the map was built with.
    #[must_use]
    pub fn fusion(&self) -> SemanticFusion {
        if self.means.is_some() {
            SemanticFusion::Kalman
        } else {
            SemanticFusion::LogOdds
        }
    }

    /// Variance of every class mean before any update (under log-odds, the constant
    /// value of the variance layer).
    #[must_use]
    pub fn prior_variance(&self) -> f32 {
        self.prior_variance
    }

    /// Images fused so far.
    #[must_use]
    pub fn updates(&self) -> u64 {
        self.updates
    }

    /// Map cells a world rectangle covers (cells whose centre lies inside it).
    #[must_use]
    pub fn cells_of(&self, rect: &Rect) -> CellRect {
        self.grid.cells_of(rect)
    }

    /// Fuses one prediction taken with ground footprint `footprint` (metres).
    ///
    /// Every cell of `grid.cells_of(footprint)` receives exactly one Kalman or log-odds
    /// update with the mean of its pixels (see [`crate`] docs on the projection), its
    /// uncertainty running mean and hit count advance by one, and the block-sum
    /// tables are brought up to date. Returns the updated block.
    ///
    /// Fails, leaving the map unchanged, on a prediction of the wrong shape or with an
    /// invalid uncertainty, a footprint outside the map or covering no cell centre, when
    /// the hit tables are full, or when the OS refuses memory for new tiles.
    pub fn update(
        &mut self,
        prediction: &Prediction,
        footprint: &Rect,
    ) -> Result<CellRect, MapError> {
        self.update_with(prediction, footprint, fuse_tile)
    }

    /// [`Self::update`] with the tile kernel `kernel` (tests compare the compilations).
    fn update_with(
        &mut self,
        prediction: &Prediction,
        footprint: &Rect,
        kernel: TileKernel,
    ) -> Result<CellRect, MapError> {
        // Wakes a pool worker now, a few hundred microseconds before the tile tasks:
        // after idle time a virtual machine's vCPU can take about 2 ms to resume a woken thread,
        // and the tasks would run on one thread until then. Measured with and without
        // in docs/PERFORMANCE.md (about 1 ms per update after a pause).
        rayon::spawn(|| ());
        let block = self.check(prediction, footprint)?;
        let (_, height, width) = prediction.probabilities.dim();
        let probs = contiguous(&prediction.probabilities);
        let mi = contiguous(&prediction.uncertainty);
        validate_uncertainty(&mi, width)?;

        let proj = Projection::new(&self.grid, footprint, block, height, width);
        let meas = Measurements::new(&proj, &probs, &mi, self.classes, width);
        let tiles = TileRect::of(&block);
        let ntx = self.ntx;
        let ids: Vec<usize> = (tiles.ti0..tiles.ti1)
            .flat_map(|ti| (tiles.tj0..tiles.tj1).map(move |tj| ti * ntx + tj))
            .collect();
        self.allocate(&ids)?;

        // Tiles are independent: each is updated by one task, start to finish (semantic
        // pass, then its tables), so its records stay in cache between the passes and
        // results do not depend on the thread count.
        let slots: Vec<u32> = ids.iter().map(|&id| self.slots[id]).collect();
        let rule = self.fusion();
        let mut deltas = vec![0.0; 3 * ids.len() * EDGE];
        let (hits_delta, rest) = deltas.split_at_mut(ids.len() * EDGE);
        let (seen_delta, unc_delta) = rest.split_at_mut(ids.len() * EDGE);
        let (his, los): (Vec<&mut [u16]>, Vec<&mut [u8]>) = match &mut self.means {
            Some(m) => (m.hi.records_mut(&slots), m.lo.records_mut(&slots)),
            // Log-odds: empty fixed-point records, its state is in `planes`.
            None => slots.iter().map(|_| Default::default()).unzip(),
        };
        let jobs: Vec<TileUpdate<'_>> = his
            .into_iter()
            .zip(los)
            .zip(self.planes.records_mut(&slots))
            .zip(self.hits.locals_mut(&ids))
            .zip(self.unc.locals_mut(&ids))
            .zip(self.seen.locals_mut(&ids))
            .zip(hits_delta.chunks_mut(EDGE))
            .zip(seen_delta.chunks_mut(EDGE))
            .zip(unc_delta.chunks_mut(EDGE))
            .zip(&ids)
            .map(
                |(((((((((hi, lo), planes), hits), unc), seen), hd), sd), ud), &id)| TileUpdate {
                    id,
                    hi,
                    lo,
                    planes,
                    hits,
                    unc,
                    seen,
                    hits_delta: hd,
                    seen_delta: sd,
                    unc_delta: ud,
                },
            )
            .collect();
        let fusion = Fusion {
            meas: &meas,
            block,
            classes: self.classes,
            rule,
            prior_mean: self.prior_mean,
            prior_precision: self.prior_precision,
            log_odds_prior: self.log_odds_prior,
            ntx,
        };
        let any_new = run_here_and_on_pool(jobs, |job| kernel(job, &fusion));
        // Serial: the three tables' band shifts on two threads (rayon::join) took
        // 0.30-0.72 instead of 0.25-0.58 ms (map_bench, both variants interleaved).
        self.hits.shift(tiles, hits_delta);
        if any_new {
            self.seen.shift(tiles, seen_delta);
        }
        self.unc.shift(tiles, unc_delta);
        self.updates += 1;
        self.replenish_spares();
        Ok(block)
    }

    /// Shape, footprint and capacity checks of [`Self::update`]; returns the target block.
    fn check(&self, prediction: &Prediction, footprint: &Rect) -> Result<CellRect, MapError> {
        let (k, height, width) = prediction.probabilities.dim();
        if k != self.classes {
            return Err(MapError::ClassMismatch {
                prediction: k,
                map: self.classes,
            });
        }
        if height == 0 || width == 0 {
            return Err(MapError::EmptyPrediction { height, width });
        }
        if prediction.uncertainty.dim() != (height, width) {
            return Err(MapError::PredictionShape {
                probabilities: [k, height, width],
                uncertainty: prediction.uncertainty.dim().into(),
            });
        }
        let block = self.check_footprint(footprint)?;
        if self.updates >= MAX_UPDATES {
            return Err(MapError::TooManyUpdates {
                updates: self.updates,
            });
        }
        Ok(block)
    }

    /// The cells of `footprint`: it must be finite, inside the map and cover a cell centre.
    fn check_footprint(&self, footprint: &Rect) -> Result<CellRect, MapError> {
        let extent = self.grid.extent();
        let finite = [footprint.x0, footprint.y0, footprint.x1, footprint.y1]
            .iter()
            .all(|v| v.is_finite());
        if !finite
            || !extent.contains(footprint)
            || footprint.width() <= 0.0
            || footprint.height() <= 0.0
        {
            return Err(MapError::FootprintOutside {
                footprint: *footprint,
                extent,
            });
        }
        let block = self.grid.cells_of(footprint);
        if block.is_empty() {
            return Err(MapError::EmptyFootprint {
                footprint: *footprint,
                gsd: self.grid.gsd,
            });
        }
        Ok(block)
    }

    /// Counts one labelled image taken with ground footprint `footprint` (metres): the
    /// train count of every cell of `grid.cells_of(footprint)` (the cells
    /// [`Self::update`] fuses it into) advances by one, and its block sums stay O(1)
    /// ([`Self::train_count_sum`]). Independent of the semantic layers: the informed
    /// prior counts the labelled images of earlier missions, which the map never saw.
    ///
    /// Fails, leaving the map unchanged, on a footprint outside the map or covering no
    /// cell centre, when the count tables are full, or when the OS refuses memory.
    pub fn add_train_count(&mut self, footprint: &Rect) -> Result<CellRect, MapError> {
        let block = self.check_footprint(footprint)?;
        if self.train_updates >= MAX_UPDATES {
            return Err(MapError::TooManyUpdates {
                updates: self.train_updates,
            });
        }
        let tiles = TileRect::of(&block);
        let ntx = self.ntx;
        let nty = self.slots.len() / ntx;
        let train = self.train.get_or_insert_with(|| TiledSums::new(nty, ntx));
        let ids: Vec<usize> = (tiles.ti0..tiles.ti1)
            .flat_map(|ti| (tiles.tj0..tiles.tj1).map(move |tj| ti * ntx + tj))
            .collect();
        train.reserve(ids.iter().filter(|&&id| train.local(id).is_none()).count())?;
        let mut delta = vec![0.0; ids.len() * EDGE];
        for (&id, d) in ids.iter().zip(delta.chunks_mut(EDGE)) {
            let (ti, tj) = (id / ntx, id % ntx);
            let (ra, rb) = tile_span(block.r0, block.r1, ti);
            let (ca, cb) = tile_span(block.c0, block.c1, tj);
            add_one_over_block(train.local_mut(id), ra..rb, ca..cb, d);
        }
        train.shift(tiles, &delta);
        train.replenish();
        self.train_updates += 1;
        Ok(block)
    }

    /// Labelled images counted by [`Self::add_train_count`] so far.
    #[must_use]
    pub fn train_updates(&self) -> u64 {
        self.train_updates
    }

    /// Sum of train counts (labelled images per cell) over `block` (clamped to the
    /// map), O(1) and exact.
    #[must_use]
    pub fn train_count_sum(&self, block: &CellRect) -> u64 {
        self.train
            .as_ref()
            .map_or(0, |t| t.sum(&self.clamp(block)) as u64)
    }

    /// Number of labelled images whose footprint covered a cell.
    #[must_use]
    pub fn train_count(&self, row: usize, col: usize) -> Option<u32> {
        let (id, _) = self.locate(row, col)?;
        Some(Self::count_at(self.train.as_ref(), id, row, col))
    }

    /// Allocates the new tiles among `ids` (and their tables) as zeros, the prior. Fails
    /// only when the OS refuses the memory, before any tile is assigned.
    fn allocate(&mut self, ids: &[usize]) -> Result<(), MapError> {
        let new = ids.iter().filter(|&&id| self.slots[id] == NO_SLOT).count();
        self.planes.reserve(new)?;
        if let Some(m) = &mut self.means {
            m.hi.reserve(new)?;
            m.lo.reserve(new)?;
        }
        self.hits.reserve(new)?;
        self.seen.reserve(new)?;
        self.unc.reserve(new)?;
        for &id in ids {
            if self.slots[id] == NO_SLOT {
                self.slots[id] = self.planes.push();
                if let Some(m) = &mut self.means {
                    m.hi.push();
                    m.lo.push();
                }
                self.hits.local_mut(id);
                self.seen.local_mut(id);
                self.unc.local_mut(id);
            }
        }
        Ok(())
    }

    /// Has the next spare chunks of every slab prepared in the background (see the
    /// `slab` module), now that the update's own work is done.
    fn replenish_spares(&mut self) {
        if let Some(m) = &mut self.means {
            m.hi.replenish();
            m.lo.replenish();
        }
        self.planes.replenish();
        self.hits.replenish();
        self.seen.replenish();
        self.unc.replenish();
    }

    fn clamp(&self, block: &CellRect) -> CellRect {
        block.intersect(&self.grid.all())
    }

    /// Sum of the uncertainty map over `block` (clamped to the map), O(1).
    #[must_use]
    pub fn uncertainty_sum(&self, block: &CellRect) -> f64 {
        self.unc.sum(&self.clamp(block))
    }

    /// Sum of hit counts over `block` (clamped to the map), O(1) and exact.
    #[must_use]
    pub fn hits_sum(&self, block: &CellRect) -> u64 {
        self.hits.sum(&self.clamp(block)) as u64
    }

    /// Never-observed cells in `block` (clamped to the map), O(1) and exact.
    #[must_use]
    pub fn unknown_count(&self, block: &CellRect) -> u64 {
        let b = self.clamp(block);
        b.len() as u64 - self.seen.sum(&b) as u64
    }

    /// All three block sums at once.
    #[must_use]
    pub fn footprint_stats(&self, block: &CellRect) -> FootprintStats {
        let b = self.clamp(block);
        FootprintStats {
            cells: b.len() as u64,
            uncertainty: self.unc.sum(&b),
            hits: self.hits.sum(&b) as u64,
            unknown: b.len() as u64 - self.seen.sum(&b) as u64,
        }
    }

    /// Cells observed at least once.
    #[must_use]
    pub fn observed_cells(&self) -> u64 {
        self.seen.sum(&self.grid.all()) as u64
    }

    /// Cell blocks of the allocated tiles (clamped to the map): every observed cell
    /// lies in one of them, so scans for observed cells (frontiers) can skip the rest.
    pub fn observed_blocks(&self) -> impl Iterator<Item = CellRect> + '_ {
        self.slots
            .iter()
            .enumerate()
            .filter(|&(_, &slot)| slot != NO_SLOT)
            .map(|(id, _)| self.tile_cells(id))
    }

    /// The cells of tile `id`, clamped to the map.
    fn tile_cells(&self, id: usize) -> CellRect {
        let (ti, tj) = (id / self.ntx, id % self.ntx);
        self.clamp(&CellRect {
            r0: ti * TILE,
            c0: tj * TILE,
            r1: (ti + 1) * TILE,
            c1: (tj + 1) * TILE,
        })
    }

    fn slot(&self, id: usize) -> Option<u32> {
        let slot = self.slots[id];
        (slot != NO_SLOT).then_some(slot)
    }

    fn locate(&self, row: usize, col: usize) -> Option<(usize, usize)> {
        (row < self.grid.height && col < self.grid.width).then(|| {
            (
                (row / TILE) * self.ntx + col / TILE,
                (row % TILE) * TILE + col % TILE,
            )
        })
    }

    /// Stored f32 plane `plane` at a cell (0 = prior where the tile was never observed).
    fn stored(&self, plane: usize, row: usize, col: usize) -> Option<f32> {
        let (id, at) = self.locate(row, col)?;
        Some(
            self.slot(id)
                .map_or(0.0, |s| self.planes.get(s)[plane * TT + at]),
        )
    }

    /// Index of the uncertainty plane in a tile's `planes` record (the last).
    fn unc_plane(&self) -> usize {
        self.planes.record() / TT - 1
    }

    /// Class probability of the stored log-odds offset `l - l0`: `sigmoid(l)`.
    #[inline]
    fn log_odds_probability(&self, offset: f32) -> f32 {
        (1.0 / (1.0 + (-(f64::from(offset) + self.log_odds_prior)).exp())) as f32
    }

    /// Fused probability of `class` at a cell: the Kalman posterior mean, or under
    /// log-odds `sigmoid(l)` (per class, so the K values need not sum to 1); the prior
    /// `1/K` where never observed. `None` outside the map or class range.
    #[must_use]
    pub fn mean(&self, class: usize, row: usize, col: usize) -> Option<f32> {
        (class < self.classes).then_some(())?;
        let (id, at) = self.locate(row, col)?;
        let slot = self.slot(id);
        Some(match &self.means {
            Some(m) => self.prior_mean + slot.map_or(0.0, |s| m.offset(s, class, at)),
            None => {
                self.log_odds_probability(slot.map_or(0.0, |s| self.planes.get(s)[class * TT + at]))
            }
        })
    }

    /// Posterior variance (shared by all classes) at a cell; under log-odds, which has
    /// none, the constant `prior_variance`.
    #[must_use]
    pub fn variance(&self, row: usize, col: usize) -> Option<f32> {
        match self.fusion() {
            SemanticFusion::Kalman => {
                Some(1.0 / (self.prior_precision + self.stored(0, row, col)?))
            }
            SemanticFusion::LogOdds => self.locate(row, col).map(|_| self.prior_variance),
        }
    }

    /// Running mean of the measured uncertainty at a cell (0 where never observed).
    #[must_use]
    pub fn uncertainty(&self, row: usize, col: usize) -> Option<f32> {
        self.stored(self.unc_plane(), row, col)
    }

    /// Number of updates a cell has received.
    #[must_use]
    pub fn hits(&self, row: usize, col: usize) -> Option<u32> {
        let (id, _) = self.locate(row, col)?;
        Some(Self::count_at(Some(&self.hits), id, row, col))
    }

    /// A cell's value in the count table `table` (hits, train counts) of tile `id`.
    fn count_at(table: Option<&TiledSums<u32>>, id: usize, row: usize, col: usize) -> u32 {
        table
            .and_then(|t| t.local(id))
            .map_or(0, |h| hit_at(h, row % TILE, col % TILE))
    }

    /// One map row of `layer` values into `out` (`grid.width` long).
    pub(crate) fn layer_row(&self, layer: Layer, row: usize, out: &mut [f32]) {
        if layer == Layer::Variance && self.fusion() == SemanticFusion::LogOdds {
            out.fill(self.prior_variance);
            return;
        }
        let (ti, a) = (row / TILE, row % TILE);
        for (tj, chunk) in out.chunks_mut(TILE).enumerate() {
            let Some(slot) = self.slot(ti * self.ntx + tj) else {
                chunk.fill(0.0);
                continue;
            };
            // The f32 plane to copy: Kalman precision, log-odds class or uncertainty.
            let plane = match (layer, &self.means) {
                (Layer::Mean(k), Some(m)) => {
                    let at = k * TT + a * TILE;
                    let hi = &m.hi.get(slot)[at..at + chunk.len()];
                    let lo = &m.lo.get(slot)[at..at + chunk.len()];
                    for ((v, &h), &l) in chunk.iter_mut().zip(hi).zip(lo) {
                        *v = codec::decode(h, l) as f32 * codec::STEP;
                    }
                    continue;
                }
                (Layer::Mean(k), None) => k,
                (Layer::Variance, _) => 0,
                (Layer::Uncertainty, _) => self.unc_plane(),
            };
            chunk.copy_from_slice(&self.planes.get(slot)[plane * TT + a * TILE..][..chunk.len()]);
        }
        match (layer, self.fusion()) {
            (Layer::Mean(_), SemanticFusion::Kalman) => {
                out.iter_mut().for_each(|v| *v += self.prior_mean);
            }
            (Layer::Mean(_), SemanticFusion::LogOdds) => out
                .iter_mut()
                .for_each(|v| *v = self.log_odds_probability(*v)),
            (Layer::Variance, _) => out
                .iter_mut()
                .for_each(|v| *v = 1.0 / (self.prior_precision + *v)),
            (Layer::Uncertainty, _) => {}
        }
    }

    /// One map row of hit counts into `out` (`grid.width` long).
    pub(crate) fn hits_row(&self, row: usize, out: &mut [u32]) {
        self.count_row(Counts::Hits, row, out);
    }

    /// One map row of the count layer `counts` into `out` (`grid.width` long).
    pub(crate) fn count_row(&self, counts: Counts, row: usize, out: &mut [u32]) {
        let table = match counts {
            Counts::Hits => Some(&self.hits),
            Counts::Train => self.train.as_ref(),
        };
        let (ti, a) = (row / TILE, row % TILE);
        for (tj, chunk) in out.chunks_mut(TILE).enumerate() {
            match table.and_then(|t| t.local(ti * self.ntx + tj)) {
                Some(h) => chunk
                    .iter_mut()
                    .enumerate()
                    .for_each(|(b, v)| *v = hit_at(h, a, b)),
                None => chunk.fill(0),
            }
        }
    }

    /// Resident bytes by part (the figure behind the crate docs' memory table).
    #[must_use]
    pub fn memory(&self) -> MemoryUsage {
        MemoryUsage {
            tiles: self.planes.len(),
            layers: self.planes.bytes()
                + self
                    .means
                    .as_ref()
                    .map_or(0, |m| m.hi.bytes() + m.lo.bytes()),
            tables: self.unc.local_bytes()
                + self.hits.local_bytes()
                + self.seen.local_bytes()
                + self.train.as_ref().map_or(0, TiledSums::local_bytes),
            index: self.unc.index_bytes()
                + self.hits.index_bytes()
                + self.seen.index_bytes()
                + self.train.as_ref().map_or(0, TiledSums::index_bytes),
        }
    }
}

/// A compilation of the tile kernel [`fuse_tile_body`].
type TileKernel = for<'a, 'b> fn(TileUpdate<'a>, &Fusion<'b>) -> bool;

/// [`fuse_tile_body`] compiled twice and picked at run time: built for AVX2 + FMA, the
/// tile tasks took 1.07 instead of 1.54 ms per 400 x 400 image back to back
/// (`map_bench paper 85 1`, whole crate for x86-64-v3 against baseline, one run each).
/// Results are bit-identical to the baseline compilation (no fused multiply-add is
/// formed: Rust does not contract `a * b + c`, and every operation is element-wise or
/// in order); a test checks it.
#[multiversion(targets("x86_64+avx2+fma"))]
fn fuse_tile<'a, 'b>(t: TileUpdate<'a>, f: &Fusion<'b>) -> bool {
    fuse_tile_body(t, f)
}

/// Fuses the image into one tile: semantic (Kalman or log-odds) and running-mean pass
/// over the block's rows in the tile, then its hit, observed-count and uncertainty
/// tables, recording their edge changes. Returns whether the block held cells of the
/// tile never observed before (only then does the observed-count table change). Always
/// inlined, so each clone of [`fuse_tile`] compiles it for its own target.
#[inline(always)]
fn fuse_tile_body(t: TileUpdate<'_>, f: &Fusion<'_>) -> bool {
    let (ti, tj) = (t.id / f.ntx, t.id % f.ntx);
    let (ra, rb) = tile_span(f.block.r0, f.block.r1, ti);
    let (ca, cb) = tile_span(f.block.c0, f.block.c1, tj);
    let len = cb - ca;
    let from = tj * TILE + ca - f.block.c0;
    // The fusion's state planes (Kalman precision or K log-odds), then uncertainty.
    let (state, unc_plane) = t.planes.split_at_mut(t.planes.len() - TT);
    let mut buf = Vec::new();
    let mut fresh = false;
    for a in ra..rb {
        let ahead = a + PREFETCH_ROWS;
        if ahead < rb {
            f.meas
                .prefetch_row(ti * TILE + ahead - f.block.r0, from..from + len);
            let at = ahead * TILE + ca;
            // (Under log-odds `hi` and `lo` are empty: no-ops.)
            for k in 0..f.classes {
                prefetch(t.hi, k * TT + at, len);
                prefetch(t.lo, k * TT + at, len);
            }
            for plane in 0..state.len() / TT {
                prefetch(state, plane * TT + at, len);
            }
            prefetch(unc_plane, at, len);
            prefetch(t.hits, (ahead + 1) * TS + ca, len + 1);
        }
        let view = f
            .meas
            .row(ti * TILE + a - f.block.r0, from..from + len, &mut buf);
        let at = a * TILE + ca;
        match f.rule {
            SemanticFusion::Kalman => {
                kalman_row(t.hi, t.lo, &mut state[at..at + len], &view, f, at);
            }
            SemanticFusion::LogOdds => log_odds_row(state, &view, f, at),
        }
        let unc = &mut unc_plane[at..at + len];
        let mi = view.mi();
        // Hit counts before this image, from the hit table's rows a and a + 1.
        let above = &t.hits[a * TS + ca..a * TS + cb + 1];
        let below = &t.hits[(a + 1) * TS + ca..(a + 1) * TS + cb + 1];
        for (i, (u, &mi)) in unc.iter_mut().zip(mi).enumerate() {
            let n = (below[i + 1].wrapping_sub(above[i + 1]))
                .wrapping_sub(below[i].wrapping_sub(above[i]));
            fresh |= n == 0;
            // n <= MAX_UPDATES fits i32 (a faster conversion than from u32).
            *u += (mi - *u) / (n as i32 + 1) as f32;
        }
    }
    add_one_over_block(t.hits, ra..rb, ca..cb, t.hits_delta);
    if fresh {
        let hits = &*t.hits;
        let observed = |a, b| f64::from(u8::from(hit_at(hits, a, b) > 0));
        rebuild_sat(t.seen, ra, ca, observed, t.seen_delta);
    }
    let unc = |a, b| f64::from(unc_plane[a * TILE + b]);
    rebuild_sat(t.unc, ra, ca, unc, t.unc_delta);
    fresh
}

/// Kalman update of the run of cells `at..at + info.len()` of one tile row: the gains
/// from the accumulated precisions `info` (advanced here), then every class's means.
#[inline(always)]
fn kalman_row(
    hi: &mut [u16],
    lo: &mut [u8],
    info: &mut [f32],
    view: &RowView<'_>,
    f: &Fusion<'_>,
    at: usize,
) {
    let len = info.len();
    // Kalman gain in information form: with P = 1/(1/P0 + info) and
    // s = MI + 1e-8, g = P/(P + s) = 1/(1 + s/P), and P' = (1 - g) P is
    // 1/P' = 1/P + 1/s.
    let mut gain = [0.0f32; TILE];
    for ((g, l), &mi) in gain.iter_mut().zip(info.iter_mut()).zip(view.mi()) {
        let s = mi + GAIN_EPS;
        *g = 1.0 / (1.0 + s * (f.prior_precision + *l));
        *l += 1.0 / s;
    }
    for k in 0..f.classes {
        let span = k * TT + at..k * TT + at + len;
        codec::kalman_run(
            &mut hi[span.clone()],
            &mut lo[span],
            view.prob(k),
            &gain,
            f.prior_mean,
        );
    }
}

/// A measured probability clipped into `[P_MIN, 1 - P_MIN]` (NaN to `P_MIN`), in f64:
/// near the upper bound `1 - p` is about 1e-6, which f32 resolves only to a few per cent.
#[inline(always)]
fn clip_probability(p: f32) -> f64 {
    let p = f64::from(p);
    if p > 1.0 - P_MIN {
        1.0 - P_MIN
    } else if p >= P_MIN {
        p
    } else {
        P_MIN
    }
}

/// Log-odds update (T-RO) of the run of cells `at..` of one tile row in the K state
/// planes `state`, which hold `l_k - l0`: the measured probabilities clipped, renormalised
/// over the classes, and `l_k += ln(p_k / (1 - p_k)) - l0`. The uncertainty is not used.
#[inline(always)]
fn log_odds_row(state: &mut [f32], view: &RowView<'_>, f: &Fusion<'_>, at: usize) {
    let len = view.mi().len();
    let mut total = [0.0f64; TILE];
    let total = &mut total[..len];
    for k in 0..f.classes {
        for (s, &p) in total.iter_mut().zip(view.prob(k)) {
            *s += clip_probability(p);
        }
    }
    for k in 0..f.classes {
        let run = &mut state[k * TT + at..][..len];
        for ((l, &p), &s) in run.iter_mut().zip(view.prob(k)).zip(&*total) {
            // The odds of the renormalised p = c / s: p / (1 - p) = c / (s - c).
            let c = clip_probability(p);
            *l += ((c / (s - c)).ln() - f.log_odds_prior) as f32;
        }
    }
}

/// Runs `work` on every item, on the calling thread and on the other threads of the
/// rayon pool at once, items taken in order from a shared queue; returns whether any
/// call returned `true`.
///
/// Why not `par_iter`: called from outside the pool, it parks the calling thread and
/// waits for pool workers, and after idle time a virtual machine's vCPU can take about 2 ms to
/// resume a woken worker, so in missions one thread often did every tile. The calling
/// thread is awake: it starts at once and the workers join when they resume. Mission
/// map-update medians (`plan_bench paper`, three interleaved runs each): fixed-horizon
/// 2.22-2.29 -> 1.62-1.67 ms, lawnmower 1.92-2.08 -> 1.34-1.55 ms; after a 20 ms sleep
/// (`map_bench paper 85 1 20`) about the same (1.64-2.03 -> 1.80-2.06 ms).
fn run_here_and_on_pool<T: Send>(items: Vec<T>, work: impl Fn(T) -> bool + Sync) -> bool {
    let queue = Mutex::new(items.into_iter());
    let any = AtomicBool::new(false);
    let drain = || {
        // The lock is held only to take the next item (about 64 per image).
        while let Some(item) = queue.lock().map_or(None, |mut q| q.next()) {
            if work(item) {
                any.store(true, Ordering::Relaxed);
            }
        }
    };
    rayon::in_place_scope(|scope| {
        for _ in 1..rayon::current_num_threads() {
            scope.spawn(|_| drain());
        }
        drain();
    });
    any.into_inner()
}

/// Uncertainties must be finite and >= 0 (a negative or NaN value would break the
/// gain). Branch-free pass; the offending value is searched only on failure.
/// (Probabilities are clamped into [0, 1] in the update instead: a second full
/// pass over the K planes would cost about 0.3 ms per 400x400 image.)
fn validate_uncertainty(mi: &[f32], width: usize) -> Result<(), MapError> {
    let valid = |v: f32| v >= 0.0 && v.is_finite();
    if mi.iter().fold(true, |ok, &v| ok & valid(v)) {
        return Ok(());
    }
    let (i, value) = mi
        .iter()
        .copied()
        .enumerate()
        .find(|&(_, v)| !valid(v))
        .unwrap_or((0, 0.0));
    Err(MapError::InvalidPrediction {
        what: "uncertainty",
        index: [0, i / width, i % width],
        value,
        expected: "a finite value >= 0",
    })
}

#[cfg(test)]
mod tests {
    use super::{Fusion, TerrainMap, TileUpdate, fuse_tile, fuse_tile_body, run_here_and_on_pool};
    use crate::{MapperConfig, SemanticFusion};
    use ipp_core::{CellRect, Prediction, Rect};
    use ndarray::{Array2, Array3};
    use std::sync::Mutex;

    /// Normalised probabilities and uncertainties without a regular pattern (an
    /// integer hash per cell), so both kernels see varied input.
    fn varied_prediction(classes: usize, size: usize, seed: u64) -> Prediction {
        let noise = |k: usize, i: usize, j: usize| {
            let key = seed << 48 ^ (k as u64) << 32 ^ (i as u64) << 16 ^ j as u64;
            let x = key.wrapping_mul(0x9E37_79B9_7F4A_7C15);
            (x >> 40) as f32 / (1u64 << 24) as f32 + 1e-3
        };
        let raw = Array3::from_shape_fn((classes, size, size), |(k, i, j)| noise(k, i, j));
        let total = raw.sum_axis(ndarray::Axis(0));
        let probs = Array3::from_shape_fn((classes, size, size), |(k, i, j)| {
            raw[(k, i, j)] / total[(i, j)]
        });
        let uncertainty = Array2::from_shape_fn((size, size), |(i, j)| noise(classes, i, j));
        Prediction::new(probs, uncertainty).unwrap()
    }

    /// `count` squares of side `side` on a walk with steps of `step` metres along x
    /// and 0.7 `step` along y, wrapping inside `extent`: they overlap and cross tiles.
    fn walk_footprints(extent: &Rect, side: f64, step: f64, count: usize) -> Vec<Rect> {
        (0..count)
            .map(|i| {
                let x0 = extent.x0 + (i as f64 * step) % (extent.width() - side);
                let y0 = extent.y0 + (i as f64 * 0.7 * step) % (extent.height() - side);
                Rect::new(x0, y0, x0 + side, y0 + side)
            })
            .collect()
    }

    /// The kernel as compiled for baseline x86-64, whatever the CPU.
    fn baseline(t: TileUpdate<'_>, f: &Fusion<'_>) -> bool {
        fuse_tile_body(t, f)
    }

    /// Every layer value and hit count, as bits.
    fn map_bits(map: &TerrainMap) -> Vec<u32> {
        let grid = *map.grid();
        let mut bits = Vec::new();
        for r in 0..grid.height {
            for c in 0..grid.width {
                bits.extend((0..map.num_classes()).map(|k| map.mean(k, r, c).unwrap().to_bits()));
                bits.push(map.variance(r, c).unwrap().to_bits());
                bits.push(map.uncertainty(r, c).unwrap().to_bits());
                bits.push(map.hits(r, c).unwrap());
            }
        }
        bits
    }

    /// The clone picked at run time (AVX2 + FMA where the CPU has them) gives the
    /// baseline compilation's bits: layers, hit counts and block sums, with the map
    /// grid 1:1 with the image, coarser and finer, over tile borders, for both fusions.
    #[test]
    fn dispatched_kernel_is_bit_identical_to_the_baseline() {
        #[cfg(target_arch = "x86_64")]
        if !(is_x86_feature_detected!("avx2") && is_x86_feature_detected!("fma")) {
            eprintln!("this CPU lacks AVX2 + FMA: both calls run the baseline compilation");
        }
        let cases = [
            ([300, 260], 0.2, 300, 13.0),
            ([240, 200], 0.5, 120, 17.0),
            ([320, 300], 0.1, 100, 3.0),
        ];
        let fusions = [SemanticFusion::Kalman, SemanticFusion::LogOdds];
        for (fusion, (boundary, gsd, image, step)) in fusions
            .into_iter()
            .flat_map(|f| cases.into_iter().map(move |c| (f, c)))
        {
            let config = MapperConfig {
                map_boundary: boundary,
                ground_resolution: [gsd, gsd],
                fusion,
                ..MapperConfig::default()
            };
            let (mut dispatched, mut reference) = (
                TerrainMap::new(&config).unwrap(),
                TerrainMap::new(&config).unwrap(),
            );
            let pool: Vec<_> = (0..3).map(|s| varied_prediction(7, image, s)).collect();
            let extent = dispatched.grid().extent();
            let side = (image as f64 * gsd * 0.8).min(extent.width() / 2.0);
            let footprints = walk_footprints(&extent, side, step, 12);
            for (i, fp) in footprints.iter().enumerate() {
                let prediction = &pool[i % pool.len()];
                let a = dispatched.update_with(prediction, fp, fuse_tile).unwrap();
                let b = reference.update_with(prediction, fp, baseline).unwrap();
                assert_eq!(a, b);
            }
            assert_eq!(
                map_bits(&dispatched),
                map_bits(&reference),
                "{boundary:?} at {gsd} m, {fusion:?}"
            );
            let [w, h] = boundary;
            for block in [
                CellRect {
                    r0: 0,
                    c0: 0,
                    r1: h,
                    c1: w,
                },
                CellRect {
                    r0: 7,
                    c0: 11,
                    r1: h / 2 + 3,
                    c1: w - 5,
                },
            ] {
                let (s, t) = (
                    dispatched.footprint_stats(&block),
                    reference.footprint_stats(&block),
                );
                assert_eq!(s.uncertainty.to_bits(), t.uncertainty.to_bits());
                assert_eq!((s.cells, s.hits, s.unknown), (t.cells, t.hits, t.unknown));
            }
        }
    }

    #[test]
    fn pool_queue_runs_every_item_once_and_ors_the_results() {
        for flagged in [Some(57), None] {
            let seen = Mutex::new(Vec::new());
            let any = run_here_and_on_pool((0..200).collect(), |i: usize| {
                seen.lock().unwrap().push(i);
                Some(i) == flagged
            });
            let mut seen = seen.into_inner().unwrap();
            seen.sort_unstable();
            assert_eq!(seen, (0..200).collect::<Vec<_>>());
            assert_eq!(any, flagged.is_some());
        }
        assert!(!run_here_and_on_pool(Vec::<usize>::new(), |_| true));
    }
}
