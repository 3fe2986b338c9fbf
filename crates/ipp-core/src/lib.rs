//! Shared vocabulary of the IPP system: poses, the camera footprint model,
//! world/pixel/map-cell transforms, the UAV flight-time model, class palettes,
//! summed-area tables and the two traits through which the rest of the system
//! sees the outside world: [`Sensor`] (a camera over terrain, simulated or real)
//! and [`Segmenter`] (any network that turns an image into class probabilities
//! and an uncertainty).
//!
//! Conventions: the world frame has its origin at the top-left corner of the
//! orthomosaic; `x` runs along image columns (east), `y` along image rows
//! (south), `z` is the altitude above ground. All lengths are metres.
//!
//! ```
//! use ipp_core::{Camera, CameraConfig, Pose, UavSpec};
//! # fn main() -> Result<(), ipp_core::ConfigError> {
//! // The reference camera: 400 x 400 px, 45 degree HALF angles.
//! let camera = Camera::new(&CameraConfig::default())?;
//! let start = Pose::new(30.0, 30.0, 30.0);
//! // Half footprint = z tan(angle): 60 m x 60 m from 30 m.
//! assert!((camera.footprint(&start).width() - 60.0).abs() < 1e-9);
//! // Trapezoidal flight time at 2 m/s and 2 m/s^2: 40 m take 21 s.
//! let seconds = UavSpec::default().flight_time(&start, &Pose::new(70.0, 30.0, 30.0));
//! assert!((seconds - 21.0).abs() < 1e-9);
//! # Ok(()) }
//! ```
//!
//! [`fsutil`] holds the atomic file writes and the output-folder marker that every
//! crate's outputs go through.

mod camera;
mod colour_table;
pub mod config_error;
mod cpu;
mod error;
mod flight;
pub mod fsutil;
mod geo;
mod geometry;
mod grid;
pub mod measure;
pub mod memory;
mod palette;
mod sat;
mod sensing;
mod training;

pub use camera::{Camera, CameraConfig};
pub use colour_table::{ColourTable, UnknownLabels, remap_labels};
pub use config_error::{ConfigError, WithinSection};
pub use cpu::CpuInfo;
pub use error::{CoreError, Result};
pub use flight::UavSpec;
pub use geo::GeoReference;
pub use geometry::{Pose, Rect};
pub use grid::{CellRect, Grid};
pub use palette::{OffPalette, Palette, PaletteEntry, UnknownClass};
pub use sat::SummedAreaTable;
pub use sensing::{
    Capture, Prediction, SegmentError, Segmenter, Sensor, SensorError, most_probable_class,
};
pub use training::TrainingEnd;
