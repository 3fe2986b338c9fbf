//! The map seen through a camera: its layers at an image's pixels, each pixel taking the
//! cell under its centre. This is how the semi-supervised successor (RA-L 2024) reads
//! the map for its map-ranked pixel labels and its pseudo labels (the reference crops
//! the footprint's cells and resizes them bilinearly to the sensor resolution; with the
//! map's cells at the image's ground resolution, as in every shipped configuration,
//! both give the cells themselves).

use crate::{MapError, TerrainMap};
use ipp_core::Rect;
use ndarray::{Array2, Array3};

/// A map's layers over one camera footprint, at an image's pixels.
#[derive(Debug, Clone, PartialEq)]
pub struct FootprintView {
    /// `K x H x W` fused class probabilities ([`TerrainMap::mean`]): the prior `1/K` at
    /// cells never observed and outside the map.
    pub probabilities: Array3<f32>,
    /// `H x W` running-mean uncertainty ([`TerrainMap::uncertainty`]), 0 where unobserved.
    pub uncertainty: Array2<f32>,
    /// `H x W`: whether the pixel's cell has been observed (hit at least once).
    pub known: Array2<bool>,
}

impl TerrainMap {
    /// The map's layers over `footprint` (metres) at an image of `height x width`
    /// pixels: pixel `(r, c)` reads the cell under the world point at its centre.
    pub fn render(
        &self,
        footprint: &Rect,
        height: usize,
        width: usize,
    ) -> Result<FootprintView, MapError> {
        if height == 0 || width == 0 {
            return Err(MapError::EmptyPrediction { height, width });
        }
        let grid = self.grid();
        let extent = grid.extent();
        let (dx, dy) = (
            (footprint.x1 - footprint.x0) / width as f64,
            (footprint.y1 - footprint.y0) / height as f64,
        );
        // The cell under each pixel centre, `None` outside the map.
        let cell = |r: usize, c: usize| {
            let (x, y) = (
                footprint.x0 + (c as f64 + 0.5) * dx,
                footprint.y0 + (r as f64 + 0.5) * dy,
            );
            let inside = x >= extent.x0 && x < extent.x1 && y >= extent.y0 && y < extent.y1;
            inside.then(|| grid.cell_of(x, y))
        };
        let cells = Array2::from_shape_fn((height, width), |(r, c)| cell(r, c));
        let k = self.num_classes();
        let prior = 1.0 / k as f32;
        let probabilities = Array3::from_shape_fn((k, height, width), |(class, r, c)| {
            cells[[r, c]]
                .and_then(|(row, col)| self.mean(class, row, col))
                .unwrap_or(prior)
        });
        let uncertainty = cells.mapv(|at| {
            at.and_then(|(row, col)| self.uncertainty(row, col))
                .unwrap_or(0.0)
        });
        let known = cells.mapv(|at| {
            at.and_then(|(row, col)| self.hits(row, col))
                .is_some_and(|h| h > 0)
        });
        Ok(FootprintView {
            probabilities,
            uncertainty,
            known,
        })
    }
}

#[cfg(test)]
mod tests {
    use crate::{MapperConfig, TerrainMap};
    use ipp_core::{Prediction, Rect};
    use ndarray::{Array2, Array3};

    #[test]
    fn a_footprint_reads_the_cells_under_its_pixels() {
        let config = MapperConfig {
            map_boundary: [8, 8],
            ground_resolution: [1.0, 1.0],
            class_number: 2,
            ..MapperConfig::default()
        };
        let mut map = TerrainMap::new(&config).unwrap();
        // Observe [0, 4) x [0, 2) m: class 0 at 0.9 in the left half, 0.1 in the right.
        let probabilities = Array3::from_shape_fn((2, 2, 4), |(k, _, x)| {
            let p0 = if x < 2 { 0.9 } else { 0.1 };
            if k == 0 { p0 } else { 1.0 - p0 }
        });
        let prediction = Prediction::new(probabilities, Array2::from_elem((2, 4), 0.3)).unwrap();
        map.update(&prediction, &Rect::new(0.0, 0.0, 4.0, 2.0))
            .unwrap();

        // A 4 x 4 px view of [1, 3) x [0, 2) m: 2 px per cell, half of it unobserved...
        let view = map.render(&Rect::new(1.0, 0.0, 3.0, 2.0), 4, 4).unwrap();
        for r in 0..4 {
            for c in 0..4 {
                let (row, col) = (r / 2, 1 + c / 2);
                assert_eq!(
                    view.probabilities[[0, r, c]],
                    map.mean(0, row, col).unwrap()
                );
                assert_eq!(view.uncertainty[[r, c]], map.uncertainty(row, col).unwrap());
                assert!(view.known[[r, c]]);
            }
        }
        assert!(view.probabilities[[0, 0, 0]] > 0.5 && view.probabilities[[0, 0, 3]] < 0.5);
        // ...and one reaching past the observed block and off the map.
        let view = map.render(&Rect::new(6.0, 6.0, 10.0, 10.0), 4, 4).unwrap();
        assert!(!view.known[[0, 0]] && !view.known[[3, 3]]);
        assert_eq!(view.probabilities[[1, 3, 3]], 0.5);
        assert_eq!(view.uncertainty[[3, 3]], 0.0);
        assert!(map.render(&Rect::new(0.0, 0.0, 1.0, 1.0), 0, 4).is_err());
    }
}
