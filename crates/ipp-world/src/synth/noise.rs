//! Cheap deterministic noise: integer hashing, value noise and fBm, all in world
//! metres so textures look the same at any gsd.

/// 32-bit avalanche hash of two lattice coordinates and a seed.
#[inline]
#[must_use]
pub fn hash(x: i32, y: i32, seed: u32) -> u32 {
    let mut h = (x as u32).wrapping_mul(0x8da6_b343)
        ^ (y as u32).wrapping_mul(0xd816_3841)
        ^ seed.wrapping_mul(0xcb1a_b31f);
    h ^= h >> 15;
    h = h.wrapping_mul(0x2c1b_3c6d);
    h ^= h >> 12;
    h = h.wrapping_mul(0x297a_2d39);
    h ^ (h >> 15)
}

/// Uniform value in `[0, 1)` for a lattice point.
#[inline]
#[must_use]
pub fn hash01(x: i32, y: i32, seed: u32) -> f32 {
    (hash(x, y, seed) >> 8) as f32 * (1.0 / 16_777_216.0)
}

/// Smooth value noise in `[0, 1)` with features of size `scale` metres.
#[inline]
#[must_use]
pub fn value(x: f32, y: f32, scale: f32, seed: u32) -> f32 {
    let (u, v) = (x / scale, y / scale);
    let (fx, fy) = (u.floor(), v.floor());
    let (ix, iy) = (fx as i32, fy as i32);
    let (tx, ty) = (u - fx, v - fy);
    let (sx, sy) = (tx * tx * (3.0 - 2.0 * tx), ty * ty * (3.0 - 2.0 * ty));
    let a = hash01(ix, iy, seed);
    let b = hash01(ix + 1, iy, seed);
    let c = hash01(ix, iy + 1, seed);
    let d = hash01(ix + 1, iy + 1, seed);
    let top = a + (b - a) * sx;
    let bottom = c + (d - c) * sx;
    top + (bottom - top) * sy
}

/// Two-octave fractal noise in `[0, 1)`.
#[inline]
#[must_use]
pub fn fbm(x: f32, y: f32, scale: f32, seed: u32) -> f32 {
    (value(x, y, scale, seed) * 2.0 + value(x, y, scale * 0.45, seed ^ 0x9e37)) / 3.0
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn noise_is_deterministic_bounded_and_smooth() {
        let mut lo = 1.0f32;
        let mut hi = 0.0f32;
        for i in 0..2000 {
            let (x, y) = (i as f32 * 0.37, i as f32 * 0.11);
            let v = fbm(x, y, 5.0, 3);
            assert_eq!(v, fbm(x, y, 5.0, 3));
            lo = lo.min(v);
            hi = hi.max(v);
            // Lipschitz-ish: a 1 cm step changes 5 m noise very little.
            assert!((value(x, y, 5.0, 1) - value(x + 0.01, y, 5.0, 1)).abs() < 0.02);
        }
        assert!(lo >= 0.0 && hi < 1.0 && hi - lo > 0.5, "{lo} {hi}");
        assert_ne!(hash(1, 2, 3), hash(2, 1, 3));
    }
}
