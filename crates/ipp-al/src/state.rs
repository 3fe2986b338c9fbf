//! The run journal (`state.json`): everything needed to continue a run after a
//! crash. It is rewritten atomically after every mission step and after every
//! training, so a kill at any moment loses at most the step in flight, which the
//! resumed run repeats identically (all randomness is derived from the run seed,
//! the mission and the step).

use crate::AlError;
use ipp_core::Pose;
use ipp_core::fsutil::write_atomic_bytes;
use ipp_metrics::SegmentationReport;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Journal format version, bumped on incompatible changes.
pub const STATE_VERSION: u32 = 1;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunState {
    pub version: u32,
    /// The resolved configuration the run started with; a resume must match it.
    pub config_yaml: String,
    /// Test metrics of the pretrained network, before any labelled image.
    pub pretrained: Option<EvalRecord>,
    pub missions: Vec<MissionLog>,
}

/// One mission: the poses flown so far and, once trained, the evaluation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MissionLog {
    pub mission: usize,
    pub steps: Vec<StepRecord>,
    /// The planner said done or the budget ran out.
    pub flown: bool,
    /// Set after retraining on everything collected up to this mission.
    pub result: Option<EvalRecord>,
}

/// One image taken: where, which stored pair it is, and the budget left after it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StepRecord {
    pub pose: Pose,
    /// Index of the pair in `training_set/{image,anno}`.
    pub pair: usize,
    pub budget_left: f64,
    /// Unlabelled stream images mapped on the hop that led here (stored in
    /// `missions/mission_%02d/stream/`, numbered through the mission); 0 in journals
    /// without the stream.
    #[serde(default)]
    pub stream: usize,
}

/// Test-set evaluation after a training.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EvalRecord {
    pub labelled_images: usize,
    /// Epoch whose checkpoint was kept (best validation mIoU); 0 for the pretrained net.
    pub best_epoch: usize,
    /// Epochs the retraining ran (0 for the pretrained net and in journals that predate it).
    #[serde(default)]
    pub epochs_run: usize,
    /// The plateau rule ended the retraining, not the epoch cap: it converged.
    #[serde(default)]
    pub stopped_on_plateau: bool,
    pub report: SegmentationReport,
}

impl EvalRecord {
    /// The evaluation of the pretrained network, before any labelled image.
    #[must_use]
    pub fn pretrained(report: SegmentationReport) -> Self {
        Self {
            labelled_images: 0,
            best_epoch: 0,
            epochs_run: 0,
            stopped_on_plateau: false,
            report,
        }
    }
}

impl RunState {
    #[must_use]
    pub fn new(config_yaml: String) -> Self {
        Self {
            version: STATE_VERSION,
            config_yaml,
            pretrained: None,
            missions: Vec::new(),
        }
    }

    /// Puts `log` in its mission's place; later missions' logs cannot exist yet.
    pub fn set_mission(&mut self, log: MissionLog) {
        self.missions.truncate(log.mission);
        self.missions.push(log);
    }

    /// Number of labelled pairs collected over all missions.
    #[must_use]
    pub fn labelled(&self) -> usize {
        self.missions.iter().map(|m| m.steps.len()).sum()
    }

    /// Evaluations in order: the pretrained one, then one per trained mission.
    pub fn evaluations(&self) -> impl Iterator<Item = (Option<usize>, &EvalRecord)> {
        self.pretrained.iter().map(|r| (None, r)).chain(
            self.missions
                .iter()
                .filter_map(|m| m.result.as_ref().map(|r| (Some(m.mission), r))),
        )
    }

    pub fn load(path: &Path) -> Result<Self, AlError> {
        let text = std::fs::read_to_string(path).map_err(|e| AlError::io(path, e))?;
        let state: Self = serde_json::from_str(&text).map_err(|e| AlError::Journal {
            path: path.to_path_buf(),
            reason: e.to_string(),
        })?;
        if state.version != STATE_VERSION {
            return Err(AlError::Journal {
                path: path.to_path_buf(),
                reason: format!(
                    "journal version {} is not the supported version {STATE_VERSION}",
                    state.version
                ),
            });
        }
        Ok(state)
    }

    /// Atomically replaces the journal at `path`.
    pub fn commit(&self, path: &Path) -> Result<(), AlError> {
        let json = serde_json::to_vec_pretty(self).map_err(|e| AlError::Journal {
            path: path.to_path_buf(),
            reason: e.to_string(),
        })?;
        write_atomic_bytes(path, &json).map_err(|e| AlError::io(path, e))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn journal_round_trips_and_rejects_other_versions() {
        let tmp = tempfile::tempdir().unwrap();
        let path = tmp.path().join("state.json");
        let mut state = RunState::new("seed: 1\n".into());
        state.missions.push(MissionLog {
            mission: 0,
            steps: vec![StepRecord {
                pose: Pose::new(30.0, 30.0, 30.0),
                pair: 0,
                budget_left: 600.0,
                stream: 0,
            }],
            flown: false,
            result: None,
        });
        state.commit(&path).unwrap();
        let back = RunState::load(&path).unwrap();
        assert_eq!(back, state);
        assert_eq!(back.labelled(), 1);
        let text = std::fs::read_to_string(&path)
            .unwrap()
            .replace("\"version\": 1", "\"version\": 99");
        std::fs::write(&path, text).unwrap();
        assert!(
            RunState::load(&path)
                .unwrap_err()
                .to_string()
                .contains("version 99")
        );
        std::fs::write(&path, "{ not json").unwrap();
        assert!(matches!(
            RunState::load(&path),
            Err(AlError::Journal { .. })
        ));
    }
    #[test]
    fn journal_written_before_the_test_loss_still_resumes() {
        let mut eval = ipp_metrics::Evaluator::new(3).unwrap();
        let probs = ndarray::Array3::from_elem((3, 1, 2), 0.5f32);
        eval.add(probs.view(), ndarray::arr2(&[[1u8, 2]]).view())
            .unwrap();
        let report = eval.report(None).unwrap();
        assert!(report.loss.is_some());
        let mut state = RunState::new("seed: 1\n".into());
        state.pretrained = Some(EvalRecord::pretrained(report));
        let mut value = serde_json::to_value(&state).unwrap();
        value["pretrained"]["report"]
            .as_object_mut()
            .unwrap()
            .remove("loss");
        // Journals older than the retraining's end record lack these two fields as well.
        let pretrained = value["pretrained"].as_object_mut().unwrap();
        pretrained.remove("epochs_run");
        pretrained.remove("stopped_on_plateau");
        let tmp = tempfile::tempdir().unwrap();
        let path = tmp.path().join("state.json");
        std::fs::write(&path, value.to_string()).unwrap();
        let back = RunState::load(&path).unwrap();
        let back = back.pretrained.unwrap();
        assert_eq!(back.report.loss, None);
        assert_eq!((back.epochs_run, back.stopped_on_plateau), (0, false));
    }
}
