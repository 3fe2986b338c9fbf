//! Image-based planners: move `step_size` towards the image edge whose uncertainty, summed over
//! an `edge_width`-pixel strip and divided by the hit-map sum under the same strip, is highest.
//!
//! The gradient variant sums the Sobel gradient magnitude of the uncertainty image instead
//! (scipy's `ndimage.sobel` on both axes with zero padding, combined by `hypot`), which favours
//! edges where uncertainty changes, e.g. class boundaries, over uniformly uncertain ones.
//!
//! Differences from the reference: the far strips are the last `edge_width` rows/columns (the
//! reference's `[-1 - w : -1]` skips the last one), and when the best direction is blocked by
//! the border or the budget the next best is tried before the mission ends.
use crate::planner::clamp_to;
use crate::{PlanContext, PlanError, Planner, PlannerConfig, PlannerKind};
use ipp_core::{Pose, Rect};
use ndarray::ArrayView2;

/// `image` and `image-gradient`: a move of `step_size` towards the image edge whose
/// `edge_width`-pixel strip scores highest, the sum of the latest image's values (or, in
/// the gradient variant, of their Sobel gradient magnitude) over the hit sum under the
/// strip; a best direction blocked by the border or the budget falls back to the next.
#[derive(Debug, Clone)]
pub struct ImagePlanner {
    gradient: bool,
    step_size: f64,
    edge_width: usize,
    altitude: f64,
}

/// Sobel gradient magnitude of `u` at `(r, c)`, zero outside the image.
fn sobel_magnitude(u: &ArrayView2<'_, f32>, r: usize, c: usize) -> f64 {
    let (h, w) = u.dim();
    let at = |dr: isize, dc: isize| {
        let (rr, cc) = (r as isize + dr, c as isize + dc);
        if rr < 0 || cc < 0 || rr >= h as isize || cc >= w as isize {
            0.0
        } else {
            f64::from(u[(rr as usize, cc as usize)])
        }
    };
    let gx = at(-1, 1) + 2.0 * at(0, 1) + at(1, 1) - at(-1, -1) - 2.0 * at(0, -1) - at(1, -1);
    let gy = at(1, -1) + 2.0 * at(1, 0) + at(1, 1) - at(-1, -1) - 2.0 * at(-1, 0) - at(-1, 1);
    gx.hypot(gy)
}

/// The edge strips of a `width x height` image must not overlap.
pub(crate) fn check_edge_width(
    edge_width: usize,
    width: usize,
    height: usize,
) -> Result<(), PlanError> {
    if 2 * edge_width > height.min(width) {
        return Err(PlanError::EdgeWidth {
            edge_width,
            width,
            height,
        });
    }
    Ok(())
}

impl ImagePlanner {
    /// The planner of `cfg`'s `step_size`, `edge_width` and `altitude`; `gradient` makes
    /// it `image-gradient`.
    #[must_use]
    pub fn new(cfg: &PlannerConfig, gradient: bool) -> Self {
        Self {
            gradient,
            step_size: cfg.step_size,
            edge_width: cfg.edge_width,
            altitude: cfg.altitude,
        }
    }

    fn name(&self) -> &'static str {
        self.kind().name()
    }

    /// Per-pixel score sum over rows `r0..r1`, columns `c0..c1`.
    fn strip_sum(
        &self,
        u: &ArrayView2<'_, f32>,
        (r0, r1): (usize, usize),
        (c0, c1): (usize, usize),
    ) -> f64 {
        let mut sum = 0.0;
        for r in r0..r1 {
            for c in c0..c1 {
                sum += if self.gradient {
                    sobel_magnitude(u, r, c)
                } else {
                    f64::from(u[(r, c)])
                };
            }
        }
        sum
    }
}

impl Planner for ImagePlanner {
    fn kind(&self) -> PlannerKind {
        if self.gradient {
            PlannerKind::ImageGradient
        } else {
            PlannerKind::Image
        }
    }

    fn replan(&mut self, ctx: &PlanContext<'_>) -> Result<Option<Pose>, PlanError> {
        let u = ctx.image_values.ok_or(PlanError::MissingImageValues {
            planner: self.name(),
        })?;
        let (h, w) = u.dim();
        let e = self.edge_width;
        check_edge_width(e, w, h)?;
        let area = ctx.valid_area(self.altitude)?;
        let fp = ctx.camera.footprint(&ctx.pose);
        let (ex, ey) = (
            e as f64 * fp.width() / w as f64,
            e as f64 * fp.height() / h as f64,
        );
        // (strip rows, strip cols, strip on the ground, direction of motion)
        let edges = [
            (
                (0, h),
                (0, e),
                Rect::new(fp.x0, fp.y0, fp.x0 + ex, fp.y1),
                (-1.0, 0.0),
            ),
            (
                (0, h),
                (w - e, w),
                Rect::new(fp.x1 - ex, fp.y0, fp.x1, fp.y1),
                (1.0, 0.0),
            ),
            (
                (0, e),
                (0, w),
                Rect::new(fp.x0, fp.y0, fp.x1, fp.y0 + ey),
                (0.0, -1.0),
            ),
            (
                (h - e, h),
                (0, w),
                Rect::new(fp.x0, fp.y1 - ey, fp.x1, fp.y1),
                (0.0, 1.0),
            ),
        ];
        let grid = ctx.map.grid();
        let mut scored: Vec<(f64, (f64, f64))> = edges
            .iter()
            .map(|&(rows, cols, ground, dir)| {
                let hits = ctx.map.hit_sum(&grid.cells_of(&ground)).max(1.0);
                (self.strip_sum(&u, rows, cols) / hits, dir)
            })
            .collect();
        scored.sort_by(|a, b| b.0.total_cmp(&a.0));
        for (_, (dx, dy)) in scored {
            let pose = clamp_to(
                &area,
                ctx.pose.x + dx * self.step_size,
                ctx.pose.y + dy * self.step_size,
                self.altitude,
            );
            if pose.distance(&ctx.pose) > 1e-9 && ctx.flight_time(&pose) <= ctx.remaining_budget {
                return Ok(Some(pose));
            }
        }
        Ok(None)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::arr2;

    #[test]
    fn sobel_of_a_step_edge() {
        // Vertical edge between columns 1 and 2: gx = (1 + 2 + 1) * 1 inside.
        let u = arr2(&[
            [0.0f32, 0.0, 1.0, 1.0],
            [0.0, 0.0, 1.0, 1.0],
            [0.0, 0.0, 1.0, 1.0],
        ]);
        assert!((sobel_magnitude(&u.view(), 1, 1) - 4.0).abs() < 1e-12);
        assert!((sobel_magnitude(&u.view(), 1, 2) - 4.0).abs() < 1e-12);
        // Zero padding: the corner (0, 0) sees gx = 2*0 + 0 ... = 0, gy = 0.
        assert_eq!(sobel_magnitude(&u.view(), 0, 0), 0.0);
        // Corner (0, 3): left neighbours 1 + 2*1 (rows 0, 1), right outside: gx = -3; gy = -(...)
        let m = sobel_magnitude(&u.view(), 0, 3);
        assert!((m - (9.0f64 + 9.0).sqrt()).abs() < 1e-12, "{m}");
    }
}
