//! Which loader a `simulator` section selects: Potsdam tiles, a generic image pair or
//! the procedural generator.

use crate::config::{SimulatorConfig, WorldKind};
use crate::world::WORLD_YAML;
use crate::{Result, World, WorldError, generic, potsdam, synth};
use ipp_core::{ConfigError, Grid, WithinSection};
use std::path::Path;

impl World {
    /// Loads (or generates) the world `cfg.name` selects and checks its size
    /// against `world_range`. Errors name keys under `simulator`.
    pub fn load(cfg: &SimulatorConfig) -> Result<Self> {
        cfg.validate().within("simulator")?;
        let world = match cfg.name {
            WorldKind::Potsdam => {
                potsdam::load(&cfg.potsdam, cfg.gsd, cfg.max_off_palette_fraction)?
            }
            WorldKind::Generic => {
                generic::load_generic(&cfg.generic, cfg.gsd, cfg.max_off_palette_fraction)?
            }
            WorldKind::Synthetic => {
                let grid = Grid::new(cfg.gsd, cfg.world_range[0], cfg.world_range[1])?;
                synth::generate_world(&cfg.synthetic, grid)
            }
        };
        let size = [world.width(), world.height()];
        if size != cfg.world_range {
            return Err(ConfigError::new(
                "simulator.world_range",
                cfg.world_range,
                format!("the loaded world is {size:?} px"),
            )
            .into());
        }
        Ok(world)
    }

    /// Opens a world folder's `world.yaml` (or any YAML `simulator` section);
    /// relative paths are taken from the YAML's folder.
    pub fn open(yaml: &Path) -> Result<Self> {
        let yaml = if yaml.is_dir() {
            yaml.join(WORLD_YAML)
        } else {
            yaml.to_owned()
        };
        if !yaml.exists() {
            return Err(WorldError::MissingFile {
                what: "world description",
                path: yaml,
            });
        }
        Self::load(&SimulatorConfig::from_yaml_file(&yaml)?)
    }
}
