//! A sweep: the runs of a planner comparison (planner x seed) as independent jobs,
//! each with a stable id and its own run folder, so that any scheduler (`ipp
//! compare` in one process, separate local processes, a Slurm job array) runs them
//! in any order and [`collect`] aggregates whatever has finished.
//!
//! Sweep folder layout (the run folders are those `ipp compare` has always used):
//!
//! ```text
//! sweep.json                 the job list (planners, seeds, missions per run)
//! <planner>/seed_<seed>/     one run folder per job (see `RunDir`)
//! jobs/<job id>.exit         exit status of the job's last attempt
//! compare.{png,md,json,csv}  the comparison of the finished runs (see `compare`)
//! missing.txt                the jobs the last collect found unfinished (absent when none)
//! ```

use crate::compare::{CompareOptions, PlannerRuns, SeedCurve, write_comparison};
use crate::{AlError, RunState, learning_curve};
use ipp_core::fsutil::write_atomic_bytes;
use ipp_plan::PlannerKind;
use serde::{Deserialize, Serialize};
use std::fmt;
use std::path::{Path, PathBuf};

/// File name of the job list in a sweep folder.
pub const SWEEP_JSON: &str = "sweep.json";

/// Exit status of a run stopped on request (SIGTERM) after a journaled step:
/// `EX_TEMPFAIL`, "try again", which the Slurm array script answers with a requeue.
pub const EXIT_STOPPED: i32 = 75;

/// One run of a sweep: a planner flown with one seed.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RunJob {
    /// Canonical planner name ([`PlannerKind::name`]).
    pub planner: String,
    pub seed: u64,
}

impl RunJob {
    /// Stable id, `run/<planner>/seed_<seed>`: the same in every backend and log.
    #[must_use]
    pub fn id(&self) -> String {
        format!("run/{}/seed_{}", self.planner, self.seed)
    }

    /// The run folder inside the sweep folder `root`.
    #[must_use]
    pub fn folder(&self, root: &Path) -> PathBuf {
        root.join(&self.planner).join(format!("seed_{}", self.seed))
    }

    /// Where the backend records the exit status of the job's last attempt.
    #[must_use]
    pub fn exit_file(&self, root: &Path) -> PathBuf {
        root.join("jobs").join(format!("{}.exit", self.id()))
    }
}

/// The job list of a sweep, as `sweep.json` holds it.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Sweep {
    /// Canonical planner names, in the order of the outputs.
    pub planners: Vec<String>,
    pub seeds: Vec<u64>,
    /// Missions of every run: a run is finished once all of them are trained.
    pub missions: usize,
}

/// Where a job stands, read from its run folder and exit file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum JobStatus {
    /// No journal yet.
    Pending,
    /// Journaled but not finished: running now, or stopped and waiting for a resume.
    Started { trained_missions: usize },
    /// Its last attempt failed with this exit status (neither 0 nor [`EXIT_STOPPED`]).
    Failed { exit_code: i32 },
    /// Every mission trained.
    Done,
}

impl fmt::Display for JobStatus {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Pending => f.write_str("pending"),
            Self::Started { trained_missions } => {
                write!(f, "started ({trained_missions} mission(s) trained)")
            }
            Self::Failed { exit_code } => write!(f, "failed (exit status {exit_code})"),
            Self::Done => f.write_str("done"),
        }
    }
}

impl Sweep {
    /// The sweep of `planners` x `seeds`; planner names are checked and made
    /// canonical, and a planner or seed named twice is an error (two jobs would
    /// share one folder).
    pub fn new(planners: &[String], seeds: &[u64], missions: usize) -> Result<Self, AlError> {
        if planners.is_empty() || seeds.is_empty() {
            return Err(AlError::Sweep(
                "a sweep needs at least one planner and one seed".into(),
            ));
        }
        let planners = planners
            .iter()
            .map(|p| Ok(PlannerKind::parse(p)?.name().to_owned()))
            .collect::<Result<Vec<_>, AlError>>()?;
        if let Some(p) = first_repeat(&planners) {
            return Err(AlError::Sweep(format!("planner {p} is named twice")));
        }
        if let Some(s) = first_repeat(seeds) {
            return Err(AlError::Sweep(format!("seed {s} is named twice")));
        }
        Ok(Self {
            planners,
            seeds: seeds.to_vec(),
            missions,
        })
    }

    /// The run jobs, planner by planner; a job's position is its array task index.
    #[must_use]
    pub fn runs(&self) -> Vec<RunJob> {
        self.planners
            .iter()
            .flat_map(|planner| {
                self.seeds.iter().map(move |&seed| RunJob {
                    planner: planner.clone(),
                    seed,
                })
            })
            .collect()
    }

    /// The job with this id or array task index.
    pub fn job(&self, id_or_index: &str) -> Result<RunJob, AlError> {
        let runs = self.runs();
        let found = match id_or_index.parse::<usize>() {
            Ok(index) => runs.get(index).cloned(),
            Err(_) => runs.into_iter().find(|j| j.id() == id_or_index),
        };
        found.ok_or_else(|| {
            AlError::Sweep(format!(
                "no job {id_or_index} in this sweep (ids run/<planner>/seed_<seed>, or indices 0..{})",
                self.planners.len() * self.seeds.len()
            ))
        })
    }

    /// Writes `sweep.json` into `root`. A different job list already there is an
    /// error: its run folders would be mixed with this sweep's.
    pub fn save(&self, root: &Path) -> Result<(), AlError> {
        let path = root.join(SWEEP_JSON);
        if path.is_file() {
            let existing = Self::load(root)?;
            if existing != *self {
                return Err(AlError::Sweep(format!(
                    "{} holds another sweep ({} x {} seeds, {} missions): choose another folder",
                    path.display(),
                    existing.planners.join(","),
                    existing.seeds.len(),
                    existing.missions
                )));
            }
            return Ok(());
        }
        let json = serde_json::to_vec_pretty(self).map_err(|e| AlError::Serialise {
            what: "the sweep",
            reason: e.to_string(),
        })?;
        write_atomic_bytes(&path, &json).map_err(|e| AlError::io(&path, e))
    }

    /// Reads `sweep.json` from `root`.
    pub fn load(root: &Path) -> Result<Self, AlError> {
        let path = root.join(SWEEP_JSON);
        let text = std::fs::read_to_string(&path).map_err(|e| AlError::io(&path, e))?;
        serde_json::from_str(&text).map_err(|e| AlError::Journal {
            path,
            reason: e.to_string(),
        })
    }

    /// The status of `job`, from its journal and exit file.
    pub fn status(&self, root: &Path, job: &RunJob) -> Result<JobStatus, AlError> {
        let state = job.folder(root).join("state.json");
        let trained_missions = if state.is_file() {
            let state = RunState::load(&state)?;
            if self.is_finished(&state) {
                return Ok(JobStatus::Done);
            }
            Some(state.missions.iter().filter(|m| m.result.is_some()).count())
        } else {
            None
        };
        let exit = job.exit_file(root);
        let exit_code = match std::fs::read_to_string(&exit) {
            Ok(text) => Some(text.trim().parse::<i32>().map_err(|e| AlError::Journal {
                path: exit.clone(),
                reason: e.to_string(),
            })?),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => None,
            Err(e) => return Err(AlError::io(&exit, e)),
        };
        Ok(match (exit_code, trained_missions) {
            (Some(code), _) if code != 0 && code != EXIT_STOPPED => {
                JobStatus::Failed { exit_code: code }
            }
            (_, Some(trained_missions)) => JobStatus::Started { trained_missions },
            (_, None) => JobStatus::Pending,
        })
    }

    /// The pretrained evaluation and every mission are trained.
    fn is_finished(&self, state: &RunState) -> bool {
        state.pretrained.is_some()
            && state.missions.len() == self.missions
            && state.missions.iter().all(|m| m.result.is_some())
    }
}

fn first_repeat<T: PartialEq>(values: &[T]) -> Option<&T> {
    values
        .iter()
        .enumerate()
        .find_map(|(i, v)| values[..i].contains(v).then_some(v))
}

/// What [`collect`] found.
#[derive(Debug)]
pub struct Collected {
    /// The body of `compare.md`; `None` when no run has finished.
    pub markdown: Option<String>,
    /// Every unfinished job with its status, in job order.
    pub missing: Vec<(RunJob, JobStatus)>,
}

/// Writes the comparison of the finished runs of the sweep in `root` and lists the
/// unfinished ones in `missing.txt` (removed when every run has finished).
pub fn collect(root: &Path, sweep: &Sweep, options: &CompareOptions) -> Result<Collected, AlError> {
    let mut planners: Vec<PlannerRuns> = Vec::new();
    let mut missing = Vec::new();
    for job in sweep.runs() {
        let status = sweep.status(root, &job)?;
        if status != JobStatus::Done {
            missing.push((job, status));
            continue;
        }
        let state = RunState::load(&job.folder(root).join("state.json"))?;
        let run = SeedCurve {
            seed: job.seed,
            curve: learning_curve(&state),
        };
        match planners.iter_mut().find(|p| p.planner == job.planner) {
            Some(p) => p.runs.push(run),
            None => planners.push(PlannerRuns {
                planner: job.planner,
                runs: vec![run],
            }),
        }
    }
    let markdown = if planners.is_empty() {
        None
    } else {
        Some(write_comparison(root, &planners, options)?)
    };
    let path = root.join("missing.txt");
    if missing.is_empty() {
        match std::fs::remove_file(&path) {
            Err(e) if e.kind() != std::io::ErrorKind::NotFound => {
                return Err(AlError::io(&path, e));
            }
            _ => {}
        }
    } else {
        let text: String = missing
            .iter()
            .map(|(job, status)| format!("{}\t{status}\n", job.id()))
            .collect();
        write_atomic_bytes(&path, text.as_bytes()).map_err(|e| AlError::io(&path, e))?;
    }
    Ok(Collected { markdown, missing })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sweep() -> Sweep {
        Sweep::new(&["coverage".into(), "random".into()], &[3, 1], 2).unwrap()
    }

    #[test]
    fn jobs_have_stable_ids_folders_and_indices() {
        let sweep = sweep();
        let ids: Vec<String> = sweep.runs().iter().map(RunJob::id).collect();
        assert_eq!(
            ids,
            [
                "run/lawnmower/seed_3",
                "run/lawnmower/seed_1",
                "run/random/seed_3",
                "run/random/seed_1"
            ]
        );
        let job = sweep.job("2").unwrap();
        assert_eq!(sweep.job("run/random/seed_3").unwrap(), job);
        assert_eq!(job.folder(Path::new("out")), Path::new("out/random/seed_3"));
        let err = sweep.job("4").unwrap_err().to_string();
        assert!(err.contains("no job 4") && err.contains("0..4"), "{err}");
        assert!(sweep.job("run/mcts/seed_3").is_err());
    }

    #[test]
    fn bad_job_lists_are_refused() {
        let err = |planners: &[&str], seeds: &[u64]| {
            let planners: Vec<String> = planners.iter().map(|p| (*p).to_owned()).collect();
            Sweep::new(&planners, seeds, 1).unwrap_err().to_string()
        };
        assert!(err(&[], &[0]).contains("at least one planner"));
        assert!(err(&["lawnmower", "coverage"], &[0]).contains("lawnmower is named twice"));
        assert!(err(&["random"], &[2, 2]).contains("seed 2 is named twice"));
        assert!(err(&["teleport"], &[0]).contains("teleport"));
    }

    #[test]
    fn the_job_list_is_kept_and_another_one_refused() {
        let tmp = tempfile::tempdir().unwrap();
        let sweep = sweep();
        sweep.save(tmp.path()).unwrap();
        sweep.save(tmp.path()).unwrap();
        assert_eq!(Sweep::load(tmp.path()).unwrap(), sweep);
        let other = Sweep::new(&["random".into()], &[3], 2).unwrap();
        let err = other.save(tmp.path()).unwrap_err().to_string();
        assert!(err.contains("another sweep"), "{err}");
    }

    #[test]
    fn status_reads_the_journal_and_the_exit_file() {
        let tmp = tempfile::tempdir().unwrap();
        let sweep = sweep();
        let job = sweep.job("0").unwrap();
        assert_eq!(sweep.status(tmp.path(), &job).unwrap(), JobStatus::Pending);
        let folder = job.folder(tmp.path());
        std::fs::create_dir_all(&folder).unwrap();
        RunState::new("seed: 3\n".into())
            .commit(&folder.join("state.json"))
            .unwrap();
        assert_eq!(
            sweep.status(tmp.path(), &job).unwrap(),
            JobStatus::Started {
                trained_missions: 0
            }
        );
        let exit = job.exit_file(tmp.path());
        std::fs::create_dir_all(exit.parent().unwrap()).unwrap();
        for stopped_or_ok in ["0\n", "75\n"] {
            std::fs::write(&exit, stopped_or_ok).unwrap();
            assert!(matches!(
                sweep.status(tmp.path(), &job).unwrap(),
                JobStatus::Started { .. }
            ));
        }
        std::fs::write(&exit, "1\n").unwrap();
        assert_eq!(
            sweep.status(tmp.path(), &job).unwrap(),
            JobStatus::Failed { exit_code: 1 }
        );
        assert_eq!(
            sweep.status(tmp.path(), &job).unwrap().to_string(),
            "failed (exit status 1)"
        );
    }
}
