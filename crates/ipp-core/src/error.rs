use crate::{Pose, Rect};

/// Errors of the geometric core: every one names the offending value.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum CoreError {
    #[error("pose ({x:.2}, {y:.2}, {z:.2}) m: footprint {footprint} leaves the world {world}", x = pose.x, y = pose.y, z = pose.z)]
    FootprintOutOfBounds {
        pose: Pose,
        footprint: Rect,
        world: Rect,
    },
    #[error("pose ({x}, {y}, {z}) m is not finite or has a non-positive altitude", x = pose.x, y = pose.y, z = pose.z)]
    InvalidPose { pose: Pose },
    #[error("invalid grid: {0}")]
    InvalidGrid(String),
    #[error("array shape mismatch: {0}")]
    Shape(String),
}

pub type Result<T, E = CoreError> = std::result::Result<T, E>;
