//! A dense, brute-force-checkable map for tests.
use crate::FootprintSums;
use ipp_core::{CellRect, Grid, SummedAreaTable};
use ndarray::Array2;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

pub(crate) struct DenseMap {
    pub grid: Grid,
    pub mi: Array2<f64>,
    pub hits: Array2<f64>,
    sat_mi: SummedAreaTable,
    sat_hits: SummedAreaTable,
    sat_unknown: SummedAreaTable,
    sat_train: SummedAreaTable,
}

impl DenseMap {
    pub fn from_layers(mi: Array2<f64>, hits: Array2<f64>, gsd: f64) -> Self {
        let (h, w) = mi.dim();
        let unknown = hits.mapv(|v| f64::from(u8::from(v == 0.0)));
        Self {
            grid: Grid::new(gsd, w, h).unwrap(),
            sat_mi: SummedAreaTable::new(mi.view()),
            sat_hits: SummedAreaTable::new(hits.view()),
            sat_unknown: SummedAreaTable::new(unknown.view()),
            sat_train: SummedAreaTable::new(Array2::<f64>::zeros((h, w)).view()),
            mi,
            hits,
        }
    }

    /// The map with train counts `train` (labelled images per cell).
    pub fn with_train(mut self, train: &Array2<f64>) -> Self {
        self.sat_train = SummedAreaTable::new(train.view());
        self
    }

    /// About half the cells hit 1-3 times with uncertainty in [0, 1); the rest unknown.
    pub fn random(h: usize, w: usize, gsd: f64, seed: u64) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let hits = Array2::from_shape_fn((h, w), |_| {
            if rng.random_bool(0.5) {
                f64::from(rng.random_range(1u8..4))
            } else {
                0.0
            }
        });
        let mi = hits.mapv(|n| if n > 0.0 { rng.random::<f64>() } else { 0.0 });
        Self::from_layers(mi, hits, gsd)
    }

    /// Cells under the given blocks observed once with uncertainty `u`, the rest unknown.
    pub fn observed(
        h: usize,
        w: usize,
        gsd: f64,
        blocks: &[CellRect],
        u: impl Fn(usize, usize) -> f64,
    ) -> Self {
        let mut hits = Array2::<f64>::zeros((h, w));
        for b in blocks {
            for r in b.r0..b.r1.min(h) {
                for c in b.c0..b.c1.min(w) {
                    hits[(r, c)] += 1.0;
                }
            }
        }
        let mi = Array2::from_shape_fn(
            (h, w),
            |(r, c)| if hits[(r, c)] > 0.0 { u(r, c) } else { 0.0 },
        );
        Self::from_layers(mi, hits, gsd)
    }
}

impl FootprintSums for DenseMap {
    fn grid(&self) -> Grid {
        self.grid
    }
    fn uncertainty_sum(&self, cells: &CellRect) -> f64 {
        self.sat_mi.sum(cells)
    }
    fn hit_sum(&self, cells: &CellRect) -> f64 {
        self.sat_hits.sum(cells)
    }
    fn unknown_count(&self, cells: &CellRect) -> f64 {
        self.sat_unknown.sum(cells)
    }
    fn train_count_sum(&self, cells: &CellRect) -> f64 {
        self.sat_train.sum(cells)
    }
}
