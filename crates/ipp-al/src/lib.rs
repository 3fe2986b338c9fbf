//! Missions and the active-learning loop: the part users run.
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
mod config;
mod error;
pub mod experiment;
mod learner;
pub mod mission;
mod outputs;
pub mod plots;
pub mod prepare;
mod progress;
mod records;
mod run_dir;
pub mod seeds;
mod state;
pub mod studies;

pub use config::{DEMO_YAML, EvaluationConfig, ExperimentConfig, PretrainingConfig};
pub use error::AlError;
pub use learner::{ErfnetLearner, Learner, Pair, Retrained};
pub use outputs::{results_table, write_path_png};
pub use progress::Progress;
pub use records::{ClassLabels, CurvePoint, RetrainingEnd, learning_curve, write_metrics};
pub use run_dir::{OpenMode, RunDir};
pub use state::{EvalRecord, MissionLog, RunState, StepRecord};
