//! Terrain mapping: Kalman-filtered semantic map, running-mean uncertainty map, hit map.
//!
//! (Full design notes follow below.)

pub mod bench;
mod config;
mod error;
mod export;
mod map;
mod projection;
mod slab;
mod sums;

pub use config::MapperConfig;
pub use error::MapError;
pub use export::{MapFiles, UNOBSERVED_COLOUR, viridis};
pub use map::{FootprintStats, MemoryUsage, TerrainMap};
pub use sums::TILE;

#[cfg(test)]
mod tests;
