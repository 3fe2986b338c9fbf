//! Procedural town layout: a main road grid cutting the world into districts,
//! districts cut into blocks by streets, blocks filled by district style. This
//! module holds the random draws and the town plan; [`primitives`] the single
//! objects (pavement, lawns, trees, cars, buildings), [`roads`] the streets and one
//! module per district kind the filling of its blocks.
//!
//! Every draw comes from one ChaCha8 stream in a fixed order, so the order of the
//! calls (not the module they sit in) fixes the town a seed gives.
//!
//! Clutter comes in four kinds (building sites, storage and container yards, ponds,
//! garden items). Left to chance ([`ClutterPlacement::ByChance`]), a small world can
//! miss a kind or be a fifth building site, and a network then learns from one town
//! what another calls clutter by a look it never saw. So by default
//! ([`ClutterPlacement::EveryKind`]) a park and an industrial district lie in every
//! world, each kind is placed at least once ([`ClutterDue`]: the first block of the
//! right district whose centre lies in the world takes the kind it still lacks), and a
//! building site covers at most [`SITE_MAX_SIDE`] on each side, the rest of its block
//! built up as its district.

mod construction;
mod industrial;
mod old_town;
mod park;
mod primitives;
mod roads;
mod suburb;

use roads::Road;

use super::scene::{Layer, Material, Prim};
use super::shape::{Obb, Shape};
use super::style::{DISTRICTS, District, LayoutParams, Look, Rgb};
use crate::config::ClutterPlacement;
use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Axis-aligned rectangle in metres.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Area {
    x0: f32,
    y0: f32,
    x1: f32,
    y1: f32,
}

impl Area {
    fn width(&self) -> f32 {
        self.x1 - self.x0
    }
    fn height(&self) -> f32 {
        self.y1 - self.y0
    }
    fn shrink(&self, m: f32) -> Area {
        Area {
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
        if self.width() >= self.height() {
            self.obb()
        } else {
            Obb::along(
                0.5 * (self.x0 + self.x1),
                0.5 * (self.y0 + self.y1),
                0.0,
                1.0,
                0.5 * self.height(),
                0.5 * self.width(),
            )
        }
    }
}

/// Longest side of a building site, m: a larger block keeps a site of this size in
/// one corner and is built up as its district around it.
const SITE_MAX_SIDE: f32 = 40.0;

/// The kinds of clutter the world has not got yet; each is placed at the first
/// chance inside the world, whatever the draw.
#[derive(Debug, Clone, Copy)]
struct ClutterDue {
    site: bool,
    pond: bool,
    yard: bool,
}

/// Where the world lies in the layout frame: the town is laid out unrotated and
/// turned by the street grid's angle about the world centre afterwards.
#[derive(Debug, Clone, Copy)]
struct WorldFrame {
    centre: (f32, f32),
    half: (f32, f32),
    cos: f32,
    sin: f32,
}

impl WorldFrame {
    /// Whether the layout point `(x, y)` lands in the world once the town is turned.
    fn contains(&self, x: f32, y: f32) -> bool {
        let (dx, dy) = (x - self.centre.0, y - self.centre.1);
        let (rx, ry) = (dx * self.cos - dy * self.sin, dx * self.sin + dy * self.cos);
        rx.abs() <= self.half.0 && ry.abs() <= self.half.1
    }
}

/// Draws the town: the random stream, the style and the primitives so far.
struct Builder {
    rng: ChaCha8Rng,
    look: Look,
    lay: LayoutParams,
    prims: Vec<Prim>,
    world: WorldFrame,
    due: ClutterDue,
    clutter: ClutterPlacement,
}

/// Lays out the whole town for a `width x height` metre world and returns its
/// primitives in drawing order, culled to the world.
pub fn build(
    seed: u64,
    clutter: ClutterPlacement,
    look: Look,
    lay: LayoutParams,
    width: f32,
    height: f32,
) -> Vec<Prim> {
    let every_kind = clutter == ClutterPlacement::EveryKind;
    let (cx, cy) = (0.5 * width, 0.5 * height);
    let mut b = Builder {
        rng: ChaCha8Rng::seed_from_u64(seed),
        look,
        lay,
        prims: Vec::new(),
        world: WorldFrame {
            centre: (cx, cy),
            half: (cx, cy),
            cos: 1.0,
            sin: 0.0,
        },
        due: ClutterDue {
            site: every_kind,
            pond: every_kind,
            yard: every_kind,
        },
        clutter,
    };
    let (lo, hi) = b.lay.rotation;
    let mut angle = b.uniform(lo, hi).to_radians();
    if b.chance(0.5) {
        angle = -angle;
    }
    (b.world.cos, b.world.sin) = (angle.cos(), angle.sin());
    let frame = if angle == 0.0 {
        Area {
            x0: -25.0,
            y0: -25.0,
            x1: width + 25.0,
            y1: height + 25.0,
        }
    } else {
        let half = 0.5 * (width * width + height * height).sqrt() + 25.0;
        Area {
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
    fn uniform(&mut self, lo: f32, hi: f32) -> f32 {
        lo + (hi - lo) * self.rng.random::<f32>()
    }

    fn chance(&mut self, p: f32) -> bool {
        self.rng.random::<f32>() < p
    }

    /// [`SITE_MAX_SIDE`], or no limit under [`ClutterPlacement::ByChance`].
    fn site_max_side(&self) -> f32 {
        match self.clutter {
            ClutterPlacement::EveryKind => SITE_MAX_SIDE,
            ClutterPlacement::ByChance => f32::INFINITY,
        }
    }

    /// Whether the block `r` lies in the world (its centre does).
    fn in_world(&self, r: &Area) -> bool {
        self.world
            .contains(0.5 * (r.x0 + r.x1), 0.5 * (r.y0 + r.y1))
    }

    fn count(&mut self, lo: u32, hi: u32) -> u32 {
        self.rng.random_range(lo..=hi)
    }

    /// A colour from a weighted list, jittered by a few percent.
    fn colour(&mut self, items: &[(Rgb, f32)]) -> Rgb {
        let total: f32 = items.iter().map(|i| i.1).sum();
        let mut t = self.uniform(0.0, total);
        let mut pick = items[items.len() - 1].0;
        for (c, w) in items {
            if t < *w {
                pick = *c;
                break;
            }
            t -= w;
        }
        let k = self.uniform(0.92, 1.08);
        let shift = [
            self.uniform(-5.0, 5.0),
            self.uniform(-5.0, 5.0),
            self.uniform(-5.0, 5.0),
        ];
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

    fn town(&mut self, frame: Area, world: [f32; 2]) {
        let xs = self.cuts(frame.x0, frame.x1);
        let ys = self.cuts(frame.y0, frame.y1);
        let (w0, w1) = self.lay.main_width;
        let xw: Vec<(f32, f32)> = xs
            .iter()
            .map(|_| (self.uniform(w0, w1), self.uniform(2.5, 4.0)))
            .collect();
        let yw: Vec<(f32, f32)> = ys
            .iter()
            .map(|_| (self.uniform(w0, w1), self.uniform(2.5, 4.0)))
            .collect();
        // Sidewalks of all main roads first, then their asphalt, so crossings are clean.
        for (x, (w, s)) in xs.iter().zip(&xw) {
            let h = 0.5 * w + s;
            self.pavement(
                Area {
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
                Area {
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
                across: *x,
                from: frame.y0,
                to: frame.y1,
                width: *w,
            };
            self.road_surface(road, true, 0.2);
        }
        for (y, (w, _)) in ys.iter().zip(&yw) {
            let road = Road {
                vertical: false,
                across: *y,
                from: frame.x0,
                to: frame.x1,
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
        let mut cells: Vec<Area> = rows
            .iter()
            .flat_map(|&(y0, y1)| cols.iter().map(move |&(x0, x1)| Area { x0, y0, x1, y1 }))
            .filter(|r| r.width() > 20.0 && r.height() > 20.0)
            .collect();
        // Cells nearest the world centre first, so every district kind shows up in the world.
        let (cx, cy) = (0.5 * world[0], 0.5 * world[1]);
        let dist = |r: &Area| {
            let (x, y) = (0.5 * (r.x0 + r.x1) - cx, 0.5 * (r.y0 + r.y1) - cy);
            x * x + y * y
        };
        cells.sort_by(|a, b| dist(a).total_cmp(&dist(b)));
        let mut kinds: Vec<District> = DISTRICTS.to_vec();
        kinds.shuffle(&mut self.rng);
        if self.clutter == ClutterPlacement::EveryKind {
            self.carriers_in_world(&cells, &mut kinds);
        }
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
                let mut t = self.uniform(0.0, total);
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

    /// Ponds come with parks and storage yards with industrial districts: each of the
    /// two gets one of the first `kinds.len()` `cells` in the world, swapped with such a
    /// cell of another kind where the shuffle put it outside.
    fn carriers_in_world(&self, cells: &[Area], kinds: &mut [District]) {
        let placed = kinds.len().min(cells.len());
        let carries = |d: District| matches!(d, District::Park | District::Industrial);
        for carrier in [District::Park, District::Industrial] {
            let Some(k) = kinds.iter().position(|d| *d == carrier) else {
                continue;
            };
            if k < placed && self.in_world(&cells[k]) {
                continue;
            }
            if let Some(j) = (0..placed).find(|&j| self.in_world(&cells[j]) && !carries(kinds[j])) {
                kinds.swap(j, k);
            }
        }
    }

    /// One block built up as its district.
    fn district_block(&mut self, r: Area, kind: District) {
        match kind {
            District::OldTown => self.old_town(r),
            District::Suburb => self.suburb(r),
            District::Industrial => self.industrial(r),
            District::Park => self.park(r),
        }
    }

    fn blocks(&mut self, r: Area, kind: District, depth: u32) {
        let idx = DISTRICTS.iter().position(|d| *d == kind).unwrap_or(0);
        let max = self.lay.block_max[idx];
        let long = r.width().max(r.height());
        if long <= max || depth > 8 || long < 50.0 {
            if kind != District::Park {
                let drawn = self.chance(0.05);
                let due = self.due.site && self.in_world(&r);
                if drawn || due {
                    self.construction(r, kind);
                    return;
                }
            }
            self.district_block(r, kind);
            return;
        }
        let (s0, s1) = self.lay.street_width;
        let width = self.uniform(s0, s1);
        let walk = self.uniform(1.8, 3.0);
        let half = 0.5 * width + walk;
        let t = self.uniform(0.38, 0.62);
        let parked = match kind {
            District::OldTown => 0.75,
            District::Suburb => 0.3,
            _ => 0.2,
        };
        if r.width() >= r.height() {
            let x = r.x0 + t * r.width();
            self.street(
                Road {
                    vertical: true,
                    across: x,
                    from: r.y0,
                    to: r.y1,
                    width,
                },
                walk,
                parked,
            );
            self.blocks(Area { x1: x - half, ..r }, kind, depth + 1);
            self.blocks(Area { x0: x + half, ..r }, kind, depth + 1);
        } else {
            let y = r.y0 + t * r.height();
            self.street(
                Road {
                    vertical: false,
                    across: y,
                    from: r.x0,
                    to: r.x1,
                    width,
                },
                walk,
                parked,
            );
            self.blocks(Area { y1: y - half, ..r }, kind, depth + 1);
            self.blocks(Area { y0: y + half, ..r }, kind, depth + 1);
        }
    }
}
