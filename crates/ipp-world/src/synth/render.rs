//! Rasteriser: bands of rows in parallel, painter's order within a band, then
//! cast shadows from a per-pixel height buffer.

use super::scene::{Light, Prim, class, grass};
use super::style::Look;
use image::{GrayImage, RgbImage};
use ipp_core::Grid;
use rayon::prelude::*;

const BAND: usize = 64;

/// Pixel range `[c0, c1) x [r0, r1)` of a metre box, clipped to the grid.
fn pixel_range(b: [f32; 4], gsd: f32, w: usize, h: usize) -> Option<[usize; 4]> {
    let lo = |v: f32, n: usize| ((v / gsd).floor().max(0.0) as usize).min(n);
    let hi = |v: f32, n: usize| ((v / gsd).ceil().max(0.0) as usize).min(n);
    let (c0, c1) = (lo(b[0], w), hi(b[2], w));
    let (r0, r1) = (lo(b[1], h), hi(b[3], h));
    (c1 > c0 && r1 > r0).then_some([c0, c1, r0, r1])
}

/// Renders the primitives into an RGB image and a class-index label image.
pub fn render(prims: &[Prim], look: &Look, grid: Grid, seed: u32) -> (RgbImage, GrayImage) {
    let (w, h) = (grid.width, grid.height);
    let gsd = grid.gsd as f32;
    let bands = h.div_ceil(BAND);
    let [sx, sy] = look.light.map(|v| -v);
    // Bin primitives and shadow casters by band.
    let mut draw: Vec<Vec<u32>> = vec![Vec::new(); bands];
    let mut cast: Vec<Vec<u32>> = vec![Vec::new(); bands];
    let mut ranges = Vec::with_capacity(prims.len());
    let mut shadow_ranges = Vec::with_capacity(prims.len());
    for (i, p) in prims.iter().enumerate() {
        let b = p.shape.bbox();
        let r = pixel_range(b, gsd, w, h);
        if let Some([_, _, r0, r1]) = r {
            for band in draw.iter_mut().take(r1.div_ceil(BAND)).skip(r0 / BAND) {
                band.push(i as u32);
            }
        }
        ranges.push(r);
        let len = p.height * look.shadow_len;
        let sr = (len > 0.05).then(|| {
            let (dx, dy) = (sx * len, sy * len);
            pixel_range(
                [
                    b[0] + dx.min(0.0),
                    b[1] + dy.min(0.0),
                    b[2] + dx.max(0.0),
                    b[3] + dy.max(0.0),
                ],
                gsd,
                w,
                h,
            )
        });
        let sr = sr.flatten();
        if let Some([_, _, r0, r1]) = sr {
            for band in cast.iter_mut().take(r1.div_ceil(BAND)).skip(r0 / BAND) {
                band.push(i as u32);
            }
        }
        shadow_ranges.push(sr);
    }
    let light = Light {
        towards_sun: look.light,
    };
    let mut rgb = vec![0u8; w * h * 3];
    let mut labels = vec![0u8; w * h];
    rgb.par_chunks_mut(BAND * w * 3)
        .zip(labels.par_chunks_mut(BAND * w))
        .enumerate()
        .for_each(|(band, (rgb_out, lab_out))| {
            let row0 = band * BAND;
            let rows = lab_out.len() / w;
            let n = rows * w;
            let mut colour = vec![[0.0f32; 3]; n];
            let mut height = vec![0.0f32; n];
            let mut shade = vec![false; n];
            let centre = |i: usize| (i as f32 + 0.5) * gsd;
            for r in 0..rows {
                let y = centre(row0 + r);
                for c in 0..w {
                    colour[r * w + c] = grass(look.grass, look.dry_grass, centre(c), y, seed);
                }
            }
            lab_out.fill(class::LOW_VEGETATION);
            for &i in &draw[band] {
                let p = &prims[i as usize];
                let Some([c0, c1, r0, r1]) = ranges[i as usize] else {
                    continue;
                };
                for row in r0.max(row0)..r1.min(row0 + rows) {
                    let y = centre(row);
                    let base = (row - row0) * w;
                    for col in c0..c1 {
                        let x = centre(col);
                        if p.shape.contains(x, y, p.seed) {
                            colour[base + col] = p.shade(x, y, &light);
                            lab_out[base + col] = p.class;
                            height[base + col] = p.height;
                        }
                    }
                }
            }
            for &i in &cast[band] {
                let p = &prims[i as usize];
                let Some([c0, c1, r0, r1]) = shadow_ranges[i as usize] else {
                    continue;
                };
                // Tree canopies float above their trunk: their shadow starts further out.
                let bottom = if p.class == class::TREE {
                    0.4 * p.height
                } else {
                    0.0
                };
                let k = look.shadow_len;
                for row in r0.max(row0)..r1.min(row0 + rows) {
                    let y = centre(row);
                    let base = (row - row0) * w;
                    for col in c0..c1 {
                        let i = base + col;
                        let hp = height[i];
                        if shade[i] || hp >= p.height {
                            continue;
                        }
                        // The sun ray from this pixel is at height hp + s/k after s metres;
                        // it is blocked where that lies within the caster's height range.
                        if let Some((lo, hi)) = p.shape.shadow_interval(centre(col), y, sx, sy) {
                            let lo = lo.max((bottom - hp) * k);
                            let hi = hi.min((p.height - hp - 0.05) * k);
                            shade[i] = lo <= hi;
                        }
                    }
                }
            }
            for k in 0..n {
                let c = colour[k];
                let px = &mut rgb_out[3 * k..3 * k + 3];
                for ch in 0..3 {
                    let mut v = c[ch] * look.tint[ch];
                    if shade[k] {
                        v = v * look.shadow_dark + look.shadow_sky[ch];
                    }
                    px[ch] = v.round().clamp(0.0, 255.0) as u8;
                }
            }
        });
    (
        RgbImage::from_raw(w as u32, h as u32, rgb).expect("buffer sized to the grid"),
        GrayImage::from_raw(w as u32, h as u32, labels).expect("buffer sized to the grid"),
    )
}
