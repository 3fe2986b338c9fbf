//! Where a mission's images come from (`flights`): the simulator renders them at the
//! poses the planner chooses, or a real UAV takes them. For a real flight the loop
//! writes the mission's plan (`missions/mission_NN/plan.plan` and `.waypoints`, see
//! [`flight_plan`](crate::flight_plan)) and stops with [`AlError::AwaitingFlight`]; the
//! user flies it, puts the images and their `poses.csv` into
//! `missions/mission_NN/flight/` ([`ipp_world::ReplayedFlight`]), and `ipp run --resume`
//! maps that flight in its order. The planners then plan the next mission on its map.
//! With a vehicle in the loop (`online`) the planner's poses and the vehicle's images
//! are exchanged as JSON lines while the mission flies.

use crate::flight_plan::write_flight_plans;
use crate::{AlError, RunDir};
use ipp_core::{GeoReference, Pose};
use ipp_plan::PlannerKind;
use serde::{Deserialize, Serialize};
use std::path::PathBuf;

/// The exit status of `ipp run` when a mission waits for its real flight.
pub const EXIT_AWAITING_FLIGHT: i32 = 4;

/// Where a mission's images come from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FlightSource {
    /// The simulator renders each image at the pose the planner chose.
    #[default]
    Simulator,
    /// A real flight: its images and poses are read from the mission's `flight/` folder.
    Replay,
    /// A vehicle in the loop: each next pose goes out, each image comes back, one JSON
    /// line each ([`ipp_world::OnlineVehicle`]), so adaptive planners fly closed loop.
    Online,
}

impl FlightSource {
    /// Whether the images come from a real camera, which has no oracle to label them.
    #[must_use]
    pub fn is_real(self) -> bool {
        self != Self::Simulator
    }
}

/// The `flights` section of the configuration.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FlightsConfig {
    /// Where the missions' images come from (default: the simulator).
    pub source: FlightSource,
}

/// Where the images and `poses.csv` of mission `mission`'s real flight go.
#[must_use]
pub fn flight_dir(dir: &RunDir, mission: usize) -> PathBuf {
    dir.mission(mission).join("flight")
}

/// Writes the plan of mission `mission` (`poses`, from [`plan_open_loop`]) before its
/// real flight: `plan.plan` / `plan.waypoints` for a planner whose path does not depend
/// on the images (the lawnmower), `open_loop_plan.plan` / `.waypoints` for an adaptive
/// one, whose plan on the map before the flight it would change after every image.
/// Returns the `.plan` file.
///
/// [`plan_open_loop`]: crate::mission::plan_open_loop
pub fn write_plan(
    dir: &RunDir,
    mission: usize,
    kind: PlannerKind,
    poses: &[Pose],
    geo: &GeoReference,
    speed: f64,
) -> Result<PathBuf, AlError> {
    let stem = if kind == PlannerKind::Lawnmower {
        "plan"
    } else {
        "open_loop_plan"
    };
    let out = dir.mission(mission);
    std::fs::create_dir_all(&out).map_err(|e| AlError::io(&out, e))?;
    write_flight_plans(&out, stem, poses, geo, speed)?;
    Ok(out.join(format!("{stem}.plan")))
}
