//! The Slurm backend: three batch scripts written into the sweep folder's `slurm/` and
//! submitted in a chain. `prepare.sbatch` builds the shared cache; `runs.sbatch` is a
//! job array with one task per job, started once the preparation succeeded (`afterok`);
//! `collect.sbatch` compares whatever finished, once every task has ended (`afterany`).
//! The job ids go to `slurm/submitted.json`, which [`Slurm`]'s
//! [`queue`](SweepBackend::queue) asks `squeue` about; a submission that fails leaves
//! its reason in `slurm/not-submitted.txt`.
//!
//! Array tasks are requeueable and get SIGTERM `signal_before` seconds before
//! their time limit: the script forwards it to the run, which stops after its next
//! journaled step with [`EXIT_STOPPED`]; the script then requeues its task, which
//! resumes the run where it stopped. Options are checked here, before anything is
//! written or submitted.

use super::{CommandLine, Dispatch, Queue, SweepBackend, shell_word};
use crate::{Sweep, SweepError};
use ipp_al::experiment::EXIT_STOPPED;
use ipp_core::fsutil::write_atomic_bytes;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;
use std::process::Command;

/// Resources and placement of the sweep's jobs (the sbatch options of the same names).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SlurmOptions {
    /// Partitions to run in, comma-separated; `None`: the cluster's default.
    pub partition: Option<String>,
    /// Time limit of one job, in any of Slurm's formats (`MM`, `HH:MM:SS`, `D-HH`, ...).
    pub time: String,
    /// CPUs of each run and preparation job, at least 1 (the collect job takes 1).
    pub cpus_per_task: usize,
    /// Memory per node (`--mem`): a number with an optional K, M, G or T suffix.
    pub mem: Option<String>,
    /// Generic resources of the run and preparation jobs, e.g. `gpu:1`.
    pub gres: Option<String>,
    /// The account the jobs are charged to; `None`: the user's default.
    pub account: Option<String>,
    /// Seconds before the time limit at which a task is asked to stop.
    pub signal_before: u64,
    /// Further sbatch options, one per line, e.g. `--qos=long`.
    pub extra: Vec<String>,
}

/// The three scripts, as written to `slurm/{prepare,runs,collect}.sbatch`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SlurmScripts {
    /// Builds the shared cache (worlds, datasets, pretrained network) once.
    pub prepare: String,
    /// The job array, one task per sweep job (task index = job index); requeues a
    /// task whose job stopped on SIGTERM.
    pub runs: String,
    /// Compares the finished runs and lists the unfinished ones in `missing.txt`.
    pub collect: String,
}

fn invalid(option: &str, value: &str, why: &str) -> SweepError {
    SweepError::Invalid(format!("--{option} {value:?}: {why}"))
}

/// Seconds of a Slurm time limit: `M`, `M:S`, `H:M:S`, `D-H`, `D-H:M`, `D-H:M:S`.
pub fn parse_time_limit(text: &str) -> Result<u64, SweepError> {
    let bad = || {
        invalid(
            "time",
            text,
            "not a Slurm time limit (minutes, MM:SS, HH:MM:SS, D-HH, D-HH:MM or D-HH:MM:SS)",
        )
    };
    let number = |s: &str| -> Result<u64, SweepError> {
        if s.is_empty() || !s.bytes().all(|b| b.is_ascii_digit()) {
            return Err(bad());
        }
        s.parse().map_err(|_| bad())
    };
    let (days, clock) = match text.split_once('-') {
        Some((d, rest)) => (Some(number(d)?), rest),
        None => (None, text),
    };
    let parts = clock
        .split(':')
        .map(number)
        .collect::<Result<Vec<_>, _>>()?;
    let seconds = match (days, parts.as_slice()) {
        (None, [m]) => m * 60,
        (None, [m, s]) => m * 60 + s,
        (None, [h, m, s]) | (Some(_), [h, m, s]) => h * 3600 + m * 60 + s,
        (Some(_), [h]) => h * 3600,
        (Some(_), [h, m]) => h * 3600 + m * 60,
        _ => return Err(bad()),
    };
    Ok(days.unwrap_or(0) * 86_400 + seconds)
}

/// The generic resources ask for a GPU (`gpu`, `gpu:2`, `gpu:a100:1`, in a list).
#[must_use]
pub fn requests_gpu(gres: &str) -> bool {
    gres.split(',').any(|g| g.split(':').next() == Some("gpu"))
}

fn is_name(s: &str) -> bool {
    !s.is_empty()
        && s.bytes()
            .all(|b| b.is_ascii_alphanumeric() || b"_-.".contains(&b))
}

impl SlurmOptions {
    /// Checks every option; the first bad one is an error naming it.
    pub fn validate(&self) -> Result<(), SweepError> {
        if let Some(p) = &self.partition
            && !p.split(',').all(is_name)
        {
            return Err(invalid(
                "partition",
                p,
                "expected partition names (letters, digits, _ - .) separated by commas",
            ));
        }
        let limit = parse_time_limit(&self.time)?;
        if limit == 0 {
            return Err(invalid(
                "time",
                &self.time,
                "the time limit must be positive",
            ));
        }
        if self.signal_before >= limit {
            return Err(SweepError::Invalid(format!(
                "--signal-before {} s is not shorter than the time limit {} ({limit} s)",
                self.signal_before, self.time
            )));
        }
        if self.cpus_per_task == 0 {
            return Err(invalid("cpus-per-task", "0", "must be at least 1"));
        }
        if let Some(mem) = &self.mem {
            let digits = mem.trim_end_matches(['K', 'M', 'G', 'T']);
            let suffixes = mem.len() - digits.len();
            if digits.is_empty() || !digits.bytes().all(|b| b.is_ascii_digit()) || suffixes > 1 {
                return Err(invalid(
                    "mem",
                    mem,
                    "expected a number with an optional K, M, G or T suffix",
                ));
            }
        }
        if let Some(gres) = &self.gres
            && !gres.split(',').all(|g| g.split(':').all(is_name))
        {
            return Err(invalid(
                "gres",
                gres,
                "expected NAME[:TYPE][:COUNT] entries separated by commas, e.g. gpu:1",
            ));
        }
        if let Some(a) = &self.account
            && !is_name(a)
        {
            return Err(invalid("account", a, "expected an account name"));
        }
        if let Some(line) = self
            .extra
            .iter()
            .find(|l| !l.starts_with('-') || l.contains('\n'))
        {
            return Err(invalid(
                "sbatch-option",
                line,
                "expected one sbatch option such as --qos=long",
            ));
        }
        Ok(())
    }

    /// `#SBATCH` lines every job shares, with the run resources when `resources`.
    fn directives(&self, out: &mut String, resources: bool) {
        let mut line = |option: &str| {
            // Writing to a String cannot fail.
            let _ = writeln!(out, "#SBATCH {option}");
        };
        if let Some(p) = &self.partition {
            line(&format!("--partition={p}"));
        }
        if let Some(a) = &self.account {
            line(&format!("--account={a}"));
        }
        line(&format!("--time={}", self.time));
        if resources {
            line(&format!("--cpus-per-task={}", self.cpus_per_task));
            if let Some(m) = &self.mem {
                line(&format!("--mem={m}"));
            }
            if let Some(g) = &self.gres {
                line(&format!("--gres={g}"));
            }
        } else {
            line("--cpus-per-task=1");
        }
        for extra in &self.extra {
            line(extra);
        }
    }
}

/// The array task's body: runs one job, passes SIGTERM on, requeues a stopped run.
const ARRAY_BODY: &str = r#"
# One job per task: a run or a study cell. Slurm sends TERM to this shell {before} s
# before the time limit (and on preemption): it is passed on to the job, which exits
# with status {stopped} (a run after its next journaled step); the task is then
# requeued, and resumes the run (a study cell trains its network again).
{job} "$SLURM_ARRAY_TASK_ID" &
run=$!
trap 'kill -TERM "$run" 2>/dev/null' TERM
while true; do
    wait "$run"
    status=$?
    kill -0 "$run" 2>/dev/null || break
done
if [ "$status" -eq {stopped} ]; then
    scontrol requeue "${SLURM_ARRAY_JOB_ID}_${SLURM_ARRAY_TASK_ID}"
fi
exit "$status"
"#;

/// File names of the three scripts in `<root>/slurm/`, in the order they are submitted.
const SCRIPTS: [&str; 3] = ["prepare.sbatch", "runs.sbatch", "collect.sbatch"];

/// The reason of the last failed submission, in `<root>/slurm/`, while no submission
/// succeeded after it.
const NOT_SUBMITTED: &str = "not-submitted.txt";

/// The job ids of a submitted sweep, in `<root>/slurm/`.
const SUBMITTED: &str = "submitted.json";

/// Job ids of a submitted sweep, as `slurm/submitted.json` holds them.
#[derive(Serialize, Deserialize)]
struct Submitted {
    prepare: String,
    runs: String,
    collect: String,
}

/// Submits a sweep's jobs to Slurm with `options`: the preparation, the job array (task
/// index = job index, appended to `job`) and the collect job.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Slurm {
    /// Resources and placement of the jobs.
    pub options: SlurmOptions,
    /// Builds the shared cache (`ipp sweep prepare DIR`).
    pub prepare: CommandLine,
    /// Runs the job whose index is appended (`ipp sweep job DIR`).
    pub job: CommandLine,
    /// Compares what finished (`ipp sweep collect DIR`).
    pub collect: CommandLine,
}

impl Slurm {
    /// The batch scripts of `sweep` in the folder `root` (absolute, where the logs go).
    /// The commands' programs must be absolute, on a filesystem every node sees.
    pub fn scripts(&self, sweep: &Sweep, root: &Path) -> Result<SlurmScripts, SweepError> {
        let options = &self.options;
        options.validate()?;
        let Some(last_task) = sweep.jobs().len().checked_sub(1) else {
            return Err(SweepError::Invalid(
                "the sweep has no jobs to submit".into(),
            ));
        };
        let root_text = root.display().to_string();
        let logs = |name: &str| shell_word(&format!("{root_text}/logs/{name}"));
        let header = |name: &str, log: &str, resources: bool| {
            let mut s = format!(
                "#!/bin/bash\n#SBATCH --job-name=ipp-{name}\n#SBATCH --output={}\n",
                logs(log)
            );
            options.directives(&mut s, resources);
            s
        };

        let mut prepare = header("prepare", "prepare-%j.log", true);
        let _ = write!(
            prepare,
            "\n# Builds the shared cache (worlds, datasets, pretrained network) once.\nexec {}\n",
            self.prepare.shell_line()
        );

        let mut runs = header("runs", "run-%A_%a.log", true);
        let _ = writeln!(
            runs,
            "#SBATCH --array=0-{last_task}\n#SBATCH --requeue\n#SBATCH --signal=B:TERM@{}",
            options.signal_before
        );
        runs.push_str(
            &ARRAY_BODY
                .replace("{before}", &options.signal_before.to_string())
                .replace("{stopped}", &EXIT_STOPPED.to_string())
                .replace("{job}", &self.job.shell_line()),
        );

        let mut collect = header("collect", "collect-%j.log", false);
        let _ = write!(
            collect,
            "\n# Compares the finished runs and lists the unfinished ones in missing.txt.\nexec {}\n",
            self.collect.shell_line()
        );
        Ok(SlurmScripts {
            prepare,
            runs,
            collect,
        })
    }

    /// What a submission would write and run, as text: each script under its path,
    /// then the `sbatch` commands. Nothing is written or submitted.
    pub fn dry_run(&self, sweep: &Sweep, root: &Path) -> Result<String, SweepError> {
        let scripts = self.scripts(sweep, root)?;
        let path = |i: usize| root.join("slurm").join(SCRIPTS[i]).display().to_string();
        let mut text = String::new();
        for (i, script) in scripts.texts().iter().enumerate() {
            let _ = writeln!(text, "# {}\n{script}", path(i));
        }
        let _ = writeln!(
            text,
            "# submission (dry run: nothing written or submitted)\n\
             sbatch --parsable {}\n\
             sbatch --parsable --dependency=afterok:<prepare> {}\n\
             sbatch --parsable --dependency=afterany:<runs> {}",
            path(0),
            path(1),
            path(2)
        );
        Ok(text)
    }
}

impl SlurmScripts {
    /// The scripts in the order of [`SCRIPTS`].
    fn texts(&self) -> [&str; 3] {
        [&self.prepare, &self.runs, &self.collect]
    }
}

/// `sbatch --parsable ARGS`: the job id.
fn sbatch(args: &[String]) -> Result<String, SweepError> {
    let output = Command::new("sbatch")
        .arg("--parsable")
        .args(args)
        .output()
        .map_err(|cause| SweepError::SbatchMissing { cause })?;
    if !output.status.success() {
        return Err(SweepError::Sbatch {
            args: args.join(" "),
            stderr: String::from_utf8_lossy(&output.stderr).trim().to_owned(),
        });
    }
    let text = String::from_utf8_lossy(&output.stdout);
    // `--parsable` prints `id` or `id;cluster`.
    let id = text.trim().split(';').next().unwrap_or_default();
    if id.is_empty() {
        return Err(SweepError::NoJobId);
    }
    Ok(id.to_owned())
}

/// The job ids of the sweep submitted from `root`; `None` when it was not submitted.
fn submitted(root: &Path) -> Option<Submitted> {
    let text = std::fs::read_to_string(root.join("slurm").join(SUBMITTED)).ok()?;
    serde_json::from_str(&text).ok()
}

/// Slurm's state of every job and array task of `ids`, keyed by job id
/// (`<array>_<task>` for tasks); empty when `squeue` cannot be run.
fn queue_states(ids: &Submitted) -> BTreeMap<String, String> {
    let jobs = format!("{},{},{}", ids.prepare, ids.runs, ids.collect);
    let Ok(output) = Command::new("squeue")
        .args(["--noheader", "--array", "--format=%i %T", "--jobs", &jobs])
        .output()
    else {
        return BTreeMap::new();
    };
    String::from_utf8_lossy(&output.stdout)
        .lines()
        .filter_map(|l| l.split_once(' '))
        .map(|(id, state)| (id.to_owned(), state.to_owned()))
        .collect()
}

impl SweepBackend for Slurm {
    type Error = SweepError;

    /// Writes the scripts and submits them in a chain; a failed `sbatch` leaves its
    /// reason in `slurm/not-submitted.txt` (with the ids of the jobs already queued).
    fn run(&mut self, root: &Path, sweep: &Sweep) -> Result<Dispatch, SweepError> {
        let scripts = self.scripts(sweep, root)?;
        let dir = root.join("slurm");
        let logs = root.join("logs");
        for folder in [&dir, &logs] {
            std::fs::create_dir_all(folder).map_err(|e| SweepError::io(folder, e))?;
        }
        let mut paths = Vec::new();
        for (name, text) in SCRIPTS.iter().zip(scripts.texts()) {
            let path = dir.join(name);
            std::fs::write(&path, text).map_err(|e| SweepError::io(&path, e))?;
            paths.push(path.display().to_string());
        }
        let failed = dir.join(NOT_SUBMITTED);
        let mut ids: Vec<String> = Vec::new();
        let chain = (|| -> Result<Submitted, SweepError> {
            ids.push(sbatch(std::slice::from_ref(&paths[0]))?);
            let runs = sbatch(&[format!("--dependency=afterok:{}", ids[0]), paths[1].clone()])?;
            ids.push(runs.clone());
            let collect = sbatch(&[format!("--dependency=afterany:{runs}"), paths[2].clone()])?;
            Ok(Submitted {
                prepare: ids[0].clone(),
                runs,
                collect,
            })
        })();
        let submitted = match chain {
            Ok(submitted) => submitted,
            Err(cause) => {
                // `ipp sweep status` says why the jobs never reached the queue.
                let queued = if ids.is_empty() {
                    String::new()
                } else {
                    format!(" (already queued, cancel with scancel: {})", ids.join(" "))
                };
                write_atomic_bytes(&failed, format!("{cause}{queued}\n").as_bytes())
                    .map_err(|e| SweepError::io(&failed, e))?;
                return Err(SweepError::NotSubmitted {
                    queued,
                    cause: Box::new(cause),
                });
            }
        };
        let path = dir.join(SUBMITTED);
        let json = serde_json::to_vec_pretty(&submitted).map_err(|e| SweepError::Serialise {
            what: "the submitted job ids",
            reason: e.to_string(),
        })?;
        write_atomic_bytes(&path, &json).map_err(|e| SweepError::io(&path, e))?;
        if failed.exists() {
            std::fs::remove_file(&failed).map_err(|e| SweepError::io(&failed, e))?;
        }
        Ok(Dispatch::Submitted {
            summary: format!(
                "prepare {}, jobs {} (array of {}), collect {}",
                submitted.prepare,
                submitted.runs,
                sweep.jobs().len(),
                submitted.collect
            ),
        })
    }

    /// The reason of a failed submission, and Slurm's state of the submitted jobs it
    /// still lists (none where `squeue` cannot be run).
    fn queue(root: &Path, sweep: &Sweep) -> Queue {
        let not_submitted = std::fs::read_to_string(root.join("slurm").join(NOT_SUBMITTED))
            .ok()
            .map(|reason| reason.trim().to_owned());
        let Some(ids) = submitted(root) else {
            return Queue {
                not_submitted,
                ..Queue::default()
            };
        };
        let states = queue_states(&ids);
        let jobs = (0..sweep.jobs().len())
            .filter_map(|index| {
                let state = states.get(&format!("{}_{index}", ids.runs))?;
                Some((index, state.clone()))
            })
            .collect();
        let others = [("prepare", &ids.prepare), ("collect", &ids.collect)]
            .into_iter()
            .filter_map(|(what, id)| Some((what.to_owned(), states.get(id)?.clone())))
            .collect();
        Queue {
            not_submitted,
            jobs,
            others,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn options() -> SlurmOptions {
        SlurmOptions {
            partition: Some("gpu,gpu-long".into()),
            time: "1-12:00:00".into(),
            cpus_per_task: 8,
            mem: Some("32G".into()),
            gres: Some("gpu:a100:1".into()),
            account: Some("uav_lab".into()),
            signal_before: 600,
            extra: vec!["--qos=long".into()],
        }
    }

    const ROOT: &str = "/shared/sweep it";

    /// The backend of `ipp` at `/opt/ipp/bin/ipp` for the sweep in [`ROOT`].
    fn slurm() -> Slurm {
        let ipp = |command: &str| CommandLine::new("/opt/ipp/bin/ipp", ["sweep", command, ROOT]);
        Slurm {
            options: options(),
            prepare: ipp("prepare"),
            job: ipp("job"),
            collect: ipp("collect"),
        }
    }

    #[test]
    fn time_limits_in_every_slurm_format() {
        for (text, seconds) in [
            ("30", 1800),
            ("30:15", 1815),
            ("2:00:05", 7205),
            ("1-2", 93_600),
            ("1-2:30", 95_400),
            ("1-02:30:10", 95_410),
        ] {
            assert_eq!(parse_time_limit(text).unwrap(), seconds, "{text}");
        }
        for bad in ["", "1h", "1:2:3:4", "-5", "1-", "a-1", "1--2"] {
            let err = parse_time_limit(bad).unwrap_err().to_string();
            assert!(
                err.contains("--time") && err.contains("not a Slurm time"),
                "{bad}: {err}"
            );
        }
    }

    #[test]
    fn bad_options_are_errors_naming_the_option() {
        let err = |edit: fn(&mut SlurmOptions)| {
            let mut o = options();
            edit(&mut o);
            o.validate().unwrap_err().to_string()
        };
        assert!(err(|o| o.partition = Some("gpu long".into())).contains("--partition"));
        assert!(err(|o| o.partition = Some("gpu,".into())).contains("--partition"));
        assert!(err(|o| o.cpus_per_task = 0).contains("--cpus-per-task"));
        assert!(err(|o| o.time = "soon".into()).contains("--time"));
        assert!(err(|o| o.time = "0".into()).contains("must be positive"));
        assert!(err(|o| o.time = "10".into()).contains("--signal-before 600 s"));
        assert!(err(|o| o.mem = Some("32GB".into())).contains("--mem"));
        assert!(err(|o| o.gres = Some("gpu:1 ".into())).contains("--gres"));
        assert!(err(|o| o.account = Some(String::new())).contains("--account"));
        assert!(err(|o| o.extra = vec!["qos=long".into()]).contains("--sbatch-option"));
        options().validate().unwrap();
    }

    #[test]
    fn gpu_requests_are_recognised() {
        assert!(requests_gpu("gpu") && requests_gpu("gpu:2") && requests_gpu("tmp:1,gpu:a100:1"));
        assert!(!requests_gpu("tmp:10") && !requests_gpu("gpux:1"));
    }

    #[test]
    fn scripts_chain_the_jobs_with_the_requested_resources() {
        let sweep = Sweep::new(&["lawnmower".into(), "image".into()], &[0, 1, 2], 3).unwrap();
        let s = slurm().scripts(&sweep, Path::new(ROOT)).unwrap();
        let resources = "#SBATCH --partition=gpu,gpu-long\n#SBATCH --account=uav_lab\n#SBATCH --time=1-12:00:00\n#SBATCH --cpus-per-task=8\n#SBATCH --mem=32G\n#SBATCH --gres=gpu:a100:1\n#SBATCH --qos=long\n";
        assert_eq!(
            s.prepare,
            format!(
                "#!/bin/bash\n#SBATCH --job-name=ipp-prepare\n#SBATCH --output='/shared/sweep it/logs/prepare-%j.log'\n{resources}\n# Builds the shared cache (worlds, datasets, pretrained network) once.\nexec '/opt/ipp/bin/ipp' sweep prepare '/shared/sweep it'\n"
            )
        );
        assert!(
            s.runs.starts_with(&format!(
                "#!/bin/bash\n#SBATCH --job-name=ipp-runs\n#SBATCH --output='/shared/sweep it/logs/run-%A_%a.log'\n{resources}#SBATCH --array=0-5\n#SBATCH --requeue\n#SBATCH --signal=B:TERM@600\n"
            )),
            "{}",
            s.runs
        );
        for line in [
            "'/opt/ipp/bin/ipp' sweep job '/shared/sweep it' \"$SLURM_ARRAY_TASK_ID\" &\n",
            "trap 'kill -TERM \"$run\" 2>/dev/null' TERM\n",
            "if [ \"$status\" -eq 75 ]; then\n    scontrol requeue \"${SLURM_ARRAY_JOB_ID}_${SLURM_ARRAY_TASK_ID}\"\n",
        ] {
            assert!(s.runs.contains(line), "{line}\n{}", s.runs);
        }
        // The collect job only reads: one CPU and no GPU.
        assert!(
            s.collect
                .contains("#SBATCH --cpus-per-task=1\n#SBATCH --qos=long\n")
        );
        assert!(!s.collect.contains("--gres") && !s.collect.contains("--mem"));
        assert!(
            s.collect
                .ends_with("exec '/opt/ipp/bin/ipp' sweep collect '/shared/sweep it'\n")
        );
    }

    #[test]
    fn a_dry_run_shows_each_script_and_the_submission_chain() {
        let sweep = Sweep::new(&["lawnmower".into()], &[0], 1).unwrap();
        let backend = slurm();
        let text = backend.dry_run(&sweep, Path::new(ROOT)).unwrap();
        let scripts = backend.scripts(&sweep, Path::new(ROOT)).unwrap();
        assert!(text.starts_with(&format!(
            "# /shared/sweep it/slurm/prepare.sbatch\n{}\n# /shared/sweep it/slurm/runs.sbatch\n",
            scripts.prepare
        )));
        assert!(
            text.ends_with(
                "# submission (dry run: nothing written or submitted)\n\
                 sbatch --parsable /shared/sweep it/slurm/prepare.sbatch\n\
                 sbatch --parsable --dependency=afterok:<prepare> /shared/sweep it/slurm/runs.sbatch\n\
                 sbatch --parsable --dependency=afterany:<runs> /shared/sweep it/slurm/collect.sbatch\n"
            ),
            "{text}"
        );
        let mut bad = slurm();
        bad.options.cpus_per_task = 0;
        assert!(bad.dry_run(&sweep, Path::new(ROOT)).is_err());
    }

    #[test]
    fn the_queue_of_a_sweep_never_submitted_is_the_reason_or_nothing() {
        let tmp = tempfile::tempdir().unwrap();
        let sweep = Sweep::new(&["lawnmower".into()], &[0], 1).unwrap();
        assert_eq!(Slurm::queue(tmp.path(), &sweep), Queue::default());
        std::fs::create_dir_all(tmp.path().join("slurm")).unwrap();
        std::fs::write(
            tmp.path().join("slurm").join(NOT_SUBMITTED),
            "running sbatch: not found\n",
        )
        .unwrap();
        assert_eq!(
            Slurm::queue(tmp.path(), &sweep),
            Queue {
                not_submitted: Some("running sbatch: not found".into()),
                ..Queue::default()
            }
        );
    }
}
