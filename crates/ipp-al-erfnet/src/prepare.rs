//! Everything an experiment needs before the first mission, generated on first
//! use and cached under `cache_dir`, keyed by a digest of the configuration
//! that makes it: the mission world, the evaluation world's validation/test
//! sets, and the pretrained network (source world -> dataset -> training).
//! Each artefact is built in a temporary folder and renamed into place, so an
//! interrupted preparation never leaves a half-written cache entry, and under an
//! exclusive lock on `.<entry>.lock`, so concurrent processes (the jobs of a sweep
//! on one machine or on a cluster's shared filesystem) build each entry once: the
//! others wait for it and then use it.

use crate::ExperimentConfig;
use ipp_al::{AlError, Pair, Progress};
use ipp_core::fsutil::{OutputDirError, OutputLock, create_output_dir, remove_output_dir};
use ipp_seg::save_checkpoint;
use ipp_world::{
    LabelledSplit, SimulatedCamera, SimulatorConfig, World, WorldKind, generate_dataset, load_split,
};
use serde::Serialize;
use sha2::{Digest, Sha256};
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// What [`prepare`] hands to the experiment.
pub struct Prepared {
    /// The world the missions fly over (`simulator`).
    pub world: Arc<World>,
    /// Validation images and class-index labels of the evaluation world
    /// (`evaluation`), in file order; none with `evaluation.enabled: false`.
    pub validation: Vec<Pair>,
    /// Test images and class-index labels of the evaluation world, in file order; none
    /// with `evaluation.enabled: false`.
    pub test: Vec<Pair>,
    /// The checkpoint every retraining starts from.
    pub pretrained: PathBuf,
}

/// Short digest of any serialisable configuration piece. A piece that cannot be
/// serialised is an error: hashing a placeholder would make unrelated entries collide.
pub(crate) fn digest<T: Serialize>(what: &T) -> Result<String, AlError> {
    let yaml = serde_yaml_ng::to_string(what).map_err(|e| AlError::Serialise {
        what: "a cache key",
        reason: e.to_string(),
    })?;
    Ok(short_hex(&Sha256::digest(yaml.as_bytes())))
}

/// The first 6 bytes of a hash in hex: short names for cache entries and kept rows.
pub(crate) fn short_hex(hash: &[u8]) -> String {
    hash.iter().take(6).map(|b| format!("{b:02x}")).collect()
}

/// Builds `dir` with `build` into a sibling temporary folder, then renames it, under
/// the entry's lock. Both are marked output folders, so only folders this tool made
/// are ever replaced.
fn build_once(
    dir: &Path,
    marker: &str,
    build: impl FnOnce(&Path) -> Result<(), AlError>,
) -> Result<(), AlError> {
    if dir.join(marker).exists() {
        return Ok(());
    }
    let _lock = OutputLock::acquire(dir).map_err(|e| AlError::io(dir, e))?;
    // The process that held the lock before may have built it.
    if dir.join(marker).exists() {
        return Ok(());
    }
    remove_abandoned_builds(dir)?;
    let tmp = dir.with_extension(format!("tmp{}", std::process::id()));
    remove_output_dir(&tmp)?;
    create_output_dir(&tmp, "cache")?;
    if let Err(e) = build(&tmp) {
        let _ = remove_output_dir(&tmp);
        return Err(e);
    }
    // A process that does not take the lock (an older build of this tool, a
    // filesystem without locks) may have finished first: keep its entry, which a
    // reader may be using, and drop ours.
    let finished_elsewhere = || dir.join(marker).exists();
    if finished_elsewhere() {
        return Ok(remove_output_dir(&tmp)?);
    }
    remove_output_dir(dir)?;
    match std::fs::rename(&tmp, dir) {
        Err(_) if finished_elsewhere() => Ok(remove_output_dir(&tmp)?),
        other => other.map_err(|e| AlError::io(dir, e)),
    }
}

/// Removes the temporary folders `<entry>.tmp<pid>` of builds of `dir` that were killed
/// before their rename. Called under the entry's lock, when no live builder that takes
/// the lock can own one.
fn remove_abandoned_builds(dir: &Path) -> Result<(), AlError> {
    let (Some(parent), Some(name)) = (dir.parent(), dir.file_name()) else {
        return Ok(());
    };
    let prefix = format!("{}.tmp", name.to_string_lossy());
    let entries = match std::fs::read_dir(parent) {
        Ok(entries) => entries,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(()),
        Err(e) => return Err(AlError::io(parent, e)),
    };
    for entry in entries {
        let entry = entry.map_err(|e| AlError::io(parent, e))?;
        let file_name = entry.file_name();
        let abandoned = file_name
            .to_str()
            .and_then(|n| n.strip_prefix(&prefix))
            .is_some_and(|pid| !pid.is_empty() && pid.bytes().all(|b| b.is_ascii_digit()));
        if abandoned {
            // A folder of that name without our marker is someone's data: keep it.
            match remove_output_dir(&entry.path()) {
                Ok(()) | Err(OutputDirError::NotOurs { .. }) => {}
                Err(e) => return Err(e.into()),
            }
        }
    }
    Ok(())
}

fn world_error(e: ipp_world::WorldError) -> AlError {
    AlError::World(Box::new(e))
}

/// Loads a world; a synthetic one is generated once and cached as files.
pub fn obtain_world(cfg: &SimulatorConfig, cache: &Path) -> Result<World, AlError> {
    if cfg.name != WorldKind::Synthetic {
        return World::load(cfg).map_err(world_error);
    }
    let dir = cache.join(format!(
        "world-{}",
        digest(&(cfg.gsd, cfg.world_range, cfg.synthetic))?
    ));
    build_once(&dir, ipp_world::WORLD_YAML, |tmp| {
        let world = World::load(cfg).map_err(world_error)?;
        world
            .write(tmp, Some(&cfg.synthetic))
            .map_err(world_error)?;
        Ok(())
    })?;
    World::open(&dir.join(ipp_world::WORLD_YAML)).map_err(world_error)
}

/// Generates (once) the dataset of `dataset` over `world_cfg` and returns its folder.
pub fn obtain_dataset(
    world_cfg: &SimulatorConfig,
    dataset: &ipp_world::DatasetConfig,
    cache: &Path,
) -> Result<PathBuf, AlError> {
    let dir = cache.join(format!(
        "dataset-{}",
        digest(&(world_cfg.selected_source_only(), dataset))?
    ));
    build_once(&dir, "split.yaml", |tmp| {
        let world = Arc::new(obtain_world(world_cfg, cache)?);
        let camera = SimulatedCamera::new(world, &world_cfg.sensor)?;
        // The temporary folder is ours and empty: `force` lets the generator use it.
        generate_dataset(&camera, dataset, tmp, true).map_err(world_error)?;
        Ok(())
    })?;
    Ok(dir)
}

/// Loads a split of a dataset made from the world of `world_cfg` (its palette and
/// `max_off_palette_fraction`).
pub fn load(
    dir: &Path,
    split: &str,
    world_cfg: &SimulatorConfig,
) -> Result<LabelledSplit, AlError> {
    let palette = world_cfg.palette().map_err(world_error)?;
    load_split(
        &dir.join(split),
        &palette,
        world_cfg.max_off_palette_fraction,
    )
    .map_err(world_error)
}

/// [`load`] for a dataset this tool generated: its labels are exact palette colours.
fn load_generated(
    dir: &Path,
    split: &str,
    world_cfg: &SimulatorConfig,
) -> Result<Vec<Pair>, AlError> {
    Ok(load(dir, split, world_cfg)?.pairs)
}

/// Prepares the experiment described by `cfg`.
pub fn prepare(cfg: &ExperimentConfig, progress: &Progress) -> Result<Prepared, AlError> {
    let cache = &cfg.cache_dir;
    progress.message("mission world");
    let world = Arc::new(obtain_world(&cfg.simulator, cache)?);

    let eval = &cfg.evaluation;
    let (validation, test) = if eval.enabled {
        progress.message("validation and test sets");
        let eval_dir = obtain_dataset(&eval.simulator, &eval.dataset, cache)?;
        (
            load_generated(&eval_dir, "validation_set", &eval.simulator)?,
            load_generated(&eval_dir, "test_set", &eval.simulator)?,
        )
    } else {
        progress.message(&format!(
            "no evaluation world (evaluation.enabled: false): each retraining runs training.max_epoch = {} epochs and keeps its last weights, and no network is scored",
            cfg.training.max_epoch
        ));
        (Vec::new(), Vec::new())
    };

    let pretrained = match &cfg.network.path_to_checkpoint {
        Some(path) => path.clone(),
        None => {
            let pre = &cfg.pretraining;
            let arch = cfg.network.architecture();
            let backend = cfg
                .network
                .backend()
                .map_err(|e| AlError::Learner(Box::new(e)))?;
            // The weights depend on the precision and, on the CPU, on libtorch's thread
            // count (parallel reductions round differently), so both are in the key.
            let cpu_threads = (backend.device == ipp_seg::Device::Cpu)
                .then_some(cfg.network.num_threads)
                .flatten();
            // A progress bar does not change the weights.
            let key = digest(&(
                pre.simulator.selected_source_only(),
                &pre.dataset,
                &pre.training.with_progress(false),
                &arch,
                backend.bf16,
                cpu_threads,
            ))?;
            let dir = cache.join(format!("pretrained-{key}"));
            build_once(&dir, "model.safetensors", |tmp| {
                progress.message("pretraining dataset (source world)");
                let data = obtain_dataset(&pre.simulator, &pre.dataset, cache)?;
                let train = load_generated(&data, "training_set", &pre.simulator)?;
                let val = load_generated(&data, "validation_set", &pre.simulator)?;
                progress.message(&format!("pretraining on {} source images", train.len()));
                let training = pre.training.with_progress(!progress.is_quiet());
                let (net, report) = ipp_seg::pretrain(arch, &backend, &train, &val, &training)
                    .map_err(|e| AlError::Learner(Box::new(e)))?;
                save_checkpoint(&net, &tmp.join("model.safetensors"))
                    .map_err(|e| AlError::Learner(Box::new(e)))?;
                let json = serde_json::to_vec_pretty(&report)
                    .map_err(|e| AlError::Learner(Box::new(e)))?;
                let path = tmp.join("pretraining.json");
                std::fs::write(&path, json).map_err(|e| AlError::io(&path, e))
            })?;
            dir.join("model.safetensors")
        }
    };
    Ok(Prepared {
        world,
        validation,
        test,
        pretrained,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn build_once_builds_once_and_keeps_an_entry_finished_elsewhere() {
        let tmp = tempfile::tempdir().unwrap();
        let dir = tmp.path().join("entry");
        let write = |d: &Path, text: &str| {
            std::fs::write(d.join("done"), text).map_err(|e| AlError::io(d, e))
        };
        build_once(&dir, "done", |t| write(t, "first")).unwrap();
        build_once(&dir, "done", |_| panic!("cached: not rebuilt")).unwrap();
        let other = tmp.path().join("other");
        // Another process completes the entry while this one builds: its files stay.
        build_once(&other, "done", |t| {
            std::fs::create_dir_all(&other).unwrap();
            write(&other, "theirs")?;
            write(t, "ours")
        })
        .unwrap();
        assert_eq!(
            std::fs::read_to_string(other.join("done")).unwrap(),
            "theirs"
        );
        assert_eq!(std::fs::read_to_string(dir.join("done")).unwrap(), "first");
        let mut left: Vec<String> = std::fs::read_dir(tmp.path())
            .unwrap()
            .map(|e| e.unwrap().file_name().into_string().unwrap())
            .collect();
        left.sort();
        assert_eq!(
            left,
            [".entry.lock", ".other.lock", "entry", "other"],
            "temporary folders are removed"
        );
    }

    #[test]
    fn a_killed_build_leaves_nothing_behind_the_next_build() {
        let tmp = tempfile::tempdir().unwrap();
        let dir = tmp.path().join("entry");
        // What a build killed before its rename leaves: a marked temporary folder.
        let abandoned = tmp.path().join("entry.tmp4242");
        create_output_dir(&abandoned, "cache").unwrap();
        std::fs::write(abandoned.join("half"), "written").unwrap();
        // A similar name of another entry, and an unmarked folder, are not touched.
        let unrelated = tmp.path().join("entry.tmpfoo");
        std::fs::create_dir(&unrelated).unwrap();
        let users = tmp.path().join("entry.tmp7");
        std::fs::create_dir(&users).unwrap();
        std::fs::write(users.join("data"), "keep").unwrap();
        build_once(&dir, "done", |t| {
            std::fs::write(t.join("done"), "ok").map_err(|e| AlError::io(t, e))
        })
        .unwrap();
        assert!(!abandoned.exists());
        assert!(unrelated.exists());
        assert!(users.join("data").exists());
        assert!(dir.join("done").exists());
    }

    #[test]
    fn concurrent_builders_of_one_entry_build_it_once() {
        let tmp = tempfile::tempdir().unwrap();
        let dir = tmp.path().join("cache").join("entry");
        let builds = std::sync::atomic::AtomicUsize::new(0);
        std::thread::scope(|scope| {
            for _ in 0..4 {
                scope.spawn(|| {
                    build_once(&dir, "done", |t| {
                        builds.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
                        // Long enough for every other builder to find the entry missing.
                        std::thread::sleep(std::time::Duration::from_millis(200));
                        std::fs::write(t.join("done"), "built").map_err(|e| AlError::io(t, e))
                    })
                    .unwrap();
                    // Whoever returns finds the whole entry.
                    assert_eq!(std::fs::read_to_string(dir.join("done")).unwrap(), "built");
                });
            }
        });
        assert_eq!(builds.into_inner(), 1);
    }
}
