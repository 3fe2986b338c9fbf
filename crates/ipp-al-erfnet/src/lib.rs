//! The experiment as `ipp` runs it: the Bayesian ERFNet of `ipp-seg` plugged into
//! the framework-free loop of `ipp-al`.
//!
//! - [`ExperimentConfig`]: the one YAML file (simulator, mapper, planner, network,
//!   training, evaluation, pretraining) and its validation; the loop reads its
//!   [`LoopConfig`](ipp_al::LoopConfig) part.
//! - [`prepare`]: the mission world, the validation and test sets and the
//!   pretrained network, generated once and cached.
//! - [`ErfnetLearner`]: the network as the loop's [`Learner`](ipp_al::Learner).
//! - [`studies`]: the paper's network studies (dropout ablation, MC samples) and
//!   the retraining noise floor.
//! - [`wall_time`]: the wall time of a long experiment from the `timings.csv` of a
//!   short one on the same machine (`ipp experiment wall-time`).
//! - [`import`]: a configuration of the reference code (IROS or T-RO layout) as our
//!   experiment YAML, every key accounted for (`ipp config import`).
//!
//! Errors are the loop's [`AlError`](ipp_al::AlError); network failures travel in
//! its `Learner` variant. The import has its own [`import::ImportError`], whose
//! unmappable-keys case lists every key at once.
//!
//! # Differences from the reference
//! - An imported reference configuration keeps our `planner.frontier_step_size` (the
//!   paper's 15 m): the reference's frontier step counts contour points, not metres.
//! - Its keys of T-RO features not implemented here (novelty objective and score,
//!   ensembles) are dropped and reported,
//!   with whether the file turns them on; its `.ckpt` checkpoint path is replaced by the
//!   `.safetensors` that `ipp checkpoint import` makes from it.
//! - The informed map prior, the continuous sensor stream and its frequency are
//!   mapped (`planner.informed_map_prior`, `mapper.map_continuous_sensor_stream`,
//!   `simulator.sensor.frequency`); `planner.value_rule` is left at `iros`, our
//!   default, so an imported T-RO file plans with the IROS values unless it is set.

mod config;
pub mod import;
mod learner;
pub mod prepare;
pub mod studies;
pub mod wall_time;

pub use config::{DEMO_YAML, EvaluationConfig, ExperimentConfig, PretrainingConfig};
pub use learner::ErfnetLearner;
