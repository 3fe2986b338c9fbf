//! The active-learning loop of the paper: N missions, each on a fresh map;
//! after each, retrain on everything collected so far (from the pretrained
//! checkpoint as the paper, or from the previous mission's network: [`RetrainFrom`])
//! and evaluate on the test set. Every step and every training is journaled
//! (see `state`), so [`run`] continues an interrupted run where it stopped and
//! ends with the same result as an uninterrupted one.

use crate::annotation::{self, AnnotationConfig, Annotator, UncertaintySource};
use crate::flight_plan::write_flight_plans;
use crate::flights::{self, FlightSource, FlightsConfig};
use crate::mission::{
    Crew, MissionMaps, MissionSpec, MissionStore, Route, fly, plan_open_loop, replay_prior,
    stored_images, write_poses,
};
use crate::novelty::{NoveltyMap, feature_bank};
use crate::outputs::{write_path_png, write_run_outputs};
use crate::progress::Progress;
use crate::pseudo::{self, PseudoContext, PseudoRecord};
use crate::seeds::{Stream, derive};
use crate::sparse;
use crate::timings::Timings;
use crate::{AlError, EvalRecord, Learner, MissionLog, OpenMode, RetrainFrom, RunDir, RunState};
use image::{GrayImage, RgbImage};
use ipp_core::fsutil::{write_atomic, write_png};
use ipp_core::{Camera, GeoReference, Palette, Rect, Sensor};
use ipp_map::{MapFiles, MapperConfig, TerrainMap};
use ipp_plan::{Objective, Planner, PlannerConfig, build_planner};
use ipp_world::{ReplayedFlight, SimulatorConfig, has_flight};
use serde::{Deserialize, Serialize};
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

/// The exit status of a run stopped on request (SIGTERM) after a journaled step
/// ([`AlError::Stopped`]): `EX_TEMPFAIL`, "try again", which a scheduler answers with a
/// requeue, and the resumed run continues where it stopped.
pub const EXIT_STOPPED: i32 = 75;

/// The loop's own section of the configuration (YAML `active_learning`): how many
/// missions it flies, each one's flight-time budget, and from which weights each
/// retraining starts. The reference code keeps the first two under `planner`; a file
/// may still spell them there (see the configuration's moved keys).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ActiveLearningConfig {
    /// Missions per experiment.
    pub num_missions: usize,
    /// Flight-time budget of each mission, s. The planners also read it, through
    /// [`PlanContext::mission_budget`](ipp_plan::PlanContext::mission_budget), as the
    /// normaliser of their reward's time term.
    pub budget: f64,
    /// From which weights each retraining starts.
    pub retrain_from: RetrainFrom,
}

impl Default for ActiveLearningConfig {
    /// The paper's 10 missions of 1800 s, each retraining from the pretrained network.
    fn default() -> Self {
        Self {
            num_missions: 10,
            budget: 1800.0,
            retrain_from: RetrainFrom::default(),
        }
    }
}

impl ActiveLearningConfig {
    /// Checks every value; keys are relative to the section.
    pub fn validate(&self) -> Result<(), ipp_core::ConfigError> {
        ipp_core::config_error::at_least("num_missions", self.num_missions, 1)?;
        ipp_core::config_error::positive("budget", self.budget)
    }
}

/// What the loop reads of the experiment's configuration: the run seed, the
/// mission world and camera, its classes' palette, the mapper, the planner and the
/// retraining policy. The network and its training belong to the [`Learner`].
#[derive(Debug, Clone, Copy)]
pub struct LoopConfig<'a> {
    /// The one seed of the run (see [`seeds`](crate::seeds)).
    pub seed: u64,
    /// The loop's own section: from which weights each retraining starts.
    pub active_learning: &'a ActiveLearningConfig,
    /// Who labels the images, and how a person's labels come back.
    pub annotations: &'a AnnotationConfig,
    /// Where the world lies on the Earth: with it every mission also gets its flight
    /// plan files (see [`flight_plan`](crate::flight_plan)).
    pub geo: Option<&'a GeoReference>,
    /// Where the missions' images come from: the simulator or real flights.
    pub flights: &'a FlightsConfig,
    /// A resume's permission to train on a mission that a person labelled in part
    /// (`ipp run --resume DIR --partial-labels`); the journal records which pairs were
    /// left out. Not part of the configuration.
    pub partial_labels: bool,
    /// The mission world's size and resolution ([`world_extent`]), the camera (`sensor`,
    /// whose `frequency` paces the stream) and the off-palette share a person's labels
    /// may hold.
    pub simulator: &'a SimulatorConfig,
    /// The map each mission builds afresh, and whether the continuous sensor stream is
    /// mapped.
    pub mapper: &'a MapperConfig,
    /// The planner, its start and UAV, and the informed prior.
    pub planner: &'a PlannerConfig,
    /// The mission world's classes, in which the maps are drawn.
    pub palette: &'a Palette,
    /// The whole resolved configuration as `config.yaml` holds it: the journal
    /// keeps it, and a resume must find it unchanged.
    pub yaml: &'a str,
}

/// The mission world's rectangle in metres, origin top-left.
#[must_use]
pub fn world_extent(simulator: &SimulatorConfig) -> Rect {
    let [w, h] = simulator.world_range;
    Rect::new(0.0, 0.0, w as f64 * simulator.gsd, h as f64 * simulator.gsd)
}

/// Ends the run with [`AlError::Stopped`] once `stop` is set. Called only right
/// after a journal commit, so the resumed run repeats nothing and loses nothing.
fn stop_point(stop: &AtomicBool) -> Result<(), AlError> {
    if stop.load(Ordering::Relaxed) {
        Err(AlError::Stopped)
    } else {
        Ok(())
    }
}

/// Journals the mission into the run folder.
struct RunStore<'a> {
    dir: &'a RunDir,
    state: &'a mut RunState,
    progress: &'a Progress,
    stop: &'a AtomicBool,
}

impl RunStore<'_> {
    /// Adds the digest of `path`, just written, to the journal's next commit.
    fn record(&mut self, path: &Path) -> Result<(), AlError> {
        record_file(self.state, self.dir, path)
    }
}

/// Records the digest of the run folder's file `path` in `state` (see
/// [`RunState::files`]).
fn record_file(state: &mut RunState, dir: &RunDir, path: &Path) -> Result<(), AlError> {
    let relative = path.strip_prefix(dir.root()).unwrap_or(path);
    state.record_file(&relative.to_string_lossy(), path)
}

/// Makes the learner start from the run's own copy of the pretrained network: the
/// journaled one (checked on resume), or, in a run that has not journaled one yet, a
/// fresh copy. A journal from before the copy was kept has none, and its run goes on
/// from the learner's pretrained network as it did.
fn keep_pretrained(
    state: &mut RunState,
    dir: &RunDir,
    learner: &mut dyn Learner,
) -> Result<(), AlError> {
    let path = dir.pretrained_model();
    let relative = path.strip_prefix(dir.root()).unwrap_or(&path);
    if state.files.contains_key(&*relative.to_string_lossy()) {
        return learner.keep_pretrained(&path);
    }
    if state.pretrained.is_some() {
        return Ok(());
    }
    // A copy left by a run that crashed before journaling it is made again.
    match std::fs::remove_file(&path) {
        Err(e) if e.kind() != std::io::ErrorKind::NotFound => return Err(AlError::io(&path, e)),
        _ => {}
    }
    learner.keep_pretrained(&path)?;
    record_file(state, dir, &path)?;
    state.commit(&dir.state())
}

/// Records the digests of the checkpoint files of `mission` (an ensemble writes one
/// per member beside the first).
fn record_models(state: &mut RunState, dir: &RunDir, mission: usize) -> Result<(), AlError> {
    let model = dir.model(mission);
    let folder = model.parent().unwrap_or(dir.root());
    let stem = format!("mission_{mission:02}.");
    let entries = std::fs::read_dir(folder).map_err(|e| AlError::io(folder, e))?;
    for entry in entries {
        let entry = entry.map_err(|e| AlError::io(folder, e))?;
        let name = entry.file_name();
        let ours = name
            .to_str()
            .is_some_and(|n| n.starts_with(&stem) && n.ends_with(".safetensors"));
        if ours {
            record_file(state, dir, &entry.path())?;
        }
    }
    Ok(())
}

impl MissionStore for RunStore<'_> {
    fn store_pair(
        &mut self,
        index: usize,
        image: &RgbImage,
        label: Option<&GrayImage>,
    ) -> Result<(), AlError> {
        let (image_path, label_path) = self.dir.pair(index);
        write_png(&image_path, image).map_err(|e| AlError::io(&image_path, e))?;
        self.record(&image_path)?;
        if let Some(label) = label {
            write_png(&label_path, label).map_err(|e| AlError::io(&label_path, e))?;
            self.record(&label_path)?;
        }
        Ok(())
    }

    fn load_image(&self, index: usize) -> Result<RgbImage, AlError> {
        load_rgb(self.dir.pair(index).0)
    }

    fn store_stream(
        &mut self,
        mission: usize,
        index: usize,
        image: &RgbImage,
    ) -> Result<(), AlError> {
        let path = self.dir.stream(mission, index);
        write_png(&path, image).map_err(|e| AlError::io(&path, e))?;
        self.record(&path)
    }

    fn load_stream(&self, mission: usize, index: usize) -> Result<RgbImage, AlError> {
        load_rgb(self.dir.stream(mission, index))
    }

    fn commit(&mut self, log: &MissionLog) -> Result<(), AlError> {
        self.state.set_mission(log.clone());
        self.state.commit(&self.dir.state())?;
        stop_point(self.stop)
    }

    fn on_step(&mut self, log: &MissionLog) {
        self.progress.step(log);
    }
}

fn load_rgb(path: std::path::PathBuf) -> Result<RgbImage, AlError> {
    Ok(image::open(&path)
        .map_err(|cause| AlError::Image { path, cause })?
        .to_rgb8())
}

fn load_gray(path: std::path::PathBuf) -> Result<GrayImage, AlError> {
    Ok(image::open(&path)
        .map_err(|cause| AlError::Image { path, cause })?
        .to_luma8())
}

/// The stored label of pair `pair`; with `sparse` (the ignore class) only at its
/// labelled-pixel mask.
fn load_label(dir: &RunDir, pair: usize, sparse: Option<u8>) -> Result<GrayImage, AlError> {
    let label = load_gray(dir.pair(pair).1)?;
    Ok(match sparse {
        Some(ignore) => {
            let mask = sparse::read_mask(dir, pair, label.height(), label.width())?;
            ipp_world::keep_labelled(label, &mask, ignore)
        }
        None => label,
    })
}

/// Loads the stored pairs `0..n` but those in `unlabelled`; with `sparse` (the ignore
/// class) each label only at its labelled-pixel mask.
fn load_pairs(
    dir: &RunDir,
    n: usize,
    unlabelled: &std::collections::HashSet<usize>,
    sparse: Option<u8>,
) -> Result<Vec<crate::Pair>, AlError> {
    (0..n)
        .filter(|i| !unlabelled.contains(i))
        .map(|i| Ok((load_rgb(dir.pair(i).0)?, load_label(dir, i, sparse)?)))
        .collect()
}

/// The first key (dotted path, in document order) whose value differs between two
/// configurations, with its value in `then` and in `now`, each cut to a readable length.
fn first_difference(then: &str, now: &str) -> Option<(String, String, String)> {
    use serde_yaml_ng::Value;
    fn walk(path: &str, a: &Value, b: &Value) -> Option<(String, String, String)> {
        if a == b {
            return None;
        }
        if let (Value::Mapping(ma), Value::Mapping(mb)) = (a, b) {
            let keys = ma.keys().chain(mb.keys().filter(|k| !ma.contains_key(*k)));
            for key in keys {
                let name = key
                    .as_str()
                    .map_or_else(|| format!("{key:?}"), str::to_owned);
                let child = if path.is_empty() {
                    name
                } else {
                    format!("{path}.{name}")
                };
                let (va, vb) = (
                    ma.get(key).unwrap_or(&Value::Null),
                    mb.get(key).unwrap_or(&Value::Null),
                );
                if let Some(found) = walk(&child, va, vb) {
                    return Some(found);
                }
            }
            return None;
        }
        let show = |v: &Value| {
            let text = serde_yaml_ng::to_string(v)
                .unwrap_or_default()
                .trim()
                .replace('\n', " ");
            ipp_core::ConfigError::shorten(&text)
        };
        Some((path.to_owned(), show(a), show(b)))
    }
    let parse = |text: &str| serde_yaml_ng::from_str::<Value>(text).ok();
    walk("", &parse(then)?, &parse(now)?)
}

/// Runs (or, with [`OpenMode::Resume`], continues) the experiment in `dir`. Once
/// `stop` is set (a SIGTERM handler sets it when the cluster is about to kill the
/// job) the run ends with [`AlError::Stopped`] after its next journal commit.
pub fn run(
    cfg: &LoopConfig<'_>,
    dir: &RunDir,
    mode: OpenMode,
    sensor: &mut dyn Sensor,
    learner: &mut dyn Learner,
    progress: &Progress,
    stop: &AtomicBool,
) -> Result<RunState, AlError> {
    let yaml = cfg.yaml;
    let about_learner = learner.describe();
    let mut state = if mode == OpenMode::Resume {
        let state = RunState::load_unsealed(&dir.state())?;
        if state.config_yaml != yaml {
            let what = first_difference(&state.config_yaml, yaml).map_or_else(
                || "another configuration".to_owned(),
                |(key, then, now)| format!("{key} = {then}, where this resume has {now}"),
            );
            return Err(AlError::ResumeMismatch(format!(
                "{} was started with {what} (this resume: {} with its overrides)",
                dir.state().display(),
                dir.config().display()
            )));
        }
        state.check_budgets(cfg.active_learning.budget, &cfg.planner.uav_specifications)?;
        state.check_seal(&dir.state())?;
        state.verify_files(dir.root())?;
        state
    } else {
        write_atomic(&dir.config(), |w| w.write_all(yaml.as_bytes()))
            .map_err(|e| AlError::io(&dir.config(), e))?;
        let mut state = RunState::new(yaml.to_owned());
        state.commit(&dir.state())?;
        state
    };

    keep_pretrained(&mut state, dir, learner)?;
    // Sparse labels keep a label's other pixels as the class training skips.
    let sparse_ignore = if cfg.annotations.human.sparse_annotations {
        Some(learner.ignore_class().ok_or_else(|| {
            AlError::Learner(
                "annotations.human.sparse_annotations needs a learner with an ignore class for the unlabelled pixels"
                    .into(),
            )
        })?)
    } else {
        None
    };
    let timings = Timings::new(dir, learner.precision());
    if state.pretrained.is_none() {
        progress.message("evaluating the pretrained network");
        let started = Instant::now();
        let report = learner.evaluate(derive(cfg.seed, Stream::Evaluation, 0, 0))?;
        if report.is_some() {
            timings.evaluation(None, 0, started)?;
        }
        state.pretrained = Some(EvalRecord::pretrained(report));
        state.commit(&dir.state())?;
        write_run_outputs(dir, &state, cfg, &about_learner)?;
        stop_point(stop)?;
    }
    if let Some(last) = state.missions.iter().rev().find(|m| m.result.is_some()) {
        learner.load(&dir.model(last.mission))?;
    }

    let camera = Camera::new(&cfg.simulator.sensor)?;
    let world = world_extent(cfg.simulator);
    let mut planner_cfg = cfg.planner.clone();
    planner_cfg.seed = derive(cfg.seed, Stream::Planner, 0, 0);
    let start = planner_cfg.start_pose(&camera, &world)?;
    progress.missions(
        cfg.active_learning.num_missions,
        state.missions.iter().filter(|m| m.result.is_some()).count(),
    );

    for mission in 0..cfg.active_learning.num_missions {
        if state
            .missions
            .get(mission)
            .is_some_and(|m| m.result.is_some())
        {
            continue;
        }
        let first_pair = state.missions[..mission]
            .iter()
            .map(|m| m.steps.len())
            .sum();
        let mut log = state.missions.get(mission).cloned().unwrap_or(MissionLog {
            mission,
            steps: Vec::new(),
            flown: false,
            awaiting_labels: false,
            unlabelled: Vec::new(),
            pseudo_labels: Vec::new(),
            result: None,
        });
        if !log.flown {
            progress.start_mission(mission, cfg.active_learning.budget);
            // The flight's row counts the novelty bank and the informed prior too.
            let started = Instant::now();
            let mut planner = build_planner(&planner_cfg)?;
            let spec = MissionSpec {
                mission,
                start,
                budget: cfg.active_learning.budget,
                camera: &camera,
                uav: &cfg.planner.uav_specifications,
                world,
                run_seed: cfg.seed,
                first_pair,
                annotator: cfg.annotations.annotator,
                stream: cfg.mapper.map_continuous_sensor_stream.then_some(
                    crate::mission::SensorStream {
                        frequency: cfg.simulator.sensor.frequency,
                        spacing: cfg.mapper.stream_spacing,
                    },
                ),
            };
            let out = dir.mission(mission);
            let earlier = state.missions[..mission].to_vec();
            let mut store = RunStore {
                dir,
                state: &mut state,
                progress,
                stop,
            };
            // Like the prior, the bank is rebuilt in full on a resume: from the same
            // network and images, with the same seeds.
            let novelty = match cfg.planner.objective_fn {
                Objective::Uncertainty => None,
                Objective::Representation => {
                    let segmenter = learner.segmenter();
                    segmenter.set_features(true)?;
                    if first_pair > 0 {
                        progress.message(&format!(
                            "mission {mission}: novelty bank of {first_pair} labelled images"
                        ));
                    }
                    let images = (0..first_pair).map(|i| store.load_image(i));
                    let bank = feature_bank(segmenter, images, cfg.seed, mission)?;
                    Some(NoveltyMap::new(&cfg.planner.score_fn, bank, cfg.mapper)?)
                }
            };
            let mut maps = MissionMaps {
                terrain: TerrainMap::new(cfg.mapper)?,
                novelty,
            };
            if cfg.planner.informed_map_prior && mission > 0 {
                // Redone in full on a resume: the map is not journaled, the replay is
                // deterministic.
                let n = replay_prior(&spec, learner.segmenter(), &mut maps, &earlier, &store)?;
                progress.message(&format!(
                    "mission {mission}: informed prior from {n} earlier images"
                ));
                export_maps(&maps, &out, cfg.palette, "_prior")?;
            }
            let mut replayed = match cfg.flights.source {
                FlightSource::Simulator | FlightSource::Online => None,
                FlightSource::Replay => {
                    Some(real_flight(cfg, dir, &spec, planner.as_mut(), &maps)?)
                }
            };
            let poses = replayed.as_ref().map(ReplayedFlight::poses);
            let (sensor, route, spec): (&mut dyn Sensor, _, _) = match (&mut replayed, &poses) {
                (Some(flight), Some(poses)) => (
                    flight,
                    Route::Flown(poses),
                    MissionSpec {
                        start: poses[0],
                        ..spec
                    },
                ),
                _ => (&mut *sensor, Route::Planned(planner.as_mut()), spec),
            };
            let crew = Crew {
                sensor,
                segmenter: learner.segmenter(),
                route,
                store: &mut store,
            };
            fly(&spec, crew, &mut maps, &mut log)?;
            if sparse_ignore.is_some() {
                for path in
                    choose_labelled_pixels(cfg, dir, learner, &maps, &camera, &log, first_pair)?
                {
                    store.record(&path)?;
                }
            }
            if cfg.annotations.pseudo.use_pseudo_labels {
                let mut logs = earlier.clone();
                logs.push(log.clone());
                log.pseudo_labels =
                    pseudo_label(cfg, dir, learner, &maps, &spec, &logs, sparse_ignore)?;
                for record in &log.pseudo_labels {
                    store.record(&dir.root().join(&record.label))?;
                    store.record(&dir.root().join(&record.uncertainty))?;
                }
                progress.message(&format!(
                    "mission {mission}: pseudo labels for {} images ({} pixels)",
                    log.pseudo_labels.len(),
                    log.pseudo_labels.iter().map(|r| r.pixels).sum::<u64>()
                ));
            }
            timings.flight(mission, first_pair + log.steps.len(), started)?;
            let files = export_maps(&maps, &out, cfg.palette, "")?;
            write_poses(&out, &log)?;
            if let Some(geo) = cfg.geo {
                let poses: Vec<_> = log.steps.iter().map(|s| s.pose).collect();
                let speed = cfg.planner.uav_specifications.max_v;
                write_flight_plans(&out, "flight", &poses, geo, speed)?;
            }
            write_path_png(&files.semantic_png, &log, maps.terrain.grid(), &camera)?;
            log.flown = true;
            log.awaiting_labels = cfg.annotations.annotator == Annotator::Person;
            store.commit(&log)?;
        }
        if log.awaiting_labels {
            take_labels(cfg, dir, &mut state, &mut log, first_pair)?;
        }

        // Pairs a person left unlabelled (journaled with --partial-labels) are not trained on.
        let unlabelled: std::collections::HashSet<usize> = state.missions[..mission]
            .iter()
            .chain(std::iter::once(&log))
            .flat_map(|m| m.unlabelled.iter().copied())
            .collect();
        let collected = first_pair + log.steps.len();
        let pairs = load_pairs(dir, collected, &unlabelled, sparse_ignore)?;
        let labelled = pairs.len();
        progress.message(&format!(
            "mission {mission}: retraining on {labelled} labelled images"
        ));
        let new = log.labelled();
        if let Some(ignore) = learner.ignore_class() {
            let trainable = |(_, label): &crate::Pair| label.iter().any(|&c| c != ignore);
            if !pairs[labelled - new..].iter().any(trainable) {
                progress.warn(&format!(
                    "mission {mission}: its {new} labels hold no trainable pixel (all class {ignore}, which training ignores): this retraining learns nothing new"
                ));
            }
        }
        let (train_seed, eval_seed) = retraining_seeds(cfg.seed, mission);
        // The previous mission's network is journaled with its digest, which the resume
        // checked.
        let previous = mission.checked_sub(1).map(|m| dir.model(m));
        let start = cfg.active_learning.retrain_from.start(previous.as_deref());
        let (pseudo, pseudo_uncertainty) = load_pseudo_pairs(dir, &log)?;
        let data = crate::TrainingSet {
            labelled: &pairs,
            pseudo: &pseudo,
            pseudo_uncertainty: &pseudo_uncertainty,
        };
        let retrained = learner.retrain(data, train_seed, start)?;
        timings.retraining(mission, labelled, &retrained)?;
        learner.save(&dir.model(mission))?;
        record_models(&mut state, dir, mission)?;
        let started = Instant::now();
        let report = learner.evaluate(eval_seed)?;
        if report.is_some() {
            timings.evaluation(Some(mission), labelled, started)?;
        }
        progress.finish_mission(mission, labelled, &retrained, report.as_ref());
        let ignore = learner.ignore_class();
        let pixels = pairs
            .iter()
            .map(|(_, label)| sparse::labelled_pixels(label, ignore) as u64)
            .sum();
        log.result = Some(EvalRecord {
            labelled_images: labelled,
            labelled_pixels: Some(pixels),
            pseudo_images: pseudo.len(),
            pseudo_pixels: log.pseudo_labels.iter().map(|r| r.pixels).sum(),
            training: retrained.end,
            report,
        });
        state.set_mission(log);
        state.commit(&dir.state())?;
        write_run_outputs(dir, &state, cfg, &about_learner)?;
        if mission + 1 < cfg.active_learning.num_missions {
            stop_point(stop)?;
        }
    }
    progress.done();
    Ok(state)
}

/// Chooses the pixels a sparse labelling labels in each image of the flown mission
/// `log` (the pairs from `first_pair`), ranked by the network that flew or by the
/// mission's map; returns the mask files written.
fn choose_labelled_pixels(
    cfg: &LoopConfig<'_>,
    dir: &RunDir,
    learner: &mut dyn Learner,
    maps: &MissionMaps,
    camera: &Camera,
    log: &MissionLog,
    first_pair: usize,
) -> Result<Vec<std::path::PathBuf>, AlError> {
    let images = sparse::MissionImages {
        run_seed: cfg.seed,
        mission: log.mission,
        first_pair,
        count: log.steps.len(),
    };
    let human = &cfg.annotations.human;
    match human.uncertainty_source {
        UncertaintySource::Prediction => {
            let segmenter = learner.segmenter();
            sparse::choose_pixels(dir, &images, human, |step| {
                let image = load_rgb(dir.pair(first_pair + step).0)?;
                sparse::mission_prediction(segmenter, &images, step, &image)
            })
        }
        UncertaintySource::Map => sparse::choose_pixels(dir, &images, human, |step| {
            let footprint = camera.footprint(&log.steps[step].pose);
            let [w, h] = camera.resolution();
            let view = maps.terrain.render(&footprint, h, w)?;
            Ok((view.probabilities, view.uncertainty))
        }),
    }
}

/// Renders the pseudo labels of the images `annotations.pseudo` names among the flown
/// missions `logs` (the last one just flown under `spec`) from its map `maps`, or from
/// the prediction of the network that flew it; returns them for the journal.
fn pseudo_label(
    cfg: &LoopConfig<'_>,
    dir: &RunDir,
    learner: &mut dyn Learner,
    maps: &MissionMaps,
    spec: &MissionSpec<'_>,
    logs: &[MissionLog],
    sparse_ignore: Option<u8>,
) -> Result<Vec<PseudoRecord>, AlError> {
    let pseudo_cfg = &cfg.annotations.pseudo;
    let ignore = learner.ignore_class().ok_or_else(|| {
        AlError::Learner(
            "annotations.pseudo needs a learner with an ignore class for the pixels without a pseudo label"
                .into(),
        )
    })?;
    let aligned = pseudo_cfg.sparse_annotations
        && pseudo_cfg.sampling_method.name == ipp_annotate::SamplingMethod::DistributionAlignment;
    let class_frequencies = if aligned {
        human_class_frequencies(dir, logs, sparse_ignore, cfg.palette.len(), spec.mission)?
    } else {
        Vec::new()
    };
    let ctx = PseudoContext {
        run_seed: cfg.seed,
        mission: spec.mission,
        missions: cfg.active_learning.num_missions,
        ignore,
        class_frequencies,
    };
    let images = pseudo::pseudo_images(pseudo_cfg, stored_images(spec, logs)?);
    let camera = spec.camera;
    let [width, height] = camera.resolution();
    match pseudo_cfg.uncertainty_source {
        UncertaintySource::Map => {
            pseudo::render_pseudo_labels(dir, pseudo_cfg, &ctx, &images, |_, image| {
                let view = maps
                    .terrain
                    .render(&camera.footprint(&image.pose()), height, width)?;
                Ok((view.probabilities, view.uncertainty, view.known))
            })
        }
        UncertaintySource::Prediction => {
            let segmenter = learner.segmenter();
            pseudo::render_pseudo_labels(dir, pseudo_cfg, &ctx, &images, |i, image| {
                let rgb = load_rgb(pseudo::image_path(dir, image))?;
                segmenter.reseed(derive(cfg.seed, Stream::PseudoInference, spec.mission, i));
                let prediction = segmenter.segment(&rgb)?;
                let everywhere = ndarray::Array2::from_elem(prediction.uncertainty.dim(), true);
                Ok((prediction.probabilities, prediction.uncertainty, everywhere))
            })
        }
    }
}

/// Class frequencies of the human labels stored for the missions `logs` (their labelled
/// pixels only, under sparse labels): the prior a distribution alignment of pseudo
/// labels follows. An error while no label is stored (a person labels after the
/// mission, so mission 0 of a person's run has none).
fn human_class_frequencies(
    dir: &RunDir,
    logs: &[MissionLog],
    sparse_ignore: Option<u8>,
    classes: usize,
    mission: usize,
) -> Result<Vec<f64>, AlError> {
    let mut labels = Vec::new();
    for log in logs {
        for step in &log.steps {
            if log.unlabelled.contains(&step.pair) || !dir.pair(step.pair).1.is_file() {
                continue;
            }
            labels.push(load_label(dir, step.pair, sparse_ignore)?);
        }
    }
    let frequencies = pseudo::class_frequencies(&labels, classes);
    let labelled = |c: usize| Some(c as u8) != sparse_ignore && frequencies[c] > 0.0;
    if !(0..classes).any(labelled) {
        return Err(AlError::Mission {
            mission,
            reason: "annotations.pseudo.sampling_method distribution_alignment takes its class frequencies from the human labels, and none is stored yet (a person labels a mission's images after it)".into(),
        });
    }
    Ok(frequencies)
}

/// The pseudo-labelled pairs journaled with `log` and the uncertainty each was rendered
/// with, for its retraining.
fn load_pseudo_pairs(
    dir: &RunDir,
    log: &MissionLog,
) -> Result<(Vec<crate::Pair>, Vec<ndarray::Array2<f32>>), AlError> {
    log.pseudo_labels
        .iter()
        .map(|record| {
            let image = load_rgb(dir.root().join(&record.image))?;
            let label = load_gray(dir.root().join(&record.label))?;
            let path = dir.root().join(&record.uncertainty);
            let uncertainty: ndarray::Array2<f32> = ndarray_npy::read_npy(&path)
                .map_err(|e| AlError::io(&path, std::io::Error::other(e)))?;
            Ok(((image, label), uncertainty))
        })
        .collect::<Result<Vec<_>, AlError>>()
        .map(|loaded| loaded.into_iter().unzip())
}

/// The real flight of the mission `spec` from its `flight/` folder, or, while there is
/// none, its plan written on `maps` as they stand and [`AlError::AwaitingFlight`].
fn real_flight(
    cfg: &LoopConfig<'_>,
    dir: &RunDir,
    spec: &MissionSpec<'_>,
    planner: &mut dyn Planner,
    maps: &MissionMaps,
) -> Result<ReplayedFlight, AlError> {
    let folder = flights::flight_dir(dir, spec.mission);
    if has_flight(&folder) {
        return ReplayedFlight::open(&folder, spec.camera.clone(), cfg.geo)
            .map_err(|e| AlError::World(Box::new(e)));
    }
    let geo = cfg.geo.ok_or_else(|| AlError::Mission {
        mission: spec.mission,
        reason: "a real flight needs `geo` to write the plan a UAV flies".into(),
    })?;
    let poses = plan_open_loop(spec, planner, maps)?;
    let plan = flights::write_plan(
        dir,
        spec.mission,
        planner.kind(),
        &poses,
        geo,
        spec.uav.max_v,
    )?;
    Err(AlError::AwaitingFlight {
        mission: spec.mission,
        plan,
        flight: folder,
        run: dir.root().to_path_buf(),
    })
}

/// Takes a person's labels of the flown mission `log` back into the run (checked, then
/// stored as the run's label files and journaled), or, while there are none, hands its
/// images over and ends the run with [`AlError::AwaitingLabels`].
fn take_labels(
    cfg: &LoopConfig<'_>,
    dir: &RunDir,
    state: &mut RunState,
    log: &mut MissionLog,
    first_pair: usize,
) -> Result<(), AlError> {
    let pairs = first_pair..first_pair + log.steps.len();
    let taken = annotation::take_back(
        dir,
        log.mission,
        pairs.clone(),
        cfg.palette,
        cfg.annotations,
        cfg.simulator.max_off_palette_fraction,
        cfg.partial_labels,
    )?;
    let Some(taken) = taken else {
        let to_label =
            annotation::hand_over(dir, log.mission, pairs, cfg.palette, cfg.annotations)?;
        return Err(AlError::AwaitingLabels {
            mission: log.mission,
            images: log.steps.len(),
            to_label,
            labels: annotation::labels_dir(dir, log.mission),
            run: dir.root().to_path_buf(),
        });
    };
    for path in annotation::store_labels(dir, &taken)? {
        record_file(state, dir, &path)?;
    }
    log.awaiting_labels = false;
    log.unlabelled = taken.unlabelled;
    state.set_mission(log.clone());
    state.commit(&dir.state())
}

/// Writes the mission's maps into `dir`, each file name ending in `suffix`
/// (`semantic{suffix}.png`, ..., `representation{suffix}.npy`).
fn export_maps(
    maps: &MissionMaps,
    dir: &Path,
    palette: &Palette,
    suffix: &str,
) -> Result<MapFiles, AlError> {
    let files = maps.terrain.export_with_suffix(dir, palette, suffix)?;
    if let Some(n) = &maps.novelty {
        n.export(dir, suffix)?;
    }
    Ok(files)
}

/// Training and evaluation seeds of the retraining after `mission` in a run seeded
/// with `run_seed` (the retraining-noise study repeats mission 0's with other seeds).
pub fn retraining_seeds(run_seed: u64, mission: usize) -> (u64, u64) {
    (
        derive(run_seed, Stream::Training, mission, 0),
        derive(run_seed, Stream::Evaluation, mission + 1, 0),
    )
}
