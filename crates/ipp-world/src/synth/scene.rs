//! Scene primitives and their surface materials (procedural textures).

use super::noise::{fbm, hash01, value};
use super::shape::{Obb, Shape};
use super::style::Rgb;

/// Potsdam class indices used by the generator.
pub mod class {
    pub const IMPERVIOUS: u8 = 1;
    pub const BUILDING: u8 = 2;
    pub const LOW_VEGETATION: u8 = 3;
    pub const TREE: u8 = 4;
    pub const CAR: u8 = 5;
    pub const CLUTTER: u8 = 6;
}

/// Drawing order (painter's algorithm): later layers cover earlier ones.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Layer {
    Ground,
    Paved,
    Low,
    Object,
    Building,
    Rooftop,
    Canopy,
}

/// Surface texture of a primitive.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Material {
    /// Lawn; `stripes` adds mowing bands along the primitive's axis.
    Grass {
        base: Rgb,
        dry: Rgb,
        stripes: bool,
    },
    /// Hedges and shrubs (low vegetation with a canopy-like texture).
    Hedge {
        base: Rgb,
    },
    /// Bare soil, sand, gravel heaps.
    Soil {
        base: Rgb,
    },
    /// Asphalt; `centre_line` paints dashed lane markings along the axis.
    Asphalt {
        base: Rgb,
        centre_line: bool,
    },
    /// Paving slabs of side `slab` metres.
    Pavement {
        base: Rgb,
        slab: f32,
    },
    /// Asphalt with parking bays of width 2.6 m along the axis, rows of 5 m.
    Parking {
        base: Rgb,
    },
    /// Pitched tile roof with its ridge along the axis; `hip` slopes the ends too.
    Pitched {
        base: Rgb,
        hip: bool,
    },
    Flat {
        base: Rgb,
    },
    /// Rooftop boxes, chimneys, skylights.
    Fixture {
        base: Rgb,
    },
    Canopy {
        base: Rgb,
    },
    Car {
        base: Rgb,
    },
    Container {
        base: Rgb,
    },
    /// Pallets, material stacks, junk: blocky multi-coloured.
    Stack {
        base: Rgb,
    },
    Water {
        base: Rgb,
    },
}

/// One primitive: shape, label, height above ground (m, for shadows) and texture.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Prim {
    pub shape: Shape,
    pub class: u8,
    pub height: f32,
    pub layer: Layer,
    pub material: Material,
    /// Per-primitive texture seed.
    pub seed: u32,
}

/// Lighting needed by the materials.
#[derive(Debug, Clone, Copy)]
pub struct Light {
    pub towards_sun: [f32; 2],
}

#[inline]
fn scale(c: Rgb, k: f32) -> Rgb {
    [c[0] * k, c[1] * k, c[2] * k]
}

#[inline]
fn add(c: Rgb, d: f32) -> Rgb {
    [c[0] + d, c[1] + d, c[2] + d]
}

#[inline]
fn mix(a: Rgb, b: Rgb, t: f32) -> Rgb {
    [
        a[0] + (b[0] - a[0]) * t,
        a[1] + (b[1] - a[1]) * t,
        a[2] + (b[2] - a[2]) * t,
    ]
}

/// Fine grain on a 0.15 m lattice: sensor noise and surface roughness.
#[inline]
fn grain(x: f32, y: f32, seed: u32) -> f32 {
    hash01((x * 6.67) as i32, (y * 6.67) as i32, seed) - 0.5
}

/// The lawn everywhere nothing else is drawn.
#[inline]
#[must_use]
pub fn grass(base: Rgb, dry: Rgb, x: f32, y: f32, seed: u32) -> Rgb {
    let patches = fbm(x, y, 9.0, seed);
    let dryness = ((value(x, y, 23.0, seed ^ 0x51) - 0.55) * 3.5).clamp(0.0, 0.8);
    let c = mix(base, dry, dryness);
    let tufts = value(x, y, 0.9, seed ^ 0x77) - 0.5;
    add(
        scale(c, 0.84 + 0.3 * patches + 0.14 * tufts),
        14.0 * grain(x, y, seed),
    )
}

impl Prim {
    /// Surface colour at world point `(x, y)` inside the primitive.
    #[inline]
    #[must_use]
    pub fn shade(&self, x: f32, y: f32, light: &Light) -> Rgb {
        let s = self.seed;
        let [lx, ly] = light.towards_sun;
        // Box frame: (u, v) local coordinates, distances to the long/short edges.
        let frame = || match self.shape {
            Shape::Box(b) => {
                let (u, v) = b.local(x, y);
                (u, v, b.hx - u.abs(), b.hy - v.abs(), b)
            }
            // Box textures on other shapes (never built by the layout) get a unit frame.
            _ => (
                0.0,
                0.0,
                1.0,
                1.0,
                Obb::rect(x - 1.0, y - 1.0, x + 1.0, y + 1.0),
            ),
        };
        match self.material {
            Material::Grass { base, dry, stripes } => {
                let c = grass(base, dry, x, y, s);
                if stripes && let Shape::Box(b) = self.shape {
                    let (u, _) = b.local(x, y);
                    let band = ((u / 4.5).floor() as i32).rem_euclid(2);
                    return scale(c, if band == 0 { 1.07 } else { 0.95 });
                }
                c
            }
            Material::Hedge { base } => {
                let n = value(x, y, 0.7, s);
                add(scale(base, 0.78 + 0.4 * n), 10.0 * grain(x, y, s))
            }
            Material::Soil { base } => {
                let n = fbm(x, y, 3.0, s);
                add(scale(base, 0.82 + 0.3 * n), 22.0 * grain(x, y, s))
            }
            Material::Asphalt { base, centre_line } => {
                let (u, v, ..) = frame();
                if centre_line && v.abs() < 0.16 && u.rem_euclid(9.0) < 4.0 {
                    return add([214.0, 214.0, 206.0], 10.0 * grain(x, y, s));
                }
                let patch = if value(x, y, 11.0, s ^ 5) > 0.78 {
                    0.86
                } else {
                    1.0
                };
                let n = fbm(x, y, 5.0, s);
                add(scale(base, patch * (0.9 + 0.18 * n)), 12.0 * grain(x, y, s))
            }
            Material::Pavement { base, slab } => {
                let (u, v, ..) = frame();
                let k = hash01((u / slab).floor() as i32, (v / slab).floor() as i32, s);
                let dirt = fbm(x, y, 6.0, s ^ 9);
                add(
                    scale(base, (0.9 + 0.12 * k) * (0.88 + 0.16 * dirt)),
                    10.0 * grain(x, y, s),
                )
            }
            Material::Parking { base } => {
                let (u, v, du, dv, b) = frame();
                let row = (v + b.hy).rem_euclid(16.0);
                let bay_line = (u + b.hx).rem_euclid(2.6) < 0.14 && row < 10.0;
                if (bay_line || (row - 10.0).abs() < 0.08 || row < 0.08) && du > 0.3 && dv > 0.3 {
                    return add([206.0, 206.0, 198.0], 10.0 * grain(x, y, s));
                }
                let n = fbm(x, y, 6.0, s);
                add(scale(base, 0.92 + 0.14 * n), 12.0 * grain(x, y, s))
            }
            Material::Pitched { base, hip } => {
                let (u, v, du, dv, b) = frame();
                // Outward horizontal normal of the roof face under the point.
                let (na, nb) = if hip && du < dv {
                    (u.signum(), 0.0)
                } else {
                    (0.0, v.signum())
                };
                let (nx, ny) = (na * b.ux - nb * b.uy, na * b.uy + nb * b.ux);
                let lit = 1.0 + 0.3 * (nx * lx + ny * ly);
                let eave = if hip && du < dv { du } else { dv };
                let row = (eave / 0.42).fract();
                let course = if row < 0.22 { 0.86 } else { 1.0 };
                let tile = 0.93 + 0.14 * hash01((u / 0.3).floor() as i32, (eave / 0.42) as i32, s);
                let weather = 0.85 + 0.25 * fbm(x, y, 3.5, s ^ 3);
                let ridge = if v.abs() < 0.22 && (!hip || du > dv) {
                    0.78
                } else {
                    1.0
                };
                let gutter = if dv < 0.18 || du < 0.18 { 0.7 } else { 1.0 };
                add(
                    scale(base, lit * course * tile * weather * ridge * gutter),
                    8.0 * grain(x, y, s),
                )
            }
            Material::Flat { base } => {
                let (.., du, dv, _) = frame();
                let edge = du.min(dv);
                let rim = if edge < 0.45 {
                    1.18
                } else if edge < 0.8 {
                    0.84
                } else {
                    1.0
                };
                let stain = if value(x, y, 14.0, s ^ 7) > 0.72 {
                    0.9
                } else {
                    1.0
                };
                let n = fbm(x, y, 6.0, s);
                add(
                    scale(base, rim * stain * (0.9 + 0.18 * n)),
                    16.0 * grain(x, y, s),
                )
            }
            Material::Fixture { base } => {
                let (.., du, dv, _) = frame();
                let edge = if du.min(dv) < 0.15 { 0.72 } else { 1.0 };
                add(scale(base, edge), 8.0 * grain(x, y, s))
            }
            Material::Canopy { base } => {
                let (cx, cy, r) = match self.shape {
                    Shape::Blob { cx, cy, r, .. } => (cx, cy, r),
                    _ => (x, y, 1.0),
                };
                let (wx, wy) = ((x - cx) / r, (y - cy) / r);
                let dome = 0.92 + 0.34 * (wx * lx + wy * ly) - 0.18 * (wx * wx + wy * wy);
                let clumps = 0.6 * value(x, y, 1.3, s) + 0.4 * value(x, y, 0.55, s ^ 1);
                let gaps = if clumps < 0.32 { 0.62 } else { 1.0 };
                add(
                    scale(base, dome * gaps * (0.62 + 0.8 * clumps)),
                    10.0 * grain(x, y, s),
                )
            }
            Material::Car { base } => {
                let (u, v, du, dv, b) = frame();
                let t = u / b.hx;
                let glass = (0.12..0.48).contains(&t) || (-0.78..-0.55).contains(&t);
                let c = if glass && v.abs() < 0.82 * b.hy {
                    [34.0, 38.0, 46.0]
                } else if (-0.55..0.12).contains(&t) && v.abs() < 0.8 * b.hy {
                    scale(base, 1.06)
                } else {
                    scale(base, 0.96 + 0.1 * (v / b.hy) * ly.signum())
                };
                let outline = if du < 0.1 || dv < 0.1 { 0.55 } else { 1.0 };
                add(scale(c, outline), 6.0 * grain(x, y, s))
            }
            Material::Container { base } => {
                let (u, _, du, dv, _) = frame();
                let rib = if (u / 0.32).fract().abs() < 0.5 {
                    0.88
                } else {
                    1.0
                };
                let edge = if du.min(dv) < 0.12 { 0.7 } else { 1.0 };
                add(scale(base, rib * edge), 8.0 * grain(x, y, s))
            }
            Material::Stack { base } => {
                let (u, v, ..) = frame();
                let k = hash01((u / 0.7).floor() as i32, (v / 0.7).floor() as i32, s);
                let c = mix(base, [170.0, 160.0, 140.0], k * 0.6);
                add(scale(c, 0.7 + 0.5 * k), 14.0 * grain(x, y, s))
            }
            Material::Water { base } => {
                let n = value(x, y, 5.0, s);
                add(scale(base, 0.9 + 0.2 * n), 4.0 * grain(x, y, s))
            }
        }
    }
}
