//! Building sites: bare soil with heaps, containers, material stacks and a
//! half-built shell.

use super::{Area, Builder};
use crate::synth::scene::{Layer, Material, class};
use crate::synth::shape::Shape;
use crate::synth::style::District;

impl Builder {
    /// A building site in the block `r` of district `kind`: at most
    /// [`SITE_MAX_SIDE`](super::SITE_MAX_SIDE)
    /// on each side, in the block's corner nearest the world centre (a block at the
    /// world's edge keeps its site in the world); the strips beside it are built up
    /// as the district.
    pub(super) fn construction(&mut self, r: Area, kind: District) {
        let (cx, cy) = self.world.centre;
        let side = self.site_max_side();
        let (site, rest) = if r.width() > side + 20.0 {
            let (s, t) = cut(r.x0, r.x1, side, cx);
            (
                Area {
                    x0: s.0,
                    x1: s.1,
                    ..r
                },
                Area {
                    x0: t.0,
                    x1: t.1,
                    ..r
                },
            )
        } else if r.height() > side + 20.0 {
            let (s, t) = cut(r.y0, r.y1, side, cy);
            (
                Area {
                    y0: s.0,
                    y1: s.1,
                    ..r
                },
                Area {
                    y0: t.0,
                    y1: t.1,
                    ..r
                },
            )
        } else {
            return self.site(r);
        };
        self.district_block(rest, kind);
        self.construction(site, kind);
    }

    /// Building site: bare soil with heaps, containers, material stacks and a
    /// half-built concrete shell. A dense patch of clutter.
    fn site(&mut self, r: Area) {
        self.due.site &= !self.in_world(&r);
        let site = r.shrink(1.0);
        let soil = self.look.soil;
        self.push(
            Shape::Box(site.obb_long()),
            class::CLUTTER,
            0.0,
            Layer::Paved,
            Material::Soil { base: soil },
        );
        if site.width() > 30.0 && site.height() > 30.0 && self.chance(0.6) {
            let shell = Area {
                x0: site.x0 + 0.25 * site.width(),
                y0: site.y0 + 0.25 * site.height(),
                x1: site.x1 - 0.3 * site.width(),
                y1: site.y1 - 0.3 * site.height(),
            };
            let base = [150.0, 150.0, 148.0];
            self.push(
                Shape::Box(shell.obb_long()),
                class::BUILDING,
                6.0,
                Layer::Building,
                Material::Flat { base },
            );
        }
        for _ in 0..self.count(1, 3) {
            let (x, y) = (
                self.uniform(site.x0 + 4.0, site.x1 - 4.0),
                self.uniform(site.y0 + 4.0, site.y1 - 4.0),
            );
            let rad = self.uniform(2.0, 5.0);
            let base = self.look.sand;
            self.push(
                Shape::Blob {
                    cx: x,
                    cy: y,
                    r: rad,
                    wobble: 0.35,
                },
                class::CLUTTER,
                1.2,
                Layer::Object,
                Material::Soil { base },
            );
        }
        let n = ((site.width() * site.height() / 150.0) as u32).clamp(3, 40);
        for _ in 0..n {
            let (x, y) = (
                self.uniform(site.x0 + 2.0, site.x1 - 2.0),
                self.uniform(site.y0 + 2.0, site.y1 - 2.0),
            );
            let along_x = self.chance(0.5);
            self.clutter_item(x, y, along_x);
        }
    }
}

/// The `side` metres of the span `[lo, hi]` nearest `centre`, and the rest of it beyond a
/// 1 m gap.
fn cut(lo: f32, hi: f32, side: f32, centre: f32) -> ((f32, f32), (f32, f32)) {
    if 0.5 * (lo + hi) > centre {
        ((lo, lo + side), (lo + side + 1.0, hi))
    } else {
        ((hi - side, hi), (lo, hi - side - 1.0))
    }
}
