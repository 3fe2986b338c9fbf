//! `timings.csv`: the wall time of each piece of a run's work (evaluations, flights,
//! retraining steps and validation passes), to size a schedule on other hardware. It is
//! kept apart from the metrics and the journal, which a resumed run reproduces byte for
//! byte: each process appends the rows of the work it did, so a resumed run has the rows of
//! both processes and a flight interrupted midway has a row for each part. Every row names
//! the CPU and the network arithmetic it was measured with, since a resume may run on
//! another machine and the same step differs several-fold between CPUs.

use crate::{AlError, Retrained, RunDir};
use ipp_core::CpuInfo;
use ipp_core::fsutil::write_atomic;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The file's name in a run folder.
pub const TIMINGS_CSV: &str = "timings.csv";

/// What a row times.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Phase {
    /// The test set scored by the network trained after `mission` (none: the pretrained one).
    Evaluation,
    /// A mission's flight: novelty bank and informed prior, planning, images, segmentation,
    /// mapping.
    Flight,
    /// A retraining's optimiser steps, all epochs.
    RetrainingSteps,
    /// A retraining's validation passes, all epochs.
    RetrainingValidation,
}

/// One row of `timings.csv`; the field names are its columns.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TimingRow {
    /// The work timed.
    pub phase: Phase,
    /// The mission flown, or the one after which the network was retrained or
    /// evaluated; `None` (an empty cell) for the pretrained network's evaluation.
    pub mission: Option<usize>,
    /// Labelled images after the mission (0 before the first).
    pub labelled_images: usize,
    /// Epochs of a retraining's rows, else 0.
    pub epochs: usize,
    /// Wall time, s, rounded to the millisecond.
    pub seconds: f64,
    /// The CPU, as [`CpuInfo::summary`] writes it (empty in files of older versions).
    #[serde(default)]
    pub cpu: String,
    /// The network's arithmetic ([`crate::Learner::precision`]).
    #[serde(default)]
    pub precision: String,
}

/// Reads a `timings.csv`.
pub fn read_timings(path: &Path) -> Result<Vec<TimingRow>, AlError> {
    let bad = |reason: String| AlError::Config {
        path: path.to_owned(),
        reason,
    };
    csv::Reader::from_path(path)
        .map_err(|e| bad(format!("unreadable ({e})")))?
        .deserialize()
        .collect::<Result<_, _>>()
        .map_err(|e| bad(format!("bad row ({e})")))
}

/// Adds rows to a run folder's `timings.csv`.
#[derive(Debug)]
pub(crate) struct Timings {
    path: PathBuf,
    cpu: String,
    precision: String,
}

impl Timings {
    /// Rows measured on this machine's CPU with the network arithmetic `precision`.
    pub(crate) fn new(dir: &RunDir, precision: String) -> Self {
        Self {
            path: dir.file(TIMINGS_CSV),
            cpu: CpuInfo::this_machine().summary(),
            precision,
        }
    }

    fn row(
        &self,
        phase: Phase,
        mission: Option<usize>,
        labelled: usize,
        epochs: usize,
        seconds: f64,
    ) -> TimingRow {
        TimingRow {
            phase,
            mission,
            labelled_images: labelled,
            epochs,
            seconds,
            cpu: self.cpu.clone(),
            precision: self.precision.clone(),
        }
    }

    /// `evaluation` of the network trained after `mission` (`None`: the pretrained one).
    pub(crate) fn evaluation(
        &self,
        mission: Option<usize>,
        labelled: usize,
        since: Instant,
    ) -> Result<(), AlError> {
        self.add(&[self.row(
            Phase::Evaluation,
            mission,
            labelled,
            0,
            since.elapsed().as_secs_f64(),
        )])
    }

    /// The flight of `mission`.
    pub(crate) fn flight(
        &self,
        mission: usize,
        labelled: usize,
        since: Instant,
    ) -> Result<(), AlError> {
        self.add(&[self.row(
            Phase::Flight,
            Some(mission),
            labelled,
            0,
            since.elapsed().as_secs_f64(),
        )])
    }

    /// The retraining after `mission`: its optimiser steps and its validation passes.
    pub(crate) fn retraining(
        &self,
        mission: usize,
        labelled: usize,
        r: &Retrained,
    ) -> Result<(), AlError> {
        let row =
            |phase, seconds| self.row(phase, Some(mission), labelled, r.end.epochs_run, seconds);
        self.add(&[
            row(Phase::RetrainingSteps, r.train_s),
            row(Phase::RetrainingValidation, r.validation_s),
        ])
    }

    /// Rewrites the file with `rows` added, atomically like every file of a run folder
    /// (it holds a few rows per mission). The rows already there are read and written
    /// again, so a file of an older version gains the machine columns.
    fn add(&self, rows: &[TimingRow]) -> Result<(), AlError> {
        let mut all = if self.path.exists() {
            read_timings(&self.path)?
        } else {
            Vec::new()
        };
        all.extend(rows.iter().cloned().map(|mut r| {
            r.seconds = (r.seconds * 1e3).round() / 1e3;
            r
        }));
        write_atomic(&self.path, |w| {
            let mut csv = csv::Writer::from_writer(w);
            for r in &all {
                csv.serialize(r)?;
            }
            csv.flush()
        })
        .map_err(|e| AlError::io(&self.path, e))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_append_under_one_header() {
        let tmp = tempfile::tempdir().unwrap();
        let dir = RunDir::open(&tmp.path().join("run"), crate::OpenMode::New).unwrap();
        std::fs::write(
            dir.file(TIMINGS_CSV),
            "phase,mission,labelled_images,epochs,seconds\nflight,0,0,0,1.500\n",
        )
        .unwrap();
        let t = Timings::new(&dir, "bf16".into());
        t.evaluation(None, 0, Instant::now()).unwrap();
        let r = Retrained {
            end: ipp_core::TrainingEnd {
                epochs_run: 4,
                ..ipp_core::TrainingEnd::default()
            },
            train_s: 2.5,
            validation_s: 0.25,
        };
        t.retraining(0, 17, &r).unwrap();
        let text = std::fs::read_to_string(dir.file(TIMINGS_CSV)).unwrap();
        let lines: Vec<_> = text.lines().collect();
        assert_eq!(
            lines[0],
            "phase,mission,labelled_images,epochs,seconds,cpu,precision"
        );
        assert_eq!(
            lines[1], "flight,0,0,0,1.5,,",
            "an older file's row is kept"
        );
        let cpu = CpuInfo::this_machine().summary();
        assert!(lines[2].starts_with("evaluation,,0,0,"), "{}", lines[2]);
        assert_eq!(
            lines[3..],
            [
                format!("retraining_steps,0,17,4,2.5,{cpu},bf16"),
                format!("retraining_validation,0,17,4,0.25,{cpu},bf16")
            ]
        );
        let rows = read_timings(&dir.file(TIMINGS_CSV)).unwrap();
        assert_eq!(rows.len(), 4);
        assert_eq!(
            (rows[2].phase, rows[2].seconds, rows[2].precision.as_str()),
            (Phase::RetrainingSteps, 2.5, "bf16")
        );
        assert_eq!(rows[2].cpu, cpu);
    }
}
