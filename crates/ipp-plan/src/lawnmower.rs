use crate::{CoverageVariant, PlanContext, PlanError, Planner, PlannerConfig, PlannerKind};
use ipp_core::{Pose, Rect};

/// `n` evenly spaced values from `lo` to `hi` inclusive (numpy's `linspace`; `[lo]` for `n = 1`).
fn linspace(lo: f64, hi: f64, n: usize) -> impl Iterator<Item = f64> {
    let step = if n > 1 {
        (hi - lo) / (n - 1) as f64
    } else {
        0.0
    };
    (0..n).map(move |i| {
        if i + 1 == n && n > 1 {
            hi
        } else {
            lo + step * i as f64
        }
    })
}

/// The reference coverage pattern over `area` at altitude `z`: rows `floor(len/step) + 1`
/// evenly spaced positions per axis, boustrophedon (odd rows mirrored within the area); rows run
/// along x, or along y when `flip` (the reference's odd missions). The IROS and T-RO
/// pattern: [`coverage_waypoints`] with [`CoverageVariant::Tro`].
#[must_use]
pub fn lawnmower_waypoints(area: &Rect, step: f64, z: f64, flip: bool) -> Vec<Pose> {
    coverage_waypoints(area, step, z, flip, CoverageVariant::Tro)
}

/// [`lawnmower_waypoints`] with the positions per axis of `variant`
/// ([`CoverageVariant::points_per_line`]: `floor(len/step) + 1`, or `+ 2` for the
/// semi-supervised successor's pattern).
#[must_use]
pub fn coverage_waypoints(
    area: &Rect,
    step: f64,
    z: f64,
    flip: bool,
    variant: CoverageVariant,
) -> Vec<Pose> {
    let count = |lo: f64, hi: f64| variant.points_per_line(hi - lo, step);
    let (outer, inner) = if flip {
        ((area.x0, area.x1), (area.y0, area.y1))
    } else {
        ((area.y0, area.y1), (area.x0, area.x1))
    };
    let mut waypoints = Vec::new();
    for (row, o) in linspace(outer.0, outer.1, count(outer.0, outer.1)).enumerate() {
        for i in linspace(inner.0, inner.1, count(inner.0, inner.1)) {
            let i = if row % 2 == 1 {
                inner.0 + inner.1 - i
            } else {
                i
            };
            waypoints.push(if flip {
                Pose::new(o, i, z)
            } else {
                Pose::new(i, o, z)
            });
        }
    }
    waypoints
}

/// Coverage baseline: row spacing `step_sizes[mission % len]`, orientation flipped on odd
/// missions, positions per line by `coverage_variant`; stops when the pattern or the
/// budget runs out.
#[derive(Debug, Clone)]
pub struct LawnmowerPlanner {
    step_sizes: Vec<f64>,
    altitude: f64,
    variant: CoverageVariant,
    mission: Option<usize>,
    waypoints: Vec<Pose>,
    next: usize,
}

impl LawnmowerPlanner {
    /// The planner of `cfg`'s `step_sizes`, `altitude` and `coverage_variant`.
    #[must_use]
    pub fn new(cfg: &PlannerConfig) -> Self {
        Self {
            step_sizes: cfg.step_sizes.clone(),
            altitude: cfg.altitude,
            variant: cfg.coverage_variant,
            mission: None,
            waypoints: Vec::new(),
            next: 0,
        }
    }
}

impl Planner for LawnmowerPlanner {
    fn kind(&self) -> PlannerKind {
        PlannerKind::Lawnmower
    }

    fn replan(&mut self, ctx: &PlanContext<'_>) -> Result<Option<Pose>, PlanError> {
        if self.mission != Some(ctx.mission) {
            let step = self.step_sizes[ctx.mission % self.step_sizes.len()];
            let area = ctx.valid_area(self.altitude)?;
            self.waypoints = coverage_waypoints(
                &area,
                step,
                self.altitude,
                ctx.mission % 2 == 1,
                self.variant,
            );
            self.next = 0;
            self.mission = Some(ctx.mission);
        }
        let Some(pose) = self.waypoints.get(self.next).copied() else {
            return Ok(None);
        };
        self.next += 1;
        Ok((ctx.flight_time(&pose) <= ctx.remaining_budget).then_some(pose))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_scale_pattern_matches_the_reference() {
        let area = Rect::new(31.0, 31.0, 869.0, 869.0);
        let w = lawnmower_waypoints(&area, 30.0, 30.0, false);
        // int(838 / 30) + 1 = 28 positions per axis.
        assert_eq!(w.len(), 28 * 28);
        assert_eq!(w[0], Pose::new(31.0, 31.0, 30.0));
        assert_eq!(w[27], Pose::new(869.0, 31.0, 30.0));
        // Row 1 mirrored: starts at x = 900 - 31 = 869, at y = 31 + 838 / 27.
        assert!((w[28].x - 869.0).abs() < 1e-9 && (w[28].y - (31.0 + 838.0 / 27.0)).abs() < 1e-9);
        assert!((w[55].x - 31.0).abs() < 1e-9);
        let flipped = lawnmower_waypoints(&area, 70.0, 30.0, true);
        // int(838 / 70) + 1 = 12; the first column runs along y.
        assert_eq!(flipped.len(), 144);
        assert!(
            (flipped[1].x - 31.0).abs() < 1e-9
                && (flipped[1].y - (31.0 + 838.0 / 11.0)).abs() < 1e-9
        );
        assert!(
            (flipped[12].x - (31.0 + 838.0 / 11.0)).abs() < 1e-9
                && (flipped[12].y - 869.0).abs() < 1e-9
        );
    }

    /// The successor's pattern (ipp-ssl `planner/baselines.py`): `int(L / step) + 2`
    /// positions per line over the same (1 m margin) area, still from edge to edge.
    #[test]
    fn ssl_pattern_has_one_more_position_per_line() {
        let area = Rect::new(31.0, 31.0, 869.0, 869.0);
        let w = coverage_waypoints(&area, 30.0, 30.0, false, CoverageVariant::Ssl);
        // int(838 / 30) + 2 = 29 positions per axis.
        assert_eq!(w.len(), 29 * 29);
        assert_eq!(w[0], Pose::new(31.0, 31.0, 30.0));
        assert_eq!(w[28], Pose::new(869.0, 31.0, 30.0));
        assert!((w[1].x - (31.0 + 838.0 / 28.0)).abs() < 1e-9);
        // Row 1 mirrored, at y = 31 + 838 / 28.
        assert!((w[29].x - 869.0).abs() < 1e-9 && (w[29].y - (31.0 + 838.0 / 28.0)).abs() < 1e-9);
        let flipped = coverage_waypoints(&area, 70.0, 30.0, true, CoverageVariant::Ssl);
        // int(838 / 70) + 2 = 13.
        assert_eq!(flipped.len(), 169);
        assert_eq!(
            lawnmower_waypoints(&area, 70.0, 30.0, true),
            coverage_waypoints(&area, 70.0, 30.0, true, CoverageVariant::Tro)
        );
        // An area of one position: both ends of each line coincide.
        let point = coverage_waypoints(
            &Rect::new(5.0, 5.0, 5.0, 5.0),
            30.0,
            30.0,
            false,
            CoverageVariant::Ssl,
        );
        assert_eq!(point, vec![Pose::new(5.0, 5.0, 30.0); 4]);
        assert_eq!(CoverageVariant::Ssl.points_per_line(60.0, 30.0), 4);
        assert_eq!(CoverageVariant::Tro.points_per_line(60.0, 30.0), 3);
    }

    #[test]
    fn degenerate_area_gives_one_row() {
        let w = lawnmower_waypoints(&Rect::new(5.0, 5.0, 5.0, 5.0), 30.0, 30.0, false);
        assert_eq!(w, vec![Pose::new(5.0, 5.0, 30.0)]);
    }
}
