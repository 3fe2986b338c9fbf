//! Streets: sidewalks, asphalt with parked and moving cars, main-road positions and
//! the street trees along them.

use super::{Area, Builder};
use crate::synth::shape::Obb;
use crate::synth::style::District;

/// Centre line of an axis-parallel road: at `across` on the other axis, from `from`
/// to `to` along its own.
#[derive(Debug, Clone, Copy)]
pub(super) struct Road {
    pub(super) vertical: bool,
    pub(super) across: f32,
    pub(super) from: f32,
    pub(super) to: f32,
    /// Asphalt width, metres.
    pub(super) width: f32,
}

impl Builder {
    /// Street with sidewalks along `road`. The asphalt reaches `ext` beyond both ends to
    /// join the crossing street through its sidewalk.
    pub(super) fn street(&mut self, road: Road, walk: f32, parked: f32) {
        let Road {
            vertical,
            across: c,
            from: a,
            to: b,
            width,
        } = road;
        let half = 0.5 * width + walk;
        let r = if vertical {
            Area {
                x0: c - half,
                y0: a,
                x1: c + half,
                y1: b,
            }
        } else {
            Area {
                x0: a,
                y0: c - half,
                x1: b,
                y1: c + half,
            }
        };
        self.pavement(r, 0.5);
        let (ua, ub) = (a - walk - 0.5, b + walk + 0.5);
        self.road_surface(
            Road {
                from: ua,
                to: ub,
                ..road
            },
            false,
            parked,
        );
    }

    /// Asphalt plus its traffic: parked cars along both kerbs, a few driving.
    pub(super) fn road_surface(&mut self, road: Road, line: bool, parked: f32) {
        let Road {
            vertical,
            across: c,
            from: a,
            to: b,
            width,
        } = road;
        let (mid, half_len) = (0.5 * (a + b), 0.5 * (b - a));
        let (ux, uy) = if vertical { (0.0, 1.0) } else { (1.0, 0.0) };
        let pos = |t: f32, off: f32| if vertical { (c + off, t) } else { (t, c + off) };
        let (x, y) = pos(mid, 0.0);
        self.asphalt(Obb::along(x, y, ux, uy, half_len, 0.5 * width), line);
        let density = (parked * self.lay.car_density).min(0.95);
        for side in [-1.0f32, 1.0] {
            let off = side * (0.5 * width - 1.15);
            let mut t = a + self.uniform(2.0, 10.0);
            while t < b - 5.0 {
                if self.chance(density) {
                    let (x, y) = pos(t, off);
                    self.car(x, y, ux, uy);
                    t += 4.8 + self.uniform(0.4, 2.5);
                } else {
                    t += self.uniform(5.0, 25.0);
                }
            }
        }
        // Moving traffic in the two lanes between the parked cars.
        if width >= 8.5 {
            let mut t = a + self.uniform(5.0, 60.0);
            while t < b {
                let lane = if self.chance(0.5) { -1.0 } else { 1.0 } * 0.5 * (0.5 * width - 2.1);
                let (x, y) = pos(t, lane);
                self.car(x, y, ux, uy);
                t += self.uniform(25.0, 140.0) / self.lay.car_density;
            }
        }
    }

    /// Cuts `[lo, hi]` at main-road positions.
    pub(super) fn cuts(&mut self, lo: f32, hi: f32) -> Vec<f32> {
        let (s0, s1) = self.lay.main_spacing;
        let mut out = Vec::new();
        let mut t = lo + self.uniform(0.3, 0.8) * s0;
        while t < hi - 0.4 * s0 {
            out.push(t);
            t += self.uniform(s0, s1);
        }
        out
    }

    /// Rows of street trees on the sidewalks bordering a district.
    pub(super) fn main_road_trees(&mut self, r: &Area, kind: District) {
        let p = match kind {
            District::OldTown => 0.6,
            District::Suburb => 0.8,
            District::Industrial => 0.2,
            District::Park => 0.9,
        } * self.lay.tree_density;
        let edges = [
            (r.x0, r.y0, r.x1, r.y0 - 1.5),
            (r.x0, r.y1, r.x1, r.y1 + 1.5),
            (r.x0 - 1.5, r.y0, r.x0, r.y1),
            (r.x1 + 1.5, r.y0, r.x1, r.y1),
        ];
        for (i, &(x0, y0, x1, y1)) in edges.iter().enumerate() {
            if !self.chance(p) {
                continue;
            }
            let horizontal = i < 2;
            let (a, b) = if horizontal { (x0, x1) } else { (y0, y1) };
            let spacing = self.uniform(9.0, 14.0);
            let mut t = a + 0.5 * spacing;
            while t < b {
                if self.chance(0.9) {
                    let rad = self.uniform(3.0, 5.0);
                    let h = self.uniform(10.0, 17.0);
                    let (x, y) = if horizontal { (t, y1) } else { (x0, t) };
                    self.tree(x, y, rad, h);
                }
                t += spacing;
            }
        }
    }
}
