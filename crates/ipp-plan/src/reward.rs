//! The forward-simulated reward model shared by the fixed-horizon and MCTS planners.
//!
//! A simulated path `F_0, ..., F_{n-1}` (footprint cell blocks) is scored step by step against
//! the real map (uncertainty `u`, hits `h`) and the hits the earlier simulated steps would add,
//! exactly as the reference's full-map simulated hit map does, but without one:
//!
//! - simulated hits in `F_n`: each earlier footprint adds one hit per cell, so
//!   `s_n = sum_{j<n} |F_j ∩ F_n|`;
//! - cells seen neither in reality nor in the simulated future count `unknown_uncertainty`
//!   (0.15) instead of their map value 0: their number is
//!   `N_n = U(F_n) - U(F_n ∩ (F_0 ∪ ... ∪ F_{n-1}))`, with `U(R)` the O(1) count of never-hit
//!   cells in block `R` and the union term expanded by inclusion–exclusion over intersections
//!   of blocks (blocks again): `U(F_n ∩ ∪_j F_j) = sum_{S ≠ ∅} (-1)^{|S|+1} U(F_n ∩ ∩_{j∈S} F_j)`,
//!   enumerated depth-first so an empty intersection prunes all its supersets;
//! - step terms: `MI_n = u(F_n) + 0.15 N_n`, `H_n = h(F_n) + s_n`.
//!
//! A step's value is `MI / (H + 1) / ((t + 1) / B)` with `t` its flight time and `B` the mission
//! budget (the greedy criterion); a path's value is the same ratio of the sums over its steps,
//! with `t` the flight time of the whole path from the current pose (the paper's Eq. for CMA-ES).
//!
//! The T-RO rule ([`ValueRule::Tro`], frontier and MCTS) values a step by
//! `MI / (T + 1)` with `T` the train counts (labelled images per cell) over the footprint
//! plus the simulated earlier steps' overlaps (each of those images would be labelled):
//! the same terms, another denominator, no flight-time factor.
use crate::{FootprintSums, PlanContext, ValueRule};
use ipp_core::{CellRect, Pose};
use std::ops::AddAssign;

/// The real-map sums of one footprint (three O(1) queries), reusable across simulated futures.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Observed {
    /// Uncertainty sum (never-hit cells count 0).
    pub uncertainty: f64,
    /// Hit-count sum.
    pub hits: f64,
    /// Never-hit cells.
    pub unknown: f64,
    /// Train counts (labelled images per cell).
    pub train: f64,
}

impl Observed {
    /// The sums of `map` over `cells`.
    #[must_use]
    pub fn of(map: &dyn FootprintSums, cells: &CellRect) -> Self {
        Self {
            uncertainty: map.uncertainty_sum(cells),
            hits: map.hit_sum(cells),
            unknown: map.unknown_count(cells),
            train: map.train_count_sum(cells),
        }
    }
}

/// Numerator and denominator terms of one step (or, summed, of a path).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct StepTerms {
    /// Uncertainty with unknown cells at the prior value.
    pub uncertainty: f64,
    /// Real plus simulated hits.
    pub hits: f64,
    /// Real train counts plus the simulated steps' overlaps (the T-RO denominator).
    pub train: f64,
}

impl AddAssign for StepTerms {
    fn add_assign(&mut self, o: Self) {
        self.uncertainty += o.uncertainty;
        self.hits += o.hits;
        self.train += o.train;
    }
}

impl StepTerms {
    /// The T-RO value `MI / (T + 1)`.
    #[must_use]
    pub fn tro_value(&self) -> f64 {
        self.uncertainty / (self.train + 1.0)
    }
}

/// Never-hit cells of `base` that lie under at least one of `others` (inclusion–exclusion).
#[must_use]
pub fn covered_unknown(map: &dyn FootprintSums, base: &CellRect, others: &[CellRect]) -> f64 {
    fn walk(map: &dyn FootprintSums, current: &CellRect, others: &[CellRect], sign: f64) -> f64 {
        let mut acc = 0.0;
        for (i, other) in others.iter().enumerate() {
            let next = current.intersect(other);
            if !next.is_empty() {
                acc += sign * map.unknown_count(&next) + walk(map, &next, &others[i + 1..], -sign);
            }
        }
        acc
    }
    walk(map, base, others, 1.0)
}

/// Reward parameters: the prior of unknown cells and the mission budget that normalises time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RewardModel {
    /// Value of a cell seen neither in reality nor in the simulated future (the
    /// objective's prior, [`PlannerConfig::unknown_value`]).
    pub unknown_uncertainty: f64,
    /// Flight-time budget of a mission, s: the `B` of the IROS time term `(t + 1) / B`.
    pub budget: f64,
}

impl RewardModel {
    /// The objective's prior ([`PlannerConfig::unknown_value`](crate::PlannerConfig::unknown_value)) and the whole
    /// budget of the mission `ctx` plans in.
    #[must_use]
    pub fn new(unknown_value: f64, ctx: &PlanContext<'_>) -> Self {
        Self {
            unknown_uncertainty: unknown_value,
            budget: ctx.mission_budget,
        }
    }

    /// Terms of observing `cells` (real sums `observed`) after the simulated footprints `earlier`.
    #[must_use]
    pub fn terms(
        &self,
        map: &dyn FootprintSums,
        cells: &CellRect,
        observed: &Observed,
        earlier: &[CellRect],
    ) -> StepTerms {
        let simulated_hits: f64 = earlier
            .iter()
            .map(|e| e.intersect(cells).len() as f64)
            .sum();
        let still_unknown = observed.unknown - covered_unknown(map, cells, earlier);
        StepTerms {
            uncertainty: observed.uncertainty + self.unknown_uncertainty * still_unknown,
            hits: observed.hits + simulated_hits,
            train: observed.train + simulated_hits,
        }
    }

    /// `MI / (H + 1) / ((t + 1) / B)`.
    #[must_use]
    pub fn value(&self, terms: StepTerms, flight_time: f64) -> f64 {
        terms.uncertainty / (terms.hits + 1.0) / ((flight_time + 1.0) / self.budget)
    }

    /// A step's value under `rule`: [`Self::value`] (IROS) or [`StepTerms::tro_value`].
    #[must_use]
    pub fn step_value(&self, rule: ValueRule, terms: StepTerms, flight_time: f64) -> f64 {
        match rule {
            ValueRule::Iros => self.value(terms, flight_time),
            ValueRule::Tro => terms.tro_value(),
        }
    }

    /// Value of flying `path` from `ctx.pose`; 0 when the path exceeds the remaining budget.
    /// `scratch` holds the simulated footprints (kept to avoid an allocation per call).
    #[must_use]
    pub fn path_value(
        &self,
        ctx: &PlanContext<'_>,
        path: &[Pose],
        scratch: &mut Vec<CellRect>,
    ) -> f64 {
        scratch.clear();
        let mut total = StepTerms::default();
        let mut flight = 0.0;
        let mut previous = ctx.pose;
        for pose in path {
            flight += ctx.uav.flight_time(&previous, pose);
            let cells = ctx.cells(pose);
            total += self.terms(ctx.map, &cells, &Observed::of(ctx.map, &cells), scratch);
            scratch.push(cells);
            previous = *pose;
        }
        if flight > ctx.remaining_budget {
            0.0
        } else {
            self.value(total, flight)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testutil::DenseMap;
    use ndarray::Array2;
    use proptest::prelude::*;

    fn block() -> impl Strategy<Value = CellRect> {
        (0usize..20, 0usize..20, 1usize..12, 1usize..12).prop_map(|(r0, c0, h, w)| CellRect {
            r0,
            c0,
            r1: (r0 + h).min(24),
            c1: (c0 + w).min(24),
        })
    }

    proptest! {
        /// The inclusion–exclusion terms equal the reference's full-map simulated hit map.
        #[test]
        fn terms_match_a_full_simulated_hit_map(
            seed in 0u64..10_000,
            path in proptest::collection::vec(block(), 1..6),
        ) {
            let map = DenseMap::random(24, 24, 1.0, seed);
            let model = RewardModel { unknown_uncertainty: 0.15, budget: 100.0 };
            let mut simulated = Array2::<f64>::zeros((24, 24));
            for (n, cells) in path.iter().enumerate() {
                let fast = model.terms(&map, cells, &Observed::of(&map, cells), &path[..n]);
                let (mut mi, mut hits) = (0.0, 0.0);
                for r in cells.r0..cells.r1 {
                    for c in cells.c0..cells.c1 {
                        let real = map.hits[(r, c)];
                        mi += if real == 0.0 && simulated[(r, c)] == 0.0 { 0.15 } else { map.mi[(r, c)] };
                        hits += real + simulated[(r, c)];
                    }
                }
                prop_assert!((fast.uncertainty - mi).abs() < 1e-9, "step {n}: {} vs {mi}", fast.uncertainty);
                prop_assert!((fast.hits - hits).abs() < 1e-9);
                for r in cells.r0..cells.r1 {
                    for c in cells.c0..cells.c1 {
                        simulated[(r, c)] += 1.0;
                    }
                }
            }
        }
    }

    #[test]
    fn hand_computed_step_value() {
        // 4x4 map, all unknown; the earlier footprint covers the left half of the new one.
        let map = DenseMap::from_layers(Array2::zeros((4, 4)), Array2::zeros((4, 4)), 1.0);
        let model = RewardModel {
            unknown_uncertainty: 0.15,
            budget: 10.0,
        };
        let cells = CellRect {
            r0: 0,
            c0: 0,
            r1: 2,
            c1: 2,
        };
        let earlier = [CellRect {
            r0: 0,
            c0: 0,
            r1: 2,
            c1: 1,
        }];
        let t = model.terms(&map, &cells, &Observed::of(&map, &cells), &earlier);
        // 2 of 4 cells still unknown -> 0.3; 2 simulated hits.
        assert!((t.uncertainty - 0.3).abs() < 1e-12 && t.hits == 2.0);
        // 0.3 / 3 / ((4 + 1) / 10) = 0.2
        assert!((model.value(t, 4.0) - 0.2).abs() < 1e-12);
        assert!((model.step_value(ValueRule::Iros, t, 4.0) - 0.2).abs() < 1e-12);
    }

    /// T-RO denominators: train counts + 1 (plus the simulated steps' overlaps), no
    /// flight-time factor, unknown cells at the prior value.
    #[test]
    fn hand_computed_tro_step_value() {
        // Row 0 observed (uncertainty 0.5, one hit each), rows 1-3 unknown; train
        // counts 2 on cell (0, 0) and 1 on (1, 1).
        let row0 = [CellRect {
            r0: 0,
            c0: 0,
            r1: 1,
            c1: 4,
        }];
        let mut train = Array2::zeros((4, 4));
        train[(0, 0)] = 2.0;
        train[(1, 1)] = 1.0;
        let map = DenseMap::observed(4, 4, 1.0, &row0, |_, _| 0.5).with_train(&train);
        let model = RewardModel {
            unknown_uncertainty: 0.15,
            budget: 10.0,
        };
        let cells = CellRect {
            r0: 0,
            c0: 0,
            r1: 2,
            c1: 2,
        };
        let observed = Observed::of(&map, &cells);
        assert_eq!(
            (observed.train, observed.hits, observed.unknown),
            (3.0, 2.0, 2.0)
        );
        let t = model.terms(&map, &cells, &observed, &[]);
        // (0.5 + 0.5 + 2 x 0.15) / (3 + 1) = 1.3 / 4
        assert!((t.tro_value() - 0.325).abs() < 1e-12);
        assert!((model.step_value(ValueRule::Tro, t, 99.0) - 0.325).abs() < 1e-12);
        // An earlier simulated step over the left column: 2 more train counts, and its
        // unknown cell (1, 0) now counts 0: (0.5 + 0.5 + 0.15) / (3 + 2 + 1).
        let earlier = [CellRect {
            r0: 0,
            c0: 0,
            r1: 4,
            c1: 1,
        }];
        let t = model.terms(&map, &cells, &observed, &earlier);
        assert!((t.tro_value() - 1.15 / 6.0).abs() < 1e-12);
    }
}
