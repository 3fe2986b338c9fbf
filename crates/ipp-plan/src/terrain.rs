//! The planners' views of the real terrain map.
use crate::FootprintSums;
use ipp_core::{CellRect, Grid};
use ipp_map::{TerrainMap, ValueLayer};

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

/// The terrain map as planners see it under `objective_fn: representation`: the novelty
/// map in place of the uncertainty map (never-observed cells sum to 0 in both), hits,
/// never-observed cells and train counts from the terrain map.
#[derive(Debug, Clone, Copy)]
pub struct RepresentationView<'a> {
    /// The mission's terrain map: hits, never-observed cells, train counts.
    pub terrain: &'a TerrainMap,
    /// The novelty map, read in place of the uncertainty map.
    pub representation: &'a ValueLayer,
}

impl FootprintSums for RepresentationView<'_> {
    fn grid(&self) -> Grid {
        *self.terrain.grid()
    }
    fn uncertainty_sum(&self, cells: &CellRect) -> f64 {
        self.representation.sum(cells)
    }
    fn hit_sum(&self, cells: &CellRect) -> f64 {
        self.terrain.hits_sum(cells) as f64
    }
    fn unknown_count(&self, cells: &CellRect) -> f64 {
        self.terrain.unknown_count(cells) as f64
    }
    fn train_count_sum(&self, cells: &CellRect) -> f64 {
        self.terrain.train_count_sum(cells) as f64
    }
}
