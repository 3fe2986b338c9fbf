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
//! Beside it, `timings.csv` records the wall time of each evaluation, flight and
//! retraining as it happened; it is the one file a resume does not reproduce.
//!
//! The T-RO successor's continuous sensor stream (`mapper.map_continuous_sensor_stream`)
//! and informed map prior (`planner.informed_map_prior`) are part of the mission
//! ([`mission::fly`], [`mission::replay_prior`]); every image enters a map through
//! [`mission::map_image`].
//!
//! # Differences from the reference
//! - Stream images of a hop: the T-RO `int(d frequency / max_v)` sensor periods, an image
//!   at the end of each but the last (both hop ends excluded, evenly spaced: 4 images on
//!   50 m at 2 m/s and 0.2 Hz), at the interpolated pose (the T-RO code flies the planning
//!   altitude, which every hop of a constant-altitude planner keeps).
//! - Labelled images count in the train-count layer as soon as they are taken, those of
//!   earlier missions through the informed prior.
//! - The prior's replay draws its MC masks from the run seed (stream `Prior`, the mission,
//!   the image's place in the replay) and is redone in full on a resume, so a resumed
//!   mission is the uninterrupted one; stream images are stored in the run folder and
//!   journaled, so a resume replays them instead of taking them again.

pub mod annotation;
pub mod compare;
mod error;
pub mod experiment;
pub mod flight_plan;
pub mod flights;
mod learner;
pub mod mission;
pub mod novelty;
mod outputs;
pub mod plots;
mod progress;
mod records;
pub mod retraining;
mod run_dir;
pub mod seeds;
pub mod slurm;
mod state;
pub mod sweep;
mod timings;

pub use annotation::{AnnotationConfig, Annotator, LabelFormat};
pub use error::AlError;
pub use experiment::{ActiveLearningConfig, LoopConfig};
pub use flights::{FlightSource, FlightsConfig};
pub use learner::{Learner, Pair, Retrained};
pub use outputs::{results_table, write_path_png};
pub use progress::Progress;
pub use records::{
    ClassLabels, CurvePoint, learning_curve, optional_cell, write_class_csv, write_metrics,
};
pub use retraining::{RetrainFrom, StartWeights};
pub use run_dir::{OpenMode, RunDir};
pub use state::{EvalRecord, MissionLog, RunState, StepRecord};
pub use timings::{Phase, TIMINGS_CSV, TimingRow, read_timings};
