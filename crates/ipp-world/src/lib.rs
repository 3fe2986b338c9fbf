//! Worlds (ISPRS Potsdam tiles, generic image + label pairs, the synthetic generator), the simulated camera and oracle, dataset generation

mod camera;
pub mod config;
mod dataset;
mod error;
mod potsdam;
mod synth;
mod world;

pub use camera::SimulatedCamera;
pub use config::{
    AnnoFormat, DatasetConfig, GenericConfig, PotsdamConfig, SimulatorConfig, SplitAxis,
    SplitCounts, SplitFractions, Style, SyntheticConfig, WorldKind,
};
pub use dataset::{SPLITS, SplitArea, SplitSummary, generate_dataset, load_split, split_areas};
pub use error::{Result, WorldError};
pub use synth::{generate_world, write_preview};
pub use world::{WORLD_LABELS, WORLD_RGB, WORLD_YAML, World, load_generic};
