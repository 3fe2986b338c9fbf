use ipp_core::ConfigError;
use std::path::{Path, PathBuf};

/// Errors of missions and experiments (also those of `ipp-al-erfnet`'s configuration,
/// preparation and network); each names the file or value at fault. A
/// message states its cause itself (fields are named `cause`, not `source`), so a
/// chain printed with `{:#}` shows each cause once.
#[derive(Debug, thiserror::Error)]
pub enum AlError {
    #[error("{path}: {cause}")]
    Io {
        path: PathBuf,
        cause: std::io::Error,
    },
    #[error("run folder {0} is not empty: pass --resume to continue it or --force to start over")]
    RunExists(PathBuf),
    #[error("{0} holds no state.json: nothing to resume")]
    NothingToResume(PathBuf),
    /// Another process has the run folder open (its lock file is held).
    #[error(
        "run folder {0} is in use by another ipp process (it holds {0}'s lock file): wait for it to end or stop it first"
    )]
    RunInUse(PathBuf),
    #[error("journal {path}: {reason}")]
    Journal { path: PathBuf, reason: String },
    /// A configuration file that cannot be read as one (YAML, `extends`, keys).
    #[error("config {path}: {reason}")]
    Config { path: PathBuf, reason: String },
    /// A configuration value out of range; `path` names the file it came from.
    #[error("{}: {cause}", path.display())]
    InvalidConfig { path: PathBuf, cause: ConfigError },
    #[error(transparent)]
    ConfigValue(#[from] ConfigError),
    /// A stop was requested (SIGTERM); the journal is committed, so a resume continues exactly.
    #[error("stopped on request after a journaled step: resume the run to continue it")]
    Stopped,
    #[error("resume: {0}")]
    ResumeMismatch(String),
    /// A mission that cannot be planned or flown as asked.
    #[error("mission {mission}: {reason}")]
    Mission { mission: usize, reason: String },
    /// A mission waits for its real flight: its plan is written, its images and poses
    /// are not there yet (`flights.source: replay`).
    #[error(
        "mission {mission}: fly the plan {plan}, put the images (with a poses.csv, or JPEGs with GPS tags) into {flight} and continue with `ipp run --resume {run}`"
    )]
    AwaitingFlight {
        /// The mission, from 0.
        mission: usize,
        /// The `.plan` file written for it.
        plan: PathBuf,
        /// Its `flight/` folder, where the images and `poses.csv` go.
        flight: PathBuf,
        /// The run folder to resume.
        run: PathBuf,
    },
    /// A person's label of a mission's image that cannot be used.
    #[error("labels {path}: {reason}")]
    Labels { path: PathBuf, reason: String },
    /// A mission's images wait for a person's labels (`annotations.annotator: person`).
    #[error(
        "mission {mission}: {images} images wait for labels in {to_label} (see its README.txt); put the labels into {labels} and continue with `ipp run --resume {run}`"
    )]
    AwaitingLabels {
        mission: usize,
        images: usize,
        to_label: PathBuf,
        labels: PathBuf,
        run: PathBuf,
    },
    #[error(
        "planner {planner}, seed {seed}: {evaluations} evaluation(s) where the longest run of the comparison has {expected}: an unfinished run (resume it, or leave it out)"
    )]
    IncompleteRun {
        planner: String,
        seed: u64,
        evaluations: usize,
        expected: usize,
    },
    /// A sweep's job list or folder that cannot be used as asked.
    #[error("sweep: {0}")]
    Sweep(String),
    #[error(transparent)]
    Core(#[from] ipp_core::CoreError),
    #[error(transparent)]
    Sensor(#[from] ipp_core::SensorError),
    #[error(transparent)]
    Segment(#[from] ipp_core::SegmentError),
    #[error(transparent)]
    Map(#[from] ipp_map::MapError),
    #[error(transparent)]
    Plan(#[from] ipp_plan::PlanError),
    #[error("novelty: {0}")]
    Novelty(#[from] ipp_novelty::NoveltyError),
    #[error(transparent)]
    Metrics(#[from] ipp_metrics::MetricsError),
    #[error(transparent)]
    OutputDir(#[from] ipp_core::fsutil::OutputDirError),
    #[error("cannot serialise {what}: {reason}")]
    Serialise { what: &'static str, reason: String },
    #[error("image {path}: {cause}")]
    Image {
        path: PathBuf,
        cause: image::ImageError,
    },
    #[error("world: {0}")]
    World(Box<ipp_world::WorldError>),
    #[error("learner: {0}")]
    Learner(Box<dyn std::error::Error + Send + Sync>),
}

impl AlError {
    /// [`AlError::Io`] for `path`.
    pub fn io(path: &Path, cause: std::io::Error) -> Self {
        Self::Io {
            path: path.to_path_buf(),
            cause,
        }
    }
}
