//! The experiment configuration: one YAML file with the reference's sections
//! (`simulator`, `mapper`, `planner`, `network`) plus `training` (retraining after
//! each mission), `evaluation` (where validation/test sets come from) and
//! `pretraining` (the source world and how the starting network is trained on it).
//!
//! A file holds only the keys it changes: every missing key takes its default (the
//! paper-scale values of `configs/paper.yaml`), or, with `extends: demo` or
//! `extends: PATH` (relative to the file), the value of that base configuration;
//! the file's keys override the base's, mappings merged key by key. Unknown keys
//! anywhere are rejected with the key named; [`ExperimentConfig::validate`] checks
//! every section and the consistency between them before any long work starts.

use ipp_al::{
    ActiveLearningConfig, AlError, AnnotationConfig, Annotator, ClassLabels, FlightSource,
    FlightsConfig, LoopConfig, PseudoImageSource,
};
use ipp_core::config_error::{at_least, ensure};
use ipp_core::{ConfigError, GeoReference, Palette, WithinSection};
use ipp_map::MapperConfig;
use ipp_plan::PlannerConfig;
use ipp_seg::{NetworkConfig, TrainingConfig};
use ipp_world::{DatasetConfig, SimulatorConfig, SplitCounts, SplitFractions, Style};

use serde::{Deserialize, Serialize};
use serde_yaml_ng::{Mapping, Value};
use std::path::{Path, PathBuf};

/// The demo experiment the binary embeds (`configs/demo.yaml`).
pub const DEMO_YAML: &str = include_str!("../../../configs/demo.yaml");

/// The `extends` value that names the embedded demo instead of a file.
const DEMO_BASE: &str = "demo";

/// Longest `extends` chain: a longer one is a cycle.
const MAX_EXTENDS: usize = 16;

/// Keys the run seed derives (see `seeds`): accepting them would let a user believe
/// they set something that is then overwritten.
const DERIVED_KEYS: [(&str, &str, &str); 2] = [
    ("planner", "seed", "the planners' random streams"),
    (
        "training",
        "seed",
        "every retraining's initialisation and shuffling",
    ),
];

/// One experiment, as its YAML file describes it: every section of a run, each key
/// defaulting to the paper-scale value (or the `extends` base's). Read it with
/// [`ExperimentConfig::from_file`], which validates it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ExperimentConfig {
    /// The one seed of the run: the planner, the mission steps' dropout masks, every
    /// retraining and every evaluation derive their streams from it (see `seeds`);
    /// worlds, datasets and the pretraining have their own seeds.
    pub seed: u64,
    /// Where generated worlds, datasets and pretrained checkpoints are cached,
    /// keyed by the configuration that made them (relative to the working directory).
    pub cache_dir: PathBuf,
    /// The mission world and the camera.
    pub simulator: SimulatorConfig,
    /// The terrain map each mission fuses its predictions into.
    pub mapper: MapperConfig,
    /// The planner, its altitude and start, and the UAV's limits.
    pub planner: PlannerConfig,
    /// The loop's own choices: the missions' count and budget, and from which weights
    /// each retraining starts.
    pub active_learning: ActiveLearningConfig,
    /// Who labels the collected images: the simulator's oracle, or a person.
    pub annotations: AnnotationConfig,
    /// Where the mission world lies on the Earth; with it every mission writes its
    /// flight plan files.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub geo: Option<GeoReference>,
    /// Where the missions' images come from: the simulator or real flights.
    pub flights: FlightsConfig,
    /// The Bayesian ERFNet (MC samples, device, precision) and the checkpoint it starts
    /// from; without `path_to_checkpoint` it is pretrained as `pretraining` says.
    pub network: NetworkConfig,
    /// Retraining after every mission (weight decay is replaced by `(1-p)/(2N)`).
    pub training: TrainingConfig,
    /// Where the validation and test sets come from.
    pub evaluation: EvaluationConfig,
    /// How the starting network is trained when `network.path_to_checkpoint` is unset.
    pub pretraining: PretrainingConfig,
}

/// The held-out data: a world disjoint from the mission area (the paper draws its
/// validation and test images from other parts of Potsdam than the 900 m x 900 m
/// area the UAV flies over; for the synthetic default this is another town of the
/// same style, i.e. another seed), cut into validation and test bands.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EvaluationConfig {
    /// Whether there is held-out data at all. A real survey may have none: then no
    /// network is scored, and with no validation set each retraining runs
    /// `training.max_epoch` epochs and keeps its last weights.
    pub enabled: bool,
    /// The held-out world (default: synthetic town 101 of the `potsdam` style).
    pub simulator: SimulatorConfig,
    /// Its `training_set` count is normally 0: the missions collect the training set.
    pub dataset: DatasetConfig,
}

/// How the starting network is obtained when `network.path_to_checkpoint` is unset:
/// trained from scratch on a dataset of a different-looking source world (the
/// paper pretrains on Cityscapes).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PretrainingConfig {
    /// The source world (default: synthetic town 7 of the `source` style).
    pub simulator: SimulatorConfig,
    /// Its training and validation images (default 4000 and 1000, no test images).
    pub dataset: DatasetConfig,
    /// The schedule of the from-scratch training, seed included (the network studies
    /// train with it too, under seeds of their own).
    pub training: TrainingConfig,
}

impl Default for ExperimentConfig {
    fn default() -> Self {
        Self {
            seed: 0,
            cache_dir: PathBuf::from("cache"),
            simulator: SimulatorConfig::default(),
            mapper: MapperConfig::default(),
            planner: PlannerConfig::default(),
            active_learning: ActiveLearningConfig::default(),
            annotations: AnnotationConfig::default(),
            geo: None,
            flights: FlightsConfig::default(),
            network: NetworkConfig::default(),
            training: TrainingConfig::default(),
            evaluation: EvaluationConfig::default(),
            pretraining: PretrainingConfig::default(),
        }
    }
}

/// A synthetic world of the default size and gsd: town `seed` in `style`.
fn synthetic_world(seed: u64, style: Style) -> SimulatorConfig {
    let mut sim = SimulatorConfig::default();
    sim.synthetic.seed = seed;
    sim.synthetic.style = style;
    sim
}

/// The paper's split sizes with the band shares of `fractions` and pose seed `seed`.
fn dataset(counts: [usize; 3], fractions: [f64; 3], seed: u64) -> DatasetConfig {
    DatasetConfig {
        counts: SplitCounts {
            training_set: counts[0],
            validation_set: counts[1],
            test_set: counts[2],
        },
        fractions: SplitFractions {
            training_set: fractions[0],
            validation_set: fractions[1],
            test_set: fractions[2],
        },
        seed,
        ..DatasetConfig::default()
    }
}

impl Default for EvaluationConfig {
    /// 1000 validation and 3500 test images from another town of the target style.
    fn default() -> Self {
        Self {
            enabled: true,
            simulator: synthetic_world(101, Style::Potsdam),
            dataset: dataset([0, 1000, 3500], [0.0, 0.3, 0.7], 11),
        }
    }
}

impl Default for PretrainingConfig {
    /// 4000 training and 1000 validation images of the source-style town.
    fn default() -> Self {
        Self {
            simulator: synthetic_world(7, Style::Source),
            dataset: dataset([4000, 1000, 0], [0.8, 0.2, 0.0], 12),
            training: TrainingConfig::default(),
        }
    }
}

/// `AlError::Config` for `path`.
fn config_error(path: &Path, reason: impl Into<String>) -> AlError {
    AlError::Config {
        path: path.to_path_buf(),
        reason: reason.into(),
    }
}

/// A serde error without its "at line L column C": locations refer to the merged
/// document, not to any file the user wrote; the key path in front stays.
fn yaml_reason(e: &serde_yaml_ng::Error) -> String {
    let text = e.to_string();
    e.location()
        .and_then(|l| {
            text.strip_suffix(&format!(" at line {} column {}", l.line(), l.column()))
                .map(str::to_owned)
        })
        .unwrap_or(text)
}

/// Keys a file may spell by another name or in another section, as `(section, key,
/// section, key as this version spells it)`: the reference code's names, and the
/// mission count and budget, which the reference keeps under `planner` and which sit
/// in the loop's section here because the loop reads them.
const MOVED_KEYS: [(&str, &str, &str, &str); 3] = [
    ("network", "dropout_variant", "network", "epistemic_version"),
    ("planner", "num_missions", "active_learning", "num_missions"),
    ("planner", "budget", "active_learning", "budget"),
];

/// Rewrites the [`MOVED_KEYS`] of one file's document (read from `origin`) to this
/// version's spelling, before the file is merged with its base: a file that spells
/// `planner.budget` overrides a base that spells `active_learning.budget`.
fn move_keys(doc: &mut Value, origin: &Path) -> Result<(), AlError> {
    let Value::Mapping(root) = doc else {
        return Ok(());
    };
    for (section, key, to_section, to_key) in MOVED_KEYS {
        let moved = match root.get_mut(section) {
            Some(Value::Mapping(m)) => m.remove(key),
            _ => None,
        };
        let Some(value) = moved else { continue };
        if !root.contains_key(to_section) {
            root.insert(to_section.into(), Value::Mapping(Mapping::new()));
        }
        // A section that is not a mapping is left for the parse to name.
        if let Some(Value::Mapping(target)) = root.get_mut(to_section) {
            if target.contains_key(to_key) {
                return Err(config_error(
                    origin,
                    format!("{section}.{key} is another name of {to_section}.{to_key}: set one"),
                ));
            }
            target.insert(to_key.into(), value);
        }
    }
    Ok(())
}

/// Replaces `geo: {from_orthomosaic: true, ground_altitude: A}` in the resolved `doc`
/// (read from `origin`) by the `geo` section the mission world's GeoTIFF orthomosaic
/// gives: its top-left corner at ground altitude `A` (metres, WGS-84 ellipsoidal; a
/// GeoTIFF holds no ground height) and its up direction's bearing. The run folder's
/// configuration then holds the numbers, as if they had been written by hand.
fn geo_from_orthomosaic(doc: &mut Value, origin: &Path) -> Result<(), AlError> {
    let Some(Value::Mapping(geo)) = doc.get("geo") else {
        return Ok(());
    };
    let Some(flag) = geo.get("from_orthomosaic") else {
        return Ok(());
    };
    let fail = |reason: String| config_error(origin, format!("geo.from_orthomosaic: {reason}"));
    if flag != &Value::Bool(true) {
        return Err(fail("must be true (or set geo.origin instead)".to_owned()));
    }
    if let Some(key) = geo
        .keys()
        .filter_map(Value::as_str)
        .find(|k| !["from_orthomosaic", "ground_altitude"].contains(k))
    {
        return Err(fail(format!(
            "geo.{key} cannot be set with it: the orthomosaic gives the origin and heading"
        )));
    }
    let ground = geo
        .get("ground_altitude")
        .and_then(Value::as_f64)
        .filter(|a| a.is_finite())
        .ok_or_else(|| {
            fail(
                "needs geo.ground_altitude, the ground's WGS-84 ellipsoidal height at the \
                  map's corner in metres (a GeoTIFF holds none)"
                    .to_owned(),
            )
        })?;
    let sim = doc.get("simulator");
    let generic = sim.and_then(|s| s.get("name")).and_then(Value::as_str) == Some("generic");
    let ortho = sim
        .and_then(|s| s.get("generic"))
        .and_then(|g| g.get("path_to_orthomosaic"))
        .and_then(Value::as_str)
        .filter(|_| generic)
        .ok_or_else(|| {
            fail(
                "the mission world must be `simulator.name: generic` with a GeoTIFF \
                  `simulator.generic.path_to_orthomosaic`"
                    .to_owned(),
            )
        })?;
    let ortho = PathBuf::from(ortho);
    let found = ipp_world::read_geotiff_origin(&ortho)
        .map_err(|e| fail(e.to_string()))?
        .ok_or_else(|| fail(format!("{} holds no GeoTIFF tags", ortho.display())))?;
    let gsd = sim.and_then(|s| s.get("gsd")).and_then(Value::as_f64);
    if let (Some([sx, sy]), Some(gsd)) = (found.pixel_size_m, gsd)
        && [sx, sy].iter().any(|s| (s - gsd).abs() > 0.01 * gsd)
    {
        return Err(fail(format!(
            "{} has {sx} x {sy} m pixels but simulator.gsd is {gsd}: the world frame's \
             metres would not be the Earth's",
            ortho.display()
        )));
    }
    let [lat, lon] = found.lat_lon;
    let resolved = GeoReference {
        origin: [lat, lon, ground],
        heading_deg: found.heading_deg,
    };
    if let Value::Mapping(root) = doc {
        let value =
            serde_yaml_ng::to_value(resolved).map_err(|e| config_error(origin, e.to_string()))?;
        root.insert("geo".into(), value);
    }
    Ok(())
}

/// `doc` (read from `origin`) laid over the serialised [`ExperimentConfig::default`]:
/// a missing key takes the default of the section it sits in, so a
/// `pretraining.simulator` without `synthetic` keeps the source-style town of
/// [`PretrainingConfig::default`] instead of the one of `SimulatorConfig::default`.
fn over_defaults(doc: Value, origin: &Path) -> Result<Value, AlError> {
    let mut full = serde_yaml_ng::to_value(ExperimentConfig::default())
        .map_err(|e| config_error(origin, e.to_string()))?;
    merge(&mut full, doc);
    Ok(full)
}

/// Overlays `over` on `base`: mappings merge key by key (recursively), any other
/// value of `over` replaces the base's.
fn merge(base: &mut Value, over: Value) {
    match (base, over) {
        (Value::Mapping(b), Value::Mapping(o)) => {
            for (k, v) in o {
                match b.get_mut(&k) {
                    Some(slot) => merge(slot, v),
                    None => {
                        b.insert(k, v);
                    }
                }
            }
        }
        (slot, v) => *slot = v,
    }
}

/// Key paths of the configuration's three worlds: the mission world, the evaluation
/// world and the pretraining source world.
const SIMULATOR_SECTIONS: [&[&str]; 3] = [
    &["simulator"],
    &["evaluation", "simulator"],
    &["pretraining", "simulator"],
];

/// The node of `doc` at the key path `path`, if every key on it is there.
fn node_mut<'a>(doc: &'a mut Value, path: &[&str]) -> Option<&'a mut Value> {
    path.iter().try_fold(doc, |node, key| node.get_mut(*key))
}

/// Makes the relative data paths in `doc` relative to `dir` (the folder of the file
/// that names them), so a base file's paths keep meaning what its author meant.
fn rebase_paths(doc: &mut Value, dir: &Path) {
    let rebase = |v: Option<&mut Value>| {
        if let Some(Value::String(p)) = v
            && !p.is_empty()
            && Path::new(p.as_str()).is_relative()
        {
            *p = dir.join(&*p).to_string_lossy().into_owned();
        }
    };
    for section in SIMULATOR_SECTIONS {
        let Some(sim) = node_mut(doc, section) else {
            continue;
        };
        for world in ["potsdam", "generic"] {
            for key in ["path_to_orthomosaic", "path_to_anno"] {
                rebase(sim.get_mut(world).and_then(|w| w.get_mut(key)));
            }
        }
    }
    rebase(
        doc.get_mut("network")
            .and_then(|n| n.get_mut("path_to_checkpoint")),
    );
}

/// The absolute folder of `origin` (the working directory for a bare file name), so
/// the resolved configuration, and the copy a run folder keeps, holds no path that
/// would change meaning when read from elsewhere.
fn folder_of(origin: &Path) -> Result<PathBuf, AlError> {
    let dir = origin.parent().unwrap_or(Path::new(""));
    let cwd = std::env::current_dir().map_err(|e| AlError::io(Path::new("."), e))?;
    Ok(cwd.join(dir))
}

/// The YAML document of `text` (read from `origin`) with its `extends` chain merged
/// underneath and relative paths made relative to each file's folder.
fn resolve(text: &str, origin: &Path, depth: usize) -> Result<Value, AlError> {
    if depth > MAX_EXTENDS {
        return Err(config_error(
            origin,
            format!("`extends` chain longer than {MAX_EXTENDS} files (a cycle?)"),
        ));
    }
    let mut doc: Value =
        serde_yaml_ng::from_str(text).map_err(|e| config_error(origin, e.to_string()))?;
    if doc.is_null() {
        doc = Value::Mapping(Mapping::new());
    }
    let Value::Mapping(map) = &mut doc else {
        return Err(config_error(origin, "must be a mapping of sections"));
    };
    let base = map.remove("extends");
    let dir = folder_of(origin)?;
    rebase_paths(&mut doc, &dir);
    move_keys(&mut doc, origin)?;
    let mut merged = match base {
        None => return Ok(doc),
        Some(Value::String(name)) if name == DEMO_BASE => {
            resolve(DEMO_YAML, Path::new("<embedded demo.yaml>"), depth + 1)?
        }
        Some(Value::String(file)) => {
            let path = dir.join(file);
            let text = std::fs::read_to_string(&path)
                .map_err(|e| config_error(origin, format!("extends {}: {e}", path.display())))?;
            resolve(&text, &path, depth + 1)?
        }
        Some(other) => {
            return Err(config_error(
                origin,
                format!("extends: {other:?} must be `{DEMO_BASE}` or a file path"),
            ));
        }
    };
    merge(&mut merged, doc);
    Ok(merged)
}

impl ExperimentConfig {
    /// The embedded demo.
    pub fn demo() -> Result<Self, AlError> {
        Self::from_yaml(DEMO_YAML, Path::new("<embedded demo.yaml>"))
    }

    /// Reads and validates a config file (see [`Self::read_file`]).
    pub fn from_file(path: &Path) -> Result<Self, AlError> {
        Self::checked(Self::read_file(path)?, path)
    }

    /// Reads a config file and resolves its `extends` chain, without validating (for
    /// callers that override keys first and then call [`Self::validate`]). Relative
    /// data paths are taken relative to the folder of the file that names them.
    pub fn read_file(path: &Path) -> Result<Self, AlError> {
        let text = std::fs::read_to_string(path).map_err(|e| AlError::io(path, e))?;
        Self::parse(&text, path)
    }

    /// Parses and validates `text`; `path` names it in errors and anchors `extends`.
    pub fn from_yaml(text: &str, path: &Path) -> Result<Self, AlError> {
        Self::checked(Self::parse(text, path)?, path)
    }

    /// [`Self::from_yaml`] without the validation.
    pub fn parse(text: &str, path: &Path) -> Result<Self, AlError> {
        let mut doc = resolve(text, path, 0)?;
        geo_from_orthomosaic(&mut doc, path)?;
        for (section, key, what) in DERIVED_KEYS {
            if doc.get(section).and_then(|s| s.get(key)).is_some() {
                return Err(config_error(
                    path,
                    format!(
                        "{section}.{key} cannot be set: the run seed (`seed`) derives {what}; set `seed` instead"
                    ),
                ));
            }
        }
        let doc = over_defaults(doc, path)?;
        // Through text, not `from_value`, so errors keep the key path (`planner.budget: ...`).
        let text = serde_yaml_ng::to_string(&doc).map_err(|e| config_error(path, e.to_string()))?;
        let mut cfg: Self =
            serde_yaml_ng::from_str(&text).map_err(|e| config_error(path, yaml_reason(&e)))?;
        // Default data paths (no file named them) are relative to the top file.
        let dir = folder_of(path)?;
        for sim in [
            &mut cfg.simulator,
            &mut cfg.evaluation.simulator,
            &mut cfg.pretraining.simulator,
        ] {
            sim.rebase(&dir);
        }
        Ok(cfg)
    }

    fn checked(cfg: Self, path: &Path) -> Result<Self, AlError> {
        cfg.validate().map_err(|cause| AlError::InvalidConfig {
            path: path.to_path_buf(),
            cause,
        })?;
        Ok(cfg)
    }

    /// The resolved configuration as YAML (written to the run folder); it reads back
    /// to the same configuration. The keys the run seed derives are left out.
    pub fn to_yaml(&self) -> Result<String, AlError> {
        let serialise = |e: serde_yaml_ng::Error| AlError::Serialise {
            what: "the configuration",
            reason: e.to_string(),
        };
        let mut doc = serde_yaml_ng::to_value(self).map_err(serialise)?;
        for (section, key, _) in DERIVED_KEYS {
            if let Some(Value::Mapping(m)) = doc.get_mut(section) {
                m.remove(key);
            }
        }
        serde_yaml_ng::to_string(&doc).map_err(serialise)
    }

    /// `text` (a configuration this or an earlier version wrote with
    /// [`Self::to_yaml`]) as this version writes it: keys added since then appear
    /// with their defaults, so two texts of the same configuration compare equal.
    /// The one exception is `synthetic.clutter`: a text without it was written by a
    /// version whose towns are the `by_chance` towns, so it reads as those.
    /// `path` names the text in errors.
    pub fn canonical_yaml(text: &str, path: &Path) -> Result<String, AlError> {
        let mut doc: Value =
            serde_yaml_ng::from_str(text).map_err(|e| config_error(path, e.to_string()))?;
        for section in SIMULATOR_SECTIONS {
            let synthetic = node_mut(&mut doc, section).and_then(|s| s.get_mut("synthetic"));
            if let Some(Value::Mapping(synthetic)) = synthetic
                && !synthetic.contains_key("clutter")
            {
                synthetic.insert("clutter".into(), "by_chance".into());
            }
        }
        let text = serde_yaml_ng::to_string(&doc).map_err(|e| config_error(path, e.to_string()))?;
        Self::parse(&text, path)?.to_yaml()
    }

    /// The mission world's rectangle in metres, origin top-left.
    #[must_use]
    pub fn world_extent(&self) -> ipp_core::Rect {
        ipp_al::experiment::world_extent(&self.simulator)
    }

    /// The sections the active-learning loop reads; `yaml` is [`Self::to_yaml`],
    /// `palette` the mission world's.
    #[must_use]
    pub fn loop_config<'a>(&'a self, yaml: &'a str, palette: &'a Palette) -> LoopConfig<'a> {
        LoopConfig {
            seed: self.seed,
            active_learning: &self.active_learning,
            annotations: &self.annotations,
            geo: self.geo.as_ref(),
            flights: &self.flights,
            partial_labels: false,
            simulator: &self.simulator,
            mapper: &self.mapper,
            planner: &self.planner,
            palette,
            yaml,
        }
    }

    /// Refuses a configuration without a test set for `what` (a comparison, a study),
    /// whose results are test scores.
    pub fn require_test_set(&self, what: &str) -> Result<(), ConfigError> {
        if self.evaluation.enabled {
            Ok(())
        } else {
            Err(ConfigError::new(
                "evaluation.enabled",
                false,
                format!("{what} reports test scores: it needs the evaluation world"),
            ))
        }
    }

    /// The mission world's palette names and the training's ignore class.
    pub fn class_labels(&self) -> Result<ClassLabels, AlError> {
        let palette = self
            .simulator
            .palette()
            .map_err(|e| AlError::World(Box::new(e)))?;
        Ok(ClassLabels {
            names: palette.entries().iter().map(|e| e.name.clone()).collect(),
            ignore_index: Some(self.training.ignore_index),
        })
    }

    /// Checks each section, then that they fit together; the error names the full
    /// key path (`evaluation.simulator.sensor.angle`).
    pub fn validate(&self) -> Result<(), ConfigError> {
        self.simulator.validate().within("simulator")?;
        self.mapper.validate().within("mapper")?;
        self.planner.validate().within("planner")?;
        self.active_learning.validate().within("active_learning")?;
        self.annotations.validate().within("annotations")?;
        self.network.validate().within("network")?;
        if self.annotations.pseudo.use_pseudo_labels {
            self.training.validate_mixed().within("training")?;
        } else {
            self.training.validate().within("training")?;
        }
        self.evaluation.validate().within("evaluation")?;
        self.pretraining.validate().within("pretraining")?;
        if let Some(geo) = &self.geo {
            geo.validate().within("geo")?;
        }
        if self.flights.source.is_real() && self.annotations.annotator == Annotator::Oracle {
            return Err(ConfigError::new(
                "annotations.annotator",
                "oracle",
                "a real flight has no oracle: set `annotations.annotator: person`",
            ));
        }
        let pseudo = &self.annotations.pseudo;
        if pseudo.use_pseudo_labels
            && pseudo.image_source == PseudoImageSource::InBetween
            && !self.mapper.map_continuous_sensor_stream
        {
            return Err(ConfigError::new(
                "annotations.pseudo.image_source",
                "in_between",
                "pseudo-labels the sensor stream's images, which only `mapper.map_continuous_sensor_stream: true` takes (or set `image_source: waypoint`)",
            ));
        }
        if self.flights.source == FlightSource::Replay && self.geo.is_none() {
            return Err(ConfigError::new(
                "flights.source",
                "replay",
                "a real flight needs `geo` (where the world lies) to write the plans a UAV flies",
            ));
        }

        let extent = self.world_extent();
        let world = [extent.width(), extent.height()];
        let [mw, mh] = self.mapper.map_boundary;
        let [gx, gy] = self.mapper.ground_resolution;
        let map = [mw as f64 * gx, mh as f64 * gy];
        ensure(
            (0..2)
                .all(|axis| (world[axis] - map[axis]).abs() <= self.mapper.ground_resolution[axis]),
            "mapper.map_boundary",
            self.mapper.map_boundary,
            &format!(
                "x ground_resolution covers {:.1} x {:.1} m but the world \
                 (simulator.world_range x gsd) is {:.1} x {:.1} m",
                map[0], map[1], world[0], world[1]
            ),
        )?;
        // An invalid palette was reported with the simulator section.
        let classes = self.simulator.palette().map_or(0, |p| p.len());
        for (key, value) in [
            ("mapper.class_number", self.mapper.class_number),
            ("network.num_classes", self.network.num_classes),
        ] {
            ensure(
                value == classes,
                key,
                value,
                &format!("must equal the {classes} classes of the simulator's palette"),
            )?;
        }
        let resolution = self.simulator.sensor.resolution;
        ensure(
            resolution.iter().all(|r| r % 8 == 0),
            "simulator.sensor.resolution",
            resolution,
            "ERFNet needs both sizes divisible by 8",
        )?;
        let camera = ipp_core::Camera::new(&self.simulator.sensor).within("simulator")?;
        self.planner
            .validate_for(&camera, &extent)
            .within("planner")
    }
}

impl EvaluationConfig {
    /// Checks the held-out world and its bands (unless there is none); keys are
    /// relative to the section.
    pub fn validate(&self) -> Result<(), ConfigError> {
        if !self.enabled {
            return Ok(());
        }
        self.simulator.validate().within("simulator")?;
        self.dataset.validate().within("dataset")?;
        at_least("dataset.counts.test_set", self.dataset.counts.test_set, 1)
    }
}

impl PretrainingConfig {
    /// Checks the source world, its dataset and the schedule; keys are relative to the
    /// section.
    pub fn validate(&self) -> Result<(), ConfigError> {
        self.simulator.validate().within("simulator")?;
        self.dataset.validate().within("dataset")?;
        self.training.validate().within("training")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_real_flight_needs_geo_and_a_person_to_label_it() {
        let check = |extra: &str| {
            ExperimentConfig::parse(&format!("extends: demo\n{extra}"), Path::new("t.yaml"))
                .unwrap()
                .validate()
                .map_err(|e| e.to_string())
        };
        let replay = "flights: {source: replay}\n";
        let person = "annotations: {annotator: person}\n";
        let geo = "geo: {origin: [50.7, 7.1, 60.0]}\n";
        let no_geo = check(&format!("{replay}{person}")).unwrap_err();
        assert!(
            no_geo.contains("flights.source") && no_geo.contains("`geo`"),
            "{no_geo}"
        );
        let oracle = check(&format!("{replay}{geo}")).unwrap_err();
        assert!(oracle.contains("annotations.annotator"), "{oracle}");
        check(&format!("{replay}{person}{geo}")).unwrap();
        let bad_geo = check("geo: {origin: [95.0, 7.1, 60.0]}\n").unwrap_err();
        assert!(bad_geo.contains("geo.origin"), "{bad_geo}");
    }

    #[test]
    fn shipped_configs_are_valid() {
        let demo = ExperimentConfig::demo().unwrap();
        // The paper's world, missions and lengths times 0.32, so the missions range over
        // the whole mission world as the paper's do: half as many missions, twice as long.
        assert_eq!(demo.active_learning.num_missions, 5);
        assert_eq!(demo.active_learning.budget, 1200.0);
        assert_eq!(demo.simulator.world_range, [1440, 1440]);
        assert_eq!(demo.mapper.map_boundary, demo.simulator.world_range);
        let paper = ExperimentConfig::from_file(
            &Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/paper.yaml"),
        )
        .unwrap();
        assert_eq!(paper.simulator.world_range, [6000, 6000]);
        assert_eq!(paper.network.num_mc_epistemic, 50);
        let lawnmower = ExperimentConfig::from_file(
            &Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/demo-lawnmower.yaml"),
        )
        .unwrap();
        assert_eq!(lawnmower.planner.kind, ipp_plan::PlannerKind::Lawnmower);
        assert_eq!(lawnmower.active_learning.num_missions, 3);
        assert_eq!(lawnmower.simulator.world_range, demo.simulator.world_range);
        // The demo retrains from the pretrained network as the paper does; its quick twin
        // differs in that alone.
        assert_eq!(
            demo.active_learning.retrain_from,
            ipp_al::RetrainFrom::Pretrained
        );
        let warm = ExperimentConfig::from_file(
            &Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/demo-warm.yaml"),
        )
        .unwrap();
        assert_eq!(
            warm.active_learning,
            ipp_al::ActiveLearningConfig {
                retrain_from: ipp_al::RetrainFrom::PreviousMission,
                ..demo.active_learning.clone()
            }
        );
        assert_eq!(
            (&warm.training, &warm.network, &warm.planner),
            (&demo.training, &demo.network, &demo.planner)
        );
        // Every class is learnable in the demo: a car spans several cells of the
        // encoder's 8x grid, the network is wide enough to learn it, and retraining
        // stops on a plateau in optimiser steps.
        assert_eq!(demo.simulator.gsd, 0.2);
        assert_eq!(demo.pretraining.simulator.gsd, 0.2);
        assert_eq!(demo.evaluation.simulator.gsd, 0.2);
        assert_eq!(demo.mapper.ground_resolution, [0.2, 0.2]);
        assert_eq!(demo.network.width_multiplier, 0.5);
        // A plateau of 3,200 images: 100 steps of 32.
        assert_eq!(
            (demo.training.patience_steps, demo.training.batch_size),
            (Some(100), 32)
        );
        assert_eq!(demo.training.augmentation, ipp_seg::Augmentation::Dihedral);
        let coarse = ExperimentConfig::from_file(
            &Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/demo-coarse.yaml"),
        )
        .unwrap();
        assert_eq!(coarse.simulator.gsd, 0.625);
        assert_eq!(coarse.training.patience_steps, None);
        let converge = ExperimentConfig::from_file(
            &Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/demo-converge.yaml"),
        )
        .unwrap();
        assert_eq!(converge.training.patience_steps, Some(250));
        assert_eq!(
            converge.training.augmentation,
            ipp_seg::Augmentation::Dihedral
        );
        assert_eq!(
            (converge.training.lr, converge.simulator.gsd),
            (coarse.training.lr, coarse.simulator.gsd),
            "the rest is the coarse demo's"
        );
        // The T-RO configs: the demo or paper scale with every T-RO switch on.
        for (file, base) in [("tro-demo.yaml", &demo), ("tro.yaml", &paper)] {
            let tro = ExperimentConfig::from_file(
                &Path::new(env!("CARGO_MANIFEST_DIR"))
                    .join("../../configs")
                    .join(file),
            )
            .unwrap();
            assert_eq!(
                tro.planner.objective_fn,
                ipp_plan::Objective::Representation
            );
            assert!(tro.planner.informed_map_prior && tro.mapper.map_continuous_sensor_stream);
            assert_eq!(tro.mapper.fusion, ipp_map::SemanticFusion::LogOdds);
            assert_eq!(tro.planner.value_rule, ipp_plan::ValueRule::Tro);
            assert_eq!(
                tro.simulator.world_range, base.simulator.world_range,
                "{file}"
            );
            assert_eq!(tro.network, base.network, "{file}");
        }
        // The successor's demo: sparse human and pseudo labels, its stream and planner.
        let ssl = ExperimentConfig::from_file(
            &Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/ssl-demo.yaml"),
        )
        .unwrap();
        let (human, pseudo) = (&ssl.annotations.human, &ssl.annotations.pseudo);
        assert!(human.sparse_annotations && pseudo.use_pseudo_labels);
        assert_eq!(
            (human.pixels_per_image, pseudo.max_pixels_per_image),
            (58, 58)
        );
        assert_eq!(ssl.planner.kind, ipp_plan::PlannerKind::SslFrontier);
        assert_eq!(ssl.mapper.stream_spacing, ipp_map::StreamSpacing::Distance);
        assert_eq!(ssl.network, demo.network);
        // The batch-16 schedule its study ran with, 12 human + 4 pseudo rows a batch.
        assert_eq!(
            (ssl.training.batch_size, ssl.training.pseudo_batch_size),
            (16, 4)
        );
        let batch16 = ExperimentConfig::from_file(
            &Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/demo-batch16.yaml"),
        )
        .unwrap();
        assert_eq!(
            (&batch16.network, &batch16.planner, &batch16.active_learning),
            (&demo.network, &demo.planner, &demo.active_learning)
        );
        assert_eq!(batch16.pretraining.training, demo.pretraining.training);
        assert_eq!(
            ssl.training,
            TrainingConfig {
                pseudo_batch_size: 4,
                ..batch16.training.clone()
            }
        );
        // The study's other two arms differ from it in the labels alone.
        for (file, sparse) in [
            ("ssl-demo-sparse.yaml", true),
            ("ssl-demo-full.yaml", false),
        ] {
            let arm = ExperimentConfig::from_file(
                &Path::new(env!("CARGO_MANIFEST_DIR"))
                    .join("../../configs")
                    .join(file),
            )
            .unwrap();
            assert_eq!(arm.annotations.human.sparse_annotations, sparse, "{file}");
            assert!(!arm.annotations.pseudo.use_pseudo_labels, "{file}");
            let mut same = arm.clone();
            same.annotations = ssl.annotations.clone();
            assert_eq!(same, ssl, "{file}: only `annotations` differs");
        }
        // The paper-scale timing run: the paper's network and images, shorter everywhere.
        let timing = ExperimentConfig::from_file(
            &Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/paper-timing.yaml"),
        )
        .unwrap();
        assert_eq!(timing.network, paper.network);
        assert_eq!(timing.simulator, paper.simulator);
        assert_eq!(timing.active_learning.budget, paper.active_learning.budget);
        assert_eq!(
            (
                timing.active_learning.num_missions,
                timing.training.max_epoch
            ),
            (1, 1)
        );
        let paper_path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/paper.yaml");
        assert!(
            crate::wall_time::estimate(
                crate::wall_time::UnitCosts {
                    flight_s: 1.0,
                    images_per_mission: 1.0,
                    train_image_s: 1.0,
                    validation_image_s: 1.0,
                    test_image_s: 1.0,
                },
                &timing,
                &paper,
                &paper_path
            )
            .is_ok(),
            "paper-timing.yaml times what paper.yaml runs"
        );
        // The YAML written to a run folder reads back to the same configuration.
        let again =
            ExperimentConfig::from_yaml(&demo.to_yaml().unwrap(), Path::new("again")).unwrap();
        assert_eq!(again, demo);
    }

    /// A run folder's text from before a key existed reads as this version's text,
    /// and a real difference stays one.
    #[test]
    fn canonical_yaml_fills_keys_added_since() {
        let current = ExperimentConfig::demo().unwrap().to_yaml().unwrap();
        let mut doc: Value = serde_yaml_ng::from_str(&current).unwrap();
        let Some(Value::Mapping(sensor)) =
            doc.get_mut("simulator").and_then(|s| s.get_mut("sensor"))
        else {
            panic!("the demo's text has simulator.sensor");
        };
        assert!(sensor.remove("frequency").is_some());
        let older = serde_yaml_ng::to_string(&doc).unwrap();
        assert_ne!(older, current);
        let origin = Path::new("run/config.yaml");
        assert_eq!(
            ExperimentConfig::canonical_yaml(&older, origin).unwrap(),
            current
        );
        let other = current.replace("budget: 1200.0", "budget: 900.0");
        assert_ne!(other, current, "the demo's text holds its budget");
        assert_ne!(
            ExperimentConfig::canonical_yaml(&other, origin).unwrap(),
            current
        );
        assert!(ExperimentConfig::canonical_yaml("planner: {no_such_key: 1}", origin).is_err());

        // A text from before `synthetic.clutter` describes the `by_chance` towns.
        let without_clutter: String = current
            .lines()
            .filter(|l| !l.trim_start().starts_with("clutter:"))
            .map(|l| format!("{l}\n"))
            .collect();
        assert_eq!(current.lines().count() - without_clutter.lines().count(), 3);
        let read = ExperimentConfig::canonical_yaml(&without_clutter, origin).unwrap();
        let read = ExperimentConfig::from_yaml(&read, origin).unwrap();
        for synthetic in [
            read.simulator.synthetic,
            read.evaluation.simulator.synthetic,
            read.pretraining.simulator.synthetic,
        ] {
            assert_eq!(synthetic.clutter, ipp_world::ClutterPlacement::ByChance);
        }
    }

    #[test]
    fn missing_keys_are_the_paper_defaults() {
        let paper_yaml = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/paper.yaml");
        let paper = std::fs::read_to_string(&paper_yaml).unwrap();
        // Same origin for both, so default data paths are rebased alike.
        let origin = Path::new("empty.yaml");
        let paper = ExperimentConfig::from_yaml(&paper, origin).unwrap();
        let empty = ExperimentConfig::from_yaml("", origin).unwrap();
        assert_eq!(empty, paper);
        let one =
            ExperimentConfig::from_yaml("active_learning: {budget: 900}", Path::new("x")).unwrap();
        assert_eq!(one.active_learning.budget, 900.0);
        assert_eq!(one.planner.max_iter, paper.planner.max_iter);
    }

    /// The T-RO loop keys: defaults off (the IROS loop), read under their sections, and
    /// a bad stream frequency named by its full key.
    #[test]
    fn tro_prior_stream_and_value_rule_keys() {
        let demo = ExperimentConfig::demo().unwrap();
        assert!(!demo.planner.informed_map_prior && !demo.mapper.map_continuous_sensor_stream);
        assert_eq!(demo.planner.value_rule, ipp_plan::ValueRule::Iros);
        assert_eq!(demo.simulator.sensor.frequency, 0.2);
        let text = "extends: demo\nmapper: {map_continuous_sensor_stream: true}\n\
                    planner: {informed_map_prior: true, value_rule: tro}\n";
        let cfg = ExperimentConfig::from_yaml(text, Path::new("t.yaml")).unwrap();
        assert!(cfg.planner.informed_map_prior && cfg.mapper.map_continuous_sensor_stream);
        assert_eq!(cfg.planner.value_rule, ipp_plan::ValueRule::Tro);
        let text = format!("{text}simulator: {{sensor: {{frequency: -1}}}}\n");
        let err = ExperimentConfig::from_yaml(&text, Path::new("t.yaml"))
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("simulator.sensor.frequency = -1.0: must be positive and finite"),
            "{err}"
        );
    }

    /// `geo: {from_orthomosaic: true, ground_altitude}` takes the corner and heading
    /// of a GeoTIFF mission world; what it cannot use is named.
    #[test]
    fn geo_comes_from_a_geotiff_orthomosaic() {
        use tiff::encoder::{TiffEncoder, colortype};
        use tiff::tags::Tag;
        let tmp = tempfile::tempdir().unwrap();
        let (lat, lon) = (50.72, 7.09);
        let (northing, easting, _) = utm::to_utm_wgs84(lat, lon, 32);
        let write = |name: &str, scale: f64| {
            let file = std::fs::File::create(tmp.path().join(name)).unwrap();
            let mut encoder = TiffEncoder::new(file).unwrap();
            let mut image = encoder.new_image::<colortype::RGB8>(192, 192).unwrap();
            let dir = image.encoder();
            let tie = [0.0, 0.0, 0.0, easting, northing, 0.0];
            dir.write_tag(Tag::Unknown(33922), &tie[..]).unwrap();
            dir.write_tag(Tag::Unknown(33550), &[scale, scale, 0.0][..])
                .unwrap();
            let keys: [u16; 12] = [1, 1, 0, 2, 1024, 0, 1, 1, 3072, 0, 1, 32632];
            dir.write_tag(Tag::Unknown(34735), &keys[..]).unwrap();
            image.write_data(&vec![90u8; 192 * 192 * 3]).unwrap();
        };
        write("ortho.tif", 0.2);
        write("coarse.tif", 0.5);
        image::GrayImage::from_pixel(192, 192, image::Luma([1]))
            .save(tmp.path().join("labels.png"))
            .unwrap();
        let config = |ortho: &str, geo: &str| {
            let path = tmp.path().join("survey.yaml");
            std::fs::write(
                &path,
                format!(
                    "extends: demo\nsimulator:\n  name: generic\n  gsd: 0.2\n  world_range: [192, 192]\n  \
                     generic: {{path_to_orthomosaic: {ortho}, path_to_anno: labels.png, anno_format: index}}\n\
                     mapper: {{map_boundary: [192, 192]}}\ngeo: {geo}\n"
                ),
            )
            .unwrap();
            ExperimentConfig::read_file(&path)
        };
        let cfg = config(
            "ortho.tif",
            "{from_orthomosaic: true, ground_altitude: 61.0}",
        )
        .unwrap();
        let geo = cfg.geo.unwrap();
        assert!(
            (geo.origin[0] - lat).abs() < 1e-6 && (geo.origin[1] - lon).abs() < 1e-6,
            "{geo:?}"
        );
        assert_eq!(geo.origin[2], 61.0);
        // West of zone 32's 9 degree meridian grid north lies west of true north.
        assert!((-1.6..-1.3).contains(&geo.heading_deg), "{geo:?}");
        // The run folder's text holds the numbers and reads back to the same section.
        let again = ExperimentConfig::from_yaml(&cfg.to_yaml().unwrap(), Path::new("again"));
        assert_eq!(again.unwrap().geo, Some(geo));

        for (ortho, geo, needle) in [
            (
                "ortho.tif",
                "{from_orthomosaic: true}",
                "needs geo.ground_altitude",
            ),
            (
                "ortho.tif",
                "{from_orthomosaic: true, ground_altitude: 1, heading_deg: 3}",
                "geo.heading_deg cannot be set",
            ),
            (
                "coarse.tif",
                "{from_orthomosaic: true, ground_altitude: 1}",
                "0.5 x 0.5 m pixels but simulator.gsd is 0.2",
            ),
            (
                "labels.png",
                "{from_orthomosaic: true, ground_altitude: 1}",
                "labels.png",
            ),
        ] {
            let err = config(ortho, geo).unwrap_err().to_string();
            assert!(
                err.contains("geo.from_orthomosaic") && err.contains(needle),
                "{err}"
            );
        }
    }

    #[test]
    fn extends_merges_the_file_over_its_base() {
        let tmp = tempfile::tempdir().unwrap();
        let sub = tmp.path().join("base");
        std::fs::create_dir_all(&sub).unwrap();
        // A base on the demo, with a data path relative to the base's own folder.
        std::fs::write(
            sub.join("base.yaml"),
            "extends: demo\nplanner: {type: lawnmower, budget: 300.0}\nnetwork: {path_to_checkpoint: pre.safetensors}\n",
        )
        .unwrap();
        let child = tmp.path().join("child.yaml");
        std::fs::write(
            &child,
            "extends: base/base.yaml\nseed: 4\nplanner:\n  budget: 200.0\n",
        )
        .unwrap();
        let cfg = ExperimentConfig::from_file(&child).unwrap();
        let demo = ExperimentConfig::demo().unwrap();
        assert_eq!(cfg.seed, 4, "the file's key");
        assert_eq!(
            cfg.active_learning.budget, 200.0,
            "the file overrides its base, in the reference's spelling `planner.budget`"
        );
        assert_eq!(
            cfg.planner.kind,
            ipp_plan::PlannerKind::Lawnmower,
            "the base's key"
        );
        assert_eq!(
            cfg.planner.altitude, demo.planner.altitude,
            "the demo's key"
        );
        assert_eq!(
            (cfg.simulator.gsd, cfg.simulator.synthetic),
            (demo.simulator.gsd, demo.simulator.synthetic)
        );
        assert_eq!(
            cfg.network.path_to_checkpoint,
            Some(sub.join("pre.safetensors")),
            "relative to the file that names it"
        );

        std::fs::write(&child, "extends: base/base.yaml\nplanner: {budgett: 1}\n").unwrap();
        let err = ExperimentConfig::from_file(&child).unwrap_err().to_string();
        assert!(err.contains("planner") && err.contains("budgett"), "{err}");
        std::fs::write(&child, "extends: child.yaml\n").unwrap();
        let err = ExperimentConfig::from_file(&child).unwrap_err().to_string();
        assert!(err.contains("cycle"), "{err}");
        std::fs::write(&child, "extends: nowhere.yaml\n").unwrap();
        let err = ExperimentConfig::from_file(&child).unwrap_err().to_string();
        assert!(err.contains("nowhere.yaml"), "{err}");
    }

    #[test]
    fn keys_the_run_seed_derives_are_refused() {
        for key in ["planner", "training"] {
            let text = format!("extends: demo\n{key}:\n  seed: 5\n");
            let err = ExperimentConfig::from_yaml(&text, Path::new("x.yaml"))
                .unwrap_err()
                .to_string();
            assert!(
                err.contains(&format!("{key}.seed")) && err.contains("run seed"),
                "{err}"
            );
        }
        // The pretraining schedule has no run seed: its seed is the user's.
        let text = "extends: demo\npretraining:\n  training: {seed: 5}\n";
        let cfg = ExperimentConfig::from_yaml(text, Path::new("x.yaml")).unwrap();
        assert_eq!(cfg.pretraining.training.seed, 5);
    }

    #[test]
    fn misfits_that_would_stop_the_first_replan_are_found_at_validation() {
        let text = "extends: demo\nplanner: {type: image, edge_width: 60}\n";
        let err = ExperimentConfig::from_yaml(text, Path::new("x.yaml"))
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("edge_width = 60") && err.contains("96x96"),
            "{err}"
        );
        let text = "extends: demo\nplanner: {starting_position: [2000.0, 30.0, 30.0]}\n";
        let err = ExperimentConfig::from_yaml(text, Path::new("x.yaml"))
            .unwrap_err()
            .to_string();
        assert!(err.contains("planner"), "{err}");
    }

    #[test]
    fn bad_values_are_named_by_their_full_key_path_and_value() {
        for (yaml, message) in [
            (
                "training: {lr: -1}",
                "training.lr = -1.0: must lie in (0, 1] (AdamW moves each weight by about lr per step; typical: 1e-4 to 1e-3)",
            ),
            (
                "evaluation: {simulator: {sensor: {resolution: [0, 96]}}}",
                "evaluation.simulator.sensor.resolution = [0, 96]: both sizes must be positive",
            ),
            (
                "pretraining: {training: {batch_size: 0}}",
                "pretraining.training.batch_size = 0: must be at least 1",
            ),
            (
                "planner: {mcts: {discount_factor: 1.5}}",
                "planner.mcts.discount_factor = 1.5: must lie in (0, 1]",
            ),
            (
                "planner: {uav_specifications: {max_v: 0}}",
                "planner.uav_specifications.max_v = 0.0: must be positive and finite",
            ),
            (
                "network: {num_mc_epistemic: 0}",
                "network.num_mc_epistemic = 0: must be at least 1",
            ),
            (
                "mapper: {prior_variance: .nan}",
                "mapper.prior_variance = NaN: must be positive and finite",
            ),
            (
                "evaluation: {dataset: {counts: {test_set: 0}}}",
                "evaluation.dataset.counts.test_set = 0: must be at least 1",
            ),
            (
                "annotations: {human: {sparse_annotations: true, pixels_per_image: 0}}",
                "annotations.human.pixels_per_image = 0: must be at least 1",
            ),
            (
                "annotations: {human: {sparse_annotations: true, sampling_method: {name: distribution_alignment}}}",
                "annotations.human.sampling_method.name = \"distribution_alignment\": aligns pseudo labels over a set of images; a person's pixels need a per-image sampler",
            ),
            (
                "annotations: {human: {sparse_annotations: true, sampling_method: {kernel_size: 4}}}",
                "annotations.human.sampling_method.kernel_size = 4: must be odd",
            ),
            (
                "annotations: {human: {use_human_labels: false}}",
                "annotations.human.use_human_labels = false: training on pseudo labels alone is not supported: every retraining trains on the annotator's labels, with or without pseudo labels",
            ),
            (
                "annotations: {pseudo: {use_pseudo_labels: true}}",
                "annotations.pseudo.image_source = \"in_between\": pseudo-labels the sensor stream's images, which only `mapper.map_continuous_sensor_stream: true` takes (or set `image_source: waypoint`)",
            ),
            (
                "annotations: {pseudo: {use_pseudo_labels: true, map_replay: true}}",
                "annotations.pseudo.map_replay = true: is not supported: pseudo labels are rendered from the mission's own map and trained on together with the human labels in one retraining",
            ),
            (
                "annotations: {pseudo: {use_pseudo_labels: true, image_source: waypoint, min_pixels_per_image: 9, max_pixels_per_image: 8}}",
                "annotations.pseudo.min_pixels_per_image = 9: must be at most max_pixels_per_image (8)",
            ),
            (
                "annotations: {pseudo: {use_pseudo_labels: true, image_source: waypoint}}\ntraining: {pseudo_batch_size: 32}",
                "training.pseudo_batch_size = 32: must be below batch_size 32 with pseudo labels: every batch keeps a human-labelled image",
            ),
            (
                "annotations: {pseudo: {use_pseudo_labels: true, image_source: waypoint, uncertainty_threshold: 0}}",
                "annotations.pseudo.uncertainty_threshold = 0.0: must be positive and finite",
            ),
        ] {
            let text = format!("extends: demo\n{yaml}\n");
            let err = ExperimentConfig::from_yaml(&text, Path::new("x.yaml")).unwrap_err();
            assert_eq!(err.to_string(), format!("x.yaml: config error: {message}"));
        }
    }

    #[test]
    fn a_partial_section_keeps_the_defaults_of_its_place() {
        let text = "pretraining:\n  simulator: {gsd: 0.3}\nevaluation:\n  dataset: {seed: 5}\n";
        let cfg = ExperimentConfig::from_yaml(text, Path::new("x.yaml")).unwrap();
        let (pretraining, evaluation) = (PretrainingConfig::default(), EvaluationConfig::default());
        assert_eq!(cfg.pretraining.simulator.gsd, 0.3);
        assert_eq!(
            cfg.pretraining.simulator.synthetic, pretraining.simulator.synthetic,
            "the source town, not SimulatorConfig's default"
        );
        assert_eq!(cfg.evaluation.dataset.seed, 5);
        assert_eq!(cfg.evaluation.dataset.counts, evaluation.dataset.counts);
        let cfg =
            ExperimentConfig::from_yaml("network: {dropout_variant: center}", Path::new("x.yaml"))
                .unwrap();
        assert_eq!(
            cfg.network.epistemic_version,
            ipp_seg::DropoutVariant::Center
        );
        let both = "network: {dropout_variant: center, epistemic_version: all}";
        let err = ExperimentConfig::from_yaml(both, Path::new("x.yaml")).unwrap_err();
        assert!(err.to_string().contains("another name"), "{err}");
    }

    /// The mission count and budget read under `planner`, as the reference (and this
    /// project's earlier run folders) spell them, as under `active_learning`; both
    /// spellings in one file are refused, and a bad value names the key it was read as.
    #[test]
    fn mission_count_and_budget_read_in_either_section() {
        let origin = Path::new("x.yaml");
        let reference = "planner: {num_missions: 3, budget: 600}";
        let ours = "active_learning: {num_missions: 3, budget: 600}";
        let a = ExperimentConfig::from_yaml(reference, origin).unwrap();
        assert_eq!(a, ExperimentConfig::from_yaml(ours, origin).unwrap());
        assert_eq!(
            (a.active_learning.num_missions, a.active_learning.budget),
            (3, 600.0)
        );
        let both = "planner: {budget: 600}\nactive_learning: {budget: 600}";
        let err = ExperimentConfig::from_yaml(both, origin)
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("planner.budget is another name of active_learning.budget: set one"),
            "{err}"
        );
        let err = ExperimentConfig::from_yaml("planner: {budget: -5}", origin)
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("active_learning.budget = -5.0: must be positive"),
            "{err}"
        );
        let err = ExperimentConfig::from_yaml("planner: {num_missions: 0}", origin)
            .unwrap_err()
            .to_string();
        assert!(err.contains("active_learning.num_missions = 0"), "{err}");

        // A run folder's configuration from before the move resumes as the same run.
        let demo = ExperimentConfig::demo().unwrap();
        let current = demo.to_yaml().unwrap();
        let mut doc: Value = serde_yaml_ng::from_str(&current).unwrap();
        for key in ["num_missions", "budget"] {
            let Some(Value::Mapping(al)) = doc.get_mut("active_learning") else {
                panic!("the demo's text has active_learning");
            };
            let value = al.remove(key).unwrap();
            let Some(Value::Mapping(planner)) = doc.get_mut("planner") else {
                panic!("the demo's text has planner");
            };
            planner.insert(key.into(), value);
        }
        let older = serde_yaml_ng::to_string(&doc).unwrap();
        assert!(older.contains("budget: 1200.0") && older != current);
        assert_eq!(
            ExperimentConfig::canonical_yaml(&older, origin).unwrap(),
            current
        );
    }

    #[test]
    fn inconsistent_sections_are_named() {
        let text = DEMO_YAML.replace("class_number: 7", "class_number: 5");
        let err = ExperimentConfig::from_yaml(&text, Path::new("x.yaml"))
            .unwrap_err()
            .to_string();
        assert!(err.contains("class_number"), "{err}");
        let text = DEMO_YAML.replace("resolution: [96, 96]   #", "resolution: [90, 96]   #");
        let err = ExperimentConfig::from_yaml(&text, Path::new("x.yaml"))
            .unwrap_err()
            .to_string();
        assert!(err.contains("divisible by 8"), "{err}");
        let text = DEMO_YAML.replace("seed: 0\n", "seed: 0\nplanet: mars\n");
        let err = ExperimentConfig::from_yaml(&text, Path::new("x.yaml"))
            .unwrap_err()
            .to_string();
        assert!(err.contains("planet"), "{err}");
    }
}
