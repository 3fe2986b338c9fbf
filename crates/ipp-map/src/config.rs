use crate::MapError;
use ipp_core::config_error::ensure;
use ipp_core::{ConfigError, Grid, WithinSection};
use serde::{Deserialize, Serialize};

/// How the class probabilities of successive images are fused into the semantic map.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SemanticFusion {
    /// Per-class Kalman filter weighted by the measured uncertainty (the IROS paper).
    #[default]
    Kalman,
    /// Per-class binary log-odds, the measurement uncertainty unused (the T-RO successor).
    LogOdds,
}

/// Where the continuous sensor stream takes its images along a hop
/// (`mapper.stream_spacing`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StreamSpacing {
    /// The T-RO rule: the hop's `floor(d frequency / max_v)` sensor periods, an image at
    /// the end of each but the last, evenly spaced.
    #[default]
    Periods,
    /// The semi-supervised successor's rule (ipp-ssl): an image every `max_v /
    /// frequency` metres of the hop (as its 0.03 m path samples add up), counted from the
    /// hop's start, the end excluded.
    Distance,
}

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
    /// Prior variance of every class mean (the reference's 0.1). Under log-odds fusion
    /// it is only the constant value of the variance layer.
    pub prior_variance: f32,
    /// Fusion rule of the semantic map (`kalman` or `log_odds`).
    pub fusion: SemanticFusion,
    /// Also map the unlabelled images taken between waypoints, at
    /// `simulator.sensor.frequency` (the T-RO continuous sensor stream). The mission
    /// loop reads it; the map itself fuses every image alike.
    pub map_continuous_sensor_stream: bool,
    /// Where the stream takes its images along a hop; written only when not the T-RO
    /// rule, so configurations that predate the key read and resume as they were.
    #[serde(skip_serializing_if = "is_periods")]
    pub stream_spacing: StreamSpacing,
}

#[allow(clippy::trivially_copy_pass_by_ref)] // serde's skip_serializing_if passes a reference
fn is_periods(spacing: &StreamSpacing) -> bool {
    *spacing == StreamSpacing::Periods
}

impl Default for MapperConfig {
    fn default() -> Self {
        Self {
            map_boundary: [6000, 6000],
            ground_resolution: [0.15, 0.15],
            class_number: 7,
            prior_variance: 0.1,
            fusion: SemanticFusion::Kalman,
            map_continuous_sensor_stream: false,
            stream_spacing: StreamSpacing::Periods,
        }
    }
}

impl MapperConfig {
    /// Checks every field; keys are relative to the section.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let [w, h] = self.map_boundary;
        ensure(
            w > 0 && h > 0,
            "map_boundary",
            self.map_boundary,
            "both sizes must be positive",
        )?;
        ensure(
            w.checked_mul(h).is_some_and(|n| n <= 1 << 32),
            "map_boundary",
            self.map_boundary,
            "at most 2^32 cells are supported",
        )?;
        let [gx, gy] = self.ground_resolution;
        ensure(
            gx > 0.0 && gx.is_finite() && gy > 0.0 && gy.is_finite(),
            "ground_resolution",
            self.ground_resolution,
            "both must be positive and finite",
        )?;
        ensure(
            (gx - gy).abs() <= 1e-9 * gx.max(gy),
            "ground_resolution",
            self.ground_resolution,
            "cells are square: gx must equal gy",
        )?;
        ensure(
            (2..=255).contains(&self.class_number),
            "class_number",
            self.class_number,
            "must lie in 2..=255",
        )?;
        ensure(
            self.prior_variance > 0.0 && self.prior_variance.is_finite(),
            "prior_variance",
            self.prior_variance,
            "must be positive and finite",
        )
    }

    /// The map grid (validated; keys named under `mapper`).
    pub fn grid(&self) -> Result<Grid, MapError> {
        self.validate().within("mapper")?;
        let [w, h] = self.map_boundary;
        Grid::new(self.ground_resolution[0], w, h).map_err(|e| {
            ConfigError::new("mapper.map_boundary", self.map_boundary, e.to_string()).into()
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
        assert_eq!(c.fusion, SemanticFusion::Kalman);
        let c: MapperConfig = serde_yaml_ng::from_str("fusion: log_odds\n").unwrap();
        assert_eq!(c.fusion, SemanticFusion::LogOdds);
        let err = serde_yaml_ng::from_str::<MapperConfig>("class_numbr: 3\n").unwrap_err();
        assert!(err.to_string().contains("class_numbr"), "{err}");
    }

    /// An unknown rule is an error naming the full key and both rules.
    #[test]
    fn unknown_fusion_names_the_key_and_the_rules() {
        type Doc = std::collections::BTreeMap<String, MapperConfig>;
        let err = serde_yaml_ng::from_str::<Doc>("mapper:\n  fusion: foo\n").unwrap_err();
        let msg = err.to_string();
        assert!(
            msg.starts_with("mapper.fusion: unknown variant `foo`")
                && msg.contains("`kalman` or `log_odds`"),
            "{msg}"
        );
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
