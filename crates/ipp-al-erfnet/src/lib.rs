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
//!
//! Errors are the loop's [`AlError`](ipp_al::AlError); network failures travel in
//! its `Learner` variant.

mod config;
mod learner;
pub mod prepare;
pub mod studies;

pub use config::{DEMO_YAML, EvaluationConfig, ExperimentConfig, PretrainingConfig};
pub use learner::ErfnetLearner;
