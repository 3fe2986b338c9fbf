//! The local-process backend: each job a separate process on this machine, N at a time.

use super::{CommandLine, Dispatch, JobEnd, SweepBackend};
use crate::{Job, Sweep, SweepError};
use std::path::{Path, PathBuf};
use std::process::{Command, ExitStatus};
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::Duration;

/// How often a running job is looked at (its exit, a stop to pass on).
const JOB_POLL: Duration = Duration::from_millis(100);

/// Starts `command JOB` for every job, `parallel` at a time, each with its output in
/// `<root>/logs/<job id>.log`. Once `stop` is set (the caller's SIGTERM flag) no further
/// job starts and each running job gets SIGTERM, once: a run stops after its next
/// journaled step, so the same sweep started again continues every job.
pub struct LocalProcesses<'a> {
    command: CommandLine,
    parallel: usize,
    stop: &'a AtomicBool,
    quiet: bool,
}

impl<'a> LocalProcesses<'a> {
    /// `parallel` jobs at a time (at least one) of `command`, stopping on `stop`; unless
    /// `quiet`, a line on stderr as each job ends (`== <job id>: done`).
    #[must_use]
    pub fn new(command: CommandLine, parallel: usize, stop: &'a AtomicBool, quiet: bool) -> Self {
        Self {
            command,
            parallel: parallel.max(1),
            stop,
            quiet,
        }
    }

    /// Runs `job` to its end, its output in `log`, passing a stop on to it.
    fn launch(&self, job: &Job, log: &Path) -> Result<ExitStatus, SweepError> {
        if let Some(parent) = log.parent() {
            std::fs::create_dir_all(parent).map_err(|e| SweepError::io(parent, e))?;
        }
        let out = std::fs::File::create(log).map_err(|e| SweepError::io(log, e))?;
        let err = out.try_clone().map_err(|e| SweepError::io(log, e))?;
        let mut child = Command::new(&self.command.program)
            .args(&self.command.args)
            .arg(job.id())
            .stdout(out)
            .stderr(err)
            .spawn()
            .map_err(|cause| SweepError::Start {
                program: self.command.program.clone(),
                cause,
            })?;
        let process_error = |what, cause| SweepError::Process {
            what,
            job: job.id(),
            cause,
        };
        let mut passed_on = false;
        loop {
            if let Some(status) = child.try_wait().map_err(|e| process_error("watching", e))? {
                return Ok(status);
            }
            if self.stop.load(Ordering::Relaxed) && !passed_on {
                let pid = rustix::process::Pid::from_child(&child);
                rustix::process::kill_process(pid, rustix::process::Signal::TERM)
                    .map_err(|e| process_error("passing SIGTERM on to", e.into()))?;
                passed_on = true;
            }
            std::thread::sleep(JOB_POLL);
        }
    }
}

/// The log file of a job's process.
fn job_log(root: &Path, job: &Job) -> PathBuf {
    root.join("logs").join(format!("{}.log", job.id()))
}

impl SweepBackend for LocalProcesses<'_> {
    type Error = SweepError;

    fn run(&mut self, root: &Path, sweep: &Sweep) -> Result<Dispatch, SweepError> {
        let all = sweep.jobs();
        let next = AtomicUsize::new(0);
        let ends = Mutex::new(Vec::new());
        let this = &*self;
        std::thread::scope(|scope| {
            for _ in 0..this.parallel.min(all.len()) {
                scope.spawn(|| {
                    while let Some((index, job)) = (!this.stop.load(Ordering::Relaxed))
                        .then(|| {
                            let index = next.fetch_add(1, Ordering::Relaxed);
                            all.get(index).map(|job| (index, job))
                        })
                        .flatten()
                    {
                        let log = job_log(root, job);
                        let end = match this.launch(job, &log) {
                            Ok(status) if status.success() => JobEnd::Done,
                            Ok(status) => JobEnd::Exited { status, log },
                            Err(e) => JobEnd::NotRun(e),
                        };
                        if !this.quiet {
                            eprintln!("== {}: {end}", job.id());
                        }
                        // A poisoned lock still holds every end pushed before the panic.
                        let mut ends = ends.lock().unwrap_or_else(|p| p.into_inner());
                        ends.push((index, job.clone(), end));
                    }
                });
            }
        });
        let mut ends = ends.into_inner().unwrap_or_else(|p| p.into_inner());
        ends.sort_by_key(|(index, _, _)| *index);
        Ok(Dispatch::Ran {
            ends: ends.into_iter().map(|(_, job, end)| (job, end)).collect(),
            stopped: self.stop.load(Ordering::Relaxed),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Four jobs: `run/lawnmower/seed_0` ... `run/random/seed_1`.
    fn sweep() -> Sweep {
        Sweep::new(&["lawnmower".into(), "random".into()], &[0, 1], 1).unwrap()
    }

    /// `sh -c SCRIPT JOB`: the job's id is the script's `$0`.
    fn shell(script: &str) -> CommandLine {
        CommandLine::new("sh", ["-c", script])
    }

    fn ends(dispatch: Dispatch) -> (Vec<(String, JobEnd)>, bool) {
        let Dispatch::Ran { ends, stopped } = dispatch else {
            panic!("local processes run their jobs here")
        };
        let ends = ends.into_iter().map(|(job, end)| (job.id(), end)).collect();
        (ends, stopped)
    }

    #[test]
    fn every_job_runs_with_its_log_and_a_failure_is_reported_as_one() {
        let tmp = tempfile::tempdir().unwrap();
        let script = r#"echo "job $0"; case "$0" in run/random/seed_0) exit 3;; esac"#;
        let stop = AtomicBool::new(false);
        let mut backend = LocalProcesses::new(shell(script), 2, &stop, true);
        let (ends, stopped) = ends(backend.run(tmp.path(), &sweep()).unwrap());
        assert!(!stopped);
        let ids: Vec<&str> = ends.iter().map(|(id, _)| id.as_str()).collect();
        assert_eq!(
            ids,
            [
                "run/lawnmower/seed_0",
                "run/lawnmower/seed_1",
                "run/random/seed_0",
                "run/random/seed_1"
            ]
        );
        for (id, end) in &ends {
            let log = tmp.path().join("logs").join(format!("{id}.log"));
            assert_eq!(
                std::fs::read_to_string(&log).unwrap(),
                format!("job {id}\n")
            );
            match end {
                JobEnd::Exited { status, log: at } if id == "run/random/seed_0" => {
                    assert_eq!(status.code(), Some(3));
                    assert_eq!(at, &log);
                    assert!(
                        end.to_string()
                            .ends_with(&format!(", see {}", log.display()))
                    );
                }
                JobEnd::Done => assert_ne!(id, "run/random/seed_0"),
                other => panic!("{id}: {other}"),
            }
        }
    }

    #[test]
    fn a_program_that_cannot_start_is_reported_for_each_job() {
        let tmp = tempfile::tempdir().unwrap();
        let missing = tmp.path().join("no-such-program");
        let stop = AtomicBool::new(false);
        let mut backend =
            LocalProcesses::new(CommandLine::new(&missing, [] as [&str; 0]), 1, &stop, true);
        let (ends, _) = ends(backend.run(tmp.path(), &sweep()).unwrap());
        assert_eq!(ends.len(), 4);
        for (_, end) in &ends {
            assert!(
                matches!(end, JobEnd::NotRun(SweepError::Start { program, .. }) if program == &missing),
                "{end}"
            );
        }
    }

    #[test]
    fn a_stop_reaches_the_running_job_and_no_further_job_starts() {
        let tmp = tempfile::tempdir().unwrap();
        let started = tmp.path().join("started");
        // The job says it runs, then waits for SIGTERM and exits with the stop status.
        let script = format!(
            "trap 'exit 75' TERM; touch '{}'; while :; do sleep 0.02; done",
            started.display()
        );
        let stop = AtomicBool::new(false);
        let mut backend = LocalProcesses::new(shell(&script), 1, &stop, true);
        let dispatch = std::thread::scope(|scope| {
            let runner = scope.spawn(|| backend.run(tmp.path(), &sweep()));
            // Stopped in any case, so that a job that never says it runs ends the test.
            for _ in 0..500 {
                if started.exists() {
                    break;
                }
                std::thread::sleep(Duration::from_millis(10));
            }
            stop.store(true, Ordering::Relaxed);
            runner.join().unwrap().unwrap()
        });
        assert!(started.exists(), "the first job ran");
        let (ends, stopped) = ends(dispatch);
        assert!(stopped);
        assert_eq!(ends.len(), 1, "no job starts after the stop");
        let (id, end) = &ends[0];
        assert_eq!(id, "run/lawnmower/seed_0");
        assert!(
            matches!(end, JobEnd::Exited { status, .. } if status.code() == Some(75)),
            "{end}"
        );
    }
}
