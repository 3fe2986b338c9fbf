//! One folder per run, written by one process at a time (see [`RunDir`]). Layout (all
//! paths relative to the run folder):
//!
//! ```text
//! .ipp-output                      marker: this tool made the folder (`--force` may replace it)
//! config.yaml                      the configuration used (resolved, every key)
//! state.json                       progress journal, rewritten atomically after every step
//! training_set/image/rgb_%05d.png  collected images, in the dataset layout
//! training_set/anno/gt_%05d.png    their oracle labels (class-index PNG)
//! missions/mission_%02d/           per mission: semantic.png/.npy, uncertainty.png/.npy,
//!                                  hits.png/.npy, train_count.png/.npy, path.png,
//!                                  poses.npy, poses.csv; with the informed prior the
//!                                  same maps after its replay (`*_prior.*`)
//! missions/mission_%02d/stream/%04d.png  the continuous sensor stream's images
//! models/mission_%02d.safetensors  network retrained after each mission
//! metrics.json, metrics.csv        metrics keyed by number of labelled images
//! learning_curve.png, summary.md
//! ```

use crate::AlError;
use ipp_core::fsutil::{
    OutputDirError, OutputLock, claim_output_dir, create_output_dir, remove_abandoned_temps,
    remove_output_dir,
};
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// How to treat an existing run folder.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OpenMode {
    /// The folder must be absent or empty: never clobber earlier results.
    New,
    /// Delete the earlier run there and start over; a folder this tool did not
    /// create (no [`ipp_core::fsutil::OUTPUT_MARKER`]) is refused, not deleted.
    Force,
    /// Continue the run recorded in the folder's `state.json`.
    Resume,
}

/// Paths of a run folder, held open: while a `RunDir` (or a clone) lives, this
/// process holds the folder's [`OutputLock`] (keyed on its canonical path, so a
/// symbolic link to it is the same run), and a second process (a duplicate sweep
/// job, a resume while the run still goes on) cannot write the same run.
#[derive(Debug, Clone)]
pub struct RunDir {
    root: PathBuf,
    _lock: Arc<OutputLock>,
}

/// Why `root` cannot be opened in `mode`, judged from the folder as it is now.
fn refusal(root: &Path, mode: OpenMode) -> Result<(), AlError> {
    match mode {
        OpenMode::New | OpenMode::Force => {
            claim_output_dir(root, mode == OpenMode::Force).map_err(|e| match e {
                OutputDirError::NotEmpty { .. } => AlError::RunExists(root.to_path_buf()),
                e => e.into(),
            })?;
        }
        OpenMode::Resume if !root.join("state.json").is_file() => {
            return Err(AlError::NothingToResume(root.to_path_buf()));
        }
        OpenMode::Resume => {}
    }
    Ok(())
}

impl RunDir {
    /// Opens `root` according to `mode`, under its lock; see [`OpenMode`]. A refused
    /// folder is left as it was, without a lock file beside it. Resuming removes the
    /// temporary files that a killed writer of the run left.
    pub fn open(root: &Path, mode: OpenMode) -> Result<Self, AlError> {
        refusal(root, mode)?;
        let lock = OutputLock::try_acquire(root)
            .map_err(|e| AlError::io(root, e))?
            .ok_or_else(|| AlError::RunInUse(root.to_path_buf()))?;
        // The process that held the lock may have changed the folder meanwhile.
        refusal(root, mode)?;
        match mode {
            OpenMode::New => create_output_dir(root, "run")?,
            OpenMode::Force => {
                remove_output_dir(root)?;
                create_output_dir(root, "run")?;
            }
            OpenMode::Resume => {
                remove_abandoned_temps(root).map_err(|e| AlError::io(root, e))?;
            }
        }
        Ok(Self {
            root: root.to_path_buf(),
            _lock: Arc::new(lock),
        })
    }

    /// The run folder, as given to [`RunDir::open`].
    #[must_use]
    pub fn root(&self) -> &Path {
        &self.root
    }

    /// `config.yaml`: the resolved configuration the run was started with.
    #[must_use]
    pub fn config(&self) -> PathBuf {
        self.root.join("config.yaml")
    }

    /// `state.json`: the journal ([`RunState`](crate::RunState)) a resume continues from.
    #[must_use]
    pub fn state(&self) -> PathBuf {
        self.root.join("state.json")
    }

    /// `training_set/`: the collected pairs, in the dataset layout (`image/`, `anno/`).
    #[must_use]
    pub fn training_set(&self) -> PathBuf {
        self.root.join("training_set")
    }

    /// Image and label paths of the `index`-th collected pair.
    #[must_use]
    pub fn pair(&self, index: usize) -> (PathBuf, PathBuf) {
        let set = self.training_set();
        (
            set.join("image").join(format!("rgb_{index:05}.png")),
            set.join("anno").join(format!("gt_{index:05}.png")),
        )
    }

    /// `training_set/anno_mask/gt_mask_NNNNN.npy`: the pixels of the `index`-th pair's
    /// label that were labelled (a boolean `H x W` array), under sparse labels.
    #[must_use]
    pub fn label_mask(&self, index: usize) -> PathBuf {
        ipp_world::label_mask_path(&self.training_set(), &format!("{index:05}"))
    }

    /// `missions/mission_NN/`: the maps, path and poses of mission `mission`.
    #[must_use]
    pub fn mission(&self, mission: usize) -> PathBuf {
        self.root
            .join("missions")
            .join(format!("mission_{mission:02}"))
    }

    /// Stream image number `index` (counted through the mission) of `mission`.
    #[must_use]
    pub fn stream(&self, mission: usize, index: usize) -> PathBuf {
        self.mission(mission)
            .join("stream")
            .join(format!("{index:04}.png"))
    }

    /// `models/mission_NN.safetensors`: the network retrained after mission `mission`.
    #[must_use]
    pub fn model(&self, mission: usize) -> PathBuf {
        self.root
            .join("models")
            .join(format!("mission_{mission:02}.safetensors"))
    }

    /// `models/pretrained.safetensors`: the run's own copy of the network it started
    /// from, so that a resume continues from it whatever the cache holds by then.
    #[must_use]
    pub fn pretrained_model(&self) -> PathBuf {
        self.root.join("models").join("pretrained.safetensors")
    }

    /// The file `name` at the top of the run folder (`metrics.csv`, `summary.md`, ...).
    #[must_use]
    pub fn file(&self, name: &str) -> PathBuf {
        self.root.join(name)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ipp_core::fsutil::OUTPUT_MARKER;
    use std::fs;

    #[test]
    fn refuses_to_clobber_and_resumes_only_with_state() {
        let tmp = tempfile::tempdir().unwrap();
        let root = tmp.path().join("run");
        let (config, state) = {
            let dir = RunDir::open(&root, OpenMode::New).unwrap();
            (dir.config(), dir.state())
        };
        fs::write(&config, "x").unwrap();
        assert!(matches!(
            RunDir::open(&root, OpenMode::New),
            Err(AlError::RunExists(_))
        ));
        assert!(matches!(
            RunDir::open(&root, OpenMode::Resume),
            Err(AlError::NothingToResume(_))
        ));
        fs::write(&state, "{}").unwrap();
        assert!(RunDir::open(&root, OpenMode::Resume).is_ok());
        let dir = RunDir::open(&root, OpenMode::Force).unwrap();
        assert!(!dir.config().exists() && root.join(OUTPUT_MARKER).is_file());
        assert_eq!(dir.pair(7).0.file_name().unwrap(), "rgb_00007.png");
        assert!(
            dir.stream(2, 13)
                .ends_with("missions/mission_02/stream/0013.png")
        );
    }

    /// While one handle (or its clone) is alive, no second one opens the folder, in
    /// any mode; the folder is left as it was.
    #[test]
    fn one_process_at_a_time_writes_a_run() {
        let tmp = tempfile::tempdir().unwrap();
        let root = tmp.path().join("run");
        let dir = RunDir::open(&root, OpenMode::New).unwrap();
        fs::write(dir.state(), "{}").unwrap();
        let clone = dir.clone();
        drop(dir);
        for mode in [OpenMode::Force, OpenMode::Resume] {
            let err = RunDir::open(&root, mode).unwrap_err();
            assert!(matches!(err, AlError::RunInUse(_)), "{mode:?}: {err}");
            assert!(err.to_string().contains("in use by another ipp process"));
        }
        // Through a symbolic link it is the same run.
        let link = tmp.path().join("link");
        std::os::unix::fs::symlink(&root, &link).unwrap();
        let err = RunDir::open(&link, OpenMode::Resume).unwrap_err();
        assert!(matches!(err, AlError::RunInUse(_)), "{err}");
        assert!(clone.state().is_file(), "Force deleted nothing");
        drop(clone);
        assert!(RunDir::open(&link, OpenMode::Resume).is_ok());
        assert!(tmp.path().join(".run.lock").is_file() && !tmp.path().join(".link.lock").exists());
    }

    #[test]
    fn a_refused_folder_gets_no_lock_and_resume_clears_temporaries() {
        let tmp = tempfile::tempdir().unwrap();
        let absent = tmp.path().join("absent");
        assert!(RunDir::open(&absent, OpenMode::Resume).is_err());
        let users = tmp.path().join("users");
        fs::create_dir_all(&users).unwrap();
        fs::write(users.join("data.csv"), "1").unwrap();
        assert!(RunDir::open(&users, OpenMode::New).is_err());
        assert!(RunDir::open(&users, OpenMode::Force).is_err());
        let names: Vec<_> = fs::read_dir(tmp.path())
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names, ["users"], "no lock file, no folder");

        let root = tmp.path().join("run");
        let dir = RunDir::open(&root, OpenMode::New).unwrap();
        fs::write(dir.state(), "{}").unwrap();
        let killed = dir.mission(0).join(".poses.npy.tmp4242");
        fs::create_dir_all(killed.parent().unwrap()).unwrap();
        fs::write(&killed, "half").unwrap();
        drop(dir);
        RunDir::open(&root, OpenMode::Resume).unwrap();
        assert!(!killed.exists() && root.join("state.json").is_file());
    }

    #[test]
    fn force_refuses_a_folder_this_tool_did_not_create() {
        let tmp = tempfile::tempdir().unwrap();
        let root = tmp.path().join("thesis");
        fs::create_dir_all(root.join("data")).unwrap();
        fs::write(root.join("thesis.tex"), "years of work").unwrap();
        let err = RunDir::open(&root, OpenMode::Force)
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("refusing to delete") && err.contains("thesis"),
            "{err}"
        );
        assert!(root.join("thesis.tex").is_file() && root.join("data").is_dir());
        // An empty folder is fine to take over.
        let empty = tmp.path().join("empty");
        fs::create_dir_all(&empty).unwrap();
        RunDir::open(&empty, OpenMode::Force).unwrap();
        assert!(empty.join(OUTPUT_MARKER).is_file());
    }
}
