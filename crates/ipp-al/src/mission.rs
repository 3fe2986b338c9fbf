//! One mission: fly, photograph, label, segment, map, replan, until the planner
//! stops or the budget is spent. Every step is journaled
//! before the next one starts; a mission interrupted half-way is continued by
//! [`fly`] from its journal: the logged steps are replayed (stored image ->
//! segment -> map -> replan) and each replanned pose is checked against the one
//! the journal recorded, then flying goes on live.

use crate::{AlError, MissionLog, StepRecord, seeds};
use image::{GrayImage, RgbImage};
use ipp_core::fsutil::write_atomic;
use ipp_core::{Camera, Pose, Rect, Segmenter, Sensor, UavSpec};
use ipp_map::TerrainMap;
use ipp_plan::{PlanContext, Planner};
use std::path::Path;

/// What a mission needs besides the sensor, the network, the map and the planner.
#[derive(Debug, Clone, Copy)]
pub struct MissionSpec<'a> {
    pub mission: usize,
    pub start: Pose,
    pub budget: f64,
    pub camera: &'a Camera,
    pub uav: &'a UavSpec,
    pub world: Rect,
    pub run_seed: u64,
}

/// Where collected pairs go and how the journal is committed; the experiment
/// implements it over the run folder, tests over memory.
pub trait MissionStore {
    /// Stores pair number `index` durably (before the journal names it).
    fn store_pair(
        &mut self,
        index: usize,
        image: &RgbImage,
        label: &GrayImage,
    ) -> Result<(), AlError>;
    /// Loads a stored pair's image, for replay.
    fn load_image(&self, index: usize) -> Result<RgbImage, AlError>;
    /// Durably records the mission log as it now stands.
    fn commit(&mut self, log: &MissionLog) -> Result<(), AlError>;
    /// Announces progress (a progress bar); no-op by default.
    fn on_step(&mut self, _log: &MissionLog) {}
}

/// Flies (or continues) the mission in `log` until the planner stops.
/// `first_pair` is the index the mission's first pair gets in the collected set.
/// On return `map` holds the mission's map; the caller exports it and marks the
/// log flown.
#[allow(clippy::too_many_arguments)]
pub fn fly(
    spec: &MissionSpec<'_>,
    sensor: &mut dyn Sensor,
    segmenter: &mut dyn Segmenter,
    planner: &mut dyn Planner,
    map: &mut TerrainMap,
    log: &mut MissionLog,
    first_pair: usize,
    store: &mut dyn MissionStore,
) -> Result<(), AlError> {
    let replayed = log.steps.len();
    let mut next = Some(spec.start);
    let mut budget = spec.budget;
    let mut step = 0;
    while let Some(pose) = next {
        let image = if step < replayed {
            let logged = log.steps[step];
            if !same_pose(&logged.pose, &pose) {
                return Err(AlError::ResumeMismatch(format!(
                    "mission {} step {step}: the journal says pose {} but replanning gives {pose}; \
                     was the config or the code changed?",
                    spec.mission, logged.pose
                )));
            }
            budget = logged.budget_left;
            store.load_image(logged.pair)?
        } else {
            let capture = sensor.capture(&pose)?;
            let label = sensor.label(&pose)?.ok_or_else(|| {
                AlError::Learner("the sensor has no oracle: labels are needed for learning".into())
            })?;
            let pair = first_pair + step;
            store.store_pair(pair, &capture.image, &label)?;
            log.steps.push(StepRecord {
                pose,
                pair,
                budget_left: budget,
            });
            store.commit(log)?;
            store.on_step(log);
            capture.image
        };
        segmenter.reseed(seeds::derive(
            spec.run_seed,
            seeds::Stream::Inference,
            spec.mission,
            step,
        ));
        let prediction = segmenter.segment(&image)?;
        map.update(&prediction, &spec.camera.footprint(&pose))?;
        let ctx = PlanContext {
            map: &*map,
            pose,
            remaining_budget: budget,
            mission: spec.mission,
            image_values: Some(prediction.uncertainty.view()),
            uav: spec.uav,
            camera: spec.camera,
            world: spec.world,
        };
        next = planner.replan(&ctx)?;
        if let Some(to) = next {
            budget -= spec.uav.flight_time(&pose, &to);
        }
        step += 1;
    }
    if step < replayed {
        return Err(AlError::ResumeMismatch(format!(
            "mission {}: the journal has {replayed} steps but replanning stops after {step}",
            spec.mission
        )));
    }
    Ok(())
}

fn same_pose(a: &Pose, b: &Pose) -> bool {
    a.distance(b) < 1e-6
}

/// Writes the mission's poses as `.npy` (N x 3, metres) and CSV.
pub fn write_poses(dir: &Path, log: &MissionLog) -> Result<(), AlError> {
    let poses = ndarray::Array2::from_shape_fn((log.steps.len(), 3), |(i, j)| {
        log.steps[i].pose.to_array()[j]
    });
    let npy = dir.join("poses.npy");
    write_atomic(&npy, |w| {
        ndarray_npy::WriteNpyExt::write_npy(&poses, w).map_err(std::io::Error::other)
    })
    .map_err(|e| AlError::io(&npy, e))?;
    let csv_path = dir.join("poses.csv");
    write_atomic(&csv_path, |w| {
        let mut out = csv::Writer::from_writer(w);
        out.write_record(["step", "x", "y", "z", "budget_left", "pair"])?;
        for (i, s) in log.steps.iter().enumerate() {
            out.write_record([
                i.to_string(),
                s.pose.x.to_string(),
                s.pose.y.to_string(),
                s.pose.z.to_string(),
                s.budget_left.to_string(),
                s.pair.to_string(),
            ])?;
        }
        out.flush()
    })
    .map_err(|e| AlError::io(&csv_path, e))
}
