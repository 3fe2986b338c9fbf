//! Frontier planner: the most uncertain point on the boundary of the observed region.
//!
//! The boundary of `{hits > 0}` is found at the candidate spacing without touching cells: the
//! map is tiled into square blocks of `frontier_step_size` (15 m: 100 x 100 cells at paper scale,
//! 3600 blocks), each classified by one O(1) count of never-hit cells as observed, unobserved or
//! mixed. Mixed blocks contain boundary; observed blocks with an unobserved 4-neighbour have it
//! on their shared edge. Their centres, clipped to the valid area, are the candidates, so
//! candidates lie within half a block of the boundary and one block apart along it (the paper's
//! "every 15 m"; the reference code took every 100th OpenCV contour point of the outer contour
//! only). Value = uncertainty sum / hit sum in the candidate's footprint (reference); under
//! [`ValueRule::Tro`] the T-RO value: uncertainty with never-hit cells at
//! `unknown_uncertainty`, over the footprint's train counts + 1.
use crate::planner::clamp_to;
use crate::reward::{Observed, RewardModel};
use crate::{PlanContext, PlanError, Planner, PlannerConfig, PlannerKind, ValueRule};
use ipp_core::{CellRect, Pose};

/// `frontier`: flies to the best candidate on the boundary of the observed region
/// (candidates `frontier_step_size` m apart along it), valued by the footprint's
/// `uncertainty / hits` (never-hit footprints skipped), or under `value_rule: tro` by the
/// T-RO value.
#[derive(Debug, Clone)]
pub struct FrontierPlanner {
    step: f64,
    altitude: f64,
    rule: ValueRule,
    /// [`PlannerConfig::unknown_value`], for the reward's terms under `value_rule: tro`.
    unknown_value: f64,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Block {
    Observed,
    Unobserved,
    Mixed,
}

impl FrontierPlanner {
    /// The planner of `cfg`'s `frontier_step_size`, `altitude` and `value_rule`.
    #[must_use]
    pub fn new(cfg: &PlannerConfig) -> Self {
        Self {
            step: cfg.frontier_step_size,
            altitude: cfg.altitude,
            rule: cfg.value_rule,
            unknown_value: cfg.unknown_value(),
        }
    }

    /// World positions of the frontier blocks' centres.
    fn candidates(&self, ctx: &PlanContext<'_>) -> Vec<(f64, f64)> {
        let grid = ctx.map.grid();
        let side = ((self.step / grid.gsd).round() as usize).max(1);
        let (rows, cols) = (grid.height.div_ceil(side), grid.width.div_ceil(side));
        let block_cells = |br: usize, bc: usize| CellRect {
            r0: br * side,
            c0: bc * side,
            r1: ((br + 1) * side).min(grid.height),
            c1: ((bc + 1) * side).min(grid.width),
        };
        let state: Vec<Block> = (0..rows * cols)
            .map(|i| {
                let cells = block_cells(i / cols, i % cols);
                let unknown = ctx.map.unknown_count(&cells);
                if unknown <= 0.0 {
                    Block::Observed
                } else if unknown >= cells.len() as f64 {
                    Block::Unobserved
                } else {
                    Block::Mixed
                }
            })
            .collect();
        let unobserved = |r: isize, c: isize| {
            r >= 0
                && c >= 0
                && (r as usize) < rows
                && (c as usize) < cols
                && state[r as usize * cols + c as usize] == Block::Unobserved
        };
        let mut out = Vec::new();
        for (i, s) in state.iter().enumerate() {
            let (r, c) = ((i / cols) as isize, (i % cols) as isize);
            let frontier = match s {
                Block::Mixed => true,
                Block::Observed => {
                    unobserved(r - 1, c)
                        || unobserved(r + 1, c)
                        || unobserved(r, c - 1)
                        || unobserved(r, c + 1)
                }
                Block::Unobserved => false,
            };
            if frontier {
                let b = block_cells(r as usize, c as usize);
                let (x0, y0) = (b.c0 as f64 * grid.gsd, b.r0 as f64 * grid.gsd);
                let (x1, y1) = (b.c1 as f64 * grid.gsd, b.r1 as f64 * grid.gsd);
                out.push(((x0 + x1) / 2.0, (y0 + y1) / 2.0));
            }
        }
        out
    }
}

impl Planner for FrontierPlanner {
    fn kind(&self) -> PlannerKind {
        PlannerKind::Frontier
    }

    fn replan(&mut self, ctx: &PlanContext<'_>) -> Result<Option<Pose>, PlanError> {
        let area = ctx.valid_area(self.altitude)?;
        let model = RewardModel::new(self.unknown_value, ctx);
        let mut best: Option<(f64, Pose)> = None;
        for (x, y) in self.candidates(ctx) {
            let pose = clamp_to(&area, x, y, self.altitude);
            if pose.distance(&ctx.pose) < 1e-9 || ctx.flight_time(&pose) > ctx.remaining_budget {
                continue;
            }
            let cells = ctx.cells(&pose);
            let value = match self.rule {
                ValueRule::Iros => {
                    let hits = ctx.map.hit_sum(&cells);
                    if hits <= 0.0 {
                        continue;
                    }
                    ctx.map.uncertainty_sum(&cells) / hits
                }
                ValueRule::Tro => {
                    let observed = Observed::of(ctx.map, &cells);
                    model.terms(ctx.map, &cells, &observed, &[]).tro_value()
                }
            };
            if best.is_none_or(|(v, _)| value > v) {
                best = Some((value, pose));
            }
        }
        Ok(best.map(|(_, pose)| pose))
    }
}
