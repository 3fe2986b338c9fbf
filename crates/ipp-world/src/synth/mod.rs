//! The procedural Potsdam-like world generator (see the crate docs for what it draws).

mod layout;
mod noise;
mod render;
mod scene;
mod shape;
mod style;

use crate::World;
use crate::config::SyntheticConfig;
use crate::image_io::write_png_rgb;
use crate::{Result, WorldError};
use image::RgbImage;
use image::imageops::{self, FilterType};
use ipp_core::{Grid, Palette};
use std::path::Path;

/// Generates the world for `cfg` on `grid` (size and gsd). Deterministic: the same
/// seed, style and grid give the same pixels, whatever the thread count.
#[must_use]
pub fn generate_world(cfg: &SyntheticConfig, grid: Grid) -> World {
    let look = style::look(cfg.style);
    let lay = style::layout(cfg.style);
    let extent = grid.extent();
    let prims = layout::build(
        cfg.seed,
        cfg.clutter,
        look.clone(),
        lay,
        extent.width() as f32,
        extent.height() as f32,
    );
    let (rgb, labels) = render::render(
        &prims,
        &look,
        grid,
        (cfg.seed as u32) ^ ((cfg.seed >> 32) as u32) ^ 0x5eed,
    );
    World::new(rgb, labels, grid.gsd, Palette::potsdam())
        .expect("the generator emits valid Potsdam classes")
}

/// Writes a 1000 x 1000 preview: top, the whole world (RGB | labels) shrunk to
/// 500 x 500 each; bottom, a 500 x 500 full-resolution crop (RGB | labels) of the
/// most class-diverse area.
pub fn write_preview(world: &World, path: &Path) -> Result<()> {
    const HALF: u32 = 500;
    let colour_labels = world.palette().encode(world.labels())?;
    let mut out = RgbImage::new(2 * HALF, 2 * HALF);
    let small = imageops::resize(world.rgb(), HALF, HALF, FilterType::Triangle);
    let small_labels = imageops::resize(&colour_labels, HALF, HALF, FilterType::Nearest);
    imageops::replace(&mut out, &small, 0, 0);
    imageops::replace(&mut out, &small_labels, i64::from(HALF), 0);
    let (w, h) = world.rgb().dimensions();
    let (cw, ch) = (HALF.min(w), HALF.min(h));
    let (x, y) = most_diverse_crop(world, cw, ch);
    let crop = imageops::crop_imm(world.rgb(), x, y, cw, ch).to_image();
    let crop_labels = imageops::crop_imm(&colour_labels, x, y, cw, ch).to_image();
    imageops::replace(&mut out, &crop, 0, i64::from(HALF));
    imageops::replace(&mut out, &crop_labels, i64::from(HALF), i64::from(HALF));
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir).map_err(WorldError::io(dir))?;
    }
    write_png_rgb(&out, path)
}

/// Top-left corner of the `cw x ch` window (on a 6 x 6 grid of candidates) whose
/// labels have the highest entropy.
fn most_diverse_crop(world: &World, cw: u32, ch: u32) -> (u32, u32) {
    let labels = world.labels();
    let (w, h) = labels.dimensions();
    let mut best = (0.0, (0, 0));
    for i in 0..6 {
        for j in 0..6 {
            let (x, y) = ((w - cw) * i / 5, (h - ch) * j / 5);
            let mut counts = [0u32; 256];
            for yy in (y..y + ch).step_by(4) {
                for xx in (x..x + cw).step_by(4) {
                    counts[usize::from(labels.get_pixel(xx, yy)[0])] += 1;
                }
            }
            let total: u32 = counts.iter().sum();
            let entropy: f64 = counts
                .iter()
                .filter(|&&c| c > 0)
                .map(|&c| {
                    let p = f64::from(c) / f64::from(total);
                    -p * p.ln()
                })
                .sum();
            if entropy > best.0 {
                best = (entropy, (x, y));
            }
        }
    }
    best.1
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::{ClutterPlacement, Style};

    fn small(seed: u64, style: Style) -> World {
        let grid = Grid::new(0.6, 400, 300).unwrap();
        generate_world(&SyntheticConfig::new(seed, style), grid)
    }

    #[test]
    fn deterministic_by_seed_and_different_across_seeds_and_styles() {
        let a = small(3, Style::Potsdam);
        assert_eq!(a, small(3, Style::Potsdam));
        assert_ne!(a.rgb(), small(4, Style::Potsdam).rgb());
        assert_ne!(a.rgb(), small(3, Style::Source).rgb());
        assert_eq!((a.width(), a.height()), (400, 300));
    }

    #[test]
    fn every_class_appears_in_plausible_shares() {
        // 240 m x 180 m is enough for all district kinds around the centre.
        let grid = Grid::new(0.3, 1000, 800).unwrap();
        for style in [Style::Potsdam, Style::Source] {
            let w = generate_world(&SyntheticConfig::new(11, style), grid);
            let f = w.class_fractions();
            assert_eq!(f[0], 0.0, "no boundary class in synthetic labels");
            for (k, share) in f.iter().enumerate().skip(1) {
                assert!(*share > 0.002, "{style:?}: class {k} covers only {share}");
            }
            assert!(
                f[5] < 0.08 && f[6] < 0.1,
                "{style:?}: rare classes too common: {f:?}"
            );
        }
    }

    /// Every town of the demo's size (288 m) holds each kind of clutter, so the shares
    /// of clutter stay close from seed to seed and style to style.
    #[test]
    fn every_town_holds_clutter_of_each_kind_at_similar_shares() {
        let grid = Grid::new(0.4, 720, 720).unwrap();
        let (size, world) = (288.0, |x: f32, y: f32| {
            (0.0..=288.0).contains(&x) && (0.0..=288.0).contains(&y)
        });
        for style in [Style::Potsdam, Style::Source] {
            let mut shares = Vec::new();
            for seed in 1..=6 {
                let prims = layout::build(
                    seed,
                    ClutterPlacement::EveryKind,
                    style::look(style),
                    style::layout(style),
                    size,
                    size,
                );
                let centre = |p: &scene::Prim| {
                    let [x0, y0, x1, y1] = p.shape.bbox();
                    (0.5 * (x0 + x1), 0.5 * (y0 + y1))
                };
                let clutter_of = |keep: &dyn Fn(&scene::Prim) -> bool| {
                    prims.iter().any(|p| {
                        let (x, y) = centre(p);
                        p.class == scene::class::CLUTTER && world(x, y) && keep(p)
                    })
                };
                let pond = clutter_of(&|p| matches!(p.material, scene::Material::Water { .. }));
                let site = clutter_of(&|p| {
                    let [x0, y0, x1, y1] = p.shape.bbox();
                    matches!(p.material, scene::Material::Soil { .. })
                        && p.layer == scene::Layer::Paved
                        && (x1 - x0) * (y1 - y0) > 200.0
                });
                assert!(
                    pond && site,
                    "{style:?} seed {seed}: pond {pond}, building site {site}"
                );
                let cfg = SyntheticConfig::new(seed, style);
                shares.push(generate_world(&cfg, grid).class_fractions()[6]);
            }
            assert!(
                shares.iter().all(|s| (0.015..0.09).contains(s)),
                "{style:?}: clutter shares {shares:?}"
            );
        }
    }

    /// `by_chance` towns stay the towns the earlier results were measured on: the
    /// labels and colours of one, hashed (FNV-1a), against the value those towns give.
    #[test]
    fn by_chance_towns_are_unchanged() {
        let cfg = SyntheticConfig {
            seed: 5,
            style: Style::Potsdam,
            clutter: ClutterPlacement::ByChance,
        };
        let w = generate_world(&cfg, Grid::new(0.4, 720, 720).unwrap());
        let fnv = w
            .labels()
            .as_raw()
            .iter()
            .chain(w.rgb().as_raw())
            .fold(0xcbf2_9ce4_8422_2325_u64, |h, b| {
                (h ^ u64::from(*b)).wrapping_mul(0x0100_0000_01b3)
            });
        assert_eq!(fnv, 0xd95c_2f36_c980_f586, "{fnv:#x}");
    }

    #[test]
    fn cars_have_real_size() {
        // At 0.15 m/px a car is about 12-13 px wide and 28-33 px long.
        let grid = Grid::new(0.15, 1200, 1200).unwrap();
        let w = generate_world(&SyntheticConfig::new(2, Style::Potsdam), grid);
        let labels = w.labels();
        // Horizontal runs of car pixels: across cars lying along x they span the length.
        let mut runs = Vec::new();
        for y in 0..labels.height() {
            let mut run = 0;
            for x in 0..labels.width() {
                if labels.get_pixel(x, y)[0] == 5 {
                    run += 1;
                } else if run > 0 {
                    runs.push(run);
                    run = 0;
                }
            }
        }
        let mut long: Vec<u32> = runs.into_iter().filter(|&r| r >= 20).collect();
        long.sort_unstable();
        assert!(long.len() > 100, "too few cars along x: {}", long.len());
        let median = long[long.len() / 2];
        assert!((27..=34).contains(&median), "median car length {median} px");
    }

    #[test]
    fn preview_is_written() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("p.png");
        write_preview(&small(1, Style::Potsdam), &path).unwrap();
        let img = image::open(&path).unwrap();
        assert_eq!((img.width(), img.height()), (1000, 1000));
    }
}
