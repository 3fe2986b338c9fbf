//! Fixed-point storage of the class means: 3 bytes per class and cell instead of 4.
//!
//! A mean is stored as its offset from the prior, `d = mu - 1/K`, in units of
//! [`STEP`] = 2^-22, as a 24-bit two's-complement integer split into a `u16` plane
//! (bits 23..8) and a `u8` plane (bits 7..0). Zero is the prior, so zeroed memory is a
//! prior tile. `|d| < 1` needs 23 bits plus sign, and the quantisation error of one
//! update is at most `STEP / 2` = 1.2e-7: the same absolute accuracy as f32 holds for
//! means in `[0.5, 1)`, and far below the ~1e-4 the maps need. (A `u16` plane alone,
//! step 2^-16, would err by up to 7.6e-6 per update, more than the 1e-6 the
//! hand-computed Kalman tests demand.) Errors do not compound: each update scales the
//! previous error by `1 - g` and adds at most `STEP / 2`.
//!
//! Planar hi/lo arrays (not packed 3-byte records) keep the update loop vectorisable
//! with baseline SSE2.

/// Value of one stored unit.
pub(crate) const STEP: f32 = 1.0 / 4_194_304.0; // 2^-22
/// Units per unit of probability.
pub(crate) const SCALE: f32 = 4_194_304.0; // 2^22
/// Adding 1.5 * 2^23 to an f32 in `[-2^22, 2^22]` rounds it to the nearest integer
/// (ties to even): the sum lies in `[2^23, 2^24)`, where the f32 spacing is exactly 1,
/// so the integer is the sum's mantissa minus that of 1.5 * 2^23. Reading it from the
/// bits keeps the loop in SSE2 integer ops: `f32::round` is a libm call without SSE4.1,
/// and `as i32` (saturating, NaN to 0) compiles to scalar code with branches, which
/// made the update 3x slower.
const ROUND: f32 = 12_582_912.0;

/// The stored offset in units, sign-extended from 24 bits.
#[inline]
pub(crate) fn decode(hi: u16, lo: u8) -> i32 {
    ((u32::from(hi) << 16 | u32::from(lo) << 8) as i32) >> 8
}

/// Rounds `units` (within `[-2^22, 2^22]`) to the nearest integer and splits it.
#[inline]
pub(crate) fn encode(units: f32) -> (u16, u8) {
    let q = (units + ROUND).to_bits().wrapping_sub(ROUND.to_bits()) as i32;
    ((q >> 8) as u16, q as u8)
}

/// Longest run [`kalman_run`] takes (one tile row).
pub(crate) const RUN: usize = crate::TILE;

/// Kalman steps `d += g (z - d)` of a run of stored means (`hi`, `lo`, at most [`RUN`]
/// long) with measurements `z` (clamped to `[0, 1]`, NaN as 0) and per-cell gains.
///
/// Three passes through an f32 staging row: decode, update, encode. One fused loop
/// mixing the 2-, 1- and 4-byte streams measured 2x slower (8 vs 3.7 ms per image),
/// the passes each stream one array at a time and stay in L1.
#[inline]
pub(crate) fn kalman_run(hi: &mut [u16], lo: &mut [u8], z: &[f32], gain: &[f32], prior: f32) {
    let n = hi.len();
    let mut d = [0.0f32; RUN];
    let d = &mut d[..n];
    let (lo, z, gain) = (&mut lo[..n], &z[..n], &gain[..n]);
    for ((d, &h), &l) in d.iter_mut().zip(&*hi).zip(&*lo) {
        *d = decode(h, l) as f32;
    }
    for ((d, &z), &g) in d.iter_mut().zip(z).zip(gain) {
        // This clamp form maps NaN to 0 and vectorises.
        let z = if z > 1.0 {
            1.0
        } else if z >= 0.0 {
            z
        } else {
            0.0
        };
        *d += g * ((z - prior) * SCALE - *d);
    }
    for ((h, l), &d) in hi.iter_mut().zip(lo.iter_mut()).zip(&*d) {
        (*h, *l) = encode(d);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn zero_is_the_prior_and_sign_extends() {
        assert_eq!(decode(0, 0), 0);
        assert_eq!(encode(0.0), (0, 0));
        let (h, l) = encode(-1.0);
        assert_eq!((h, l), (0xFFFF, 0xFF));
        assert_eq!(decode(h, l), -1);
        let (h, l) = encode(-SCALE);
        assert_eq!(decode(h, l) as f32 * STEP, -1.0);
        let (h, l) = encode(SCALE - 1.0);
        assert_eq!(decode(h, l), (1 << 22) - 1);
        // Ties go to even: 2.5 -> 2, 3.5 -> 4.
        assert_eq!(decode(encode(2.5).0, encode(2.5).1), 2);
        assert_eq!(decode(encode(3.5).0, encode(3.5).1), 4);
    }

    proptest! {
        /// Round trip of any offset in [-1, 1) within half a step.
        #[test]
        fn round_trip_within_half_a_step(d in -1.0f32..1.0) {
            let (h, l) = encode(d * SCALE);
            let back = decode(h, l) as f32 * STEP;
            prop_assert!((back - d).abs() <= 0.5 * STEP + 1e-9, "{d} -> {back}");
        }

        /// A run of Kalman updates in fixed point tracks the f64 filter within the bound
        /// `(n/2 + 1) * 2.5e-7` (rounding plus f32 arithmetic per step, each scaled by
        /// `P_n / P_j` later on): 2.5e-5 after 200 updates, well inside ~1e-4.
        #[test]
        fn kalman_run_tracks_f64(k in 2usize..12, zs in proptest::collection::vec((0.0f64..=1.0, 0.0f64..2.0), 1..200)) {
            let prior = 1.0 / k as f64;
            let (mut mu, mut p) = (prior, 0.1f64);
            let (mut h, mut l) = (0u16, 0u8);
            let mut worst = 0.0f64;
            let n = zs.len() as f64;
            for (z, s) in zs {
                let g = p / (p + s + 1e-8);
                mu += g * (z - mu);
                p *= 1.0 - g;
                let (mut hs, mut ls) = ([h], [l]);
                kalman_run(&mut hs, &mut ls, &[z as f32], &[g as f32], prior as f32);
                (h, l) = (hs[0], ls[0]);
                let got = prior + f64::from(decode(h, l)) * f64::from(STEP);
                worst = worst.max((got - mu).abs());
            }
            prop_assert!(worst <= (n / 2.0 + 1.0) * 2.5e-7, "worst error {worst} after {n}");
        }
    }
}
