//! Missions and the active-learning loop, free of any deep-learning framework:
//! the loop knows the network only through the [`Learner`] and
//! [`Segmenter`](ipp_core::Segmenter) traits, so it builds and is tested without
//! libtorch. `ipp-al-erfnet` plugs the Bayesian ERFNet in and holds the
//! experiment's configuration, data preparation and network studies.
//!
//! Data flows one way: [`Sensor`](ipp_core::Sensor) (world + camera + oracle) ->
//! [`Segmenter`](ipp_core::Segmenter) -> [`TerrainMap`](ipp_map::TerrainMap) ->
//! [`Planner`](ipp_plan::Planner) -> [`mission::fly`] -> [`Learner`] ->
//! [`experiment::run`]. The mission knows the network only as a `Segmenter`; the
//! learner adds retraining and evaluation.
//!
//! Every run lives in one folder ([`RunDir`]) with a journal ([`RunState`]) that
//! is committed atomically after every step and training, so `ipp run --resume`
//! after a crash or `kill -9` continues with nothing lost or duplicated.
//! Beside it, `timings.csv` records the wall time of each evaluation, flight and
//! retraining as it happened; it is the one file a resume does not reproduce.
//!
//! The T-RO successor's continuous sensor stream (`mapper.map_continuous_sensor_stream`)
//! and informed map prior (`planner.informed_map_prior`) are part of the mission
//! ([`mission::fly`], [`mission::replay_prior`]); every image enters a map through
//! [`mission::map_image`]. The semi-supervised successor's labels are options of the
//! same loop: sparse human labels ([`sparse`]) and pseudo labels from each mission's map
//! ([`pseudo`]), which reach the learner together as a [`TrainingSet`].
//!
//! # Example
//! One mission flown without a network: the simulated camera over a small world (its
//! oracle labels each image), a stand-in segmenter, the lawnmower planner, and a
//! [`MissionStore`](mission::MissionStore) over memory where [`experiment::run`] uses
//! the run folder and its journal.
//!
//! ```
//! use image::{GrayImage, RgbImage};
//! use ipp_al::mission::{Crew, MissionMaps, MissionSpec, MissionStore, Route, fly};
//! use ipp_al::{AlError, Annotator, MissionLog};
//! use ipp_core::{
//!     Camera, CameraConfig, Palette, Pose, Prediction, Rect, SegmentError, Segmenter, UavSpec,
//! };
//! use ipp_map::{MapperConfig, TerrainMap};
//! use ipp_plan::{PlannerConfig, PlannerKind, build_planner};
//! use ipp_world::{SimulatedCamera, World};
//! # use ndarray::{Array2, Array3};
//! # use std::sync::Arc;
//!
//! /// The network's stand-in: sure of class 1 everywhere, uncertainty 0.1.
//! struct Constant;
//! impl Segmenter for Constant {
//!     fn num_classes(&self) -> usize {
//!         7
//!     }
//!     fn segment(&mut self, image: &RgbImage) -> Result<Prediction, SegmentError> {
//!         let (w, h) = (image.width() as usize, image.height() as usize);
//!         let p = Array3::from_shape_fn((7, h, w), |(k, _, _)| f32::from(u8::from(k == 1)));
//!         Prediction::new(p, Array2::from_elem((h, w), 0.1)).map_err(|e| SegmentError(e.into()))
//!     }
//! }
//!
//! /// The collected pairs and the last committed journal, in memory.
//! #[derive(Default)]
//! struct Memory {
//!     pairs: Vec<(RgbImage, Option<GrayImage>)>,
//!     journal: Option<MissionLog>,
//! }
//! impl MissionStore for Memory {
//!     fn store_pair(
//!         &mut self,
//!         _index: usize,
//!         image: &RgbImage,
//!         label: Option<&GrayImage>,
//!     ) -> Result<(), AlError> {
//!         self.pairs.push((image.clone(), label.cloned()));
//!         Ok(())
//!     }
//!     fn load_image(&self, index: usize) -> Result<RgbImage, AlError> {
//!         Ok(self.pairs[index].0.clone())
//!     }
//!     // store_stream and load_stream: never called while the sensor stream is off.
//! #   fn store_stream(&mut self, _: usize, _: usize, _: &RgbImage) -> Result<(), AlError> {
//! #       unreachable!("the sensor stream is off")
//! #   }
//! #   fn load_stream(&self, _: usize, _: usize) -> Result<RgbImage, AlError> {
//! #       unreachable!("the sensor stream is off")
//! #   }
//!     fn commit(&mut self, log: &MissionLog) -> Result<(), AlError> {
//!         self.journal = Some(log.clone());
//!         Ok(())
//!     }
//! }
//!
//! // A 64 m x 64 m world of 1 m pixels, seen in 16 px images from 8 m (1 m/px).
//! let (rgb, labels) = (RgbImage::new(64, 64), GrayImage::new(64, 64));
//! let world = World::new(rgb, labels, 1.0, Palette::potsdam())?;
//! let sensor = CameraConfig { resolution: [16, 16], ..CameraConfig::default() };
//! let camera = Camera::new(&sensor)?;
//! let mapper = MapperConfig {
//!     map_boundary: [64, 64],
//!     ground_resolution: [1.0, 1.0],
//!     ..MapperConfig::default()
//! };
//! // Rows 20 m apart at 8 m.
//! let planner = PlannerConfig {
//!     kind: PlannerKind::Lawnmower,
//!     altitude: 8.0,
//!     step_sizes: vec![20.0],
//!     ..PlannerConfig::default()
//! };
//! let mut planner = build_planner(&planner)?;
//! let spec = MissionSpec {
//!     mission: 0,
//!     start: Pose::new(20.0, 20.0, 8.0),
//!     budget: 600.0,
//!     camera: &camera,
//!     uav: &UavSpec::default(),
//!     world: Rect::new(0.0, 0.0, 64.0, 64.0),
//!     run_seed: 0,
//!     first_pair: 0,
//!     annotator: Annotator::Oracle,
//!     stream: None,
//! };
//! let mut maps = MissionMaps { terrain: TerrainMap::new(&mapper)?, novelty: None };
//! let mut store = Memory::default();
//! let mut log = MissionLog {
//!     mission: 0,
//!     steps: Vec::new(),
//!     flown: false,
//!     awaiting_labels: false,
//!     unlabelled: Vec::new(),
//!     pseudo_labels: Vec::new(),
//!     result: None,
//! };
//! let crew = Crew {
//!     sensor: &mut SimulatedCamera::new(Arc::new(world), &sensor)?,
//!     segmenter: &mut Constant,
//!     route: Route::Planned(planner.as_mut()),
//!     store: &mut store,
//! };
//! fly(&spec, crew, &mut maps, &mut log)?;
//!
//! // The start, then the lawnmower's 3 x 3 waypoints (centres 9, 32 and 55 m, whose
//! // footprints keep 1 m inside the world), each hop paid from the budget (s).
//! assert_eq!(log.steps.len(), 1 + 9);
//! assert!(log.steps.windows(2).all(|s| s[1].budget_left < s[0].budget_left));
//! // Each image was stored with its oracle label and journaled before the next.
//! assert_eq!(store.pairs.len(), log.steps.len());
//! assert!(store.pairs.iter().all(|(_, label)| label.is_some()));
//! assert_eq!(store.journal.as_ref(), Some(&log));
//! // Each image was fused at its footprint: class 1's mean rose from the prior 1/7.
//! assert!(maps.terrain.mean(1, 9, 9).is_some_and(|m| m > 1.0 / 7.0));
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! # Differences from the reference
//! - Stream images of a hop: the T-RO `int(d frequency / max_v)` sensor periods, an image
//!   at the end of each but the last (both hop ends excluded, evenly spaced: 4 images on
//!   50 m at 2 m/s and 0.2 Hz), at the interpolated pose (the T-RO code flies the planning
//!   altitude, which every hop of a constant-altitude planner keeps).
//! - Labelled images count in the train-count layer as soon as they are taken, those of
//!   earlier missions through the informed prior.
//! - The prior's replay draws its MC masks from the run seed (stream `Prior`, the mission,
//!   the image's place in the replay) and is redone in full on a resume, so a resumed
//!   mission is the uninterrupted one; stream images are stored in the run folder and
//!   journaled, so a resume replays them instead of taking them again.

pub mod annotation;
mod error;
pub mod experiment;
pub mod flight_plan;
pub mod flights;
mod learner;
pub mod mission;
pub mod novelty;
mod outputs;
mod progress;
pub mod pseudo;
mod records;
pub mod retraining;
mod run_dir;
pub mod seeds;
pub mod sparse;
mod state;
mod timings;

pub use annotation::{
    AnnotationConfig, Annotator, HumanLabels, LabelFormat, PseudoImageSource, PseudoLabels,
    UncertaintySource,
};
pub use error::AlError;
pub use experiment::{ActiveLearningConfig, LoopConfig};
pub use flights::{FlightSource, FlightsConfig};
pub use learner::{Learner, Pair, Retrained, TrainingSet};
pub use outputs::{results_table, write_path_png};
pub use progress::Progress;
pub use records::{
    ClassLabels, CurvePoint, learning_curve, optional_cell, write_class_csv, write_metrics,
};
pub use retraining::{RetrainFrom, StartWeights};
pub use run_dir::{OpenMode, RunDir};
pub use state::{EvalRecord, MissionLog, RunState, StepRecord};
pub use timings::{Phase, TIMINGS_CSV, TimingRow, read_timings};
