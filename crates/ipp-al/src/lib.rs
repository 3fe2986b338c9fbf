//! Missions and the active-learning loop, free of any deep-learning framework:
//! the loop knows the network only through the [`Learner`] and
//! [`Segmenter`](ipp_core::Segmenter) traits, so it builds and is tested without
//! libtorch. `ipp-al-erfnet` plugs the Bayesian ERFNet in and holds the
//! experiment's configuration, data preparation and network studies.
//!
//! Data flows one way: [`Sensor`](ipp_core::Sensor) (world + camera + oracle) ->
//! [`Segmenter`](ipp_core::Segmenter) -> [`TerrainMap`](ipp_map::TerrainMap) ->
//! [`Planner`](ipp_plan::Planner) -> [`mission::fly`] -> [`Learner`] ->
//! [`experiment::run`]. The mission knows the network only as a `Segmenter`; the
//! learner adds retraining and evaluation.
//!
//! Every run lives in one folder ([`RunDir`]) with a journal ([`RunState`]) that
//! is committed atomically after every step and training, so `ipp run --resume`
//! after a crash or `kill -9` continues with nothing lost or duplicated.

pub mod compare;
mod error;
pub mod experiment;
mod learner;
pub mod mission;
mod outputs;
pub mod plots;
mod progress;
mod records;
mod run_dir;
pub mod seeds;
pub mod slurm;
mod state;
pub mod sweep;

pub use error::AlError;
pub use experiment::LoopConfig;
pub use learner::{Learner, Pair, Retrained};
pub use outputs::{results_table, write_path_png};
pub use progress::Progress;
pub use records::{
    ClassLabels, CurvePoint, RetrainingEnd, learning_curve, optional_cell, write_class_csv,
    write_metrics,
};
pub use run_dir::{OpenMode, RunDir};
pub use state::{EvalRecord, MissionLog, RunState, StepRecord};
