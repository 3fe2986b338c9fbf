//! Network-free mission benchmark of the planners (behind `ipp bench plan`).
//!
//! Each planner flies one whole mission on a fresh [`TerrainMap`] from the configured start:
//! per step a seeded synthetic prediction ([`synthetic_prediction`]: uncertainty uniform in
//! `[0, 1)`, class probabilities uniform draws normalised to sum to 1; seed = `seed + step`) is
//! fused at the current pose (timed: map update), then the planner replans (timed: replan)
//! and the flight time is charged, until the planner answers `None`.
//!
//! Peak RSS: before each mission `5` is written to `/proc/self/clear_refs`, which resets the
//! process's `VmHWM` to its current RSS (Linux >= 4.0), so each planner's figure is the process
//! peak during its own mission: the process baseline (binary, allocator, the previous
//! planners' freed-but-retained heap) plus what the mission needs. Where the reset is refused,
//! `rss_reset` is false and the figures are the process peak so far (monotone over planners).
//! The report also gives the RSS before the first mission (`baseline_rss_mib`): in the `ipp`
//! binary about 115 MiB of it is libtorch's libraries, loaded at start; the torch-free
//! `cargo run --release -p ipp-bench --example plan_bench` measures the same missions without.
//!
//! [`bench_plan_with`] hands each flown mission (its poses and final map) to the caller after
//! its figures are taken, so `ipp bench plan --out` can write them like a run's.
use crate::map::{Timing, synthetic_prediction};
use ipp_core::measure::{peak_rss_bytes, reset_peak_rss, rss_bytes};
use ipp_core::{Camera, CameraConfig, ConfigError, CoreError, Pose, WithinSection};
use ipp_map::{MapError, MapperConfig, TerrainMap};
use ipp_plan::{PlanContext, PlanError, PlannerConfig, PlannerKind, build_planner};
use serde::{Deserialize, Serialize};
use std::time::Instant;

/// Failures of a benchmark run.
#[derive(Debug, thiserror::Error)]
pub enum BenchError {
    /// A planner refused its configuration or failed to replan.
    #[error(transparent)]
    Plan(#[from] PlanError),
    /// The map refused its configuration or an update.
    #[error(transparent)]
    Map(#[from] MapError),
    /// A geometric failure of the core (pose, footprint or grid).
    #[error(transparent)]
    Core(#[from] CoreError),
    /// An invalid mapper or camera setting (the key is named).
    #[error(transparent)]
    Config(#[from] ConfigError),
}

/// The planners a preset flies: every planner but the T-RO random baselines
/// (`global-random`, `local-random`) and the semi-supervised successor's `ssl-frontier`,
/// so the default set and its figures stay those of earlier runs; `ipp bench plan
/// --planners` names any planner.
#[must_use]
pub fn preset_planners() -> Vec<PlannerKind> {
    PlannerKind::ALL
        .into_iter()
        .filter(|k| {
            !matches!(
                k,
                PlannerKind::GlobalRandom | PlannerKind::LocalRandom | PlannerKind::SslFrontier
            )
        })
        .collect()
}

/// The two preset sizes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BenchScale {
    /// 900 m world at 0.15 m/cell (6000^2 cells), 7 classes, 400^2 images, 1800 s missions.
    Paper,
    /// 300 m world at 0.75 m/cell (400^2 cells), 7 classes, 80^2 images, 600 s missions.
    Demo,
}

/// What to run: map, camera and planner settings, and which planners.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BenchConfig {
    /// The preset these settings started from (reported, not read).
    pub scale: BenchScale,
    /// The map; its extent is the world.
    pub mapper: MapperConfig,
    /// The camera.
    pub sensor: CameraConfig,
    /// Shared planner settings; `type` is overridden by each entry of `planners`.
    pub planner: PlannerConfig,
    /// Flight-time budget of each planner's mission, s.
    pub budget: f64,
    /// The planners flown, one mission each, in order.
    pub planners: Vec<PlannerKind>,
    /// Seed of the synthetic predictions (the planners use `planner.seed`).
    pub seed: u64,
    /// Safety stop for a planner that never ends its mission.
    pub max_steps: usize,
}

impl BenchConfig {
    /// The preset of `scale` with the [`preset_planners`].
    #[must_use]
    pub fn preset(scale: BenchScale) -> Self {
        let (cells, gsd, pixels, budget) = match scale {
            BenchScale::Paper => (6000, 0.15, 400, 1800.0),
            BenchScale::Demo => (400, 0.75, 80, 600.0),
        };
        Self {
            scale,
            mapper: MapperConfig {
                map_boundary: [cells, cells],
                ground_resolution: [gsd, gsd],
                ..MapperConfig::default()
            },
            sensor: CameraConfig {
                resolution: [pixels, pixels],
                angle: [45.0, 45.0],
                ..CameraConfig::default()
            },
            planner: PlannerConfig::default(),
            budget,
            planners: preset_planners(),
            seed: 0,
            max_steps: 10_000,
        }
    }
}

/// One planner's mission.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlannerBench {
    /// The planner flown.
    pub planner: PlannerKind,
    /// Images taken (map updates), the start image included.
    pub images: usize,
    /// Replan median, ms.
    pub replan_ms_median: f64,
    /// Slowest replan, ms.
    pub replan_ms_max: f64,
    /// Map update median, ms.
    pub map_update_ms_median: f64,
    /// The fresh map's init, ms.
    pub map_init_ms: f64,
    /// Flight time spent, s.
    pub budget_used_s: f64,
    /// Process peak RSS during this mission (see the module docs), MiB.
    pub peak_rss_mib: Option<f64>,
    /// Resident bytes of the map at the end of the mission, MiB.
    pub map_memory_mib: f64,
    /// True when `max_steps` stopped the mission.
    pub truncated: bool,
}

/// All planners' missions.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BenchReport {
    /// The preset of the configuration.
    pub scale: BenchScale,
    /// Map size `[width, height]`, cells.
    pub map_cells: [usize; 2],
    /// Image size `[width, height]`, pixels.
    pub image_pixels: [usize; 2],
    /// Classes of the map and the synthetic predictions.
    pub classes: usize,
    /// Whether the per-planner `VmHWM` reset worked.
    pub rss_reset: bool,
    /// Process RSS before the first mission (binary and libraries), MiB.
    pub baseline_rss_mib: Option<f64>,
    /// One mission per planner, in the configured order.
    pub planners: Vec<PlannerBench>,
}

impl BenchReport {
    /// The report as a Markdown table (what `ipp bench plan` prints).
    #[must_use]
    pub fn to_markdown(&self) -> String {
        let mib = |m: Option<f64>| m.map_or("n/a".into(), |m| format!("{m:.0}"));
        let mut t = format!(
            "map {}x{} cells, {} classes, {}x{} px images; process RSS before the missions {} MiB\n\n| planner | images | replan median [ms] | replan max [ms] | map update median [ms] | map init [ms] | peak RSS [MiB] | peak RSS above baseline [MiB] |\n|---|---|---|---|---|---|---|---|\n",
            self.map_cells[0],
            self.map_cells[1],
            self.classes,
            self.image_pixels[0],
            self.image_pixels[1],
            mib(self.baseline_rss_mib)
        );
        for p in &self.planners {
            t.push_str(&format!(
                "| {} | {} | {:.3} | {:.3} | {:.3} | {:.1} | {} | {} |\n",
                p.planner.name(),
                p.images,
                p.replan_ms_median,
                p.replan_ms_max,
                p.map_update_ms_median,
                p.map_init_ms,
                mib(p.peak_rss_mib),
                mib(p
                    .peak_rss_mib
                    .zip(self.baseline_rss_mib)
                    .map(|(peak, base)| peak - base))
            ));
        }
        t
    }
}

/// One image of a flown mission: where it was taken and the flight time left after it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FlownStep {
    /// Where the image was taken.
    pub pose: Pose,
    /// Flight time left after reaching it, s.
    pub budget_left: f64,
}

/// A planner's mission as flown, for [`bench_plan_with`]'s caller.
#[derive(Debug, Clone, Copy)]
pub struct FlownMission<'a> {
    /// The planner that flew it.
    pub planner: PlannerKind,
    /// Every image in order, the start image first.
    pub steps: &'a [FlownStep],
    /// The map after the last image.
    pub map: &'a TerrainMap,
    /// The planner ended the mission (not `max_steps`).
    pub finished: bool,
}

const MIB: f64 = 1024.0 * 1024.0;

fn ms(t: Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1e3
}

/// Runs one mission per planner of `cfg`.
pub fn bench_plan(cfg: &BenchConfig) -> Result<BenchReport, BenchError> {
    bench_plan_with(cfg, |_| Ok(()))
}

/// [`bench_plan`], handing each mission to `on_mission` once its figures are taken (so
/// what `on_mission` does is not timed, nor counted in the next mission's peak RSS).
pub fn bench_plan_with<E: From<BenchError>>(
    cfg: &BenchConfig,
    mut on_mission: impl FnMut(FlownMission<'_>) -> Result<(), E>,
) -> Result<BenchReport, E> {
    cfg.mapper
        .validate()
        .within("mapper")
        .map_err(BenchError::from)?;
    let camera = Camera::new(&cfg.sensor).map_err(BenchError::from)?;
    let baseline_rss_mib = rss_bytes().map(|b| b as f64 / MIB);
    let mut rss_reset = true;
    let mut planners = Vec::with_capacity(cfg.planners.len());
    for &kind in &cfg.planners {
        rss_reset &= reset_peak_rss();
        let (bench, steps, map) = fly(cfg, &camera, kind)?;
        on_mission(FlownMission {
            planner: kind,
            steps: &steps,
            map: &map,
            finished: !bench.truncated,
        })?;
        planners.push(bench);
    }
    Ok(BenchReport {
        scale: cfg.scale,
        map_cells: cfg.mapper.map_boundary,
        image_pixels: cfg.sensor.resolution,
        classes: cfg.mapper.class_number,
        rss_reset,
        baseline_rss_mib,
        planners,
    })
}

/// One mission of planner `kind`: its figures, its steps and its final map.
fn fly(
    cfg: &BenchConfig,
    camera: &Camera,
    kind: PlannerKind,
) -> Result<(PlannerBench, Vec<FlownStep>, TerrainMap), BenchError> {
    let planner_cfg = PlannerConfig {
        kind,
        ..cfg.planner.clone()
    };
    let mut planner = build_planner(&planner_cfg)?;
    let t = Instant::now();
    let mut map = TerrainMap::new(&cfg.mapper)?;
    let map_init_ms = ms(t);
    let world = map.grid().extent();
    let mut pose = planner_cfg.start_pose(camera, &world)?;
    let mut remaining = cfg.budget;
    let (mut replans, mut updates) = (Vec::new(), Vec::new());
    let mut steps = Vec::new();
    let [w, h] = cfg.sensor.resolution;
    let mut truncated = true;
    for step in 0..cfg.max_steps {
        let prediction = synthetic_prediction(
            cfg.mapper.class_number,
            h,
            w,
            cfg.seed.wrapping_add(step as u64),
        );
        let t = Instant::now();
        map.update(&prediction, &camera.footprint(&pose))?;
        updates.push(ms(t));
        steps.push(FlownStep {
            pose,
            budget_left: remaining,
        });
        let ctx = PlanContext {
            map: &map,
            pose,
            remaining_budget: remaining,
            mission_budget: cfg.budget,
            mission: 0,
            image_values: Some(prediction.uncertainty.view()),
            uav: &planner_cfg.uav_specifications,
            camera,
            world,
        };
        let t = Instant::now();
        let next = planner.replan(&ctx)?;
        replans.push(ms(t));
        let Some(next) = next else {
            truncated = false;
            break;
        };
        remaining -= ctx.flight_time(&next);
        pose = next;
    }
    let (replan, update) = (Timing::of(&replans), Timing::of(&updates));
    let bench = PlannerBench {
        planner: kind,
        images: updates.len(),
        replan_ms_median: replan.median_ms,
        replan_ms_max: replan.max_ms,
        map_update_ms_median: update.median_ms,
        map_init_ms,
        budget_used_s: cfg.budget - remaining,
        peak_rss_mib: peak_rss_bytes().map(|b| b as f64 / MIB),
        map_memory_mib: map.memory().total() as f64 / MIB,
        truncated,
    };
    Ok((bench, steps, map))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A shrunken demo mission per planner finishes within budget.
    #[test]
    fn small_missions_finish_within_budget() {
        let mut cfg = BenchConfig::preset(BenchScale::Demo);
        cfg.budget = 120.0;
        cfg.planner.max_iter = 5;
        cfg.planner.mcts.num_simulations = 50;
        let mut flown = Vec::new();
        let report = bench_plan_with(&cfg, |m: FlownMission<'_>| -> Result<(), BenchError> {
            assert_eq!(m.map.updates(), m.steps.len() as u64);
            flown.push((m.planner, m.steps.len(), m.finished));
            Ok(())
        })
        .unwrap();
        assert_eq!(report.planners.len(), preset_planners().len());
        let figures: Vec<_> = report
            .planners
            .iter()
            .map(|p| (p.planner, p.images, !p.truncated))
            .collect();
        assert_eq!(flown, figures);
        for p in &report.planners {
            assert!(!p.truncated, "{:?}", p.planner);
            assert!(p.images >= 2, "{:?}: {} images", p.planner, p.images);
            assert!(p.budget_used_s <= 120.0 + 1e-9, "{:?}", p.planner);
        }
    }
}
