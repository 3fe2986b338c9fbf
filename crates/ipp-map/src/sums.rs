//! Tiled summed-area tables: exact O(1) block sums over a huge, mostly unobserved layer.
//!
//! The layer is cut into `TILE x TILE` tiles. Only observed tiles own a local SAT
//! (`(TILE+1)^2` entries, zero first row/column); unobserved tiles sum to zero and
//! cost nothing. The global prefix sum `S(r, c)` over `[0, r) x [0, c)` splits into
//! four parts that are each one lookup:
//!
//! ```text
//!   S(r, c) = coarse[ti][tj]              full tiles above-left
//!           + band_row[ti][a][tj]         rows [ti*T, ti*T+a) of the tiles left of tj
//!           + band_col[tj][b][ti]         cols [tj*T, tj*T+b) of the tiles above ti
//!           + local[ti][tj][a][b]         the corner piece inside the tile
//! ```
//! with `(ti, a) = divmod(r, T)`, `(tj, b) = divmod(c, T)`. A block sum is four such
//! prefix sums. After an update the bands of the touched tile rows/columns and the
//! coarse table are shifted by the change of the touched tiles' edge sums
//! ([`TiledSums::shift`], with the changes that [`rebuild_sat`] records): contiguous
//! additions over `O(touched tile rows and columns * T * tiles per side)` entries,
//! never a pass over the map.

use crate::MapError;
use crate::memory::resident_vec;
use crate::slab::{NO_SLOT, Slab};
use ipp_core::CellRect;

/// Tile side in cells. 64 keeps one tile row in a cache line pair and the band
/// arrays (`2 * cells / 64` f64) small, while the partial tiles at the edge of the
/// observed region waste little memory.
pub const TILE: usize = 64;
/// Side of a local SAT (zero first row and column).
pub(crate) const TS: usize = TILE + 1;

/// Block of tiles `ti0..ti1 x tj0..tj1`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct TileRect {
    pub ti0: usize,
    pub tj0: usize,
    pub ti1: usize,
    pub tj1: usize,
}

impl TileRect {
    /// Tiles overlapping a non-empty cell block.
    pub fn of(block: &CellRect) -> Self {
        Self {
            ti0: block.r0 / TILE,
            tj0: block.c0 / TILE,
            ti1: block.r1.div_ceil(TILE),
            tj1: block.c1.div_ceil(TILE),
        }
    }
}

/// Element type of a local SAT.
pub(crate) trait SatValue: bytemuck::Pod + Into<f64> + Send + Sync {}
impl SatValue for f64 {}
impl SatValue for u32 {}
impl SatValue for u16 {}

/// Values per tile in an edge-change record: `[..TS]` the change of the local SAT's
/// last column (row `a`: the sum of the tile's rows `< a`), `[TS..]` that of its last
/// row (column sums).
pub(crate) const EDGE: usize = 2 * TS;

#[derive(Debug, Clone)]
pub(crate) struct TiledSums<V: SatValue> {
    nty: usize,
    ntx: usize,
    /// Slot of each tile's local SAT in `slab`, [`NO_SLOT`] while unobserved.
    slots: Vec<u32>,
    slab: Slab<V>,
    /// `nty * TILE * (ntx + 1)`.
    band_row: Vec<f64>,
    /// `ntx * TILE * (nty + 1)`.
    band_col: Vec<f64>,
    /// `(nty + 1) * (ntx + 1)`.
    coarse: Vec<f64>,
}

/// Dense tables of one [`TiledSums`] up to this size are resident from init (9.1 MB at
/// paper scale). Larger ones, of maps beyond about 11 500 x 11 500 cells, fault in on
/// first write, so that a huge, sparsely observed map costs only the pages it touches.
const RESIDENT_TABLE_BYTES: usize = 32 << 20;

impl<V: SatValue> TiledSums<V> {
    /// All-zero tables, resident from the start up to [`RESIDENT_TABLE_BYTES`]: 0.75 B
    /// per map cell for the three tables of a map (27 MB at paper scale, faulted in at
    /// init in 8-11 ms). Left to fault in on first write, an update over new ground
    /// faulted about 600 band pages in its serial band shift: 0.7-1.5 instead of
    /// 0.22-0.47 ms (`plan_bench paper`, random planner, one run each).
    pub fn new(nty: usize, ntx: usize) -> Self {
        let lens = [
            nty * TILE * (ntx + 1),
            ntx * TILE * (nty + 1),
            (nty + 1) * (ntx + 1),
        ];
        let resident = lens.iter().sum::<usize>() * size_of::<f64>() <= RESIDENT_TABLE_BYTES;
        let [band_row, band_col, coarse] = lens.map(|n| {
            if resident {
                resident_vec(n)
            } else {
                vec![0.0; n]
            }
        });
        Self {
            nty,
            ntx,
            slots: vec![NO_SLOT; nty * ntx],
            slab: Slab::new(TS * TS),
            band_row,
            band_col,
            coarse,
        }
    }

    #[inline]
    pub fn local(&self, tile: usize) -> Option<&[V]> {
        let slot = self.slots[tile];
        (slot != NO_SLOT).then(|| self.slab.get(slot))
    }

    /// Makes room for `additional` more local SATs (see [`Slab::reserve`]).
    pub fn reserve(&mut self, additional: usize) -> Result<(), MapError> {
        self.slab.reserve(additional)
    }

    /// Local SAT of `tile`, allocated as zeros (in reserved room) on first use.
    pub fn local_mut(&mut self, tile: usize) -> &mut [V] {
        if self.slots[tile] == NO_SLOT {
            self.slots[tile] = self.slab.push();
        }
        self.slab.get_mut(self.slots[tile])
    }

    /// See [`Slab::replenish`].
    pub fn replenish(&mut self) {
        self.slab.replenish();
    }

    /// Mutable local SATs of distinct allocated `tiles`, in their order (for updating
    /// disjoint tiles on several threads).
    pub fn locals_mut(&mut self, tiles: &[usize]) -> Vec<&mut [V]> {
        let slots: Vec<u32> = tiles.iter().map(|&t| self.slots[t]).collect();
        self.slab.records_mut(&slots)
    }

    #[inline]
    fn local_at(&self, ti: usize, tj: usize, a: usize, b: usize) -> f64 {
        self.local(ti * self.ntx + tj)
            .map_or(0.0, |l| l[a * TS + b].into())
    }

    /// Brings bands and the coarse table up to date after the local SATs of `tiles`
    /// changed by `delta` (their edge changes, [`EDGE`] values per tile, row-major).
    /// Only additions over contiguous runs: the band of a tile row shifts by the
    /// change of its touched tiles' row sums, and so on.
    pub fn shift(&mut self, t: TileRect, delta: &[f64]) {
        let (nty, ntx) = (self.nty, self.ntx);
        let (nti, ntj) = (t.ti1 - t.ti0, t.tj1 - t.tj0);
        debug_assert_eq!(delta.len(), nti * ntj * EDGE);
        let d = |i: usize, j: usize, k: usize| delta[(i * ntj + j) * EDGE + k];
        for i in 0..nti {
            for a in 1..TILE {
                let band = &mut self.band_row[((t.ti0 + i) * TILE + a) * (ntx + 1)..][..ntx + 1];
                add_running_sum(&mut band[t.tj0 + 1..], (0..ntj).map(|j| d(i, j, a)));
            }
        }
        for j in 0..ntj {
            for b in 1..TILE {
                let band = &mut self.band_col[((t.tj0 + j) * TILE + b) * (nty + 1)..][..nty + 1];
                add_running_sum(&mut band[t.ti0 + 1..], (0..nti).map(|i| d(i, j, TS + b)));
            }
        }
        // 2D prefix of the tile-total changes, then the quadrant below-right shifts.
        let mut prefix = vec![0.0; (nti + 1) * (ntj + 1)];
        for i in 0..nti {
            let mut row = 0.0;
            for j in 0..ntj {
                row += d(i, j, TILE);
                prefix[(i + 1) * (ntj + 1) + j + 1] = prefix[i * (ntj + 1) + j + 1] + row;
            }
        }
        for ti in t.ti0 + 1..=nty {
            let pi = (ti - t.ti0).min(nti);
            let coarse = &mut self.coarse[ti * (ntx + 1)..][..ntx + 1];
            for (tj, v) in coarse.iter_mut().enumerate().skip(t.tj0 + 1) {
                *v += prefix[pi * (ntj + 1) + (tj - t.tj0).min(ntj)];
            }
        }
    }

    /// Sum over cells `[0, r) x [0, c)`; `r <= nty * TILE`, `c <= ntx * TILE`.
    #[inline]
    pub fn prefix(&self, r: usize, c: usize) -> f64 {
        let (ti, a) = (r / TILE, r % TILE);
        let (tj, b) = (c / TILE, c % TILE);
        let mut s = self.coarse[ti * (self.ntx + 1) + tj];
        if a > 0 {
            s += self.band_row[(ti * TILE + a) * (self.ntx + 1) + tj];
        }
        if b > 0 {
            s += self.band_col[(tj * TILE + b) * (self.nty + 1) + ti];
            if a > 0 {
                s += self.local_at(ti, tj, a, b);
            }
        }
        s
    }

    /// Sum over a block already clamped to the layer.
    #[inline]
    pub fn sum(&self, b: &CellRect) -> f64 {
        if b.is_empty() {
            return 0.0;
        }
        (self.prefix(b.r1, b.c1) - self.prefix(b.r0, b.c1))
            - (self.prefix(b.r1, b.c0) - self.prefix(b.r0, b.c0))
    }

    /// Resident bytes of the allocated local tables.
    pub fn local_bytes(&self) -> usize {
        self.slab.bytes()
    }

    /// Bytes of the dense band and coarse tables.
    pub fn index_bytes(&self) -> usize {
        (self.band_row.len() + self.band_col.len() + self.coarse.len()) * size_of::<f64>()
    }
}

/// Adds the running sum of `deltas` to the first entries of `run` (the band entries
/// of the touched tiles), then their total to every entry after them. The two parts
/// are separate loops so that the constant add vectorises.
#[inline]
fn add_running_sum(run: &mut [f64], deltas: impl ExactSizeIterator<Item = f64>) {
    let (inside, after) = run.split_at_mut(deltas.len());
    let mut acc = 0.0;
    for (v, d) in inside.iter_mut().zip(deltas) {
        acc += d;
        *v += acc;
    }
    after.iter_mut().for_each(|v| *v += acc);
}

/// Rebuilds the SAT entries of `sat` that depend on cells `[ra, TILE) x [ca, TILE)`
/// from `value(a, b)`: rows above `ra` and columns left of `ca` are untouched, so the
/// recurrence restarts from their (unchanged) sums. Accumulates in f64. Adds the
/// changes of the table's edges to `delta` ([`EDGE`] values, see there).
#[inline(always)] // so that it is compiled into the AVX2 clone of the update kernel
pub(crate) fn rebuild_sat<V, F>(
    sat: &mut [V],
    ra: usize,
    ca: usize,
    mut value: F,
    delta: &mut [f64],
) where
    V: SatValue + FromF64,
    F: FnMut(usize, usize) -> f64,
{
    let (col, row) = delta.split_at_mut(TS);
    for (d, &v) in row.iter_mut().zip(&sat[TILE * TS..]) {
        *d -= v.into();
    }
    for a in ra..TILE {
        let (above, here) = sat.split_at_mut((a + 1) * TS);
        let above = &above[a * TS..];
        let here = &mut here[..TS];
        let old_sum: f64 = here[TILE].into();
        let mut run: f64 = here[ca].into() - above[ca].into();
        for b in ca..TILE {
            run += value(a, b);
            here[b + 1] = V::from_f64(above[b + 1].into() + run);
        }
        col[a + 1] += here[TILE].into() - old_sum;
    }
    for (d, &v) in row.iter_mut().zip(&sat[TILE * TS..]) {
        *d += v.into();
    }
}

/// Adds 1 to every cell of the tile-local block `rows x cols` of the count SAT `sat`
/// (hits, train counts), writing the changes of the table's edges to `delta` ([`EDGE`]
/// values, see there). Each SAT row `a` below the block's first row gains
/// `min(a - ra, rb - ra) * min(b - ca, len)`: the increment row grows by `widths` per
/// block row, then stays (adds only: SSE2 has no 32-bit lane multiply).
#[inline(always)] // so that it is compiled into the AVX2 clone of the update kernel
pub(crate) fn add_one_over_block(
    sat: &mut [u32],
    rows: std::ops::Range<usize>,
    cols: std::ops::Range<usize>,
    delta: &mut [f64],
) {
    let (ra, rb, ca, len) = (rows.start, rows.end, cols.start, cols.len());
    let mut widths = [0u32; TS];
    for (b, w) in widths.iter_mut().enumerate().skip(ca + 1) {
        *w = (b - ca).min(len) as u32;
    }
    let mut increment = [0u32; TS];
    for a in ra + 1..=TILE {
        if a <= rb {
            increment
                .iter_mut()
                .zip(&widths)
                .for_each(|(i, &w)| *i += w);
        }
        sat[a * TS..(a + 1) * TS]
            .iter_mut()
            .zip(&increment)
            .for_each(|(v, &i)| *v += i);
        delta[a] = f64::from(increment[TILE]);
    }
    for (d, &i) in delta[TS..].iter_mut().zip(&increment) {
        *d = f64::from(i);
    }
}

/// Exact conversion back from the f64 accumulator (integers stay integers).
pub(crate) trait FromF64 {
    fn from_f64(v: f64) -> Self;
}
impl FromF64 for f64 {
    fn from_f64(v: f64) -> Self {
        v
    }
}
impl FromF64 for u16 {
    fn from_f64(v: f64) -> Self {
        v as u16
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// Fills a `h x w` layer from `f` into tiled sums and checks every block sum by brute force.
    fn check(h: usize, w: usize, f: impl Fn(usize, usize) -> f64, blocks: &[CellRect]) {
        let (nty, ntx) = (h.div_ceil(TILE), w.div_ceil(TILE));
        let mut sums = TiledSums::<f64>::new(nty, ntx);
        let all = TileRect {
            ti0: 0,
            tj0: 0,
            ti1: nty,
            tj1: ntx,
        };
        let mut delta = vec![0.0; nty * ntx * EDGE];
        for ti in 0..nty {
            for tj in 0..ntx {
                let v = |a: usize, b: usize| {
                    let (r, c) = (ti * TILE + a, tj * TILE + b);
                    if r < h && c < w { f(r, c) } else { 0.0 }
                };
                if (0..TILE).all(|a| (0..TILE).all(|b| v(a, b) == 0.0)) {
                    continue; // leave unobserved tiles unallocated
                }
                let d = &mut delta[(ti * ntx + tj) * EDGE..][..EDGE];
                sums.reserve(1).unwrap();
                rebuild_sat(sums.local_mut(ti * ntx + tj), 0, 0, v, d);
            }
        }
        sums.shift(all, &delta);
        for b in blocks {
            let mut expected = 0.0;
            for r in b.r0..b.r1 {
                for c in b.c0..b.c1 {
                    expected += f(r, c);
                }
            }
            assert!(
                (sums.sum(b) - expected).abs() < 1e-6,
                "{b:?}: {} vs {expected}",
                sums.sum(b)
            );
        }
    }

    proptest! {
        #[test]
        fn block_sums_match_brute_force(
            h in 1usize..200, w in 1usize..200, seed in 0usize..100,
            r0 in 0usize..200, c0 in 0usize..200, dr in 0usize..200, dc in 0usize..200,
        ) {
            let (r0, c0) = (r0.min(h), c0.min(w));
            let block = CellRect { r0, c0, r1: (r0 + dr).min(h), c1: (c0 + dc).min(w) };
            // Sparse values so that some tiles stay unallocated.
            let f = |r: usize, c: usize| if (r / 50 + c / 70 + seed).is_multiple_of(3) { ((r * 7 + c * 13 + seed) % 11) as f64 } else { 0.0 };
            check(h, w, f, &[block, CellRect { r0: 0, c0: 0, r1: h, c1: w }]);
        }
    }

    #[test]
    /// Updates that rebuild only the part of each tile at and after the block's first
    /// row and column, as the map does, keep every block sum exact.
    fn incremental_shifts_match_brute_force() {
        let (nty, ntx) = (3, 4);
        let mut inc = TiledSums::<u16>::new(nty, ntx);
        let mut cells = vec![0u16; nty * TILE * ntx * TILE];
        let w = ntx * TILE;
        for (k, (r0, c0)) in [(10, 20), (70, 100), (5, 150), (130, 3)]
            .into_iter()
            .enumerate()
        {
            let block = CellRect {
                r0,
                c0,
                r1: r0 + 60,
                c1: c0 + 90,
            };
            for r in block.r0..block.r1 {
                for c in block.c0..block.c1 {
                    cells[r * w + c] += k as u16 + 1;
                }
            }
            let tiles = TileRect::of(&block);
            let ntj = tiles.tj1 - tiles.tj0;
            let mut delta = vec![0.0; (tiles.ti1 - tiles.ti0) * ntj * EDGE];
            for ti in tiles.ti0..tiles.ti1 {
                for tj in tiles.tj0..tiles.tj1 {
                    let v = |a, b| f64::from(cells[(ti * TILE + a) * w + tj * TILE + b]);
                    let (ra, ca) = (
                        block.r0.max(ti * TILE) - ti * TILE,
                        block.c0.max(tj * TILE) - tj * TILE,
                    );
                    let d = &mut delta[((ti - tiles.ti0) * ntj + tj - tiles.tj0) * EDGE..][..EDGE];
                    inc.reserve(1).unwrap();
                    rebuild_sat(inc.local_mut(ti * ntx + tj), ra, ca, v, d);
                }
            }
            inc.shift(tiles, &delta);
            for probe in [
                CellRect {
                    r0: 0,
                    c0: 0,
                    r1: 192,
                    c1: 256,
                },
                CellRect {
                    r0: 33,
                    c0: 47,
                    r1: 151,
                    c1: 199,
                },
            ] {
                let mut expected = 0.0;
                for r in probe.r0..probe.r1 {
                    for c in probe.c0..probe.c1 {
                        expected += f64::from(cells[r * w + c]);
                    }
                }
                assert_eq!(inc.sum(&probe), expected);
            }
        }
    }
}
