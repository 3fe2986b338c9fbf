//! Building sites: bare soil with heaps, containers, material stacks and a
//! half-built shell.

use super::{Area, Builder};
use crate::synth::scene::{Layer, Material, class};
use crate::synth::shape::Shape;

impl Builder {
    /// Building site: bare soil with heaps, containers, material stacks and a
    /// half-built concrete shell. A dense patch of clutter.
    pub(super) fn construction(&mut self, r: Area) {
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
