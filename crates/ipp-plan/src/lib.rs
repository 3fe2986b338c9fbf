//! Informative path planners behind one trait, and CMA-ES.
//!
//! [`build_planner`] turns a [`PlannerConfig`] (the reference's `planner` section) into a
//! `Box<dyn Planner>`; each replan gets a [`PlanContext`] (map, pose, remaining budget,
//! mission index, latest prediction, UAV, camera, world) and returns the next pose or `None`
//! when the mission is over. Every answer lies in the valid area (footprint 1 m inside the
//! world, the reference margin `z tan(angle) + 1`) and within the remaining budget.
//!
//! The planners read the map only through [`FootprintSums`]: O(1) block sums of uncertainty,
//! hits and never-hit cells. The forward-simulated hits of planned-but-not-flown images are
//! handled exactly by rectangle algebra on those sums ([`reward`]), never with a map-sized
//! temporary.
//!
//! Randomness (random planner, CMA-ES, MCTS) comes from ChaCha8 stream `mission` of the
//! generator seeded with `seed`: the same config replays the same missions.
//!
//! Heavy checks are `#[ignore]`d: `cargo test -p ipp-plan --release -- --ignored`.

pub mod bench;
pub mod cmaes;
mod config;
mod error;
mod frontier;
mod horizon;
mod image;
mod lawnmower;
mod mcts;
mod planner;
mod random;
pub mod reward;
mod terrain;
#[cfg(test)]
mod tests;
#[cfg(test)]
mod testutil;

pub use config::{Corner, MctsConfig, PlannerConfig, PlannerKind, StartPosition};
pub use error::PlanError;
pub use frontier::FrontierPlanner;
pub use horizon::{FixedHorizonPlanner, HorizonPlan};
pub use image::ImagePlanner;
pub use lawnmower::{LawnmowerPlanner, lawnmower_waypoints};
pub use mcts::MctsPlanner;
pub use planner::{FootprintSums, PlanContext, Planner, build_planner};
pub use random::RandomPlanner;
