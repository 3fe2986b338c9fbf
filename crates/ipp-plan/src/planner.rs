use crate::{
    FixedHorizonPlanner, FrontierPlanner, GlobalRandomPlanner, ImagePlanner, LawnmowerPlanner,
    LocalRandomPlanner, MctsPlanner, PlanError, PlannerConfig, PlannerKind, RandomPlanner,
    SslFrontierPlanner,
};
use ipp_core::{Camera, CellRect, Grid, Pose, Rect, UavSpec};
use ndarray::ArrayView2;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// What planners read from the terrain map: O(1) block sums (summed-area tables in the map).
/// Cells never hit must hold uncertainty 0, as a running mean over no updates does.
pub trait FootprintSums {
    /// The map raster.
    fn grid(&self) -> Grid;
    /// Sum of the per-cell mean uncertainty (MI) over `cells`.
    fn uncertainty_sum(&self, cells: &CellRect) -> f64;
    /// Sum of hit counts over `cells`.
    fn hit_sum(&self, cells: &CellRect) -> f64;
    /// Number of cells in `cells` never hit.
    fn unknown_count(&self, cells: &CellRect) -> f64;
    /// Sum of train counts (labelled images per cell) over `cells`: the T-RO values'
    /// denominator ([`ValueRule::Tro`](crate::ValueRule::Tro)).
    fn train_count_sum(&self, cells: &CellRect) -> f64;

    /// Sum over `cells` of each cell's uncertainty divided by its train count where that
    /// is positive (`MI / max(T, 1)`; never-hit cells add their 0): the known cells' part
    /// of the semi-supervised successor's frontier value
    /// ([`SslFrontierPlanner`]).
    ///
    /// Provided from the four sums above, exactly (up to rounding), without an O(1) table
    /// of its own: a block without train counts is one [`Self::uncertainty_sum`], a block
    /// never hit adds 0, and other blocks are halved down to blocks of at most 64 cells,
    /// which are summed cell by cell through 1-cell queries. So
    /// its cost grows with the labelled cells in `cells`, up to three 1-cell queries per
    /// cell where every cell is labelled (a 60 m footprint at paper scale is 160 000
    /// cells). A map keeping a summed-area table of `MI / max(T, 1)` may answer in O(1).
    fn uncertainty_over_train_sum(&self, cells: &CellRect) -> f64 {
        let n = cells.len();
        if n == 0 || self.unknown_count(cells) >= n as f64 {
            return 0.0;
        }
        if self.train_count_sum(cells) <= 0.0 {
            return self.uncertainty_sum(cells);
        }
        if n <= PER_CELL_BLOCK {
            let mut sum = 0.0;
            for r in cells.r0..cells.r1 {
                for c in cells.c0..cells.c1 {
                    let cell = CellRect {
                        r0: r,
                        c0: c,
                        r1: r + 1,
                        c1: c + 1,
                    };
                    if self.unknown_count(&cell) > 0.0 {
                        continue;
                    }
                    sum += self.uncertainty_sum(&cell) / self.train_count_sum(&cell).max(1.0);
                }
            }
            return sum;
        }
        let (a, b) = halves(cells);
        self.uncertainty_over_train_sum(&a) + self.uncertainty_over_train_sum(&b)
    }
}

/// Blocks of at most this many cells are summed cell by cell in
/// [`FootprintSums::uncertainty_over_train_sum`].
const PER_CELL_BLOCK: usize = 64;

/// A block of at least two cells cut across its longer side into two halves.
pub(crate) fn halves(b: &CellRect) -> (CellRect, CellRect) {
    if b.rows() >= b.cols() {
        let mid = b.r0 + b.rows() / 2;
        (CellRect { r1: mid, ..*b }, CellRect { r0: mid, ..*b })
    } else {
        let mid = b.c0 + b.cols() / 2;
        (CellRect { c1: mid, ..*b }, CellRect { c0: mid, ..*b })
    }
}

/// Everything a planner may look at when it replans.
#[derive(Clone, Copy)]
pub struct PlanContext<'a> {
    /// The mission's map (or, under `objective_fn: representation`, a
    /// [`RepresentationView`](crate::RepresentationView) of it).
    pub map: &'a dyn FootprintSums,
    /// Where the UAV is (the image of this pose is already in the map).
    pub pose: Pose,
    /// Flight time left in this mission, s.
    pub remaining_budget: f64,
    /// The mission's whole flight-time budget, s: the `B` that normalises the time
    /// term of the reward ([`RewardModel`](crate::RewardModel)).
    pub mission_budget: f64,
    /// Index of the mission (0-based): selects the lawnmower pattern and the random stream.
    pub mission: usize,
    /// Per-pixel acquisition values of the image taken at `pose` (its uncertainty, or
    /// its novelty scores under `objective_fn: representation`): the image-based
    /// planners step towards the image edge where they are highest.
    pub image_values: Option<ArrayView2<'a, f32>>,
    /// Speed and acceleration limits: the flight-time model of the budget.
    pub uav: &'a UavSpec,
    /// The camera: footprints of candidate poses.
    pub camera: &'a Camera,
    /// The world rectangle, m.
    pub world: Rect,
}

/// Positions at altitude `z` whose footprint through `camera` stays 1 m inside `world`
/// (reference margin); none is an error.
pub fn flight_area(camera: &Camera, world: &Rect, z: f64) -> Result<Rect, PlanError> {
    let area = camera.valid_positions(world, z, 1.0);
    if area.x1 >= area.x0 && area.y1 >= area.y0 {
        Ok(area)
    } else {
        Err(PlanError::WorldTooSmall {
            world: *world,
            altitude: z,
        })
    }
}

impl PlanContext<'_> {
    /// Positions at altitude `z` whose footprint stays 1 m inside the world (reference margin).
    pub fn valid_area(&self, z: f64) -> Result<Rect, PlanError> {
        flight_area(self.camera, &self.world, z)
    }

    /// Flight time from the current pose to `to`, s (the UAV's trapezoidal model).
    #[must_use]
    pub fn flight_time(&self, to: &Pose) -> f64 {
        self.uav.flight_time(&self.pose, to)
    }

    /// True when `pose` lies in the valid area of its altitude and can be reached in budget:
    /// the contract every planner's answer satisfies.
    #[must_use]
    pub fn admissible(&self, pose: &Pose) -> bool {
        const EPS: f64 = 1e-9;
        let area = self.camera.valid_positions(&self.world, pose.z, 1.0);
        pose.is_valid()
            && pose.x >= area.x0 - EPS
            && pose.x <= area.x1 + EPS
            && pose.y >= area.y0 - EPS
            && pose.y <= area.y1 + EPS
            && self.flight_time(pose) <= self.remaining_budget
    }

    /// Map cells under the footprint of `pose`.
    #[must_use]
    pub fn cells(&self, pose: &Pose) -> CellRect {
        self.map.grid().cells_of(&self.camera.footprint(pose))
    }
}

/// An informative path planner: given the context, the next measurement pose, or `None`
/// when the mission is over (budget or waypoints exhausted). Every returned pose satisfies
/// [`PlanContext::admissible`].
///
/// Planner state (the lawnmower pattern, random streams) is per mission: a planner starts
/// mission `m` afresh the first time it sees `ctx.mission == m`, drawing randomness from the
/// stream `(seed, m)`, so a mission replays identically whatever ran before it.
pub trait Planner: Send {
    /// Which planner this is.
    fn kind(&self) -> PlannerKind;

    /// The next pose, or `None` when the mission is over. Fails on a context the planner
    /// cannot use (an image planner without `image_values`, an image too small for its
    /// edge strips, an empty flight area).
    fn replan(&mut self, ctx: &PlanContext<'_>) -> Result<Option<Pose>, PlanError>;
}

/// Builds the configured planner after validating the configuration.
pub fn build_planner(cfg: &PlannerConfig) -> Result<Box<dyn Planner>, PlanError> {
    cfg.validate()?;
    Ok(match cfg.kind {
        PlannerKind::Lawnmower => Box::new(LawnmowerPlanner::new(cfg)),
        PlannerKind::Random => Box::new(RandomPlanner::new(cfg)),
        PlannerKind::Image => Box::new(ImagePlanner::new(cfg, false)),
        PlannerKind::ImageGradient => Box::new(ImagePlanner::new(cfg, true)),
        PlannerKind::Frontier => Box::new(FrontierPlanner::new(cfg)),
        PlannerKind::FixedHorizon => Box::new(FixedHorizonPlanner::new(cfg)),
        PlannerKind::Mcts => Box::new(MctsPlanner::new(cfg)),
        PlannerKind::GlobalRandom => Box::new(GlobalRandomPlanner::new(cfg)),
        PlannerKind::LocalRandom => Box::new(LocalRandomPlanner::new(cfg)),
        PlannerKind::SslFrontier => Box::new(SslFrontierPlanner::new(cfg)),
    })
}

/// A ChaCha stream per mission: stream `m` of the generator seeded by `seed`.
#[derive(Debug, Clone)]
pub(crate) struct MissionRng {
    seed: u64,
    mission: Option<usize>,
    rng: ChaCha8Rng,
}

impl MissionRng {
    pub(crate) fn new(seed: u64) -> Self {
        Self {
            seed,
            mission: None,
            rng: ChaCha8Rng::seed_from_u64(seed),
        }
    }

    /// The stream of `mission`, restarted when the mission changes.
    pub(crate) fn for_mission(&mut self, mission: usize) -> &mut ChaCha8Rng {
        if self.mission != Some(mission) {
            self.rng = ChaCha8Rng::seed_from_u64(self.seed);
            self.rng.set_stream(mission as u64);
            self.mission = Some(mission);
        }
        &mut self.rng
    }
}

/// Clamps `(x, y)` into `area`.
#[must_use]
pub(crate) fn clamp_to(area: &Rect, x: f64, y: f64, z: f64) -> Pose {
    Pose::new(x.clamp(area.x0, area.x1), y.clamp(area.y0, area.y1), z)
}
