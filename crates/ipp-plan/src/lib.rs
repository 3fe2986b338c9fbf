//! Informative path planners behind one trait, and CMA-ES.
//!
//! [`build_planner`] turns a [`PlannerConfig`] (the reference's `planner` section) into a
//! `Box<dyn Planner>`; each replan gets a [`PlanContext`] (map, pose, remaining budget,
//! mission index, latest image's values, UAV, camera, world) and returns the next pose or `None`
//! when the mission is over. Every answer lies in the valid area (footprint 1 m inside the
//! world, the reference margin `z tan(angle) + 1`) and within the remaining budget.
//!
//! One mission of the default planner (fixed-horizon) over a fresh map, each image fused
//! before the next replan:
//!
//! ```
//! use ipp_core::{Camera, CameraConfig, Prediction, Rect};
//! use ipp_map::{MapperConfig, TerrainMap};
//! use ipp_plan::{PlanContext, PlannerConfig, PlannerKind, build_planner};
//! use ndarray::{Array2, Array3};
//!
//! // The `planner` section: 300 s of flight per mission and a short CMA-ES; every other
//! // key keeps its paper-scale default (type fixed-horizon, altitude 30 m, 2 m/s).
//! let cfg: PlannerConfig = serde_yaml_ng::from_str("max_iter: 5\n")?;
//! let mut planner = build_planner(&cfg)?;
//! assert_eq!(planner.kind(), PlannerKind::FixedHorizon);
//!
//! // A 300 m x 300 m world mapped at 1.5 m/cell; 40 x 40 px images with 45 degree half
//! // angles see 60 m x 60 m from 30 m.
//! let camera = Camera::new(&CameraConfig {
//!     resolution: [40, 40],
//!     ..CameraConfig::default()
//! })?;
//! let world = Rect::new(0.0, 0.0, 300.0, 300.0);
//! cfg.validate_for(&camera, &world)?;
//! let mut map = TerrainMap::new(&MapperConfig {
//!     map_boundary: [200, 200],
//!     ground_resolution: [1.5, 1.5],
//!     ..MapperConfig::default()
//! })?;
//! // What a segmenter would return for every image: uniform over the 7 classes, MI 0.2.
//! let image = Prediction::new(
//!     Array3::from_elem((7, 40, 40), 1.0 / 7.0),
//!     Array2::from_elem((40, 40), 0.2),
//! )?;
//!
//! // A mission of 300 s of flight.
//! let mission_budget = 300.0;
//! let (mut pose, mut budget, mut images) = (cfg.start_pose(&camera, &world)?, mission_budget, 0);
//! loop {
//!     map.update(&image, &camera.footprint(&pose))?;
//!     images += 1;
//!     let ctx = PlanContext {
//!         map: &map,
//!         pose,
//!         remaining_budget: budget,
//!         mission_budget,
//!         mission: 0,
//!         image_values: None,
//!         uav: &cfg.uav_specifications,
//!         camera: &camera,
//!         world,
//!     };
//!     let Some(next) = planner.replan(&ctx)? else { break };
//!     // Every planner's contract: in the flight area at its altitude, and affordable.
//!     assert!(ctx.admissible(&next));
//!     budget -= ctx.flight_time(&next);
//!     pose = next;
//! }
//! assert!(images > 1 && budget >= 0.0);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! # Planners
//! `type` names (aliases in [`PlannerKind`]; `_` and `-` are interchangeable):
//! - `lawnmower` ([`LawnmowerPlanner`]): boustrophedon coverage; `coverage_variant: ssl`
//!   gives the semi-supervised successor's positions per line ([`CoverageVariant`]).
//! - `random` ([`RandomPlanner`]): uniform poses in the flight area (IROS).
//! - `image`, `image-gradient` ([`ImagePlanner`]): towards the most valuable image edge.
//! - `frontier` ([`FrontierPlanner`]): the IROS/T-RO frontier, candidates every
//!   `frontier_step_size` m along the observed region's boundary.
//! - `fixed-horizon` ([`FixedHorizonPlanner`]): greedy lattice seed refined by CMA-ES (default).
//! - `mcts` ([`MctsPlanner`]): discrete Monte-Carlo tree search (T-RO).
//! - `global-random`, `local-random` ([`GlobalRandomPlanner`], [`LocalRandomPlanner`]): T-RO.
//! - `ssl-frontier` ([`SslFrontierPlanner`]): the semi-supervised successor's frontier
//!   (ipp-ssl, RA-L 2024): every `ssl_frontier.step_size`-th point of every contour of the
//!   observed region, valued per cell by uncertainty over train counts ([`ssl_value`]).
//!
//! The planners read the map only through [`FootprintSums`]: O(1) block sums of uncertainty,
//! hits and never-hit cells. Under `objective_fn: representation` the same planners read
//! [`RepresentationView`], whose value sums come from the novelty map, and never-observed
//! cells are worth `representation_prior_const` instead of `unknown_uncertainty`. The forward-simulated hits of planned-but-not-flown images are
//! handled exactly by rectangle algebra on those sums ([`reward`]), never with a map-sized
//! temporary.
//!
//! Randomness (the three random planners, CMA-ES, MCTS, the draw among `ssl-frontier`'s
//! tied candidates) comes from ChaCha8 stream `mission`
//! of the generator seeded with `seed`: the same config replays the same missions.
//!
//! Speed: `ipp bench plan` (crate `ipp-bench`) flies one network-free mission per planner.
//!
//! # Differences from the reference
//! - Fixed-horizon: the path's flight time includes the hop from the current pose (paper's
//!   equation; the reference omits it) and simulated hits count per footprint (`H_{t+n}(x_n)`,
//!   paper) instead of the whole simulated hit map; simulated hits are exact but need no
//!   map-sized temporary ([`reward`]). Bounds also keep `z + 1` footprints inside the world.
//! - CMA-ES is our own ([`cmaes`]): the `cmaes` crate lacks per-coordinate stds and bounds.
//! - Frontier: boundary found at the 15 m candidate spacing from O(1) block counts (every
//!   boundary, not only OpenCV's first contour; candidates every 15 m as in the paper instead
//!   of every 100th contour point); `frontier_step_size` is in metres.
//! - Image planners: far strips are the last `edge_width` pixels (the reference's `[-1-w:-1]`
//!   skips the last); a blocked best direction falls back to the next best.
//! - Lawnmower with flipped orientation sweeps columns of the real (possibly non-square) area.
//! - MCTS is standard UCT (the reference's is broken, see [`MctsPlanner`]); moves are clamped
//!   into the valid area; the answer is the most visited root child.
//! - The valid area is the reference margin `z tan(angle) + 1` for every planner (the
//!   reference's random and frontier planners use `z tan(angle)`).
//! - `global_random` names the T-RO planner ([`GlobalRandomPlanner`]: a jump of uniform
//!   direction and length in `[min_radius, max_radius]` from the current pose); before it
//!   was implemented the name was an alias of the IROS `random` (uniform poses in the valid
//!   area), which keeps that name only.
//! - `value_rule: tro` gives the frontier and MCTS planners the T-RO values (score over
//!   train counts + 1, see [`ValueRule`]); `iros`, the default, keeps the rules above.
//!   Under `tro` the simulated earlier steps of an MCTS path add to the train counts of
//!   later steps (they would be labelled), as they add hits under `iros`, and every
//!   candidate is valued (the IROS frontier skips never-hit footprints, whose
//!   `uncertainty / hits` is undefined). The T-RO MCTS code raises on every replan
//!   (it calls a 2-argument method with 3 arguments); ours runs.
//! - `local_random` ([`LocalRandomPlanner`]) ends the mission when none of its 4 moves is
//!   in the valid area and the budget; the T-RO code raises an error there.
//! - `ssl-frontier` ([`SslFrontierPlanner`], ipp-ssl `planner/frontier.py`): contours by
//!   imageproc's Suzuki-Abe border following on the known cells, padded like OpenCV's
//!   input (OpenCV's `findContours` implements the same algorithm but lists contours in
//!   its hierarchy's order, and its traced points were not compared here); candidates at
//!   cell centres (the
//!   reference's `index x resolution` is the cell corner); the value sums map cells, not
//!   the footprint resampled to the planner sensor's resolution (`cv2.resize`); never-hit
//!   cells are worth `unknown_uncertainty` (0.15 by default; the reference's prior is 0.2,
//!   so set `unknown_uncertainty: 0.2` to match it), or `representation_prior_const` with
//!   the novelty map under `objective_fn: representation`; exact ties drawn from the
//!   mission's stream. The labelled cells' part of the value is summed cell by cell
//!   ([`FootprintSums::uncertainty_over_train_sum`]), not from an O(1) table.
//! - `coverage_variant: ssl` takes the successor's `int(L / step) + 2` positions per line
//!   but not its `z tan(angle) + 0.1` margin: every planner's answers keep the 1 m margin.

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
mod ssl_frontier;
mod terrain;
#[cfg(test)]
mod tests;
#[cfg(test)]
mod testutil;

pub use config::{
    Corner, CoverageVariant, GlobalRandomConfig, LocalRandomConfig, MctsConfig, Objective,
    PlannerArm, PlannerConfig, PlannerKind, SslFrontierConfig, StartPosition, ValueRule,
};
pub use error::PlanError;
pub use frontier::FrontierPlanner;
pub use horizon::{FixedHorizonPlanner, HorizonPlan};
pub use image::ImagePlanner;
pub use lawnmower::{LawnmowerPlanner, coverage_waypoints, lawnmower_waypoints};
pub use mcts::MctsPlanner;
pub use planner::{FootprintSums, PlanContext, Planner, build_planner};
pub use random::{GlobalRandomPlanner, LocalRandomPlanner, RandomPlanner};
pub use ssl_frontier::{SslFrontierPlanner, ssl_value};
pub use terrain::RepresentationView;
