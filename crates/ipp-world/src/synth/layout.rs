//! Procedural town layout: a main road grid cutting the world into districts,
//! districts cut into blocks by streets, blocks filled by district style.

use super::scene::{Layer, Material, Prim, class};
use super::shape::{Obb, Shape};
use super::style::{DISTRICTS, District, LayoutParams, Look, Rgb};
use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Axis-aligned rectangle in metres.
#[derive(Debug, Clone, Copy, PartialEq)]
struct R {
    x0: f32,
    y0: f32,
    x1: f32,
    y1: f32,
}

impl R {
    fn w(&self) -> f32 {
        self.x1 - self.x0
    }
    fn h(&self) -> f32 {
        self.y1 - self.y0
    }
    fn shrink(&self, m: f32) -> R {
        R {
            x0: self.x0 + m,
            y0: self.y0 + m,
            x1: self.x1 - m,
            y1: self.y1 - m,
        }
    }
    fn obb(&self) -> Obb {
        Obb::rect(self.x0, self.y0, self.x1, self.y1)
    }
    /// The box with its length axis along the longer side.
    fn obb_long(&self) -> Obb {
        if self.w() >= self.h() {
            self.obb()
        } else {
            Obb::along(
                0.5 * (self.x0 + self.x1),
                0.5 * (self.y0 + self.y1),
                0.0,
                1.0,
                0.5 * self.h(),
                0.5 * self.w(),
            )
        }
    }
}

/// Centre line of an axis-parallel road: at `c` across, from `a` to `b` along it.
#[derive(Debug, Clone, Copy)]
struct Road {
    vertical: bool,
    c: f32,
    a: f32,
    b: f32,
    /// Asphalt width, metres.
    width: f32,
}

struct Builder {
    rng: ChaCha8Rng,
    look: Look,
    lay: LayoutParams,
    prims: Vec<Prim>,
}

/// Lays out the whole town for a `width x height` metre world and returns its
/// primitives in drawing order, culled to the world.
pub fn build(seed: u64, look: Look, lay: LayoutParams, width: f32, height: f32) -> Vec<Prim> {
    let mut b = Builder {
        rng: ChaCha8Rng::seed_from_u64(seed),
        look,
        lay,
        prims: Vec::new(),
    };
    let (lo, hi) = b.lay.rotation;
    let mut angle = b.u(lo, hi).to_radians();
    if b.chance(0.5) {
        angle = -angle;
    }
    let (cx, cy) = (0.5 * width, 0.5 * height);
    let frame = if angle == 0.0 {
        R {
            x0: -25.0,
            y0: -25.0,
            x1: width + 25.0,
            y1: height + 25.0,
        }
    } else {
        let half = 0.5 * (width * width + height * height).sqrt() + 25.0;
        R {
            x0: cx - half,
            y0: cy - half,
            x1: cx + half,
            y1: cy + half,
        }
    };
    b.town(frame, [width, height]);
    let (cos, sin) = (angle.cos(), angle.sin());
    let shadow = b.look.shadow_len;
    let mut prims: Vec<Prim> = b
        .prims
        .into_iter()
        .map(|mut p| {
            if angle != 0.0 {
                p.shape = p.shape.rotated(cx, cy, cos, sin);
            }
            p
        })
        .filter(|p| {
            let [x0, y0, x1, y1] = p.shape.bbox();
            let m = p.height * shadow;
            x1 + m >= 0.0 && y1 + m >= 0.0 && x0 - m <= width && y0 - m <= height
        })
        .collect();
    prims.sort_by_key(|p| p.layer);
    prims
}

impl Builder {
    fn u(&mut self, lo: f32, hi: f32) -> f32 {
        lo + (hi - lo) * self.rng.random::<f32>()
    }

    fn chance(&mut self, p: f32) -> bool {
        self.rng.random::<f32>() < p
    }

    fn count(&mut self, lo: u32, hi: u32) -> u32 {
        self.rng.random_range(lo..=hi)
    }

    /// A colour from a weighted list, jittered by a few percent.
    fn colour(&mut self, items: &[(Rgb, f32)]) -> Rgb {
        let total: f32 = items.iter().map(|i| i.1).sum();
        let mut t = self.u(0.0, total);
        let mut pick = items[items.len() - 1].0;
        for (c, w) in items {
            if t < *w {
                pick = *c;
                break;
            }
            t -= w;
        }
        let k = self.u(0.92, 1.08);
        let shift = [self.u(-5.0, 5.0), self.u(-5.0, 5.0), self.u(-5.0, 5.0)];
        std::array::from_fn(|i| pick[i] * k + shift[i])
    }

    fn uniform_colour(&mut self, items: &[Rgb]) -> Rgb {
        let weighted: Vec<(Rgb, f32)> = items.iter().map(|c| (*c, 1.0)).collect();
        self.colour(&weighted)
    }

    fn push(&mut self, shape: Shape, class: u8, height: f32, layer: Layer, material: Material) {
        let seed = self.rng.random();
        self.prims.push(Prim {
            shape,
            class,
            height,
            layer,
            material,
            seed,
        });
    }

    fn pavement(&mut self, r: R, slab: f32) {
        let base = self.uniform_colour(&self.look.pavement.clone());
        self.push(
            Shape::Box(r.obb_long()),
            class::IMPERVIOUS,
            0.0,
            Layer::Paved,
            Material::Pavement { base, slab },
        );
    }

    fn asphalt(&mut self, obb: Obb, centre_line: bool) {
        let base = self.colour(&[(self.look.asphalt, 1.0)]);
        self.push(
            Shape::Box(obb),
            class::IMPERVIOUS,
            0.0,
            Layer::Paved,
            Material::Asphalt { base, centre_line },
        );
    }

    fn lawn(&mut self, r: R, stripes: bool, layer: Layer) {
        let (base, dry) = (self.look.grass, self.look.dry_grass);
        self.push(
            Shape::Box(r.obb_long()),
            class::LOW_VEGETATION,
            0.0,
            layer,
            Material::Grass { base, dry, stripes },
        );
    }

    fn tree(&mut self, x: f32, y: f32, r: f32, h: f32) {
        let base = self.uniform_colour(&self.look.trees.clone());
        let wobble = self.u(0.12, 0.24);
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

    fn car(&mut self, x: f32, y: f32, ux: f32, uy: f32) {
        let base = self.colour(&self.look.cars.clone());
        let (hl, hw) = (self.u(2.1, 2.45), self.u(0.87, 0.98));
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

    fn clutter_item(&mut self, x: f32, y: f32, along_x: bool) {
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
                    self.u(0.6, 2.0),
                    self.u(0.5, 1.5),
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

    /// Street with sidewalks along an axis: `c` is the centre line coordinate, the
    /// street runs from `a` to `b`. The asphalt reaches `ext` beyond both ends to
    /// join the crossing street through its sidewalk.
    fn street(&mut self, road: Road, walk: f32, parked: f32) {
        let Road {
            vertical,
            c,
            a,
            b,
            width,
        } = road;
        let half = 0.5 * width + walk;
        let r = if vertical {
            R {
                x0: c - half,
                y0: a,
                x1: c + half,
                y1: b,
            }
        } else {
            R {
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
                a: ua,
                b: ub,
                ..road
            },
            false,
            parked,
        );
    }

    /// Asphalt plus its traffic: parked cars along both kerbs, a few driving.
    fn road_surface(&mut self, road: Road, line: bool, parked: f32) {
        let Road {
            vertical,
            c,
            a,
            b,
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
            let mut t = a + self.u(2.0, 10.0);
            while t < b - 5.0 {
                if self.chance(density) {
                    let (x, y) = pos(t, off);
                    self.car(x, y, ux, uy);
                    t += 4.8 + self.u(0.4, 2.5);
                } else {
                    t += self.u(5.0, 25.0);
                }
            }
        }
        // Moving traffic in the two lanes between the parked cars.
        if width >= 8.5 {
            let mut t = a + self.u(5.0, 60.0);
            while t < b {
                let lane = if self.chance(0.5) { -1.0 } else { 1.0 } * 0.5 * (0.5 * width - 2.1);
                let (x, y) = pos(t, lane);
                self.car(x, y, ux, uy);
                t += self.u(25.0, 140.0) / self.lay.car_density;
            }
        }
    }

    /// Cuts `[lo, hi]` at main-road positions.
    fn cuts(&mut self, lo: f32, hi: f32) -> Vec<f32> {
        let (s0, s1) = self.lay.main_spacing;
        let mut out = Vec::new();
        let mut t = lo + self.u(0.3, 0.8) * s0;
        while t < hi - 0.4 * s0 {
            out.push(t);
            t += self.u(s0, s1);
        }
        out
    }

    fn town(&mut self, frame: R, world: [f32; 2]) {
        let xs = self.cuts(frame.x0, frame.x1);
        let ys = self.cuts(frame.y0, frame.y1);
        let (w0, w1) = self.lay.main_width;
        let xw: Vec<(f32, f32)> = xs
            .iter()
            .map(|_| (self.u(w0, w1), self.u(2.5, 4.0)))
            .collect();
        let yw: Vec<(f32, f32)> = ys
            .iter()
            .map(|_| (self.u(w0, w1), self.u(2.5, 4.0)))
            .collect();
        // Sidewalks of all main roads first, then their asphalt, so crossings are clean.
        for (x, (w, s)) in xs.iter().zip(&xw) {
            let h = 0.5 * w + s;
            self.pavement(
                R {
                    x0: x - h,
                    y0: frame.y0,
                    x1: x + h,
                    y1: frame.y1,
                },
                0.6,
            );
        }
        for (y, (w, s)) in ys.iter().zip(&yw) {
            let h = 0.5 * w + s;
            self.pavement(
                R {
                    x0: frame.x0,
                    y0: y - h,
                    x1: frame.x1,
                    y1: y + h,
                },
                0.6,
            );
        }
        for (x, (w, _)) in xs.iter().zip(&xw) {
            let road = Road {
                vertical: true,
                c: *x,
                a: frame.y0,
                b: frame.y1,
                width: *w,
            };
            self.road_surface(road, true, 0.2);
        }
        for (y, (w, _)) in ys.iter().zip(&yw) {
            let road = Road {
                vertical: false,
                c: *y,
                a: frame.x0,
                b: frame.x1,
                width: *w,
            };
            self.road_surface(road, true, 0.2);
        }
        // Districts between the main roads.
        let bounds = |cuts: &[f32], widths: &[(f32, f32)], lo: f32, hi: f32| -> Vec<(f32, f32)> {
            let mut edges = vec![(lo, 0.0)];
            edges.extend(cuts.iter().zip(widths).map(|(c, (w, s))| (*c, 0.5 * w + s)));
            edges.push((hi, 0.0));
            edges
                .windows(2)
                .map(|e| (e[0].0 + e[0].1, e[1].0 - e[1].1))
                .collect()
        };
        let cols = bounds(&xs, &xw, frame.x0, frame.x1);
        let rows = bounds(&ys, &yw, frame.y0, frame.y1);
        let mut cells: Vec<R> = rows
            .iter()
            .flat_map(|&(y0, y1)| cols.iter().map(move |&(x0, x1)| R { x0, y0, x1, y1 }))
            .filter(|r| r.w() > 20.0 && r.h() > 20.0)
            .collect();
        // Cells nearest the world centre first, so every district kind shows up in the world.
        let (cx, cy) = (0.5 * world[0], 0.5 * world[1]);
        let dist = |r: &R| {
            let (x, y) = (0.5 * (r.x0 + r.x1) - cx, 0.5 * (r.y0 + r.y1) - cy);
            x * x + y * y
        };
        cells.sort_by(|a, b| dist(a).total_cmp(&dist(b)));
        let mut kinds: Vec<District> = DISTRICTS.to_vec();
        kinds.shuffle(&mut self.rng);
        let weights: Vec<(District, f32)> = DISTRICTS
            .iter()
            .copied()
            .zip(self.lay.district_weights)
            .collect();
        for (i, cell) in cells.into_iter().enumerate() {
            let kind = if i < kinds.len() {
                kinds[i]
            } else {
                let total: f32 = weights.iter().map(|w| w.1).sum();
                let mut t = self.u(0.0, total);
                let mut pick = District::Suburb;
                for (k, w) in &weights {
                    if t < *w {
                        pick = *k;
                        break;
                    }
                    t -= w;
                }
                pick
            };
            self.main_road_trees(&cell, kind);
            match kind {
                District::Park => self.park(cell),
                _ => self.blocks(cell, kind, 0),
            }
        }
    }

    /// Rows of street trees on the sidewalks bordering a district.
    fn main_road_trees(&mut self, r: &R, kind: District) {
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
            let spacing = self.u(9.0, 14.0);
            let mut t = a + 0.5 * spacing;
            while t < b {
                if self.chance(0.9) {
                    let rad = self.u(3.0, 5.0);
                    let h = self.u(10.0, 17.0);
                    let (x, y) = if horizontal { (t, y1) } else { (x0, t) };
                    self.tree(x, y, rad, h);
                }
                t += spacing;
            }
        }
    }

    fn blocks(&mut self, r: R, kind: District, depth: u32) {
        let idx = DISTRICTS.iter().position(|d| *d == kind).unwrap_or(0);
        let max = self.lay.block_max[idx];
        let long = r.w().max(r.h());
        if long <= max || depth > 8 || long < 50.0 {
            if kind != District::Park && self.chance(0.05) {
                self.construction(r);
                return;
            }
            match kind {
                District::OldTown => self.old_town(r),
                District::Suburb => self.suburb(r),
                District::Industrial => self.industrial(r),
                District::Park => self.park(r),
            }
            return;
        }
        let (s0, s1) = self.lay.street_width;
        let width = self.u(s0, s1);
        let walk = self.u(1.8, 3.0);
        let half = 0.5 * width + walk;
        let t = self.u(0.38, 0.62);
        let parked = match kind {
            District::OldTown => 0.75,
            District::Suburb => 0.3,
            _ => 0.2,
        };
        if r.w() >= r.h() {
            let x = r.x0 + t * r.w();
            self.street(
                Road {
                    vertical: true,
                    c: x,
                    a: r.y0,
                    b: r.y1,
                    width,
                },
                walk,
                parked,
            );
            self.blocks(R { x1: x - half, ..r }, kind, depth + 1);
            self.blocks(R { x0: x + half, ..r }, kind, depth + 1);
        } else {
            let y = r.y0 + t * r.h();
            self.street(
                Road {
                    vertical: false,
                    c: y,
                    a: r.x0,
                    b: r.x1,
                    width,
                },
                walk,
                parked,
            );
            self.blocks(R { y1: y - half, ..r }, kind, depth + 1);
            self.blocks(R { y0: y + half, ..r }, kind, depth + 1);
        }
    }

    /// A building on `r`; `ridge_x` puts a pitched roof's ridge along x.
    fn building(&mut self, r: R, ridge_x: bool, height: f32, flat_p: f32) {
        let obb = if ridge_x == (r.w() >= r.h()) {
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
            if r.w() < 4.0 || r.h() < 4.0 {
                break;
            }
            let x = self.u(r.x0 + 1.5, r.x1 - 1.5);
            let y = self.u(r.y0 + 1.5, r.y1 - 1.5);
            let (base, hx, hy, dh) = if flat {
                (
                    [178.0, 178.0, 174.0],
                    self.u(0.6, 1.6),
                    self.u(0.6, 1.2),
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

    /// Perimeter block: terraced houses along the streets around a courtyard.
    fn old_town(&mut self, r: R) {
        let paved = self.chance(0.6);
        if paved {
            self.pavement(r, 0.45);
        }
        let d = self.u(9.0, 13.0);
        if r.w() < 2.0 * d + 8.0 || r.h() < 2.0 * d + 8.0 {
            let h = self.u(10.0, 16.0);
            self.building(r, r.w() >= r.h(), h, 0.3);
            return;
        }
        self.terrace(R { y1: r.y0 + d, ..r }, true, true);
        self.terrace(R { y0: r.y1 - d, ..r }, true, false);
        self.terrace(
            R {
                x1: r.x0 + d,
                y0: r.y0 + d,
                y1: r.y1 - d,
                ..r
            },
            false,
            true,
        );
        self.terrace(
            R {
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
                self.u(inner.x0, inner.x1 - 4.0),
                self.u(inner.y0, inner.y1 - 4.0),
            );
            let lawn = R {
                x0,
                y0,
                x1: (x0 + self.u(6.0, 20.0)).min(inner.x1),
                y1: (y0 + self.u(6.0, 20.0)).min(inner.y1),
            };
            self.lawn(lawn, false, Layer::Low);
        }
        let trees = (self.count(0, 5) as f32 * self.lay.tree_density).round() as u32;
        for _ in 0..trees {
            let (x, y) = (self.u(inner.x0, inner.x1), self.u(inner.y0, inner.y1));
            let (rad, h) = (self.u(2.5, 5.5), self.u(8.0, 15.0));
            self.tree(x, y, rad, h);
        }
        for _ in 0..self.count(0, 2) {
            let (x, y) = (
                self.u(inner.x0 + 2.0, inner.x1 - 6.0),
                self.u(inner.y0 + 2.0, inner.y1 - 5.0),
            );
            let shed = R {
                x0: x,
                y0: y,
                x1: x + self.u(3.0, 6.0),
                y1: y + self.u(3.0, 4.5),
            };
            self.building(shed, true, 3.0, 0.8);
        }
        if paved {
            for _ in 0..self.count(0, 3) {
                let (x, y) = (
                    self.u(inner.x0 + 3.0, inner.x1 - 3.0),
                    self.u(inner.y0 + 3.0, inner.y1 - 3.0),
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
                self.u(inner.x0 + 1.0, inner.x1 - 1.0),
                self.u(inner.y0 + 1.0, inner.y1 - 1.0),
            );
            let along_x = self.chance(0.5);
            self.clutter_item(x, y, along_x);
        }
    }

    /// A row of attached houses filling strip `s` along x (`along_x`) or y.
    fn terrace(&mut self, s: R, along_x: bool, street_low: bool) {
        let (a0, a1) = if along_x { (s.x0, s.x1) } else { (s.y0, s.y1) };
        let depth = if along_x { s.h() } else { s.w() };
        let mut t = a0;
        while t < a1 - 0.5 {
            let mut l = self.u(7.0, 20.0).min(a1 - t);
            if a1 - t - l < 5.0 {
                l = a1 - t;
            }
            if !self.chance(0.06) {
                let d = depth * self.u(0.8, 1.0);
                let piece = match (along_x, street_low) {
                    (true, true) => R {
                        x0: t,
                        x1: t + l,
                        y1: s.y0 + d,
                        ..s
                    },
                    (true, false) => R {
                        x0: t,
                        x1: t + l,
                        y0: s.y1 - d,
                        ..s
                    },
                    (false, true) => R {
                        y0: t,
                        y1: t + l,
                        x1: s.x0 + d,
                        ..s
                    },
                    (false, false) => R {
                        y0: t,
                        y1: t + l,
                        x0: s.x1 - d,
                        ..s
                    },
                };
                let h = self.u(11.0, 18.0);
                self.building(piece, along_x, h, 0.15);
            }
            t += l;
        }
    }

    /// Detached houses with gardens, two rows back to back when deep enough.
    fn suburb(&mut self, r: R) {
        let along_x = r.w() >= r.h();
        let depth = if along_x { r.h() } else { r.w() };
        let rows: Vec<(R, bool)> = if depth >= 44.0 {
            if along_x {
                let m = 0.5 * (r.y0 + r.y1);
                vec![(R { y1: m, ..r }, true), (R { y0: m, ..r }, false)]
            } else {
                let m = 0.5 * (r.x0 + r.x1);
                vec![(R { x1: m, ..r }, true), (R { x0: m, ..r }, false)]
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
                let mut l = self.u(16.0, 26.0);
                if a1 - t - l < 12.0 {
                    l = a1 - t;
                }
                let lot = if along_x {
                    R {
                        x0: t,
                        x1: t + l,
                        ..row
                    }
                } else {
                    R {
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
    fn lot(&mut self, l: R, along_x: bool, street_low: bool) {
        let (len, depth) = if along_x {
            (l.w(), l.h())
        } else {
            (l.h(), l.w())
        };
        // Lot frame: `a` along the street from the lot's start, `d` from the street inwards.
        let rect = |a0: f32, d0: f32, a1: f32, d1: f32| -> R {
            let (p0, p1) = if street_low { (d0, d1) } else { (-d1, -d0) };
            if along_x {
                let base = if street_low { l.y0 } else { l.y1 };
                R {
                    x0: l.x0 + a0,
                    x1: l.x0 + a1,
                    y0: base + p0,
                    y1: base + p1,
                }
            } else {
                let base = if street_low { l.x0 } else { l.x1 };
                R {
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
        let hw = self.u(8.0, 12.5).min(len - 4.0);
        let hd = self.u(8.0, 11.0).min(0.5 * depth);
        let setback = self.u(4.0, 7.5).min(depth - hd - 3.0).max(1.0);
        let a0 = (0.5 * (len - hw) + self.u(-2.5, 2.5)).clamp(1.5, (len - hw - 1.5).max(1.5));
        let house = rect(a0, setback, a0 + hw, setback + hd);
        let ridge_along_street = hw >= hd;
        let height = self.u(7.0, 10.0);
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
                let (x, y) = point(da + 1.5, self.u(2.6, (end - 2.6).max(2.7)));
                let (ux, uy) = if along_x { (0.0, 1.0) } else { (1.0, 0.0) };
                self.car(x, y, ux, uy);
            }
            if self.chance(0.25) && depth > end + 7.0 {
                self.building(rect(da, end, da + 3.2, end + 6.0), !along_x, 3.0, 1.0);
            }
        }
        if self.chance(0.6) && depth > setback + hd + 4.0 {
            let td = self.u(2.5, 4.0);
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
            let (x, y) = point(self.u(1.0, len - 1.0), self.u(back0, depth - 1.0));
            let (rad, h) = (self.u(2.0, 5.0), self.u(6.0, 14.0));
            self.tree(x, y, rad, h);
        }
        if self.chance(0.25 * self.lay.tree_density) {
            let (x, y) = point(self.u(1.0, len - 1.0), self.u(1.0, setback.max(1.5)));
            let rad = self.u(1.8, 3.5);
            self.tree(x, y, rad, 7.0);
        }
        let hedge = self.look.hedge;
        if self.chance(0.35) {
            let w = self.u(0.8, 1.3);
            self.push(
                Shape::Box(rect(0.0, 0.0, w, depth).obb_long()),
                class::LOW_VEGETATION,
                1.6,
                Layer::Low,
                Material::Hedge { base: hedge },
            );
        }
        if self.chance(0.25) {
            let w = self.u(0.8, 1.2);
            self.push(
                Shape::Box(rect(0.0, 0.2, len, 0.2 + w).obb_long()),
                class::LOW_VEGETATION,
                1.4,
                Layer::Low,
                Material::Hedge { base: hedge },
            );
        }
        if self.chance(0.5) && back0 + 4.0 < depth {
            let (x, y) = point(self.u(2.0, len - 2.0), self.u(back0, depth - 2.0));
            match self.count(0, 3) {
                0 => {
                    let base = self.look.water;
                    let r = R {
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
                    R {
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

    /// Warehouses with flat roofs, parking lots full of cars, storage yards.
    fn industrial(&mut self, r: R) {
        if self.chance(0.5) {
            self.pavement(r, 3.0);
        } else {
            self.asphalt(r.obb_long(), false);
        }
        let mut parcels = Vec::new();
        self.split(r, 50.0, 120.0, &mut parcels);
        for p in parcels {
            let p = p.shrink(1.5);
            if p.w() < 20.0 || p.h() < 20.0 {
                continue;
            }
            if self.chance(0.4) {
                let strip = if self.chance(0.5) {
                    R {
                        y1: p.y0 + 3.0,
                        ..p
                    }
                } else {
                    R {
                        x1: p.x0 + 3.0,
                        ..p
                    }
                };
                self.lawn(strip, false, Layer::Low);
            }
            let (hw, hh) = (p.w() * self.u(0.45, 0.72), p.h() * self.u(0.45, 0.72));
            let right = self.chance(0.5);
            let bottom = self.chance(0.5);
            let hx0 = if right { p.x1 - hw - 3.0 } else { p.x0 + 3.0 };
            let hy0 = if bottom { p.y1 - hh - 3.0 } else { p.y0 + 3.0 };
            let hall = R {
                x0: hx0,
                y0: hy0,
                x1: hx0 + hw,
                y1: hy0 + hh,
            };
            let height = self.u(7.0, 14.0);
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
                    self.u(hall.x0 + 2.5, hall.x1 - 2.5),
                    self.u(hall.y0 + 2.5, hall.y1 - 2.5),
                );
                let (hx, hy) = (self.u(0.8, 2.0), self.u(0.8, 1.5));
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
                    let strip = R {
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
                R {
                    x1: hall.x0 - 1.0,
                    ..p
                }
            } else {
                R {
                    x0: hall.x1 + 1.0,
                    ..p
                }
            };
            let end = if bottom {
                R {
                    x0: hall.x0,
                    x1: hall.x1,
                    y1: hall.y0 - 1.0,
                    ..p
                }
            } else {
                R {
                    x0: hall.x0,
                    x1: hall.x1,
                    y0: hall.y1 + 1.0,
                    ..p
                }
            };
            let (park, store) = if side.w() * side.h() >= end.w() * end.h() {
                (side, end)
            } else {
                (end, side)
            };
            if park.w().min(park.h()) >= 12.0 {
                self.parking(park.shrink(1.0));
            }
            if store.w().min(store.h()) >= 8.0 {
                if self.chance(0.8) {
                    self.storage(store.shrink(1.0));
                } else {
                    self.lawn(store.shrink(0.5), false, Layer::Low);
                    let n = (self.count(0, 3) as f32 * self.lay.tree_density) as u32;
                    for _ in 0..n {
                        let (x, y) = (self.u(store.x0, store.x1), self.u(store.y0, store.y1));
                        let (rad, h) = (self.u(2.5, 4.5), self.u(8.0, 14.0));
                        self.tree(x, y, rad, h);
                    }
                }
            }
        }
    }

    /// Building site: bare soil with heaps, containers, material stacks and a
    /// half-built concrete shell. A dense patch of clutter.
    fn construction(&mut self, r: R) {
        let site = r.shrink(1.0);
        let soil = self.look.soil;
        self.push(
            Shape::Box(site.obb_long()),
            class::CLUTTER,
            0.0,
            Layer::Paved,
            Material::Soil { base: soil },
        );
        if site.w() > 30.0 && site.h() > 30.0 && self.chance(0.6) {
            let shell = R {
                x0: site.x0 + 0.25 * site.w(),
                y0: site.y0 + 0.25 * site.h(),
                x1: site.x1 - 0.3 * site.w(),
                y1: site.y1 - 0.3 * site.h(),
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
                self.u(site.x0 + 4.0, site.x1 - 4.0),
                self.u(site.y0 + 4.0, site.y1 - 4.0),
            );
            let rad = self.u(2.0, 5.0);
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
        let n = ((site.w() * site.h() / 150.0) as u32).clamp(3, 40);
        for _ in 0..n {
            let (x, y) = (
                self.u(site.x0 + 2.0, site.x1 - 2.0),
                self.u(site.y0 + 2.0, site.y1 - 2.0),
            );
            let along_x = self.chance(0.5);
            self.clutter_item(x, y, along_x);
        }
    }

    /// Recursive cut of `r` into parcels no longer than `max` (and not below `min`).
    fn split(&mut self, r: R, min: f32, max: f32, out: &mut Vec<R>) {
        if r.w().max(r.h()) <= max || r.w().max(r.h()) < 2.0 * min {
            out.push(r);
            return;
        }
        let t = self.u(0.4, 0.6);
        if r.w() >= r.h() {
            let x = r.x0 + t * r.w();
            self.split(R { x1: x, ..r }, min, max, out);
            self.split(R { x0: x, ..r }, min, max, out);
        } else {
            let y = r.y0 + t * r.h();
            self.split(R { y1: y, ..r }, min, max, out);
            self.split(R { y0: y, ..r }, min, max, out);
        }
    }

    /// Parking lot with bays 2.6 m wide in rows of 5 m, 6 m aisles, mostly full.
    fn parking(&mut self, r: R) {
        let base = self.colour(&[(self.look.asphalt, 1.0)]);
        let lot = r.obb_long();
        self.push(
            Shape::Box(lot),
            class::IMPERVIOUS,
            0.0,
            Layer::Paved,
            Material::Parking { base },
        );
        let occupancy = (self.u(0.5, 0.9) * self.lay.car_density).min(0.97);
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
                        let u = -lot.hx + (k as f32 + 0.5) * 2.6 + self.u(-0.15, 0.15);
                        let v = -lot.hy + row + half + self.u(-0.2, 0.2);
                        self.car(lot.cx + u * ux + v * vx, lot.cy + u * uy + v * vy, vx, vy);
                    }
                }
            }
            row += 16.0;
        }
    }

    /// Storage yard: rows of containers, material stacks, soil heaps.
    fn storage(&mut self, r: R) {
        if self.chance(0.35) {
            let (x, y) = (self.u(r.x0, r.x1), self.u(r.y0, r.y1));
            let rad = self.u(3.0, 7.0).min(0.5 * r.w().min(r.h()));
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
        let along_x = r.w() >= r.h();
        let (step_a, step_b) = (6.8, 3.2);
        let (la, lb) = if along_x {
            (r.w(), r.h())
        } else {
            (r.h(), r.w())
        };
        let fill = self.u(0.3, 0.8);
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

    /// Park: mown lawns, groves, solitary trees, paths, a pond, a playground.
    fn park(&mut self, r: R) {
        let stripes = self.chance(0.5);
        self.lawn(r, stripes, Layer::Ground);
        let area = r.w() * r.h();
        let mut keep_out: Vec<(f32, f32, f32)> = Vec::new();
        if self.chance(0.5) && r.w().min(r.h()) > 60.0 {
            let rad = self.u(10.0, 22.0);
            let (x, y) = (
                self.u(r.x0 + rad + 5.0, r.x1 - rad - 5.0),
                self.u(r.y0 + rad + 5.0, r.y1 - rad - 5.0),
            );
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
        if self.chance(0.4) && r.w().min(r.h()) > 40.0 {
            let (x, y) = (
                self.u(r.x0 + 10.0, r.x1 - 26.0),
                self.u(r.y0 + 10.0, r.y1 - 22.0),
            );
            let pg = R {
                x0: x,
                y0: y,
                x1: x + self.u(10.0, 16.0),
                y1: y + self.u(8.0, 12.0),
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
                    self.u(pg.x0 + 1.5, pg.x1 - 1.5),
                    self.u(pg.y0 + 1.5, pg.y1 - 1.5),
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
                    0 => (b.u(r.x0, r.x1), r.y0),
                    1 => (b.u(r.x0, r.x1), r.y1),
                    2 => (r.x0, b.u(r.y0, r.y1)),
                    _ => (r.x1, b.u(r.y0, r.y1)),
                }
            };
            let (ax, ay) = on_edge(self);
            let (bx, by) = on_edge(self);
            let rad = self.u(1.2, 2.0);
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
            let (gx, gy) = (self.u(r.x0, r.x1), self.u(r.y0, r.y1));
            let spread = self.u(8.0, 24.0);
            for _ in 0..self.count(4, 22) {
                let x = gx + spread * (self.u(-1.0, 1.0) + self.u(-1.0, 1.0));
                let y = gy + spread * (self.u(-1.0, 1.0) + self.u(-1.0, 1.0));
                if x > r.x0 && x < r.x1 && y > r.y0 && y < r.y1 && free(x, y, &keep_out) {
                    let (rad, h) = (self.u(2.5, 6.0), self.u(9.0, 22.0));
                    self.tree(x, y, rad, h);
                }
            }
        }
        let solitary = ((area / 2500.0) * self.lay.tree_density) as u32;
        for _ in 0..solitary {
            let (x, y) = (self.u(r.x0, r.x1), self.u(r.y0, r.y1));
            if free(x, y, &keep_out) {
                let (rad, h) = (self.u(3.0, 7.0), self.u(10.0, 22.0));
                self.tree(x, y, rad, h);
            }
        }
        if self.chance(0.3) {
            let (x, y) = (
                self.u(r.x0 + 10.0, r.x1 - 18.0),
                self.u(r.y0 + 10.0, r.y1 - 16.0),
            );
            self.building(
                R {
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
