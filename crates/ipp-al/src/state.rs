//! The run journal (`state.json`): everything needed to continue a run after a
//! crash. It is rewritten atomically after every mission step and after every
//! training, so a kill at any moment loses at most the step in flight, which the
//! resumed run repeats identically (all randomness is derived from the run seed,
//! the mission and the step).
//!
//! A resume trusts nothing it cannot check: the journal carries the SHA-256 of every
//! file it refers to (collected pairs, stream images, models) and a seal, the digest
//! of each of its own sections, so a hand-edited journal or a swapped file is refused
//! with the section or file named instead of being trained on or reported.

use crate::AlError;
use ipp_core::fsutil::write_atomic_bytes;
use ipp_core::{Pose, TrainingEnd, UavSpec};
use ipp_metrics::SegmentationReport;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use std::collections::BTreeMap;
use std::path::Path;

/// Journal format version, bumped on incompatible changes.
pub const STATE_VERSION: u32 = 1;

/// The run journal, `state.json` (see the module): the configuration, the evaluations,
/// every mission's steps, the digests of the files it refers to and its seal.
/// [`RunState::commit`] writes it, [`RunState::load`] reads and checks it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunState {
    /// Journal format version; a journal of another version than this tool writes is
    /// refused.
    pub version: u32,
    /// The resolved configuration the run started with; a resume must match it.
    pub config_yaml: String,
    /// Test metrics of the pretrained network, before any labelled image.
    pub pretrained: Option<EvalRecord>,
    /// One log per mission begun, in mission order (`missions[m].mission == m`).
    pub missions: Vec<MissionLog>,
    /// SHA-256 (hex) of every file of the run folder that the journal refers to,
    /// keyed by its path relative to the folder.
    #[serde(default)]
    pub files: BTreeMap<String, String>,
    /// Digest of each section above as this tool wrote it (see [`RunState::commit`]);
    /// empty in journals older than the seal, which are not checked.
    #[serde(default)]
    pub seal: BTreeMap<String, String>,
}

/// One mission: the poses flown so far and, once trained, the evaluation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MissionLog {
    /// The mission's number, from 0: its place in [`RunState::missions`].
    pub mission: usize,
    /// The images taken so far, in flight order, one collected pair each.
    pub steps: Vec<StepRecord>,
    /// The planner said done or the budget ran out.
    pub flown: bool,
    /// Flown, but a person has not yet labelled its images (`annotations.annotator:
    /// person`); left out of the journal while false, so an oracle run's journal is
    /// what it always was.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub awaiting_labels: bool,
    /// Pairs of this mission a person left unlabelled and the run was resumed with
    /// `--partial-labels`: training skips them. Left out of the journal while empty.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub unlabelled: Vec<usize>,
    /// The pseudo labels rendered from this mission's map for its retraining
    /// (`annotations.pseudo`); left out of the journal while empty.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub pseudo_labels: Vec<crate::pseudo::PseudoRecord>,
    /// Set after retraining on everything collected up to this mission.
    pub result: Option<EvalRecord>,
}

/// One image taken: where, which stored pair it is, and the budget left after it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StepRecord {
    /// Where the image was taken (world frame, m); a resume checks the replanned pose
    /// against it.
    pub pose: Pose,
    /// Index of the pair in `training_set/{image,anno}`.
    pub pair: usize,
    /// Flight-time budget left on arrival here, s: the mission's budget minus the
    /// flight times of the hops so far (checked on resume, [`RunState::check_budgets`]).
    pub budget_left: f64,
    /// Unlabelled stream images mapped on the hop that led here (stored in
    /// `missions/mission_%02d/stream/`, numbered through the mission); 0 in journals
    /// without the stream.
    #[serde(default)]
    pub stream: usize,
}

/// A training's end and its test-set evaluation. The journal spells it flat
/// (`labelled_images`, `best_epoch`, `epochs_run`, `stopped_on_plateau`, `report`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(from = "EvalRecordFields", into = "EvalRecordFields")]
pub struct EvalRecord {
    /// Labelled pairs the evaluated network was trained on (0: the pretrained one).
    pub labelled_images: usize,
    /// Labelled pixels of those pairs (the ignore class not counted; under sparse labels
    /// the chosen pixels); `None` in journals written before it was recorded.
    pub labelled_pixels: Option<u64>,
    /// Pseudo-labelled images it was trained on besides (`annotations.pseudo`).
    pub pseudo_images: usize,
    /// Their pseudo-labelled pixels.
    pub pseudo_pixels: u64,
    /// How the training behind it ended ([`TrainingEnd::default`] for the pretrained net).
    pub training: TrainingEnd,
    /// The network's metrics on the test set; `None` in a run without one (a survey
    /// with `evaluation.enabled: false`, journaled as `null`).
    pub report: Option<SegmentationReport>,
}

impl EvalRecord {
    /// The evaluation of the pretrained network, before any labelled image.
    #[must_use]
    pub fn pretrained(report: Option<SegmentationReport>) -> Self {
        Self {
            labelled_images: 0,
            labelled_pixels: Some(0),
            pseudo_images: 0,
            pseudo_pixels: 0,
            training: TrainingEnd::default(),
            report,
        }
    }
}

/// [`EvalRecord`] as the journal spells it: serde cannot flatten a field into a struct
/// that refuses unknown keys, and a journal with a key this tool does not write is refused.
#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct EvalRecordFields {
    labelled_images: usize,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    labelled_pixels: Option<u64>,
    #[serde(default, skip_serializing_if = "is_zero")]
    pseudo_images: usize,
    #[serde(default, skip_serializing_if = "is_zero")]
    pseudo_pixels: u64,
    best_epoch: usize,
    /// 0 in journals written before it was recorded.
    #[serde(default)]
    epochs_run: usize,
    #[serde(default)]
    stopped_on_plateau: bool,
    report: Option<SegmentationReport>,
}

impl From<EvalRecordFields> for EvalRecord {
    fn from(f: EvalRecordFields) -> Self {
        Self {
            labelled_images: f.labelled_images,
            labelled_pixels: f.labelled_pixels,
            pseudo_images: f.pseudo_images,
            pseudo_pixels: f.pseudo_pixels,
            training: TrainingEnd {
                best_epoch: f.best_epoch,
                epochs_run: f.epochs_run,
                stopped_on_plateau: f.stopped_on_plateau,
            },
            report: f.report,
        }
    }
}

impl From<EvalRecord> for EvalRecordFields {
    fn from(r: EvalRecord) -> Self {
        Self {
            labelled_images: r.labelled_images,
            labelled_pixels: r.labelled_pixels,
            pseudo_images: r.pseudo_images,
            pseudo_pixels: r.pseudo_pixels,
            best_epoch: r.training.best_epoch,
            epochs_run: r.training.epochs_run,
            stopped_on_plateau: r.training.stopped_on_plateau,
            report: r.report,
        }
    }
}

/// Left out of the journal while 0, so journals without pseudo labels read as before.
fn is_zero<T: Default + PartialEq>(n: &T) -> bool {
    *n == T::default()
}

impl MissionLog {
    /// The pairs of this mission that are trained on: every image taken but those a
    /// person left unlabelled.
    #[must_use]
    pub fn labelled(&self) -> usize {
        self.steps.len().saturating_sub(self.unlabelled.len())
    }
}

impl RunState {
    /// A fresh journal for a run of `config_yaml`: nothing evaluated or flown, no files,
    /// unsealed until its first [`RunState::commit`].
    #[must_use]
    pub fn new(config_yaml: String) -> Self {
        Self {
            version: STATE_VERSION,
            config_yaml,
            pretrained: None,
            missions: Vec::new(),
            files: BTreeMap::new(),
            seal: BTreeMap::new(),
        }
    }

    /// Records the digest of `path`, the file `relative` of the run folder, which the
    /// journal now refers to.
    pub fn record_file(&mut self, relative: &str, path: &Path) -> Result<(), AlError> {
        self.files.insert(relative.to_owned(), file_digest(path)?);
        Ok(())
    }

    /// Checks every journaled file under `root` against its recorded digest: a missing
    /// or changed file is an error naming it.
    pub fn verify_files(&self, root: &Path) -> Result<(), AlError> {
        for (relative, digest) in &self.files {
            let path = root.join(relative);
            if !path.is_file() {
                return Err(AlError::ResumeMismatch(format!(
                    "{} is missing: the journal refers to it (restore it, or start the run anew)",
                    path.display()
                )));
            }
            if file_digest(&path)? != *digest {
                return Err(AlError::ResumeMismatch(format!(
                    "{} differs from the file this run wrote (its SHA-256 is not the journal's): \
                     restore it, or start the run anew",
                    path.display()
                )));
            }
        }
        Ok(())
    }

    /// The digest of each section of the journal but the seal, by section name.
    fn sections(&self) -> Result<BTreeMap<String, String>, serde_json::Error> {
        let mut out = BTreeMap::new();
        out.insert("version".to_owned(), section_digest(&self.version)?);
        out.insert("config_yaml".to_owned(), section_digest(&self.config_yaml)?);
        out.insert("pretrained".to_owned(), section_digest(&self.pretrained)?);
        for (i, m) in self.missions.iter().enumerate() {
            out.insert(format!("missions[{i}]"), section_digest(m)?);
        }
        out.insert("files".to_owned(), section_digest(&self.files)?);
        Ok(out)
    }

    /// The first section whose digest is not the seal's: the part of the journal that
    /// was changed by something other than this tool.
    fn broken_seal(&self) -> Result<Option<String>, serde_json::Error> {
        if self.seal.is_empty() {
            return Ok(None);
        }
        let now = self.sections()?;
        let changed = now
            .iter()
            .find(|(name, digest)| self.seal.get(*name) != Some(digest))
            .map(|(name, _)| name.clone())
            .or_else(|| self.seal.keys().find(|k| !now.contains_key(*k)).cloned());
        Ok(changed)
    }

    /// Puts `log` in its mission's place; later missions' logs cannot exist yet.
    pub fn set_mission(&mut self, log: MissionLog) {
        self.missions.truncate(log.mission);
        self.missions.push(log);
    }

    /// Number of labelled pairs collected over all missions.
    #[must_use]
    pub fn labelled(&self) -> usize {
        self.missions.iter().map(MissionLog::labelled).sum()
    }

    /// Evaluations in order: the pretrained one, then one per trained mission.
    pub fn evaluations(&self) -> impl Iterator<Item = (Option<usize>, &EvalRecord)> {
        self.pretrained.iter().map(|r| (None, r)).chain(
            self.missions
                .iter()
                .filter_map(|m| m.result.as_ref().map(|r| (Some(m.mission), r))),
        )
    }

    /// Checks that every step's `budget_left` is what its mission's poses leave of
    /// `budget` under the UAV model `uav`, as the mission computed it: a journal that
    /// says otherwise was edited and would fly more (or less) than the budget.
    pub fn check_budgets(&self, budget: f64, uav: &UavSpec) -> Result<(), AlError> {
        for m in &self.missions {
            let mut left = budget;
            for (i, step) in m.steps.iter().enumerate() {
                if i > 0 {
                    left -= uav.flight_time(&m.steps[i - 1].pose, &step.pose);
                }
                if (step.budget_left - left).abs() > 1e-6 * left.abs().max(1.0) {
                    return Err(AlError::ResumeMismatch(format!(
                        "the journal's missions[{}].steps[{i}].budget_left = {} but the poses \
                         flown and the UAV model leave {left}: the journal was edited",
                        m.mission, step.budget_left
                    )));
                }
            }
        }
        Ok(())
    }

    /// Reads the journal at `path` and checks its seal ([`RunState::check_seal`]).
    pub fn load(path: &Path) -> Result<Self, AlError> {
        let state = Self::load_unsealed(path)?;
        state.check_seal(path)?;
        Ok(state)
    }

    /// Refuses a journal whose sections are not what this tool wrote, naming the
    /// first that differs; `path` is the journal's, for the message.
    pub fn check_seal(&self, path: &Path) -> Result<(), AlError> {
        let journal_error = |reason: String| AlError::Journal {
            path: path.to_path_buf(),
            reason,
        };
        match self
            .broken_seal()
            .map_err(|e| journal_error(e.to_string()))?
        {
            Some(section) => Err(journal_error(format!(
                "its section '{section}' is not what this tool wrote (its digest differs from the seal): \
                 the journal was edited; restore it, or start the run anew"
            ))),
            None => Ok(()),
        }
    }

    /// Reads the journal at `path` without checking its seal: a resume first checks
    /// what it can name more precisely ([`RunState::check_budgets`]).
    pub fn load_unsealed(path: &Path) -> Result<Self, AlError> {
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

    /// Seals the journal (see [`RunState::seal`]) and atomically replaces the file at
    /// `path` with it.
    pub fn commit(&mut self, path: &Path) -> Result<(), AlError> {
        let journal_error = |e: serde_json::Error| AlError::Journal {
            path: path.to_path_buf(),
            reason: e.to_string(),
        };
        self.seal = self.sections().map_err(journal_error)?;
        let json = serde_json::to_vec_pretty(self).map_err(journal_error)?;
        write_atomic_bytes(path, &json).map_err(|e| AlError::io(path, e))
    }
}

/// SHA-256 of a file's bytes, as hex.
fn file_digest(path: &Path) -> Result<String, AlError> {
    let bytes = std::fs::read(path).map_err(|e| AlError::io(path, e))?;
    Ok(hex(&Sha256::digest(&bytes)))
}

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

/// SHA-256 of a journal section's JSON, as hex.
fn section_digest<T: Serialize + ?Sized>(value: &T) -> Result<String, serde_json::Error> {
    Ok(hex(&Sha256::digest(serde_json::to_vec(value)?)))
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
            awaiting_labels: false,
            unlabelled: Vec::new(),
            pseudo_labels: Vec::new(),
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
    /// The seal names the edited section, the budget check the edited step, the file
    /// check the changed file.
    #[test]
    fn edits_of_the_journal_or_its_files_are_named() {
        let tmp = tempfile::tempdir().unwrap();
        let path = tmp.path().join("state.json");
        let uav = UavSpec::default();
        let poses = [Pose::new(30.0, 30.0, 30.0), Pose::new(60.0, 30.0, 30.0)];
        let mut state = RunState::new("seed: 1\n".into());
        let image = tmp.path().join("rgb_00000.png");
        std::fs::write(&image, "pixels").unwrap();
        state.record_file("rgb_00000.png", &image).unwrap();
        state.missions.push(MissionLog {
            mission: 0,
            steps: vec![
                StepRecord {
                    pose: poses[0],
                    pair: 0,
                    budget_left: 100.0,
                    stream: 0,
                },
                StepRecord {
                    pose: poses[1],
                    pair: 1,
                    budget_left: 100.0 - uav.flight_time(&poses[0], &poses[1]),
                    stream: 0,
                },
            ],
            flown: true,
            awaiting_labels: false,
            unlabelled: Vec::new(),
            pseudo_labels: Vec::new(),
            result: None,
        });
        state.commit(&path).unwrap();
        let back = RunState::load(&path).unwrap();
        back.check_budgets(100.0, &uav).unwrap();
        back.verify_files(tmp.path()).unwrap();

        let err = back.check_budgets(120.0, &uav).unwrap_err().to_string();
        assert!(
            err.contains("missions[0].steps[0].budget_left = 100"),
            "{err}"
        );
        let mut edited = back.clone();
        edited.missions[0].steps[1].budget_left += 300.0;
        let err = edited.check_budgets(100.0, &uav).unwrap_err().to_string();
        assert!(err.contains("missions[0].steps[1].budget_left"), "{err}");
        let err = edited.check_seal(&path).unwrap_err().to_string();
        assert!(err.contains("'missions[0]'"), "{err}");
        let mut forged = back.clone();
        forged.files.clear();
        assert!(
            forged
                .check_seal(&path)
                .unwrap_err()
                .to_string()
                .contains("'files'")
        );

        std::fs::write(&image, "other pixels").unwrap();
        let err = back.verify_files(tmp.path()).unwrap_err().to_string();
        assert!(err.contains("rgb_00000.png differs"), "{err}");
        std::fs::remove_file(&image).unwrap();
        let err = back.verify_files(tmp.path()).unwrap_err().to_string();
        assert!(err.contains("rgb_00000.png is missing"), "{err}");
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
        state.pretrained = Some(EvalRecord::pretrained(Some(report)));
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
        assert_eq!(back.report.unwrap().loss, None);
        assert_eq!(
            (back.training.epochs_run, back.training.stopped_on_plateau),
            (0, false)
        );
    }
}
