//! Single objects of the town: pavement, asphalt, lawns, trees, cars, clutter and
//! buildings with their rooftop fixtures.

use super::{Area, Builder};
use crate::synth::scene::{Layer, Material, class};
use crate::synth::shape::{Obb, Shape};

impl Builder {
    pub(super) fn pavement(&mut self, r: Area, slab: f32) {
        let base = self.uniform_colour(&self.look.pavement.clone());
        self.push(
            Shape::Box(r.obb_long()),
            class::IMPERVIOUS,
            0.0,
            Layer::Paved,
            Material::Pavement { base, slab },
        );
    }

    pub(super) fn asphalt(&mut self, obb: Obb, centre_line: bool) {
        let base = self.colour(&[(self.look.asphalt, 1.0)]);
        self.push(
            Shape::Box(obb),
            class::IMPERVIOUS,
            0.0,
            Layer::Paved,
            Material::Asphalt { base, centre_line },
        );
    }

    pub(super) fn lawn(&mut self, r: Area, stripes: bool, layer: Layer) {
        let (base, dry) = (self.look.grass, self.look.dry_grass);
        self.push(
            Shape::Box(r.obb_long()),
            class::LOW_VEGETATION,
            0.0,
            layer,
            Material::Grass { base, dry, stripes },
        );
    }

    pub(super) fn tree(&mut self, x: f32, y: f32, r: f32, h: f32) {
        let base = self.uniform_colour(&self.look.trees.clone());
        let wobble = self.uniform(0.12, 0.24);
        self.push(
            Shape::Blob {
                cx: x,
                cy: y,
                r,
                wobble,
            },
            class::TREE,
            h,
            Layer::Canopy,
            Material::Canopy { base },
        );
    }

    pub(super) fn car(&mut self, x: f32, y: f32, ux: f32, uy: f32) {
        let base = self.colour(&self.look.cars.clone());
        let (hl, hw) = (self.uniform(2.1, 2.45), self.uniform(0.87, 0.98));
        let flip = if self.chance(0.5) { -1.0 } else { 1.0 };
        let obb = Obb::along(x, y, ux * flip, uy * flip, hl, hw);
        self.push(
            Shape::Box(obb),
            class::CAR,
            1.5,
            Layer::Object,
            Material::Car { base },
        );
    }

    pub(super) fn clutter_item(&mut self, x: f32, y: f32, along_x: bool) {
        let (ux, uy) = if along_x { (1.0, 0.0) } else { (0.0, 1.0) };
        let (material, hx, hy, h) = match self.count(0, 2) {
            0 => {
                let base = self.uniform_colour(&self.look.containers.clone());
                (Material::Container { base }, 3.05, 1.22, 2.6)
            }
            1 => {
                let base = self.uniform_colour(&self.look.containers.clone());
                (
                    Material::Stack { base },
                    self.uniform(0.6, 2.0),
                    self.uniform(0.5, 1.5),
                    1.2,
                )
            }
            _ => (
                Material::Stack {
                    base: [90.0, 96.0, 92.0],
                },
                0.45,
                0.4,
                1.1,
            ),
        };
        self.push(
            Shape::Box(Obb::along(x, y, ux, uy, hx, hy)),
            class::CLUTTER,
            h,
            Layer::Object,
            material,
        );
    }

    /// A building on `r`; `ridge_x` puts a pitched roof's ridge along x.
    pub(super) fn building(&mut self, r: Area, ridge_x: bool, height: f32, flat_p: f32) {
        let obb = if ridge_x == (r.width() >= r.height()) {
            r.obb_long()
        } else {
            let o = r.obb_long();
            Obb::along(o.cx, o.cy, -o.uy, o.ux, o.hy, o.hx)
        };
        let flat = self.chance(flat_p);
        let material = if flat {
            Material::Flat {
                base: self.colour(&self.look.flat.clone()),
            }
        } else {
            Material::Pitched {
                base: self.colour(&self.look.gable.clone()),
                hip: self.chance(0.3),
            }
        };
        self.push(
            Shape::Box(obb),
            class::BUILDING,
            height,
            Layer::Building,
            material,
        );
        // Chimneys, skylights and rooftop boxes.
        let n = if flat {
            self.count(0, 3)
        } else {
            self.count(0, 2)
        };
        for _ in 0..n {
            if r.width() < 4.0 || r.height() < 4.0 {
                break;
            }
            let x = self.uniform(r.x0 + 1.5, r.x1 - 1.5);
            let y = self.uniform(r.y0 + 1.5, r.y1 - 1.5);
            let (base, hx, hy, dh) = if flat {
                (
                    [178.0, 178.0, 174.0],
                    self.uniform(0.6, 1.6),
                    self.uniform(0.6, 1.2),
                    1.2,
                )
            } else if self.chance(0.5) {
                ([52.0, 60.0, 74.0], 0.5, 0.65, 0.1)
            } else {
                ([96.0, 70.0, 62.0], 0.4, 0.4, 1.2)
            };
            self.push(
                Shape::Box(Obb::along(x, y, 1.0, 0.0, hx, hy)),
                class::BUILDING,
                height + dh,
                Layer::Rooftop,
                Material::Fixture { base },
            );
        }
    }
}
