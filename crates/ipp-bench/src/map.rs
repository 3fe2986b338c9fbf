//! The mapper's harness: init and per-image update times on a synthetic mission
//! (`cargo run --release -p ipp-bench --example map_bench`), and the synthetic
//! predictions and sweeps the other benchmarks fly.

use ipp_core::measure::median;
use ipp_core::{Prediction, Rect};
use ipp_map::{MapError, MapperConfig, MemoryUsage, TerrainMap};
use ndarray::{Array2, Array3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::time::{Duration, Instant};

/// A seeded synthetic prediction: uncertainty uniform in `[0, 1)`, probabilities
/// uniform draws normalised to sum to 1 per pixel.
#[must_use]
pub fn synthetic_prediction(classes: usize, height: usize, width: usize, seed: u64) -> Prediction {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut probs = Array3::<f32>::zeros((classes, height, width));
    let mut column = vec![0.0f32; classes];
    for i in 0..height {
        for j in 0..width {
            column
                .iter_mut()
                .for_each(|p| *p = rng.random::<f32>() + 1e-3);
            let total: f32 = column.iter().sum();
            for (k, p) in column.iter().enumerate() {
                probs[(k, i, j)] = p / total;
            }
        }
    }
    let uncertainty = Array2::from_shape_fn((height, width), |_| rng.random::<f32>());
    Prediction::new(probs, uncertainty).expect("both arrays are height x width")
}

/// Footprints of a boustrophedon sweep with `step` metres between images, rows
/// `step` apart, squares of side `side` metres kept inside `extent`.
#[must_use]
pub fn sweep_footprints(extent: &Rect, side: f64, step: f64, count: usize) -> Vec<Rect> {
    let cols = ((extent.width() - side) / step).floor() as usize + 1;
    let rows = ((extent.height() - side) / step).floor() as usize + 1;
    (0..count.min(rows * cols))
        .map(|i| {
            let (row, k) = (i / cols, i % cols);
            let col = if row % 2 == 0 { k } else { cols - 1 - k };
            let (x0, y0) = (extent.x0 + col as f64 * step, extent.y0 + row as f64 * step);
            Rect::new(x0, y0, x0 + side, y0 + side)
        })
        .collect()
}

/// Medians and extremes of a series of timings in milliseconds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Timing {
    /// Median, ms.
    pub median_ms: f64,
    /// Slowest, ms.
    pub max_ms: f64,
    /// Samples timed.
    pub runs: usize,
}

impl Timing {
    /// Summary of `samples` (empty: all zeros).
    #[must_use]
    pub fn of(samples: &[f64]) -> Self {
        Self {
            median_ms: median(samples).unwrap_or(0.0),
            max_ms: samples.iter().copied().fold(0.0, f64::max),
            runs: samples.len(),
        }
    }
}

/// What [`bench_mapper`] measured.
#[derive(Debug, Clone, PartialEq)]
pub struct MapBench {
    /// [`TerrainMap::new`] of a fresh map.
    pub init: Timing,
    /// [`TerrainMap::update`] along the sweep.
    pub update: Timing,
    /// Cells the sweep observed.
    pub observed_cells: u64,
    /// The map's resident bytes after the sweep.
    pub memory: MemoryUsage,
    /// Time of one [`TerrainMap::footprint_stats`] query, nanoseconds: the median over
    /// batches of 10 000 footprints of the mission shifted by up to 36 m.
    pub query_ns: f64,
}

/// Batches of footprint queries timed after the mission.
const QUERY_BATCHES: usize = 15;

/// Times `inits` fresh maps, then one mission of `images` updates along
/// [`sweep_footprints`] with image footprint `side` m and spacing `step` m, and
/// footprint-sum queries over the final map. Updates run back to back.
pub fn bench_mapper(
    config: &MapperConfig,
    image: [usize; 2],
    side: f64,
    step: f64,
    images: usize,
    inits: usize,
) -> Result<MapBench, MapError> {
    bench_mapper_paced(config, image, side, step, images, inits, Duration::ZERO)
}

/// [`bench_mapper`] with `pause` between updates, standing in for the rest of a
/// mission step (segmentation, planning, flight), during which the map's background
/// threads make the next chunks resident (see the `slab` module).
pub fn bench_mapper_paced(
    config: &MapperConfig,
    image: [usize; 2],
    side: f64,
    step: f64,
    images: usize,
    inits: usize,
    pause: Duration,
) -> Result<MapBench, MapError> {
    let mut init_ms = Vec::with_capacity(inits);
    for _ in 0..inits {
        let t = Instant::now();
        let map = TerrainMap::new(config)?;
        init_ms.push(t.elapsed().as_secs_f64() * 1e3);
        drop(map);
    }
    let pool: Vec<Prediction> = (0..4)
        .map(|s| synthetic_prediction(config.class_number, image[1], image[0], s))
        .collect();
    let mut map = TerrainMap::new(config)?;
    let footprints = sweep_footprints(&map.grid().extent(), side, step, images);
    let mut update_ms = Vec::with_capacity(footprints.len());
    for (i, fp) in footprints.iter().enumerate() {
        let t = Instant::now();
        map.update(&pool[i % pool.len()], fp)?;
        update_ms.push(t.elapsed().as_secs_f64() * 1e3);
        // No call at all for a zero pause: `sleep(0)` still yields the core.
        if !pause.is_zero() {
            std::thread::sleep(pause);
        }
    }
    let blocks: Vec<_> = (0..10_000)
        .map(|i| {
            let fp = footprints[i % footprints.len()];
            let shift = (i % 97) as f64 * 0.37;
            map.cells_of(&Rect::new(fp.x0 + shift, fp.y0, fp.x1 + shift, fp.y1))
        })
        .collect();
    // Median of batches: one batch of 10 000 queries varied by 30-50 % between runs
    // on the shared machine.
    let mut acc = 0.0;
    let batches: Vec<f64> = (0..QUERY_BATCHES)
        .map(|_| {
            let t = Instant::now();
            for b in &blocks {
                let s = map.footprint_stats(b);
                acc += s.uncertainty + s.hits as f64 + s.unknown as f64;
            }
            t.elapsed().as_secs_f64() * 1e9 / blocks.len() as f64
        })
        .collect();
    let query_ns = median(&batches).unwrap_or(0.0);
    std::hint::black_box(acc);
    Ok(MapBench {
        init: Timing::of(&init_ms),
        update: Timing::of(&update_ms),
        observed_cells: map.observed_cells(),
        memory: map.memory(),
        query_ns,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sweep_is_boustrophedon_inside_extent() {
        let fps = sweep_footprints(&Rect::new(0.0, 0.0, 100.0, 100.0), 40.0, 30.0, 100);
        assert_eq!(fps.len(), 9);
        assert_eq!(fps[0], Rect::new(0.0, 0.0, 40.0, 40.0));
        assert_eq!(fps[2], Rect::new(60.0, 0.0, 100.0, 40.0));
        assert_eq!(fps[3], Rect::new(60.0, 30.0, 100.0, 70.0));
    }

    #[test]
    fn synthetic_prediction_is_normalised_and_seeded() {
        let p = synthetic_prediction(4, 3, 5, 7);
        for i in 0..3 {
            for j in 0..5 {
                let s: f32 = (0..4).map(|k| p.probabilities[(k, i, j)]).sum();
                assert!((s - 1.0).abs() < 1e-5);
            }
        }
        assert_eq!(p, synthetic_prediction(4, 3, 5, 7));
        assert!(p.uncertainty.iter().all(|&u| (0.0..1.0).contains(&u)));
    }

    #[test]
    fn small_bench_runs() {
        let config = MapperConfig {
            map_boundary: [300, 200],
            ground_resolution: [0.5, 0.5],
            class_number: 3,
            ..MapperConfig::default()
        };
        let b = bench_mapper(&config, [40, 40], 20.0, 15.0, 12, 2).unwrap();
        assert_eq!(b.update.runs, 12);
        assert!(b.observed_cells > 40 * 40);
        assert!(b.memory.tiles > 0);
    }
}
