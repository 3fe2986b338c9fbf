use crate::PlanError;
use ipp_core::config_error::{at_least, ensure, positive};
use ipp_core::{Camera, Pose, Rect, UavSpec};
use ipp_core::{ConfigError, WithinSection};
use ipp_novelty::ScoreFnConfig;
use serde::{Deserialize, Serialize};
use std::fmt;

/// The planners, by configuration name. Reference names are accepted as aliases.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(try_from = "String", into = "String")]
pub enum PlannerKind {
    /// Boustrophedon coverage (`lawnmower`, alias `coverage`).
    Lawnmower,
    /// Uniform random poses in the valid area (`random`, the IROS baseline).
    Random,
    /// Towards the most uncertain image edge (`image`, aliases `local_image`, `epistemic_image`).
    Image,
    /// Same on the Sobel gradient magnitude of the uncertainty (`image-gradient`).
    ImageGradient,
    /// Most uncertain point of the observed region's boundary (`frontier`).
    Frontier,
    /// Greedy lattice seed refined by CMA-ES (`fixed-horizon`, aliases `receding_horizon`, `cmaes`).
    FixedHorizon,
    /// Discrete Monte-Carlo tree search, T-RO design (`mcts`, alias `discrete_mcts`).
    Mcts,
    /// A jump of random direction and length from the current pose (`global-random`, T-RO).
    GlobalRandom,
    /// One of the 4 axis moves of `local_random.step_size`, in random order (`local-random`, T-RO).
    LocalRandom,
    /// The semi-supervised successor's frontier planner (`ssl-frontier`, also `ssl_frontier`;
    /// ipp-ssl, RA-L 2024): every `ssl_frontier.step_size`-th point of every contour of the
    /// observed region (holes included), valued by the footprint's uncertainty over train
    /// counts per cell ([`SslFrontierPlanner`](crate::SslFrontierPlanner)).
    SslFrontier,
}

/// `(name, kind)`, canonical names first; the order is the one error messages list.
const NAMES: &[(&str, PlannerKind)] = &[
    ("lawnmower", PlannerKind::Lawnmower),
    ("random", PlannerKind::Random),
    ("image", PlannerKind::Image),
    ("image-gradient", PlannerKind::ImageGradient),
    ("frontier", PlannerKind::Frontier),
    ("fixed-horizon", PlannerKind::FixedHorizon),
    ("mcts", PlannerKind::Mcts),
    ("global-random", PlannerKind::GlobalRandom),
    ("local-random", PlannerKind::LocalRandom),
    ("ssl-frontier", PlannerKind::SslFrontier),
    ("coverage", PlannerKind::Lawnmower),
    ("local_image", PlannerKind::Image),
    ("epistemic_image", PlannerKind::Image),
    ("epistemic_image_gradient", PlannerKind::ImageGradient),
    ("receding_horizon", PlannerKind::FixedHorizon),
    ("cmaes", PlannerKind::FixedHorizon),
    ("discrete_mcts", PlannerKind::Mcts),
];

impl PlannerKind {
    /// Every planner, in canonical order.
    pub const ALL: [PlannerKind; 10] = [
        Self::Lawnmower,
        Self::Random,
        Self::Image,
        Self::ImageGradient,
        Self::Frontier,
        Self::FixedHorizon,
        Self::Mcts,
        Self::GlobalRandom,
        Self::LocalRandom,
        Self::SslFrontier,
    ];

    /// The canonical configuration name.
    #[must_use]
    pub fn name(self) -> &'static str {
        NAMES
            .iter()
            .find(|(_, k)| *k == self)
            .map(|(n, _)| *n)
            .unwrap_or_default()
    }

    /// Parses a name or alias (case-insensitive, `_` and `-` interchangeable for canonical names).
    pub fn parse(name: &str) -> Result<Self, PlanError> {
        let wanted = name.trim().to_ascii_lowercase();
        NAMES
            .iter()
            .find(|(n, _)| *n == wanted || n.replace('-', "_") == wanted)
            .map(|(_, k)| *k)
            .ok_or_else(|| PlanError::UnknownPlanner {
                name: name.to_owned(),
                valid: NAMES.iter().map(|(n, _)| *n).collect::<Vec<_>>().join(", "),
            })
    }
}

impl fmt::Display for PlannerKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for PlannerKind {
    type Err = PlanError;
    fn from_str(s: &str) -> Result<Self, PlanError> {
        Self::parse(s)
    }
}

impl TryFrom<String> for PlannerKind {
    type Error = PlanError;
    fn try_from(s: String) -> Result<Self, PlanError> {
        Self::parse(&s)
    }
}

impl From<PlannerKind> for String {
    fn from(k: PlannerKind) -> String {
        k.name().to_owned()
    }
}

/// A world corner (T-RO `starting_position` options): the start pose puts the footprint into it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Corner {
    /// Smallest `x` and `y` (the world's first column and row).
    TopLeft,
    /// Largest `x`, smallest `y`.
    TopRight,
    /// Smallest `x`, largest `y`.
    BottomLeft,
    /// Largest `x` and `y`.
    BottomRight,
}

/// Where each mission starts: an explicit `[x, y, z]` or a corner name.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum StartPosition {
    /// `[x, y, z]` in world metres; its footprint must lie inside the world.
    Position([f64; 3]),
    /// The pose at `altitude` whose footprint has its corner at this corner of the world.
    Corner(Corner),
}

/// How the frontier and MCTS planners value a footprint (`planner.value_rule`; our key,
/// the reference has no switch: each code base has its own rule).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ValueRule {
    /// The IROS rules: frontier `uncertainty / hits`; MCTS steps
    /// `MI / (H + 1) / ((t + 1) / B)` and the most visited root child.
    #[default]
    Iros,
    /// The T-RO rules: score (unknown cells at `unknown_uncertainty`) over
    /// `train counts + 1`, no flight-time term; MCTS takes the root child of the highest
    /// mean return.
    Tro,
}

/// Discrete MCTS (T-RO `discrete_mcts` keys). The horizon is the shared `horizon_length`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MctsConfig {
    /// Tree simulations per replan.
    pub num_simulations: usize,
    /// Discount of later rewards along a simulated path.
    pub discount_factor: f64,
    /// UCT exploration constant (applied to sibling-normalised values in [0, 1]).
    pub exploration_constant: f64,
    /// Probability that a rollout step is greedy instead of uniformly random.
    pub eps_greedy_prob: f64,
    /// Step lengths (m) of the 4 axis-aligned directions.
    pub step_sizes: Vec<f64>,
}

impl MctsConfig {
    /// Checks every value; keys are relative to the section.
    pub fn validate(&self) -> Result<(), ConfigError> {
        at_least("num_simulations", self.num_simulations, 1)?;
        ensure(
            self.discount_factor > 0.0 && self.discount_factor <= 1.0,
            "discount_factor",
            self.discount_factor,
            "must lie in (0, 1]",
        )?;
        ensure(
            self.exploration_constant >= 0.0 && self.exploration_constant.is_finite(),
            "exploration_constant",
            self.exploration_constant,
            "must be non-negative and finite",
        )?;
        ensure(
            (0.0..=1.0).contains(&self.eps_greedy_prob),
            "eps_greedy_prob",
            self.eps_greedy_prob,
            "must lie in [0, 1]",
        )?;
        positive_lengths("step_sizes", &self.step_sizes)
    }
}

impl Default for MctsConfig {
    fn default() -> Self {
        Self {
            num_simulations: 1000,
            discount_factor: 0.99,
            exploration_constant: 4.0,
            eps_greedy_prob: 0.0,
            step_sizes: vec![30.0, 70.0, 120.0, 180.0, 250.0],
        }
    }
}

/// Global random (T-RO `global_random` keys): each pose lies `min_radius..=max_radius`
/// from the current one, in a uniformly random direction.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GlobalRandomConfig {
    /// Shortest jump, m.
    pub min_radius: f64,
    /// Longest jump, m.
    pub max_radius: f64,
}

impl Default for GlobalRandomConfig {
    fn default() -> Self {
        Self {
            min_radius: 30.0,
            max_radius: 90.0,
        }
    }
}

impl GlobalRandomConfig {
    /// Checks every value; keys are relative to the section.
    pub fn validate(&self) -> Result<(), ConfigError> {
        positive("min_radius", self.min_radius)?;
        positive("max_radius", self.max_radius)?;
        ensure(
            self.min_radius <= self.max_radius,
            "max_radius",
            self.max_radius,
            &format!("must be at least min_radius ({:?})", self.min_radius),
        )
    }
}

/// Local random (T-RO `local_random` keys).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LocalRandomConfig {
    /// Length of each axis move, m.
    pub step_size: f64,
}

impl Default for LocalRandomConfig {
    fn default() -> Self {
        Self { step_size: 50.0 }
    }
}

impl LocalRandomConfig {
    /// Checks every value; keys are relative to the section.
    pub fn validate(&self) -> Result<(), ConfigError> {
        positive("step_size", self.step_size)
    }
}

/// The semi-supervised successor's frontier planner (ipp-ssl `planner.frontier` keys;
/// its `sensor_angle` and `sensor_resolution` are the mission camera's here).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SslFrontierConfig {
    /// Take every `step_size`-th point of each contour of the observed region, counted
    /// along the contour (contour points, not metres).
    pub step_size: usize,
}

impl Default for SslFrontierConfig {
    fn default() -> Self {
        Self { step_size: 100 }
    }
}

impl SslFrontierConfig {
    /// Checks every value; keys are relative to the section.
    pub fn validate(&self) -> Result<(), ConfigError> {
        at_least("step_size", self.step_size, 1)
    }

    /// True for the defaults (the group is then left out of a written configuration).
    fn is_default(&self) -> bool {
        *self == Self::default()
    }
}

/// Which code base's coverage (lawnmower) pattern (`planner.coverage_variant`; our key).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CoverageVariant {
    /// The IROS and T-RO pattern: `floor(L / step) + 1` positions per line.
    #[default]
    Tro,
    /// The semi-supervised successor's (ipp-ssl `planner/baselines.py`): `floor(L / step) + 2`
    /// positions per line. Its smaller margin (`z tan(angle) + 0.1`) is not taken: every
    /// planner's answers keep the 1 m margin ([`PlanContext::admissible`](crate::PlanContext::admissible)).
    Ssl,
}

impl CoverageVariant {
    /// Positions on a line of length `len` at spacing `step`.
    #[must_use]
    pub fn points_per_line(self, len: f64, step: f64) -> usize {
        let extra = match self {
            Self::Tro => 1,
            Self::Ssl => 2,
        };
        (len / step).floor() as usize + extra
    }

    fn is_default(&self) -> bool {
        *self == Self::default()
    }
}

/// What the planners maximise (T-RO `planner.objective_fn`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Objective {
    /// The model uncertainty (BALD mutual information) map: the IROS paper.
    #[default]
    Uncertainty,
    /// The novelty of the encoder features against those of the labelled images (a
    /// running-mean map of kNN scores, `score_fn`): the T-RO "representation" objective.
    Representation,
}

impl Objective {
    /// Both objectives, in canonical order.
    pub const ALL: [Objective; 2] = [Self::Uncertainty, Self::Representation];

    /// The configuration name.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::Uncertainty => "uncertainty",
            Self::Representation => "representation",
        }
    }
}

/// A planner as a comparison names its arm: `fixed-horizon` (the configuration's
/// objective) or `fixed-horizon+representation` (that objective whatever the
/// configuration says), so planners and objective functions compare in one sweep.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PlannerArm {
    /// The planner.
    pub kind: PlannerKind,
    /// The objective the arm fixes; `None` keeps the configuration's `objective_fn`.
    pub objective: Option<Objective>,
}

impl PlannerArm {
    /// Parses `planner[+objective]` (planner names and aliases as [`PlannerKind::parse`]).
    pub fn parse(name: &str) -> Result<Self, PlanError> {
        let (planner, objective) = match name.split_once('+') {
            Some((p, o)) => (p, Some(o)),
            None => (name, None),
        };
        let objective = objective
            .map(|o| {
                let wanted = o.trim().to_ascii_lowercase();
                Objective::ALL
                    .into_iter()
                    .find(|x| x.name() == wanted)
                    .ok_or_else(|| PlanError::UnknownObjective {
                        name: o.to_owned(),
                        arm: name.to_owned(),
                    })
            })
            .transpose()?;
        Ok(Self {
            kind: PlannerKind::parse(planner)?,
            objective,
        })
    }

    /// The canonical name: the planner's, then `+objective` when one is set.
    #[must_use]
    pub fn name(&self) -> String {
        match self.objective {
            Some(o) => format!("{}+{}", self.kind.name(), o.name()),
            None => self.kind.name().to_owned(),
        }
    }

    /// Sets the planner type and, when the arm names one, the objective.
    pub fn apply(&self, cfg: &mut PlannerConfig) {
        cfg.kind = self.kind;
        if let Some(o) = self.objective {
            cfg.objective_fn = o;
        }
    }
}

/// The `planner` section (reference key names; defaults = the paper-scale reference config).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PlannerConfig {
    /// Which planner (see [`PlannerKind`] for names and aliases).
    #[serde(rename = "type")]
    pub kind: PlannerKind,
    /// Planning altitude, m.
    pub altitude: f64,
    /// Step of the image-based planners, m.
    pub step_size: f64,
    /// Lawnmower row spacing by mission: `step_sizes[mission % len]`, m.
    pub step_sizes: Vec<f64>,
    /// Fixed-horizon lattice spacing and minimum hop, m.
    pub lattice_step_size: f64,
    /// Lookahead steps of fixed-horizon and MCTS.
    pub horizon_length: usize,
    /// CMA-ES generations (0: keep the greedy seed).
    pub max_iter: usize,
    /// CMA-ES population size.
    pub population_size: usize,
    /// CMA-ES initial standard deviation of each waypoint's `[x, y, z]` (sigma0 = 1 multiplies it).
    pub sigma0: [f64; 3],
    /// Width of the image-edge strips, pixels.
    pub edge_width: usize,
    /// Spacing of frontier candidates along the observed region's boundary, m (the paper's 15 m;
    /// the reference code's `100` counts contour points instead).
    pub frontier_step_size: f64,
    /// Uncertainty assumed for cells seen neither in reality nor in the simulated future.
    pub unknown_uncertainty: f64,
    /// The map the planners maximise: `uncertainty` or `representation` (novelty).
    pub objective_fn: Objective,
    /// Novelty assumed for never-observed cells under `objective_fn: representation`
    /// (T-RO's 0.7), in place of `unknown_uncertainty`.
    pub representation_prior_const: f64,
    /// The novelty score of `objective_fn: representation` (T-RO `score_fn`).
    pub score_fn: ScoreFnConfig,
    /// Kinematic limits of the UAV.
    pub uav_specifications: UavSpec,
    /// Start of every mission.
    pub starting_position: StartPosition,
    /// Seed of the planners' random streams (each mission draws from its own stream).
    pub seed: u64,
    /// Discrete MCTS parameters.
    pub mcts: MctsConfig,
    /// Global random planner parameters.
    pub global_random: GlobalRandomConfig,
    /// Local random planner parameters.
    pub local_random: LocalRandomConfig,
    /// The successor's frontier planner (`type: ssl-frontier`); left out of a written
    /// configuration while it holds the defaults.
    #[serde(skip_serializing_if = "SslFrontierConfig::is_default")]
    pub ssl_frontier: SslFrontierConfig,
    /// Coverage pattern of the lawnmower planner (`tro` or `ssl`); left out of a written
    /// configuration while `tro`.
    #[serde(skip_serializing_if = "CoverageVariant::is_default")]
    pub coverage_variant: CoverageVariant,
    /// Value rule of the frontier and MCTS planners (`iros` or `tro`); the other
    /// planners have one rule each and ignore it.
    pub value_rule: ValueRule,
    /// Before each mission after the first, replay every earlier measurement through
    /// the retrained network into the fresh map (T-RO `informed_map_prior`); the
    /// mission loop does it, the planners only see the map.
    pub informed_map_prior: bool,
}

impl Default for PlannerConfig {
    fn default() -> Self {
        Self {
            kind: PlannerKind::FixedHorizon,
            altitude: 30.0,
            step_size: 50.0,
            step_sizes: vec![30.0, 50.0, 70.0],
            lattice_step_size: 40.0,
            horizon_length: 5,
            max_iter: 45,
            population_size: 12,
            sigma0: [30.0, 30.0, 0.01],
            edge_width: 10,
            frontier_step_size: 15.0,
            unknown_uncertainty: 0.15,
            objective_fn: Objective::Uncertainty,
            representation_prior_const: 0.7,
            score_fn: ScoreFnConfig::default(),
            uav_specifications: UavSpec::default(),
            starting_position: StartPosition::Position([30.0, 30.0, 30.0]),
            seed: 0,
            mcts: MctsConfig::default(),
            global_random: GlobalRandomConfig::default(),
            local_random: LocalRandomConfig::default(),
            ssl_frontier: SslFrontierConfig::default(),
            coverage_variant: CoverageVariant::Tro,
            value_rule: ValueRule::Iros,
            informed_map_prior: false,
        }
    }
}

/// `key` must be a non-empty list of positive, finite lengths.
fn positive_lengths(key: &str, v: &[f64]) -> Result<(), ConfigError> {
    ensure(
        !v.is_empty() && v.iter().all(|s| *s > 0.0 && s.is_finite()),
        key,
        v,
        "must be a non-empty list of positive lengths",
    )
}

impl PlannerConfig {
    /// The value of a never-observed cell for the planners that simulate future
    /// observations: the prior of the map they maximise.
    #[must_use]
    pub fn unknown_value(&self) -> f64 {
        match self.objective_fn {
            Objective::Uncertainty => self.unknown_uncertainty,
            Objective::Representation => self.representation_prior_const,
        }
    }

    /// Checks every value; keys are relative to the section.
    pub fn validate(&self) -> Result<(), ConfigError> {
        positive("altitude", self.altitude)?;
        positive("step_size", self.step_size)?;
        positive_lengths("step_sizes", &self.step_sizes)?;
        positive("lattice_step_size", self.lattice_step_size)?;
        at_least("horizon_length", self.horizon_length, 1)?;
        at_least("population_size", self.population_size, 2)?;
        positive_lengths("sigma0", &self.sigma0)?;
        at_least("edge_width", self.edge_width, 1)?;
        positive("frontier_step_size", self.frontier_step_size)?;
        for (key, value) in [
            ("unknown_uncertainty", self.unknown_uncertainty),
            (
                "representation_prior_const",
                self.representation_prior_const,
            ),
        ] {
            ensure(
                value >= 0.0 && value.is_finite(),
                key,
                value,
                "must be non-negative and finite",
            )?;
        }
        self.uav_specifications
            .validate()
            .within("uav_specifications")?;
        if let StartPosition::Position(p) = self.starting_position {
            ensure(
                Pose::from(p).is_valid(),
                "starting_position",
                p,
                "must be finite with a positive altitude",
            )?;
        }
        self.score_fn.validate().within("score_fn")?;
        self.mcts.validate().within("mcts")?;
        self.global_random.validate().within("global_random")?;
        self.local_random.validate().within("local_random")?;
        self.ssl_frontier.validate().within("ssl_frontier")
    }

    /// The checks that need the camera and the world (flight area at `altitude`, the
    /// start pose, the image planners' `edge_width` against the image size): run
    /// before any long work, so a misfit never waits for the first replan.
    pub fn validate_for(&self, camera: &Camera, world: &Rect) -> Result<(), ConfigError> {
        ensure(
            crate::planner::flight_area(camera, world, self.altitude).is_ok(),
            "altitude",
            self.altitude,
            &format!("no pose at this altitude keeps the footprint 1 m inside the world {world}"),
        )?;
        self.start_pose(camera, world).map_err(|e| {
            ConfigError::new("starting_position", self.starting_position, e.to_string())
        })?;
        if matches!(self.kind, PlannerKind::Image | PlannerKind::ImageGradient) {
            let [w, h] = camera.resolution();
            ensure(
                crate::image::check_edge_width(self.edge_width, w, h).is_ok(),
                "edge_width",
                self.edge_width,
                &format!("two strips exceed the {w}x{h} px image"),
            )?;
        }
        Ok(())
    }

    /// The first pose of every mission; a corner puts the footprint (at `altitude`) into that
    /// corner of `world`, so `top_left` is the reference's `(30, 30, 30)` at paper scale.
    pub fn start_pose(&self, camera: &Camera, world: &Rect) -> Result<Pose, PlanError> {
        let pose = match self.starting_position {
            StartPosition::Position(p) => Pose::from(p),
            StartPosition::Corner(corner) => {
                let area = camera.valid_positions(world, self.altitude, 0.0);
                let (x, y) = match corner {
                    Corner::TopLeft => (area.x0, area.y0),
                    Corner::TopRight => (area.x1, area.y0),
                    Corner::BottomLeft => (area.x0, area.y1),
                    Corner::BottomRight => (area.x1, area.y1),
                };
                Pose::new(x, y, self.altitude)
            }
        };
        camera.checked_footprint(&pose, world)?;
        Ok(pose)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ipp_core::CameraConfig;

    #[test]
    fn defaults_are_the_reference_values_and_valid() {
        let c = PlannerConfig::default();
        c.validate().unwrap();
        assert_eq!(c.kind, PlannerKind::FixedHorizon);
        assert_eq!(
            (c.max_iter, c.population_size, c.horizon_length),
            (45, 12, 5)
        );
    }

    #[test]
    fn yaml_with_reference_keys_and_aliases() {
        let c: PlannerConfig = serde_yaml_ng::from_str(
            "type: receding_horizon\naltitude: 20\nstarting_position: bottom_right\nmcts:\n  num_simulations: 10\n",
        )
        .unwrap();
        assert_eq!(c.kind, PlannerKind::FixedHorizon);
        assert_eq!(c.altitude, 20.0);
        assert_eq!(
            c.starting_position,
            StartPosition::Corner(Corner::BottomRight)
        );
        assert_eq!(c.mcts.num_simulations, 10);
        assert_eq!(c.mcts.discount_factor, 0.99);
        assert_eq!(
            (c.value_rule, c.informed_map_prior),
            (ValueRule::Iros, false)
        );
        let c: PlannerConfig =
            serde_yaml_ng::from_str("value_rule: tro\ninformed_map_prior: true").unwrap();
        assert_eq!((c.value_rule, c.informed_map_prior), (ValueRule::Tro, true));
        type Doc = std::collections::BTreeMap<String, PlannerConfig>;
        let err = serde_yaml_ng::from_str::<Doc>("planner:\n  value_rule: rtx\n").unwrap_err();
        assert!(
            err.to_string()
                .starts_with("planner.value_rule: unknown variant `rtx`"),
            "{err}"
        );
        let c: PlannerConfig =
            serde_yaml_ng::from_str("type: coverage\nstarting_position: [1, 2, 3]").unwrap();
        assert_eq!(c.kind, PlannerKind::Lawnmower);
        assert_eq!(
            c.starting_position,
            StartPosition::Position([1.0, 2.0, 3.0])
        );
    }

    #[test]
    fn unknown_keys_and_planners_are_named() {
        let err = serde_yaml_ng::from_str::<PlannerConfig>("altitudee: 3").unwrap_err();
        assert!(err.to_string().contains("altitudee"), "{err}");
        let err = serde_yaml_ng::from_str::<PlannerConfig>("type: astar").unwrap_err();
        let msg = err.to_string();
        assert!(
            msg.contains("astar") && msg.contains("fixed-horizon") && msg.contains("mcts"),
            "{msg}"
        );
        assert_eq!(
            PlannerKind::parse("Image_Gradient").unwrap(),
            PlannerKind::ImageGradient
        );
        for k in PlannerKind::ALL {
            assert_eq!(PlannerKind::parse(k.name()).unwrap(), k);
        }
    }

    /// The T-RO random planners: their own kinds (`global_random` is no longer `random`),
    /// their groups with the T-RO defaults, and validated values named by key.
    #[test]
    fn tro_random_planners_and_their_groups() {
        assert_eq!(
            PlannerKind::parse("global_random").unwrap(),
            PlannerKind::GlobalRandom
        );
        assert_eq!(
            PlannerKind::parse("local-random").unwrap(),
            PlannerKind::LocalRandom
        );
        assert_eq!(PlannerKind::GlobalRandom.name(), "global-random");
        let c = PlannerConfig::default();
        assert_eq!(
            (c.global_random.min_radius, c.global_random.max_radius),
            (30.0, 90.0)
        );
        assert_eq!(c.local_random.step_size, 50.0);
        let c: PlannerConfig = serde_yaml_ng::from_str(
            "type: local_random\nglobal_random: {min_radius: 9.6, max_radius: 28.8}\nlocal_random: {step_size: 16}\n",
        )
        .unwrap();
        c.validate().unwrap();
        assert_eq!(c.kind, PlannerKind::LocalRandom);
        assert_eq!(c.global_random.max_radius, 28.8);
        assert_eq!(c.local_random.step_size, 16.0);
        let err = serde_yaml_ng::from_str::<PlannerConfig>("local_random: {step: 3}").unwrap_err();
        assert!(err.to_string().contains("step"), "{err}");
        for (cfg, message) in [
            (
                GlobalRandomConfig {
                    min_radius: 40.0,
                    max_radius: 20.0,
                },
                "global_random.max_radius = 20.0: must be at least min_radius (40.0)",
            ),
            (
                GlobalRandomConfig {
                    min_radius: 0.0,
                    max_radius: 20.0,
                },
                "global_random.min_radius = 0.0: must be positive and finite",
            ),
        ] {
            let c = PlannerConfig {
                global_random: cfg,
                ..PlannerConfig::default()
            };
            let msg = c.validate().unwrap_err().to_string();
            assert!(msg.ends_with(message), "{msg}");
        }
        let c = PlannerConfig {
            local_random: LocalRandomConfig {
                step_size: f64::INFINITY,
            },
            ..PlannerConfig::default()
        };
        let msg = c.validate().unwrap_err().to_string();
        assert!(msg.contains("local_random.step_size = inf"), "{msg}");
        // Equal radii are a fixed jump length.
        GlobalRandomConfig {
            min_radius: 5.0,
            max_radius: 5.0,
        }
        .validate()
        .unwrap();
    }

    /// `type: ssl_frontier` and its group; the new keys stay out of a written default
    /// configuration, so existing configurations serialize as before.
    #[test]
    fn ssl_frontier_and_coverage_variant_keys() {
        assert_eq!(
            PlannerKind::parse("ssl_frontier").unwrap(),
            PlannerKind::SslFrontier
        );
        assert_eq!(PlannerKind::SslFrontier.name(), "ssl-frontier");
        let c = PlannerConfig::default();
        assert_eq!(c.ssl_frontier.step_size, 100);
        assert_eq!(c.coverage_variant, CoverageVariant::Tro);
        let yaml = serde_yaml_ng::to_string(&c).unwrap();
        assert!(
            !yaml.contains("ssl_frontier") && !yaml.contains("coverage_variant"),
            "{yaml}"
        );
        let c: PlannerConfig = serde_yaml_ng::from_str(
            "type: ssl_frontier\nssl_frontier: {step_size: 7}\ncoverage_variant: ssl\n",
        )
        .unwrap();
        c.validate().unwrap();
        assert_eq!(c.kind, PlannerKind::SslFrontier);
        assert_eq!(c.ssl_frontier.step_size, 7);
        assert_eq!(c.coverage_variant, CoverageVariant::Ssl);
        let yaml = serde_yaml_ng::to_string(&c).unwrap();
        assert!(
            yaml.contains("ssl_frontier:\n  step_size: 7")
                && yaml.contains("coverage_variant: ssl"),
            "{yaml}"
        );
        assert_eq!(serde_yaml_ng::from_str::<PlannerConfig>(&yaml).unwrap(), c);
        let zero = PlannerConfig {
            ssl_frontier: SslFrontierConfig { step_size: 0 },
            ..PlannerConfig::default()
        };
        assert_eq!(zero.validate().unwrap_err().key, "ssl_frontier.step_size");
        for bad in ["ssl_frontier: {step: 3}", "coverage_variant: iros"] {
            assert!(
                serde_yaml_ng::from_str::<PlannerConfig>(bad).is_err(),
                "{bad}"
            );
        }
    }

    #[test]
    fn bad_values_name_their_key() {
        let c = PlannerConfig {
            sigma0: [30.0, 0.0, 0.01],
            ..PlannerConfig::default()
        };
        assert!(
            c.validate()
                .unwrap_err()
                .to_string()
                .contains("sigma0 = [30.0, 0.0, 0.01]")
        );
        let mut c = PlannerConfig::default();
        c.mcts.discount_factor = 1.5;
        assert!(
            c.validate()
                .unwrap_err()
                .to_string()
                .contains("mcts.discount_factor")
        );
        let c = PlannerConfig {
            population_size: 1,
            ..PlannerConfig::default()
        };
        assert!(
            c.validate()
                .unwrap_err()
                .to_string()
                .contains("population_size")
        );
    }

    #[test]
    fn start_corners() {
        let cam = Camera::new(&CameraConfig::default()).unwrap();
        let world = Rect::new(0.0, 0.0, 900.0, 900.0);
        let mut c = PlannerConfig::default();
        assert_eq!(
            c.start_pose(&cam, &world).unwrap(),
            Pose::new(30.0, 30.0, 30.0)
        );
        let near = |a: Pose, b: Pose| a.distance(&b) < 1e-9;
        c.starting_position = StartPosition::Corner(Corner::TopLeft);
        assert!(near(
            c.start_pose(&cam, &world).unwrap(),
            Pose::new(30.0, 30.0, 30.0)
        ));
        c.starting_position = StartPosition::Corner(Corner::BottomRight);
        assert!(near(
            c.start_pose(&cam, &world).unwrap(),
            Pose::new(870.0, 870.0, 30.0)
        ));
        c.starting_position = StartPosition::Position([10.0, 30.0, 30.0]);
        assert!(c.start_pose(&cam, &world).is_err());
    }

    #[test]
    fn misfits_with_camera_and_world_are_found_before_flying() {
        let cam = Camera::new(&CameraConfig {
            resolution: [32, 32],
            angle: [45.0, 45.0],
            ..CameraConfig::default()
        })
        .unwrap();
        let world = Rect::new(0.0, 0.0, 120.0, 120.0);
        let ok = PlannerConfig {
            kind: PlannerKind::Image,
            altitude: 10.0,
            starting_position: StartPosition::Position([11.0, 11.0, 10.0]),
            ..PlannerConfig::default()
        };
        ok.validate_for(&cam, &world).unwrap();
        // 2 x 17 px of edge strips do not fit a 32 px image; only image planners care.
        let wide = PlannerConfig {
            edge_width: 17,
            ..ok.clone()
        };
        assert_eq!(
            wide.validate_for(&cam, &world).unwrap_err().to_string(),
            "config error: edge_width = 17: two strips exceed the 32x32 px image"
        );
        PlannerConfig {
            kind: PlannerKind::Lawnmower,
            ..wide
        }
        .validate_for(&cam, &world)
        .unwrap();
        // At 70 m the 140 m footprint leaves no position inside the 120 m world.
        let high = PlannerConfig {
            altitude: 70.0,
            ..ok.clone()
        };
        assert_eq!(high.validate_for(&cam, &world).unwrap_err().key, "altitude");
        let outside = PlannerConfig {
            starting_position: StartPosition::Position([5.0, 11.0, 10.0]),
            ..ok
        };
        assert_eq!(
            outside.validate_for(&cam, &world).unwrap_err().key,
            "starting_position"
        );
    }
}
