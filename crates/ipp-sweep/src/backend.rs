//! What runs a sweep's jobs: a [`SweepBackend`]. Each backend is one file: [`InProcess`]
//! calls the caller's job runner here, one job after another; [`LocalProcesses`] starts
//! the caller's job command N at a time on this machine; [`Slurm`] writes batch scripts
//! and submits them as a dependency chain. Another scheduler is one more file that
//! implements the trait.
//!
//! Every backend leaves the same sweep folder behind (see the crate docs): the jobs write
//! their run folders and exit files themselves, so [`collect`](crate::collect) and
//! [`Sweep::status`] read the outcome of any backend alike.

mod in_process;
mod local;
pub mod slurm;

pub use in_process::InProcess;
pub use local::LocalProcesses;
pub use slurm::Slurm;

use crate::{Job, Sweep, SweepError};
use std::collections::BTreeMap;
use std::ffi::OsString;
use std::fmt;
use std::path::{Path, PathBuf};
use std::process::ExitStatus;

/// Runs the jobs of a sweep, or hands them to a scheduler that runs them.
pub trait SweepBackend {
    /// Why a dispatch failed: [`SweepError`], or, for a backend that calls the caller's
    /// code, the caller's own error, passed on untouched.
    type Error;

    /// Runs or submits every job of `sweep`, whose folder `root` holds its `sweep.json`
    /// (and whose shared cache a backend that runs jobs here expects prepared).
    fn run(&mut self, root: &Path, sweep: &Sweep) -> Result<Dispatch, Self::Error>;

    /// What the backend's scheduler says about the sweep in `root`, for `ipp sweep
    /// status`; a backend that runs its jobs here has nothing to add to the folder.
    #[must_use]
    fn queue(_root: &Path, _sweep: &Sweep) -> Queue
    where
        Self: Sized,
    {
        Queue::default()
    }
}

/// What [`SweepBackend::run`] did with the jobs.
#[derive(Debug)]
pub enum Dispatch {
    /// They ran here and have ended.
    Ran {
        /// How each job that was started ended, in job order.
        ends: Vec<(Job, JobEnd)>,
        /// A stop was requested: jobs still running were told to stop, and the jobs
        /// not yet started were left out.
        stopped: bool,
    },
    /// A scheduler queued them, to run later.
    Submitted {
        /// The scheduler's job ids, for the person who follows them (`prepare 12, jobs
        /// 13 (array of 4), collect 14`).
        summary: String,
    },
}

/// How one job that a backend ran here ended.
#[derive(Debug)]
pub enum JobEnd {
    /// It ran to its end: the runner returned, or its process exited with status 0.
    Done,
    /// Its process exited with another status (a stopped run's is
    /// [`EXIT_STOPPED`](ipp_al::experiment::EXIT_STOPPED)); its output is in `log`.
    Exited {
        /// The process's exit status.
        status: ExitStatus,
        /// The job's log file.
        log: PathBuf,
    },
    /// Its process could not be started or watched.
    NotRun(SweepError),
}

impl fmt::Display for JobEnd {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Done => f.write_str("done"),
            Self::Exited { status, log } => write!(f, "{status}, see {}", log.display()),
            Self::NotRun(e) => write!(f, "{e}"),
        }
    }
}

/// What a scheduler reports about a sweep it was given.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Queue {
    /// Why the jobs never reached the scheduler: the last submission failed and none
    /// succeeded after it.
    pub not_submitted: Option<String>,
    /// The scheduler's state of each job it still lists, by the job's index in
    /// [`Sweep::jobs`] (`PENDING`, `RUNNING`, ...).
    pub jobs: BTreeMap<usize, String>,
    /// Its state of the sweep's own further jobs it still lists (Slurm's `prepare` and
    /// `collect`), as (name, state).
    pub others: Vec<(String, String)>,
}

/// A program with its first arguments; a backend appends the job's id (or its index in
/// [`Sweep::jobs`]) to start one job, as `ipp sweep job DIR JOB` takes it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CommandLine {
    /// The program; a backend whose jobs run elsewhere needs it absolute, on a
    /// filesystem every node sees.
    pub program: PathBuf,
    /// Its arguments before the job.
    pub args: Vec<OsString>,
}

impl CommandLine {
    /// `program` with `args`.
    pub fn new(
        program: impl Into<PathBuf>,
        args: impl IntoIterator<Item = impl Into<OsString>>,
    ) -> Self {
        Self {
            program: program.into(),
            args: args.into_iter().map(Into::into).collect(),
        }
    }

    /// The command as a shell line: plain words (letters, digits, `_ - .`) as they are,
    /// everything else (paths, spaces, quotes) single-quoted.
    #[must_use]
    pub fn shell_line(&self) -> String {
        std::iter::once(self.program.as_os_str())
            .chain(self.args.iter().map(OsString::as_os_str))
            .map(|word| shell_word(&word.to_string_lossy()))
            .collect::<Vec<_>>()
            .join(" ")
    }
}

/// `word` for the shell: as it is when plain, else single-quoted.
fn shell_word(word: &str) -> String {
    let plain = !word.is_empty()
        && word
            .bytes()
            .all(|b| b.is_ascii_alphanumeric() || b"_-.".contains(&b));
    if plain {
        word.to_owned()
    } else {
        format!("'{}'", word.replace('\'', r"'\''"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shell_lines_quote_all_but_plain_words() {
        let command = CommandLine::new("/opt/ipp/bin/ipp", ["sweep", "job", "/shared/it's here"]);
        assert_eq!(
            command.shell_line(),
            r"'/opt/ipp/bin/ipp' sweep job '/shared/it'\''s here'"
        );
        assert_eq!(CommandLine::new("ipp", [""; 1]).shell_line(), "ipp ''");
    }
}
