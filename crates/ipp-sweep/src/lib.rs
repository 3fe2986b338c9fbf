//! Sweeps of active-learning runs: the runs of a planner comparison (planner x seed)
//! and the cells of the network studies as independent jobs of one folder ([`Sweep`],
//! with each job's [`JobStatus`] read from that folder), the comparison of the finished
//! runs with its tables and plot ([`compare`], through [`collect`]), and the backends
//! that run the jobs ([`backend`]: in this process, as local processes, on Slurm).
//!
//! The crate knows no network: a job is run by what the caller supplies, a runner
//! called in this process ([`InProcess`](backend::InProcess)) or a command line that
//! backends start as a process ([`CommandLine`](backend::CommandLine), `ipp sweep job
//! DIR JOB`), so it builds and is tested without libtorch. The loop a run job flies is
//! `ipp-al`'s; `ipp-cli` maps its `ipp compare` and `ipp sweep` arguments onto this
//! crate.
//!
//! # Example
//! A sweep of two planners and two seeds, its jobs run in process by a runner that only
//! records them (`ipp compare`'s flies each run with the network):
//!
//! ```
//! use ipp_sweep::backend::{Dispatch, InProcess, SweepBackend};
//! use ipp_sweep::{Job, JobStatus, Sweep};
//!
//! let folder = tempfile::tempdir()?;
//! let root = folder.path();
//! let sweep = Sweep::new(&["lawnmower".into(), "random".into()], &[0, 1], 2)?;
//! sweep.save(root)?;
//! // Nothing journaled yet: every job is pending.
//! for job in sweep.jobs() {
//!     assert_eq!(sweep.status(root, &job)?, JobStatus::Pending);
//! }
//!
//! let mut ran = Vec::new();
//! let mut backend = InProcess::new(|job: &Job| {
//!     ran.push(job.id());
//!     Ok::<(), std::io::Error>(())
//! });
//! let dispatch = backend.run(root, &sweep)?;
//! assert!(matches!(dispatch, Dispatch::Ran { stopped: false, .. }));
//! assert_eq!(
//!     ran,
//!     ["run/lawnmower/seed_0", "run/lawnmower/seed_1", "run/random/seed_0", "run/random/seed_1"]
//! );
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

pub mod backend;
pub mod compare;
mod error;
mod sweep;

pub use error::SweepError;
pub use sweep::{Collected, Job, JobStatus, RunJob, SWEEP_JSON, StudyCells, Sweep, collect};
