//! The loop end to end without a network: the real camera, mapper and planners,
//! an oracle segmenter and a learner that only records what it was given. Runs
//! take well under a second, so every interruption point can be tried.
#![cfg(test)]

use image::{GrayImage, Luma, Rgb, RgbImage};
use ipp_al::mission::{Crew, MissionMaps, MissionSpec, MissionStore, Route, fly};
use ipp_al::{
    ActiveLearningConfig, AlError, AnnotationConfig, Annotator, Learner, LoopConfig, MissionLog,
    OpenMode, Pair, Progress, Retrained, RunDir, RunState, StartWeights, TrainingSet, experiment,
};
use ipp_core::{
    Camera, Capture, Palette, Pose, Prediction, SegmentError, Segmenter, Sensor, SensorError,
    TrainingEnd,
};
use ipp_map::{MapperConfig, TerrainMap};
use ipp_metrics::{Evaluator, SegmentationReport};
use ipp_plan::{PlannerConfig, PlannerKind, build_planner};
use ipp_world::{SimulatedCamera, SimulatorConfig, World};
use ndarray::{Array2, Array3};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

/// A 120 m world seen in 32 px images from 10 m (0.625 m/px, as the world), two
/// short missions of a planner that replans from the map.
const CONFIG: &str = "
simulator:
  name: synthetic
  gsd: 0.625
  world_range: [192, 192]
  sensor: { resolution: [32, 32], angle: [45, 45] }
mapper:
  map_boundary: [192, 192]
  ground_resolution: [0.625, 0.625]
  class_number: 7
planner:
  type: fixed-horizon
  altitude: 10.0
  starting_position: [11.0, 11.0, 10.0]
  lattice_step_size: 20.0
  max_iter: 4
active_learning:
  num_missions: 2
  budget: 40.0
";

/// [`CONFIG`] with the T-RO informed map prior and the continuous sensor stream on (at
/// 0.3 Hz and 2 m/s a hop of 20 m is 3 sensor periods, 2 stream images).
fn tro_config() -> String {
    CONFIG
        .replace("angle: [45, 45] }", "angle: [45, 45], frequency: 0.3 }")
        .replace(
            "  class_number: 7\n",
            "  class_number: 7\n  map_continuous_sensor_stream: true\n",
        )
        .replace(
            "  max_iter: 4\n",
            "  max_iter: 4\n  informed_map_prior: true\n",
        )
}

/// Red channel step between classes: the oracle segmenter reads the class back from it.
const RED_PER_CLASS: u8 = 36;

#[derive(serde::Deserialize)]
struct Sections {
    simulator: SimulatorConfig,
    mapper: MapperConfig,
    planner: PlannerConfig,
    active_learning: ActiveLearningConfig,
    #[serde(default)]
    annotations: AnnotationConfig,
    #[serde(default)]
    geo: Option<ipp_core::GeoReference>,
    #[serde(default)]
    flights: ipp_al::FlightsConfig,
}

struct Setup {
    cfg: Sections,
    world: Arc<World>,
}

fn setup() -> Setup {
    setup_with(CONFIG)
}

fn setup_with(config: &str) -> Setup {
    let cfg: Sections = serde_yaml_ng::from_str(config).unwrap();
    let [w, h] = cfg.simulator.world_range.map(|n| n as u32);
    let labels = GrayImage::from_fn(w, h, |x, y| Luma([((x / 16 + 2 * (y / 24)) % 7) as u8]));
    let rgb = RgbImage::from_fn(w, h, |x, y| {
        let class = labels.get_pixel(x, y).0[0];
        Rgb([class * RED_PER_CLASS, (x % 256) as u8, (y % 256) as u8])
    });
    let world = World::new(rgb, labels, cfg.simulator.gsd, Palette::potsdam()).unwrap();
    Setup {
        cfg,
        world: Arc::new(world),
    }
}

impl Setup {
    fn loop_config<'a>(&'a self, yaml: &'a str) -> LoopConfig<'a> {
        LoopConfig {
            seed: 5,
            active_learning: &self.cfg.active_learning,
            annotations: &self.cfg.annotations,
            geo: self.cfg.geo.as_ref(),
            flights: &self.cfg.flights,
            partial_labels: false,
            simulator: &self.cfg.simulator,
            mapper: &self.cfg.mapper,
            planner: &self.cfg.planner,
            palette: self.world.palette(),
            yaml,
        }
    }

    /// The simulated camera, failing from capture number `crash_at` on (a crash).
    fn sensor(&self, crash_at: Option<usize>) -> CrashingSensor {
        CrashingSensor {
            camera: SimulatedCamera::new(self.world.clone(), &self.cfg.simulator.sensor).unwrap(),
            captures: 0,
            crash_at,
        }
    }

    fn run(
        &self,
        root: &Path,
        mode: OpenMode,
        yaml: &str,
        sensor: &mut CrashingSensor,
        learner: &mut RecordingLearner,
    ) -> Result<RunState, AlError> {
        self.run_until(root, mode, yaml, sensor, learner, &AtomicBool::new(false))
    }

    /// [`Setup::run`] that stops once `stop` is set.
    fn run_until(
        &self,
        root: &Path,
        mode: OpenMode,
        yaml: &str,
        sensor: &mut CrashingSensor,
        learner: &mut RecordingLearner,
        stop: &AtomicBool,
    ) -> Result<RunState, AlError> {
        let dir = RunDir::open(root, mode)?;
        experiment::run(
            &self.loop_config(yaml),
            &dir,
            mode,
            sensor,
            learner,
            &Progress::new(true),
            stop,
        )
    }
}

struct CrashingSensor {
    camera: SimulatedCamera,
    captures: usize,
    crash_at: Option<usize>,
}

impl Sensor for CrashingSensor {
    fn capture(&mut self, pose: &Pose) -> Result<Capture, SensorError> {
        if self.crash_at == Some(self.captures) {
            return Err(SensorError::Device("simulated crash".into()));
        }
        self.captures += 1;
        self.camera.capture(pose)
    }

    fn label(&mut self, pose: &Pose) -> Result<Option<GrayImage>, SensorError> {
        self.camera.label(pose)
    }
}

/// The class the world painted into a pixel's red channel.
fn class_of(pixel: &Rgb<u8>) -> usize {
    (f32::from(pixel.0[0]) / f32::from(RED_PER_CLASS))
        .round()
        .min(6.0) as usize
}

/// Predicts the painted class with certainty and the same uncertainty everywhere.
#[derive(Default)]
struct OracleSegmenter;

impl Segmenter for OracleSegmenter {
    fn num_classes(&self) -> usize {
        7
    }

    fn segment(&mut self, image: &RgbImage) -> Result<Prediction, SegmentError> {
        let (w, h) = (image.width() as usize, image.height() as usize);
        let probabilities = Array3::from_shape_fn((7, h, w), |(k, y, x)| {
            f32::from(u8::from(class_of(image.get_pixel(x as u32, y as u32)) == k))
        });
        Ok(Prediction::new(probabilities, Array2::from_elem((h, w), 0.1)).unwrap())
    }
}

/// Records every labelled set it is retrained on; its test accuracy is a function
/// of the size of the set behind its weights, which `save`/`load` persist.
#[derive(Default)]
struct RecordingLearner {
    segmenter: OracleSegmenter,
    retrainings: Vec<Vec<Pair>>,
    /// The pseudo-labelled pairs of every retraining.
    pseudo: Vec<Vec<Pair>>,
    /// Labelled images behind the current weights (0: the pretrained ones).
    trained_on: usize,
    /// `trained_on` of every checkpoint loaded.
    loaded: Vec<usize>,
    /// The saved network each retraining started from (`None`: the pretrained one).
    starts: Vec<Option<PathBuf>>,
    /// Retraining number at which it fails (a crash).
    crash_at: Option<usize>,
    /// A survey's learner: no test set, so nothing is scored.
    without_test_set: bool,
    /// The copy of the pretrained network it was told to start from, and the
    /// `trained_on` it read there.
    kept_pretrained: Option<(PathBuf, usize)>,
}

impl RecordingLearner {
    fn crashing_at(retraining: usize) -> Self {
        Self {
            crash_at: Some(retraining),
            ..Self::default()
        }
    }
}

/// Test accuracy after training on `n` labelled images: `min(n, 50) / 50`.
fn accuracy_after(n: usize) -> f64 {
    n.min(50) as f64 / 50.0
}

impl Learner for RecordingLearner {
    fn segmenter(&mut self) -> &mut dyn Segmenter {
        &mut self.segmenter
    }

    fn retrain(
        &mut self,
        data: TrainingSet<'_>,
        _seed: u64,
        start: StartWeights<'_>,
    ) -> Result<Retrained, AlError> {
        if self.crash_at == Some(self.retrainings.len()) {
            return Err(AlError::Learner("simulated crash".into()));
        }
        self.starts.push(match start {
            StartWeights::Pretrained => None,
            StartWeights::Saved(path) => Some(path.to_path_buf()),
        });
        let pairs = data.labelled;
        assert_eq!(data.pseudo_uncertainty.len(), data.pseudo.len());
        self.pseudo.push(data.pseudo.to_vec());
        self.retrainings.push(pairs.to_vec());
        self.trained_on = pairs.len();
        Ok(Retrained {
            end: TrainingEnd {
                best_epoch: pairs.len() % 3,
                epochs_run: 3,
                stopped_on_plateau: pairs.len().is_multiple_of(2),
            },
            ..Retrained::default()
        })
    }

    fn evaluate(&mut self, _seed: u64) -> Result<Option<SegmentationReport>, AlError> {
        if self.without_test_set {
            return Ok(None);
        }
        // 50 pixels of class 1, the first `trained_on` of them predicted right and the
        // others as class 2 (class 0 is the ignore class).
        let probs = Array3::from_shape_fn((3, 1, 50), |(k, _, x)| {
            let predicted = if x < self.trained_on { 1 } else { 2 };
            f32::from(u8::from(k == predicted))
        });
        let mut eval = Evaluator::new(3)?;
        eval.add(probs.view(), Array2::from_elem((1, 50), 1u8).view())?;
        Ok(Some(eval.report(None)?))
    }

    fn keep_pretrained(&mut self, path: &Path) -> Result<(), AlError> {
        if !path.exists() {
            self.save(path)?;
        }
        let text = std::fs::read_to_string(path).map_err(|e| AlError::io(path, e))?;
        self.trained_on = text.parse().unwrap();
        self.kept_pretrained = Some((path.to_path_buf(), self.trained_on));
        Ok(())
    }

    fn save(&self, path: &Path) -> Result<(), AlError> {
        let parent = path.parent().unwrap();
        std::fs::create_dir_all(parent).map_err(|e| AlError::io(parent, e))?;
        std::fs::write(path, self.trained_on.to_string()).map_err(|e| AlError::io(path, e))
    }

    fn load(&mut self, path: &Path) -> Result<(), AlError> {
        let text = std::fs::read_to_string(path).map_err(|e| AlError::io(path, e))?;
        self.trained_on = text.parse().unwrap();
        self.loaded.push(self.trained_on);
        Ok(())
    }

    fn describe(&self) -> String {
        "an oracle that records its retrainings".into()
    }

    fn ignore_class(&self) -> Option<u8> {
        Some(0)
    }

    fn precision(&self) -> String {
        "none".into()
    }
}

/// Each label is its own image's: the class painted into the image agrees with it
/// on most pixels (area-averaged pixels on a class edge blend two red values).
fn assert_pairs_match(pairs: &[Pair]) {
    for (i, (image, label)) in pairs.iter().enumerate() {
        assert_eq!(image.dimensions(), label.dimensions());
        let agree = image
            .enumerate_pixels()
            .filter(|(x, y, p)| class_of(p) == usize::from(label.get_pixel(*x, *y).0[0]))
            .count();
        assert!(
            4 * agree >= 3 * label.len(),
            "pair {i}: {agree} of {} pixels agree",
            label.len()
        );
    }
}

fn collected_images(root: &Path) -> usize {
    std::fs::read_dir(root.join("training_set/image"))
        .unwrap()
        .count()
}

fn read(path: &Path) -> String {
    std::fs::read_to_string(path).unwrap()
}

#[test]
fn a_run_flies_every_mission_retrains_on_everything_collected_and_journals_it() {
    let setup = setup();
    let tmp = tempfile::tempdir().unwrap();
    let root = tmp.path().join("run");
    let mut learner = RecordingLearner::default();
    let state = setup
        .run(
            &root,
            OpenMode::New,
            CONFIG,
            &mut setup.sensor(None),
            &mut learner,
        )
        .unwrap();

    assert_eq!(state.missions.len(), 2);
    assert_eq!(
        state
            .pretrained
            .as_ref()
            .unwrap()
            .report
            .as_ref()
            .unwrap()
            .accuracy,
        0.0
    );
    let mut collected = 0;
    for (m, log) in state.missions.iter().enumerate() {
        assert!(log.flown && log.steps.len() >= 2, "mission {m}: {log:?}");
        let pairs: Vec<usize> = log.steps.iter().map(|s| s.pair).collect();
        assert_eq!(
            pairs,
            (collected..collected + log.steps.len()).collect::<Vec<_>>()
        );
        collected += log.steps.len();
        let result = log.result.as_ref().unwrap();
        assert_eq!(
            result.labelled_images, collected,
            "everything collected so far"
        );
        let accuracy = result.report.as_ref().unwrap().accuracy;
        assert!(
            (accuracy - accuracy_after(collected)).abs() < 1e-12,
            "{accuracy} after {collected}"
        );
        assert_eq!(learner.retrainings[m].len(), collected);
        assert!(
            log.steps
                .windows(2)
                .all(|s| s[1].budget_left < s[0].budget_left)
        );
    }
    assert_eq!(state.labelled(), collected);
    assert_eq!(collected_images(&root), collected);
    // The last retraining saw exactly the stored pairs, in order, each label its image's.
    let last = learner.retrainings.last().unwrap();
    assert_pairs_match(last);
    let dir = RunDir::open(&root, OpenMode::Resume).unwrap();
    for (i, (image, label)) in last.iter().enumerate() {
        let (ip, lp) = dir.pair(i);
        assert_eq!(&image::open(ip).unwrap().to_rgb8(), image);
        assert_eq!(&image::open(lp).unwrap().to_luma8(), label);
    }

    assert_eq!(RunState::load(&dir.state()).unwrap(), state);
    assert_eq!(read(&dir.config()), CONFIG);
    assert_eq!(read(&dir.model(1)), collected.to_string());
    let csv = read(&dir.file("metrics.csv"));
    assert_eq!(csv.lines().count(), 1 + 3, "{csv}");
    assert!(
        csv.lines().nth(1).unwrap().starts_with("pretrained,0,"),
        "{csv}"
    );
    let summary = read(&dir.file("summary.md"));
    assert!(
        summary.contains("an oracle that records its retrainings")
            && summary.contains("Planner `fixed-horizon`, seed 5, 2 missions"),
        "{summary}"
    );
    for m in 0..2 {
        for file in ["path.png", "semantic.png", "poses.csv", "poses.npy"] {
            assert!(dir.mission(m).join(file).is_file(), "mission {m}: {file}");
        }
    }
    assert!(dir.file("learning_curve.png").is_file());
}

#[test]
fn a_run_without_a_test_set_journals_its_trainings_unscored() {
    let setup = setup();
    let tmp = tempfile::tempdir().unwrap();
    let root = tmp.path().join("run");
    let mut learner = RecordingLearner {
        without_test_set: true,
        ..RecordingLearner::default()
    };
    let state = setup
        .run(
            &root,
            OpenMode::New,
            CONFIG,
            &mut setup.sensor(None),
            &mut learner,
        )
        .unwrap();
    assert_eq!(state.pretrained.as_ref().unwrap().report, None);
    let mut collected = 0;
    for log in &state.missions {
        collected += log.steps.len();
        let result = log.result.as_ref().unwrap();
        assert_eq!((result.labelled_images, &result.report), (collected, &None));
        assert_eq!(result.training.epochs_run, 3);
    }
    assert_eq!(learner.retrainings.len(), 2);
    let dir = RunDir::open(&root, OpenMode::Resume).unwrap();
    // Nothing scored: no curve, no evaluation time, and the files say so.
    assert!(!dir.file("learning_curve.png").exists());
    assert_eq!(read(&dir.file("metrics.csv")).lines().count(), 1);
    let json: serde_json::Value = serde_json::from_str(&read(&dir.file("metrics.json"))).unwrap();
    let rows = json.as_array().unwrap();
    assert_eq!(rows.len(), 3);
    assert!(rows.iter().all(|r| r["report"].is_null()), "{json}");
    assert_eq!(rows[2]["labelled_images"], collected);
    let timings = read(&dir.file("timings.csv"));
    assert!(!timings.contains("evaluation"), "{timings}");
    let summary = read(&dir.file("summary.md"));
    assert!(
        summary.contains("No test set") && !summary.contains("learning_curve.png"),
        "{summary}"
    );
    assert!(
        summary.contains(&format!("| mission 1 | {collected} | not evaluated |")),
        "{summary}"
    );
    // The journal of such a run resumes like any other.
    assert_eq!(RunState::load(&dir.state()).unwrap(), state);
    drop(dir);
    let resumed = setup
        .run(
            &root,
            OpenMode::Resume,
            CONFIG,
            &mut setup.sensor(None),
            &mut learner,
        )
        .unwrap();
    assert_eq!(resumed, state);
    assert_eq!(learner.retrainings.len(), 2, "nothing retrained again");
}

#[test]
fn sparse_labels_train_only_the_chosen_pixels_and_resume_to_the_same_masks() {
    sparse_labels_from("prediction");
}

#[test]
fn sparse_labels_ranked_by_the_map_train_only_the_chosen_pixels_and_resume() {
    sparse_labels_from("map");
}

/// A sparse-label run whose pixels are ranked by `source`, checked against its labels
/// and against a run crashed in its first retraining and resumed.
fn sparse_labels_from(source: &str) {
    let config = format!(
        "{CONFIG}annotations:\n  human:\n    sparse_annotations: true\n    pixels_per_image: 20\n    uncertainty_source: {source}\n    sampling_method: {{name: region_impurity_random, pixel_share: 0.1}}\n"
    );
    let twins = run_and_resume_after_a_crash(&config);
    let (root, state, learner) = (&twins.root, &twins.state, &twins.learner);
    let dir = RunDir::open(root, OpenMode::Resume).unwrap();
    let collected = state.labelled();
    // Every label is kept whole on disk; training sees it only at its 20 chosen pixels,
    // which lie among the 10 % most impure (on a class edge: the oracle segmenter's
    // classes are the image's).
    let last = learner.retrainings.last().unwrap();
    assert_eq!(last.len(), collected);
    for (pair, (_, trained)) in last.iter().enumerate() {
        let mask = ipp_al::sparse::read_mask(&dir, pair, 32, 32).unwrap();
        assert_eq!(mask.iter().filter(|&&m| m).count(), 20, "pair {pair}");
        let (_, label_path) = dir.pair(pair);
        let whole = image::open(&label_path).unwrap().to_luma8();
        for (x, y, p) in trained.enumerate_pixels() {
            let chosen = mask[[y as usize, x as usize]];
            assert_eq!(
                p.0[0],
                if chosen {
                    whole.get_pixel(x, y).0[0]
                } else {
                    0
                }
            );
        }
        let key = format!("training_set/anno_mask/gt_mask_{pair:05}.npy");
        assert!(state.files.contains_key(&key), "{key} journaled");
    }
    let pixels = state.missions[1].result.as_ref().unwrap().labelled_pixels;
    let trained_pixels: usize = last
        .iter()
        .map(|(_, l)| l.iter().filter(|&&c| c != 0).count())
        .sum();
    assert_eq!(pixels, Some(trained_pixels as u64));
    assert!(trained_pixels <= 20 * collected);
    let csv = read(&dir.file("metrics.csv"));
    assert!(
        csv.lines()
            .next()
            .unwrap()
            .starts_with("mission,labelled_images,labelled_pixels,")
    );
    drop(dir);

    // The run crashed in its first retraining and resumed: the same masks, the same run.
    assert_eq!(&twins.resumed, state);
    for pair in 0..collected {
        let name = format!("training_set/anno_mask/gt_mask_{pair:05}.npy");
        assert_eq!(
            std::fs::read(root.join(&name)).unwrap(),
            std::fs::read(twins.crashed_root.join(&name)).unwrap(),
            "{name}"
        );
    }
}

/// A run of `config` from scratch, and the same run crashed in its first retraining and
/// resumed.
struct Twins {
    _tmp: tempfile::TempDir,
    root: PathBuf,
    state: RunState,
    learner: RecordingLearner,
    crashed_root: PathBuf,
    resumed: RunState,
    resumed_learner: RecordingLearner,
}

fn run_and_resume_after_a_crash(config: &str) -> Twins {
    let setup = setup_with(config);
    let tmp = tempfile::tempdir().unwrap();
    let run = |root: &Path, mode, learner: &mut RecordingLearner| {
        setup.run(root, mode, config, &mut setup.sensor(None), learner)
    };
    let root = tmp.path().join("run");
    let mut learner = RecordingLearner::default();
    let state = run(&root, OpenMode::New, &mut learner).unwrap();
    let crashed_root = tmp.path().join("crashed");
    run(
        &crashed_root,
        OpenMode::New,
        &mut RecordingLearner::crashing_at(0),
    )
    .unwrap_err();
    let mut resumed_learner = RecordingLearner::default();
    let resumed = run(&crashed_root, OpenMode::Resume, &mut resumed_learner).unwrap();
    Twins {
        _tmp: tmp,
        root,
        state,
        learner,
        crashed_root,
        resumed,
        resumed_learner,
    }
}

/// Pseudo labels from the map: after each mission, every mission's stream images so far
/// get the map's most probable class at the pixels drawn from their least uncertain half,
/// rebuilt for each retraining, trained on beside the human labels and counted in the
/// records; a crash in the first retraining resumes to the same labels and journal.
#[test]
fn pseudo_labels_from_the_map_cover_every_missions_stream_and_resume() {
    let config = format!(
        "{}annotations:\n  pseudo:\n    use_pseudo_labels: true\n    min_pixels_per_image: 10\n    max_pixels_per_image: 30\n    sampling_method: {{name: uncertainty_random, pixel_share: 0.5}}\n",
        tro_config()
    );
    let twins = run_and_resume_after_a_crash(&config);
    let (state, learner) = (&twins.state, &twins.learner);
    let stream: Vec<usize> = state
        .missions
        .iter()
        .map(|m| m.steps.iter().map(|s| s.stream).sum())
        .collect();
    assert!(stream.iter().all(|&n| n > 0), "{stream:?}");
    // Retraining m trains on the stream images of missions 0..=m (the informed prior
    // put mission 0's into mission 1's map), 10 pixels each after mission 0 and 30
    // after mission 1 (the schedule's two ends).
    assert_eq!(learner.pseudo.len(), 2);
    for (mission, pseudo) in learner.pseudo.iter().enumerate() {
        let images: usize = stream[..=mission].iter().sum();
        assert_eq!(pseudo.len(), images, "retraining {mission}");
        let per_image = [10, 30][mission];
        let mut agree = 0;
        let mut labelled = 0;
        for (image, label) in pseudo {
            let pixels: Vec<_> = label
                .enumerate_pixels()
                .filter(|(_, _, p)| p.0[0] != 0)
                .collect();
            assert_eq!(pixels.len(), per_image);
            labelled += pixels.len();
            // The map fused the oracle's classes, so its argmax is the painted class
            // but at class edges that a stream pose's fractional offset shifts by a cell.
            agree += pixels
                .iter()
                .filter(|(x, y, p)| usize::from(p.0[0]) == class_of(image.get_pixel(*x, *y)))
                .count();
        }
        assert!(agree * 10 >= labelled * 9, "{agree} of {labelled}");
        let record = &state.missions[mission];
        let result = record.result.as_ref().unwrap();
        assert_eq!(result.pseudo_images, images);
        assert_eq!(result.pseudo_pixels, (images * per_image) as u64);
        assert_eq!(record.pseudo_labels.len(), images);
        for r in &record.pseudo_labels {
            assert!(r.label.starts_with(&format!(
                "missions/mission_{mission:02}/pseudo_labels/stream_"
            )));
            assert!(state.files.contains_key(&r.label), "{} journaled", r.label);
            assert!(
                state.files.contains_key(&r.uncertainty),
                "{} journaled",
                r.uncertainty
            );
        }
    }
    // Human labels are whole images, as without pseudo labels.
    assert_eq!(learner.retrainings.last().unwrap().len(), state.labelled());
    let csv = read(&twins.root.join("metrics.csv"));
    assert!(
        csv.lines()
            .next()
            .unwrap()
            .contains(",loss,pseudo_images,pseudo_pixels"),
        "{csv}"
    );
    // Crashed in its first retraining and resumed: the same labels, the same run.
    assert_eq!(&twins.resumed, state);
    assert_eq!(twins.resumed_learner.pseudo, learner.pseudo);
}

/// Labels the images that mission `mission` of the run in `root` handed over, as a person
/// with CVAT would: the world's labels in the palette's colours under
/// `labels/SegmentationClass/`, with the hand-over's `labelmap.txt`. `skip` images are
/// left unlabelled.
fn label_like_cvat(setup: &Setup, root: &Path, mission: usize, skip: usize) {
    let state = RunState::load(&root.join("state.json")).unwrap();
    let log = &state.missions[mission];
    let mission_dir = root.join(format!("missions/mission_{mission:02}"));
    let labels = mission_dir.join("labels");
    std::fs::create_dir_all(labels.join("SegmentationClass")).unwrap();
    std::fs::copy(
        mission_dir.join("to_label/labelmap.txt"),
        labels.join("labelmap.txt"),
    )
    .unwrap();
    let mut oracle = setup.sensor(None);
    for step in &log.steps[skip..] {
        let handed = mission_dir.join(format!("to_label/images/rgb_{:05}.png", step.pair));
        assert!(handed.is_file(), "{} handed over", handed.display());
        let classes = oracle.label(&step.pose).unwrap().unwrap();
        let colours = Palette::potsdam().encode(&classes).unwrap();
        colours
            .save(labels.join(format!("SegmentationClass/rgb_{:05}.png", step.pair)))
            .unwrap();
    }
}

/// Flies the plan that mission `mission` of the run in `root` wrote, as a UAV would: to
/// each waypoint's WGS-84 position (its altitude above home), a camera of twice the
/// sensor's resolution there (the world rendered at the pose, each pixel doubled), the
/// images and a `poses.csv` of latitude, longitude and altitude into `flight/`.
fn fly_like_a_uav(setup: &Setup, root: &Path, mission: usize, plan: &str) -> Vec<Pose> {
    let geo = setup.cfg.geo.unwrap();
    let mission_dir = root.join(format!("missions/mission_{mission:02}"));
    let plan: serde_json::Value = serde_json::from_str(&read(&mission_dir.join(plan))).unwrap();
    let home = plan["mission"]["plannedHomePosition"][2].as_f64().unwrap();
    let flight = mission_dir.join("flight");
    std::fs::create_dir_all(&flight).unwrap();
    let mut camera = setup.sensor(None);
    let mut csv = String::from("image,lat,lon,alt\n");
    let mut poses = Vec::new();
    let waypoints = plan["mission"]["items"].as_array().unwrap().iter();
    for (i, item) in waypoints.filter(|item| item["command"] == 16).enumerate() {
        let p = |k: usize| item["params"][k].as_f64().unwrap();
        let (lat, lon, alt) = (p(4), p(5), home + p(6));
        let pose = geo.to_world(lat, lon, alt);
        let image = camera.capture(&pose).unwrap().image;
        let (w, h) = image.dimensions();
        let big =
            image::imageops::resize(&image, 2 * w, 2 * h, image::imageops::FilterType::Nearest);
        let name = format!("IMG_{i:04}.png");
        big.save(flight.join(&name)).unwrap();
        csv += &format!("{name},{lat},{lon},{alt}\n");
        poses.push(pose);
    }
    std::fs::write(flight.join("poses.csv"), csv).unwrap();
    poses
}

#[test]
fn real_flights_replayed_and_labelled_by_hand_end_as_the_simulated_run() {
    let lawnmower = CONFIG.replace("type: fixed-horizon", "type: lawnmower");
    let simulated_setup = setup_with(&lawnmower);
    let tmp = tempfile::tempdir().unwrap();
    let simulated = simulated_setup
        .run(
            &tmp.path().join("simulated"),
            OpenMode::New,
            &lawnmower,
            &mut simulated_setup.sensor(None),
            &mut RecordingLearner::default(),
        )
        .unwrap();

    let config = format!(
        "{lawnmower}geo:\n  origin: [50.7, 7.1, 60.0]\n  heading_deg: 10.0\nflights:\n  source: replay\nannotations:\n  annotator: person\n  format: cvat\n"
    );
    let setup = setup_with(&config);
    let root = tmp.path().join("survey");
    let run = |mode| {
        setup.run(
            &root,
            mode,
            &config,
            &mut setup.sensor(None),
            &mut RecordingLearner::default(),
        )
    };
    for mission in 0..2 {
        let mode = if mission == 0 {
            OpenMode::New
        } else {
            OpenMode::Resume
        };
        match run(mode) {
            Err(AlError::AwaitingFlight {
                mission: m, plan, ..
            }) => {
                assert_eq!(m, mission);
                assert!(
                    plan.ends_with("plan.plan"),
                    "the lawnmower's own plan: {plan:?}"
                );
            }
            other => panic!("mission {mission}: expected to wait for the flight, got {other:?}"),
        }
        let flown = fly_like_a_uav(&setup, &root, mission, "plan.plan");
        let planned = &simulated.missions[mission].steps;
        assert_eq!(flown.len(), planned.len(), "mission {mission}");
        for (f, p) in flown.iter().zip(planned) {
            assert!(
                f.distance(&p.pose) < 0.01,
                "mission {mission}: {f} against {}",
                p.pose
            );
        }
        assert!(matches!(
            run(OpenMode::Resume),
            Err(AlError::AwaitingLabels { .. })
        ));
        label_like_cvat(&setup, &root, mission, 0);
    }
    let survey = run(OpenMode::Resume).unwrap();
    for (m, (s, o)) in survey.missions.iter().zip(&simulated.missions).enumerate() {
        assert_eq!(s.result, o.result, "mission {m}");
        // The replayed images fill the map as the simulator's did.
        let map = |run: &Path| {
            image::open(run.join(format!("missions/mission_{m:02}/semantic.png")))
                .unwrap()
                .to_rgb8()
        };
        let (a, b) = (map(&root), map(&tmp.path().join("simulated")));
        let same = a.pixels().zip(b.pixels()).filter(|(x, y)| x == y).count();
        assert!(
            same * 100 >= 99 * a.len() / 3,
            "mission {m}: {same} of {} pixels agree",
            a.len() / 3
        );
    }
}

/// Runs (or resumes) the run in `root` with a scripted vehicle in the loop: a thread that
/// answers every `next` line with the image the simulated camera takes there, saved to
/// `images`, and its pose. Returns the run's result and the vehicle's `done` count.
fn run_with_a_vehicle(
    setup: &Setup,
    root: &Path,
    mode: OpenMode,
    config: &str,
    images: &Path,
) -> (Result<RunState, AlError>, usize) {
    use std::io::{BufRead, BufReader, Write};
    let (from_vehicle, to_loop) = std::io::pipe().unwrap();
    let (from_loop, to_vehicle) = std::io::pipe().unwrap();
    let mut camera = setup.sensor(None);
    let images = images.to_path_buf();
    let vehicle = std::thread::spawn(move || {
        let mut to_loop = to_loop;
        let mut done = 0;
        for (i, line) in BufReader::new(from_loop).lines().enumerate() {
            let message: serde_json::Value = serde_json::from_str(&line.unwrap()).unwrap();
            if message["done"] == true {
                done += 1;
                continue;
            }
            let at = |k: &str| message["next"][k].as_f64().unwrap();
            let pose = Pose::new(at("x"), at("y"), at("z"));
            let path = images.join(format!("{}-{i}.png", done));
            camera.capture(&pose).unwrap().image.save(&path).unwrap();
            let taken = serde_json::json!({"image": path, "x": pose.x, "y": pose.y, "z": pose.z, "time": i});
            writeln!(to_loop, "{taken}").unwrap();
        }
        done
    });
    let geo = setup.cfg.geo;
    let mut online = ipp_world::OnlineVehicle::new(
        BufReader::new(from_vehicle),
        to_vehicle,
        Camera::new(&setup.cfg.simulator.sensor).unwrap(),
        geo,
    );
    let dir = RunDir::open(root, mode).unwrap();
    let result = experiment::run(
        &setup.loop_config(config),
        &dir,
        mode,
        &mut online,
        &mut RecordingLearner::default(),
        &Progress::new(true),
        &AtomicBool::new(false),
    );
    drop(online);
    (result, vehicle.join().unwrap())
}

#[test]
fn an_adaptive_planner_flies_closed_loop_with_a_vehicle_in_the_loop() {
    let oracle_setup = setup();
    let tmp = tempfile::tempdir().unwrap();
    let simulated = oracle_setup
        .run(
            &tmp.path().join("simulated"),
            OpenMode::New,
            CONFIG,
            &mut oracle_setup.sensor(None),
            &mut RecordingLearner::default(),
        )
        .unwrap();
    let config = format!(
        "{CONFIG}flights:\n  source: online\nannotations:\n  annotator: person\n  format: cvat\n"
    );
    let setup = setup_with(&config);
    let root = tmp.path().join("online");
    let images = tmp.path().join("vehicle");
    std::fs::create_dir_all(&images).unwrap();
    for mission in 0..2 {
        let mode = if mission == 0 {
            OpenMode::New
        } else {
            OpenMode::Resume
        };
        let (result, done) = run_with_a_vehicle(&setup, &root, mode, &config, &images);
        assert!(
            matches!(result, Err(AlError::AwaitingLabels { .. })),
            "{result:?}"
        );
        assert_eq!(done, 1, "the vehicle is told the mission is over");
        let flown = RunState::load(&root.join("state.json")).unwrap();
        assert_eq!(
            flown.missions[mission].steps,
            simulated.missions[mission].steps
        );
        label_like_cvat(&setup, &root, mission, 0);
    }
    let (result, done) = run_with_a_vehicle(&setup, &root, OpenMode::Resume, &config, &images);
    let online = result.unwrap();
    assert_eq!(done, 0, "nothing left to fly");
    for (m, (a, b)) in online.missions.iter().zip(&simulated.missions).enumerate() {
        assert_eq!(a.result, b.result, "mission {m}");
    }
}

#[test]
fn a_partial_labelling_is_trained_on_only_when_the_resume_allows_it() {
    let config = format!("{CONFIG}annotations:\n  annotator: person\n  format: cvat\n");
    let setup = setup_with(&config);
    let tmp = tempfile::tempdir().unwrap();
    let root = tmp.path().join("run");
    let run = |partial_labels: bool, learner: &mut RecordingLearner| {
        let dir = RunDir::open(&root, OpenMode::Resume)?;
        experiment::run(
            &LoopConfig {
                partial_labels,
                ..setup.loop_config(&config)
            },
            &dir,
            OpenMode::Resume,
            &mut setup.sensor(None),
            learner,
            &Progress::new(true),
            &AtomicBool::new(false),
        )
    };
    let first = setup.run(
        &root,
        OpenMode::New,
        &config,
        &mut setup.sensor(None),
        &mut RecordingLearner::default(),
    );
    assert!(matches!(first, Err(AlError::AwaitingLabels { .. })));
    // The person labels all but the mission's first image.
    label_like_cvat(&setup, &root, 0, 1);
    let refused = run(false, &mut RecordingLearner::default()).unwrap_err();
    assert!(
        refused.to_string().contains("--partial-labels"),
        "{refused}"
    );
    let mut learner = RecordingLearner::default();
    let waits = run(true, &mut learner);
    assert!(
        matches!(waits, Err(AlError::AwaitingLabels { mission: 1, .. })),
        "{waits:?}"
    );
    let journal = RunState::load(&root.join("state.json")).unwrap();
    let mission = &journal.missions[0];
    assert_eq!(
        mission.unlabelled,
        vec![0],
        "the journal names the image left out"
    );
    let trained = mission.steps.len() - 1;
    assert_eq!(mission.result.as_ref().unwrap().labelled_images, trained);
    assert_eq!(learner.retrainings[0].len(), trained);
    assert!(!root.join("training_set/anno/gt_00000.png").exists());
    // Later missions train on everything else collected.
    label_like_cvat(&setup, &root, 1, 0);
    let mut learner = RecordingLearner::default();
    let done = run(false, &mut learner).unwrap();
    assert_eq!(
        done.labelled(),
        done.missions.iter().map(|m| m.steps.len()).sum::<usize>() - 1
    );
    assert_eq!(learner.retrainings[0].len(), done.labelled());
}

#[test]
fn a_person_labels_each_mission_and_the_run_ends_as_the_oracles_did() {
    let oracle_setup = setup();
    let tmp = tempfile::tempdir().unwrap();
    let oracle = oracle_setup
        .run(
            &tmp.path().join("oracle"),
            OpenMode::New,
            CONFIG,
            &mut oracle_setup.sensor(None),
            &mut RecordingLearner::default(),
        )
        .unwrap();

    let config = format!("{CONFIG}annotations:\n  annotator: person\n  format: cvat\n");
    let setup = setup_with(&config);
    let root = tmp.path().join("person");
    let run = |mode| {
        setup.run(
            &root,
            mode,
            &config,
            &mut setup.sensor(None),
            &mut RecordingLearner::default(),
        )
    };
    let waits = |result: Result<RunState, AlError>, mission: usize| match result {
        Err(AlError::AwaitingLabels {
            mission: m, images, ..
        }) => {
            assert_eq!(m, mission);
            images
        }
        other => panic!("mission {mission}: expected to wait for labels, got {other:?}"),
    };
    let first = waits(run(OpenMode::New), 0);
    assert_eq!(first, oracle.missions[0].steps.len());
    let readme = read(&root.join("missions/mission_00/to_label/README.txt"));
    assert!(readme.contains("ipp run --resume"), "{readme}");
    // Without labels a resume hands the same images over again and trains nothing.
    waits(run(OpenMode::Resume), 0);
    let journal = RunState::load(&root.join("state.json")).unwrap();
    assert!(journal.missions[0].awaiting_labels && journal.missions[0].result.is_none());

    // One label missing: refused, naming it, and nothing is trained on the rest.
    label_like_cvat(&setup, &root, 0, 1);
    let missing = run(OpenMode::Resume).unwrap_err().to_string();
    assert!(missing.contains("rgb_00000.png"), "{missing}");
    assert_eq!(RunState::load(&root.join("state.json")).unwrap(), journal);

    label_like_cvat(&setup, &root, 0, 0);
    waits(run(OpenMode::Resume), 1);
    label_like_cvat(&setup, &root, 1, 0);
    let person = run(OpenMode::Resume).unwrap();
    for (m, (p, o)) in person.missions.iter().zip(&oracle.missions).enumerate() {
        assert_eq!(p.steps, o.steps, "mission {m} flew the oracle's path");
        assert_eq!(p.result, o.result, "mission {m}");
        assert!(!p.awaiting_labels);
    }
    // The labels taken back are the oracle's, file for file.
    for pair in 0..person.labelled() {
        let file = format!("training_set/anno/gt_{pair:05}.png");
        assert_eq!(
            std::fs::read(root.join(&file)).unwrap(),
            std::fs::read(tmp.path().join("oracle").join(&file)).unwrap(),
            "{file}"
        );
    }
}

#[test]
fn a_geo_referenced_run_writes_each_missions_flight_plan() {
    let config = format!("{CONFIG}geo:\n  origin: [50.7, 7.1, 60.0]\n  heading_deg: 20.0\n");
    let setup = setup_with(&config);
    let tmp = tempfile::tempdir().unwrap();
    let root = tmp.path().join("run");
    let state = setup
        .run(
            &root,
            OpenMode::New,
            &config,
            &mut setup.sensor(None),
            &mut RecordingLearner::default(),
        )
        .unwrap();
    let geo = setup.cfg.geo.unwrap();
    for log in &state.missions {
        let dir = root.join(format!("missions/mission_{:02}", log.mission));
        let plan: serde_json::Value =
            serde_json::from_str(&read(&dir.join("flight.plan"))).unwrap();
        let items = plan["mission"]["items"].as_array().unwrap();
        assert_eq!(items.len(), 2 * log.steps.len());
        for (step, item) in log.steps.iter().zip(items.iter().step_by(2)) {
            let [lat, lon, _] = geo.to_wgs84(&step.pose);
            assert_eq!(
                (item["params"][4].as_f64(), item["params"][5].as_f64()),
                (Some(lat), Some(lon))
            );
        }
        let waypoints = read(&dir.join("flight.waypoints"));
        assert_eq!(waypoints.lines().count(), 2 + 2 * log.steps.len());
    }
}

#[test]
fn each_retraining_starts_from_the_weights_the_policy_names() {
    let previous_mission = format!("{CONFIG}  retrain_from: previous_mission\n");
    for (config, continues) in [(CONFIG.to_owned(), false), (previous_mission, true)] {
        let setup = setup_with(&config);
        let tmp = tempfile::tempdir().unwrap();
        let root = tmp.path().join("run");
        let mut learner = RecordingLearner::default();
        let mut sensor = setup.sensor(None);
        setup
            .run(&root, OpenMode::New, &config, &mut sensor, &mut learner)
            .unwrap();
        let dir = RunDir::open(&root, OpenMode::Resume).unwrap();
        // The paper's policy starts every retraining from the pretrained network; the
        // other continues from the network saved after the mission before.
        let expected = [None, continues.then(|| dir.model(0))];
        assert_eq!(learner.starts, expected, "continues: {continues}");
    }
}

#[test]
fn a_run_interrupted_anywhere_resumes_to_the_uninterrupted_result() {
    let setup = setup();
    let tmp = tempfile::tempdir().unwrap();
    let reference_root = tmp.path().join("reference");
    let mut reference_learner = RecordingLearner::default();
    let reference = setup
        .run(
            &reference_root,
            OpenMode::New,
            CONFIG,
            &mut setup.sensor(None),
            &mut reference_learner,
        )
        .unwrap();
    let first_mission = reference.missions[0].steps.len();
    assert!(first_mission >= 3);

    // (crash at capture, crash at retraining, mission whose network the resume loads)
    let crashes = [
        (Some(0), None, None),
        (Some(2), None, None),
        (Some(first_mission), None, Some(0)),
        (Some(first_mission + 1), None, Some(0)),
        (None, Some(0), None),
        (None, Some(1), Some(0)),
    ];
    for (case, (capture, retraining, trained)) in crashes.into_iter().enumerate() {
        let root = tmp.path().join(format!("crash-{case}"));
        let mut crashed = match retraining {
            Some(r) => RecordingLearner::crashing_at(r),
            None => RecordingLearner::default(),
        };
        let err = setup
            .run(
                &root,
                OpenMode::New,
                CONFIG,
                &mut setup.sensor(capture),
                &mut crashed,
            )
            .unwrap_err();
        assert!(
            err.to_string().contains("simulated crash"),
            "case {case}: {err}"
        );

        // The cache's pretrained network has changed since (a rebuilt cache): the
        // resume still starts from the run's own copy of the one it began with.
        let mut resumed = RecordingLearner {
            trained_on: 77,
            ..RecordingLearner::default()
        };
        let state = setup
            .run(
                &root,
                OpenMode::Resume,
                CONFIG,
                &mut setup.sensor(None),
                &mut resumed,
            )
            .unwrap();
        assert_eq!(state, reference, "case {case}");
        assert_eq!(
            resumed.kept_pretrained,
            Some((root.join("models/pretrained.safetensors"), 0)),
            "case {case}"
        );
        assert_eq!(collected_images(&root), reference.labelled(), "case {case}");
        assert_eq!(
            resumed.retrainings.last(),
            reference_learner.retrainings.last(),
            "case {case}: the last retraining saw the same pairs"
        );
        // The network that flies the next mission is the last one trained.
        let expected: Vec<usize> = trained
            .map(|m| {
                reference.missions[m]
                    .result
                    .as_ref()
                    .unwrap()
                    .labelled_images
            })
            .into_iter()
            .collect();
        assert_eq!(resumed.loaded, expected, "case {case}");
        for file in [
            "metrics.csv",
            "metrics.json",
            "summary.md",
            "missions/mission_01/poses.csv",
        ] {
            assert_eq!(
                read(&root.join(file)),
                read(&reference_root.join(file)),
                "case {case}: {file}"
            );
        }
    }
}

#[test]
fn a_run_asked_to_stop_ends_after_each_journaled_step_and_resumes_exactly() {
    let setup = setup();
    let tmp = tempfile::tempdir().unwrap();
    let reference = setup
        .run(
            &tmp.path().join("reference"),
            OpenMode::New,
            CONFIG,
            &mut setup.sensor(None),
            &mut RecordingLearner::default(),
        )
        .unwrap();
    // The stop is requested before the run starts: every invocation commits one step
    // (the pretrained evaluation, one image, a mission's end or a retraining) and stops.
    let root = tmp.path().join("stopped");
    let stop = AtomicBool::new(true);
    let mut mode = OpenMode::New;
    let mut stops = 0;
    let state = loop {
        let mut learner = RecordingLearner::default();
        let sensor = &mut setup.sensor(None);
        match setup.run_until(&root, mode, CONFIG, sensor, &mut learner, &stop) {
            Ok(state) => break state,
            Err(AlError::Stopped) => stops += 1,
            Err(other) => panic!("stop {stops}: {other}"),
        }
        mode = OpenMode::Resume;
    };
    assert_eq!(state, reference);
    assert_eq!(collected_images(&root), reference.labelled());
    // The pretrained evaluation, every image, each mission's end and each retraining
    // but the last (a finished run does not report a stop).
    let missions = reference.missions.len();
    assert_eq!(stops, 1 + reference.labelled() + missions + missions - 1);
    for file in ["metrics.csv", "metrics.json", "summary.md"] {
        assert_eq!(
            read(&root.join(file)),
            read(&tmp.path().join("reference").join(file)),
            "{file}"
        );
    }
}

/// A run that crashed after `captures` images of its first mission.
fn crashed_run(setup: &Setup, root: &Path, captures: usize) -> String {
    let err = setup
        .run(
            root,
            OpenMode::New,
            CONFIG,
            &mut setup.sensor(Some(captures)),
            &mut RecordingLearner::default(),
        )
        .unwrap_err();
    assert!(err.to_string().contains("simulated crash"), "{err}");
    read(&root.join("state.json"))
}

fn resume_error(setup: &Setup, root: &Path, loop_config: &LoopConfig<'_>) -> String {
    let dir = RunDir::open(root, OpenMode::Resume).unwrap();
    let err = experiment::run(
        loop_config,
        &dir,
        OpenMode::Resume,
        &mut setup.sensor(None),
        &mut RecordingLearner::default(),
        &Progress::new(true),
        &AtomicBool::new(false),
    )
    .unwrap_err();
    match err {
        AlError::ResumeMismatch(reason) => reason,
        other => panic!("not a resume mismatch: {other}"),
    }
}

#[test]
fn resume_refuses_another_configuration_and_leaves_the_journal_alone() {
    let setup = setup();
    let tmp = tempfile::tempdir().unwrap();
    let root = tmp.path().join("run");
    let journal = crashed_run(&setup, &root, 2);
    let changed = CONFIG.replace("budget: 40.0", "budget: 50.0");
    let reason = resume_error(&setup, &root, &setup.loop_config(&changed));
    assert!(
        reason.contains("active_learning.budget = 40.0, where this resume has 50.0"),
        "{reason}"
    );
    assert_eq!(read(&root.join("state.json")), journal);
}

#[test]
fn resume_refuses_a_journal_the_planner_no_longer_reproduces() {
    let setup = setup();
    let tmp = tempfile::tempdir().unwrap();
    let root = tmp.path().join("run");
    let journal = crashed_run(&setup, &root, 3);
    // Same configuration text, other planning: what a code change does.
    let mut lawnmower = setup.cfg.planner.clone();
    lawnmower.kind = PlannerKind::Lawnmower;
    let cfg = LoopConfig {
        planner: &lawnmower,
        ..setup.loop_config(CONFIG)
    };
    let reason = resume_error(&setup, &root, &cfg);
    assert!(
        reason.contains("mission 0 step") && reason.contains("replanning gives"),
        "{reason}"
    );
    assert_eq!(read(&root.join("state.json")), journal);
}

/// Collected pairs and the committed journal in memory; commits fail once
/// `commits_left` reaches 0 (a crash).
#[derive(Default)]
struct MemoryStore {
    pairs: BTreeMap<usize, Pair>,
    /// Stream images by (mission, index).
    streams: BTreeMap<(usize, usize), RgbImage>,
    journal: Option<MissionLog>,
    commits_left: Option<usize>,
    steps_announced: usize,
}

impl MissionStore for MemoryStore {
    fn store_pair(
        &mut self,
        index: usize,
        image: &RgbImage,
        label: Option<&GrayImage>,
    ) -> Result<(), AlError> {
        let label = label.expect("the tests' missions are labelled by the oracle");
        self.pairs.insert(index, (image.clone(), label.clone()));
        Ok(())
    }

    fn load_image(&self, index: usize) -> Result<RgbImage, AlError> {
        Ok(self.pairs[&index].0.clone())
    }

    fn store_stream(
        &mut self,
        mission: usize,
        index: usize,
        image: &RgbImage,
    ) -> Result<(), AlError> {
        self.streams.insert((mission, index), image.clone());
        Ok(())
    }

    fn load_stream(&self, mission: usize, index: usize) -> Result<RgbImage, AlError> {
        self.streams.get(&(mission, index)).cloned().ok_or_else(|| {
            let missing = std::io::Error::from(std::io::ErrorKind::NotFound);
            AlError::io(
                Path::new(&format!("<memory>/stream/{mission}/{index}")),
                missing,
            )
        })
    }

    fn commit(&mut self, log: &MissionLog) -> Result<(), AlError> {
        if let Some(left) = &mut self.commits_left {
            if *left == 0 {
                let crash = std::io::Error::other("simulated crash");
                return Err(AlError::io(Path::new("<memory>"), crash));
            }
            *left -= 1;
        }
        self.journal = Some(log.clone());
        Ok(())
    }

    fn on_step(&mut self, _log: &MissionLog) {
        self.steps_announced += 1;
    }
}

/// The mission spec of mission `mission` under `setup`, its first pair numbered
/// `first_pair`, and the planner config.
fn with_spec<T>(
    setup: &Setup,
    mission: usize,
    first_pair: usize,
    f: impl FnOnce(&MissionSpec<'_>, &PlannerConfig) -> T,
) -> T {
    let camera = Camera::new(&setup.cfg.simulator.sensor).unwrap();
    let world = experiment::world_extent(&setup.cfg.simulator);
    let mut planner_cfg = setup.cfg.planner.clone();
    planner_cfg.seed = 9;
    let spec = MissionSpec {
        mission,
        start: planner_cfg.start_pose(&camera, &world).unwrap(),
        budget: setup.cfg.active_learning.budget,
        camera: &camera,
        uav: &planner_cfg.uav_specifications,
        world,
        run_seed: 5,
        first_pair,
        annotator: Annotator::Oracle,
        stream: setup.cfg.mapper.map_continuous_sensor_stream.then_some(
            ipp_al::mission::SensorStream {
                frequency: setup.cfg.simulator.sensor.frequency,
                spacing: setup.cfg.mapper.stream_spacing,
            },
        ),
    };
    f(&spec, &planner_cfg)
}

/// Flies mission 1 of a run whose first mission collected `FIRST_PAIR` pairs,
/// continuing `log`.
fn fly_mission(
    setup: &Setup,
    log: &mut MissionLog,
    store: &mut MemoryStore,
) -> Result<(), AlError> {
    fly_mission_number(setup, 1, FIRST_PAIR, log, store).map(drop)
}

/// Flies mission `mission`, its first pair numbered `first_pair`, continuing `log`;
/// returns its map.
fn fly_mission_number(
    setup: &Setup,
    mission: usize,
    first_pair: usize,
    log: &mut MissionLog,
    store: &mut MemoryStore,
) -> Result<TerrainMap, AlError> {
    with_spec(setup, mission, first_pair, |spec, planner_cfg| {
        let mut maps = MissionMaps {
            terrain: TerrainMap::new(&setup.cfg.mapper).unwrap(),
            novelty: None,
        };
        let mut planner = build_planner(planner_cfg).unwrap();
        let crew = Crew {
            sensor: &mut setup.sensor(None),
            segmenter: &mut OracleSegmenter,
            route: Route::Planned(planner.as_mut()),
            store,
        };
        fly(spec, crew, &mut maps, log)?;
        Ok(maps.terrain)
    })
}

const FIRST_PAIR: usize = 7;

fn empty_log() -> MissionLog {
    MissionLog {
        mission: 1,
        steps: Vec::new(),
        flown: false,
        awaiting_labels: false,
        unlabelled: Vec::new(),
        pseudo_labels: Vec::new(),
        result: None,
    }
}

#[test]
fn a_mission_interrupted_at_any_step_continues_from_its_journal() {
    mission_continues_from_its_journal(&setup());
}

/// With the sensor stream on, the stream images are stored, counted in the journal
/// and replayed from the store on a resume (a crash between storing them and the
/// commit takes them again, identically).
#[test]
fn a_mission_with_the_sensor_stream_continues_from_its_journal() {
    let setup = setup_with(&tro_config());
    let streams = mission_continues_from_its_journal(&setup);
    assert!(streams.len() >= 3, "{} stream images", streams.len());
    assert!(streams.keys().all(|&(mission, _)| mission == 1));
    let indices: Vec<usize> = streams.keys().map(|&(_, i)| i).collect();
    assert_eq!(indices, (0..streams.len()).collect::<Vec<_>>());
}

/// Flies mission 1, then again interrupted before every commit and continued from the
/// journal: the same journal and stored images. Returns the stream images.
fn mission_continues_from_its_journal(setup: &Setup) -> BTreeMap<(usize, usize), RgbImage> {
    let mut reference_store = MemoryStore::default();
    let mut reference = empty_log();
    fly_mission(setup, &mut reference, &mut reference_store).unwrap();
    let steps = reference.steps.len();
    assert!(steps >= 3);
    assert_eq!(reference_store.journal.as_ref(), Some(&reference));
    assert_eq!(reference_store.steps_announced, steps);
    let keys: Vec<usize> = reference_store.pairs.keys().copied().collect();
    assert_eq!(keys, (FIRST_PAIR..FIRST_PAIR + steps).collect::<Vec<_>>());
    assert_pairs_match(&reference_store.pairs.values().cloned().collect::<Vec<_>>());

    for crash in 0..steps {
        let mut store = MemoryStore {
            commits_left: Some(crash),
            ..MemoryStore::default()
        };
        let mut log = empty_log();
        assert!(fly_mission(setup, &mut log, &mut store).is_err());
        // The pair of the step in flight may be stored; the journal does not name it.
        let mut journal = store.journal.clone().unwrap_or_else(empty_log);
        assert_eq!(journal.steps.len(), crash);
        store.commits_left = None;
        fly_mission(setup, &mut journal, &mut store).unwrap();
        assert_eq!(journal, reference, "crash before commit {crash}");
        assert_eq!(
            store.pairs, reference_store.pairs,
            "crash before commit {crash}"
        );
        assert!(
            store.streams == reference_store.streams,
            "crash before commit {crash}"
        );
    }
    let counted: usize = reference.steps.iter().map(|s| s.stream).sum();
    assert_eq!(counted, reference_store.streams.len());
    reference_store.streams
}

#[test]
fn a_journal_longer_than_the_replanned_mission_is_refused() {
    let setup = setup();
    let mut store = MemoryStore::default();
    let mut log = empty_log();
    fly_mission(&setup, &mut log, &mut store).unwrap();
    let steps = log.steps.len();
    let extra = *log.steps.last().unwrap();
    log.steps.push(extra);
    let err = fly_mission(&setup, &mut log, &mut store).unwrap_err();
    match err {
        AlError::ResumeMismatch(reason) => assert!(
            reason.contains(&format!("journal has {} steps", steps + 1))
                && reason.contains(&format!("stops after {steps}")),
            "{reason}"
        ),
        other => panic!("not a resume mismatch: {other}"),
    }
}

/// Records what it is asked to segment (and the seed it was given) and answers as the
/// oracle does.
#[derive(Default)]
struct RecordingSegmenter {
    seen: Vec<(RgbImage, u64)>,
    seed: u64,
}

impl Segmenter for RecordingSegmenter {
    fn num_classes(&self) -> usize {
        7
    }

    fn reseed(&mut self, seed: u64) {
        self.seed = seed;
    }

    fn segment(&mut self, image: &RgbImage) -> Result<Prediction, SegmentError> {
        self.seen.push((image.clone(), self.seed));
        OracleSegmenter.segment(image)
    }
}

/// The informed prior of mission 2 replays the stream images of missions 0 and 1 in
/// order, then every labelled image in order, counting only the labelled ones in the
/// train-count layer, with seeds that repeat on a second replay.
#[test]
fn the_informed_prior_replays_stream_images_then_labelled_ones_in_order() {
    let setup = setup_with(&tro_config());
    let mut store = MemoryStore::default();
    let mut logs = Vec::new();
    let mut first_pair = 0;
    for mission in 0..2 {
        let mut log = MissionLog {
            mission,
            ..empty_log()
        };
        fly_mission_number(&setup, mission, first_pair, &mut log, &mut store).unwrap();
        first_pair += log.steps.len();
        logs.push(log);
    }
    let stream_counts: Vec<usize> = logs
        .iter()
        .map(|l| l.steps.iter().map(|s| s.stream).sum())
        .collect();
    assert!(stream_counts.iter().all(|&n| n > 0), "{stream_counts:?}");

    let replay = |segmenter: &mut RecordingSegmenter| {
        let mut maps = MissionMaps {
            terrain: TerrainMap::new(&setup.cfg.mapper).unwrap(),
            novelty: None,
        };
        let n = with_spec(&setup, 2, 0, |spec, _| {
            ipp_al::mission::replay_prior(spec, segmenter, &mut maps, &logs, &store)
        })
        .unwrap();
        (n, maps.terrain)
    };
    let mut segmenter = RecordingSegmenter::default();
    let (n, map) = replay(&mut segmenter);
    // Expected order: the stream store iterates (mission, index) in order, then pairs.
    let expected: Vec<&RgbImage> = store
        .streams
        .values()
        .chain(store.pairs.values().map(|(image, _)| image))
        .collect();
    assert_eq!(n, expected.len());
    assert_eq!(n, stream_counts.iter().sum::<usize>() + first_pair);
    let seen: Vec<&RgbImage> = segmenter.seen.iter().map(|(image, _)| image).collect();
    assert!(seen == expected, "replay order differs");
    assert_eq!(map.updates(), n as u64);
    assert_eq!(map.train_updates(), first_pair as u64);
    // Replayed labelled footprints, counted: the sum over the map is the cells of each.
    let camera = Camera::new(&setup.cfg.simulator.sensor).unwrap();
    let cells: u64 = logs
        .iter()
        .flat_map(|l| &l.steps)
        .map(|s| map.cells_of(&camera.footprint(&s.pose)).len() as u64)
        .sum();
    assert_eq!(map.train_count_sum(&map.grid().all()), cells);
    // Deterministic: the same seeds, all distinct, on a second replay.
    let mut again = RecordingSegmenter::default();
    replay(&mut again);
    let seeds: Vec<u64> = segmenter.seen.iter().map(|(_, s)| *s).collect();
    assert_eq!(
        seeds,
        again.seen.iter().map(|(_, s)| *s).collect::<Vec<_>>()
    );
    let distinct: std::collections::BTreeSet<u64> = seeds.iter().copied().collect();
    assert_eq!(distinct.len(), seeds.len());

    // An image that cannot be loaded ends the replay with its error, after the
    // images before it (the loading thread runs ahead of the mapping).
    let (&lost, _) = store.streams.iter().nth(3).unwrap();
    store.streams.remove(&lost);
    let mut cut = RecordingSegmenter::default();
    let mut maps = MissionMaps {
        terrain: TerrainMap::new(&setup.cfg.mapper).unwrap(),
        novelty: None,
    };
    let err = with_spec(&setup, 2, 0, |spec, _| {
        ipp_al::mission::replay_prior(spec, &mut cut, &mut maps, &logs, &store)
    })
    .unwrap_err();
    assert!(err.to_string().contains("<memory>/stream/"), "{err}");
    assert_eq!(cut.seen.len(), 3);
}

/// A run with the informed prior and the sensor stream on: stream images and `_prior`
/// maps in the run folder, the stream journaled, and an interrupted run resumes to the
/// uninterrupted result.
#[test]
fn a_run_with_the_prior_and_the_stream_resumes_to_the_uninterrupted_result() {
    let config = tro_config();
    let setup = setup_with(&config);
    let tmp = tempfile::tempdir().unwrap();
    let reference_root = tmp.path().join("reference");
    let reference = setup
        .run(
            &reference_root,
            OpenMode::New,
            &config,
            &mut setup.sensor(None),
            &mut RecordingLearner::default(),
        )
        .unwrap();
    let dir = RunDir::open(&reference_root, OpenMode::Resume).unwrap();
    let streamed: Vec<usize> = reference
        .missions
        .iter()
        .map(|m| m.steps.iter().map(|s| s.stream).sum())
        .collect();
    for (m, &n) in streamed.iter().enumerate() {
        assert!(n > 0, "mission {m}");
        assert!(dir.stream(m, n - 1).is_file() && !dir.stream(m, n).exists());
    }
    assert!(!dir.mission(0).join("semantic_prior.png").exists());
    for file in [
        "semantic_prior.png",
        "train_count_prior.npy",
        "hits_prior.npy",
    ] {
        assert!(dir.mission(1).join(file).is_file(), "{file}");
    }
    // The prior map of mission 1 counts mission 0's labelled images.
    let counts: ndarray::Array2<u32> =
        ndarray_npy::read_npy(dir.mission(1).join("train_count_prior.npy")).unwrap();
    assert!(counts.iter().any(|&c| c > 0));
    let captures = reference.missions[0].steps.len() + streamed[0];
    for (case, crash) in [1, captures, captures + 2].into_iter().enumerate() {
        let root = tmp.path().join(format!("crash-{case}"));
        let err = setup
            .run(
                &root,
                OpenMode::New,
                &config,
                &mut setup.sensor(Some(crash)),
                &mut RecordingLearner::default(),
            )
            .unwrap_err();
        assert!(
            err.to_string().contains("simulated crash"),
            "case {case}: {err}"
        );
        let state = setup
            .run(
                &root,
                OpenMode::Resume,
                &config,
                &mut setup.sensor(None),
                &mut RecordingLearner::default(),
            )
            .unwrap();
        assert_eq!(state, reference, "case {case}");
        for file in [
            "metrics.csv",
            "metrics.json",
            "missions/mission_01/poses.csv",
            "missions/mission_01/train_count_prior.npy",
            "missions/mission_01/uncertainty.npy",
        ] {
            assert!(
                std::fs::read(root.join(file)).unwrap()
                    == std::fs::read(reference_root.join(file)).unwrap(),
                "case {case}: {file}"
            );
        }
    }
}
