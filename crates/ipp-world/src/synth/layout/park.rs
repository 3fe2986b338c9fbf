//! Parks: mown lawns, groves, solitary trees, paths, a pond and a playground.

use super::{Area, Builder};
use crate::synth::scene::{Layer, Material, class};
use crate::synth::shape::Shape;

impl Builder {
    /// Park: mown lawns, groves, solitary trees, paths, a pond, a playground.
    pub(super) fn park(&mut self, r: Area) {
        let stripes = self.chance(0.5);
        self.lawn(r, stripes, Layer::Ground);
        let area = r.width() * r.height();
        let mut keep_out: Vec<(f32, f32, f32)> = Vec::new();
        let drawn = self.chance(0.5) && r.width().min(r.height()) > 60.0;
        // A due pond shrinks to fit a smaller park (at least 5 m of radius, 5 m of lawn around).
        let fits = 0.5 * r.width().min(r.height()) - 5.0;
        let due = self.due.pond && self.in_world(&r) && fits >= 5.0;
        if drawn || due {
            let rad = self.uniform(10.0, 22.0).min(fits);
            let (xs, ys) = (
                (r.x0 + rad + 5.0, r.x1 - rad - 5.0),
                (r.y0 + rad + 5.0, r.y1 - rad - 5.0),
            );
            let (mut x, mut y) = (self.uniform(xs.0, xs.1), self.uniform(ys.0, ys.1));
            if due && !self.world.contains(x, y) {
                // The park's point nearest the world centre: in the world if any is.
                let (cx, cy) = self.world.centre;
                (x, y) = (cx.clamp(xs.0, xs.1), cy.clamp(ys.0, ys.1));
            }
            self.due.pond &= !self.world.contains(x, y);
            let base = self.look.water;
            self.push(
                Shape::Blob {
                    cx: x,
                    cy: y,
                    r: rad,
                    wobble: 0.3,
                },
                class::CLUTTER,
                0.0,
                Layer::Paved,
                Material::Water { base },
            );
            keep_out.push((x, y, rad * 1.4));
        }
        if self.chance(0.4) && r.width().min(r.height()) > 40.0 {
            let (x, y) = (
                self.uniform(r.x0 + 10.0, r.x1 - 26.0),
                self.uniform(r.y0 + 10.0, r.y1 - 22.0),
            );
            let pg = Area {
                x0: x,
                y0: y,
                x1: x + self.uniform(10.0, 16.0),
                y1: y + self.uniform(8.0, 12.0),
            };
            let sand = self.look.sand;
            self.push(
                Shape::Box(pg.obb()),
                class::CLUTTER,
                0.0,
                Layer::Paved,
                Material::Soil { base: sand },
            );
            for _ in 0..self.count(2, 4) {
                let (cx, cy) = (
                    self.uniform(pg.x0 + 1.5, pg.x1 - 1.5),
                    self.uniform(pg.y0 + 1.5, pg.y1 - 1.5),
                );
                let along_x = self.chance(0.5);
                self.clutter_item(cx, cy, along_x);
            }
            keep_out.push((0.5 * (pg.x0 + pg.x1), 0.5 * (pg.y0 + pg.y1), 12.0));
        }
        let paths = self.count(2, 4);
        let base = self.look.pavement[0];
        for _ in 0..paths {
            let on_edge = |b: &mut Self| -> (f32, f32) {
                match b.count(0, 3) {
                    0 => (b.uniform(r.x0, r.x1), r.y0),
                    1 => (b.uniform(r.x0, r.x1), r.y1),
                    2 => (r.x0, b.uniform(r.y0, r.y1)),
                    _ => (r.x1, b.uniform(r.y0, r.y1)),
                }
            };
            let (ax, ay) = on_edge(self);
            let (bx, by) = on_edge(self);
            let rad = self.uniform(1.2, 2.0);
            self.push(
                Shape::Capsule {
                    ax,
                    ay,
                    bx,
                    by,
                    r: rad,
                },
                class::IMPERVIOUS,
                0.0,
                Layer::Paved,
                Material::Soil { base },
            );
        }
        let free = |x: f32, y: f32, keep: &[(f32, f32, f32)]| {
            keep.iter()
                .all(|(kx, ky, kr)| (x - kx).powi(2) + (y - ky).powi(2) > kr * kr)
        };
        let groves = ((area / 3000.0) * self.lay.tree_density).round().max(1.0) as u32;
        for _ in 0..groves {
            let (gx, gy) = (self.uniform(r.x0, r.x1), self.uniform(r.y0, r.y1));
            let spread = self.uniform(8.0, 24.0);
            for _ in 0..self.count(4, 22) {
                let x = gx + spread * (self.uniform(-1.0, 1.0) + self.uniform(-1.0, 1.0));
                let y = gy + spread * (self.uniform(-1.0, 1.0) + self.uniform(-1.0, 1.0));
                if x > r.x0 && x < r.x1 && y > r.y0 && y < r.y1 && free(x, y, &keep_out) {
                    let (rad, h) = (self.uniform(2.5, 6.0), self.uniform(9.0, 22.0));
                    self.tree(x, y, rad, h);
                }
            }
        }
        let solitary = ((area / 2500.0) * self.lay.tree_density) as u32;
        for _ in 0..solitary {
            let (x, y) = (self.uniform(r.x0, r.x1), self.uniform(r.y0, r.y1));
            if free(x, y, &keep_out) {
                let (rad, h) = (self.uniform(3.0, 7.0), self.uniform(10.0, 22.0));
                self.tree(x, y, rad, h);
            }
        }
        if self.chance(0.3) {
            let (x, y) = (
                self.uniform(r.x0 + 10.0, r.x1 - 18.0),
                self.uniform(r.y0 + 10.0, r.y1 - 16.0),
            );
            self.building(
                Area {
                    x0: x,
                    y0: y,
                    x1: x + 8.0,
                    y1: y + 6.0,
                },
                true,
                5.0,
                0.2,
            );
        }
    }
}
