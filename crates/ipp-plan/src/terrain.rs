//! The planners' view of the real terrain map.
use crate::FootprintSums;
use ipp_core::{CellRect, Grid};
use ipp_map::TerrainMap;

impl FootprintSums for TerrainMap {
    fn grid(&self) -> Grid {
        *TerrainMap::grid(self)
    }
    fn uncertainty_sum(&self, cells: &CellRect) -> f64 {
        TerrainMap::uncertainty_sum(self, cells)
    }
    fn hit_sum(&self, cells: &CellRect) -> f64 {
        self.hits_sum(cells) as f64
    }
    fn unknown_count(&self, cells: &CellRect) -> f64 {
        TerrainMap::unknown_count(self, cells) as f64
    }
    fn train_count_sum(&self, cells: &CellRect) -> f64 {
        TerrainMap::train_count_sum(self, cells) as f64
    }
}
