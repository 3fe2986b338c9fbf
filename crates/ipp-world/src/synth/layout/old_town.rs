//! Old town blocks: terraced houses around courtyards.

use super::{Area, Builder};
use crate::synth::scene::Layer;

impl Builder {
    /// Perimeter block: terraced houses along the streets around a courtyard.
    pub(super) fn old_town(&mut self, r: Area) {
        let paved = self.chance(0.6);
        if paved {
            self.pavement(r, 0.45);
        }
        let d = self.uniform(9.0, 13.0);
        if r.width() < 2.0 * d + 8.0 || r.height() < 2.0 * d + 8.0 {
            let h = self.uniform(10.0, 16.0);
            self.building(r, r.width() >= r.height(), h, 0.3);
            return;
        }
        self.terrace(Area { y1: r.y0 + d, ..r }, true, true);
        self.terrace(Area { y0: r.y1 - d, ..r }, true, false);
        self.terrace(
            Area {
                x1: r.x0 + d,
                y0: r.y0 + d,
                y1: r.y1 - d,
                ..r
            },
            false,
            true,
        );
        self.terrace(
            Area {
                x0: r.x1 - d,
                y0: r.y0 + d,
                y1: r.y1 - d,
                ..r
            },
            false,
            false,
        );
        let inner = r.shrink(d + 0.5);
        if paved && self.chance(0.5) {
            let (x0, y0) = (
                self.uniform(inner.x0, inner.x1 - 4.0),
                self.uniform(inner.y0, inner.y1 - 4.0),
            );
            let lawn = Area {
                x0,
                y0,
                x1: (x0 + self.uniform(6.0, 20.0)).min(inner.x1),
                y1: (y0 + self.uniform(6.0, 20.0)).min(inner.y1),
            };
            self.lawn(lawn, false, Layer::Low);
        }
        let trees = (self.count(0, 5) as f32 * self.lay.tree_density).round() as u32;
        for _ in 0..trees {
            let (x, y) = (
                self.uniform(inner.x0, inner.x1),
                self.uniform(inner.y0, inner.y1),
            );
            let (rad, h) = (self.uniform(2.5, 5.5), self.uniform(8.0, 15.0));
            self.tree(x, y, rad, h);
        }
        for _ in 0..self.count(0, 2) {
            let (x, y) = (
                self.uniform(inner.x0 + 2.0, inner.x1 - 6.0),
                self.uniform(inner.y0 + 2.0, inner.y1 - 5.0),
            );
            let shed = Area {
                x0: x,
                y0: y,
                x1: x + self.uniform(3.0, 6.0),
                y1: y + self.uniform(3.0, 4.5),
            };
            self.building(shed, true, 3.0, 0.8);
        }
        if paved {
            for _ in 0..self.count(0, 3) {
                let (x, y) = (
                    self.uniform(inner.x0 + 3.0, inner.x1 - 3.0),
                    self.uniform(inner.y0 + 3.0, inner.y1 - 3.0),
                );
                let along_x = self.chance(0.5);
                self.car(
                    x,
                    y,
                    if along_x { 1.0 } else { 0.0 },
                    if along_x { 0.0 } else { 1.0 },
                );
            }
        }
        for _ in 0..self.count(1, 6) {
            let (x, y) = (
                self.uniform(inner.x0 + 1.0, inner.x1 - 1.0),
                self.uniform(inner.y0 + 1.0, inner.y1 - 1.0),
            );
            let along_x = self.chance(0.5);
            self.clutter_item(x, y, along_x);
        }
    }

    /// A row of attached houses filling strip `s` along x (`along_x`) or y.
    pub(super) fn terrace(&mut self, s: Area, along_x: bool, street_low: bool) {
        let (a0, a1) = if along_x { (s.x0, s.x1) } else { (s.y0, s.y1) };
        let depth = if along_x { s.height() } else { s.width() };
        let mut t = a0;
        while t < a1 - 0.5 {
            let mut l = self.uniform(7.0, 20.0).min(a1 - t);
            if a1 - t - l < 5.0 {
                l = a1 - t;
            }
            if !self.chance(0.06) {
                let d = depth * self.uniform(0.8, 1.0);
                let piece = match (along_x, street_low) {
                    (true, true) => Area {
                        x0: t,
                        x1: t + l,
                        y1: s.y0 + d,
                        ..s
                    },
                    (true, false) => Area {
                        x0: t,
                        x1: t + l,
                        y0: s.y1 - d,
                        ..s
                    },
                    (false, true) => Area {
                        y0: t,
                        y1: t + l,
                        x1: s.x0 + d,
                        ..s
                    },
                    (false, false) => Area {
                        y0: t,
                        y1: t + l,
                        x0: s.x1 - d,
                        ..s
                    },
                };
                let h = self.uniform(11.0, 18.0);
                self.building(piece, along_x, h, 0.15);
            }
            t += l;
        }
    }
}
