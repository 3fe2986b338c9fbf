//! Suburb blocks: detached houses on garden lots with drives, terraces, trees and
//! hedges.

use super::{Area, Builder};
use crate::synth::scene::{Layer, Material, class};
use crate::synth::shape::Shape;

impl Builder {
    /// Detached houses with gardens, two rows back to back when deep enough.
    pub(super) fn suburb(&mut self, r: Area) {
        let along_x = r.width() >= r.height();
        let depth = if along_x { r.height() } else { r.width() };
        let rows: Vec<(Area, bool)> = if depth >= 44.0 {
            if along_x {
                let m = 0.5 * (r.y0 + r.y1);
                vec![(Area { y1: m, ..r }, true), (Area { y0: m, ..r }, false)]
            } else {
                let m = 0.5 * (r.x0 + r.x1);
                vec![(Area { x1: m, ..r }, true), (Area { x0: m, ..r }, false)]
            }
        } else {
            vec![(r, true)]
        };
        for (row, street_low) in rows {
            let (a0, a1) = if along_x {
                (row.x0, row.x1)
            } else {
                (row.y0, row.y1)
            };
            let mut t = a0;
            while t < a1 - 8.0 {
                let mut l = self.uniform(16.0, 26.0);
                if a1 - t - l < 12.0 {
                    l = a1 - t;
                }
                let lot = if along_x {
                    Area {
                        x0: t,
                        x1: t + l,
                        ..row
                    }
                } else {
                    Area {
                        y0: t,
                        y1: t + l,
                        ..row
                    }
                };
                self.lot(lot, along_x, street_low);
                t += l;
            }
        }
    }

    /// One garden lot: house, driveway, terrace, trees, hedges, garden clutter.
    pub(super) fn lot(&mut self, l: Area, along_x: bool, street_low: bool) {
        let (len, depth) = if along_x {
            (l.width(), l.height())
        } else {
            (l.height(), l.width())
        };
        // Lot frame: `a` along the street from the lot's start, `d` from the street inwards.
        let rect = |a0: f32, d0: f32, a1: f32, d1: f32| -> Area {
            let (p0, p1) = if street_low { (d0, d1) } else { (-d1, -d0) };
            if along_x {
                let base = if street_low { l.y0 } else { l.y1 };
                Area {
                    x0: l.x0 + a0,
                    x1: l.x0 + a1,
                    y0: base + p0,
                    y1: base + p1,
                }
            } else {
                let base = if street_low { l.x0 } else { l.x1 };
                Area {
                    y0: l.y0 + a0,
                    y1: l.y0 + a1,
                    x0: base + p0,
                    x1: base + p1,
                }
            }
        };
        let point = |a: f32, d: f32| {
            let r = rect(a, d, a, d);
            (r.x0, r.y0)
        };
        if len < 8.0 || depth < 14.0 {
            return;
        }
        let hw = self.uniform(8.0, 12.5).min(len - 4.0);
        let hd = self.uniform(8.0, 11.0).min(0.5 * depth);
        let setback = self.uniform(4.0, 7.5).min(depth - hd - 3.0).max(1.0);
        let a0 = (0.5 * (len - hw) + self.uniform(-2.5, 2.5)).clamp(1.5, (len - hw - 1.5).max(1.5));
        let house = rect(a0, setback, a0 + hw, setback + hd);
        let ridge_along_street = hw >= hd;
        let height = self.uniform(7.0, 10.0);
        self.building(house, ridge_along_street == along_x, height, 0.08);
        // Driveway beside the house, maybe with a car and a garage.
        let room_left = a0;
        let room_right = len - a0 - hw;
        let drive_a = if room_left >= 3.6 {
            Some(a0 - 3.3)
        } else if room_right >= 3.6 {
            Some(a0 + hw + 0.3)
        } else {
            None
        };
        if let Some(da) = drive_a {
            let end = setback + hd * 0.8;
            self.pavement(rect(da, 0.0, da + 3.0, end), 0.3);
            if self.chance(0.5 * self.lay.car_density) {
                let (x, y) = point(da + 1.5, self.uniform(2.6, (end - 2.6).max(2.7)));
                let (ux, uy) = if along_x { (0.0, 1.0) } else { (1.0, 0.0) };
                self.car(x, y, ux, uy);
            }
            if self.chance(0.25) && depth > end + 7.0 {
                self.building(rect(da, end, da + 3.2, end + 6.0), !along_x, 3.0, 1.0);
            }
        }
        if self.chance(0.6) && depth > setback + hd + 4.0 {
            let td = self.uniform(2.5, 4.0);
            self.pavement(
                rect(
                    a0 + 0.2 * hw,
                    setback + hd,
                    a0 + 0.8 * hw,
                    setback + hd + td,
                ),
                0.5,
            );
        }
        let back0 = setback + hd + 2.0;
        let trees = (self.count(1, 4) as f32 * self.lay.tree_density).round() as u32;
        for _ in 0..trees {
            if back0 >= depth - 1.0 {
                break;
            }
            let (x, y) = point(
                self.uniform(1.0, len - 1.0),
                self.uniform(back0, depth - 1.0),
            );
            let (rad, h) = (self.uniform(2.0, 5.0), self.uniform(6.0, 14.0));
            self.tree(x, y, rad, h);
        }
        if self.chance(0.25 * self.lay.tree_density) {
            let (x, y) = point(
                self.uniform(1.0, len - 1.0),
                self.uniform(1.0, setback.max(1.5)),
            );
            let rad = self.uniform(1.8, 3.5);
            self.tree(x, y, rad, 7.0);
        }
        let hedge = self.look.hedge;
        if self.chance(0.35) {
            let w = self.uniform(0.8, 1.3);
            self.push(
                Shape::Box(rect(0.0, 0.0, w, depth).obb_long()),
                class::LOW_VEGETATION,
                1.6,
                Layer::Low,
                Material::Hedge { base: hedge },
            );
        }
        if self.chance(0.25) {
            let w = self.uniform(0.8, 1.2);
            self.push(
                Shape::Box(rect(0.0, 0.2, len, 0.2 + w).obb_long()),
                class::LOW_VEGETATION,
                1.4,
                Layer::Low,
                Material::Hedge { base: hedge },
            );
        }
        if self.chance(0.5) && back0 + 4.0 < depth {
            let (x, y) = point(
                self.uniform(2.0, len - 2.0),
                self.uniform(back0, depth - 2.0),
            );
            match self.count(0, 3) {
                0 => {
                    let base = self.look.water;
                    let r = Area {
                        x0: x - 1.6,
                        y0: y - 2.8,
                        x1: x + 1.6,
                        y1: y + 2.8,
                    };
                    self.push(
                        Shape::Box(r.obb()),
                        class::CLUTTER,
                        0.0,
                        Layer::Object,
                        Material::Water {
                            base: [base[0] + 30.0, base[1] + 90.0, base[2] + 120.0],
                        },
                    );
                }
                1 => self.building(
                    Area {
                        x0: x - 1.3,
                        y0: y - 1.5,
                        x1: x + 1.3,
                        y1: y + 1.5,
                    },
                    true,
                    2.4,
                    0.5,
                ),
                2 => self.push(
                    Shape::Blob {
                        cx: x,
                        cy: y,
                        r: 1.7,
                        wobble: 0.0,
                    },
                    class::CLUTTER,
                    1.0,
                    Layer::Object,
                    Material::Soil {
                        base: [44.0, 48.0, 46.0],
                    },
                ),
                _ => self.clutter_item(x, y, along_x),
            }
        }
    }
}
