//! A sweep: the runs of a planner comparison (planner x seed) and, optionally, the
//! cells of the network studies (one trained network each) as independent jobs,
//! each with a stable id and its own output, so that any backend (in one process,
//! separate local processes, a Slurm job array; see [`backend`](crate::backend)) runs
//! them in any order and [`collect`] aggregates whatever has finished.
//!
//! Sweep folder layout (the run folders are those of `ipp compare`):
//!
//! ```text
//! sweep.json                 the job list (planners, seeds, missions per run)
//! <planner>/seed_<seed>/     one run folder per job (see `RunDir`)
//! ablation/, mc-samples/     the studies' folders: kept rows of each cell, then the tables
//! jobs/<job id>.exit         exit status of the job's last attempt
//! logs/, slurm/              the backends' job logs and batch scripts
//! compare.{png,md,json,csv}  the comparison of the finished runs (see `compare`)
//! missing.txt                the jobs the last collect found unfinished (absent when none)
//! ```

use crate::SweepError;
use crate::compare::{CompareOptions, PlannerRuns, SeedCurve, write_comparison};
use ipp_al::experiment::EXIT_STOPPED;
use ipp_al::{RunState, learning_curve};
use ipp_core::fsutil::write_atomic_bytes;
use ipp_plan::PlannerArm;
use serde::{Deserialize, Serialize};
use std::fmt;
use std::path::{Path, PathBuf};

/// File name of the job list in a sweep folder.
pub const SWEEP_JSON: &str = "sweep.json";

/// One run of a sweep: a planner flown with one seed.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RunJob {
    /// Canonical name of the planner arm ([`PlannerArm::name`]: the planner, and
    /// `+objective` when the arm sets one).
    pub planner: String,
    /// The run's seed (it overrides the configuration's `seed`); the run folder is
    /// `<planner>/seed_<seed>`.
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
}

/// One job of a sweep.
#[derive(Debug, Clone, PartialEq)]
pub enum Job {
    /// One run of the planner comparison.
    Run(RunJob),
    /// One network of the dropout ablation; `case` (its place in the variant x p
    /// grid) seeds it, as in `ipp experiment ablation`.
    Ablation {
        /// Dropout variant, as `network.epistemic_version` spells it.
        variant: String,
        /// Dropout probability, in [0, 1).
        p: f64,
        /// Index in the variant x p grid, variant by variant.
        case: usize,
    },
    /// One training seed of the MC-samples study.
    McSamples {
        /// The training seed.
        seed: u64,
    },
}

impl Job {
    /// Stable id: `run/<planner>/seed_<seed>`, `ablation/<variant>/p_<p>`, `mc-samples/seed_<seed>`.
    #[must_use]
    pub fn id(&self) -> String {
        match self {
            Self::Run(run) => run.id(),
            Self::Ablation { variant, p, .. } => format!("ablation/{variant}/p_{p}"),
            Self::McSamples { seed } => format!("mc-samples/seed_{seed}"),
        }
    }

    /// Where the job records the exit status of its last attempt.
    #[must_use]
    pub fn exit_file(&self, root: &Path) -> PathBuf {
        root.join("jobs").join(format!("{}.exit", self.id()))
    }
}

/// The network studies of a sweep (see `ipp experiment ablation` and `mc-samples`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StudyCells {
    /// Training, validation and test images of the studies' dataset.
    pub images: [usize; 3],
    /// Dropout variants of the ablation, as `network.epistemic_version` spells them; no
    /// variant: no ablation.
    pub ablation_variants: Vec<String>,
    /// Dropout probabilities, each in [0, 1); every variant is trained with each.
    pub ablation_probs: Vec<f64>,
    /// MC samples of the ablation's evaluations.
    pub ablation_samples: usize,
    /// Training seeds of the MC-samples study; none: no such study.
    pub mc_seeds: Vec<u64>,
    /// The numbers of MC samples it evaluates.
    pub mc_samples: Vec<usize>,
}

impl StudyCells {
    /// Checks what `ipp experiment` checks, so that no job fails on it later.
    pub fn validate(&self) -> Result<(), SweepError> {
        let bad = |why: String| Err(SweepError::Invalid(why));
        if self.images.contains(&0) {
            return bad(format!(
                "study images {:?}: every count must be positive",
                self.images
            ));
        }
        if let Some(v) = first_repeat(&self.ablation_variants) {
            return bad(format!("ablation variant {v} is named twice"));
        }
        if self.ablation_probs.iter().any(|p| !(0.0..1.0).contains(p)) {
            return bad(format!(
                "ablation probabilities {:?} must lie in [0, 1)",
                self.ablation_probs
            ));
        }
        if let Some(p) = first_repeat(&self.ablation_probs) {
            return bad(format!("ablation probability {p} is named twice"));
        }
        if !self.ablation_variants.is_empty()
            && (self.ablation_probs.is_empty() || self.ablation_samples == 0)
        {
            return bad("the ablation needs a probability and a positive sample count".into());
        }
        if let Some(s) = first_repeat(&self.mc_seeds) {
            return bad(format!("MC-samples seed {s} is named twice"));
        }
        if !self.mc_seeds.is_empty() && (self.mc_samples.is_empty() || self.mc_samples.contains(&0))
        {
            return bad(format!(
                "MC sample counts {:?} must be positive, at least one",
                self.mc_samples
            ));
        }
        Ok(())
    }

    /// The study cells as jobs: the ablation's grid, variant by variant, then the MC seeds.
    #[must_use]
    pub fn jobs(&self) -> Vec<Job> {
        let grid = self
            .ablation_variants
            .iter()
            .flat_map(|v| self.ablation_probs.iter().map(move |&p| (v, p)));
        let ablation = grid.enumerate().map(|(case, (variant, p))| Job::Ablation {
            variant: variant.clone(),
            p,
            case,
        });
        let mc = self.mc_seeds.iter().map(|&seed| Job::McSamples { seed });
        ablation.chain(mc).collect()
    }
}

/// The job list of a sweep, as `sweep.json` holds it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Sweep {
    /// Canonical planner names, in the order of the outputs.
    pub planners: Vec<String>,
    /// Run seeds; every planner is flown with each.
    pub seeds: Vec<u64>,
    /// Missions of every run: a run is finished once all of them are trained.
    pub missions: usize,
    /// The network studies' cells, if the sweep has them.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub studies: Option<StudyCells>,
}

/// Where a job stands, read from its run folder and exit file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum JobStatus {
    /// No journal yet.
    Pending,
    /// Journaled but not finished: running now, or stopped and waiting for a resume.
    Started {
        /// Missions whose retraining and evaluation are journaled.
        trained_missions: usize,
    },
    /// Its last attempt failed with this exit status (neither 0 nor [`EXIT_STOPPED`]).
    Failed {
        /// The exit status, from `jobs/<job id>.exit`.
        exit_code: i32,
    },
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
    pub fn new(planners: &[String], seeds: &[u64], missions: usize) -> Result<Self, SweepError> {
        if planners.is_empty() || seeds.is_empty() {
            return Err(SweepError::Invalid(
                "a sweep needs at least one planner and one seed".into(),
            ));
        }
        let planners = planners
            .iter()
            .map(|p| Ok(PlannerArm::parse(p)?.name()))
            .collect::<Result<Vec<_>, SweepError>>()?;
        if let Some(p) = first_repeat(&planners) {
            return Err(SweepError::Invalid(format!("planner {p} is named twice")));
        }
        if let Some(s) = first_repeat(seeds) {
            return Err(SweepError::Invalid(format!("seed {s} is named twice")));
        }
        Ok(Self {
            planners,
            seeds: seeds.to_vec(),
            missions,
            studies: None,
        })
    }

    /// The sweep with the cells of `studies` as further jobs.
    pub fn with_studies(mut self, studies: StudyCells) -> Result<Self, SweepError> {
        studies.validate()?;
        self.studies = Some(studies);
        Ok(self)
    }

    /// Every job: the runs, then the study cells; a job's position is its array task index.
    #[must_use]
    pub fn jobs(&self) -> Vec<Job> {
        let cells = self.studies.iter().flat_map(StudyCells::jobs);
        self.runs().into_iter().map(Job::Run).chain(cells).collect()
    }

    /// The run jobs, planner by planner.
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
    pub fn job(&self, id_or_index: &str) -> Result<Job, SweepError> {
        let jobs = self.jobs();
        let count = jobs.len();
        let found = match id_or_index.parse::<usize>() {
            Ok(index) => jobs.get(index).cloned(),
            Err(_) => jobs.into_iter().find(|j| j.id() == id_or_index),
        };
        found.ok_or_else(|| {
            SweepError::Invalid(format!(
                "no job {id_or_index} in this sweep (`ipp sweep status` lists their ids; indices 0..{count})"
            ))
        })
    }

    /// Writes `sweep.json` into `root`. A different job list already there is an
    /// error: its run folders would be mixed with this sweep's.
    pub fn save(&self, root: &Path) -> Result<(), SweepError> {
        let path = root.join(SWEEP_JSON);
        if path.is_file() {
            let existing = Self::load(root)?;
            if existing != *self {
                return Err(SweepError::Invalid(format!(
                    "{} holds another sweep ({} x {} seeds, {} missions{}): choose another folder",
                    path.display(),
                    existing.planners.join(","),
                    existing.seeds.len(),
                    existing.missions,
                    if existing.studies.is_some() {
                        ", studies"
                    } else {
                        ""
                    }
                )));
            }
            return Ok(());
        }
        self.replace(root)
    }

    /// Writes `sweep.json` into `root` over any job list there: `ipp compare` may
    /// name other planners and seeds on each call, reusing the runs already there.
    pub fn replace(&self, root: &Path) -> Result<(), SweepError> {
        let path = root.join(SWEEP_JSON);
        let json = serde_json::to_vec_pretty(self).map_err(|e| SweepError::Serialise {
            what: "the sweep",
            reason: e.to_string(),
        })?;
        write_atomic_bytes(&path, &json).map_err(|e| SweepError::io(&path, e))
    }

    /// Reads `sweep.json` from `root`.
    pub fn load(root: &Path) -> Result<Self, SweepError> {
        let path = root.join(SWEEP_JSON);
        let text = std::fs::read_to_string(&path).map_err(|e| SweepError::io(&path, e))?;
        serde_json::from_str(&text).map_err(|e| SweepError::Journal {
            path,
            reason: e.to_string(),
        })
    }

    /// The sweep in `root`: its `sweep.json`, or, in a comparison folder written
    /// before sweeps kept one, the runs found there (`<planner>/seed_<seed>/state.json`),
    /// each expected to train as many missions as the longest of them; planners in
    /// alphabetical order.
    pub fn load_or_discover(root: &Path) -> Result<Self, SweepError> {
        if root.join(SWEEP_JSON).is_file() {
            return Self::load(root);
        }
        let (mut planners, mut seeds, mut missions) = (Vec::new(), Vec::new(), 0);
        let entries = |dir: &Path| -> Result<Vec<(String, PathBuf)>, SweepError> {
            let mut found = Vec::new();
            for entry in std::fs::read_dir(dir).map_err(|e| SweepError::io(dir, e))? {
                let entry = entry.map_err(|e| SweepError::io(dir, e))?;
                found.push((
                    entry.file_name().to_string_lossy().into_owned(),
                    entry.path(),
                ));
            }
            found.sort();
            Ok(found)
        };
        for (name, path) in entries(root)? {
            // Folders carry canonical arm names; anything else is not a run's.
            let Some(arm) = PlannerArm::parse(&name).ok().filter(|a| a.name() == name) else {
                continue;
            };
            for (folder, run) in entries(&path)? {
                let seed = folder
                    .strip_prefix("seed_")
                    .and_then(|s| s.parse::<u64>().ok());
                let state = run.join("state.json");
                let Some(seed) = seed.filter(|_| state.is_file()) else {
                    continue;
                };
                let state = RunState::load(&state)?;
                let trained = state.missions.iter().filter(|m| m.result.is_some()).count();
                missions = missions.max(trained);
                let planner = arm.name();
                if !planners.contains(&planner) {
                    planners.push(planner);
                }
                if !seeds.contains(&seed) {
                    seeds.push(seed);
                }
            }
        }
        if planners.is_empty() {
            return Err(SweepError::Invalid(format!(
                "{} holds neither {SWEEP_JSON} nor runs in <planner>/seed_<seed>/",
                root.display()
            )));
        }
        seeds.sort_unstable();
        Self::new(&planners, &seeds, missions)
    }

    /// The status of `job`: a run's from its journal and exit file, a study cell's
    /// from its exit file (its rows are kept once it exits with 0).
    pub fn status(&self, root: &Path, job: &Job) -> Result<JobStatus, SweepError> {
        let trained_missions = match job {
            Job::Run(run) => {
                let state = run.folder(root).join("state.json");
                if state.is_file() {
                    let state = RunState::load(&state)?;
                    if self.is_finished(&state) {
                        return Ok(JobStatus::Done);
                    }
                    Some(state.missions.iter().filter(|m| m.result.is_some()).count())
                } else {
                    None
                }
            }
            Job::Ablation { .. } | Job::McSamples { .. } => None,
        };
        let exit = job.exit_file(root);
        let exit_code = match std::fs::read_to_string(&exit) {
            Ok(text) => Some(
                text.trim()
                    .parse::<i32>()
                    .map_err(|e| SweepError::Journal {
                        path: exit.clone(),
                        reason: e.to_string(),
                    })?,
            ),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => None,
            Err(e) => return Err(SweepError::io(&exit, e)),
        };
        Ok(match (exit_code, trained_missions) {
            (Some(0), None) if !matches!(job, Job::Run(_)) => JobStatus::Done,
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
    /// Every unfinished job (runs and study cells) with its status, in job order.
    pub missing: Vec<(Job, JobStatus)>,
}

/// Writes the comparison of the finished runs of the sweep in `root` and lists the
/// unfinished jobs in `missing.txt` (removed when every job has finished). `status`
/// tells each job's state: [`Sweep::status`], or a caller's that also checks what only
/// it can (a study cell's kept rows). The studies' tables need the network: the caller
/// writes them once their cells are done.
pub fn collect(
    root: &Path,
    sweep: &Sweep,
    options: &CompareOptions,
    status: impl Fn(&Job) -> Result<JobStatus, SweepError>,
) -> Result<Collected, SweepError> {
    let mut planners: Vec<PlannerRuns> = Vec::new();
    let mut missing = Vec::new();
    for job in sweep.jobs() {
        let status = status(&job)?;
        let Job::Run(job) = job else {
            if status != JobStatus::Done {
                missing.push((job, status));
            }
            continue;
        };
        if status != JobStatus::Done {
            missing.push((Job::Run(job), status));
            continue;
        }
        let journal = job.folder(root).join("state.json");
        let state = RunState::load(&journal)?;
        let curve = learning_curve(&state);
        if curve.is_empty() {
            return Err(SweepError::Invalid(format!(
                "{}: the run has no test set (evaluation.enabled: false), so there is nothing to compare",
                journal.display()
            )));
        }
        let run = SeedCurve {
            seed: job.seed,
            curve,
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
                return Err(SweepError::io(&path, e));
            }
            _ => {}
        }
    } else {
        let text: String = missing
            .iter()
            .map(|(job, status)| format!("{}\t{status}\n", job.id()))
            .collect();
        write_atomic_bytes(&path, text.as_bytes()).map_err(|e| SweepError::io(&path, e))?;
    }
    Ok(Collected { markdown, missing })
}

#[cfg(test)]
mod tests {
    use super::*;
    use ipp_al::{EvalRecord, MissionLog};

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
        let job = sweep.runs()[2].clone();
        assert_eq!(sweep.job("2").unwrap(), Job::Run(job.clone()));
        assert_eq!(
            sweep.job("run/random/seed_3").unwrap(),
            Job::Run(job.clone())
        );
        assert_eq!(job.folder(Path::new("out")), Path::new("out/random/seed_3"));
        let err = sweep.job("4").unwrap_err().to_string();
        assert!(err.contains("no job 4") && err.contains("0..4"), "{err}");
        assert!(sweep.job("run/mcts/seed_3").is_err());
        let arms = Sweep::new(
            &["cmaes".into(), "receding_horizon+Representation".into()],
            &[0],
            1,
        )
        .unwrap();
        let ids: Vec<String> = arms.runs().iter().map(RunJob::id).collect();
        assert_eq!(
            ids,
            [
                "run/fixed-horizon/seed_0",
                "run/fixed-horizon+representation/seed_0"
            ]
        );
        let err = Sweep::new(&["mcts+novelty".into()], &[0], 1).unwrap_err();
        assert!(err.to_string().contains("novelty"), "{err}");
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
        other.replace(tmp.path()).unwrap();
        assert_eq!(Sweep::load(tmp.path()).unwrap(), other);
    }

    #[test]
    fn status_reads_the_journal_and_the_exit_file() {
        let tmp = tempfile::tempdir().unwrap();
        let sweep = sweep();
        let run = sweep.runs()[0].clone();
        let job = Job::Run(run.clone());
        assert_eq!(sweep.status(tmp.path(), &job).unwrap(), JobStatus::Pending);
        let folder = run.folder(tmp.path());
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

    /// Journals a run of `trained` missions in `folder`: the pretrained evaluation, then
    /// one after each mission with 4 more labelled images.
    fn journal(folder: &Path, trained: usize) {
        std::fs::create_dir_all(folder).unwrap();
        let mut state = RunState::new("seed: 1\n".into());
        let mut eval = ipp_metrics::Evaluator::new(3).unwrap();
        let probs = ndarray::Array3::from_elem((3, 1, 2), 0.5f32);
        eval.add(probs.view(), ndarray::arr2(&[[1u8, 2]]).view())
            .unwrap();
        let report = eval.report(None).unwrap();
        state.pretrained = Some(EvalRecord::pretrained(Some(report.clone())));
        for mission in 0..trained {
            state.missions.push(MissionLog {
                mission,
                steps: Vec::new(),
                flown: true,
                awaiting_labels: false,
                unlabelled: Vec::new(),
                pseudo_labels: Vec::new(),
                result: Some(EvalRecord {
                    labelled_images: 4 * (mission + 1),
                    ..EvalRecord::pretrained(Some(report.clone()))
                }),
            });
        }
        state.commit(&folder.join("state.json")).unwrap();
    }

    #[test]
    fn a_comparison_folder_without_a_job_list_is_discovered() {
        let tmp = tempfile::tempdir().unwrap();
        assert!(Sweep::load_or_discover(tmp.path()).is_err());
        let run = |planner: &str, seed: u64, trained: usize| {
            journal(
                &tmp.path().join(planner).join(format!("seed_{seed}")),
                trained,
            );
        };
        run("random", 2, 2);
        run("lawnmower", 0, 2);
        run("mcts+representation", 0, 2);
        // An alias is not a folder this tool writes.
        run("coverage", 1, 2);
        run("discrete_mcts+representation", 1, 2);
        run("random", 0, 1);
        std::fs::create_dir_all(tmp.path().join("notes")).unwrap();
        let sweep = Sweep::load_or_discover(tmp.path()).unwrap();
        assert_eq!(
            (
                sweep.planners.as_slice(),
                sweep.seeds.as_slice(),
                sweep.missions
            ),
            (
                [
                    "lawnmower".to_owned(),
                    "mcts+representation".to_owned(),
                    "random".to_owned()
                ]
                .as_slice(),
                [0, 2].as_slice(),
                2
            )
        );
        let status = |id: &str| sweep.status(tmp.path(), &sweep.job(id).unwrap()).unwrap();
        assert_eq!(status("run/random/seed_2"), JobStatus::Done);
        assert_eq!(
            status("run/random/seed_0"),
            JobStatus::Started {
                trained_missions: 1
            }
        );
        assert_eq!(status("run/lawnmower/seed_2"), JobStatus::Pending);
    }

    #[test]
    fn collect_compares_the_finished_runs_of_a_sweep_and_names_the_others() {
        let tmp = tempfile::tempdir().unwrap();
        let root = tmp.path();
        let sweep = Sweep::new(&["fixed-horizon".into(), "lawnmower".into()], &[5], 2).unwrap();
        sweep.save(root).unwrap();
        let (finished, stopped) = (sweep.runs()[0].clone(), sweep.runs()[1].clone());
        journal(&finished.folder(root), 2);
        journal(&stopped.folder(root), 1);

        let options = CompareOptions::default();
        let collected = collect(root, &sweep, &options, |j| sweep.status(root, j)).unwrap();
        assert_eq!(
            collected.missing,
            [(
                Job::Run(stopped.clone()),
                JobStatus::Started {
                    trained_missions: 1
                }
            )]
        );
        let missing = std::fs::read_to_string(root.join("missing.txt")).unwrap();
        assert_eq!(
            missing,
            "run/lawnmower/seed_5\tstarted (1 mission(s) trained)\n"
        );
        let csv = std::fs::read_to_string(root.join("compare.csv")).unwrap();
        assert!(
            csv.contains("fixed-horizon") && !csv.contains("lawnmower"),
            "{csv}"
        );
        assert!(collected.markdown.unwrap().contains("fixed-horizon"));

        journal(&stopped.folder(root), 2);
        let collected = collect(root, &sweep, &options, |j| sweep.status(root, j)).unwrap();
        assert!(collected.missing.is_empty());
        assert!(!root.join("missing.txt").exists());
        let csv = std::fs::read_to_string(root.join("compare.csv")).unwrap();
        assert!(csv.contains("lawnmower,5,8,"), "{csv}");
    }

    fn studies() -> StudyCells {
        StudyCells {
            images: [8, 4, 6],
            ablation_variants: vec!["standard".into(), "all".into()],
            ablation_probs: vec![0.1, 0.5],
            ablation_samples: 2,
            mc_seeds: vec![7],
            mc_samples: vec![1, 2],
        }
    }

    #[test]
    fn study_cells_follow_the_runs_and_are_done_once_they_exit_cleanly() {
        let tmp = tempfile::tempdir().unwrap();
        let sweep = sweep().with_studies(studies()).unwrap();
        let ids: Vec<String> = sweep.jobs().iter().map(Job::id).collect();
        assert_eq!(
            ids[4..],
            [
                "ablation/standard/p_0.1",
                "ablation/standard/p_0.5",
                "ablation/all/p_0.1",
                "ablation/all/p_0.5",
                "mc-samples/seed_7"
            ]
        );
        let cell = sweep.job("6").unwrap();
        assert_eq!(
            cell,
            Job::Ablation {
                variant: "all".into(),
                p: 0.1,
                case: 2
            }
        );
        assert_eq!(sweep.status(tmp.path(), &cell).unwrap(), JobStatus::Pending);
        let exit = cell.exit_file(tmp.path());
        std::fs::create_dir_all(exit.parent().unwrap()).unwrap();
        std::fs::write(&exit, "0\n").unwrap();
        assert_eq!(sweep.status(tmp.path(), &cell).unwrap(), JobStatus::Done);
        std::fs::write(&exit, "1\n").unwrap();
        assert_eq!(
            sweep.status(tmp.path(), &cell).unwrap(),
            JobStatus::Failed { exit_code: 1 }
        );
        sweep.save(tmp.path()).unwrap();
        assert_eq!(Sweep::load(tmp.path()).unwrap(), sweep);
    }

    #[test]
    fn bad_study_cells_are_refused() {
        let err = |edit: fn(&mut StudyCells)| {
            let mut s = studies();
            edit(&mut s);
            sweep().with_studies(s).unwrap_err().to_string()
        };
        assert!(err(|s| s.images = [8, 0, 6]).contains("positive"));
        assert!(err(|s| s.ablation_probs = vec![1.0]).contains("[0, 1)"));
        assert!(err(|s| s.ablation_probs = vec![0.1, 0.1]).contains("named twice"));
        assert!(err(|s| s.ablation_samples = 0).contains("positive sample count"));
        assert!(err(|s| s.mc_samples = vec![0]).contains("must be positive"));
        assert!(err(|s| s.mc_seeds = vec![1, 1]).contains("seed 1 is named twice"));
    }
}
