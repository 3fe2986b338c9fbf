use crate::planner::MissionRng;
use crate::{PlanContext, PlanError, Planner, PlannerConfig, PlannerKind};
use ipp_core::Pose;
use rand::Rng;

/// Uniform random poses in the valid area; gives up (mission over) after 100 draws beyond budget.
#[derive(Debug, Clone)]
pub struct RandomPlanner {
    altitude: f64,
    rng: MissionRng,
}

/// Draws per replan before the reference gives up.
const TRIES: usize = 100;

impl RandomPlanner {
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
