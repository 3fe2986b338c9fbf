use ipp_core::{ConfigError, CoreError, Rect};

/// Errors of planner configuration and planning; every message names the offending key or value.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum PlanError {
    /// A planner name that is neither a canonical name nor an alias.
    #[error("unknown planner type `{name}`; valid names: {valid}")]
    UnknownPlanner {
        /// The name given.
        name: String,
        /// Every accepted name and alias, comma-separated.
        valid: String,
    },
    /// The `+objective` of a planner arm names no objective.
    #[error("unknown objective `{name}` in `{arm}`; valid: uncertainty, representation")]
    UnknownObjective {
        /// The objective given.
        name: String,
        /// The whole arm, `planner+objective`.
        arm: String,
    },
    /// An invalid `planner` value (the key is named).
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// No pose at this altitude has a footprint 1 m inside the world: the flight area is empty.
    #[error(
        "the world {world} is too small for altitude {altitude} m: no pose keeps the footprint 1 m inside it"
    )]
    WorldTooSmall {
        /// The world, m.
        world: Rect,
        /// The altitude asked for, m.
        altitude: f64,
    },
    /// An image planner was called without
    /// [`PlanContext::image_values`](crate::PlanContext::image_values).
    #[error("planner `{planner}` needs the latest image's values, but the context has none")]
    MissingImageValues {
        /// The planner's name.
        planner: &'static str,
    },
    /// Two edge strips of `edge_width` pixels overlap across the image's shorter side.
    #[error("planner.edge_width = {edge_width} px exceeds half the {width}x{height} prediction")]
    EdgeWidth {
        /// `planner.edge_width`, pixels.
        edge_width: usize,
        /// Image columns.
        width: usize,
        /// Image rows.
        height: usize,
    },
    /// A geometric failure, such as a start pose whose footprint leaves the world.
    #[error(transparent)]
    Core(#[from] CoreError),
}
