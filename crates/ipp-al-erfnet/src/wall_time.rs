//! The wall time of an experiment on the machine that ran a shorter one of the same
//! network and images: per-image costs from the short run's `timings.csv` (a flight,
//! retraining steps, validation passes, test evaluations), times the counts and epoch
//! caps of the target configuration (`configs/paper-timing.yaml` against
//! `configs/paper.yaml`). Every retraining is taken to run to `max_epoch`, so with an
//! earlier plateau rule the figure is an upper bound; every mission is taken to cost what
//! the short run's first one did and to add as many labelled images.

use crate::ExperimentConfig;
use ipp_al::{AlError, Phase, TIMINGS_CSV, read_timings};
use serde::Serialize;
use std::path::Path;

/// Costs measured by the short run, seconds (`images_per_mission` a count).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct UnitCosts {
    /// One mission's flight (planning, images, segmentation, mapping).
    pub flight_s: f64,
    /// Images the short run's first mission labelled; every target mission is taken
    /// to add as many.
    pub images_per_mission: f64,
    /// One training image in one epoch (optimiser steps only).
    pub train_image_s: f64,
    /// One validation image in one epoch.
    pub validation_image_s: f64,
    /// One test image (MC-dropout inference and metrics).
    pub test_image_s: f64,
}

/// The target experiment's wall time by phase, seconds.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct WallTime {
    /// The short run's costs the estimate scales.
    pub unit: UnitCosts,
    /// Training the starting network on the pretraining dataset, every epoch up to
    /// `pretraining.training.max_epoch` (counted whether or not a checkpoint is given).
    pub pretraining_s: f64,
    /// All missions' flights.
    pub flights_s: f64,
    /// The retraining after every mission, each to `training.max_epoch` epochs.
    pub retraining_s: f64,
    /// Test evaluations of the pretrained network and of the one after every mission.
    pub evaluations_s: f64,
    /// The sum of the four phases.
    pub total_s: f64,
}

fn bad(path: &Path, why: impl std::fmt::Display) -> AlError {
    AlError::Config {
        path: path.to_owned(),
        reason: why.to_string(),
    }
}

/// The unit costs of the run in `run_dir` (its `timings.csv` and `config.yaml`).
pub fn unit_costs(run_dir: &Path) -> Result<(UnitCosts, ExperimentConfig), AlError> {
    let cfg = ExperimentConfig::from_file(&run_dir.join("config.yaml"))?;
    let path = run_dir.join(TIMINGS_CSV);
    // (seconds, units) summed per phase.
    let (mut flight, mut steps, mut validation, mut test) =
        ([0.0; 2], [0.0; 2], [0.0; 2], [0.0; 2]);
    let mut images_per_mission = None;
    let counts = &cfg.evaluation.dataset.counts;
    for row in read_timings(&path)? {
        let epochs = row.epochs as f64;
        let (acc, units) = match row.phase {
            Phase::Flight => {
                if row.mission == Some(0) {
                    images_per_mission = Some(row.labelled_images as f64);
                }
                (&mut flight, 1.0)
            }
            Phase::RetrainingSteps => {
                let draws = row.labelled_images.max(cfg.training.min_epoch_images);
                (&mut steps, epochs * draws as f64)
            }
            Phase::RetrainingValidation => (&mut validation, epochs * counts.validation_set as f64),
            Phase::Evaluation => (&mut test, counts.test_set as f64),
        };
        acc[0] += row.seconds;
        acc[1] += units;
    }
    let per = |acc: [f64; 2], what: &str| {
        if acc[1] > 0.0 {
            Ok(acc[0] / acc[1])
        } else {
            Err(bad(
                &path,
                format!("no {what} timed: run the short experiment to its end"),
            ))
        }
    };
    let unit = UnitCosts {
        flight_s: per(flight, "flight")?,
        images_per_mission: images_per_mission
            .ok_or_else(|| bad(&path, "no flight of mission 0"))?,
        train_image_s: per(steps, "retraining step")?,
        validation_image_s: per(validation, "validation pass")?,
        test_image_s: per(test, "evaluation")?,
    };
    Ok((unit, cfg))
}

/// Refuses a target whose per-image costs differ from the short run's: another image
/// size, network or sample count.
fn check_comparable(
    short: &ExperimentConfig,
    target: &ExperimentConfig,
    target_path: &Path,
) -> Result<(), AlError> {
    let key = |c: &ExperimentConfig| {
        (
            c.simulator.sensor.resolution,
            c.pretraining.simulator.sensor.resolution,
            c.evaluation.simulator.sensor.resolution,
            c.network.architecture(),
            c.network.num_mc_epistemic,
            c.network.precision,
            c.training.batch_size,
        )
    };
    if key(short) == key(target) {
        Ok(())
    } else {
        Err(bad(
            target_path,
            "differs from the timed run in image size, network, T, precision or batch size: \
             the run's per-image costs do not carry over",
        ))
    }
}

/// The wall time of `target` (read from `target_path`) from the unit costs of a
/// comparable short run.
pub fn estimate(
    unit: UnitCosts,
    short: &ExperimentConfig,
    target: &ExperimentConfig,
    target_path: &Path,
) -> Result<WallTime, AlError> {
    check_comparable(short, target, target_path)?;
    let counts = &target.evaluation.dataset.counts;
    let epoch = |train_images: f64, training: &ipp_seg::TrainingConfig, validation: f64| {
        training.max_epoch as f64
            * (train_images.max(training.min_epoch_images as f64) * unit.train_image_s
                + validation * unit.validation_image_s)
    };
    let pre = &target.pretraining;
    let pretraining_s = epoch(
        pre.dataset.counts.training_set as f64,
        &pre.training,
        pre.dataset.counts.validation_set as f64,
    );
    let missions = target.active_learning.num_missions;
    let flights_s = missions as f64 * unit.flight_s;
    let retraining_s = (1..=missions)
        .map(|m| {
            epoch(
                m as f64 * unit.images_per_mission,
                &target.training,
                counts.validation_set as f64,
            )
        })
        .sum();
    // The pretrained network and the one after every mission.
    let evaluations_s = (missions + 1) as f64 * counts.test_set as f64 * unit.test_image_s;
    Ok(WallTime {
        unit,
        pretraining_s,
        flights_s,
        retraining_s,
        evaluations_s,
        total_s: pretraining_s + flights_s + retraining_s + evaluations_s,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_estimate_scales_each_phase_by_the_targets_counts() {
        let tmp = tempfile::tempdir().unwrap();
        let mut short = ExperimentConfig::demo().unwrap();
        short.active_learning.num_missions = 1;
        short.training.max_epoch = 2;
        short.evaluation.dataset.counts.validation_set = 10;
        short.evaluation.dataset.counts.test_set = 20;
        std::fs::write(tmp.path().join("config.yaml"), short.to_yaml().unwrap()).unwrap();
        std::fs::write(
            tmp.path().join("timings.csv"),
            "phase,mission,labelled_images,epochs,seconds\n\
             evaluation,,0,0,4.0\n\
             flight,0,30,0,60.0\n\
             retraining_steps,0,30,2,12.0\n\
             retraining_validation,0,30,2,5.0\n\
             evaluation,0,30,0,6.0\n",
        )
        .unwrap();
        let (unit, read) = unit_costs(tmp.path()).unwrap();
        let draws = 30.max(short.training.min_epoch_images) as f64;
        assert_eq!(unit.flight_s, 60.0);
        assert_eq!(unit.images_per_mission, 30.0);
        assert_eq!(unit.train_image_s, 12.0 / (2.0 * draws));
        assert_eq!(unit.validation_image_s, 5.0 / 20.0);
        assert_eq!(unit.test_image_s, 10.0 / 40.0);

        let mut target = read.clone();
        target.active_learning.num_missions = 3;
        target.training.max_epoch = 10;
        target.training.min_epoch_images = 0;
        target.evaluation.dataset.counts.validation_set = 100;
        target.evaluation.dataset.counts.test_set = 1000;
        let w = estimate(unit, &read, &target, Path::new("t.yaml")).unwrap();
        assert_eq!(w.flights_s, 180.0);
        assert_eq!(w.evaluations_s, 4.0 * 1000.0 * 0.25);
        let per_epoch = |n: f64| n * unit.train_image_s + 100.0 * 0.25;
        let expected = 10.0 * (per_epoch(30.0) + per_epoch(60.0) + per_epoch(90.0));
        assert!((w.retraining_s - expected).abs() < 1e-9);
        assert!((w.total_s - (w.pretraining_s + 180.0 + expected + 1000.0)).abs() < 1e-9);

        target.network.num_mc_epistemic += 1;
        assert!(
            estimate(unit, &read, &target, Path::new("t.yaml")).is_err(),
            "another T"
        );
        std::fs::write(
            tmp.path().join("timings.csv"),
            "phase,mission,labelled_images,epochs,seconds\n",
        )
        .unwrap();
        let err = unit_costs(tmp.path()).unwrap_err().to_string();
        assert!(err.contains("no flight timed"), "{err}");
    }
}
