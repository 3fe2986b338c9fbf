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

mod camera;
mod error;
mod flight;
pub mod fsutil;
mod geometry;
mod grid;
pub mod measure;
mod palette;
mod sat;
mod sensing;

pub use camera::{Camera, CameraConfig};
pub use error::{CoreError, Result};
pub use flight::UavSpec;
pub use geometry::{Pose, Rect};
pub use grid::{CellRect, Grid};
pub use palette::{OffPalette, Palette, PaletteEntry, UnknownClass};
pub use sat::SummedAreaTable;
pub use sensing::{Capture, Prediction, SegmentError, Segmenter, Sensor, SensorError};
