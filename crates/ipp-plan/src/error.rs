use ipp_core::{ConfigError, CoreError, Rect};

/// Errors of planner configuration and planning; every message names the offending key or value.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum PlanError {
    #[error("unknown planner type `{name}`; valid names: {valid}")]
    UnknownPlanner { name: String, valid: String },
    #[error("unknown objective `{name}` in `{arm}`; valid: uncertainty, representation")]
    UnknownObjective { name: String, arm: String },
    #[error(transparent)]
    Config(#[from] ConfigError),
    #[error(
        "the world {world} is too small for altitude {altitude} m: no pose keeps the footprint 1 m inside it"
    )]
    WorldTooSmall { world: Rect, altitude: f64 },
    #[error("planner `{planner}` needs the latest image's values, but the context has none")]
    MissingImageValues { planner: &'static str },
    #[error("planner.edge_width = {edge_width} px exceeds half the {width}x{height} prediction")]
    EdgeWidth {
        edge_width: usize,
        width: usize,
        height: usize,
    },
    #[error(transparent)]
    Core(#[from] CoreError),
}
