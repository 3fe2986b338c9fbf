//! `timings.csv`: the wall time of each piece of a run's work (evaluations, flights,
//! retraining steps and validation passes), to size a schedule on other hardware. It is
//! kept apart from the metrics and the journal, which a resumed run reproduces byte for
//! byte: each process appends the rows of the work it did, so a resumed run has the rows of
//! both processes and a flight interrupted midway has a row for each part.

use crate::{AlError, Retrained, RunDir};
use std::io::Write;
use std::path::PathBuf;
use std::time::Instant;

const HEADER: &str = "phase,mission,labelled_images,epochs,seconds\n";

/// Appends rows to a run folder's `timings.csv`.
#[derive(Debug)]
pub(crate) struct Timings {
    path: PathBuf,
}

impl Timings {
    pub(crate) fn new(dir: &RunDir) -> Self {
        Self {
            path: dir.file("timings.csv"),
        }
    }

    /// `evaluation` of the network trained after `mission` (`None`: the pretrained one).
    pub(crate) fn evaluation(
        &self,
        mission: Option<usize>,
        labelled: usize,
        since: Instant,
    ) -> Result<(), AlError> {
        self.append(
            "evaluation",
            mission,
            labelled,
            0,
            since.elapsed().as_secs_f64(),
        )
    }

    /// The flight of `mission` (planning, images, their segmentation and mapping).
    pub(crate) fn flight(
        &self,
        mission: usize,
        labelled: usize,
        since: Instant,
    ) -> Result<(), AlError> {
        self.append(
            "flight",
            Some(mission),
            labelled,
            0,
            since.elapsed().as_secs_f64(),
        )
    }

    /// The retraining after `mission`: its optimiser steps and its validation passes.
    pub(crate) fn retraining(
        &self,
        mission: usize,
        labelled: usize,
        r: &Retrained,
    ) -> Result<(), AlError> {
        self.append(
            "retraining_steps",
            Some(mission),
            labelled,
            r.epochs_run,
            r.train_s,
        )?;
        self.append(
            "retraining_validation",
            Some(mission),
            labelled,
            r.epochs_run,
            r.validation_s,
        )
    }

    fn append(
        &self,
        phase: &str,
        mission: Option<usize>,
        labelled: usize,
        epochs: usize,
        seconds: f64,
    ) -> Result<(), AlError> {
        let io = |e| AlError::io(&self.path, e);
        let mut file = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(&self.path)
            .map_err(io)?;
        let mission = mission.map_or(String::new(), |m| m.to_string());
        let header = if file.metadata().map_err(io)?.len() == 0 {
            HEADER
        } else {
            ""
        };
        writeln!(
            file,
            "{header}{phase},{mission},{labelled},{epochs},{seconds:.3}"
        )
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
        let text = std::fs::read_to_string(dir.file("timings.csv")).unwrap();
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
    }
}
