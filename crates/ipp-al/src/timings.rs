//! `timings.csv`: the wall time of each piece of a run's work (evaluations, flights,
//! retraining steps and validation passes), to size a schedule on other hardware. It is
//! kept apart from the metrics and the journal, which a resumed run reproduces byte for
//! byte: each process appends the rows of the work it did, so a resumed run has the rows of
//! both processes and a flight interrupted midway has a row for each part.

use crate::{AlError, Retrained, RunDir};
use ipp_core::fsutil::write_atomic;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The file's name in a run folder.
pub const TIMINGS_CSV: &str = "timings.csv";
const HEADER: &str = "phase,mission,labelled_images,epochs,seconds\n";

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

impl Phase {
    fn name(self) -> &'static str {
        match self {
            Self::Evaluation => "evaluation",
            Self::Flight => "flight",
            Self::RetrainingSteps => "retraining_steps",
            Self::RetrainingValidation => "retraining_validation",
        }
    }
}

/// One row of `timings.csv`; the field names are its columns.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TimingRow {
    pub phase: Phase,
    pub mission: Option<usize>,
    /// Labelled images after the mission (0 before the first).
    pub labelled_images: usize,
    /// Epochs of a retraining's rows, else 0.
    pub epochs: usize,
    pub seconds: f64,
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
}

impl Timings {
    pub(crate) fn new(dir: &RunDir) -> Self {
        Self {
            path: dir.file(TIMINGS_CSV),
        }
    }

    /// `evaluation` of the network trained after `mission` (`None`: the pretrained one).
    pub(crate) fn evaluation(
        &self,
        mission: Option<usize>,
        labelled: usize,
        since: Instant,
    ) -> Result<(), AlError> {
        self.add(&[TimingRow {
            phase: Phase::Evaluation,
            mission,
            labelled_images: labelled,
            epochs: 0,
            seconds: since.elapsed().as_secs_f64(),
        }])
    }

    /// The flight of `mission`.
    pub(crate) fn flight(
        &self,
        mission: usize,
        labelled: usize,
        since: Instant,
    ) -> Result<(), AlError> {
        self.add(&[TimingRow {
            phase: Phase::Flight,
            mission: Some(mission),
            labelled_images: labelled,
            epochs: 0,
            seconds: since.elapsed().as_secs_f64(),
        }])
    }

    /// The retraining after `mission`: its optimiser steps and its validation passes.
    pub(crate) fn retraining(
        &self,
        mission: usize,
        labelled: usize,
        r: &Retrained,
    ) -> Result<(), AlError> {
        let row = |phase, seconds| TimingRow {
            phase,
            mission: Some(mission),
            labelled_images: labelled,
            epochs: r.epochs_run,
            seconds,
        };
        self.add(&[
            row(Phase::RetrainingSteps, r.train_s),
            row(Phase::RetrainingValidation, r.validation_s),
        ])
    }

    /// Rewrites the file with `rows` added, atomically like every file of a run folder
    /// (it holds a few rows per mission).
    fn add(&self, rows: &[TimingRow]) -> Result<(), AlError> {
        let io = |e| AlError::io(&self.path, e);
        let old = match std::fs::read_to_string(&self.path) {
            Ok(text) => text,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => HEADER.to_owned(),
            Err(e) => return Err(io(e)),
        };
        write_atomic(&self.path, |w| {
            w.write_all(old.as_bytes())?;
            for r in rows {
                let mission = r.mission.map_or(String::new(), |m| m.to_string());
                writeln!(
                    w,
                    "{},{mission},{},{},{:.3}",
                    r.phase.name(),
                    r.labelled_images,
                    r.epochs,
                    r.seconds
                )?;
            }
            Ok(())
        })
        .map_err(io)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_append_under_one_header() {
        let tmp = tempfile::tempdir().unwrap();
        let dir = RunDir::open(&tmp.path().join("run"), crate::OpenMode::New).unwrap();
        let t = Timings::new(&dir);
        t.evaluation(None, 0, Instant::now()).unwrap();
        let r = Retrained {
            epochs_run: 4,
            train_s: 2.5,
            validation_s: 0.25,
            ..Retrained::default()
        };
        t.retraining(0, 17, &r).unwrap();
        let text = std::fs::read_to_string(dir.file(TIMINGS_CSV)).unwrap();
        let lines: Vec<_> = text.lines().collect();
        assert_eq!(lines[0], HEADER.trim_end());
        assert!(lines[1].starts_with("evaluation,,0,0,"), "{}", lines[1]);
        assert_eq!(
            lines[2..],
            [
                "retraining_steps,0,17,4,2.500",
                "retraining_validation,0,17,4,0.250"
            ]
        );
        let rows = read_timings(&dir.file(TIMINGS_CSV)).unwrap();
        assert_eq!(rows.len(), 3);
        assert_eq!(
            (rows[1].phase, rows[1].seconds),
            (Phase::RetrainingSteps, 2.5)
        );
    }
}
