//! `ipp config import`: a configuration of the reference code, the IROS paper's
//! (dmar-bonn/ipp-al `config/config.yaml`) or the T-RO framework's
//! (dmar-bonn/ipp-al-framework `config/config.yaml`), as our experiment YAML.
//!
//! Every key of the input is accounted for, so nothing a user set is lost silently:
//! it is mapped onto our key, dropped as meaningless here (*ignored*: notifications,
//! the groups of unselected simulators and planner types, `task`, `map_name`), or it
//! cannot be mapped. Any key that cannot be mapped fails the import with
//! every such key listed, so a user fixes them all at once. The result is validated
//! as `ipp run` validates its configuration before anything is written.
//!
//! The output holds only the keys the import set; every other key takes its default,
//! the paper-scale values of `configs/paper.yaml`. Relative paths of the input are
//! taken relative to a base folder (the CLI's working directory: the reference's
//! scripts run from their repository root and open paths relative to it) and written
//! absolute, so they keep their meaning wherever the output is stored.

use crate::ExperimentConfig;
use ipp_al::AlError;
use ipp_plan::PlannerKind;
use serde_yaml_ng::{Mapping, Value};
use std::fmt;
use std::path::{Path, PathBuf};

/// The start of every YAML that `ipp config import` writes: how a later import
/// tells its own earlier output (which `--force` may replace) from a user's file.
pub const IMPORT_HEADER: &str = "# Imported by `ipp config import`";

/// Side of an original ISPRS Potsdam tile in pixels: the T-RO `resize_factor` divides it.
const POTSDAM_TILE_PX: f64 = 6000.0;

/// The reference's simulator groups; one of them is selected by `simulator.name`.
const SIMULATORS: [&str; 4] = ["potsdam", "rit18", "flightmare", "weedmap"];

/// The T-RO planner types, each with a group of its own keys inside `planner`.
const TRO_PLANNER_GROUPS: [&str; 7] = [
    "coverage",
    "local_image",
    "frontier",
    "cmaes",
    "discrete_mcts",
    "local_random",
    "global_random",
];

/// The reference counts frontier candidates in contour points, our key is metres:
/// copying the number would change its meaning, so our key keeps the paper's 15 m.
const FRONTIER_STEP_WHY: &str = "counts contour points in the reference code; our planner.frontier_step_size is metres and keeps the paper's 15 m";

/// Which reference wrote the file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Layout {
    /// dmar-bonn/ipp-al: flat `planner` keys, `orth_tile_list`, `resize` in pixels.
    Iros,
    /// dmar-bonn/ipp-al-framework: one `planner` group per type, `ortho_tile_list`,
    /// `resize_factor`, and switches of the T-RO features.
    Tro,
    /// dmar-bonn/ipp-ssl (RA-L 2024): the T-RO layout with an `annotations` section
    /// (sparse human and pseudo labels).
    Ssl,
}

impl fmt::Display for Layout {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::Iros => "IROS (dmar-bonn/ipp-al)",
            Self::Tro => "T-RO (dmar-bonn/ipp-al-framework)",
            Self::Ssl => "RA-L 2024 (dmar-bonn/ipp-ssl)",
        })
    }
}

/// A reference key that is not carried over, and why.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Dropped {
    /// Dotted key path in the reference file, e.g. `planner.foo`.
    pub key: String,
    /// Why: what makes it meaningless here, or what has no counterpart (with the
    /// value when that is what cannot be mapped).
    pub why: String,
}

impl fmt::Display for Dropped {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} ({})", self.key, self.why)
    }
}

/// What became of the bayesian_erfnet network YAML named by `network.path_to_config`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum NetworkFile {
    /// Read; its model and training keys were carried over.
    Read {
        /// The network YAML (a relative path joined to the import's base folder).
        path: PathBuf,
        /// `their key -> our key` (e.g. `train.lr -> training.lr`) for every key taken.
        taken: Vec<String>,
    },
    /// Named but not there: the network and training keys keep their defaults.
    Missing {
        /// The path looked for.
        path: PathBuf,
    },
}

/// A converted configuration and the account of the keys that were not carried over.
#[derive(Debug, Clone)]
pub struct Imported {
    /// Which reference wrote the input.
    pub layout: Layout,
    /// The configuration the output parses to (validated).
    pub config: ExperimentConfig,
    /// The output file's text: our experiment YAML with the imported keys only.
    pub yaml: String,
    /// Keys with no meaning here.
    pub ignored: Vec<Dropped>,
    /// The network YAML, when `network.path_to_config` names one.
    pub network_file: Option<NetworkFile>,
    /// What the user should know about the result (a checkpoint to convert, sections
    /// the reference does not describe).
    pub notes: Vec<String>,
}

/// Why an import failed; nothing is written then.
#[derive(Debug, thiserror::Error)]
pub enum ImportError {
    /// The reference configuration cannot be read.
    #[error("{}: {cause}", path.display())]
    Io {
        /// The input file.
        path: PathBuf,
        /// The operating system's error.
        cause: std::io::Error,
    },
    /// The input does not parse as YAML.
    #[error("{}: not YAML: {reason}", path.display())]
    Yaml {
        /// The input file.
        path: PathBuf,
        /// The parser's message, with its line and column.
        reason: String,
    },
    /// YAML, but not a reference configuration: not a mapping, or neither a `planner`
    /// nor a `simulator` section.
    #[error("{}: not a reference configuration: {reason}", path.display())]
    NotReference {
        /// The input file.
        path: PathBuf,
        /// Which of the two it is.
        reason: String,
    },
    /// The network YAML named by `network.path_to_config` exists but cannot be read.
    #[error("network.path_to_config {}: {reason}", path.display())]
    NetworkConfig {
        /// The network YAML.
        path: PathBuf,
        /// The read or parse error.
        reason: String,
    },
    /// Every key that has no counterpart here, with its path and why.
    #[error(
        "{} ({layout} layout): {} key(s) cannot be mapped: {}",
        path.display(),
        keys.len(),
        keys.iter().map(ToString::to_string).collect::<Vec<_>>().join("; ")
    )]
    Unmapped {
        /// The input file.
        path: PathBuf,
        /// The layout it was read as.
        layout: Layout,
        /// Every key that cannot be mapped, each with why.
        keys: Vec<Dropped>,
    },
    /// The result fails our validation; `from` names the reference key that set the
    /// offending value when one did.
    #[error(
        "the imported configuration is invalid: {cause}{}",
        from.as_ref().map(|k| format!(" (imported from {k})")).unwrap_or_default()
    )]
    Invalid {
        /// Boxed: the loop's error is large and this one travels in every `Result`.
        cause: Box<AlError>,
        /// The reference key (`planner.budget`, or `train.lr of FILE` for the network
        /// YAML) whose value our validation refused; `None` when no imported key set it.
        from: Option<String>,
    },
}

/// Reads `path` and imports it (see [`import_str`]).
pub fn import_file(path: &Path, base: &Path) -> Result<Imported, ImportError> {
    let text = std::fs::read_to_string(path).map_err(|cause| ImportError::Io {
        path: path.to_owned(),
        cause,
    })?;
    import_str(&text, path, base)
}

/// Converts the reference configuration `text` (named `origin` in messages); relative
/// paths in it (data, checkpoint, network YAML) are taken relative to `base`.
pub fn import_str(text: &str, origin: &Path, base: &Path) -> Result<Imported, ImportError> {
    let doc: Value = serde_yaml_ng::from_str(text).map_err(|e| ImportError::Yaml {
        path: origin.to_owned(),
        reason: e.to_string(),
    })?;
    let not_reference = |reason: &str| ImportError::NotReference {
        path: origin.to_owned(),
        reason: reason.to_owned(),
    };
    if !doc.is_mapping() {
        return Err(not_reference("must be a mapping of sections"));
    }
    if doc.get("planner").is_none() && doc.get("simulator").is_none() {
        return Err(not_reference(
            "it has neither a `planner` nor a `simulator` section",
        ));
    }
    let layout = detect(&doc);
    let mut im = Importer::new(doc, layout, base);
    im.mapper();
    im.simulator();
    im.planner();
    let network_file = im
        .network()
        .map_err(|(path, reason)| ImportError::NetworkConfig { path, reason })?;
    im.annotations();
    im.ignore(&["notifications"], "Telegram/Slack notifications");
    for key in im.src.leftover() {
        im.unmapped.push(Dropped {
            key,
            why: format!("not a key of the {layout} layout"),
        });
    }
    if !im.unmapped.is_empty() {
        return Err(ImportError::Unmapped {
            path: origin.to_owned(),
            layout,
            keys: im.unmapped,
        });
    }
    let note = format!(
        "evaluation and pretraining keep their defaults (synthetic towns): the reference configuration does not describe them; point evaluation.simulator at {} to test on real data",
        im.held_out
    );
    im.notes.push(note);
    let body =
        serde_yaml_ng::to_string(&Value::Mapping(im.out)).map_err(|e| ImportError::Invalid {
            cause: Box::new(AlError::Serialise {
                what: "the imported configuration",
                reason: e.to_string(),
            }),
            from: None,
        })?;
    let yaml = format!(
        "{IMPORT_HEADER} from {} ({layout} layout).\n\
         # Every key not written here takes its default (configs/paper.yaml).\n{body}",
        origin.display()
    );
    let config = ExperimentConfig::from_yaml(&yaml, origin).map_err(|cause| {
        let from = imported_from(&cause, &im.origins);
        ImportError::Invalid {
            cause: Box::new(cause),
            from,
        }
    })?;
    Ok(Imported {
        layout,
        config,
        yaml,
        ignored: im.ignored,
        network_file,
        notes: im.notes,
    })
}

/// The successor's `annotations` section marks its layout; the T-RO layout has keys the
/// IROS one lacks; anything else reads as IROS.
fn detect(doc: &Value) -> Layout {
    if doc.get("annotations").is_some_and(Value::is_mapping) {
        return Layout::Ssl;
    }
    let planner = doc.get("planner");
    let in_planner = |key: &str| planner.and_then(|p| p.get(key));
    let tro_planner = ["objective_fn", "score_fn", "informed_map_prior"]
        .iter()
        .any(|&k| in_planner(k).is_some())
        || TRO_PLANNER_GROUPS
            .iter()
            .any(|&g| in_planner(g).is_some_and(Value::is_mapping));
    let tro_simulator = doc
        .get("simulator")
        .and_then(Value::as_mapping)
        .is_some_and(|s| {
            s.values()
                .any(|g| g.get("ortho_tile_list").is_some() || g.get("resize_factor").is_some())
        });
    let tro_mapper = doc
        .get("mapper")
        .and_then(|m| m.get("map_continuous_sensor_stream"))
        .is_some();
    if tro_planner || tro_simulator || tro_mapper {
        Layout::Tro
    } else {
        Layout::Iros
    }
}

/// The reference key whose value our validation refused, when the import set it.
fn imported_from(cause: &AlError, origins: &[(String, String)]) -> Option<String> {
    let text = match cause {
        AlError::InvalidConfig { cause, .. } => cause.key.clone(),
        other => other.to_string(),
    };
    origins
        .iter()
        .filter(|(ours, _)| text.contains(ours.as_str()))
        .max_by_key(|(ours, _)| ours.len())
        .map(|(_, theirs)| theirs.clone())
}

/// A key as written (YAML allows non-string keys).
fn key_name(k: &Value) -> String {
    match k {
        Value::String(s) => s.clone(),
        other => serde_yaml_ng::to_string(other)
            .map(|s| s.trim().to_owned())
            .unwrap_or_default(),
    }
}

/// A value as one line for messages.
fn show(v: &Value) -> String {
    match v {
        // A list as written in flow style, `[200, 200]`, not `- 200 - 200`.
        Value::Sequence(items) => {
            format!(
                "[{}]",
                items.iter().map(show).collect::<Vec<_>>().join(", ")
            )
        }
        _ => serde_yaml_ng::to_string(v)
            .map(|s| s.trim().replace('\n', " "))
            .unwrap_or_default(),
    }
}

/// `prefix` followed by `rest`, as a key path.
fn at<'p>(prefix: &[&'p str], rest: &[&'p str]) -> Vec<&'p str> {
    [prefix, rest].concat()
}

/// The input document. Every key the mapping reads is removed from it, so what is
/// left at the end is exactly what could not be mapped.
struct Source {
    doc: Value,
}

impl Source {
    fn take(&mut self, path: &[&str]) -> Option<Value> {
        let (last, parents) = path.split_last()?;
        let mut node = &mut self.doc;
        for key in parents {
            node = node.as_mapping_mut()?.get_mut(*key)?;
        }
        node.as_mapping_mut()?.shift_remove(*last)
    }

    /// Whether `path` holds a value other than null.
    fn has(&self, path: &[&str]) -> bool {
        path.iter()
            .try_fold(&self.doc, |node, key| node.as_mapping()?.get(*key))
            .is_some_and(|v| !v.is_null())
    }

    /// The dotted path of every value left that is not a mapping.
    fn leftover(&self) -> Vec<String> {
        fn walk(v: &Value, prefix: &str, out: &mut Vec<String>) {
            match v.as_mapping() {
                Some(m) => {
                    for (k, v) in m {
                        let key = key_name(k);
                        let path = if prefix.is_empty() {
                            key
                        } else {
                            format!("{prefix}.{key}")
                        };
                        walk(v, &path, out);
                    }
                }
                None => out.push(prefix.to_owned()),
            }
        }
        let mut out = Vec::new();
        walk(&self.doc, "", &mut out);
        out
    }
}

/// Builds our YAML from the reference document.
struct Importer<'a> {
    src: Source,
    layout: Layout,
    base: &'a Path,
    out: Mapping,
    /// `(our key, their key)` of every value copied, to name the source of a refused value.
    origins: Vec<(String, String)>,
    ignored: Vec<Dropped>,
    unmapped: Vec<Dropped>,
    notes: Vec<String>,
    /// What the evaluation should be pointed at: real data of the selected world.
    held_out: &'static str,
}

impl<'a> Importer<'a> {
    fn new(doc: Value, layout: Layout, base: &'a Path) -> Self {
        Self {
            src: Source { doc },
            layout,
            base,
            out: Mapping::new(),
            origins: Vec::new(),
            ignored: Vec::new(),
            unmapped: Vec::new(),
            notes: Vec::new(),
            held_out: "held-out Potsdam tiles",
        }
    }

    /// Sets our key `to` (a path of mappings created as needed).
    fn set(&mut self, to: &[&str], value: Value) {
        let Some((last, parents)) = to.split_last() else {
            return;
        };
        let mut node = &mut self.out;
        for key in parents {
            if !node.contains_key(*key) {
                node.insert((*key).into(), Value::Mapping(Mapping::new()));
            }
            node = match node.get_mut(*key) {
                Some(Value::Mapping(m)) => m,
                _ => return,
            };
        }
        node.insert((*last).into(), value);
    }

    /// Moves their `from` to our `to`, when present; whether it was.
    fn copy(&mut self, from: &[&str], to: &[&str]) -> bool {
        match self.src.take(from) {
            Some(v) => {
                self.imported(from, to, v);
                true
            }
            None => false,
        }
    }

    fn imported(&mut self, from: &[&str], to: &[&str], v: Value) {
        self.set(to, v);
        self.origins.push((to.join("."), from.join(".")));
    }

    /// Moves a path value, made absolute against the base folder.
    fn copy_path(&mut self, from: &[&str], to: &[&str]) {
        match self.src.take(from) {
            None | Some(Value::Null) => {}
            Some(Value::String(p)) => {
                let path = self.base.join(p);
                self.imported(from, to, path.to_string_lossy().into_owned().into());
            }
            Some(other) => self.unmappable(from, format!("= {}: expected a path", show(&other))),
        }
    }

    fn ignore(&mut self, path: &[&str], why: &str) {
        if self.src.take(path).is_some() {
            self.ignored.push(Dropped {
                key: path.join("."),
                why: why.to_owned(),
            });
        }
    }

    fn unmappable(&mut self, path: &[&str], why: impl Into<String>) {
        self.unmapped.push(Dropped {
            key: path.join("."),
            why: why.into(),
        });
    }

    fn mapper(&mut self) {
        self.ignore(
            &["mapper", "map_name"],
            "a name for the reference's output files; ours are named by the run folder",
        );
        for key in [
            "map_boundary",
            "ground_resolution",
            "class_number",
            "map_continuous_sensor_stream",
        ] {
            self.copy(&["mapper", key], &["mapper", key]);
        }
    }

    fn simulator(&mut self) {
        self.ignore(
            &["simulator", "task"],
            "the reference's task switch; semantic segmentation is the only task here",
        );
        let name = match self.src.take(&["simulator", "name"]) {
            None => None,
            Some(Value::String(name)) => Some(name),
            Some(other) => {
                self.unmappable(
                    &["simulator", "name"],
                    format!("= {}: expected a simulator name", show(&other)),
                );
                None
            }
        };
        for group in SIMULATORS {
            if Some(group) != name.as_deref() {
                self.ignore(&["simulator", group], "group of an unselected simulator");
            }
        }
        let Some(name) = name else { return };
        match (name.as_str(), self.layout) {
            ("potsdam", _) => self.potsdam(),
            ("rit18", Layout::Tro) => self.rit18(),
            (name, _) => {
                let why = if name == "rit18" {
                    "the IROS rit18 group names no label image: import the T-RO framework's config/config_rit18.yaml".to_owned()
                } else {
                    format!("no {name} world loader here (potsdam, and T-RO rit18, are supported)")
                };
                self.unmappable(&["simulator", "name"], format!("= {name}: {why}"));
                self.src.take(&["simulator", name]);
            }
        }
    }

    /// The selected group's `gsd`, `world_range` and camera, which sit once under our
    /// `simulator`; returns the keys taken.
    fn world_keys(&mut self, group: &[&str]) -> Vec<String> {
        let mut taken = Vec::new();
        for key in ["gsd", "world_range"] {
            if self.copy(&at(group, &[key]), &["simulator", key]) {
                taken.push(format!("{key} -> simulator.{key}"));
            }
        }
        for key in ["resolution", "angle", "frequency"] {
            if self.copy(&at(group, &["sensor", key]), &["simulator", "sensor", key]) {
                taken.push(format!("sensor.{key} -> simulator.sensor.{key}"));
            }
        }
        taken
    }

    fn potsdam(&mut self) {
        let group = ["simulator", "potsdam"];
        self.imported(
            &["simulator", "name"],
            &["simulator", "name"],
            "potsdam".into(),
        );
        self.world_keys(&group);
        for key in ["path_to_orthomosaic", "path_to_anno"] {
            self.copy_path(&at(&group, &[key]), &["simulator", "potsdam", key]);
        }
        let tiles = match self.layout {
            Layout::Iros => "orth_tile_list",
            Layout::Tro | Layout::Ssl => "ortho_tile_list",
        };
        self.copy(
            &at(&group, &[tiles]),
            &["simulator", "potsdam", "orth_tile_list"],
        );
        self.copy(
            &at(&group, &["resize_flag"]),
            &["simulator", "potsdam", "resize_flag"],
        );
        match self.layout {
            Layout::Iros => {
                self.copy(
                    &at(&group, &["resize"]),
                    &["simulator", "potsdam", "resize"],
                );
            }
            Layout::Tro | Layout::Ssl => self.resize_factor(&at(&group, &["resize_factor"])),
        }
    }

    /// The T-RO `rit18` group (one orthomosaic and a grey label image of RIT-18's 19
    /// label values) onto our generic loader: index labels through the merge into 6
    /// classes that the T-RO training applies (`ipp_world::rit18_class_merge`), with
    /// their palette. What it took and set is a note, which the CLI prints.
    fn rit18(&mut self) {
        let group = ["simulator", "rit18"];
        let name = ["simulator", "name"];
        self.imported(&name, &name, "generic".into());
        let mut taken = self.world_keys(&group);
        for key in ["path_to_orthomosaic", "path_to_anno"] {
            let from = at(&group, &[key]);
            if self.src.has(&from) {
                self.copy_path(&from, &["simulator", "generic", key]);
                taken.push(format!("{key} -> simulator.generic.{key}"));
            } else {
                self.src.take(&from);
                self.unmappable(
                    &from,
                    "missing: the rit18 world is this image pair (config_rit18.yaml names worlds/rit18/rgb_ortho.png and anno_ortho.png)",
                );
            }
        }
        let (flag, factor) = (at(&group, &["resize_flag"]), at(&group, &["resize_factor"]));
        match self.src.take(&flag) {
            None => self.ignore(&factor, "unused without resize_flag"),
            Some(Value::Bool(false)) => {
                self.ignored.push(Dropped {
                    key: flag.join("."),
                    why: "false: the images are read at their size, as here".to_owned(),
                });
                self.ignore(&factor, "unused while resize_flag is false");
            }
            Some(other) => {
                self.unmappable(
                    &flag,
                    format!(
                        "= {}: the generic loader reads the images at their size; resize both beforehand and set world_range",
                        show(&other)
                    ),
                );
                self.src.take(&factor);
            }
        }
        let generic = |key| ["simulator", "generic", key];
        self.imported(&name, &generic("anno_format"), "index".into());
        for (key, value) in [
            (
                "palette",
                serde_yaml_ng::to_value(ipp_world::rit18_palette()),
            ),
            (
                "class_merge",
                serde_yaml_ng::to_value(ipp_world::rit18_class_merge()),
            ),
        ] {
            match value {
                Ok(v) => self.imported(&name, &generic(key), v),
                Err(e) => self.unmappable(&name, format!("= rit18: cannot write {key}: {e}")),
            }
        }
        self.held_out = "held-out RIT-18 data (another orthomosaic with the same simulator.generic palette and class_merge; the synthetic towns have the 7 Potsdam classes, not these 6)";
        self.notes.push(format!(
            "simulator.rit18 -> simulator.generic: took {}; set anno_format: index, the 6 merged RIT-18 classes as palette and class_merge (the T-RO training's merge of the 19 RIT-18 label values; unlisted values load as ignore); the orthomosaic's first three bands are its RGB (set simulator.generic.bands for a multispectral TIFF)",
            taken.join(", ")
        ));
    }

    /// T-RO `resize_factor` f: each 6000 px tile becomes 6000 / f px, our `resize`.
    fn resize_factor(&mut self, from: &[&str]) {
        let Some(v) = self.src.take(from) else { return };
        let side = v
            .as_f64()
            .filter(|f| *f > 0.0 && f.is_finite())
            .map(|f| POTSDAM_TILE_PX / f)
            .filter(|px| (px - px.round()).abs() < 1e-9 && *px >= 1.0);
        match side {
            Some(px) => {
                let px = Value::from(px.round() as u64);
                self.imported(
                    from,
                    &["simulator", "potsdam", "resize"],
                    Value::Sequence(vec![px.clone(), px]),
                );
            }
            None => self.unmappable(
                from,
                format!(
                    "= {}: must divide the {POTSDAM_TILE_PX} px tile side into whole pixels",
                    show(&v)
                ),
            ),
        }
    }

    fn planner(&mut self) {
        // The loop reads the mission count and budget, so they sit in its section.
        for key in ["num_missions", "budget"] {
            self.copy(&["planner", key], &["active_learning", key]);
        }
        for key in ["altitude", "starting_position"] {
            self.copy(&["planner", key], &["planner", key]);
        }
        for key in ["max_v", "max_a"] {
            let path = ["planner", "uav_specifications", key];
            self.copy(&path, &path);
        }
        let kind = self.planner_type();
        match self.layout {
            Layout::Iros => {
                for key in [
                    "step_size",
                    "step_sizes",
                    "lattice_step_size",
                    "horizon_length",
                    "max_iter",
                    "population_size",
                    "sigma0",
                    "edge_width",
                ] {
                    self.copy(&["planner", key], &["planner", key]);
                }
                self.ignore(&["planner", "frontier_step_size"], FRONTIER_STEP_WHY);
            }
            Layout::Tro | Layout::Ssl => {
                self.tro_features();
                for group in TRO_PLANNER_GROUPS {
                    match &kind {
                        // An unknown type is reported already; its group says nothing more.
                        Some((name, None)) if name.as_str() == group => {
                            self.src.take(&["planner", group]);
                        }
                        Some((name, Some(_))) if name.as_str() == group => self.tro_group(group),
                        _ => {
                            self.ignore(&["planner", group], "group of an unselected planner type")
                        }
                    }
                }
            }
        }
    }

    /// `planner.type` as written (lowercase) and our planner, when there is one.
    fn planner_type(&mut self) -> Option<(String, Option<PlannerKind>)> {
        let path = ["planner", "type"];
        match self.src.take(&path)? {
            Value::String(name) => {
                let lower = name.trim().to_ascii_lowercase();
                match PlannerKind::parse(&name) {
                    Ok(kind) => {
                        // The successor flies its own frontier rule and coverage points.
                        let kind = match (self.layout, kind) {
                            (Layout::Ssl, PlannerKind::Frontier) => PlannerKind::SslFrontier,
                            (Layout::Ssl, PlannerKind::Lawnmower) => {
                                self.set(&["planner", "coverage_variant"], "ssl".into());
                                kind
                            }
                            _ => kind,
                        };
                        self.imported(&path, &path, kind.name().into());
                        Some((lower, Some(kind)))
                    }
                    Err(e) => {
                        self.unmappable(&path, format!("= {name}: {e}"));
                        Some((lower, None))
                    }
                }
            }
            other => {
                self.unmappable(
                    &path,
                    format!("= {}: expected a planner name", show(&other)),
                );
                None
            }
        }
    }

    /// The T-RO planner switches: objective, score function, informed prior.
    fn tro_features(&mut self) {
        let objective = ["planner", "objective_fn"];
        match self.src.take(&objective) {
            // The successor's name of the T-RO `uncertainty` objective.
            Some(Value::String(name)) if name == "epistemic_uncertainty" => {
                self.imported(&objective, &objective, "uncertainty".into());
            }
            Some(v) => self.imported(&objective, &objective, v),
            None => {}
        }
        for key in ["score_fn", "informed_map_prior"] {
            self.copy(&["planner", key], &["planner", key]);
        }
    }

    /// The successor's `annotations` (`human` and `pseudo`: the same keys here), its
    /// logging switch and the sensor keys its code does not read.
    fn annotations(&mut self) {
        if self.layout != Layout::Ssl {
            return;
        }
        let leaves = |v: &Value| {
            let mut out = Vec::new();
            let mut stack = vec![(Vec::<String>::new(), v.clone())];
            while let Some((path, v)) = stack.pop() {
                match v {
                    Value::Mapping(m) => {
                        for (k, v) in m {
                            let mut p = path.clone();
                            p.push(key_name(&k));
                            stack.push((p, v));
                        }
                    }
                    _ => out.push(path),
                }
            }
            out.sort();
            out
        };
        let section = self.src.doc.get("annotations").cloned().unwrap_or_default();
        for path in leaves(&section) {
            let full: Vec<&str> = std::iter::once("annotations")
                .chain(path.iter().map(String::as_str))
                .collect();
            self.copy(&full, &full);
        }
        // The successor's stream is spaced by distance, the T-RO one by sensor periods.
        self.set(&["mapper", "stream_spacing"], "distance".into());
        self.notes.push(
            "mapper.stream_spacing: distance, the successor's sensor stream (an image every max_v / frequency metres of a hop)".into(),
        );
        self.ignore(
            &["logging", "verbose"],
            "the reference's switch for writing the maps and paths, which every run here writes",
        );
        for group in SIMULATORS {
            for key in ["orientation", "vertical_displacement"] {
                self.ignore(
                    &["simulator", group, "sensor", key],
                    "read nowhere in the reference code: the camera looks straight down",
                );
            }
        }
        // The successor's frontier planner scores with a camera of its own; ours with
        // the mission camera, so equal values carry over and others cannot.
        for (key, camera) in [
            ("sensor_angle", "angle"),
            ("sensor_resolution", "resolution"),
        ] {
            let path = ["planner", "frontier", key];
            let Some(theirs) = self.src.take(&path) else {
                continue;
            };
            let ours = self
                .out
                .get("simulator")
                .and_then(|s| s.get("sensor"))
                .and_then(|s| s.get(camera));
            if ours == Some(&theirs) {
                self.ignored.push(Dropped {
                    key: path.join("."),
                    why: format!("equal to simulator.sensor.{camera}, the camera the frontier planner scores with"),
                });
            } else {
                self.unmappable(
                    &path,
                    format!(
                        "= {}: the frontier planner scores with the mission camera (simulator.sensor.{camera}), which differs",
                        show(&theirs)
                    ),
                );
            }
        }
        // The successor's planning prior of never-observed cells (T-RO: 0.1).
        self.set(&["planner", "unknown_uncertainty"], 0.2.into());
        self.notes.push(
            "planner.unknown_uncertainty: 0.2, the successor's value of a never-observed cell; planner.type frontier is its frontier planner (ssl-frontier) and coverage its lawnmower (coverage_variant: ssl)".into(),
        );
    }

    /// The keys of the selected T-RO planner type's group.
    fn tro_group(&mut self, group: &str) {
        let g = ["planner", group];
        let same = |keys: &'static [&'static str]| keys.iter().map(|k| (*k, vec!["planner", *k]));
        let mapped: Vec<(&str, Vec<&str>)> = match group {
            "coverage" => same(&["step_sizes"]).collect(),
            "local_image" => same(&["step_size", "edge_width"]).collect(),
            "cmaes" => same(&[
                "lattice_step_size",
                "horizon_length",
                "max_iter",
                "population_size",
                "sigma0",
            ])
            .collect(),
            "discrete_mcts" => [
                "discount_factor",
                "exploration_constant",
                "eps_greedy_prob",
                "num_simulations",
                "step_sizes",
            ]
            .iter()
            .map(|k| (*k, vec!["planner", "mcts", *k]))
            .chain(same(&["horizon_length"]))
            .collect(),
            "local_random" => vec![("step_size", vec!["planner", "local_random", "step_size"])],
            "global_random" => ["min_radius", "max_radius"]
                .iter()
                .map(|k| (*k, vec!["planner", "global_random", *k]))
                .collect(),
            _ => Vec::new(),
        };
        for (key, to) in mapped {
            self.copy(&at(&g, &[key]), &to);
        }
        match (group, self.layout) {
            // The successor's planner counts contour points too.
            ("frontier", Layout::Ssl) => {
                self.copy(
                    &at(&g, &["step_size"]),
                    &["planner", "ssl_frontier", "step_size"],
                );
            }
            ("frontier", _) => self.ignore(&at(&g, &["step_size"]), FRONTIER_STEP_WHY),
            _ => {}
        }
    }

    /// `network`, and the network YAML it names; `Err((file, reason))` when that file
    /// exists but cannot be read as YAML.
    fn network(&mut self) -> Result<Option<NetworkFile>, (PathBuf, String)> {
        for key in ["num_mc_epistemic", "ensemble_model", "num_models"] {
            self.copy(&["network", key], &["network", key]);
        }
        let ckpt = ["network", "path_to_checkpoint"];
        match self.src.take(&ckpt) {
            None | Some(Value::Null) => {}
            Some(Value::String(p)) => {
                let given = self.base.join(&p);
                let ours = if given.extension().is_some_and(|e| e == "ckpt") {
                    let converted = given.with_extension("safetensors");
                    self.notes.push(format!(
                        "network.path_to_checkpoint: {p} is a PyTorch Lightning checkpoint; convert it with `ipp checkpoint import {} --out {}` before running",
                        given.display(),
                        converted.display()
                    ));
                    converted
                } else {
                    given
                };
                self.imported(&ckpt, &ckpt, ours.to_string_lossy().into_owned().into());
            }
            Some(other) => self.unmappable(&ckpt, format!("= {}: expected a path", show(&other))),
        }
        let aleatoric = ["network", "aleatoric_model"];
        match self.src.take(&aleatoric) {
            None => {}
            Some(Value::Bool(false)) => self.ignored.push(Dropped {
                key: aleatoric.join("."),
                why: "false: our network has no aleatoric head either".to_owned(),
            }),
            Some(Value::Bool(true)) => self.unmappable(
                &aleatoric,
                "= true: the aleatoric (heteroscedastic) head is not implemented",
            ),
            Some(other) => self.unmappable(
                &aleatoric,
                format!("= {}: expected true or false", show(&other)),
            ),
        }
        let config = ["network", "path_to_config"];
        match self.src.take(&config) {
            None | Some(Value::Null) => Ok(None),
            Some(Value::String(p)) => {
                let path = self.base.join(p);
                self.network_yaml(&path).map(Some)
            }
            Some(other) => {
                self.unmappable(&config, format!("= {}: expected a path", show(&other)));
                Ok(None)
            }
        }
    }

    /// The model and training keys of a bayesian_erfnet YAML; its other keys (data
    /// paths, transformations, logging) describe its own training runs, not ours.
    fn network_yaml(&mut self, path: &Path) -> Result<NetworkFile, (PathBuf, String)> {
        let text = match std::fs::read_to_string(path) {
            Ok(text) => text,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                return Ok(NetworkFile::Missing {
                    path: path.to_owned(),
                });
            }
            Err(e) => return Err((path.to_owned(), e.to_string())),
        };
        let doc: Value =
            serde_yaml_ng::from_str(&text).map_err(|e| (path.to_owned(), e.to_string()))?;
        let keys: [(&[&str], &[&str]); 11] = [
            (&["model", "num_classes"], &["network", "num_classes"]),
            (
                &["model", "epistemic_version"],
                &["network", "epistemic_version"],
            ),
            (&["model", "dropout_prob"], &["network", "dropout_prob"]),
            (&["train", "lr"], &["training", "lr"]),
            (&["train", "batch_size"], &["training", "batch_size"]),
            (&["train", "max_epoch"], &["training", "max_epoch"]),
            (&["train", "patience"], &["training", "patience"]),
            // The successor's split of every batch between human and pseudo labels.
            (
                &["data", "batch_size", "total"],
                &["training", "batch_size"],
            ),
            (
                &["data", "batch_size", "pseudo"],
                &["training", "pseudo_batch_size"],
            ),
            (
                &["loss", "uniform_label_smoothing"],
                &["training", "pseudo_label_smoothing"],
            ),
            (
                &["loss", "uncertainty_aware_label_smoothing"],
                &["training", "pseudo_uncertainty_smoothing"],
            ),
        ];
        let name = path.display().to_string();
        let mut taken = Vec::new();
        for (from, to) in keys {
            let Some(v) = from
                .iter()
                .try_fold(&doc, |node, key| node.as_mapping()?.get(*key))
            else {
                continue;
            };
            let (theirs, ours) = (from.join("."), to.join("."));
            // bayesian_erfnet's RIT-18 YAML gives `train.lr` as a one-cycle schedule.
            if v.is_mapping() || v.is_sequence() {
                self.notes.push(format!(
                    "{theirs} of {name} = {} is not one value: {ours} keeps its default",
                    show(v)
                ));
                continue;
            }
            self.set(to, v.clone());
            self.origins
                .push((ours.clone(), format!("{theirs} of {name}")));
            taken.push(format!("{theirs} -> {ours}"));
        }
        Ok(NetworkFile::Read {
            path: path.to_owned(),
            taken,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ipp_plan::{Corner, StartPosition};

    /// The T-RO framework's `config/config.yaml` (Potsdam), every documented key with
    /// its value; the Potsdam group's gsd, world range and camera are the paper's.
    fn tro_yaml(network_yaml: &Path) -> String {
        format!(
            r#"mapper:
  map_name: potsdam
  map_boundary: [6000, 6000]
  ground_resolution: [0.15, 0.15]
  class_number: 7
  map_continuous_sensor_stream: false
simulator:
  name: potsdam
  task: classification
  potsdam:
    path_to_orthomosaic: data/potsdam/RGB
    path_to_anno: data/potsdam/Labels
    ortho_tile_list: [["2_10", "2_11", "2_12"], ["3_10", "3_11", "3_12"], ["4_10", "4_11", "4_12"]]
    resize_flag: true
    resize_factor: 3
    gsd: 0.15
    world_range: [6000, 6000]
    sensor: {{resolution: [400, 400], angle: [45, 45], frequency: 0.2}}
  flightmare:
    gsd: 0.08333
    world_range: [6000, 6000]
    sensor: {{resolution: [720, 480], angle: [45, 30], frequency: 0.2}}
  rit18:
    gsd: 0.047
    world_range: [3257, 7091]
    sensor: {{resolution: [480, 360], angle: [47.2, 35.4], frequency: 0.2}}
network:
  path_to_config: {}
  path_to_checkpoint: checkpoints/erfnet_cityscapes.ckpt
notifications:
  telegram: {{is_used: false, verbose: false}}
  slack: {{is_used: false, verbose: false, icon: ":robot_face:"}}
planner:
  objective_fn: uncertainty
  score_fn:
    name: cosine_distance
    mode: density
    params: {{knn_number: 20, distance_based: true}}
  uav_specifications: {{max_v: 2.0, max_a: 2.0}}
  informed_map_prior: true
  num_missions: 10
  budget: 1800.0
  altitude: 30.0
  starting_position: top_left
  type: discrete_mcts
  coverage: {{step_sizes: [30, 50, 70]}}
  local_random: {{step_size: 50}}
  global_random: {{min_radius: 30, max_radius: 90}}
  cmaes: {{lattice_step_size: 40, horizon_length: 5, max_iter: 45, population_size: 12, sigma0: [30, 30, 0.01]}}
  frontier: {{step_size: 100}}
  local_image: {{step_size: 50, edge_width: 10}}
  discrete_mcts: {{discount_factor: 0.99, exploration_constant: 4.0, eps_greedy_prob: 0.0, num_simulations: 1000, horizon_length: 5, step_sizes: [30, 70, 120, 180, 250]}}
"#,
            network_yaml.display()
        )
    }

    /// The IROS paper's `config/config.yaml` (Potsdam), every documented key.
    const IROS_YAML: &str = r#"mapper:
  map_name: potsdam
  map_boundary: [6000, 6000]
  ground_resolution: [0.15, 0.15]
  class_number: 7
simulator:
  name: potsdam
  potsdam:
    path_to_orthomosaic: data/potsdam/RGB
    path_to_anno: data/potsdam/Labels
    orth_tile_list: [["2_10", "2_11", "2_12"], ["3_10", "3_11", "3_12"], ["4_10", "4_11", "4_12"]]
    resize_flag: true
    resize: [2000, 2000]
    gsd: 0.15
    world_range: [6000, 6000]
    sensor: {resolution: [400, 400], angle: [45, 45]}
  rit18:
    gsd: 0.047
    world_range: [3257, 7091]
    sensor: {resolution: [480, 360], angle: [47.2, 35.4]}
  weedmap:
    gsd: 0.01
network:
  path_to_config: config/potsdam.yaml
  path_to_checkpoint: checkpoints/erfnet_cityscapes.ckpt
  aleatoric_model: false
  num_mc_epistemic: 50
planner:
  num_missions: 10
  budget: 1800
  type: receding_horizon
  altitude: 30
  step_size: 50
  step_sizes: [30, 50, 70]
  lattice_step_size: 40
  horizon_length: 5
  max_iter: 45
  population_size: 12
  sigma0: [30, 30, 0.01]
  edge_width: 10
  frontier_step_size: 100
  uav_specifications: {max_v: 2.0, max_a: 2.0}
"#;

    /// A bayesian_erfnet network YAML with keys the import reads and keys it leaves.
    const NETWORK_YAML: &str = r#"model:
  name: erfnet
  num_classes: 7
  epistemic_version: center
  dropout_prob: 0.3
train:
  lr: 0.0002
  batch_size: 4
  max_epoch: 300
  patience: 50
transformations: {resize: [344, 344]}
"#;

    fn base() -> PathBuf {
        PathBuf::from("/ref")
    }

    /// dmar-bonn/ipp-ssl's `config/config.yaml` as published.
    const SSL_CONFIG: &str = r#"mapper:
  map_name: 'potsdam'
  map_boundary: [6000, 6000] # [w, h] pixel
  ground_resolution: [0.15, 0.15] # [0.15, 0.15]
  class_number: 7
  map_continuous_sensor_stream: true

simulator:
  name: 'potsdam'
  task: 'classification' # classification

  ###------ potsdam simulator ------###
  potsdam:
    path_to_orthomosaic: worlds/potsdam/RGB
    path_to_anno: worlds/potsdam/Labels/semantic_segmentation
    # -----------------------
    # please refer to https://www2.isprs.org/commissions/comm2/wg4/benchmark/2d-sem-label-potsdam/
    # -----------------------  
    ortho_tile_list: [['2_10', '2_11', '2_12'],
                     ['3_10', '3_11', '3_12'],
                     ['4_10', '4_11', '4_12']]
    resize_flag: true
    resize_factor: 3 # ratio to original tile
    gsd: 0.15 # original tile has 6000 x 6000 with 0.05 meter/pixel gsd
    world_range: [6000, 6000] # [w, h] pixel
    sensor:
      orientation: 'downward'
      vertical_displacement: 0.0
      resolution: [400, 400] # [w, h] pixel
      angle: [45, 45] # [w, h] degree
      frequency: 0.1 # [Hz]

network:
  path_to_config: bayesian_erfnet/agri_semantics/config/potsdam.yaml
  path_to_checkpoint: bayesian_erfnet/agri_semantics/models/pretrained/erfnet_all_05_cityscapes.ckpt

notifications:
  telegram:
    is_used: false
    verbose: true
  slack:
    is_used: true
    verbose: true
    icon: ":robot_face:"

logging:
  verbose: true

annotations:
  human:
    use_human_labels: true
    uncertainty_source: "prediction" # map, prediction
    sparse_annotations: true
    pixels_per_image: 1000
    sampling_method:
      name: "region_impurity_random" # random, uncertainty_random, region_uncertainty_random, random_uncertainty, region_impurity, region_impurity_random
      pixel_share: 0.05 # [0, 1]
      kernel_size: 3
  pseudo:
    use_pseudo_labels: true
    fine_tuning: false
    map_replay: false
    uncertainty_threshold: 10.0
    uncertainty_source: "map" # map, prediction
    image_source: "in_between" # waypoint, in_between
    sparse_annotations: true
    min_pixels_per_image: 1000
    max_pixels_per_image: 1000
    sampling_method:
      name: "uncertainty_random" # random, uncertainty_random, random_uncertainty, distribution_alignment
      pixel_share: 0.05 # [0, 1]

planner:
  objective_fn: "epistemic_uncertainty" # epistemic_uncertainty
  uav_specifications:
    max_v: 2.0
    max_a: 2.0
  informed_map_prior: true
  num_missions: 10
  budget: 1800.0
  altitude: 30.0
  starting_position: "top_left" # top_left
  type: "frontier" # coverage, frontier
  coverage:
    step_sizes: [30.0, 50.0, 70.0]
  frontier:
    step_size: 100
    sensor_angle: [45, 45]
    sensor_resolution: [400, 400]
"#;

    /// The successor's model YAML keys that carry over.
    const SSL_NETWORK_YAML: &str = "data: {name: potsdam, batch_size: {total: 8, human: 6, pseudo: 2}}\nmodel: {num_classes: 7, dropout_prob: 0.5}\ntrain: {max_epoch: 100, patience: 100}\nloss: {fn_name: xentropy, uniform_label_smoothing: 0.1, uncertainty_aware_label_smoothing: true}\n";

    #[test]
    fn the_successors_config_imports_with_its_annotations_and_batch_split() {
        let dir = tempfile::tempdir().unwrap();
        let network = dir
            .path()
            .join("bayesian_erfnet/agri_semantics/config/potsdam.yaml");
        std::fs::create_dir_all(network.parent().unwrap()).unwrap();
        std::fs::write(&network, SSL_NETWORK_YAML).unwrap();
        let im = import_str(SSL_CONFIG, Path::new("config.yaml"), dir.path()).unwrap();
        assert_eq!(im.layout, Layout::Ssl);
        let c = &im.config;
        let (human, pseudo) = (&c.annotations.human, &c.annotations.pseudo);
        assert!(human.sparse_annotations && human.use_human_labels);
        assert_eq!(human.pixels_per_image, 1000);
        assert_eq!(
            human.sampling_method.name,
            ipp_annotate::SamplingMethod::RegionImpurityRandom
        );
        assert!(pseudo.use_pseudo_labels && pseudo.sparse_annotations);
        assert_eq!(pseudo.image_source, ipp_al::PseudoImageSource::InBetween);
        assert_eq!(pseudo.uncertainty_source, ipp_al::UncertaintySource::Map);
        assert_eq!(
            pseudo.sampling_method.name,
            ipp_annotate::SamplingMethod::UncertaintyRandom
        );
        assert!(c.mapper.map_continuous_sensor_stream && c.planner.informed_map_prior);
        assert_eq!(c.mapper.stream_spacing, ipp_map::StreamSpacing::Distance);
        assert_eq!(c.simulator.sensor.frequency, 0.1);
        assert_eq!(c.planner.objective_fn, ipp_plan::Objective::Uncertainty);
        assert_eq!(c.planner.kind, PlannerKind::SslFrontier);
        assert_eq!(c.planner.ssl_frontier.step_size, 100);
        assert_eq!(c.planner.unknown_uncertainty, 0.2);
        assert_eq!(
            (
                c.training.batch_size,
                c.training.pseudo_batch_size,
                c.training.pseudo_label_smoothing
            ),
            (8, 2, 0.1)
        );
        let ignored: Vec<&str> = im.ignored.iter().map(|d| d.key.as_str()).collect();
        for key in [
            "logging.verbose",
            "simulator.potsdam.sensor.orientation",
            "planner.frontier.sensor_angle",
            "planner.frontier.sensor_resolution",
        ] {
            assert!(ignored.contains(&key), "{key} not in {ignored:?}");
        }
        assert!(c.training.pseudo_uncertainty_smoothing);
        assert!(
            im.notes.iter().any(|n| n.contains("(ssl-frontier)")),
            "{:?}",
            im.notes
        );
        let again = ExperimentConfig::from_yaml(&im.yaml, Path::new("out.yaml")).unwrap();
        assert_eq!(&again, c);

        // Its coverage planner is the lawnmower with its point count.
        let coverage = SSL_CONFIG.replace("type: \"frontier\"", "type: \"coverage\"");
        let c = import_str(&coverage, Path::new("config.yaml"), dir.path())
            .unwrap()
            .config;
        assert_eq!(
            (c.planner.kind, c.planner.coverage_variant),
            (PlannerKind::Lawnmower, ipp_plan::CoverageVariant::Ssl)
        );
        // A frontier camera other than the mission's cannot be carried over.
        let other = SSL_CONFIG.replace(
            "sensor_resolution: [400, 400]",
            "sensor_resolution: [200, 200]",
        );
        let err = import_str(&other, Path::new("config.yaml"), dir.path())
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("planner.frontier.sensor_resolution (= [200, 200]: the frontier planner scores with the mission camera"),
            "{err}"
        );
    }

    #[test]
    fn tro_config_imports_with_its_values_and_an_account_of_the_rest() {
        let dir = tempfile::tempdir().unwrap();
        let network = dir.path().join("potsdam.yaml");
        std::fs::write(&network, NETWORK_YAML).unwrap();
        let im = import_str(&tro_yaml(&network), Path::new("config.yaml"), &base()).unwrap();
        assert_eq!(im.layout, Layout::Tro);
        let c = &im.config;
        assert_eq!(c.active_learning.budget, 1800.0);
        assert_eq!(c.planner.altitude, 30.0);
        assert_eq!(c.planner.kind, PlannerKind::Mcts);
        assert_eq!(c.planner.mcts.step_sizes, [30.0, 70.0, 120.0, 180.0, 250.0]);
        assert_eq!(c.planner.mcts.exploration_constant, 4.0);
        assert_eq!(
            c.planner.starting_position,
            StartPosition::Corner(Corner::TopLeft)
        );
        assert_eq!(c.simulator.name, ipp_world::WorldKind::Potsdam);
        assert_eq!(c.simulator.gsd, 0.15);
        assert_eq!(
            c.simulator.potsdam.orth_tile_list[2],
            ["4_10", "4_11", "4_12"]
        );
        assert_eq!(c.simulator.potsdam.resize, [2000, 2000], "6000 px / 3");
        assert_eq!(
            c.simulator.potsdam.path_to_orthomosaic,
            Path::new("/ref/data/potsdam/RGB")
        );
        assert_eq!(
            c.network.path_to_checkpoint.as_deref(),
            Some(Path::new("/ref/checkpoints/erfnet_cityscapes.safetensors"))
        );
        assert!(im.notes.iter().any(|n| n.contains("ipp checkpoint import")));
        // The network YAML's model and train keys, and nothing else of it.
        assert_eq!(c.network.epistemic_version, ipp_seg::DropoutVariant::Center);
        assert_eq!((c.network.dropout_prob, c.training.lr), (0.3, 0.0002));
        assert_eq!(
            (
                c.training.batch_size,
                c.training.max_epoch,
                c.training.patience
            ),
            (4, 300, 50)
        );
        let Some(NetworkFile::Read { taken, .. }) = &im.network_file else {
            panic!("{:?}", im.network_file)
        };
        assert_eq!(taken.len(), 7);
        assert_eq!(taken[0], "model.num_classes -> network.num_classes");

        let keys = |v: &[Dropped]| v.iter().map(|d| d.key.clone()).collect::<Vec<_>>();
        let ignored = keys(&im.ignored);
        for key in [
            "mapper.map_name",
            "simulator.task",
            "simulator.flightmare",
            "simulator.rit18",
            "notifications",
            "planner.coverage",
            "planner.cmaes",
            "planner.frontier",
        ] {
            assert!(
                ignored.contains(&key.to_owned()),
                "{key} not in {ignored:?}"
            );
        }
        // The T-RO prior, stream and novelty keys are ours.
        assert!(c.planner.informed_map_prior && !c.mapper.map_continuous_sensor_stream);
        assert_eq!(c.simulator.sensor.frequency, 0.2);
        assert_eq!(c.planner.objective_fn, ipp_plan::Objective::Uncertainty);
        assert_eq!(
            c.planner.score_fn,
            ipp_plan::PlannerConfig::default().score_fn
        );

        // The output is our config: it reads back to the same values.
        let again = ExperimentConfig::from_yaml(&im.yaml, Path::new("out.yaml")).unwrap();
        assert_eq!(&again, c);
    }

    #[test]
    fn iros_config_imports_and_a_missing_network_yaml_is_reported() {
        let im = import_str(IROS_YAML, Path::new("config.yaml"), &base()).unwrap();
        assert_eq!(im.layout, Layout::Iros);
        let c = &im.config;
        assert_eq!(c.planner.kind, PlannerKind::FixedHorizon);
        assert_eq!(
            (c.active_learning.budget, c.planner.altitude),
            (1800.0, 30.0)
        );
        assert_eq!(c.planner.step_sizes, [30.0, 50.0, 70.0]);
        assert_eq!(c.planner.sigma0, [30.0, 30.0, 0.01]);
        assert_eq!(c.simulator.gsd, 0.15);
        assert_eq!(c.simulator.potsdam.resize, [2000, 2000]);
        assert_eq!(c.simulator.potsdam.orth_tile_list[0][0], "2_10");
        assert_eq!(c.network.num_mc_epistemic, 50);
        // The reference's contour-point count is not our metres.
        assert_eq!(c.planner.frontier_step_size, 15.0);
        assert!(
            im.ignored
                .iter()
                .any(|d| d.key == "planner.frontier_step_size")
        );
        assert!(im.ignored.iter().any(|d| d.key == "simulator.weedmap"));
        assert!(
            im.ignored
                .iter()
                .any(|d| d.key == "network.aleatoric_model")
        );
        assert_eq!(
            im.network_file,
            Some(NetworkFile::Missing {
                path: PathBuf::from("/ref/config/potsdam.yaml")
            })
        );
        ExperimentConfig::from_yaml(&im.yaml, Path::new("out.yaml")).unwrap();
    }

    #[test]
    fn every_unmappable_key_is_listed_with_its_path() {
        let text = IROS_YAML.replace("planner:\n", "planner:\n  foo: 1\n  bar: {baz: 2}\n")
            + "extra: true\n";
        let err = import_str(&text, Path::new("config.yaml"), &base()).unwrap_err();
        let ImportError::Unmapped { keys, layout, .. } = &err else {
            panic!("{err}")
        };
        assert_eq!(*layout, Layout::Iros);
        let names: Vec<&str> = keys.iter().map(|d| d.key.as_str()).collect();
        assert_eq!(names, ["planner.foo", "planner.bar.baz", "extra"]);
        let msg = err.to_string();
        assert!(
            msg.contains("3 key(s) cannot be mapped") && msg.contains("planner.foo"),
            "{msg}"
        );

        // Values without a counterpart are listed too, beside unknown keys.
        let tro = tro_yaml(Path::new("/nowhere.yaml"))
            .replace("type: discrete_mcts", "type: hover_in_place")
            .replace("name: potsdam\n  task", "name: flightmare\n  task")
            .replace("planner:\n", "planner:\n  foo: 1\n");
        let err = import_str(&tro, Path::new("config.yaml"), &base()).unwrap_err();
        let ImportError::Unmapped { keys, .. } = &err else {
            panic!("{err}")
        };
        let names: Vec<&str> = keys.iter().map(|d| d.key.as_str()).collect();
        assert_eq!(
            names,
            ["simulator.name", "planner.type", "planner.foo"],
            "{err}"
        );
        assert!(keys[0].why.contains("flightmare") && keys[1].why.contains("hover_in_place"));
    }

    #[test]
    fn random_planner_groups_and_switched_on_features() {
        // Values other than the defaults, so that only a copied value can match; the
        // group of the unselected random planner is ignored.
        let groups = |tro: String| {
            tro.replace(
                "global_random: {min_radius: 30, max_radius: 90}",
                "global_random: {min_radius: 31, max_radius: 77}",
            )
            .replace(
                "local_random: {step_size: 50}",
                "local_random: {step_size: 45}",
            )
        };
        let defaults = ipp_plan::PlannerConfig::default();
        for planner in ["global_random", "local_random"] {
            let tro = groups(tro_yaml(Path::new("/nowhere.yaml")))
                .replace("type: discrete_mcts", &format!("type: {planner}"));
            let im = import_str(&tro, Path::new("c.yaml"), &base()).unwrap();
            let p = ExperimentConfig::from_yaml(&im.yaml, Path::new("out.yaml"))
                .unwrap()
                .planner;
            assert_eq!(p.kind, PlannerKind::parse(planner).unwrap());
            if planner == "global_random" {
                assert_eq!(
                    (p.global_random.min_radius, p.global_random.max_radius),
                    (31.0, 77.0)
                );
                assert_eq!(p.local_random, defaults.local_random);
            } else {
                assert_eq!(p.local_random.step_size, 45.0);
                assert_eq!(p.global_random, defaults.global_random);
            }
        }

        let tro = tro_yaml(Path::new("/nowhere.yaml"))
            .replace(
                "map_continuous_sensor_stream: false",
                "map_continuous_sensor_stream: true",
            )
            .replace("objective_fn: uncertainty", "objective_fn: representation")
            .replace(
                "path_to_checkpoint:",
                "ensemble_model: true\n  num_models: 4\n  path_to_checkpoint:",
            );
        let im = import_str(&tro, Path::new("c.yaml"), &base()).unwrap();
        assert!(im.config.mapper.map_continuous_sensor_stream);
        let c = &im.config;
        assert_eq!(c.planner.objective_fn, ipp_plan::Objective::Representation);
        assert!(c.network.ensemble_model);
        assert_eq!(c.network.num_models, 4);
        assert!(matches!(im.network_file, Some(NetworkFile::Missing { .. })));
    }

    #[test]
    fn a_refused_value_names_the_reference_key_it_came_from() {
        let text = IROS_YAML.replace("budget: 1800", "budget: -5");
        let err = import_str(&text, Path::new("config.yaml"), &base()).unwrap_err();
        let msg = err.to_string();
        assert!(
            msg.contains("active_learning.budget = -5.0")
                && msg.ends_with("(imported from planner.budget)"),
            "{msg}"
        );
        let err = import_str("just text", Path::new("x.yaml"), &base()).unwrap_err();
        assert!(matches!(err, ImportError::NotReference { .. }), "{err}");
        let err = import_str("seed: 1\n", Path::new("x.yaml"), &base()).unwrap_err();
        assert!(err.to_string().contains("neither"), "{err}");
    }

    /// The T-RO framework's `config/config_rit18.yaml`, every key with its value (its
    /// `rit18` group: gsd 0.08, 400 x 400 px at 45 degrees; the potsdam and flightmare
    /// groups beside it are left unselected).
    fn tro_rit18_yaml(network_yaml: &Path) -> String {
        format!(
            r#"mapper:
  map_name: rit18
  map_boundary: [3257, 7091]
  ground_resolution: [0.08, 0.08]
  class_number: 6
  map_continuous_sensor_stream: false
simulator:
  name: rit18
  task: classification
  potsdam:
    path_to_orthomosaic: worlds/potsdam/RGB
    path_to_anno: worlds/potsdam/Labels/semantic_segmentation
    ortho_tile_list: [["2_10", "2_11", "2_12"], ["3_10", "3_11", "3_12"], ["4_10", "4_11", "4_12"]]
    resize_flag: true
    resize_factor: 3
    gsd: 0.15
    world_range: [6000, 6000]
    sensor: {{resolution: [400, 400], angle: [45, 45], frequency: 0.2}}
  flightmare:
    gsd: 0.08333
    world_range: [6000, 6000]
    sensor: {{resolution: [720, 480], angle: [45, 30], frequency: 0.2}}
  rit18:
    path_to_orthomosaic: worlds/rit18/rgb_ortho.png
    path_to_anno: worlds/rit18/anno_ortho.png
    resize_flag: false
    resize_factor: 1
    gsd: 0.08
    world_range: [3257, 7091]
    sensor: {{resolution: [400, 400], angle: [45, 45], frequency: 0.2}}
network:
  path_to_config: {}
  path_to_checkpoint: bayesian_erfnet/agri_semantics/models/pretrained/erfnet_all_05_cityscapes.ckpt
notifications:
  telegram: {{is_used: false, verbose: true}}
  slack: {{is_used: true, verbose: true, icon: ":robot_face:"}}
planner:
  objective_fn: uncertainty
  score_fn:
    name: cosine_distance
    mode: density
    params: {{knn_number: 20, distance_based: true}}
  uav_specifications: {{max_v: 2.0, max_a: 2.0}}
  informed_map_prior: true
  num_missions: 10
  budget: 400.0
  altitude: 15.0
  starting_position: top_left
  type: coverage
  coverage: {{step_sizes: [15.0, 30.0, 45.0]}}
  local_random: {{step_size: 25.0}}
  global_random: {{min_radius: 15.0, max_radius: 45.0}}
  cmaes: {{lattice_step_size: 10.0, horizon_length: 5, max_iter: 45, population_size: 12, sigma0: [7.5, 7.5, 0.01]}}
  frontier: {{step_size: 50}}
  local_image: {{step_size: 25.0, edge_width: 10}}
  discrete_mcts: {{discount_factor: 0.99, exploration_constant: 4.0, eps_greedy_prob: 0.0, num_simulations: 1000, horizon_length: 5, step_sizes: [20.0, 45.0, 85.0, 110.0, 150.0]}}
"#,
            network_yaml.display()
        )
    }

    /// bayesian_erfnet's `rit_merged.yaml` keys the import reads: a learning-rate
    /// schedule where our `training.lr` is one rate.
    const RIT_NETWORK_YAML: &str = r#"data: {name: rit18, merge: true, batch_size: {total: 8, human: 2, pseudo: 6}}
train:
  lr: {scheduler: true, init_lr: 0.00001, max_lr: 0.05, final_lr: 0.0001, anneal_epoch: 20}
  max_epoch: 100
  patience: 100
model: {name: erfnet, num_classes: 6, epistemic_version: all, dropout_prob: 0.5}
"#;

    #[test]
    fn tro_rit18_config_imports_onto_the_generic_loader_with_the_merge() {
        let dir = tempfile::tempdir().unwrap();
        let network = dir.path().join("rit_merged.yaml");
        std::fs::write(&network, RIT_NETWORK_YAML).unwrap();
        let im = import_str(
            &tro_rit18_yaml(&network),
            Path::new("config_rit18.yaml"),
            dir.path(),
        )
        .unwrap();
        assert_eq!(im.layout, Layout::Tro);
        let c = &im.config;
        let sim = &c.simulator;
        assert_eq!(sim.name, ipp_world::WorldKind::Generic);
        assert_eq!((sim.gsd, sim.world_range), (0.08, [3257, 7091]));
        assert_eq!(
            (sim.sensor.resolution, sim.sensor.angle),
            ([400, 400], [45.0, 45.0])
        );
        assert_eq!(sim.sensor.frequency, 0.2);
        let g = &sim.generic;
        assert_eq!(
            g.path_to_orthomosaic,
            dir.path().join("worlds/rit18/rgb_ortho.png")
        );
        assert_eq!(
            g.path_to_anno,
            dir.path().join("worlds/rit18/anno_ortho.png")
        );
        assert_eq!(g.anno_format, ipp_world::AnnoFormat::Index);
        assert_eq!(g.palette.as_deref(), Some(&ipp_world::rit18_palette()[..]));
        assert_eq!(g.class_merge, Some(ipp_world::rit18_class_merge()));
        assert_eq!(g.bands, None);
        assert_eq!((c.mapper.class_number, c.network.num_classes), (6, 6));
        assert_eq!(c.planner.kind, PlannerKind::Lawnmower);
        assert_eq!(c.planner.step_sizes, [15.0, 30.0, 45.0]);
        assert_eq!(
            (c.active_learning.budget, c.planner.altitude),
            (400.0, 15.0)
        );
        // The one-cycle schedule is not one rate: ours keeps its default, with a note.
        assert_eq!(
            c.training.lr,
            crate::ExperimentConfig::default().training.lr
        );
        assert_eq!(c.training.max_epoch, 100);
        let notes = im.notes.join("\n");
        for needle in [
            "train.lr of",
            "keeps its default",
            "simulator.rit18 -> simulator.generic: took gsd -> simulator.gsd",
            "sensor.frequency -> simulator.sensor.frequency",
            "path_to_anno -> simulator.generic.path_to_anno",
            "held-out RIT-18 data",
        ] {
            assert!(notes.contains(needle), "'{needle}' not in: {notes}");
        }
        let ignored: Vec<&str> = im.ignored.iter().map(|d| d.key.as_str()).collect();
        for key in [
            "simulator.rit18.resize_flag",
            "simulator.rit18.resize_factor",
            "simulator.potsdam",
            "simulator.flightmare",
            "mapper.map_name",
        ] {
            assert!(ignored.contains(&key), "{key} not in {ignored:?}");
        }
        let again = ExperimentConfig::from_yaml(&im.yaml, Path::new("out.yaml")).unwrap();
        assert_eq!(&again, c);

        // The imported section loads a RIT-18 pair: every label value merged as the
        // T-RO training merges it (a 20 x 1 px world instead of 3257 x 7091).
        let rit = dir.path().join("worlds/rit18");
        std::fs::create_dir_all(&rit).unwrap();
        let values: [u8; 20] = [
            0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 255,
        ];
        image::GrayImage::from_fn(20, 1, |x, _| image::Luma([values[x as usize]]))
            .save(rit.join("anno_ortho.png"))
            .unwrap();
        image::RgbImage::from_pixel(20, 1, image::Rgb([9, 8, 7]))
            .save(rit.join("rgb_ortho.png"))
            .unwrap();
        let small = ipp_world::SimulatorConfig {
            world_range: [20, 1],
            ..sim.clone()
        };
        let world = ipp_world::World::load(&small).unwrap();
        assert_eq!(
            world.labels().as_raw(),
            &[0, 1, 2, 3, 1, 0, 0, 0, 0, 0, 0, 0, 4, 2, 2, 4, 5, 5, 1, 0]
        );
        assert_eq!(world.off_palette_pixels(), 0);
    }

    #[test]
    fn rit18_configs_the_generic_loader_cannot_take_are_refused() {
        let base_yaml = tro_rit18_yaml(Path::new("/nowhere.yaml"));
        let unmapped = |text: &str| match import_str(text, Path::new("c.yaml"), &base()) {
            Err(ImportError::Unmapped { keys, .. }) => keys,
            other => panic!("{other:?}"),
        };
        let keys = unmapped(&base_yaml.replace(
            "resize_flag: false\n    resize_factor: 1",
            "resize_flag: true\n    resize_factor: 2",
        ));
        assert_eq!(keys.len(), 1, "{keys:?}");
        assert_eq!(keys[0].key, "simulator.rit18.resize_flag");
        assert!(keys[0].why.contains("at their size"), "{}", keys[0].why);
        let keys =
            unmapped(&base_yaml.replace("    path_to_anno: worlds/rit18/anno_ortho.png\n", ""));
        assert_eq!(keys[0].key, "simulator.rit18.path_to_anno");
        assert!(keys[0].why.contains("missing"), "{}", keys[0].why);
        // The IROS file's rit18 group has no label image.
        let iros = IROS_YAML.replace("name: potsdam", "name: rit18");
        let keys = unmapped(&iros);
        assert_eq!(keys[0].key, "simulator.name");
        assert!(keys[0].why.contains("IROS rit18 group"), "{}", keys[0].why);
    }
}
