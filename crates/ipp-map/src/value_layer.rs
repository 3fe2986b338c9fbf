//! A running-mean map of per-pixel values other than the model uncertainty: the
//! novelty scores of representation acquisition (T-RO). Planners need the same
//! projection, lazy tiles and O(1) block sums as the uncertainty map, so the layer is a
//! [`TerrainMap`] of the smallest class count (2, a constant class 0) whose uncertainty
//! channel carries `value - lower_bound` (that channel takes values >= 0): the tuned
//! update kernel serves both maps.

use crate::map::Layer;
use crate::{MapError, MapperConfig, MemoryUsage, SemanticFusion, TerrainMap};
use ipp_core::{CellRect, Prediction, Rect};
use ndarray::{Array2, Array3, ArrayView2};
use std::path::Path;

/// Running mean over hits of per-pixel values, 0 where never observed (the T-RO
/// representation map's prior mean).
#[derive(Debug, Clone)]
pub struct ValueLayer {
    map: TerrainMap,
    lower_bound: f32,
    /// The constant-class prediction of the last update, kept while the image size stays
    /// the same: each update overwrites only its value channel instead of building a
    /// `2 x H x W` class array and a shifted copy of the values for every image.
    scratch: Option<Prediction>,
}

impl ValueLayer {
    /// A layer on the grid of `config` for values `>= lower_bound` (0 for distances,
    /// -1 for a cosine similarity).
    pub fn new(config: &MapperConfig, lower_bound: f32) -> Result<Self, MapError> {
        let one_class = MapperConfig {
            class_number: 2,
            fusion: SemanticFusion::Kalman,
            ..config.clone()
        };
        Ok(Self {
            map: TerrainMap::new(&one_class)?,
            lower_bound,
            scratch: None,
        })
    }

    /// Fuses `values` (`H x W`, image pixels) taken with ground footprint `footprint`,
    /// as [`TerrainMap::update`] fuses the uncertainty. Fails, leaving the layer
    /// unchanged, on a value below the lower bound or not finite, and where the terrain
    /// map's update fails.
    pub fn update(
        &mut self,
        values: ArrayView2<'_, f32>,
        footprint: &Rect,
    ) -> Result<CellRect, MapError> {
        let (height, width) = values.dim();
        if let Some((i, &value)) = values
            .iter()
            .enumerate()
            .find(|&(_, &v)| !(v.is_finite() && v >= self.lower_bound))
        {
            return Err(MapError::InvalidPrediction {
                what: "value",
                index: [0, i / width.max(1), i % width.max(1)],
                value,
                expected: "a finite value at or above the layer's lower bound",
            });
        }
        let mut scratch = match self.scratch.take() {
            Some(p) if p.uncertainty.dim() == (height, width) => p,
            _ => {
                let constant_class =
                    Array3::from_shape_fn(
                        (2, height, width),
                        |(k, _, _)| {
                            if k == 0 { 1.0 } else { 0.0 }
                        },
                    );
                Prediction::new(constant_class, Array2::zeros((height, width)))
                    .map_err(|_| MapError::EmptyPrediction { height, width })?
            }
        };
        let lower_bound = self.lower_bound;
        scratch
            .uncertainty
            .zip_mut_with(&values, |shifted, &v| *shifted = v - lower_bound);
        let updated = self.map.update(&scratch, footprint);
        self.scratch = Some(scratch);
        updated
    }

    /// Sum of the layer over the observed cells of `block`, O(1).
    #[must_use]
    pub fn sum(&self, block: &CellRect) -> f64 {
        let observed = block.intersect(&self.map.grid().all()).len() as f64
            - self.map.unknown_count(block) as f64;
        self.map.uncertainty_sum(block) + f64::from(self.lower_bound) * observed
    }

    /// Cells of `block` never observed.
    #[must_use]
    pub fn unknown_count(&self, block: &CellRect) -> u64 {
        self.map.unknown_count(block)
    }

    /// The mean value at a cell: `Some(0.0)` where never observed, `None` outside the map.
    #[must_use]
    pub fn value(&self, row: usize, col: usize) -> Option<f32> {
        let hits = self.map.hits(row, col)?;
        let stored = self.map.uncertainty(row, col)?;
        Some(if hits == 0 {
            0.0
        } else {
            stored + self.lower_bound
        })
    }

    /// Resident bytes by part, as [`TerrainMap::memory`] counts them.
    #[must_use]
    pub fn memory(&self) -> MemoryUsage {
        self.map.memory()
    }

    /// Heat map through [`crate::viridis`] from the lower bound to the largest value,
    /// grey where never observed.
    pub fn write_png(&self, path: &Path) -> Result<(), MapError> {
        self.map.write_uncertainty_png(path, None)
    }

    /// The layer as an `(H, W)` f32 `.npy`, 0 where never observed.
    pub fn write_npy(&self, path: &Path) -> Result<(), MapError> {
        let offset = self.lower_bound;
        self.map
            .write_layer_npy_with(path, Layer::Uncertainty, |value, hits| {
                if hits == 0 { 0.0 } else { value + offset }
            })
    }

    /// The whole layer in memory (tests and small maps).
    #[must_use]
    pub fn to_array(&self) -> Array2<f32> {
        let grid = self.map.grid();
        Array2::from_shape_fn((grid.height, grid.width), |(r, c)| {
            self.value(r, c).unwrap_or(0.0)
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 4 x 4 cell map at 1 m/cell.
    fn layer(lower_bound: f32) -> ValueLayer {
        let cfg = MapperConfig {
            map_boundary: [4, 4],
            ground_resolution: [1.0, 1.0],
            class_number: 7,
            ..MapperConfig::default()
        };
        ValueLayer::new(&cfg, lower_bound).unwrap()
    }

    /// An image of another size than the one before (the kept prediction is rebuilt)
    /// fuses into the running mean like any other.
    #[test]
    fn images_of_changing_size_fuse_alike() {
        let mut l = layer(0.0);
        let footprint = Rect::new(0.0, 0.0, 4.0, 4.0);
        // 2 x 2 pixels of 0.25 over 4 x 4 cells, then one pixel per cell.
        l.update(Array2::from_elem((2, 2), 0.25f32).view(), &footprint)
            .unwrap();
        let large = Array2::from_shape_fn((4, 4), |(r, c)| (r * 4 + c) as f32 / 16.0);
        l.update(large.view(), &footprint).unwrap();
        for (r, c) in [(0, 0), (1, 2), (3, 3)] {
            let expected = (0.25 + large[(r, c)]) / 2.0;
            assert!(
                (l.value(r, c).unwrap() - expected).abs() < 1e-6,
                "cell ({r}, {c})"
            );
        }
    }

    #[test]
    fn running_mean_over_hits_with_a_negative_lower_bound() {
        let mut l = layer(-1.0);
        // A 2 x 2 image over the top-left 2 x 2 cells: one pixel per cell.
        let first = ndarray::arr2(&[[0.5f32, -0.5], [0.0, 1.0]]);
        l.update(first.view(), &Rect::new(0.0, 0.0, 2.0, 2.0))
            .unwrap();
        let second = Array2::from_elem((2, 2), -1.0f32);
        l.update(second.view(), &Rect::new(1.0, 1.0, 3.0, 3.0))
            .unwrap();
        // Cell (1, 1) saw 1.0 then -1.0; (1, 2) saw only -1.0; (3, 3) nothing.
        assert_eq!(l.value(0, 0), Some(0.5));
        assert_eq!(l.value(0, 1), Some(-0.5));
        assert_eq!(l.value(1, 1), Some(0.0));
        assert_eq!(l.value(1, 2), Some(-1.0));
        assert_eq!(l.value(3, 3), Some(0.0));
        assert_eq!(l.value(4, 0), None);
        let all = CellRect {
            r0: 0,
            r1: 4,
            c0: 0,
            c1: 4,
        };
        // 0.5 - 0.5 + 0 + 0 (cell 1,1) + three -1 cells of the second image.
        assert!((l.sum(&all) - (-3.0)).abs() < 1e-6, "{}", l.sum(&all));
        assert_eq!(l.unknown_count(&all), 16 - 7);
        assert_eq!(l.to_array()[(1, 2)], -1.0);
    }

    #[test]
    fn values_below_the_bound_or_not_finite_are_rejected_unchanged() {
        let mut l = layer(0.0);
        let fp = Rect::new(0.0, 0.0, 2.0, 2.0);
        for bad in [-0.1f32, f32::NAN, f32::INFINITY] {
            let v = ndarray::arr2(&[[0.5f32, bad], [0.0, 1.0]]);
            let err = l.update(v.view(), &fp).unwrap_err();
            assert!(err.to_string().contains("value"), "{err}");
        }
        assert_eq!(
            l.unknown_count(&CellRect {
                r0: 0,
                r1: 4,
                c0: 0,
                c1: 4
            }),
            16
        );
    }

    #[test]
    fn npy_export_holds_the_values_and_zero_where_unobserved() {
        let mut l = layer(-1.0);
        let v = Array2::from_elem((2, 2), -0.25f32);
        l.update(v.view(), &Rect::new(0.0, 0.0, 2.0, 2.0)).unwrap();
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("representation.npy");
        l.write_npy(&path).unwrap();
        let back: Array2<f32> = ndarray_npy::read_npy(&path).unwrap();
        assert_eq!(back, l.to_array());
        assert_eq!(back[(0, 0)], -0.25);
        assert_eq!(back[(3, 3)], 0.0);
        l.write_png(&dir.path().join("representation.png")).unwrap();
    }
}
