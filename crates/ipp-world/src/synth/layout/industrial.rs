//! Industrial blocks: parcels with flat-roofed warehouses, parking lots full of cars
//! and storage yards.

use super::{Area, Builder};
use crate::synth::scene::{Layer, Material, class};
use crate::synth::shape::{Obb, Shape};

impl Builder {
    /// Warehouses with flat roofs, parking lots full of cars, storage yards.
    pub(super) fn industrial(&mut self, r: Area) {
        if self.chance(0.5) {
            self.pavement(r, 3.0);
        } else {
            self.asphalt(r.obb_long(), false);
        }
        let mut parcels = Vec::new();
        self.split(r, 50.0, 120.0, &mut parcels);
        for p in parcels {
            let p = p.shrink(1.5);
            if p.width() < 20.0 || p.height() < 20.0 {
                continue;
            }
            if self.chance(0.4) {
                let strip = if self.chance(0.5) {
                    Area {
                        y1: p.y0 + 3.0,
                        ..p
                    }
                } else {
                    Area {
                        x1: p.x0 + 3.0,
                        ..p
                    }
                };
                self.lawn(strip, false, Layer::Low);
            }
            let (hw, hh) = (
                p.width() * self.uniform(0.45, 0.72),
                p.height() * self.uniform(0.45, 0.72),
            );
            let right = self.chance(0.5);
            let bottom = self.chance(0.5);
            let hx0 = if right { p.x1 - hw - 3.0 } else { p.x0 + 3.0 };
            let hy0 = if bottom { p.y1 - hh - 3.0 } else { p.y0 + 3.0 };
            let hall = Area {
                x0: hx0,
                y0: hy0,
                x1: hx0 + hw,
                y1: hy0 + hh,
            };
            let height = self.uniform(7.0, 14.0);
            let base = self.colour(&self.look.flat.clone());
            self.push(
                Shape::Box(hall.obb_long()),
                class::BUILDING,
                height,
                Layer::Building,
                Material::Flat { base },
            );
            let units = ((hw * hh / 300.0) as u32).clamp(1, 12);
            for _ in 0..self.count(1, units) {
                let (x, y) = (
                    self.uniform(hall.x0 + 2.5, hall.x1 - 2.5),
                    self.uniform(hall.y0 + 2.5, hall.y1 - 2.5),
                );
                let (hx, hy) = (self.uniform(0.8, 2.0), self.uniform(0.8, 1.5));
                let dark = self.chance(0.3);
                let base = if dark {
                    [72.0, 72.0, 76.0]
                } else {
                    [192.0, 192.0, 188.0]
                };
                self.push(
                    Shape::Box(Obb::along(x, y, 1.0, 0.0, hx, hy)),
                    class::BUILDING,
                    height + 1.5,
                    Layer::Rooftop,
                    Material::Fixture { base },
                );
            }
            if self.chance(0.4) {
                let mut y = hall.y0 + 4.0;
                while y < hall.y1 - 4.0 {
                    let strip = Area {
                        x0: hall.x0 + 0.1 * hw,
                        x1: hall.x1 - 0.1 * hw,
                        y0: y,
                        y1: y + 1.4,
                    };
                    self.push(
                        Shape::Box(strip.obb()),
                        class::BUILDING,
                        height + 0.3,
                        Layer::Rooftop,
                        Material::Fixture {
                            base: [58.0, 70.0, 86.0],
                        },
                    );
                    y += 7.0;
                }
            }
            // The two strips left beside the hall: parking and storage.
            let side = if right {
                Area {
                    x1: hall.x0 - 1.0,
                    ..p
                }
            } else {
                Area {
                    x0: hall.x1 + 1.0,
                    ..p
                }
            };
            let end = if bottom {
                Area {
                    x0: hall.x0,
                    x1: hall.x1,
                    y1: hall.y0 - 1.0,
                    ..p
                }
            } else {
                Area {
                    x0: hall.x0,
                    x1: hall.x1,
                    y0: hall.y1 + 1.0,
                    ..p
                }
            };
            let (park, store) = if side.width() * side.height() >= end.width() * end.height() {
                (side, end)
            } else {
                (end, side)
            };
            if park.width().min(park.height()) >= 12.0 {
                self.parking(park.shrink(1.0));
            }
            if store.width().min(store.height()) >= 8.0 {
                let drawn = self.chance(0.8);
                let due = self.due.yard && self.in_world(&store);
                if drawn || due {
                    self.due.yard &= !self.in_world(&store);
                    self.storage(store.shrink(1.0));
                } else {
                    self.lawn(store.shrink(0.5), false, Layer::Low);
                    let n = (self.count(0, 3) as f32 * self.lay.tree_density) as u32;
                    for _ in 0..n {
                        let (x, y) = (
                            self.uniform(store.x0, store.x1),
                            self.uniform(store.y0, store.y1),
                        );
                        let (rad, h) = (self.uniform(2.5, 4.5), self.uniform(8.0, 14.0));
                        self.tree(x, y, rad, h);
                    }
                }
            }
        }
    }

    /// Recursive cut of `r` into parcels no longer than `max` (and not below `min`).
    pub(super) fn split(&mut self, r: Area, min: f32, max: f32, out: &mut Vec<Area>) {
        if r.width().max(r.height()) <= max || r.width().max(r.height()) < 2.0 * min {
            out.push(r);
            return;
        }
        let t = self.uniform(0.4, 0.6);
        if r.width() >= r.height() {
            let x = r.x0 + t * r.width();
            self.split(Area { x1: x, ..r }, min, max, out);
            self.split(Area { x0: x, ..r }, min, max, out);
        } else {
            let y = r.y0 + t * r.height();
            self.split(Area { y1: y, ..r }, min, max, out);
            self.split(Area { y0: y, ..r }, min, max, out);
        }
    }

    /// Parking lot with bays 2.6 m wide in rows of 5 m, 6 m aisles, mostly full.
    pub(super) fn parking(&mut self, r: Area) {
        let base = self.colour(&[(self.look.asphalt, 1.0)]);
        let lot = r.obb_long();
        self.push(
            Shape::Box(lot),
            class::IMPERVIOUS,
            0.0,
            Layer::Paved,
            Material::Parking { base },
        );
        let occupancy = (self.uniform(0.5, 0.9) * self.lay.car_density).min(0.97);
        let (ux, uy) = (lot.ux, lot.uy);
        let (vx, vy) = (-uy, ux);
        let bays = (2.0 * lot.hx / 2.6).floor() as i32;
        let mut row = 0.0;
        while row + 5.0 <= 2.0 * lot.hy {
            for half in [2.5f32, 7.5] {
                if row + half + 2.5 > 2.0 * lot.hy {
                    continue;
                }
                for k in 0..bays {
                    if self.chance(occupancy) {
                        let u = -lot.hx + (k as f32 + 0.5) * 2.6 + self.uniform(-0.15, 0.15);
                        let v = -lot.hy + row + half + self.uniform(-0.2, 0.2);
                        self.car(lot.cx + u * ux + v * vx, lot.cy + u * uy + v * vy, vx, vy);
                    }
                }
            }
            row += 16.0;
        }
    }

    /// Storage yard: rows of containers, material stacks, soil heaps.
    pub(super) fn storage(&mut self, r: Area) {
        if self.chance(0.35) {
            let (x, y) = (self.uniform(r.x0, r.x1), self.uniform(r.y0, r.y1));
            let rad = self.uniform(3.0, 7.0).min(0.5 * r.width().min(r.height()));
            let base = self.look.soil;
            self.push(
                Shape::Blob {
                    cx: x,
                    cy: y,
                    r: rad,
                    wobble: 0.3,
                },
                class::CLUTTER,
                1.5,
                Layer::Object,
                Material::Soil { base },
            );
        }
        let along_x = r.width() >= r.height();
        let (step_a, step_b) = (6.8, 3.2);
        let (la, lb) = if along_x {
            (r.width(), r.height())
        } else {
            (r.height(), r.width())
        };
        let fill = self.uniform(0.3, 0.8);
        let mut b = 1.5;
        while b < lb - 1.5 {
            let mut a = 3.5;
            while a < la - 3.5 {
                if self.chance(fill) {
                    let (x, y) = if along_x {
                        (r.x0 + a, r.y0 + b)
                    } else {
                        (r.x0 + b, r.y0 + a)
                    };
                    self.clutter_item(x, y, along_x);
                }
                a += step_a;
            }
            b += step_b;
        }
    }
}
