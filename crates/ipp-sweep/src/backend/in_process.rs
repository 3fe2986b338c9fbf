//! The in-process backend: every job in this process, one after another (`ipp compare`).

use super::{Dispatch, JobEnd, SweepBackend};
use crate::{Job, Sweep};
use std::path::Path;

/// Runs each job by calling `runner` in this process, in job order, and stops at the
/// first job that fails, with its error: the caller's runner knows the network and its
/// errors, which reach the caller as they were raised. A stop on request is the runner's
/// to report, as its error.
pub struct InProcess<R> {
    runner: R,
}

impl<R> InProcess<R> {
    /// The backend that runs every job with `runner`.
    pub fn new(runner: R) -> Self {
        Self { runner }
    }
}

impl<R, E> SweepBackend for InProcess<R>
where
    R: FnMut(&Job) -> Result<(), E>,
{
    type Error = E;

    fn run(&mut self, _root: &Path, sweep: &Sweep) -> Result<Dispatch, E> {
        let mut ends = Vec::new();
        for job in sweep.jobs() {
            (self.runner)(&job)?;
            ends.push((job, JobEnd::Done));
        }
        Ok(Dispatch::Ran {
            ends,
            stopped: false,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sweep() -> Sweep {
        Sweep::new(&["lawnmower".into(), "random".into()], &[0, 1], 1).unwrap()
    }

    #[test]
    fn every_job_runs_in_order() {
        let mut ran = Vec::new();
        let mut backend = InProcess::new(|job: &Job| {
            ran.push(job.id());
            Ok::<(), String>(())
        });
        let Dispatch::Ran { ends, stopped } = backend.run(Path::new("unused"), &sweep()).unwrap()
        else {
            panic!("an in-process backend runs its jobs")
        };
        assert!(!stopped);
        assert!(ends.iter().all(|(_, end)| matches!(end, JobEnd::Done)));
        let ids: Vec<String> = ends.iter().map(|(job, _)| job.id()).collect();
        assert_eq!(ids, sweep().jobs().iter().map(Job::id).collect::<Vec<_>>());
        assert_eq!(ran, ids);
    }

    #[test]
    fn the_first_failing_job_ends_the_sweep_with_the_runners_error() {
        let mut ran = Vec::new();
        let mut backend = InProcess::new(|job: &Job| {
            ran.push(job.id());
            if job.id() == "run/lawnmower/seed_1" {
                Err(format!("{} failed", job.id()))
            } else {
                Ok(())
            }
        });
        let err = backend.run(Path::new("unused"), &sweep()).unwrap_err();
        assert_eq!(err, "run/lawnmower/seed_1 failed");
        assert_eq!(ran, ["run/lawnmower/seed_0", "run/lawnmower/seed_1"]);
    }
}
