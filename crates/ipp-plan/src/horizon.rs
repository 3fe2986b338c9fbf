//! Fixed-horizon planner (the paper's best): a greedy lattice seed of `horizon_length` steps,
//! refined by CMA-ES over the `3N` waypoint coordinates; the better path's first waypoint is
//! flown, at the planning altitude. Both stages score with [`RewardModel`] (see
//! [`crate::reward`] for the exact forward simulation without full-map temporaries).
//!
//! Differences from the reference: the path's flight time includes the hop from the current pose
//! to the first waypoint (the paper's `x_{t-1}^c = x_{t-1}`; the reference's objective omits it),
//! and simulated hits enter the path's denominator per footprint, `H_{t+n}(x_n)`, as in the
//! paper's equation (the reference adds the whole simulated hit map, `N` footprints' worth of
//! cells, whatever their overlap with the real hits).
use crate::cmaes::{CmaesOptions, minimize};
use crate::planner::MissionRng;
use crate::reward::{Observed, RewardModel};
use crate::{PlanContext, PlanError, Planner, PlannerConfig, PlannerKind};
use ipp_core::{CellRect, Pose, Rect};

/// The paper's best planner (`fixed-horizon`): a greedy path of `horizon_length`
/// lattice waypoints, refined by CMA-ES over their `3N` coordinates; the better path's
/// first waypoint is flown, at the planning altitude. Both are scored by
/// [`RewardModel::path_value`], whose flight time includes the hop from the current pose.
#[derive(Debug, Clone)]
pub struct FixedHorizonPlanner {
    altitude: f64,
    lattice_step: f64,
    horizon: usize,
    max_iter: usize,
    population_size: usize,
    sigma0: [f64; 3],
    /// [`PlannerConfig::unknown_value`], the prior of the reward's terms.
    unknown_value: f64,
    rng: MissionRng,
}

/// One replan's two candidate paths and their values (for diagnostics and tests).
#[derive(Debug, Clone, PartialEq)]
pub struct HorizonPlan {
    /// The greedy lattice path (CMA-ES's start), at most `horizon_length` waypoints.
    pub greedy: Vec<Pose>,
    /// Its value ([`RewardModel::path_value`]).
    pub greedy_value: f64,
    /// The better of the greedy path and the CMA-ES result.
    pub chosen: Vec<Pose>,
    /// Its value; the planner flies its first waypoint.
    pub chosen_value: f64,
}

/// `linspace(lo, hi, n)`-style lattice axis; `n = max(1, floor(extent / step))` as the
/// reference's `int(world_size / lattice_step_size)` (22 at paper scale).
fn lattice_axis(lo: f64, hi: f64, extent: f64, step: f64) -> Vec<f64> {
    let n = ((extent / step).floor() as usize).max(1);
    if n == 1 || hi <= lo {
        return vec![(lo + hi) / 2.0];
    }
    (0..n)
        .map(|i| lo + (hi - lo) * i as f64 / (n - 1) as f64)
        .collect()
}

impl FixedHorizonPlanner {
    /// The planner of `cfg` (lattice, horizon, CMA-ES settings, seed); `cfg` is
    /// validated by [`build_planner`](crate::build_planner), not here.
    #[must_use]
    pub fn new(cfg: &PlannerConfig) -> Self {
        Self {
            altitude: cfg.altitude,
            lattice_step: cfg.lattice_step_size,
            horizon: cfg.horizon_length,
            max_iter: cfg.max_iter,
            population_size: cfg.population_size,
            sigma0: cfg.sigma0,
            unknown_value: cfg.unknown_value(),
            rng: MissionRng::new(cfg.seed),
        }
    }

    /// The reward model in the mission of `ctx`, to score paths the way the planner does.
    #[must_use]
    pub fn model(&self, ctx: &PlanContext<'_>) -> RewardModel {
        RewardModel::new(self.unknown_value, ctx)
    }

    /// Greedy lattice path: each step the best candidate at least one lattice step from the
    /// previous waypoint and affordable with the budget left; shorter than the horizon when the
    /// budget runs out.
    fn greedy(&self, ctx: &PlanContext<'_>, area: &Rect) -> Vec<Pose> {
        let xs = lattice_axis(area.x0, area.x1, ctx.world.width(), self.lattice_step);
        let ys = lattice_axis(area.y0, area.y1, ctx.world.height(), self.lattice_step);
        let lattice: Vec<(Pose, CellRect, Observed)> = ys
            .iter()
            .flat_map(|&y| xs.iter().map(move |&x| Pose::new(x, y, self.altitude)))
            .map(|pose| {
                let cells = ctx.cells(&pose);
                (pose, cells, Observed::of(ctx.map, &cells))
            })
            .collect();
        let (mut path, mut chosen_cells) = (Vec::new(), Vec::new());
        let model = self.model(ctx);
        let (mut previous, mut budget) = (ctx.pose, ctx.remaining_budget);
        for _ in 0..self.horizon {
            let mut best: Option<(f64, f64, usize)> = None;
            for (i, (pose, cells, observed)) in lattice.iter().enumerate() {
                if pose.distance(&previous) < self.lattice_step {
                    continue;
                }
                let cost = ctx.uav.flight_time(&previous, pose);
                if cost > budget {
                    continue;
                }
                let value = model.value(model.terms(ctx.map, cells, observed, &chosen_cells), cost);
                if best.is_none_or(|(v, _, _)| value > v) {
                    best = Some((value, cost, i));
                }
            }
            let Some((_, cost, i)) = best else { break };
            budget -= cost;
            previous = lattice[i].0;
            path.push(previous);
            chosen_cells.push(lattice[i].1);
        }
        path
    }

    /// Plans the horizon; `None` when no lattice waypoint is affordable.
    pub fn plan(&mut self, ctx: &PlanContext<'_>) -> Result<Option<HorizonPlan>, PlanError> {
        let area = ctx.valid_area(self.altitude)?;
        let greedy = self.greedy(ctx, &area);
        if greedy.is_empty() {
            return Ok(None);
        }
        let mut scratch = Vec::with_capacity(greedy.len());
        let model = self.model(ctx);
        let greedy_value = model.path_value(ctx, &greedy, &mut scratch);
        let mut plan = HorizonPlan {
            chosen: greedy.clone(),
            chosen_value: greedy_value,
            greedy,
            greedy_value,
        };
        if self.max_iter == 0 {
            return Ok(Some(plan));
        }
        // Box: the valid area at the planning altitude, tightened so that footprints at z + 1
        // stay in the world too.
        let high = ctx
            .camera
            .valid_positions(&ctx.world, self.altitude + 1.0, 0.0);
        let (lo, hi) = (
            [
                area.x0.max(high.x0),
                area.y0.max(high.y0),
                self.altitude - 1.0,
            ],
            [
                area.x1.min(high.x1).max(area.x0.max(high.x0)),
                area.y1.min(high.y1).max(area.y0.max(high.y0)),
                self.altitude + 1.0,
            ],
        );
        let n = plan.greedy.len();
        let opts = CmaesOptions {
            sigma0: 1.0,
            stds: self.sigma0.repeat(n),
            lower: lo.repeat(n),
            upper: hi.repeat(n),
            population_size: self.population_size,
            max_iter: self.max_iter,
            tol_fun: 0.0,
            tol_x: 1e-9,
        };
        let x0: Vec<f64> = plan.greedy.iter().flat_map(Pose::to_array).collect();
        let to_path = |x: &[f64], path: &mut Vec<Pose>| {
            path.clear();
            path.extend(x.chunks_exact(3).map(|c| Pose::new(c[0], c[1], c[2])));
        };
        let mut path = Vec::with_capacity(n);
        let result = minimize(
            |x| {
                to_path(x, &mut path);
                -model.path_value(ctx, &path, &mut scratch)
            },
            &x0,
            &opts,
            self.rng.for_mission(ctx.mission),
        )?;
        if -result.f > plan.chosen_value {
            to_path(&result.x, &mut plan.chosen);
            plan.chosen_value = -result.f;
        }
        Ok(Some(plan))
    }
}

impl Planner for FixedHorizonPlanner {
    fn kind(&self) -> PlannerKind {
        PlannerKind::FixedHorizon
    }

    fn replan(&mut self, ctx: &PlanContext<'_>) -> Result<Option<Pose>, PlanError> {
        let Some(plan) = self.plan(ctx)? else {
            return Ok(None);
        };
        let first = plan.chosen[0];
        let pose = Pose::new(first.x, first.y, self.altitude);
        // Levelling the altitude can lengthen the hop past the budget: fall back to the seed.
        Ok(Some(if ctx.admissible(&pose) {
            pose
        } else {
            plan.greedy[0]
        }))
    }
}
