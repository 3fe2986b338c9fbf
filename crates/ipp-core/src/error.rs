use crate::{Pose, Rect};

/// Errors of the geometric core: every one names the offending value.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum CoreError {
    /// A pose whose camera footprint does not lie inside the world.
    #[error("pose ({x:.2}, {y:.2}, {z:.2}) m: footprint {footprint} leaves the world {world}", x = pose.x, y = pose.y, z = pose.z)]
    FootprintOutOfBounds {
        /// The pose, world metres.
        pose: Pose,
        /// Its footprint, world metres.
        footprint: Rect,
        /// The world, metres.
        world: Rect,
    },
    /// A pose with a NaN or infinite coordinate, or at or below the ground.
    #[error("pose ({x}, {y}, {z}) m is not finite or has a non-positive altitude", x = pose.x, y = pose.y, z = pose.z)]
    InvalidPose {
        /// The pose.
        pose: Pose,
    },
    /// A grid without cells or with a cell size that is not positive and finite.
    #[error("invalid grid: {0}")]
    InvalidGrid(String),
    /// Arrays whose shapes disagree (probabilities, uncertainty, features).
    #[error("array shape mismatch: {0}")]
    Shape(String),
}

/// The core's result type.
pub type Result<T, E = CoreError> = std::result::Result<T, E>;
