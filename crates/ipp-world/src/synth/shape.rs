//! Vector primitives of the synthetic scene: membership, bounds, rotation and
//! the cast-shadow test, all in world metres.

use super::noise;

/// Oriented box: centre, unit axis `u` (the box's length direction), half sizes
/// along `u` and along `v = (-u.y, u.x)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Obb {
    pub cx: f32,
    pub cy: f32,
    pub ux: f32,
    pub uy: f32,
    pub hx: f32,
    pub hy: f32,
}

impl Obb {
    /// Axis-aligned box `[x0, x1] x [y0, y1]` with `u` along x.
    #[must_use]
    pub fn rect(x0: f32, y0: f32, x1: f32, y1: f32) -> Self {
        Self {
            cx: 0.5 * (x0 + x1),
            cy: 0.5 * (y0 + y1),
            ux: 1.0,
            uy: 0.0,
            hx: 0.5 * (x1 - x0).abs(),
            hy: 0.5 * (y1 - y0).abs(),
        }
    }

    /// Box centred at `(cx, cy)` whose length `2 hx` runs along `(ux, uy)`.
    #[must_use]
    pub fn along(cx: f32, cy: f32, ux: f32, uy: f32, hx: f32, hy: f32) -> Self {
        Self {
            cx,
            cy,
            ux,
            uy,
            hx,
            hy,
        }
    }

    /// Coordinates of a world point in the box frame.
    #[inline]
    #[must_use]
    pub fn local(&self, x: f32, y: f32) -> (f32, f32) {
        let (dx, dy) = (x - self.cx, y - self.cy);
        (dx * self.ux + dy * self.uy, -dx * self.uy + dy * self.ux)
    }

    #[inline]
    fn contains(&self, x: f32, y: f32) -> bool {
        let (a, b) = self.local(x, y);
        a.abs() <= self.hx && b.abs() <= self.hy
    }

    fn bbox(&self) -> [f32; 4] {
        let ex = self.hx * self.ux.abs() + self.hy * self.uy.abs();
        let ey = self.hx * self.uy.abs() + self.hy * self.ux.abs();
        [self.cx - ex, self.cy - ey, self.cx + ex, self.cy + ey]
    }
}

/// Shape of one scene primitive.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Shape {
    Box(Obb),
    /// Disk whose radius is perturbed by up to `wobble * r` with smooth noise,
    /// giving blobby tree canopies and ponds.
    Blob {
        cx: f32,
        cy: f32,
        r: f32,
        wobble: f32,
    },
    /// All points within `r` of the segment `a`-`b` (paths).
    Capsule {
        ax: f32,
        ay: f32,
        bx: f32,
        by: f32,
        r: f32,
    },
}

impl Shape {
    /// Point membership; `seed` drives the blob outline.
    #[inline]
    #[must_use]
    pub fn contains(&self, x: f32, y: f32, seed: u32) -> bool {
        match *self {
            Shape::Box(b) => b.contains(x, y),
            Shape::Blob { cx, cy, r, wobble } => {
                let (dx, dy) = (x - cx, y - cy);
                let d2 = dx * dx + dy * dy;
                let outer = r * (1.0 + wobble);
                if d2 > outer * outer {
                    return false;
                }
                let inner = r * (1.0 - wobble);
                if d2 <= inner * inner {
                    return true;
                }
                let n = noise::value(x, y, (0.45 * r).max(0.8), seed) * 2.0 - 1.0;
                let re = r * (1.0 + wobble * n);
                d2 <= re * re
            }
            Shape::Capsule { ax, ay, bx, by, r } => {
                segment_distance2(x, y, ax, ay, bx, by) <= r * r
            }
        }
    }

    /// Axis-aligned bounds `[x0, y0, x1, y1]`.
    #[must_use]
    pub fn bbox(&self) -> [f32; 4] {
        match *self {
            Shape::Box(b) => b.bbox(),
            Shape::Blob { cx, cy, r, wobble } => {
                let e = r * (1.0 + wobble);
                [cx - e, cy - e, cx + e, cy + e]
            }
            Shape::Capsule { ax, ay, bx, by, r } => [
                ax.min(bx) - r,
                ay.min(by) - r,
                ax.max(bx) + r,
                ay.max(by) + r,
            ],
        }
    }

    /// Rotates the shape by the angle with `(cos, sin)` about `(ox, oy)`.
    #[must_use]
    pub fn rotated(&self, ox: f32, oy: f32, cos: f32, sin: f32) -> Self {
        let rot = |x: f32, y: f32| {
            let (dx, dy) = (x - ox, y - oy);
            (ox + dx * cos - dy * sin, oy + dx * sin + dy * cos)
        };
        match *self {
            Shape::Box(b) => {
                let (cx, cy) = rot(b.cx, b.cy);
                Shape::Box(Obb {
                    cx,
                    cy,
                    ux: b.ux * cos - b.uy * sin,
                    uy: b.ux * sin + b.uy * cos,
                    ..b
                })
            }
            Shape::Blob { cx, cy, r, wobble } => {
                let (cx, cy) = rot(cx, cy);
                Shape::Blob { cx, cy, r, wobble }
            }
            Shape::Capsule { ax, ay, bx, by, r } => {
                let (ax, ay) = rot(ax, ay);
                let (bx, by) = rot(bx, by);
                Shape::Capsule { ax, ay, bx, by, r }
            }
        }
    }

    /// Interval of `s >= 0` such that `p - s d` lies in the shape's outline (blob
    /// taken as its mean disk): how far back towards the sun the ray from `p`
    /// crosses the caster. `d` is the unit shadow direction.
    #[inline]
    #[must_use]
    pub fn shadow_interval(&self, x: f32, y: f32, dx: f32, dy: f32) -> Option<(f32, f32)> {
        let (lo, hi) = match *self {
            Shape::Box(b) => {
                let (qa, qb) = b.local(x, y);
                let (ea, eb) = (dx * b.ux + dy * b.uy, -dx * b.uy + dy * b.ux);
                let (a0, a1) = slab(qa, ea, b.hx)?;
                let (b0, b1) = slab(qb, eb, b.hy)?;
                (a0.max(b0), a1.min(b1))
            }
            Shape::Blob { cx, cy, r, .. } => disk_interval(x - cx, y - cy, dx, dy, r)?,
            Shape::Capsule { .. } => return None,
        };
        let lo = lo.max(0.0);
        (lo <= hi).then_some((lo, hi))
    }
}

/// Interval of `s` with `|q - s e| <= h`.
#[inline]
fn slab(q: f32, e: f32, h: f32) -> Option<(f32, f32)> {
    if e.abs() < 1e-6 {
        return (q.abs() <= h).then_some((f32::NEG_INFINITY, f32::INFINITY));
    }
    let (s0, s1) = ((q - h) / e, (q + h) / e);
    Some((s0.min(s1), s0.max(s1)))
}

/// Interval of `s` with `|w - s d| <= r` for unit `d`.
#[inline]
fn disk_interval(wx: f32, wy: f32, dx: f32, dy: f32, r: f32) -> Option<(f32, f32)> {
    let b = wx * dx + wy * dy;
    let disc = b * b - (wx * wx + wy * wy) + r * r;
    (disc >= 0.0).then(|| {
        let s = disc.sqrt();
        (b - s, b + s)
    })
}

#[inline]
fn segment_distance2(x: f32, y: f32, ax: f32, ay: f32, bx: f32, by: f32) -> f32 {
    let (vx, vy) = (bx - ax, by - ay);
    let len2 = vx * vx + vy * vy;
    let t = if len2 > 0.0 {
        (((x - ax) * vx + (y - ay) * vy) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let (px, py) = (ax + t * vx - x, ay + t * vy - y);
    px * px + py * py
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn box_membership_bounds_and_rotation() {
        let b = Shape::Box(Obb::rect(0.0, 0.0, 4.0, 2.0));
        assert!(b.contains(3.9, 1.9, 0) && !b.contains(4.1, 1.0, 0));
        let r = b.rotated(2.0, 1.0, 0.0, 1.0); // 90 degrees about the centre
        assert!(r.contains(2.0, 2.9, 0) && !r.contains(3.5, 1.0, 0));
        let [x0, y0, x1, y1] = r.bbox();
        assert!(
            (x0 - 1.0).abs() < 1e-5
                && (y0 + 1.0).abs() < 1e-5
                && (x1 - 3.0).abs() < 1e-5
                && (y1 - 3.0).abs() < 1e-5
        );
    }

    #[test]
    fn shadow_interval_by_hand() {
        // Unit box [0,1]^2, shadow towards +x: a point at x = 3 meets the box 2 m back.
        let b = Shape::Box(Obb::rect(0.0, 0.0, 1.0, 1.0));
        assert_eq!(b.shadow_interval(3.0, 0.5, 1.0, 0.0), Some((2.0, 3.0)));
        assert_eq!(b.shadow_interval(3.0, 1.5, 1.0, 0.0), None);
        assert_eq!(b.shadow_interval(-1.0, 0.5, 1.0, 0.0), None);
        assert_eq!(b.shadow_interval(0.5, 0.5, 1.0, 0.0), Some((0.0, 0.5)));
        let disk = Shape::Blob {
            cx: 0.0,
            cy: 0.0,
            r: 1.0,
            wobble: 0.0,
        };
        let (lo, hi) = disk.shadow_interval(3.0, 0.0, 1.0, 0.0).unwrap();
        assert!((lo - 2.0).abs() < 1e-6 && (hi - 4.0).abs() < 1e-6);
        let cap = Shape::Capsule {
            ax: 0.0,
            ay: 0.0,
            bx: 10.0,
            by: 0.0,
            r: 1.0,
        };
        assert!(cap.contains(5.0, 0.9, 0) && !cap.contains(11.5, 0.0, 0));
    }

    #[test]
    fn blob_outline_stays_within_its_wobble() {
        let blob = Shape::Blob {
            cx: 0.0,
            cy: 0.0,
            r: 5.0,
            wobble: 0.2,
        };
        for i in 0..400 {
            let a = i as f32 * 0.1;
            assert!(blob.contains(3.9 * a.cos(), 3.9 * a.sin(), 9));
            assert!(!blob.contains(6.1 * a.cos(), 6.1 * a.sin(), 9));
        }
    }
}
