//! Discrete Monte-Carlo tree search (the T-RO framework's design): actions are the 4 axis
//! directions times `mcts.step_sizes`, clamped into the valid area, valid when they move and
//! the hop fits the budget left; rewards are the fixed-horizon step values ([`RewardModel`]) with the
//! footprints of the earlier steps of the simulated path as simulated hits; returns are
//! discounted by `discount_factor` over `horizon_length` steps.
//!
//! Standard UCT, which the reference does not reach (its root can count as expanded without
//! children, a freshly expanded node's rollout never updates its statistics, and a budget in
//! seconds is compared with step lengths in metres):
//! selection by `q + c sqrt(ln N / n)` with `q` the mean return min-max normalised among
//! siblings; expansion of one untried action (uniformly drawn) per simulation; a rollout of
//! uniformly random (or, with probability `eps_greedy_prob`, greedy) valid actions to the
//! horizon; backpropagation of the discounted return through every node of the path. The
//! answer is the root child visited most (ties: higher mean return).
//!
//! Under [`ValueRule::Tro`] a step's reward is the T-RO value (score over
//! `train counts + 1`, no flight-time term,
//! [`StepTerms::tro_value`](crate::reward::StepTerms::tro_value))
//! and the answer is the root child of the highest mean return (ties: more visits).
use crate::planner::{MissionRng, clamp_to};
use crate::reward::{Observed, RewardModel};
use crate::{MctsConfig, PlanContext, PlanError, Planner, PlannerConfig, PlannerKind, ValueRule};
use ipp_core::{CellRect, Pose, Rect};
use rand::Rng;
use rand_chacha::ChaCha8Rng;

/// `mcts`: UCT over the 4 axis directions times `mcts.step_sizes`, `horizon_length`
/// steps deep, `mcts.num_simulations` simulations per replan, rewarded with the
/// fixed-horizon step values; the answer is the most visited root child (under
/// `value_rule: tro`, the one of the highest mean return).
///
/// The reference's search is not standard UCT: its root can count as expanded without
/// children, a freshly expanded node's rollout never updates its statistics, and a
/// budget in seconds is compared with step lengths in metres.
#[derive(Debug, Clone)]
pub struct MctsPlanner {
    altitude: f64,
    horizon: usize,
    params: MctsConfig,
    /// [`PlannerConfig::unknown_value`], the prior of the reward's terms.
    unknown_value: f64,
    rule: ValueRule,
    rng: MissionRng,
}

#[derive(Debug, Clone)]
struct Node {
    pose: Pose,
    budget: f64,
    depth: usize,
    parent: Option<usize>,
    /// Reward of the action that led here, given the simulated path above.
    reward: f64,
    cells: CellRect,
    children: Vec<usize>,
    untried: Vec<Pose>,
    visits: u32,
    return_sum: f64,
}

impl Node {
    fn mean(&self) -> f64 {
        if self.visits == 0 {
            0.0
        } else {
            self.return_sum / f64::from(self.visits)
        }
    }
}

/// A search over one replan.
struct Search<'c, 'a> {
    ctx: &'c PlanContext<'a>,
    area: Rect,
    planner: &'c MctsPlanner,
    model: RewardModel,
    nodes: Vec<Node>,
    /// Footprints of the simulated path of the current simulation, root excluded.
    path: Vec<CellRect>,
}

impl Search<'_, '_> {
    /// Poses one action away: each step and direction, clamped into the valid area (so a start
    /// on the margin, like the reference's `(30, 30, 30)`, still has moves), distinct, affordable.
    fn actions(&self, pose: &Pose, budget: f64) -> Vec<Pose> {
        let z = self.planner.altitude;
        let mut out: Vec<Pose> = Vec::new();
        for s in &self.planner.params.step_sizes {
            for (dx, dy) in [(*s, 0.0), (-*s, 0.0), (0.0, *s), (0.0, -*s)] {
                let p = clamp_to(&self.area, pose.x + dx, pose.y + dy, z);
                if p.distance(pose) > 1e-9
                    && !out.iter().any(|q| q.distance(&p) < 1e-9)
                    && self.ctx.uav.flight_time(pose, &p) <= budget
                {
                    out.push(p);
                }
            }
        }
        out
    }

    /// Reward and footprint of flying `from -> to` after the current simulated path.
    fn reward(&self, from: &Pose, to: &Pose) -> (f64, CellRect) {
        let cells = self.ctx.cells(to);
        let terms = self.model.terms(
            self.ctx.map,
            &cells,
            &Observed::of(self.ctx.map, &cells),
            &self.path,
        );
        (
            self.model
                .step_value(self.planner.rule, terms, self.ctx.uav.flight_time(from, to)),
            cells,
        )
    }

    fn select_child(&self, node: usize) -> usize {
        let n = &self.nodes[node];
        let (lo, hi) =
            n.children
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &c| {
                    let m = self.nodes[c].mean();
                    (lo.min(m), hi.max(m))
                });
        let ln_n = f64::from(n.visits.max(1)).ln();
        let score = |c: usize| {
            let child = &self.nodes[c];
            let q = if hi > lo {
                (child.mean() - lo) / (hi - lo)
            } else {
                1.0
            };
            q + self.planner.params.exploration_constant
                * (ln_n / f64::from(child.visits.max(1))).sqrt()
        };
        n.children
            .iter()
            .copied()
            .max_by(|&a, &b| score(a).total_cmp(&score(b)))
            .unwrap_or(node)
    }

    fn rollout(&mut self, start: usize, rng: &mut ChaCha8Rng) -> f64 {
        let (mut pose, mut budget) = (self.nodes[start].pose, self.nodes[start].budget);
        let gamma = self.planner.params.discount_factor;
        let (mut total, mut weight) = (0.0, 1.0);
        let pushed = self.path.len();
        for _ in self.nodes[start].depth..self.planner.horizon {
            let actions = self.actions(&pose, budget);
            if actions.is_empty() {
                break;
            }
            let (next, (reward, cells)) =
                if rng.random::<f64>() < self.planner.params.eps_greedy_prob {
                    actions
                        .iter()
                        .map(|a| (*a, self.reward(&pose, a)))
                        .max_by(|a, b| a.1.0.total_cmp(&b.1.0))
                        .unwrap_or((pose, (0.0, CellRect::default())))
                } else {
                    let a = actions[rng.random_range(0..actions.len())];
                    (a, self.reward(&pose, &a))
                };
            total += weight * reward;
            weight *= gamma;
            budget -= self.ctx.uav.flight_time(&pose, &next);
            pose = next;
            self.path.push(cells);
        }
        self.path.truncate(pushed);
        total
    }

    fn simulate(&mut self, rng: &mut ChaCha8Rng) {
        self.path.clear();
        let mut node = 0;
        loop {
            let n = &self.nodes[node];
            if n.depth >= self.planner.horizon {
                break;
            }
            if !n.untried.is_empty() {
                let k = rng.random_range(0..n.untried.len());
                let pose = self.nodes[node].untried.swap_remove(k);
                let from = self.nodes[node].pose;
                let (reward, cells) = self.reward(&from, &pose);
                let budget = self.nodes[node].budget - self.ctx.uav.flight_time(&from, &pose);
                let depth = self.nodes[node].depth + 1;
                let untried = if depth < self.planner.horizon {
                    self.actions(&pose, budget)
                } else {
                    Vec::new()
                };
                self.nodes.push(Node {
                    pose,
                    budget,
                    depth,
                    parent: Some(node),
                    reward,
                    cells,
                    children: Vec::new(),
                    untried,
                    visits: 0,
                    return_sum: 0.0,
                });
                let child = self.nodes.len() - 1;
                self.nodes[node].children.push(child);
                self.path.push(cells);
                node = child;
                break;
            }
            if n.children.is_empty() {
                break;
            }
            node = self.select_child(node);
            self.path.push(self.nodes[node].cells);
        }
        let mut value = self.rollout(node, rng);
        let gamma = self.planner.params.discount_factor;
        let mut at = Some(node);
        while let Some(i) = at {
            let n = &mut self.nodes[i];
            if n.parent.is_some() {
                value = n.reward + gamma * value;
            }
            n.visits += 1;
            n.return_sum += value;
            at = n.parent;
        }
    }
}

impl MctsPlanner {
    /// The planner of `cfg`'s `mcts` section, `horizon_length`, `altitude`, `value_rule`
    /// and seed.
    #[must_use]
    pub fn new(cfg: &PlannerConfig) -> Self {
        Self {
            altitude: cfg.altitude,
            horizon: cfg.horizon_length,
            params: cfg.mcts.clone(),
            unknown_value: cfg.unknown_value(),
            rule: cfg.value_rule,
            rng: MissionRng::new(cfg.seed),
        }
    }
}

impl Planner for MctsPlanner {
    fn kind(&self) -> PlannerKind {
        PlannerKind::Mcts
    }

    fn replan(&mut self, ctx: &PlanContext<'_>) -> Result<Option<Pose>, PlanError> {
        let area = ctx.valid_area(self.altitude)?;
        let mut rng = self.rng.for_mission(ctx.mission).clone();
        let mut search = Search {
            ctx,
            area,
            planner: self,
            model: RewardModel::new(self.unknown_value, ctx),
            nodes: Vec::with_capacity(self.params.num_simulations + 1),
            path: Vec::with_capacity(self.horizon),
        };
        let root_untried = search.actions(&ctx.pose, ctx.remaining_budget);
        if root_untried.is_empty() {
            return Ok(None);
        }
        search.nodes.push(Node {
            pose: ctx.pose,
            budget: ctx.remaining_budget,
            depth: 0,
            parent: None,
            reward: 0.0,
            cells: ctx.cells(&ctx.pose),
            children: Vec::new(),
            untried: root_untried,
            visits: 0,
            return_sum: 0.0,
        });
        for _ in 0..self.params.num_simulations {
            search.simulate(&mut rng);
        }
        let best = search.nodes[0]
            .children
            .iter()
            .map(|&c| &search.nodes[c])
            .max_by(|a, b| match self.rule {
                ValueRule::Iros => a.visits.cmp(&b.visits).then(a.mean().total_cmp(&b.mean())),
                ValueRule::Tro => a.mean().total_cmp(&b.mean()).then(a.visits.cmp(&b.visits)),
            })
            .map(|n| n.pose);
        drop(search);
        *self.rng.for_mission(ctx.mission) = rng;
        Ok(best)
    }
}
