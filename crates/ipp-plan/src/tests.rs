//! Properties every planner must satisfy, on small random maps.
use crate::testutil::DenseMap;
use crate::*;
use ipp_core::{Camera, CameraConfig, CellRect, Pose, Rect, UavSpec};
use ndarray::Array2;
use proptest::prelude::*;

/// A 300 m world on a 1.5 m grid (200 x 200 cells), 60 m footprints at 30 m, 40 x 40 px images.
struct Scene {
    camera: Camera,
    uav: UavSpec,
    world: Rect,
    map: DenseMap,
    values: Array2<f32>,
}

fn scene(seed: u64, observed: &[(f64, f64)]) -> Scene {
    let camera = Camera::new(&CameraConfig {
        resolution: [40, 40],
        angle: [45.0, 45.0],
        ..CameraConfig::default()
    })
    .unwrap();
    let world = Rect::new(0.0, 0.0, 300.0, 300.0);
    let blocks: Vec<CellRect> = observed
        .iter()
        .map(|&(x, y)| {
            ipp_core::Grid::new(1.5, 200, 200)
                .unwrap()
                .cells_of(&camera.footprint(&Pose::new(x, y, 30.0)))
        })
        .collect();
    let map = DenseMap::observed(200, 200, 1.5, &blocks, |r, c| {
        ((r * 7 + c * 13 + seed as usize) % 17) as f64 / 17.0
    });
    let u = Array2::from_shape_fn((40, 40), |(r, c)| {
        ((r * 3 + c * 5 + seed as usize) % 11) as f32 / 11.0
    });
    Scene {
        camera,
        uav: UavSpec::default(),
        world,
        map,
        values: u,
    }
}

impl Scene {
    fn ctx(&self, pose: Pose, budget: f64, mission: usize) -> PlanContext<'_> {
        PlanContext {
            map: &self.map,
            pose,
            remaining_budget: budget,
            mission_budget: MISSION_BUDGET,
            mission,
            image_values: Some(self.values.view()),
            uav: &self.uav,
            camera: &self.camera,
            world: self.world,
        }
    }
}

/// The whole budget of the scenes' missions, s (the reward's time normaliser).
const MISSION_BUDGET: f64 = 1800.0;

fn near(a: Pose, b: Pose) -> bool {
    a.distance(&b) < 1e-9
}

fn small_config(kind: PlannerKind, seed: u64) -> PlannerConfig {
    PlannerConfig {
        kind,
        seed,
        max_iter: 8,
        mcts: MctsConfig {
            num_simulations: 60,
            ..MctsConfig::default()
        },
        ..PlannerConfig::default()
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]

    /// Whatever the map, pose and budget, an answer is in the valid area and affordable.
    #[test]
    fn every_planner_stays_in_bounds_and_budget(
        seed in 0u64..1000,
        x in 31.0f64..269.0, y in 31.0f64..269.0,
        budget in 0.0f64..400.0,
        mission in 0usize..4,
        others in proptest::collection::vec((31.0f64..269.0, 31.0f64..269.0), 0..6),
    ) {
        let mut observed = others.clone();
        observed.push((x, y));
        let s = scene(seed, &observed);
        let pose = Pose::new(x, y, 30.0);
        for kind in PlannerKind::ALL {
            let mut planner = build_planner(&small_config(kind, seed)).unwrap();
            let mut ctx = s.ctx(pose, budget, mission);
            for step in 0..3 {
                let Some(next) = planner.replan(&ctx).unwrap() else { break };
                prop_assert!(ctx.admissible(&next), "{kind} step {step}: {next} from {} with {} s", ctx.pose, ctx.remaining_budget);
                ctx.remaining_budget -= ctx.flight_time(&next);
                ctx.pose = next;
            }
        }
    }

    /// The value a plan reports is the reward model's value of the path it chose.
    #[test]
    fn fixed_horizon_reports_the_value_of_its_path(seed in 0u64..1000, x in 31.0f64..269.0, y in 31.0f64..269.0, budget in 20.0f64..1800.0) {
        let s = scene(seed, &[(x, y), (150.0, 150.0)]);
        let ctx = s.ctx(Pose::new(x, y, 30.0), budget, 0);
        let mut planner = FixedHorizonPlanner::new(&small_config(PlannerKind::FixedHorizon, seed));
        if let Some(plan) = planner.plan(&ctx).unwrap() {
            let mut scratch = Vec::new();
            let value = planner.model(&ctx).path_value(&ctx, &plan.chosen, &mut scratch);
            prop_assert!((value - plan.chosen_value).abs() <= 1e-9 * value.abs().max(1.0));
        }
    }
}

/// CMA-ES improves on the greedy lattice seed when the best footprint lies between
/// lattice points: a 60 m square of uncertainty centred at (90, 90) m on an otherwise
/// certain, once-seen map, where the nearest lattice waypoints (about 40 m apart) see
/// under half of it.
#[test]
fn fixed_horizon_improves_on_an_off_lattice_seed() {
    let cells = 200;
    let in_square = |i: usize| (40..80).contains(&i);
    let mi = Array2::from_shape_fn((cells, cells), |(r, c)| {
        f64::from(u8::from(in_square(r) && in_square(c)))
    });
    let mut s = scene(0, &[]);
    s.map = DenseMap::from_layers(mi, Array2::ones((cells, cells)), 1.5);
    let ctx = s.ctx(Pose::new(250.0, 250.0, 30.0), 1800.0, 0);
    let cfg = PlannerConfig {
        horizon_length: 1,
        max_iter: 30,
        ..small_config(PlannerKind::FixedHorizon, 0)
    };
    let plan = FixedHorizonPlanner::new(&cfg).plan(&ctx).unwrap().unwrap();
    let centre = Pose::new(90.0, 90.0, 30.0);
    assert!(plan.chosen_value > 1.3 * plan.greedy_value, "{plan:?}");
    assert!(
        plan.chosen[0].distance(&centre) < plan.greedy[0].distance(&centre),
        "{plan:?}"
    );
}

#[test]
fn lawnmower_flies_the_closed_form_and_stops() {
    let s = scene(0, &[(30.0, 30.0)]);
    let mut planner = build_planner(&small_config(PlannerKind::Lawnmower, 0)).unwrap();
    let mut ctx = s.ctx(Pose::new(30.0, 30.0, 30.0), 1e6, 0);
    let mut flown = Vec::new();
    while let Some(p) = planner.replan(&ctx).unwrap() {
        ctx.pose = p;
        flown.push(p);
    }
    // Area 31..269: int(238 / 30) + 1 = 8 positions per axis, 64 waypoints.
    let expected = lawnmower_waypoints(&Rect::new(31.0, 31.0, 269.0, 269.0), 30.0, 30.0, false);
    assert_eq!(flown.len(), 64);
    assert!(flown.iter().zip(&expected).all(|(a, b)| near(*a, *b)));
    assert!(near(flown[0], Pose::new(31.0, 31.0, 30.0)));
    assert!(
        near(flown[8], Pose::new(269.0, 65.0, 30.0))
            && near(flown[15], Pose::new(31.0, 65.0, 30.0))
    );
    // Mission 1: 50 m rows along y; a small budget ends the mission early.
    let ctx = s.ctx(Pose::new(30.0, 30.0, 30.0), 2.0, 1);
    assert!(near(
        planner.replan(&ctx).unwrap().unwrap(),
        Pose::new(31.0, 31.0, 30.0)
    ));
    let ctx = s.ctx(Pose::new(31.0, 31.0, 30.0), 1.0, 1);
    assert_eq!(planner.replan(&ctx).unwrap(), None);
}

#[test]
fn image_planner_moves_towards_the_uncertain_edge() {
    let mut s = scene(0, &[(150.0, 150.0)]);
    let mut u = Array2::<f32>::zeros((40, 40));
    u.column_mut(39).fill(1.0); // right edge uncertain
    s.values = u;
    let ctx = s.ctx(Pose::new(150.0, 150.0, 30.0), 100.0, 0);
    let mut p = build_planner(&small_config(PlannerKind::Image, 0)).unwrap();
    assert_eq!(p.replan(&ctx).unwrap(), Some(Pose::new(200.0, 150.0, 30.0)));
    // Against the right border the step is clipped; at the border the next edge is taken.
    let ctx = s.ctx(Pose::new(269.0, 150.0, 30.0), 100.0, 0);
    assert_ne!(p.replan(&ctx).unwrap().map(|q| q.x), Some(269.0 + 50.0));
    // The gradient variant prefers the step between columns 38 and 39 as well.
    let mut g = build_planner(&small_config(PlannerKind::ImageGradient, 0)).unwrap();
    let ctx = s.ctx(Pose::new(150.0, 150.0, 30.0), 100.0, 0);
    assert_eq!(g.replan(&ctx).unwrap(), Some(Pose::new(200.0, 150.0, 30.0)));
    let mut ctx = ctx;
    ctx.image_values = None;
    assert!(matches!(
        p.replan(&ctx),
        Err(PlanError::MissingImageValues { .. })
    ));
}

#[test]
fn frontier_goes_to_the_uncertain_side_of_the_boundary() {
    // Two observed footprints; the right one far more uncertain.
    let camera = Camera::new(&CameraConfig {
        resolution: [40, 40],
        angle: [45.0, 45.0],
        ..CameraConfig::default()
    })
    .unwrap();
    let grid = ipp_core::Grid::new(1.5, 200, 200).unwrap();
    let left = grid.cells_of(&camera.footprint(&Pose::new(60.0, 150.0, 30.0)));
    let right = grid.cells_of(&camera.footprint(&Pose::new(240.0, 150.0, 30.0)));
    let mut s = scene(0, &[]);
    s.map = DenseMap::observed(200, 200, 1.5, &[left, right], |_, c| {
        if c > 100 { 0.9 } else { 0.1 }
    });
    let ctx = s.ctx(Pose::new(60.0, 150.0, 30.0), 1000.0, 0);
    let next = build_planner(&small_config(PlannerKind::Frontier, 0))
        .unwrap()
        .replan(&ctx)
        .unwrap()
        .unwrap();
    assert!(next.x > 150.0, "{next}");
    // Everything observed: no frontier, mission over.
    s.map = DenseMap::observed(200, 200, 1.5, &[grid.all()], |_, _| 0.5);
    let ctx = s.ctx(Pose::new(60.0, 150.0, 30.0), 1000.0, 0);
    assert_eq!(
        build_planner(&small_config(PlannerKind::Frontier, 0))
            .unwrap()
            .replan(&ctx)
            .unwrap(),
        None
    );
}

#[test]
fn planners_explore_unknown_terrain_and_are_reproducible() {
    let s = scene(3, &[(40.0, 40.0)]);
    let ctx = s.ctx(Pose::new(40.0, 40.0, 30.0), 1800.0, 0);
    for kind in [
        PlannerKind::FixedHorizon,
        PlannerKind::Mcts,
        PlannerKind::Random,
    ] {
        let a = build_planner(&small_config(kind, 7))
            .unwrap()
            .replan(&ctx)
            .unwrap()
            .unwrap();
        let b = build_planner(&small_config(kind, 7))
            .unwrap()
            .replan(&ctx)
            .unwrap()
            .unwrap();
        assert_eq!(a, b, "{kind}");
        if kind != PlannerKind::Random {
            // Leaving the observed corner is the informative move.
            assert!(a.distance(&ctx.pose) >= 29.0, "{kind}: {a}");
        }
    }
}

#[test]
fn tiny_world_is_a_typed_error() {
    let mut s = scene(0, &[]);
    s.world = Rect::new(0.0, 0.0, 61.0, 61.0);
    let ctx = s.ctx(Pose::new(30.5, 30.5, 30.0), 100.0, 0);
    for kind in [
        PlannerKind::Random,
        PlannerKind::GlobalRandom,
        PlannerKind::LocalRandom,
        PlannerKind::SslFrontier,
    ] {
        let err = build_planner(&small_config(kind, 0))
            .unwrap()
            .replan(&ctx)
            .unwrap_err();
        assert!(
            matches!(err, PlanError::WorldTooSmall { .. }),
            "{kind}: {err}"
        );
    }
}

/// Flies up to `steps` replans of `kind` from `start` with `budget`, returning the poses.
fn fly(
    s: &Scene,
    kind: PlannerKind,
    seed: u64,
    start: Pose,
    budget: f64,
    mission: usize,
    steps: usize,
) -> Vec<Pose> {
    let mut planner = build_planner(&small_config(kind, seed)).unwrap();
    let mut ctx = s.ctx(start, budget, mission);
    let mut flown = Vec::new();
    while flown.len() < steps {
        let Some(next) = planner.replan(&ctx).unwrap() else {
            break;
        };
        assert!(
            ctx.admissible(&next),
            "{kind} seed {seed}: {next} from {}",
            ctx.pose
        );
        ctx.remaining_budget -= ctx.flight_time(&next);
        ctx.pose = next;
        flown.push(next);
    }
    flown
}

/// Global random: every jump is `min_radius..=max_radius` long (default 30-90 m), in the
/// valid area (31..269 m here) and the budget, for many seeds and starts.
#[test]
fn global_random_jumps_within_its_radii_area_and_budget() {
    let s = scene(0, &[]);
    for seed in 0..40 {
        let start = Pose::new(31.0 + 6.0 * seed as f64, 269.0 - 5.0 * seed as f64, 30.0);
        let path = fly(&s, PlannerKind::GlobalRandom, seed, start, 400.0, 0, 20);
        assert!(!path.is_empty(), "seed {seed}");
        let mut from = start;
        for p in &path {
            let r = (p.x - from.x).hypot(p.y - from.y);
            assert!(
                (30.0 - 1e-9..=90.0 + 1e-9).contains(&r),
                "seed {seed}: jump of {r} m"
            );
            assert_eq!(p.z, 30.0);
            from = *p;
        }
    }
    // No affordable jump: 30 m take longer than 1 s, so 1000 draws fail and the mission ends.
    let ctx = s.ctx(Pose::new(150.0, 150.0, 30.0), 1.0, 0);
    let mut planner = build_planner(&small_config(PlannerKind::GlobalRandom, 0)).unwrap();
    assert_eq!(planner.replan(&ctx).unwrap(), None);
}

/// Local random: axis moves of exactly `step_size`, in the valid area and the budget.
#[test]
fn local_random_moves_one_step_along_an_axis() {
    let s = scene(0, &[]);
    let mut directions = std::collections::BTreeSet::new();
    for seed in 0..40 {
        let start = Pose::new(31.0 + 6.0 * seed as f64, 150.0, 30.0);
        let path = fly(&s, PlannerKind::LocalRandom, seed, start, 600.0, 0, 15);
        assert_eq!(
            path.len(),
            15,
            "seed {seed}: a step always fits in the open"
        );
        let mut from = start;
        for p in &path {
            let (dx, dy) = (p.x - from.x, p.y - from.y);
            assert!(
                (dx.abs() == 50.0 && dy == 0.0) || (dx == 0.0 && dy.abs() == 50.0),
                "seed {seed}: move ({dx}, {dy})"
            );
            directions.insert((dx as i64, dy as i64));
            from = *p;
        }
    }
    assert_eq!(directions.len(), 4, "{directions:?}");
}

/// Boxed into the valid area's corner, only the two inward moves are valid; with a budget
/// too small for a 50 m move the mission ends instead of raising (T-RO raises).
#[test]
fn local_random_ends_the_mission_when_boxed_in() {
    let s = scene(0, &[]);
    let corner = Pose::new(31.0, 31.0, 30.0);
    for seed in 0..20 {
        let mut planner = build_planner(&small_config(PlannerKind::LocalRandom, seed)).unwrap();
        let next = planner.replan(&s.ctx(corner, 600.0, 0)).unwrap().unwrap();
        assert!(
            near(next, Pose::new(81.0, 31.0, 30.0)) || near(next, Pose::new(31.0, 81.0, 30.0)),
            "{next}"
        );
        assert_eq!(planner.replan(&s.ctx(corner, 5.0, 1)).unwrap(), None);
    }
}

/// A mission replays identically from its seed, whatever the planner flew before it, and
/// missions draw from different streams.
#[test]
fn tro_random_planners_replay_their_missions() {
    let s = scene(0, &[]);
    let start = Pose::new(150.0, 150.0, 30.0);
    for kind in [PlannerKind::GlobalRandom, PlannerKind::LocalRandom] {
        let first = fly(&s, kind, 7, start, 600.0, 1, 12);
        assert_eq!(first, fly(&s, kind, 7, start, 600.0, 1, 12), "{kind}");
        assert_ne!(first, fly(&s, kind, 7, start, 600.0, 2, 12), "{kind}");
        assert_ne!(first, fly(&s, kind, 8, start, 600.0, 1, 12), "{kind}");
        // Mission 0, then mission 1 on the same planner: mission 1 as flown alone.
        let mut planner = build_planner(&small_config(kind, 7)).unwrap();
        planner.replan(&s.ctx(start, 600.0, 0)).unwrap().unwrap();
        let again = planner.replan(&s.ctx(start, 600.0, 1)).unwrap();
        assert_eq!(again, Some(first[0]), "{kind}");
    }
}

#[test]
fn representation_view_sums_the_novelty_map_and_keeps_the_terrain_hits() {
    use ipp_map::{MapperConfig, TerrainMap, ValueLayer};
    let cfg = MapperConfig {
        map_boundary: [10, 10],
        ground_resolution: [1.0, 1.0],
        class_number: 3,
        ..MapperConfig::default()
    };
    let mut terrain = TerrainMap::new(&cfg).unwrap();
    let mut novelty = ValueLayer::new(&cfg, 0.0).unwrap();
    let fp = Rect::new(0.0, 0.0, 2.0, 2.0);
    let probs = ndarray::Array3::from_elem((3, 2, 2), 1.0 / 3.0);
    let prediction = ipp_core::Prediction::new(probs, Array2::from_elem((2, 2), 0.2f32)).unwrap();
    terrain.update(&prediction, &fp).unwrap();
    novelty
        .update(ndarray::arr2(&[[0.5f32, 1.0], [0.0, 0.5]]).view(), &fp)
        .unwrap();
    let view = RepresentationView {
        terrain: &terrain,
        representation: &novelty,
    };
    let block = CellRect {
        r0: 0,
        r1: 3,
        c0: 0,
        c1: 3,
    };
    assert!((view.uncertainty_sum(&block) - 2.0).abs() < 1e-9);
    assert!((terrain.uncertainty_sum(&block) - 0.8).abs() < 1e-6);
    assert_eq!(view.hit_sum(&block), 4.0);
    assert_eq!(view.unknown_count(&block), 5.0);
}

#[test]
fn the_objective_sets_the_value_of_unknown_cells_and_is_validated() {
    let mut cfg = PlannerConfig::default();
    assert_eq!(cfg.unknown_value(), 0.15);
    cfg.objective_fn = Objective::Representation;
    assert_eq!(cfg.unknown_value(), 0.7);
    // The planners' reward takes the objective's prior and the mission's whole budget.
    let s = scene(0, &[(150.0, 150.0)]);
    let ctx = s.ctx(Pose::new(150.0, 150.0, 30.0), 100.0, 0);
    let model = FixedHorizonPlanner::new(&cfg).model(&ctx);
    assert_eq!(
        (model.unknown_uncertainty, model.budget),
        (0.7, MISSION_BUDGET)
    );
    cfg.representation_prior_const = -1.0;
    let err = cfg.validate().unwrap_err();
    assert_eq!(err.key, "representation_prior_const");
    let yaml = "objective_fn: representation\nrepresentation_prior_const: 0.5\n";
    let parsed: PlannerConfig = serde_yaml_ng::from_str(yaml).unwrap();
    assert_eq!(parsed.objective_fn, Objective::Representation);
    assert!(serde_yaml_ng::from_str::<PlannerConfig>("objective_fn: novelty\n").is_err());
}

#[test]
fn planner_arms_name_a_planner_and_optionally_its_objective() {
    let arm = PlannerArm::parse("receding_horizon+Representation").unwrap();
    assert_eq!(arm.kind, PlannerKind::FixedHorizon);
    assert_eq!(arm.objective, Some(Objective::Representation));
    assert_eq!(arm.name(), "fixed-horizon+representation");
    let plain = PlannerArm::parse("coverage").unwrap();
    assert_eq!(
        (plain.name().as_str(), plain.objective),
        ("lawnmower", None)
    );
    let mut cfg = PlannerConfig {
        objective_fn: Objective::Representation,
        ..PlannerConfig::default()
    };
    plain.apply(&mut cfg);
    assert_eq!(cfg.kind, PlannerKind::Lawnmower);
    assert_eq!(cfg.objective_fn, Objective::Representation, "kept");
    PlannerArm::parse("mcts+uncertainty")
        .unwrap()
        .apply(&mut cfg);
    assert_eq!(
        (cfg.kind, cfg.objective_fn),
        (PlannerKind::Mcts, Objective::Uncertainty)
    );
    let err = PlannerArm::parse("mcts+novelty").unwrap_err().to_string();
    assert!(
        err.contains("`novelty`") && err.contains("mcts+novelty"),
        "{err}"
    );
    assert!(PlannerArm::parse("nope+uncertainty").is_err());
}

/// `value_rule: tro` frontier: the IROS rule goes to the more uncertain side, the T-RO
/// rule away from it when labels cover it (its train counts divide the value).
#[test]
fn tro_frontier_avoids_where_labels_exist() {
    let camera = Camera::new(&CameraConfig {
        resolution: [40, 40],
        ..CameraConfig::default()
    })
    .unwrap();
    let grid = ipp_core::Grid::new(1.5, 200, 200).unwrap();
    let left = grid.cells_of(&camera.footprint(&Pose::new(60.0, 150.0, 30.0)));
    let right = grid.cells_of(&camera.footprint(&Pose::new(240.0, 150.0, 30.0)));
    let train = Array2::from_shape_fn((200, 200), |(_, c)| if c > 100 { 50.0 } else { 0.0 });
    let mut s = scene(0, &[]);
    s.map = DenseMap::observed(200, 200, 1.5, &[left, right], |_, c| {
        if c > 100 { 0.9 } else { 0.1 }
    })
    .with_train(&train);
    let ctx = s.ctx(Pose::new(150.0, 150.0, 30.0), 1000.0, 0);
    let plan = |rule| {
        let cfg = PlannerConfig {
            value_rule: rule,
            ..small_config(PlannerKind::Frontier, 0)
        };
        build_planner(&cfg).unwrap().replan(&ctx).unwrap().unwrap()
    };
    assert!(plan(ValueRule::Iros).x > 150.0);
    assert!(plan(ValueRule::Tro).x < 150.0);
}

/// `value_rule: tro` MCTS with a horizon of one step: each root child's mean return is
/// its step reward, so the answer is the move of the highest brute-force T-RO value
/// `(observed MI + 0.15 x unknown cells) / (train counts + 1)`.
#[test]
fn tro_mcts_picks_the_move_of_the_highest_hand_computed_value() {
    let grid = ipp_core::Grid::new(1.5, 200, 200).unwrap();
    let mut s = scene(3, &[(150.0, 150.0), (150.0, 90.0)]);
    // Fewer labels towards the bottom right; the observed cells (uncertainty up to
    // 16/17) above the start compete with the unknown ones below it.
    let train = Array2::from_shape_fn((200, 200), |(r, c)| ((400 - r - c) / 40) as f64);
    let blocks: Vec<CellRect> = [(150.0, 150.0), (150.0, 90.0)]
        .iter()
        .map(|&(x, y)| grid.cells_of(&s.camera.footprint(&Pose::new(x, y, 30.0))))
        .collect();
    s.map = DenseMap::observed(200, 200, 1.5, &blocks, |r, c| {
        ((r * 7 + c * 13 + 3) % 17) as f64 / 17.0
    })
    .with_train(&train);
    let start = Pose::new(150.0, 150.0, 30.0);
    let ctx = s.ctx(start, 1000.0, 0);
    let hand = |pose: &Pose| {
        let b = ctx.cells(pose);
        let (mut score, mut labels) = (0.0, 0.0);
        for r in b.r0..b.r1 {
            for c in b.c0..b.c1 {
                score += if s.map.hits[(r, c)] > 0.0 {
                    s.map.mi[(r, c)]
                } else {
                    0.15
                };
                labels += train[(r, c)];
            }
        }
        score / (labels + 1.0)
    };
    let moves = [(60.0, 0.0), (-60.0, 0.0), (0.0, 60.0), (0.0, -60.0)]
        .map(|(dx, dy)| Pose::new(start.x + dx, start.y + dy, 30.0));
    let best = *moves
        .iter()
        .max_by(|a, b| hand(a).total_cmp(&hand(b)))
        .unwrap();
    let values = moves.map(|m| hand(&m));
    let mut sorted = values;
    sorted.sort_by(f64::total_cmp);
    assert!(
        sorted[3] > sorted[2] * 1.01,
        "a clear best move: {values:?}"
    );
    let cfg = PlannerConfig {
        value_rule: ValueRule::Tro,
        horizon_length: 1,
        mcts: MctsConfig {
            step_sizes: vec![60.0],
            num_simulations: 40,
            ..MctsConfig::default()
        },
        ..small_config(PlannerKind::Mcts, 0)
    };
    let next = build_planner(&cfg).unwrap().replan(&ctx).unwrap().unwrap();
    assert!(near(next, best), "{next} instead of {best}: {values:?}");
}

fn ssl_config(step_size: usize, seed: u64) -> PlannerConfig {
    PlannerConfig {
        ssl_frontier: SslFrontierConfig { step_size },
        ..small_config(PlannerKind::SslFrontier, seed)
    }
}

/// Under 5 s of budget the mission ends, even with a candidate 2.5 s away; from 5 s on
/// that candidate (the first contour cell of the observed footprint, 3 m away) is flown.
#[test]
fn ssl_frontier_stops_under_5_s() {
    let s = scene(0, &[(150.0, 150.0)]);
    // Footprint cells 80..120 on both axes: the contour starts at cell (80, 80).
    let candidate = Pose::new(120.75, 120.75, 30.0);
    let pose = Pose::new(123.75, 120.75, 30.0);
    let mut planner = build_planner(&ssl_config(100, 0)).unwrap();
    assert!((s.ctx(pose, 10.0, 0).flight_time(&candidate) - 2.5).abs() < 1e-12);
    assert_eq!(planner.replan(&s.ctx(pose, 4.999, 0)).unwrap(), None);
    let next = planner.replan(&s.ctx(pose, 5.0, 0)).unwrap().unwrap();
    assert!(near(next, candidate), "{next}");
}

/// The answer is the best candidate within the remaining budget: with the budget for
/// everything, the uncertain region far away; with 40 s, the best of the near ones.
#[test]
fn ssl_frontier_skips_candidates_beyond_the_budget() {
    let grid = ipp_core::Grid::new(1.5, 200, 200).unwrap();
    let mut s = scene(0, &[]);
    let blocks = [(60.0, 150.0), (240.0, 150.0)]
        .map(|(x, y)| grid.cells_of(&s.camera.footprint(&Pose::new(x, y, 30.0))));
    s.map = DenseMap::observed(
        200,
        200,
        1.5,
        &blocks,
        |_, c| if c > 100 { 0.9 } else { 0.1 },
    );
    let start = Pose::new(60.0, 150.0, 30.0);
    let cfg = ssl_config(20, 0);
    let planner = SslFrontierPlanner::new(&cfg);
    // The best affordable candidate, by hand.
    let best_within = |budget: f64| {
        let ctx = s.ctx(start, budget, 0);
        planner
            .candidate_cells(&s.map)
            .into_iter()
            .map(|(r, c)| {
                let (x, y) = grid.cell_centre(r, c);
                Pose::new(x, y, 30.0)
            })
            .filter(|p| ctx.admissible(p) && !near(*p, start))
            .map(|p| (ssl_value(&s.map, &ctx.cells(&p), 0.15), p))
            .max_by(|a, b| a.0.total_cmp(&b.0))
            .unwrap()
    };
    for (budget, right) in [(1000.0, true), (40.0, false)] {
        let ctx = s.ctx(start, budget, 0);
        let next = build_planner(&cfg).unwrap().replan(&ctx).unwrap().unwrap();
        assert!(ctx.admissible(&next));
        assert_eq!(next.x > 150.0, right, "{budget} s: {next}");
        let (value, best) = best_within(budget);
        assert!(near(next, best), "{budget} s: {next} instead of {best}");
        assert_eq!(ssl_value(&s.map, &ctx.cells(&next), 0.15), value);
    }
    // The far region's best is beyond 40 s.
    assert!(s.ctx(start, 0.0, 0).flight_time(&best_within(1000.0).1) > 40.0);
}

/// Four exactly tied candidates (the corners of a certain square, symmetric footprints):
/// a draw from the mission's seeded stream picks one, the same for the same seed and
/// mission, and the seeds reach several of them.
#[test]
fn ssl_frontier_draws_exact_ties_from_the_seeded_stream() {
    let mut s = scene(0, &[]);
    let square = CellRect {
        r0: 100,
        c0: 100,
        r1: 200,
        c1: 200,
    };
    s.map = DenseMap::observed(300, 300, 1.0, &[square], |_, _| 0.0);
    // 30.2 m: the footprints' edges fall off cell boundaries, so the corners see alike.
    let cfg = |seed| PlannerConfig {
        altitude: 30.2,
        ..ssl_config(99, seed)
    };
    let corners = [
        (100.5, 100.5),
        (100.5, 199.5),
        (199.5, 199.5),
        (199.5, 100.5),
    ]
    .map(|(x, y)| Pose::new(x, y, 30.2));
    let start = Pose::new(150.0, 150.0, 30.2);
    let ctx = s.ctx(start, 1000.0, 0);
    let planner = SslFrontierPlanner::new(&cfg(0));
    assert_eq!(planner.candidate_cells(&s.map).len(), 4);
    let values = corners.map(|p| ssl_value(&s.map, &ctx.cells(&p), 0.15));
    assert!(
        values.iter().all(|v| *v == values[0] && *v > 0.0),
        "{values:?}"
    );
    let mut picked = std::collections::BTreeSet::new();
    for seed in 0..32 {
        let a = build_planner(&cfg(seed))
            .unwrap()
            .replan(&ctx)
            .unwrap()
            .unwrap();
        let b = build_planner(&cfg(seed))
            .unwrap()
            .replan(&ctx)
            .unwrap()
            .unwrap();
        assert_eq!(a, b, "seed {seed}");
        let i = corners.iter().position(|c| near(*c, a)).expect("a corner");
        picked.insert(i);
        // Mission 1 after mission 0 on one planner: mission 1 as drawn alone.
        let mut planner = build_planner(&cfg(seed)).unwrap();
        planner.replan(&ctx).unwrap();
        let again = planner.replan(&s.ctx(start, 1000.0, 1)).unwrap();
        let alone = build_planner(&cfg(seed))
            .unwrap()
            .replan(&s.ctx(start, 1000.0, 1))
            .unwrap();
        assert_eq!(again, alone, "seed {seed}");
    }
    assert!(picked.len() >= 2, "{picked:?}");
}

/// A mission over a real terrain map (every image fused and labelled, so most known
/// cells carry train counts): every answer is admissible, its value is the brute-force
/// per-cell sum over the map's cells, and the mission ends within its budget.
#[test]
fn ssl_frontier_flies_an_admissible_mission_over_a_terrain_map() {
    use ipp_map::{MapperConfig, TerrainMap};
    let s = scene(0, &[]);
    let mut map = TerrainMap::new(&MapperConfig {
        map_boundary: [200, 200],
        ground_resolution: [1.5, 1.5],
        class_number: 3,
        ..MapperConfig::default()
    })
    .unwrap();
    let cfg = PlannerConfig {
        unknown_uncertainty: 0.2,
        ..ssl_config(25, 3)
    };
    let mut planner = build_planner(&cfg).unwrap();
    let (mut pose, mut budget) = (Pose::new(31.0, 31.0, 30.0), 600.0);
    let mut flown = 0;
    for step in 0..30 {
        // Uncertainty varies over the image and from image to image.
        let u = Array2::from_shape_fn((40, 40), |(r, c)| {
            ((r + 2 * c + 7 * step) % 13) as f32 / 13.0
        });
        let probs = ndarray::Array3::from_elem((3, 40, 40), 1.0 / 3.0);
        let footprint = s.camera.footprint(&pose);
        map.update(&ipp_core::Prediction::new(probs, u).unwrap(), &footprint)
            .unwrap();
        if step % 3 != 2 {
            map.add_train_count(&footprint).unwrap();
        }
        let ctx = PlanContext {
            map: &map,
            pose,
            remaining_budget: budget,
            mission_budget: 600.0,
            mission: 0,
            image_values: None,
            uav: &s.uav,
            camera: &s.camera,
            world: s.world,
        };
        let Some(next) = planner.replan(&ctx).unwrap() else {
            break;
        };
        assert!(ctx.admissible(&next), "step {step}: {next} from {pose}");
        assert!(!near(next, pose));
        let cells = ctx.cells(&next);
        let mut hand = 0.0;
        for r in cells.r0..cells.r1 {
            for c in cells.c0..cells.c1 {
                let train = f64::from(map.train_count(r, c).unwrap());
                let mi = f64::from(map.uncertainty(r, c).unwrap());
                hand += match map.hits(r, c).unwrap() {
                    0 => 0.2,
                    _ if train > 0.0 => mi / train,
                    _ => mi,
                };
            }
        }
        let value = ssl_value(&map, &cells, 0.2);
        assert!(
            (value - hand).abs() < 1e-6 * hand.max(1.0),
            "step {step}: {value} vs {hand}"
        );
        budget -= ctx.flight_time(&next);
        pose = next;
        flown += 1;
    }
    assert!(
        flown >= 5 && budget >= 0.0,
        "{flown} steps, {budget} s left"
    );
}

/// `coverage_variant: ssl`: int(238 / 30) + 2 = 9 positions per line instead of 8.
#[test]
fn lawnmower_ssl_variant_flies_one_more_position_per_line() {
    let s = scene(0, &[(30.0, 30.0)]);
    let cfg = PlannerConfig {
        coverage_variant: CoverageVariant::Ssl,
        ..small_config(PlannerKind::Lawnmower, 0)
    };
    let mut planner = build_planner(&cfg).unwrap();
    let mut ctx = s.ctx(Pose::new(30.0, 30.0, 30.0), 1e6, 0);
    let mut flown = Vec::new();
    while let Some(p) = planner.replan(&ctx).unwrap() {
        assert!(ctx.admissible(&p));
        ctx.pose = p;
        flown.push(p);
    }
    assert_eq!(flown.len(), 81);
    assert!(near(flown[8], Pose::new(269.0, 31.0, 30.0)));
    assert!((flown[1].x - (31.0 + 238.0 / 8.0)).abs() < 1e-9);
}
