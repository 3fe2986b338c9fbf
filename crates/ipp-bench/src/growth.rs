//! How each cost grows with its work (`ipp bench growth`): the figures that show whether
//! the implementation scales as the algorithm says.
//!
//! - Map sweep, per map size (cells per side) and image size (pixels per side): map init
//!   (median of `inits`), the update along a boustrophedon sweep of `sweep_images` images
//!   at 1:1 (footprint side = image pixels x the map's 0.15 m/cell, half of each image over
//!   new ground), and the process's peak RSS during that size's work (reset before it, see
//!   [`reset_peak_rss`]) with the map's own resident bytes.
//! - Mission, per map and image size: a fixed-horizon mission of `mission_steps` images
//!   from [`crate::plan`]: replan and in-mission update medians.
//! - Fixed-horizon replan against horizon length and CMA-ES population, each varied alone
//!   from the defaults on the paper map (6000² cells, 400² images).
//!
//! MC inference against the number of samples needs libtorch and lives in `net`.

use crate::map::bench_mapper;
use crate::plan::{BenchConfig, BenchError, BenchScale, bench_plan};
use ipp_core::measure::{peak_rss_bytes, reset_peak_rss};
use ipp_map::MapperConfig;
use ipp_plan::PlannerKind;
use serde::{Deserialize, Serialize};

/// Map resolution of every sweep, m/cell (the paper's).
pub const GSD: f64 = 0.15;

/// What to sweep.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GrowthConfig {
    /// Map sides, cells (square maps).
    pub map_sizes: Vec<usize>,
    /// Image sides, pixels (square images).
    pub image_sizes: Vec<usize>,
    /// Fixed-horizon `horizon_length`s timed on the paper map, population at its default.
    pub horizons: Vec<usize>,
    /// CMA-ES `population_size`s timed on the paper map, horizon at its default.
    pub populations: Vec<usize>,
    /// Map inits timed per size (the median counts).
    pub inits: usize,
    /// Updates per map sweep.
    pub sweep_images: usize,
    /// Images per fixed-horizon mission, each followed by a timed replan.
    pub mission_steps: usize,
}

impl Default for GrowthConfig {
    fn default() -> Self {
        Self {
            map_sizes: vec![1500, 3000, 6000, 12_000],
            image_sizes: vec![100, 200, 400],
            horizons: vec![1, 2, 5, 10, 20],
            populations: vec![4, 8, 12, 24, 48],
            inits: 5,
            sweep_images: 40,
            mission_steps: 12,
        }
    }
}

/// One map and image size.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SizeRow {
    /// Map side, cells.
    pub map_cells: usize,
    /// Image side, pixels.
    pub image_pixels: usize,
    /// Map init median, ms.
    pub init_ms: f64,
    /// Sweep update median at 1:1, ms.
    pub update_ms: f64,
    /// Fixed-horizon mission: replan median, ms.
    pub mission_replan_ms: f64,
    /// Fixed-horizon mission: map update median, ms.
    pub mission_update_ms: f64,
    /// Process peak during this size's sweep and mission, MiB.
    pub peak_rss_mib: Option<f64>,
    /// The sweep's map at its end: bytes of layers, tables and band tables (the band
    /// tables of maps over about 11 500² cells are not all resident), MiB.
    pub map_memory_mib: f64,
}

/// Fixed-horizon replans with one planner setting changed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ReplanRow {
    /// `horizon_length` of these replans.
    pub horizon: usize,
    /// CMA-ES `population_size` of these replans.
    pub population: usize,
    /// Replan median, ms.
    pub replan_ms: f64,
    /// Slowest replan, ms.
    pub replan_max_ms: f64,
    /// Replans timed.
    pub replans: usize,
}

/// Everything [`bench_growth`] measured.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GrowthReport {
    /// One row per map size and image size, image sizes innermost.
    pub sizes: Vec<SizeRow>,
    /// The horizon rows, then the population rows.
    pub replans: Vec<ReplanRow>,
    /// Whether the per-size peak RSS reset worked (else peaks are the process's so far).
    pub rss_reset: bool,
}

const MIB: f64 = 1024.0 * 1024.0;

/// Runs every sweep of `cfg`.
pub fn bench_growth(cfg: &GrowthConfig) -> Result<GrowthReport, BenchError> {
    let mut rss_reset = true;
    let mut sizes = Vec::new();
    for &cells in &cfg.map_sizes {
        for &pixels in &cfg.image_sizes {
            rss_reset &= reset_peak_rss();
            let mapper = MapperConfig {
                map_boundary: [cells, cells],
                ground_resolution: [GSD, GSD],
                ..MapperConfig::default()
            };
            let side = pixels as f64 * GSD;
            let sweep = bench_mapper(
                &mapper,
                [pixels, pixels],
                side,
                side / 2.0,
                cfg.sweep_images,
                cfg.inits,
            )?;
            let mission = fixed_horizon_mission(cfg, cells, pixels, None, None)?;
            sizes.push(SizeRow {
                map_cells: cells,
                image_pixels: pixels,
                init_ms: sweep.init.median_ms,
                update_ms: sweep.update.median_ms,
                mission_replan_ms: mission.replan_ms_median,
                mission_update_ms: mission.map_update_ms_median,
                peak_rss_mib: peak_rss_bytes().map(|b| b as f64 / MIB),
                map_memory_mib: sweep.memory.total() as f64 / MIB,
            });
        }
    }
    let paper = BenchConfig::preset(BenchScale::Paper);
    let [cells, _] = paper.mapper.map_boundary;
    let [pixels, _] = paper.sensor.resolution;
    let mut replans = Vec::new();
    let settings = cfg
        .horizons
        .iter()
        .map(|&h| (Some(h), None))
        .chain(cfg.populations.iter().map(|&p| (None, Some(p))));
    for (horizon, population) in settings {
        let m = fixed_horizon_mission(cfg, cells, pixels, horizon, population)?;
        replans.push(ReplanRow {
            horizon: horizon.unwrap_or(paper.planner.horizon_length),
            population: population.unwrap_or(paper.planner.population_size),
            replan_ms: m.replan_ms_median,
            replan_max_ms: m.replan_ms_max,
            replans: m.images,
        });
    }
    Ok(GrowthReport {
        sizes,
        replans,
        rss_reset,
    })
}

/// A fixed-horizon mission of `cfg.mission_steps` images on a `cells`² map with
/// `pixels`² images, the paper preset's planner otherwise.
fn fixed_horizon_mission(
    cfg: &GrowthConfig,
    cells: usize,
    pixels: usize,
    horizon: Option<usize>,
    population: Option<usize>,
) -> Result<crate::plan::PlannerBench, BenchError> {
    let mut bench = BenchConfig::preset(BenchScale::Paper);
    bench.mapper.map_boundary = [cells, cells];
    bench.sensor.resolution = [pixels, pixels];
    bench.planners = vec![PlannerKind::FixedHorizon];
    bench.max_steps = cfg.mission_steps;
    if let Some(h) = horizon {
        bench.planner.horizon_length = h;
    }
    if let Some(p) = population {
        bench.planner.population_size = p;
    }
    let mut report = bench_plan(&bench)?;
    Ok(report.planners.remove(0))
}

impl GrowthReport {
    /// The sweeps as Markdown tables (what `ipp bench growth` prints).
    #[must_use]
    pub fn to_markdown(&self) -> String {
        let mib = |m: Option<f64>| m.map_or("n/a".into(), |m| format!("{m:.0}"));
        let mut t = String::from(
            "| map [cells] | image [px] | map init [ms] | update, sweep 1:1 [ms] | update, mission [ms] | fixed-horizon replan [ms] | peak RSS [MiB] | map allocated [MiB] |\n|---|---|---|---|---|---|---|---|\n",
        );
        for r in &self.sizes {
            t.push_str(&format!(
                "| {0}² | {1}² | {2:.2} | {3:.3} | {4:.3} | {5:.3} | {6} | {7:.0} |\n",
                r.map_cells,
                r.image_pixels,
                r.init_ms,
                r.update_ms,
                r.mission_update_ms,
                r.mission_replan_ms,
                mib(r.peak_rss_mib),
                r.map_memory_mib
            ));
        }
        t.push_str("\n| horizon | population | replan median [ms] | replan max [ms] | replans |\n|---|---|---|---|---|\n");
        for r in &self.replans {
            t.push_str(&format!(
                "| {} | {} | {:.3} | {:.3} | {} |\n",
                r.horizon, r.population, r.replan_ms, r.replan_max_ms, r.replans
            ));
        }
        t
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tiny_growth_sweep_measures_every_setting() {
        let cfg = GrowthConfig {
            map_sizes: vec![1000, 1200],
            image_sizes: vec![40],
            horizons: vec![2],
            populations: vec![4],
            inits: 1,
            sweep_images: 3,
            mission_steps: 3,
        };
        let report = bench_growth(&cfg).unwrap();
        let sizes: Vec<_> = report
            .sizes
            .iter()
            .map(|r| (r.map_cells, r.image_pixels))
            .collect();
        assert_eq!(sizes, [(1000, 40), (1200, 40)]);
        assert!(
            report
                .sizes
                .iter()
                .all(|r| r.update_ms > 0.0 && r.init_ms > 0.0)
        );
        let settings: Vec<_> = report
            .replans
            .iter()
            .map(|r| (r.horizon, r.population, r.replans))
            .collect();
        assert_eq!(settings, [(2, 12, 3), (5, 4, 3)]);
        assert!(report.to_markdown().contains("| 1200² | 40² |"));
    }
}
