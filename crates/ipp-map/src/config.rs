use crate::MapError;
use ipp_core::Grid;
use serde::{Deserialize, Serialize};

/// Mapper settings (reference section `mapper`). Defaults are the paper-scale values:
/// a 6000 x 6000 cell map at 0.15 m/cell (900 m x 900 m) with the 7 Potsdam classes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MapperConfig {
    /// Map size `[width, height]` in cells.
    pub map_boundary: [usize; 2],
    /// Cell size `[gx, gy]` in metres per cell. Cells are square, so `gx` must equal `gy`.
    pub ground_resolution: [f64; 2],
    /// Number of semantic classes `K` (including the ignore class); the prior mean is `1/K`.
    pub class_number: usize,
    /// Prior variance of every class mean (the reference's 0.1).
    pub prior_variance: f32,
}

impl Default for MapperConfig {
    fn default() -> Self {
        Self {
            map_boundary: [6000, 6000],
            ground_resolution: [0.15, 0.15],
            class_number: 7,
            prior_variance: 0.1,
        }
    }
}

impl MapperConfig {
    /// Checks every field; the error names the key and the offending value.
    pub fn validate(&self) -> Result<(), MapError> {
        let bad = |key, value: String, reason: &str| {
            Err(MapError::Config {
                key,
                value,
                reason: reason.to_owned(),
            })
        };
        let [w, h] = self.map_boundary;
        if w == 0 || h == 0 {
            return bad(
                "map_boundary",
                format!("[{w}, {h}]"),
                "both sizes must be positive",
            );
        }
        if w.checked_mul(h).is_none_or(|n| n > 1 << 32) {
            return bad(
                "map_boundary",
                format!("[{w}, {h}]"),
                "at most 2^32 cells are supported",
            );
        }
        let [gx, gy] = self.ground_resolution;
        if !(gx > 0.0 && gx.is_finite() && gy > 0.0 && gy.is_finite()) {
            return bad(
                "ground_resolution",
                format!("[{gx}, {gy}]"),
                "both must be positive and finite",
            );
        }
        if (gx - gy).abs() > 1e-9 * gx.max(gy) {
            return bad(
                "ground_resolution",
                format!("[{gx}, {gy}]"),
                "cells are square: gx must equal gy",
            );
        }
        if !(2..=255).contains(&self.class_number) {
            return bad(
                "class_number",
                self.class_number.to_string(),
                "must lie in 2..=255",
            );
        }
        if !(self.prior_variance > 0.0 && self.prior_variance.is_finite()) {
            return bad(
                "prior_variance",
                self.prior_variance.to_string(),
                "must be positive and finite",
            );
        }
        Ok(())
    }

    /// The map grid (validated).
    pub fn grid(&self) -> Result<Grid, MapError> {
        self.validate()?;
        let [w, h] = self.map_boundary;
        Grid::new(self.ground_resolution[0], w, h).map_err(|e| MapError::Config {
            key: "map_boundary",
            value: format!("[{w}, {h}]"),
            reason: e.to_string(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_paper_scale_and_valid() {
        let c = MapperConfig::default();
        c.validate().unwrap();
        let g = c.grid().unwrap();
        assert_eq!((g.width, g.height), (6000, 6000));
        assert!((g.gsd - 0.15).abs() < 1e-12);
    }

    #[test]
    fn yaml_keys_and_unknown_key_rejected() {
        let c: MapperConfig = serde_yaml_ng::from_str(
            "map_boundary: [40, 30]\nground_resolution: [1.5, 1.5]\nclass_number: 3\n",
        )
        .unwrap();
        assert_eq!(c.map_boundary, [40, 30]);
        assert!((c.prior_variance - 0.1).abs() < 1e-9);
        let err = serde_yaml_ng::from_str::<MapperConfig>("class_numbr: 3\n").unwrap_err();
        assert!(err.to_string().contains("class_numbr"), "{err}");
    }

    #[test]
    fn bad_values_name_their_key() {
        let cases = [
            (
                MapperConfig {
                    ground_resolution: [0.15, 0.3],
                    ..Default::default()
                },
                "ground_resolution",
            ),
            (
                MapperConfig {
                    class_number: 1,
                    ..Default::default()
                },
                "class_number",
            ),
            (
                MapperConfig {
                    prior_variance: -1.0,
                    ..Default::default()
                },
                "prior_variance",
            ),
            (
                MapperConfig {
                    map_boundary: [0, 5],
                    ..Default::default()
                },
                "map_boundary",
            ),
        ];
        for (c, key) in cases {
            let msg = c.validate().unwrap_err().to_string();
            assert!(msg.contains(key), "{msg}");
        }
    }
}
