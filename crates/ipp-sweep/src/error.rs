use std::path::{Path, PathBuf};

/// Errors of sweeps, comparisons and their backends; each names the file, option or
/// command at fault. A message states its cause itself (fields are named `cause`, not
/// `source`), so a chain printed with `{:#}` shows each cause once.
#[derive(Debug, thiserror::Error)]
pub enum SweepError {
    /// A file or folder that cannot be read, written or created.
    #[error("{path}: {cause}")]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// The OS's error.
        cause: std::io::Error,
    },
    /// A `sweep.json` or a job's exit file that does not parse.
    #[error("journal {path}: {reason}")]
    Journal {
        /// The file.
        path: PathBuf,
        /// What is wrong with it.
        reason: String,
    },
    /// A job list, folder or backend option that cannot be used as asked.
    #[error("sweep: {0}")]
    Invalid(String),
    /// A comparison's run with fewer evaluations than the longest: unfinished, so a
    /// mean over seeds would be cut short.
    #[error(
        "planner {planner}, seed {seed}: {evaluations} evaluation(s) where the longest run of the comparison has {expected}: an unfinished run (resume it, or leave it out)"
    )]
    IncompleteRun {
        /// The run's planner.
        planner: String,
        /// The run's seed.
        seed: u64,
        /// Evaluations the run has (the pretrained one included).
        evaluations: usize,
        /// Evaluations of the longest run of the comparison.
        expected: usize,
    },
    /// A run compared on labelled pixels whose curve lacks them: its journal predates
    /// their record, so only its labelled images can be compared.
    #[error(
        "planner {planner}, seed {seed}: the run has no labelled-pixel counts: it was written before pixel counts were recorded (compare it on labelled images, or run it again)"
    )]
    NoPixelCounts {
        /// The run's planner.
        planner: String,
        /// The run's seed.
        seed: u64,
    },
    /// A run's journal that cannot be read, or a study cell's rows that cannot be
    /// checked.
    #[error(transparent)]
    Run(#[from] ipp_al::AlError),
    /// A planner name that names no planner arm.
    #[error(transparent)]
    Plan(#[from] ipp_plan::PlanError),
    /// A comparison's plot that cannot be drawn.
    #[error(transparent)]
    Plot(#[from] ipp_metrics::MetricsError),
    /// A value that cannot be written as JSON.
    #[error("cannot serialise {what}: {reason}")]
    Serialise {
        /// What was being written (`the sweep`, `the submitted job ids`).
        what: &'static str,
        /// The serialiser's error.
        reason: String,
    },
    /// A job's process that cannot be started.
    #[error("starting {}: {cause}", program.display())]
    Start {
        /// The program.
        program: PathBuf,
        /// The OS's error.
        cause: std::io::Error,
    },
    /// A running job's process that cannot be waited for or signalled.
    #[error("{what} {job}: {cause}")]
    Process {
        /// What was being done (`watching`, `passing SIGTERM on to`).
        what: &'static str,
        /// The job's id.
        job: String,
        /// The OS's error.
        cause: std::io::Error,
    },
    /// `sbatch` cannot be run at all.
    #[error(
        "running sbatch (is Slurm installed? scripts/slurm-local.sh start sets up a local one): {cause}"
    )]
    SbatchMissing {
        /// The OS's error.
        cause: std::io::Error,
    },
    /// `sbatch` refused a script.
    #[error("sbatch {args}: {stderr}")]
    Sbatch {
        /// Its arguments after `--parsable`.
        args: String,
        /// Its error output.
        stderr: String,
    },
    /// `sbatch` accepted a script but printed no job id.
    #[error("sbatch printed no job id")]
    NoJobId,
    /// A submission cut short: the jobs before the failed `sbatch` stay queued.
    #[error("submitting the sweep{queued}: {cause}")]
    NotSubmitted {
        /// ` (already queued, cancel with scancel: ID ...)`, or empty when nothing was.
        queued: String,
        /// Why the next job could not be submitted.
        cause: Box<SweepError>,
    },
}

impl SweepError {
    /// [`SweepError::Io`] for `path`.
    pub fn io(path: &Path, cause: std::io::Error) -> Self {
        Self::Io {
            path: path.to_path_buf(),
            cause,
        }
    }
}
