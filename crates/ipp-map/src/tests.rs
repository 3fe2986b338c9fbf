//! Behavioural tests of the mapper: hand-computed Kalman, log-odds and running-mean
//! values, projection at three gsd ratios, block sums against brute force, exports.

use crate::{MapError, MapperConfig, SemanticFusion, TerrainMap};
use approx::assert_relative_eq;
use ipp_core::{CellRect, Prediction, Rect};
use ndarray::{Array2, Array3};

/// `w x h` cells of `gsd` m, `k` classes, Kalman fusion.
fn map(w: usize, h: usize, gsd: f64, k: usize) -> TerrainMap {
    map_fused(w, h, gsd, k, SemanticFusion::Kalman)
}

/// [`map`] with the fusion rule `fusion`.
fn map_fused(w: usize, h: usize, gsd: f64, k: usize, fusion: SemanticFusion) -> TerrainMap {
    TerrainMap::new(&MapperConfig {
        map_boundary: [w, h],
        ground_resolution: [gsd, gsd],
        class_number: k,
        prior_variance: 0.1,
        fusion,
        ..MapperConfig::default()
    })
    .unwrap()
}

/// A uniform prediction: every pixel has probabilities `p` and uncertainty `u`.
fn uniform(p: &[f32], u: f32, h: usize, w: usize) -> Prediction {
    let probs = Array3::from_shape_fn((p.len(), h, w), |(k, _, _)| p[k]);
    Prediction::new(probs, Array2::from_elem((h, w), u)).unwrap()
}

#[test]
fn kalman_update_hand_computed() {
    let mut m = map(8, 8, 1.0, 2);
    let pred = uniform(&[0.9, 0.1], 0.3, 4, 4);
    m.update(&pred, &Rect::new(0.0, 0.0, 4.0, 4.0)).unwrap();
    // g = 0.1 / (0.1 + 0.3 + 1e-8) = 0.25; mu = 0.5 + 0.25 (0.9 - 0.5) = 0.6; P = 0.075.
    assert_relative_eq!(m.mean(0, 1, 1).unwrap(), 0.6, epsilon = 1e-6);
    assert_relative_eq!(m.mean(1, 1, 1).unwrap(), 0.4, epsilon = 1e-6);
    assert_relative_eq!(m.variance(1, 1).unwrap(), 0.075, epsilon = 1e-7);
    m.update(&pred, &Rect::new(0.0, 0.0, 4.0, 4.0)).unwrap();
    // g = 0.075 / 0.375 = 0.2; mu = 0.6 + 0.2 * 0.3 = 0.66; P = 0.06.
    assert_relative_eq!(m.mean(0, 3, 3).unwrap(), 0.66, epsilon = 1e-6);
    assert_relative_eq!(m.variance(3, 3).unwrap(), 0.06, epsilon = 1e-7);
    // Outside the footprint: the prior.
    assert_relative_eq!(m.mean(0, 5, 5).unwrap(), 0.5);
    assert_relative_eq!(m.variance(5, 5).unwrap(), 0.1);
    assert_eq!(m.hits(3, 3), Some(2));
    assert_eq!(m.hits(4, 4), Some(0));
}

#[test]
fn log_odds_update_hand_computed() {
    let mut m = map_fused(8, 8, 1.0, 3, SemanticFusion::LogOdds);
    let fp = Rect::new(0.0, 0.0, 4.0, 4.0);
    // l0 = ln((1/3) / (2/3)) = ln(1/2). From l = l0, one update gives l = ln(p / (1 - p)):
    // the fused probability is the measurement itself.
    m.update(&uniform(&[0.7, 0.2, 0.1], 0.3, 4, 4), &fp)
        .unwrap();
    for (k, p) in [0.7, 0.2, 0.1].into_iter().enumerate() {
        assert_relative_eq!(m.mean(k, 1, 1).unwrap(), p, epsilon = 1e-6);
    }
    // Second: l += ln(p / (1 - p)) - ln(1/2), so the odds multiply by 2 p / (1 - p):
    // class 0: 7/3 * 2 * 0.6/0.4 = 7 -> 7/8; class 1: 1/4 * 2 * 3/7 = 3/14 -> 3/17;
    // class 2: 1/9 * 2 * 1/9 = 2/81 -> 2/83. The (very different) uncertainty is unused.
    m.update(&uniform(&[0.6, 0.3, 0.1], 5.0, 4, 4), &fp)
        .unwrap();
    for (k, p) in [7.0 / 8.0, 3.0 / 17.0, 2.0 / 83.0].into_iter().enumerate() {
        assert_relative_eq!(m.mean(k, 3, 3).unwrap(), p, epsilon = 1e-6);
    }
    // Per-class sigmoids: the fused values need not sum to 1.
    let total: f32 = (0..3).map(|k| m.mean(k, 3, 3).unwrap()).sum();
    assert_relative_eq!(total, 7.0 / 8.0 + 3.0 / 17.0 + 2.0 / 83.0, epsilon = 1e-6);
    // The variance layer is the constant prior; uncertainty and hits as under Kalman.
    assert_eq!(m.variance(3, 3), Some(0.1));
    assert_relative_eq!(m.uncertainty(3, 3).unwrap(), 2.65, epsilon = 1e-6);
    assert_eq!(m.hits(3, 3), Some(2));
    // Outside the footprint: the prior 1/K.
    assert_relative_eq!(m.mean(2, 5, 5).unwrap(), 1.0 / 3.0, epsilon = 1e-7);
    assert_eq!(m.variance(5, 5), Some(0.1));
    assert_eq!(m.variance(8, 0), None);
    assert_eq!(m.mean(3, 0, 0), None);
}

#[test]
fn log_odds_clips_certain_and_invalid_probabilities() {
    let mut m = map_fused(4, 4, 1.0, 3, SemanticFusion::LogOdds);
    let fp = Rect::new(0.0, 0.0, 2.0, 2.0);
    // Clipped to (1 - 1e-6, 1e-6, 1e-6) (NaN as 0) and renormalised by their sum 1 + 1e-6:
    // class 0 has odds (1 - 1e-6) / 2e-6 = 499 999.5, p = 0.999998; the others
    // 1e-6 / 1 -> p = 1e-6 / (1 + 1e-6).
    let certain = uniform(&[1.0, 0.0, f32::NAN], 0.1, 2, 2);
    m.update(&certain, &fp).unwrap();
    assert_relative_eq!(m.mean(0, 0, 0).unwrap(), 0.999_998, epsilon = 1e-7);
    for k in [1, 2] {
        assert_relative_eq!(
            m.mean(k, 1, 1).unwrap(),
            1e-6 / (1.0 + 1e-6),
            max_relative = 1e-5
        );
    }
    // Again: the odds multiply by 2 x the measured odds (prior odds 1/2), all finite:
    // 2e-12 for the empty classes; class 0 rounds to 1 in f32.
    m.update(&certain, &fp).unwrap();
    for k in [1, 2] {
        assert_relative_eq!(m.mean(k, 1, 1).unwrap(), 2e-12, max_relative = 1e-4);
    }
    assert_eq!(m.mean(0, 1, 1), Some(1.0));
}

#[test]
fn log_odds_argmax_follows_the_evidence_not_the_uncertainty() {
    // Kalman weights a confident (low-MI) measurement far more than an uncertain one;
    // log-odds ignores MI. Class 0 measured at 0.9 with MI 1.0, then class 1 at 0.6
    // with MI 0.0001: Kalman follows the second, log-odds keeps class 0 (odds of class
    // 0: 9 * 2 * 0.2 / 0.8 = 4.5 -> 9/11; of class 1: 1/19 * 2 * 1.5 = 3/19 -> 3/22).
    let fp = Rect::new(0.0, 0.0, 2.0, 2.0);
    let first = uniform(&[0.9, 0.05, 0.05], 1.0, 2, 2);
    let second = uniform(&[0.2, 0.6, 0.2], 1e-4, 2, 2);
    let argmax = |m: &TerrainMap| {
        (0..3)
            .max_by(|&a, &b| {
                m.mean(a, 0, 0)
                    .unwrap()
                    .total_cmp(&m.mean(b, 0, 0).unwrap())
            })
            .unwrap()
    };
    let mut kalman = map(2, 2, 1.0, 3);
    let mut log_odds = map_fused(2, 2, 1.0, 3, SemanticFusion::LogOdds);
    for m in [&mut kalman, &mut log_odds] {
        m.update(&first, &fp).unwrap();
        m.update(&second, &fp).unwrap();
    }
    assert_eq!(argmax(&kalman), 1);
    assert_eq!(argmax(&log_odds), 0);
    assert_relative_eq!(log_odds.mean(0, 1, 1).unwrap(), 9.0 / 11.0, epsilon = 1e-6);
    assert_relative_eq!(log_odds.mean(1, 1, 1).unwrap(), 3.0 / 22.0, epsilon = 1e-6);
}

#[test]
fn running_mean_is_true_mean() {
    let mut m = map(4, 4, 1.0, 2);
    let fp = Rect::new(0.0, 0.0, 2.0, 2.0);
    for (i, u) in [0.9f32, 0.3, 0.6, 0.2].into_iter().enumerate() {
        m.update(&uniform(&[0.5, 0.5], u, 2, 2), &fp).unwrap();
        let expected = [0.9, 0.6, 0.6, 0.5][i];
        assert_relative_eq!(m.uncertainty(1, 1).unwrap(), expected, epsilon = 1e-6);
        assert_eq!(m.hits(1, 1), Some(i as u32 + 1));
    }
    // The reference's (old + new) / n would give ((0.9+0.3)/2 + 0.6)/3 ... = 0.25 here.
    assert_eq!(m.uncertainty(2, 2), Some(0.0));
    let all = CellRect {
        r0: 0,
        c0: 0,
        r1: 4,
        c1: 4,
    };
    assert_relative_eq!(m.uncertainty_sum(&all), 4.0 * 0.5, epsilon = 1e-6);
    assert_eq!(m.hits_sum(&all), 16);
    assert_eq!(m.unknown_count(&all), 12);
}

#[test]
fn errors_name_the_problem() {
    let mut m = map(10, 10, 1.0, 3);
    let err = m
        .update(
            &uniform(&[0.5, 0.5], 0.1, 2, 2),
            &Rect::new(0.0, 0.0, 2.0, 2.0),
        )
        .unwrap_err();
    assert!(
        matches!(
            err,
            MapError::ClassMismatch {
                prediction: 2,
                map: 3
            }
        ),
        "{err}"
    );
    let pred = uniform(&[0.2, 0.3, 0.5], 0.1, 2, 2);
    let err = m
        .update(&pred, &Rect::new(5.0, 5.0, 11.0, 9.0))
        .unwrap_err();
    assert!(err.to_string().contains("leaves the map"), "{err}");
    let err = m.update(&pred, &Rect::new(5.0, 5.0, 5.2, 5.2)).unwrap_err();
    assert!(matches!(err, MapError::EmptyFootprint { .. }), "{err}");
    let bad = uniform(&[0.2, 0.3, 0.5], -0.1, 2, 2);
    let err = m.update(&bad, &Rect::new(0.0, 0.0, 2.0, 2.0)).unwrap_err();
    assert!(
        err.to_string().contains("uncertainty at [0, 0, 0] is -0.1"),
        "{err}"
    );
    assert_eq!(m.updates(), 0);
}

/// Two classes; class 0 has probability `p(i, j)`, uncertainty `u(i, j)`.
fn varying(
    h: usize,
    w: usize,
    p: impl Fn(usize, usize) -> f32,
    u: impl Fn(usize, usize) -> f32,
) -> Prediction {
    let probs = Array3::from_shape_fn(
        (2, h, w),
        |(k, i, j)| if k == 0 { p(i, j) } else { 1.0 - p(i, j) },
    );
    Prediction::new(probs, Array2::from_shape_fn((h, w), |(i, j)| u(i, j))).unwrap()
}

/// Posterior of one Kalman update from the prior (P0 = 0.1, K = 2) with measurement `z`, `u`.
fn one_update(z: f32, u: f32) -> (f32, f32) {
    let g = 0.1 / (0.1 + u + 1e-8);
    (0.5 + g * (z - 0.5), (1.0 - g) * 0.1)
}

fn assert_cell(m: &TerrainMap, r: usize, c: usize, z: f32, u: f32) {
    let (mean, var) = one_update(z, u);
    assert_relative_eq!(m.mean(0, r, c).unwrap(), mean, epsilon = 1e-5);
    assert_relative_eq!(m.variance(r, c).unwrap(), var, epsilon = 1e-6);
    assert_relative_eq!(m.uncertainty(r, c).unwrap(), u, epsilon = 1e-6);
    assert_eq!(m.hits(r, c), Some(1), "cell ({r}, {c})");
}

/// Every cell of `block` hit exactly once, nothing else hit.
fn assert_hit_once(m: &TerrainMap, block: CellRect) {
    let g = *m.grid();
    for r in 0..g.height {
        for c in 0..g.width {
            let inside = (block.r0..block.r1).contains(&r) && (block.c0..block.c1).contains(&c);
            assert_eq!(m.hits(r, c), Some(u32::from(inside)), "cell ({r}, {c})");
        }
    }
    assert_eq!(m.hits_sum(&g.all()), block.len() as u64);
}

#[test]
fn projection_map_coarser_than_image_averages_into_one_update() {
    // 8 x 8 pixels of 0.5 m onto 1 m cells: 2 x 2 pixels per cell.
    let mut m = map(6, 6, 1.0, 2);
    let p = |i: usize, j: usize| (i * 8 + j) as f32 / 63.0;
    let u = |i: usize, j: usize| 0.05 * (i + j) as f32;
    let block = m
        .update(&varying(8, 8, p, u), &Rect::new(1.0, 2.0, 5.0, 6.0))
        .unwrap();
    assert_eq!(
        block,
        CellRect {
            r0: 2,
            c0: 1,
            r1: 6,
            c1: 5
        }
    );
    assert_hit_once(&m, block);
    for br in 0..4 {
        for bc in 0..4 {
            let px = [(0, 0), (0, 1), (1, 0), (1, 1)].map(|(di, dj)| (2 * br + di, 2 * bc + dj));
            let z = px.iter().map(|&(i, j)| p(i, j)).sum::<f32>() / 4.0;
            let mu = px.iter().map(|&(i, j)| u(i, j)).sum::<f32>() / 4.0;
            assert_cell(&m, 2 + br, 1 + bc, z, mu);
        }
    }
}

#[test]
fn projection_uneven_coarse_ratio_uses_every_pixel_once() {
    // 5 pixels of 0.4 m across 2 cells of 1 m: centres 0.2 0.6 | 1.0 1.4 1.8.
    let mut m = map(2, 1, 1.0, 2);
    let p = |_: usize, j: usize| [0.1, 0.3, 0.5, 0.7, 0.9][j];
    m.update(
        &varying(1, 5, p, |_, _| 0.2),
        &Rect::new(0.0, 0.0, 2.0, 0.4),
    )
    .unwrap_err();
    // A 0.4 m tall footprint covers no 1 m cell centre; use the full cell height.
    m.update(
        &varying(1, 5, p, |_, _| 0.2),
        &Rect::new(0.0, 0.0, 2.0, 1.0),
    )
    .unwrap();
    assert_cell(&m, 0, 0, 0.2, 0.2);
    assert_cell(&m, 0, 1, 0.7, 0.2);
}

#[test]
fn projection_one_to_one_is_exact() {
    let mut m = map(9, 7, 1.0, 2);
    let p = |i: usize, j: usize| (i * 4 + j) as f32 / 15.0;
    let u = |i: usize, j: usize| 0.1 + 0.01 * (i * 4 + j) as f32;
    // Offset by 0.3 m: cell centres still fall one per pixel.
    let block = m
        .update(&varying(4, 4, p, u), &Rect::new(2.3, 1.3, 6.3, 5.3))
        .unwrap();
    assert_eq!(
        block,
        CellRect {
            r0: 1,
            c0: 2,
            r1: 5,
            c1: 6
        }
    );
    assert_hit_once(&m, block);
    for i in 0..4 {
        for j in 0..4 {
            assert_cell(&m, 1 + i, 2 + j, p(i, j), u(i, j));
        }
    }
}

#[test]
fn projection_map_finer_than_image_loses_no_duplicate_hit() {
    // 2 x 2 pixels of 1 m onto 0.25 m cells: every pixel feeds 4 x 4 cells, each once.
    let mut m = map(10, 10, 0.25, 2);
    let p = |i: usize, j: usize| [[0.2, 0.4], [0.6, 0.8]][i][j];
    let u = |i: usize, j: usize| [[0.1, 0.2], [0.3, 0.4]][i][j];
    let block = m
        .update(&varying(2, 2, p, u), &Rect::new(0.25, 0.5, 2.25, 2.5))
        .unwrap();
    assert_eq!(
        block,
        CellRect {
            r0: 2,
            c0: 1,
            r1: 10,
            c1: 9
        }
    );
    assert_hit_once(&m, block);
    for br in 0..8 {
        for bc in 0..8 {
            assert_cell(&m, 2 + br, 1 + bc, p(br / 4, bc / 4), u(br / 4, bc / 4));
        }
    }
    // Uneven: 3 pixels of 4/3 m over 4 cells; centres land in cells 0, 2, 3 and
    // cell 1 takes the pixel nearest its centre (pixel 1).
    let mut m = map(4, 4, 1.0, 2);
    let p = |_: usize, j: usize| [0.1, 0.5, 0.9][j];
    let block = m
        .update(
            &varying(3, 3, p, |_, _| 0.3),
            &Rect::new(0.0, 0.0, 4.0, 4.0),
        )
        .unwrap();
    assert_hit_once(&m, block);
    for (c, z) in [0.1, 0.5, 0.5, 0.9].into_iter().enumerate() {
        assert_cell(&m, 0, c, z, 0.3);
    }
}

#[test]
fn export_round_trips_through_npy_and_png() {
    for fusion in [SemanticFusion::Kalman, SemanticFusion::LogOdds] {
        export_round_trips(fusion);
    }
}

/// The exports hold what the accessors return, and the semantic PNG is their argmax.
fn export_round_trips(fusion: SemanticFusion) {
    use ndarray_npy::read_npy;
    let mut m = map_fused(70, 130, 1.0, 3, fusion);
    let probs = Array3::from_shape_fn((3, 20, 30), |(k, i, j)| {
        [0.2, 0.5, 0.3][(k + i / 10 + j / 15) % 3]
    });
    let pred = Prediction::new(
        probs,
        Array2::from_shape_fn((20, 30), |(i, j)| 0.01 * (i + j) as f32),
    )
    .unwrap();
    m.update(&pred, &Rect::new(50.0, 100.0, 75.0, 130.0))
        .unwrap_err();
    m.update(&pred, &Rect::new(40.0, 100.0, 70.0, 120.0))
        .unwrap();
    m.update(&pred, &Rect::new(30.0, 60.0, 60.0, 80.0)).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let palette = ipp_core::Palette::new(
        ["a", "b", "c"]
            .iter()
            .zip([[10, 0, 0], [0, 20, 0], [0, 0, 30]])
            .map(|(n, colour)| ipp_core::PaletteEntry {
                name: n.to_string(),
                colour,
            })
            .collect(),
    )
    .unwrap();
    let files = m.export(dir.path(), &palette).unwrap();
    let semantic: Array3<f32> = read_npy(&files.semantic_npy).unwrap();
    let variance: Array2<f32> = read_npy(&files.variance_npy).unwrap();
    let uncertainty: Array2<f32> = read_npy(&files.uncertainty_npy).unwrap();
    let hits: Array2<u32> = read_npy(&files.hits_npy).unwrap();
    assert_eq!(semantic.dim(), (3, 130, 70));
    let png = image::open(&files.semantic_png).unwrap().to_rgb8();
    let heat = image::open(&files.uncertainty_png).unwrap().to_rgb8();
    assert_eq!(png.dimensions(), (70, 130));
    for r in 0..130 {
        for c in 0..70 {
            for k in 0..3 {
                assert_eq!(semantic[(k, r, c)], m.mean(k, r, c).unwrap());
            }
            assert_eq!(variance[(r, c)], m.variance(r, c).unwrap());
            assert_eq!(uncertainty[(r, c)], m.uncertainty(r, c).unwrap());
            assert_eq!(hits[(r, c)], m.hits(r, c).unwrap());
            let best = (0..3)
                .max_by(|&a, &b| semantic[(a, r, c)].total_cmp(&semantic[(b, r, c)]))
                .unwrap();
            let expected = if hits[(r, c)] == 0 {
                crate::UNOBSERVED_COLOUR
            } else {
                palette.colour(best as u8).unwrap()
            };
            assert_eq!(png.get_pixel(c as u32, r as u32).0, expected, "({r}, {c})");
            if hits[(r, c)] == 0 {
                assert_eq!(
                    heat.get_pixel(c as u32, r as u32).0,
                    crate::UNOBSERVED_COLOUR
                );
            }
        }
    }
    assert_eq!(hits[(110, 45)], 1);
    assert_eq!(hits[(70, 45)], 1);
    assert_eq!(hits[(0, 0)], 0);
    // No temporary files are left behind.
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 9);
    // A folder that cannot be made (its parent is a file) fails with the path.
    let err = m
        .write_hits_npy(&dir.path().join("hits.npy/inside.npy"))
        .unwrap_err();
    assert!(err.to_string().contains("inside.npy"), "{err}");
}

#[test]
fn viridis_matches_reference_endpoints_and_is_monotone_in_lightness() {
    let lut = crate::viridis();
    // matplotlib viridis: first (68, 1, 84), middle (33, 145, 140), last (253, 231, 37).
    for (got, want) in [
        (lut[0], [68, 1, 84]),
        (lut[128], [33, 145, 140]),
        (lut[255], [253, 231, 37]),
    ] {
        for ch in 0..3 {
            assert!(
                (i32::from(got[ch]) - want[ch]).abs() <= 4,
                "{got:?} vs {want:?}"
            );
        }
    }
    let luma =
        |c: [u8; 3]| 0.2126 * f64::from(c[0]) + 0.7152 * f64::from(c[1]) + 0.0722 * f64::from(c[2]);
    assert!(lut.windows(2).all(|w| luma(w[1]) >= luma(w[0]) - 0.5));
}

mod properties {
    use super::*;
    use proptest::prelude::*;

    /// One 1:1 update: footprint cell origin, size, per-pixel class-0 weights and uncertainty.
    fn update_strategy() -> impl Strategy<Value = (usize, usize, usize, usize, Vec<f32>, Vec<f32>)>
    {
        (0usize..100, 0usize..80, 1usize..40, 1usize..40).prop_flat_map(|(c0, r0, w, h)| {
            let n = w * h;
            (
                Just(c0),
                Just(r0),
                Just(w),
                Just(h),
                proptest::collection::vec(0.0f32..=1.0, n),
                proptest::collection::vec(0.0f32..2.0, n),
            )
        })
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(48))]
        /// Against a dense brute-force model: means stay in [0, 1], the variance never
        /// grows, hits and the uncertainty running mean match, and every block sum
        /// (uncertainty, hits, unknown) equals its brute-force value.
        #[test]
        fn map_matches_dense_model(updates in proptest::collection::vec(update_strategy(), 1..6),
                                   probe in (0usize..140, 0usize..140, 0usize..140, 0usize..140)) {
            let (w, h) = (130, 110);
            let mut m = map(w, h, 1.0, 2);
            let mut hits = vec![0u32; w * h];
            let mut unc = vec![0.0f64; w * h];
            let mut prev_var = vec![0.1f32; w * h];
            for (c0, r0, bw, bh, p, u) in updates {
                let (bw, bh) = (bw.min(w - c0.min(w - 1)), bh.min(h - r0.min(h - 1)));
                let (c0, r0) = (c0.min(w - 1), r0.min(h - 1));
                let probs = Array3::from_shape_fn((2, bh, bw), |(k, i, j)| {
                    let v = p[i * bw + j];
                    if k == 0 { v } else { 1.0 - v }
                });
                let mi = Array2::from_shape_fn((bh, bw), |(i, j)| u[i * bw + j]);
                let fp = Rect::new(c0 as f64, r0 as f64, (c0 + bw) as f64, (r0 + bh) as f64);
                m.update(&Prediction::new(probs, mi).unwrap(), &fp).unwrap();
                for i in 0..bh {
                    for j in 0..bw {
                        let cell = (r0 + i) * w + c0 + j;
                        hits[cell] += 1;
                        unc[cell] += (f64::from(u[i * bw + j]) - unc[cell]) / f64::from(hits[cell]);
                    }
                }
                for r in 0..h {
                    for c in 0..w {
                        let var = m.variance(r, c).unwrap();
                        prop_assert!(var <= prev_var[r * w + c]);
                        prev_var[r * w + c] = var;
                        for k in 0..2 {
                            let mean = m.mean(k, r, c).unwrap();
                            prop_assert!((-1e-6..=1.0 + 1e-6).contains(&mean), "mean {mean}");
                        }
                    }
                }
            }
            for r in 0..h {
                for c in 0..w {
                    prop_assert_eq!(m.hits(r, c).unwrap(), hits[r * w + c]);
                    prop_assert!((f64::from(m.uncertainty(r, c).unwrap()) - unc[r * w + c]).abs() < 1e-5);
                }
            }
            let (a, b, cc, d) = probe;
            let block = CellRect { r0: a.min(b), r1: a.max(b), c0: cc.min(d), c1: cc.max(d) };
            let clamped = block.intersect(&m.grid().all());
            let (mut su, mut sh, mut sk) = (0.0f64, 0u64, 0u64);
            for r in clamped.r0..clamped.r1 {
                for c in clamped.c0..clamped.c1 {
                    su += f64::from(m.uncertainty(r, c).unwrap());
                    sh += u64::from(hits[r * w + c]);
                    sk += u64::from(hits[r * w + c] == 0);
                }
            }
            let stats = m.footprint_stats(&block);
            prop_assert!((stats.uncertainty - su).abs() < 1e-6 * (1.0 + su), "{} vs {su}", stats.uncertainty);
            prop_assert_eq!(stats.hits, sh);
            prop_assert_eq!(stats.unknown, sk);
            prop_assert_eq!(stats.cells, clamped.len() as u64);
            prop_assert_eq!(m.observed_cells(), hits.iter().filter(|&&n| n > 0).count() as u64);
        }
    }
}

/// Band tables are resident from init only for maps of moderate size: a huge map's
/// (2.7 GB for 60 000 x 60 000 cells) fault in when written, so a small observed
/// part of it costs little.
#[test]
fn huge_map_tables_stay_lazy() {
    let before = ipp_core::measure::rss_bytes();
    let mut m = map(60_000, 60_000, 0.15, 7);
    let p = uniform(&[0.4, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1], 0.3, 40, 40);
    m.update(&p, &Rect::new(30.0, 30.0, 36.0, 36.0)).unwrap();
    assert_eq!(m.hits(210, 210), Some(1));
    assert!(
        m.memory().index > 2 << 30,
        "the tables are {} B",
        m.memory().index
    );
    if let (Some(before), Some(after)) = (before, ipp_core::measure::rss_bytes()) {
        let grown = after.saturating_sub(before);
        assert!(grown < 512 << 20, "RSS grew by {grown} B");
    }
}

/// Train counts: each labelled footprint adds 1 over its cells, across tiles; block sums
/// are exact, the semantic layers and hits untouched, exports and memory include them.
#[test]
fn train_counts_sum_over_blocks_and_export() {
    let mut m = map(150, 100, 1.0, 7);
    assert_eq!(m.train_count_sum(&m.grid().all()), 0);
    let before = m.memory().total();
    // Cells 0..4 x 0..4 and, across the tile border at 64, rows 2..6 x cols 60..70.
    m.add_train_count(&Rect::new(0.0, 0.0, 4.0, 4.0)).unwrap();
    m.add_train_count(&Rect::new(60.0, 2.0, 70.0, 6.0)).unwrap();
    m.add_train_count(&Rect::new(2.0, 2.0, 4.0, 4.0)).unwrap();
    assert_eq!(m.train_updates(), 3);
    assert_eq!((m.updates(), m.hits_sum(&m.grid().all())), (0, 0));
    assert_eq!(m.train_count(3, 3), Some(2));
    assert_eq!(m.train_count(0, 0), Some(1));
    assert_eq!(m.train_count(5, 65), Some(1));
    assert_eq!(m.train_count(6, 65), Some(0));
    assert_eq!(m.train_count(100, 0), None);
    // 16 + 40 + 4 cells in all; the 3x3 block r 1..4, c 1..4 holds 9 + 4 (the overlap).
    assert_eq!(m.train_count_sum(&m.grid().all()), 60);
    let block = CellRect {
        r0: 1,
        c0: 1,
        r1: 4,
        c1: 4,
    };
    assert_eq!(m.train_count_sum(&block), 13);
    let border = CellRect {
        r0: 0,
        c0: 62,
        r1: 100,
        c1: 66,
    };
    assert_eq!(m.train_count_sum(&border), 16);
    assert!(m.memory().total() > before);
    assert!(matches!(
        m.add_train_count(&Rect::new(140.0, 0.0, 160.0, 4.0)),
        Err(MapError::FootprintOutside { .. })
    ));
    assert_eq!(m.train_updates(), 3);

    let dir = tempfile::tempdir().unwrap();
    let files = m
        .export_with_suffix(dir.path(), &ipp_core::Palette::potsdam(), "_prior")
        .unwrap();
    assert_eq!(
        files.train_count_npy,
        dir.path().join("train_count_prior.npy")
    );
    let counts: Array2<u32> = ndarray_npy::read_npy(&files.train_count_npy).unwrap();
    assert_eq!(counts.dim(), (100, 150));
    assert_eq!(counts.iter().map(|&v| u64::from(v)).sum::<u64>(), 60);
    assert_eq!(counts[(3, 3)], 2);
    let png = image::open(&files.train_count_png).unwrap().to_luma8();
    assert_eq!(
        (png.get_pixel(3, 3).0[0], png.get_pixel(0, 0).0[0]),
        (255, 127)
    );
}
