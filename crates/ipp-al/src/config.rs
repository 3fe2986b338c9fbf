//! The experiment configuration: one YAML file with the reference's sections
//! (`simulator`, `mapper`, `planner`, `network`) plus `training` (retraining after
//! each mission), `evaluation` (where validation/test sets come from) and
//! `pretraining` (the source world and how the starting network is trained on it).
//! Unknown keys anywhere are rejected with the key named; [`ExperimentConfig::validate`]
//! checks every section and the consistency between them before any long work starts.

use crate::AlError;
use ipp_map::MapperConfig;
use ipp_plan::PlannerConfig;
use ipp_seg::{NetworkConfig, TrainingConfig};
use ipp_world::{DatasetConfig, SimulatorConfig};

use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The demo experiment the binary embeds (`configs/demo.yaml`).
pub const DEMO_YAML: &str = include_str!("../../../configs/demo.yaml");

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExperimentConfig {
    /// The one seed of the run: world, datasets, dropout masks, planners and
    /// training all derive their streams from it (see `seeds`).
    pub seed: u64,
    /// Where generated worlds, datasets and pretrained checkpoints are cached,
    /// keyed by the configuration that made them (relative to the working directory).
    #[serde(default = "default_cache_dir")]
    pub cache_dir: PathBuf,
    /// The mission world and the camera.
    pub simulator: SimulatorConfig,
    pub mapper: MapperConfig,
    pub planner: PlannerConfig,
    pub network: NetworkConfig,
    /// Retraining after every mission (weight decay is replaced by `(1-p)/(2N)`).
    pub training: TrainingConfig,
    /// Where the validation and test sets come from.
    pub evaluation: EvaluationConfig,
    pub pretraining: PretrainingConfig,
}

/// The held-out data: a world disjoint from the mission area (the paper draws its
/// validation and test images from other parts of Potsdam than the 900 m x 900 m
/// area the UAV flies over; for the synthetic default this is another town of the
/// same style, i.e. another seed), cut into validation and test bands.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EvaluationConfig {
    pub simulator: SimulatorConfig,
    /// Its `training_set` count is normally 0: the missions collect the training set.
    pub dataset: DatasetConfig,
}

/// How the starting network is obtained when `network.path_to_checkpoint` is unset:
/// trained from scratch on a dataset of a different-looking source world (the
/// paper pretrains on Cityscapes).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PretrainingConfig {
    pub simulator: SimulatorConfig,
    pub dataset: DatasetConfig,
    pub training: TrainingConfig,
}

fn default_cache_dir() -> PathBuf {
    PathBuf::from("cache")
}

impl ExperimentConfig {
    /// The embedded demo.
    pub fn demo() -> Result<Self, AlError> {
        Self::from_yaml(DEMO_YAML, Path::new("<embedded demo.yaml>"))
    }

    /// Reads and validates a config file. Relative data paths in it are taken
    /// relative to the file's folder.
    pub fn from_file(path: &Path) -> Result<Self, AlError> {
        let text = std::fs::read_to_string(path).map_err(|e| AlError::io(path, e))?;
        let mut cfg = Self::from_yaml(&text, path)?;
        if let Some(base) = path.parent() {
            cfg.simulator.rebase(base);
            cfg.evaluation.simulator.rebase(base);
            cfg.pretraining.simulator.rebase(base);
            if let Some(ckpt) = &mut cfg.network.path_to_checkpoint
                && ckpt.is_relative()
            {
                *ckpt = base.join(&*ckpt);
            }
        }
        Ok(cfg)
    }

    pub fn from_yaml(text: &str, path: &Path) -> Result<Self, AlError> {
        let cfg: Self = serde_yaml_ng::from_str(text).map_err(|e| AlError::Config {
            path: path.to_path_buf(),
            reason: e.to_string(),
        })?;
        cfg.validate().map_err(|reason| AlError::Config {
            path: path.to_path_buf(),
            reason,
        })?;
        Ok(cfg)
    }

    /// The resolved configuration as YAML (written to the run folder).
    pub fn to_yaml(&self) -> String {
        serde_yaml_ng::to_string(self).unwrap_or_else(|e| format!("# unserialisable: {e}\n"))
    }

    /// Checks each section, then that they fit together.
    pub fn validate(&self) -> Result<(), String> {
        let section = |name: &str, r: Result<(), String>| r.map_err(|e| format!("{name}: {e}"));
        section(
            "simulator",
            self.simulator.validate().map_err(|e| e.to_string()),
        )?;
        section("mapper", self.mapper.validate().map_err(|e| e.to_string()))?;
        section(
            "planner",
            self.planner.validate().map_err(|e| e.to_string()),
        )?;
        section(
            "network",
            self.network.validate().map_err(|e| e.to_string()),
        )?;
        section(
            "training",
            self.training.validate().map_err(|e| e.to_string()),
        )?;
        section(
            "evaluation.simulator",
            self.evaluation
                .simulator
                .validate()
                .map_err(|e| e.to_string()),
        )?;
        section(
            "evaluation.dataset",
            self.evaluation
                .dataset
                .validate()
                .map_err(|e| e.to_string()),
        )?;
        if self.evaluation.dataset.counts.test_set == 0 {
            return Err("evaluation.dataset.counts.test_set must be at least 1".into());
        }
        section(
            "pretraining.simulator",
            self.pretraining
                .simulator
                .validate()
                .map_err(|e| e.to_string()),
        )?;
        section(
            "pretraining.dataset",
            self.pretraining
                .dataset
                .validate()
                .map_err(|e| e.to_string()),
        )?;
        section(
            "pretraining.training",
            self.pretraining
                .training
                .validate()
                .map_err(|e| e.to_string()),
        )?;

        let [w, h] = self.simulator.world_range;
        let world = [w as f64 * self.simulator.gsd, h as f64 * self.simulator.gsd];
        let [mw, mh] = self.mapper.map_boundary;
        let [gx, gy] = self.mapper.ground_resolution;
        let map = [mw as f64 * gx, mh as f64 * gy];
        for axis in 0..2 {
            if (world[axis] - map[axis]).abs() > self.mapper.ground_resolution[axis] {
                return Err(format!(
                    "mapper.map_boundary x ground_resolution covers {:.1} x {:.1} m but the world \
                     (simulator.world_range x gsd) is {:.1} x {:.1} m",
                    map[0], map[1], world[0], world[1]
                ));
            }
        }
        let classes = self.simulator_classes();
        if self.mapper.class_number != classes || self.network.num_classes != classes {
            return Err(format!(
                "mapper.class_number = {} and network.num_classes = {} must both equal the \
                 world's {classes} classes",
                self.mapper.class_number, self.network.num_classes
            ));
        }
        let [rx, ry] = self.simulator.sensor.resolution;
        if rx % 8 != 0 || ry % 8 != 0 {
            return Err(format!(
                "simulator.sensor.resolution {rx}x{ry}: ERFNet needs both divisible by 8"
            ));
        }
        Ok(())
    }

    /// Number of classes of the mission world's palette.
    fn simulator_classes(&self) -> usize {
        self.simulator.palette().map_or(0, |p| p.len())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shipped_configs_are_valid() {
        let demo = ExperimentConfig::demo().unwrap();
        assert_eq!(demo.planner.num_missions, 10);
        let paper = ExperimentConfig::from_file(
            &Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/paper.yaml"),
        )
        .unwrap();
        assert_eq!(paper.simulator.world_range, [6000, 6000]);
        assert_eq!(paper.network.num_mc_epistemic, 50);
        // The YAML written to a run folder reads back to the same configuration.
        let again = ExperimentConfig::from_yaml(&demo.to_yaml(), Path::new("again")).unwrap();
        assert_eq!(again, demo);
    }

    #[test]
    fn inconsistent_sections_are_named() {
        let text = DEMO_YAML.replace("class_number: 7", "class_number: 5");
        let err = ExperimentConfig::from_yaml(&text, Path::new("x.yaml"))
            .unwrap_err()
            .to_string();
        assert!(err.contains("class_number"), "{err}");
        let text = DEMO_YAML.replace("resolution: [96, 96]   #", "resolution: [90, 96]   #");
        let err = ExperimentConfig::from_yaml(&text, Path::new("x.yaml"))
            .unwrap_err()
            .to_string();
        assert!(err.contains("divisible by 8"), "{err}");
        let text = DEMO_YAML.replace("seed: 0\n", "seed: 0\nplanet: mars\n");
        let err = ExperimentConfig::from_yaml(&text, Path::new("x.yaml"))
            .unwrap_err()
            .to_string();
        assert!(err.contains("planet"), "{err}");
    }
}
