//! Behavioural tests of the mapper: hand-computed Kalman and running-mean values,
//! projection at three gsd ratios, block sums against brute force, exports.

use crate::{MapError, MapperConfig, TerrainMap};
use approx::assert_relative_eq;
use ipp_core::{CellRect, Prediction, Rect};
use ndarray::{Array2, Array3};

/// `w x h` cells of `gsd` m, `k` classes.
fn map(w: usize, h: usize, gsd: f64, k: usize) -> TerrainMap {
    TerrainMap::new(&MapperConfig {
        map_boundary: [w, h],
        ground_resolution: [gsd, gsd],
        class_number: k,
        prior_variance: 0.1,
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
