//! The semi-supervised successor's frontier planner (ipp-ssl, RA-L 2024,
//! `planner/frontier.py`), beside our [`FrontierPlanner`](crate::FrontierPlanner).
//!
//! Why a second frontier planner: the successor's experiments fly its own frontier
//! planner (its `type: frontier`, beside coverage), whose candidates and value differ
//! from those of the IROS and T-RO codes that `frontier` follows: every contour of the
//! observed region, holes included, instead of the outer one; a per-cell value that
//! divides each labelled cell's uncertainty by that cell's own train count, with no
//! hit-count or distance term. `type: ssl-frontier` flies it, so both can be compared.
//!
//! One replan (reference lines 56-112):
//! 1. A remaining budget under 5 s ends the mission.
//! 2. The known cells (hit at least once; the reference's `occupancy > 0.6`, which is the
//!    same set) form a binary image. Its borders are found by Suzuki-Abe border following
//!    ([`imageproc::contours::find_contours`], the algorithm of OpenCV's `findContours`
//!    with `RETR_TREE` and `CHAIN_APPROX_NONE`): every border, outer and hole, every point
//!    of it. Points `0, s, 2s, ...` of each contour (`s` = `ssl_frontier.step_size`,
//!    default 100: an index step along the contour, not metres) are the candidates, at
//!    their cell centres and the planner's `altitude`.
//! 3. Candidates outside the flight area ([`PlanContext::admissible`]: the reference's
//!    margin `z tan(angle) + 1`), equal to the current pose (numpy's `allclose`: each
//!    coordinate within `1e-8 + 1e-5 |candidate|`) or beyond the remaining budget are
//!    skipped.
//! 4. Value of a candidate: the sum over its footprint's cells of `u'`, with `u'` =
//!    the prior for a cell never hit (`unknown_uncertainty`, see below), its uncertainty
//!    `MI` over its train count where that is positive, else `MI` ([`ssl_value`]). No
//!    distance or flight-time term.
//! 5. The best value wins; exact ties are collected and one is drawn uniformly from the
//!    mission's ChaCha8 stream (`seed`, `mission`). No candidate ends the mission.
//!
//! Contours: the image is the known cells' bounding box with one unknown cell of margin
//! on every side. OpenCV's `findContours` pads its input with one zero pixel the same way,
//! so a region touching the map's edge has an outer border (imageproc on an unpadded
//! image starts no outer border in its first column). Background around the box cannot
//! change a border, so the contours are those of the whole map. Point order: each
//! contour starts at its first cell in row-major order (smallest row, then column) and
//! is traced counter-clockwise as seen with rows growing downwards (an outer border first
//! goes down its left side: a filled rectangle's points run down, right, up, left, ending
//! at the start's right neighbour; a hole's border starts at the known cell left of the
//! hole's first cell). Contours are listed in the order the row-major scan meets them.
//! OpenCV implements the same steps of the paper, but may differ in detail: it lists the
//! contours in its hierarchy's order rather than discovery order, and its tracing was
//! not compared point by point here (no OpenCV in this project). A different list order
//! leaves the candidate set and the uniform draw's distribution unchanged (a given seed
//! may pick another of the tied candidates); a different start point or direction would
//! change which points are every `s`-th. A cell on two contours, or twice on one (a
//! border one cell wide is traced both ways), is a candidate each time, as in the
//! reference, and so counts twice in a draw among ties.
//!
//! # Differences from the reference
//! - Candidates lie at cell centres, `(col + 0.5) x resolution`; the reference's
//!   `col x resolution` is the cell's corner, half a cell away.
//! - The value sums the footprint's map cells. The reference resamples the footprint to
//!   the planner sensor's resolution (`cv2.resize`, bilinear: interpolated uncertainty
//!   and train counts, "unknown" where the interpolated hit count is 0) and sums the
//!   pixels; footprints at one altitude hold (up to rounding at their edges) the same
//!   number of cells, so the scale does not change the choice, the interpolation may. The planner sensor's
//!   `sensor_angle` and `sensor_resolution` are the camera's here
//!   ([`PlanContext::camera`]).
//! - The prior of never-hit cells is [`PlannerConfig::unknown_value`]: `unknown_uncertainty`
//!   (default 0.15, the IROS value; the reference's `uncertainty_prior_const` is 0.2 for its
//!   MC-dropout classifier, so set `unknown_uncertainty: 0.2` to match it). Under
//!   `objective_fn: representation` the novelty map replaces `MI` and
//!   `representation_prior_const` the prior (the reference's frontier values uncertainty
//!   only).
//! - Ties are exact `f64` equality, as the reference's, but our sums come from
//!   summed-area tables: footprints of equal content can differ in the last bits and not
//!   tie. Footprints never observed are exactly `prior x cells` and do tie. The draw
//!   comes from the mission's seeded stream, not numpy's global generator.
//! - A flight area that holds no pose is an error ([`PlanError::WorldTooSmall`]), as for
//!   every planner here.
//!
//! Cost: the known image costs one O(1) count per block of a quadtree-like split of the
//! map (blocks wholly known or unknown are not split), plus a byte per cell of the known
//! region's bounding box and imageproc's 4 bytes per cell while it traces. The value of a
//! candidate is O(1) where its footprint holds no train counts; labelled cells are summed
//! one by one ([`FootprintSums::uncertainty_over_train_sum`]).
use crate::planner::{MissionRng, halves};
use crate::{FootprintSums, PlanContext, PlanError, Planner, PlannerConfig, PlannerKind};
use imageproc::contours::find_contours;
use imageproc::image::{GrayImage, Luma};
use ipp_core::{CellRect, Pose};
use rand::Rng;

/// Below this remaining budget the mission ends, s (reference).
const MIN_BUDGET: f64 = 5.0;

/// `ssl-frontier`, the semi-supervised successor's frontier planner: flies to the best of
/// every `ssl_frontier.step_size`-th point of every contour (holes included) of the
/// observed region, valued by [`ssl_value`] (never-hit cells at the prior, labelled cells'
/// uncertainty over their train counts); exact ties drawn from the mission's seeded
/// stream; under 5 s of budget, or without a candidate, the mission ends. Its
/// differences from the reference are listed in the crate docs.
#[derive(Debug, Clone)]
pub struct SslFrontierPlanner {
    step: usize,
    altitude: f64,
    /// [`PlannerConfig::unknown_value`]: the value of a never-hit cell.
    unknown_value: f64,
    rng: MissionRng,
}

impl SslFrontierPlanner {
    /// The planner of `cfg`'s `ssl_frontier.step_size`, `altitude`, seed and the value of
    /// never-hit cells ([`PlannerConfig::unknown_value`]).
    #[must_use]
    pub fn new(cfg: &PlannerConfig) -> Self {
        Self {
            step: cfg.ssl_frontier.step_size,
            altitude: cfg.altitude,
            unknown_value: cfg.unknown_value(),
            rng: MissionRng::new(cfg.seed),
        }
    }

    /// The candidate cells `(row, col)` of `map`: points `0, s, 2s, ...` of each contour
    /// of the known cells, contour by contour (see the module docs for the order).
    #[must_use]
    pub fn candidate_cells(&self, map: &dyn FootprintSums) -> Vec<(usize, usize)> {
        contour_cells(map, self.step)
    }
}

/// The successor's frontier value of `cells`: `prior` per never-hit cell plus, over the
/// others, `MI / T` where the train count `T` is positive and `MI` elsewhere.
#[must_use]
pub fn ssl_value(map: &dyn FootprintSums, cells: &CellRect, prior: f64) -> f64 {
    prior * map.unknown_count(cells) + map.uncertainty_over_train_sum(cells)
}

/// Blocks of `b` whose cells were all hit, found by halving mixed blocks.
fn known_blocks(map: &dyn FootprintSums, b: CellRect, out: &mut Vec<CellRect>) {
    let n = b.len();
    if n == 0 {
        return;
    }
    let unknown = map.unknown_count(&b);
    if unknown >= n as f64 {
        return;
    }
    if unknown <= 0.0 {
        out.push(b);
        return;
    }
    let (first, second) = halves(&b);
    known_blocks(map, first, out);
    known_blocks(map, second, out);
}

/// Points `0, step, 2 step, ...` of every contour of the known cells, as `(row, col)`.
pub(crate) fn contour_cells(map: &dyn FootprintSums, step: usize) -> Vec<(usize, usize)> {
    let mut known = Vec::new();
    known_blocks(map, map.grid().all(), &mut known);
    let Some(first) = known.first() else {
        return Vec::new();
    };
    let bbox = known.iter().fold(*first, |a, b| CellRect {
        r0: a.r0.min(b.r0),
        c0: a.c0.min(b.c0),
        r1: a.r1.max(b.r1),
        c1: a.c1.max(b.c1),
    });
    // Pixel (x, y) is cell (bbox.r0 + y - 1, bbox.c0 + x - 1): one background pixel of
    // margin on every side.
    let to_u32 = |v: usize| u32::try_from(v + 2).unwrap_or(u32::MAX);
    let mut image = GrayImage::new(to_u32(bbox.cols()), to_u32(bbox.rows()));
    for b in &known {
        for r in b.r0..b.r1 {
            for c in b.c0..b.c1 {
                image.put_pixel(
                    (c - bbox.c0 + 1) as u32,
                    (r - bbox.r0 + 1) as u32,
                    Luma([1]),
                );
            }
        }
    }
    find_contours::<usize>(&image)
        .iter()
        .flat_map(|contour| contour.points.iter().step_by(step))
        .map(|p| (bbox.r0 + p.y - 1, bbox.c0 + p.x - 1))
        .collect()
}

/// numpy's `allclose(a, b)` on the three coordinates (`|a - b| <= 1e-8 + 1e-5 |b|`).
fn allclose(a: &Pose, b: &Pose) -> bool {
    [(a.x, b.x), (a.y, b.y), (a.z, b.z)]
        .iter()
        .all(|&(a, b)| (a - b).abs() <= 1e-8 + 1e-5 * b.abs())
}

impl Planner for SslFrontierPlanner {
    fn kind(&self) -> PlannerKind {
        PlannerKind::SslFrontier
    }

    fn replan(&mut self, ctx: &PlanContext<'_>) -> Result<Option<Pose>, PlanError> {
        if ctx.remaining_budget < MIN_BUDGET {
            return Ok(None);
        }
        ctx.valid_area(self.altitude)?; // a world without valid poses is an error, not an end
        let grid = ctx.map.grid();
        let mut best = f64::NEG_INFINITY;
        let mut ties: Vec<Pose> = Vec::new();
        for (r, c) in contour_cells(ctx.map, self.step) {
            let (x, y) = grid.cell_centre(r, c);
            let pose = Pose::new(x, y, self.altitude);
            if !ctx.admissible(&pose) || allclose(&ctx.pose, &pose) {
                continue;
            }
            let value = ssl_value(ctx.map, &ctx.cells(&pose), self.unknown_value);
            if value > best {
                best = value;
                ties.clear();
                ties.push(pose);
            } else if value == best {
                ties.push(pose);
            }
        }
        Ok(match ties.len() {
            0 => None,
            1 => Some(ties[0]),
            n => Some(ties[self.rng.for_mission(ctx.mission).random_range(0..n)]),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testutil::DenseMap;
    use ndarray::Array2;
    use proptest::prelude::*;

    /// A map whose cells in `known` (row, col) were hit once, uncertainty 0.
    fn known_map(h: usize, w: usize, known: impl Fn(usize, usize) -> bool) -> DenseMap {
        let hits = Array2::from_shape_fn((h, w), |(r, c)| f64::from(u8::from(known(r, c))));
        DenseMap::from_layers(Array2::zeros((h, w)), hits, 1.0)
    }

    /// A filled 4 x 5 rectangle: one outer contour of its 14 border cells, from its first
    /// cell down the left side, along the bottom, up the right side and back along the
    /// top; every `step`-th of them is a candidate.
    #[test]
    fn a_known_rectangle_gives_every_step_th_border_cell() {
        let map = known_map(12, 14, |r, c| (2..6).contains(&r) && (3..8).contains(&c));
        let border = vec![
            (2, 3),
            (3, 3),
            (4, 3),
            (5, 3),
            (5, 4),
            (5, 5),
            (5, 6),
            (5, 7),
            (4, 7),
            (3, 7),
            (2, 7),
            (2, 6),
            (2, 5),
            (2, 4),
        ];
        assert_eq!(contour_cells(&map, 1), border);
        assert_eq!(contour_cells(&map, 4), vec![(2, 3), (5, 4), (4, 7), (2, 5)]);
        assert_eq!(contour_cells(&map, 13), vec![(2, 3), (2, 4)]);
        // The reference default, 100, keeps only each contour's first point here.
        assert_eq!(contour_cells(&map, 100), vec![(2, 3)]);
        let planner = SslFrontierPlanner::new(&PlannerConfig::default());
        assert_eq!(planner.candidate_cells(&map), vec![(2, 3)]);
    }

    /// A known ring (8 x 8 with a 3 x 3 hole): the outer contour (28 cells), then the
    /// hole's (the 12 known cells 8-adjacent to it along its border, corners excluded),
    /// each sampled from its own first point.
    #[test]
    fn a_known_ring_gives_the_hole_contour_too() {
        let hole = |r: usize, c: usize| (3..6).contains(&r) && (3..6).contains(&c);
        let map = known_map(12, 14, |r, c| {
            (1..9).contains(&r) && (1..9).contains(&c) && !hole(r, c)
        });
        let all = contour_cells(&map, 1);
        assert_eq!(all.len(), 28 + 12);
        let hole_border = [
            (3, 2),
            (2, 3),
            (2, 4),
            (2, 5),
            (3, 6),
            (4, 6),
            (5, 6),
            (6, 5),
            (6, 4),
            (6, 3),
            (5, 2),
            (4, 2),
        ];
        assert_eq!(all[28..], hole_border);
        assert_eq!(
            contour_cells(&map, 5),
            vec![
                (1, 1),
                (6, 1),
                (8, 4),
                (7, 8),
                (2, 8),
                (1, 4),
                (3, 2),
                (4, 6),
                (5, 2)
            ]
        );
        // Without the hole the inner border is gone.
        let filled = known_map(12, 14, |r, c| (1..9).contains(&r) && (1..9).contains(&c));
        assert_eq!(contour_cells(&filled, 1), all[..28]);
    }

    /// A region touching the map's edges keeps its outer contour (the one-cell margin
    /// OpenCV adds too); two regions give one contour each, in row-major order of their
    /// first cells; no known cell gives no candidate.
    #[test]
    fn regions_at_the_edge_and_several_regions() {
        let corner = known_map(6, 6, |r, c| r < 3 && c < 3);
        assert_eq!(
            contour_cells(&corner, 1),
            vec![
                (0, 0),
                (1, 0),
                (2, 0),
                (2, 1),
                (2, 2),
                (1, 2),
                (0, 2),
                (0, 1)
            ]
        );
        let whole = known_map(3, 4, |_, _| true);
        assert_eq!(contour_cells(&whole, 1).len(), 2 * (3 + 4) - 4);
        let two = known_map(10, 10, |r, c| {
            (r == 6 && c == 1) || (r == 2 && (5..7).contains(&c))
        });
        assert_eq!(contour_cells(&two, 1), vec![(2, 5), (2, 6), (6, 1)]);
        assert!(contour_cells(&known_map(5, 5, |_, _| false), 1).is_empty());
    }

    /// The per-cell value rule by brute force: never hit -> prior, else MI / T where the
    /// train count T is positive, else MI.
    fn brute_force(map: &DenseMap, train: &Array2<f64>, b: &CellRect, prior: f64) -> f64 {
        let mut sum = 0.0;
        for r in b.r0..b.r1 {
            for c in b.c0..b.c1 {
                sum += if map.hits[(r, c)] == 0.0 {
                    prior
                } else if train[(r, c)] > 0.0 {
                    map.mi[(r, c)] / train[(r, c)]
                } else {
                    map.mi[(r, c)]
                };
            }
        }
        sum
    }

    proptest! {
        /// On random maps with train counts in some regions (on known and never-hit
        /// cells), over blocks small and large (the split and the per-cell leaves).
        #[test]
        fn the_value_is_the_brute_force_sum(
            seed in 0u64..10_000,
            r0 in 0usize..40, c0 in 0usize..40, h in 0usize..40, w in 0usize..40,
            labelled in 0usize..4,
        ) {
            let map = DenseMap::random(48, 48, 1.0, seed);
            let train = Array2::from_shape_fn((48, 48), |(r, c)| {
                let k = (r * 31 + c * 17 + seed as usize) % 5;
                if (r / 12 + c / 12) % 4 < labelled { k as f64 } else { 0.0 }
            });
            let map = map.with_train(&train);
            let b = CellRect { r0, c0, r1: (r0 + h).min(48), c1: (c0 + w).min(48) };
            let fast = ssl_value(&map, &b, 0.2);
            let slow = brute_force(&map, &train, &b, 0.2);
            prop_assert!((fast - slow).abs() <= 1e-9 * slow.abs().max(1.0), "{b:?}: {fast} vs {slow}");
        }
    }

    #[test]
    fn hand_computed_value() {
        // Row 0 hit (MI 0.5), the rest never hit; train counts 2 on (0, 0), 1 on (1, 1).
        let mut hits = Array2::zeros((3, 3));
        hits.row_mut(0).fill(1.0);
        let mi = hits.mapv(|h: f64| h * 0.5);
        let mut train = Array2::zeros((3, 3));
        train[(0, 0)] = 2.0;
        train[(1, 1)] = 1.0;
        let map = DenseMap::from_layers(mi, hits, 1.0).with_train(&train);
        let b = CellRect {
            r0: 0,
            c0: 0,
            r1: 2,
            c1: 2,
        };
        // 0.5 / 2 + 0.5 + 2 x 0.2 (the labelled never-hit cell is unknown: the prior).
        assert!((ssl_value(&map, &b, 0.2) - 1.15).abs() < 1e-12);
        assert_eq!(
            ssl_value(
                &map,
                &CellRect {
                    r0: 1,
                    c0: 0,
                    r1: 3,
                    c1: 3
                },
                0.2
            ),
            6.0 * 0.2
        );
    }

    #[test]
    fn allclose_is_numpys() {
        let p = Pose::new(800.0, 30.0, 30.0);
        assert!(allclose(&p, &Pose::new(800.005, 30.0, 30.0)));
        assert!(!allclose(&p, &Pose::new(800.01, 30.0, 30.0)));
        assert!(!allclose(&p, &Pose::new(800.0, 30.001, 30.0)));
    }
}
