//! The random baselines: uniform poses (IROS `random`) and the T-RO `global_random` and
//! `local_random` planners. All draw from the mission's ChaCha stream, so runs replay.

use crate::planner::MissionRng;
use crate::{PlanContext, PlanError, Planner, PlannerConfig, PlannerKind};
use ipp_core::Pose;
use rand::Rng;
use rand::seq::SliceRandom;
use std::f64::consts::TAU;

/// Uniform random poses in the valid area; gives up (mission over) after 100 draws beyond budget.
#[derive(Debug, Clone)]
pub struct RandomPlanner {
    altitude: f64,
    rng: MissionRng,
}

/// Draws per replan before the reference gives up.
const TRIES: usize = 100;

impl RandomPlanner {
    /// The planner of `cfg`'s `altitude` and seed.
    #[must_use]
    pub fn new(cfg: &PlannerConfig) -> Self {
        Self {
            altitude: cfg.altitude,
            rng: MissionRng::new(cfg.seed),
        }
    }
}

impl Planner for RandomPlanner {
    fn kind(&self) -> PlannerKind {
        PlannerKind::Random
    }

    fn replan(&mut self, ctx: &PlanContext<'_>) -> Result<Option<Pose>, PlanError> {
        let area = ctx.valid_area(self.altitude)?;
        let rng = self.rng.for_mission(ctx.mission);
        for _ in 0..TRIES {
            let pose = Pose::new(
                rng.random_range(area.x0..=area.x1),
                rng.random_range(area.y0..=area.y1),
                self.altitude,
            );
            if ctx.flight_time(&pose) <= ctx.remaining_budget {
                return Ok(Some(pose));
            }
        }
        Ok(None)
    }
}

/// T-RO global random: from the current pose, a jump of angle uniform in `[0, 2 pi)`,
/// direction `(sin, cos)` and length uniform in `[min_radius, max_radius]`, redrawn until
/// the pose is in the valid area and the budget; after 1000 draws the mission is over.
#[derive(Debug, Clone)]
pub struct GlobalRandomPlanner {
    altitude: f64,
    min_radius: f64,
    max_radius: f64,
    rng: MissionRng,
}

/// Draws per replan before T-RO's global random planner gives up.
const GLOBAL_TRIES: usize = 1000;

impl GlobalRandomPlanner {
    /// The planner of `cfg`'s `global_random` section, `altitude` and seed.
    #[must_use]
    pub fn new(cfg: &PlannerConfig) -> Self {
        Self {
            altitude: cfg.altitude,
            min_radius: cfg.global_random.min_radius,
            max_radius: cfg.global_random.max_radius,
            rng: MissionRng::new(cfg.seed),
        }
    }
}

impl Planner for GlobalRandomPlanner {
    fn kind(&self) -> PlannerKind {
        PlannerKind::GlobalRandom
    }

    fn replan(&mut self, ctx: &PlanContext<'_>) -> Result<Option<Pose>, PlanError> {
        ctx.valid_area(self.altitude)?; // a world without valid poses is an error, not an end
        let rng = self.rng.for_mission(ctx.mission);
        for _ in 0..GLOBAL_TRIES {
            let angle = rng.random_range(0.0..TAU);
            let radius = rng.random_range(self.min_radius..=self.max_radius);
            let pose = Pose::new(
                ctx.pose.x + radius * angle.sin(),
                ctx.pose.y + radius * angle.cos(),
                self.altitude,
            );
            if ctx.admissible(&pose) {
                return Ok(Some(pose));
            }
        }
        Ok(None)
    }
}

/// T-RO local random: the 4 axis moves of `step_size` from the current pose in random
/// order, the first in the valid area and the budget; none ends the mission (T-RO raises).
#[derive(Debug, Clone)]
pub struct LocalRandomPlanner {
    altitude: f64,
    step_size: f64,
    rng: MissionRng,
}

impl LocalRandomPlanner {
    /// The planner of `cfg`'s `local_random.step_size`, `altitude` and seed.
    #[must_use]
    pub fn new(cfg: &PlannerConfig) -> Self {
        Self {
            altitude: cfg.altitude,
            step_size: cfg.local_random.step_size,
            rng: MissionRng::new(cfg.seed),
        }
    }
}

impl Planner for LocalRandomPlanner {
    fn kind(&self) -> PlannerKind {
        PlannerKind::LocalRandom
    }

    fn replan(&mut self, ctx: &PlanContext<'_>) -> Result<Option<Pose>, PlanError> {
        ctx.valid_area(self.altitude)?;
        let s = self.step_size;
        let mut moves = [(s, 0.0), (-s, 0.0), (0.0, s), (0.0, -s)];
        moves.shuffle(self.rng.for_mission(ctx.mission));
        Ok(moves
            .into_iter()
            .map(|(dx, dy)| Pose::new(ctx.pose.x + dx, ctx.pose.y + dy, self.altitude))
            .find(|pose| ctx.admissible(pose)))
    }
}
