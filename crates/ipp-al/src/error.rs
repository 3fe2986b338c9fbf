use ipp_core::ConfigError;
use std::path::{Path, PathBuf};

/// Errors of missions and experiments (also those of `ipp-al-erfnet`'s configuration,
/// preparation and network); each names the file or value at fault. A
/// message states its cause itself (fields are named `cause`, not `source`), so a
/// chain printed with `{:#}` shows each cause once.
#[derive(Debug, thiserror::Error)]
pub enum AlError {
    /// A file or folder that cannot be read, written or created.
    #[error("{path}: {cause}")]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// The OS's error.
        cause: std::io::Error,
    },
    /// A new run ([`OpenMode::New`](crate::OpenMode::New)) in a folder that is not empty
    /// (or a path that is no folder); it is left as it was.
    #[error("run folder {0} is not empty: pass --resume to continue it or --force to start over")]
    RunExists(PathBuf),
    /// A resume of a folder without a journal: no run there got to its first commit.
    #[error("{0} holds no state.json: nothing to resume")]
    NothingToResume(PathBuf),
    /// Another process has the run folder open (its lock file is held).
    #[error(
        "run folder {0} is in use by another ipp process (it holds {0}'s lock file): wait for it to end or stop it first"
    )]
    RunInUse(PathBuf),
    /// A journal that cannot be used: `state.json` unreadable as one, of another
    /// version, or edited (its seal broken).
    #[error("journal {path}: {reason}")]
    Journal {
        /// The journal file.
        path: PathBuf,
        /// What is wrong with it.
        reason: String,
    },
    /// A configuration file that cannot be read as one (YAML, `extends`, keys); also a
    /// `timings.csv` that does not read back.
    #[error("config {path}: {reason}")]
    Config {
        /// The file.
        path: PathBuf,
        /// What is wrong with it.
        reason: String,
    },
    /// A configuration value out of range; `path` names the file it came from.
    #[error("{}: {cause}", path.display())]
    InvalidConfig {
        /// The configuration file.
        path: PathBuf,
        /// The key and value at fault.
        cause: ConfigError,
    },
    /// A configuration value out of range where no file is known (the key is named).
    #[error(transparent)]
    ConfigValue(#[from] ConfigError),
    /// A stop was requested (SIGTERM); the journal is committed, so a resume continues exactly.
    #[error("stopped on request after a journaled step: resume the run to continue it")]
    Stopped,
    /// A resume that would not continue the run it finds: another configuration, a
    /// journaled file missing or changed, an edited budget, or a replanned pose or stream
    /// that differs from the journal's.
    #[error("resume: {0}")]
    ResumeMismatch(String),
    /// A mission that cannot be planned or flown as asked.
    #[error("mission {mission}: {reason}")]
    Mission {
        /// The mission, from 0.
        mission: usize,
        /// Why it cannot be planned or flown.
        reason: String,
    },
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
    Labels {
        /// The label file (or CVAT `labelmap.txt`), or the folder that lacks some.
        path: PathBuf,
        /// What is wrong: labels missing, a size other than the image's, classes or
        /// colours the palette does not have, a label map line that does not read.
        reason: String,
    },
    /// A mission's images wait for a person's labels (`annotations.annotator: person`).
    #[error(
        "mission {mission}: {images} images wait for labels in {to_label} (see its README.txt); put the labels into {labels} and continue with `ipp run --resume {run}`"
    )]
    AwaitingLabels {
        /// The mission, from 0.
        mission: usize,
        /// Its images that need a label.
        images: usize,
        /// The hand-over folder (`to_label/`): the images and a README.
        to_label: PathBuf,
        /// Where the labels go (`labels/`).
        labels: PathBuf,
        /// The run folder to resume.
        run: PathBuf,
    },
    /// A geometric failure: a pose or footprint outside the world, arrays whose shapes
    /// disagree.
    #[error(transparent)]
    Core(#[from] ipp_core::CoreError),
    /// The sensor cannot serve a pose, or failed to take an image or its label.
    #[error(transparent)]
    Sensor(#[from] ipp_core::SensorError),
    /// The segmenter failed on an image.
    #[error(transparent)]
    Segment(#[from] ipp_core::SegmentError),
    /// The terrain map refused an update or could not be exported.
    #[error(transparent)]
    Map(#[from] ipp_map::MapError),
    /// The planner's configuration is invalid or it could not plan.
    #[error(transparent)]
    Plan(#[from] ipp_plan::PlanError),
    /// The novelty bank or the representation map failed (`objective_fn:
    /// representation`).
    #[error("novelty: {0}")]
    Novelty(#[from] ipp_novelty::NoveltyError),
    /// An evaluation's metrics could not be computed, or a plot not drawn.
    #[error(transparent)]
    Metrics(#[from] ipp_metrics::MetricsError),
    /// A run folder that cannot be claimed, created or cleared (`--force` on a folder
    /// this tool did not make is refused).
    #[error(transparent)]
    OutputDir(#[from] ipp_core::fsutil::OutputDirError),
    /// A value that cannot be written as JSON or YAML.
    #[error("cannot serialise {what}: {reason}")]
    Serialise {
        /// What was being written (`a cache key`, `the configuration`, ...).
        what: &'static str,
        /// The serialiser's error.
        reason: String,
    },
    /// An image file that cannot be read or decoded (a stored pair, a person's label,
    /// a map PNG).
    #[error("image {path}: {cause}")]
    Image {
        /// The image file.
        path: PathBuf,
        /// The decoder's error.
        cause: image::ImageError,
    },
    /// A world, dataset or replayed flight that cannot be loaded or made.
    #[error("world: {0}")]
    World(Box<ipp_world::WorldError>),
    /// The network side failed (its backend, training, evaluation or checkpoints), or
    /// gave the loop less than it needs (a sensor without an oracle, a segmenter
    /// without features); the boxed error says which.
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
