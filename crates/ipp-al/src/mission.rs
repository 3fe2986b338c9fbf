//! One mission: fly, photograph, label, segment, map, replan, until the planner
//! stops or the budget is spent. Every step is journaled
//! before the next one starts; a mission interrupted half-way is continued by
//! [`fly`] from its journal: the logged steps are replayed (stored image ->
//! segment -> map -> replan) and each replanned pose is checked against the one
//! the journal recorded, then flying goes on live.
//!
//! With the continuous sensor stream on ([`MissionSpec::stream`]) every hop
//! also maps unlabelled images at [`stream_poses`]; they are stored in the run folder
//! before the journal counts them ([`StepRecord::stream`]), so a resume replays them
//! from disk and the informed prior ([`replay_prior`]) of later missions can too.
//!
//! Every image enters the maps through one function, [`map_image`]: the terrain map and,
//! under novelty acquisition, the representation map ([`MissionMaps`]).
use crate::novelty::NoveltyMap;
use crate::seeds::{self, Stream};
use crate::{AlError, Annotator, MissionLog, StepRecord};
use image::{GrayImage, RgbImage};
use ipp_core::fsutil::write_atomic;
use ipp_core::{Camera, Pose, Prediction, Rect, Segmenter, Sensor, UavSpec};
use ipp_map::{StreamSpacing, TerrainMap};
use ipp_plan::{FootprintSums, PlanContext, Planner, RepresentationView};
use ndarray::{Array2, ArrayView2};
use std::path::Path;

/// What a mission needs besides the sensor, the network, the map and the planner.
#[derive(Debug, Clone, Copy)]
pub struct MissionSpec<'a> {
    /// The mission's number in the run, from 0; it names its journal entry and derives
    /// its seeds.
    pub mission: usize,
    /// The first pose (world frame, m): the planner's starting position, or a replayed
    /// flight's first pose.
    pub start: Pose,
    /// Flight-time budget, s (`active_learning.budget`); each hop spends
    /// [`UavSpec::flight_time`], taking an image costs nothing.
    pub budget: f64,
    /// The camera whose footprint at a pose is where that pose's image is fused.
    pub camera: &'a Camera,
    /// The UAV's speed and acceleration limits, which price each hop and space the
    /// stream images.
    pub uav: &'a UavSpec,
    /// The mission world's rectangle, m (see
    /// [`world_extent`](crate::experiment::world_extent)); planners keep footprints in it.
    pub world: Rect,
    /// The run's one seed, from which every image's MC-dropout seed is derived (see
    /// [`seeds`]).
    pub run_seed: u64,
    /// The index the mission's first pair gets in the collected set (the pairs of the
    /// earlier missions come first).
    pub first_pair: usize,
    /// Who labels the mission's images: the sensor's oracle as they are taken, or a
    /// person after the mission.
    pub annotator: Annotator,
    /// The continuous sensor stream; `None` while `mapper.map_continuous_sensor_stream`
    /// is off.
    pub stream: Option<SensorStream>,
}

/// The continuous sensor stream of a mission.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensorStream {
    /// Images per second (`simulator.sensor.frequency`).
    pub frequency: f64,
    /// Where along a hop the images are taken (`mapper.stream_spacing`).
    pub spacing: StreamSpacing,
}

impl MissionSpec<'_> {
    /// What the planner reads at `pose` of this mission with `budget` s left: the maps'
    /// planning view and, after an image, its acquisition values.
    fn plan_context<'a>(
        &'a self,
        view: &'a PlanningView<'a>,
        pose: Pose,
        budget: f64,
        image_values: Option<ArrayView2<'a, f32>>,
    ) -> PlanContext<'a> {
        PlanContext {
            map: view.sums(),
            pose,
            remaining_budget: budget,
            mission_budget: self.budget,
            mission: self.mission,
            image_values,
            uav: self.uav,
            camera: self.camera,
            world: self.world,
        }
    }
}

/// Where collected pairs go and how the journal is committed; the experiment
/// implements it over the run folder, tests over memory.
pub trait MissionStore {
    /// Stores pair number `index` durably (before the journal names it); `label` is
    /// `None` for an image a person labels after the mission.
    fn store_pair(
        &mut self,
        index: usize,
        image: &RgbImage,
        label: Option<&GrayImage>,
    ) -> Result<(), AlError>;
    /// Loads a stored pair's image, for replay.
    fn load_image(&self, index: usize) -> Result<RgbImage, AlError>;
    /// Stores stream image number `index` of `mission` durably (before the journal
    /// counts it).
    fn store_stream(
        &mut self,
        mission: usize,
        index: usize,
        image: &RgbImage,
    ) -> Result<(), AlError>;
    /// Loads a stored stream image, for replay.
    fn load_stream(&self, mission: usize, index: usize) -> Result<RgbImage, AlError>;
    /// Durably records the mission log as it now stands.
    fn commit(&mut self, log: &MissionLog) -> Result<(), AlError>;
    /// Announces progress (a progress bar); no-op by default.
    fn on_step(&mut self, _log: &MissionLog) {}
}

/// One image to fuse into a map.
#[derive(Debug, Clone, Copy)]
pub struct Measurement<'a> {
    /// The camera image, as taken or as stored.
    pub image: &'a RgbImage,
    /// Where it was taken: its footprint through the mission camera is where it is fused.
    pub pose: Pose,
    /// Seed of the network's MC-dropout masks for this image (see [`seeds`]).
    pub seed: u64,
    /// A labelled (training) image: it also counts in the map's train-count layer.
    pub labelled: bool,
}

/// The maps one mission builds.
pub struct MissionMaps {
    /// The semantic, uncertainty, hit and train-count maps of the mission.
    pub terrain: TerrainMap,
    /// The representation map and its scorer, under `objective_fn: representation`.
    pub novelty: Option<NoveltyMap>,
}

impl MissionMaps {
    /// What the planners read: the terrain map, or its view with the representation map
    /// in place of the uncertainty map.
    #[must_use]
    pub fn planning_view(&self) -> PlanningView<'_> {
        match &self.novelty {
            Some(n) => PlanningView::Novelty(RepresentationView {
                terrain: &self.terrain,
                representation: n.layer(),
            }),
            None => PlanningView::Uncertainty(&self.terrain),
        }
    }
}

/// [`MissionMaps::planning_view`].
pub enum PlanningView<'a> {
    /// The terrain map itself: planners score its model uncertainty.
    Uncertainty(&'a TerrainMap),
    /// The terrain map with the representation (novelty) map read in place of its
    /// uncertainty map, under `objective_fn: representation`.
    Novelty(RepresentationView<'a>),
}

impl PlanningView<'_> {
    /// The footprint sums a planner's [`PlanContext::map`] reads.
    #[must_use]
    pub fn sums(&self) -> &dyn FootprintSums {
        match self {
            Self::Uncertainty(m) => *m,
            Self::Novelty(v) => v,
        }
    }
}

/// One image as it entered the maps.
pub struct Mapped {
    /// The segmenter's prediction of the image (class probabilities and uncertainty).
    pub prediction: Prediction,
    /// Its per-pixel novelty scores, under novelty acquisition.
    pub novelty: Option<Array2<f32>>,
}

impl Mapped {
    /// The per-pixel values the image planners maximise: novelty, else uncertainty.
    #[must_use]
    pub fn values(&self) -> ArrayView2<'_, f32> {
        self.novelty
            .as_ref()
            .map_or(self.prediction.uncertainty.view(), Array2::view)
    }
}

/// The one seam through which every image enters the maps (live steps, stream images,
/// journal replay, informed prior): reseed the network, segment, fuse at the
/// footprint (the novelty scores too), and count a labelled image's footprint.
pub fn map_image(
    segmenter: &mut dyn Segmenter,
    maps: &mut MissionMaps,
    camera: &Camera,
    m: &Measurement<'_>,
) -> Result<Mapped, AlError> {
    segmenter.reseed(m.seed);
    let prediction = segmenter.segment(m.image)?;
    let footprint = camera.footprint(&m.pose);
    maps.terrain.update(&prediction, &footprint)?;
    if m.labelled {
        maps.terrain.add_train_count(&footprint)?;
    }
    let novelty = maps
        .novelty
        .as_mut()
        .map(|n| n.fuse(&prediction, &footprint))
        .transpose()?;
    Ok(Mapped {
        prediction,
        novelty,
    })
}

/// The continuous sensor stream's poses on the hop `from -> to`, both ends excluded (the
/// waypoints take their own images).
///
/// - [`StreamSpacing::Periods`] (T-RO): the hop takes `n = floor(|to - from| frequency /
///   max_v)` sensor periods, and an image is taken at the end of each period but the last,
///   which ends at `to`: `from + (to - from) i / n` for `i = 1..n`. A 50 m hop at 2 m/s and
///   0.2 Hz (5 periods) gives 4 images, every 10 m; a hop shorter than two periods none.
/// - [`StreamSpacing::Distance`] (ipp-ssl): the reference walks the hop in 0.03 m samples
///   and takes an image at the first sample where the summed length reaches `max_v /
///   frequency`, then starts summing anew; in closed form, an image every `q = ceil(max_v
///   / frequency / 0.03) 0.03` m from `from`, while short of `to`. At 2 m/s and 0.1 Hz, `q`
///   = 20.01 m: a 100 m hop gives 4 images.
///
/// A zero-length hop takes none.
#[must_use]
pub fn stream_poses(from: &Pose, to: &Pose, stream: &SensorStream, max_v: f64) -> Vec<Pose> {
    let d = from.distance(to);
    let at = |t: f64| {
        Pose::new(
            from.x + (to.x - from.x) * t,
            from.y + (to.y - from.y) * t,
            from.z + (to.z - from.z) * t,
        )
    };
    // Validated configs give finite, positive spacings; anything else takes no images.
    match stream.spacing {
        StreamSpacing::Periods => {
            let periods = (d * stream.frequency / max_v).floor();
            let n = if periods.is_finite() && periods >= 2.0 {
                periods as usize
            } else {
                0
            };
            (1..n).map(|i| at(i as f64 / n as f64)).collect()
        }
        StreamSpacing::Distance => {
            const SAMPLE_M: f64 = 0.03;
            // A spacing that is a whole number of samples is reached at that sample, not
            // one later by rounding.
            let samples = (max_v / stream.frequency / SAMPLE_M - 1e-9).ceil();
            let q = samples * SAMPLE_M;
            if !(q.is_finite() && q > 0.0 && d.is_finite()) {
                return Vec::new();
            }
            // Within a nanometre of `to` is `to`, whose image the waypoint takes.
            (1..)
                .map(|i| f64::from(i) * q)
                .take_while(|&s| s < d - 1e-9)
                .map(|s| at(s / d))
                .collect()
        }
    }
}

/// The stream poses of the hop to `to` of a mission flown under `spec` (none for the
/// first pose or with the stream off).
fn hop(spec: &MissionSpec<'_>, from: Option<&Pose>, to: &Pose) -> Vec<Pose> {
    match (from, &spec.stream) {
        (Some(from), Some(stream)) => stream_poses(from, to, stream, spec.uav.max_v),
        _ => Vec::new(),
    }
}

/// The stream poses of journaled step `step` of `mission` (flown from `from`), which
/// must be as many as the journal counted when the step was flown.
fn journaled_hop(
    spec: &MissionSpec<'_>,
    mission: usize,
    step: usize,
    from: Option<&Pose>,
    logged: &StepRecord,
) -> Result<Vec<Pose>, AlError> {
    let stream = hop(spec, from, &logged.pose);
    if stream.len() != logged.stream {
        return Err(AlError::ResumeMismatch(format!(
            "mission {mission} step {step}: the journal has {} stream images on the hop but the \
             stream gives {}",
            logged.stream,
            stream.len()
        )));
    }
    Ok(stream)
}

/// What a mission flies with: the camera (with its oracle), the network, the route and
/// the store that journals every step.
pub struct Crew<'a> {
    /// Takes each live image and, under the oracle annotator, its label; a journaled
    /// step is replayed from the store instead.
    pub sensor: &'a mut dyn Sensor,
    /// Segments every image before it is fused (reseeded per image).
    pub segmenter: &'a mut dyn Segmenter,
    /// Where each next pose comes from.
    pub route: Route<'a>,
    /// Where the pairs and stream images are stored and the journal is committed.
    pub store: &'a mut dyn MissionStore,
}

/// Where a mission's next pose comes from.
pub enum Route<'a> {
    /// The planner chooses each next pose from the maps and the last image.
    Planned(&'a mut dyn Planner),
    /// The poses a real flight took, in order, from the first (a replayed flight).
    Flown(&'a [Pose]),
}

impl Route<'_> {
    /// The pose after `pose`, the `step`-th of the mission, or `None` when it is over.
    fn next(&mut self, step: usize, ctx: &PlanContext<'_>) -> Result<Option<Pose>, AlError> {
        Ok(match self {
            Self::Planned(planner) => planner.replan(ctx)?,
            Self::Flown(poses) => poses.get(step + 1).copied(),
        })
    }
}

/// Flies (or continues) the mission in `log` until the route ends.
/// On return `maps` hold the mission's maps; the caller exports them and marks the
/// log flown.
pub fn fly(
    spec: &MissionSpec<'_>,
    crew: Crew<'_>,
    maps: &mut MissionMaps,
    log: &mut MissionLog,
) -> Result<(), AlError> {
    let Crew {
        sensor,
        segmenter,
        mut route,
        store,
    } = crew;
    let replayed = log.steps.len();
    let mut next = Some(spec.start);
    let mut previous = None;
    let mut budget = spec.budget;
    let mut step = 0;
    // Stream images of this mission before the current hop's.
    let mut streamed = 0;
    while let Some(pose) = next {
        let replaying = step < replayed;
        let stream = if replaying {
            let logged = log.steps[step];
            if !same_pose(&logged.pose, &pose) {
                return Err(AlError::ResumeMismatch(format!(
                    "mission {} step {step}: the journal says pose {} but replanning gives {pose}; \
                     was the config or the code changed?",
                    spec.mission, logged.pose
                )));
            }
            // Checked against the poses and the UAV model on loading
            // (`RunState::check_budgets`).
            budget = logged.budget_left;
            journaled_hop(spec, spec.mission, step, previous.as_ref(), &logged)?
        } else {
            hop(spec, previous.as_ref(), &pose)
        };
        for (i, at) in stream.iter().enumerate() {
            let index = streamed + i;
            let image = if replaying {
                store.load_stream(spec.mission, index)?
            } else {
                let image = sensor.capture(at)?.image;
                store.store_stream(spec.mission, index, &image)?;
                image
            };
            let seed = seeds::derive(spec.run_seed, Stream::SensorStream, spec.mission, index);
            map_image(
                segmenter,
                maps,
                spec.camera,
                &Measurement {
                    image: &image,
                    pose: *at,
                    seed,
                    labelled: false,
                },
            )?;
        }
        streamed += stream.len();
        let image = if replaying {
            store.load_image(log.steps[step].pair)?
        } else {
            let capture = sensor.capture(&pose)?;
            let label = match spec.annotator {
                Annotator::Oracle => Some(sensor.label(&pose)?.ok_or_else(|| {
                    AlError::Learner(
                        "the sensor has no oracle: set `annotations.annotator: person` to label its images by hand"
                            .into(),
                    )
                })?),
                Annotator::Person => None,
            };
            let pair = spec.first_pair + step;
            store.store_pair(pair, &capture.image, label.as_ref())?;
            log.steps.push(StepRecord {
                pose,
                pair,
                budget_left: budget,
                stream: stream.len(),
            });
            store.commit(log)?;
            store.on_step(log);
            capture.image
        };
        let mapped = map_image(
            segmenter,
            maps,
            spec.camera,
            &Measurement {
                image: &image,
                pose,
                seed: seeds::derive(spec.run_seed, Stream::Inference, spec.mission, step),
                labelled: true,
            },
        )?;
        let view = maps.planning_view();
        let ctx = spec.plan_context(&view, pose, budget, Some(mapped.values()));
        next = route.next(step, &ctx)?;
        if let Some(to) = next {
            budget -= spec.uav.flight_time(&pose, &to);
        }
        previous = Some(pose);
        step += 1;
    }
    if step < replayed {
        return Err(AlError::ResumeMismatch(format!(
            "mission {}: the journal has {replayed} steps but replanning stops after {step}",
            spec.mission
        )));
    }
    sensor.mission_over()?;
    Ok(())
}

/// Most poses of an open-loop plan: a planner that never stops (zero-length hops cost no
/// budget) is an error, not an endless plan.
const MAX_PLAN_POSES: usize = 100_000;

/// The poses `planner` would fly in mission `spec` on `maps` as they stand, without the
/// images the flight will take: the plan itself for a planner whose path does not depend
/// on them (the lawnmower), an open-loop plan for an adaptive one (whose real flight
/// replans after every image). An image planner cannot plan without an image: its error.
pub fn plan_open_loop(
    spec: &MissionSpec<'_>,
    planner: &mut dyn Planner,
    maps: &MissionMaps,
) -> Result<Vec<Pose>, AlError> {
    let view = maps.planning_view();
    let mut poses = vec![spec.start];
    let mut budget = spec.budget;
    while let Some(&pose) = poses.last() {
        let ctx = spec.plan_context(&view, pose, budget, None);
        let Some(next) = planner.replan(&ctx)? else {
            break;
        };
        if poses.len() >= MAX_PLAN_POSES {
            return Err(AlError::Mission {
                mission: spec.mission,
                reason: format!(
                    "the {} planner did not end its plan within {MAX_PLAN_POSES} poses",
                    planner.kind().name()
                ),
            });
        }
        budget -= spec.uav.flight_time(&pose, &next);
        poses.push(next);
    }
    Ok(poses)
}

/// The informed map prior (T-RO) of mission `spec.mission`: replays every earlier
/// measurement, as journaled in `earlier` (the logs of missions `0..spec.mission`),
/// through the current network into the fresh `maps`: first the stream images of those
/// missions in order, then their labelled images in order (which also count in the
/// train-count layer). Each image gets its own MC-mask seed
/// ([`Stream::Prior`], this mission, its place in the replay), so the replay is
/// redone identically when a mission is resumed. Returns the number of images replayed.
///
/// A second thread loads (decodes) the next stored images while the current one is
/// segmented and mapped, so the replay costs the segmenter's time and the map
/// updates, not the PNG decoding (1.3 ms per 400 x 400 image; docs/PERFORMANCE.md).
pub fn replay_prior(
    spec: &MissionSpec<'_>,
    segmenter: &mut dyn Segmenter,
    maps: &mut MissionMaps,
    earlier: &[MissionLog],
    store: &(dyn MissionStore + Sync),
) -> Result<usize, AlError> {
    let order = prior_order(spec, earlier)?;
    std::thread::scope(|scope| {
        let (loaded, images) = std::sync::mpsc::sync_channel(PRIOR_LOAD_AHEAD);
        let to_load = &order;
        scope.spawn(move || {
            for stored in to_load {
                let image = stored.load(store);
                let failed = image.is_err();
                // A closed channel means the replay stopped on an error of its own.
                if loaded.send(image).is_err() || failed {
                    break;
                }
            }
        });
        for (replayed, (stored, image)) in order.iter().zip(images).enumerate() {
            let m = Measurement {
                image: &image?,
                pose: stored.pose(),
                seed: seeds::derive(spec.run_seed, Stream::Prior, spec.mission, replayed),
                labelled: stored.labelled(),
            };
            map_image(segmenter, maps, spec.camera, &m)?;
        }
        Ok(order.len())
    })
}

/// Images the loading thread of [`replay_prior`] may hold ready: one in hand and one
/// decoding hides the decoding; more would only hold memory.
const PRIOR_LOAD_AHEAD: usize = 2;

/// A measurement stored in the run: a stream image or a collected pair, with its pose.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum StoredImage {
    /// Stream image `index` of mission `mission`.
    Stream {
        /// The mission that took it.
        mission: usize,
        /// Its number in the mission's stream.
        index: usize,
        /// Where it was taken.
        pose: Pose,
    },
    /// Collected (labelled) pair `pair`.
    Labelled {
        /// The pair's index.
        pair: usize,
        /// Where it was taken.
        pose: Pose,
    },
}

impl StoredImage {
    /// The image, from `store`.
    pub fn load(&self, store: &dyn MissionStore) -> Result<RgbImage, AlError> {
        match *self {
            Self::Stream { mission, index, .. } => store.load_stream(mission, index),
            Self::Labelled { pair, .. } => store.load_image(pair),
        }
    }

    /// Where it was taken.
    #[must_use]
    pub const fn pose(&self) -> Pose {
        match *self {
            Self::Stream { pose, .. } | Self::Labelled { pose, .. } => pose,
        }
    }

    const fn labelled(&self) -> bool {
        matches!(self, Self::Labelled { .. })
    }
}

/// The stored images of the missions `logs` flown under `spec`: every stream image in
/// flight order, then every collected pair. The stream poses are recomputed from the
/// journaled ones, which a resume checks against the stream's count of each hop.
pub fn stored_images(
    spec: &MissionSpec<'_>,
    logs: &[MissionLog],
) -> Result<(Vec<StoredImage>, Vec<StoredImage>), AlError> {
    let mut stream = Vec::new();
    for log in logs {
        let mut index = 0;
        let mut previous = None;
        for (step, logged) in log.steps.iter().enumerate() {
            for pose in journaled_hop(spec, log.mission, step, previous.as_ref(), logged)? {
                stream.push(StoredImage::Stream {
                    mission: log.mission,
                    index,
                    pose,
                });
                index += 1;
            }
            previous = Some(logged.pose);
        }
    }
    let labelled = logs
        .iter()
        .flat_map(|log| &log.steps)
        .map(|logged| StoredImage::Labelled {
            pair: logged.pair,
            pose: logged.pose,
        })
        .collect();
    Ok((stream, labelled))
}

/// The replay order of [`replay_prior`]: the stream images, then the pairs.
fn prior_order(
    spec: &MissionSpec<'_>,
    earlier: &[MissionLog],
) -> Result<Vec<StoredImage>, AlError> {
    let (mut order, labelled) = stored_images(spec, earlier)?;
    order.extend(labelled);
    Ok(order)
}

fn same_pose(a: &Pose, b: &Pose) -> bool {
    a.distance(b) < 1e-6
}

/// Writes the mission's poses as `.npy` (N x 3, metres) and CSV.
pub fn write_poses(dir: &Path, log: &MissionLog) -> Result<(), AlError> {
    let poses = ndarray::Array2::from_shape_fn((log.steps.len(), 3), |(i, j)| {
        log.steps[i].pose.to_array()[j]
    });
    let npy = dir.join("poses.npy");
    write_atomic(&npy, |w| {
        ndarray_npy::WriteNpyExt::write_npy(&poses, w).map_err(std::io::Error::other)
    })
    .map_err(|e| AlError::io(&npy, e))?;
    let csv_path = dir.join("poses.csv");
    write_atomic(&csv_path, |w| {
        let mut out = csv::Writer::from_writer(w);
        out.write_record(["step", "x", "y", "z", "budget_left", "pair"])?;
        for (i, s) in log.steps.iter().enumerate() {
            out.write_record([
                i.to_string(),
                s.pose.x.to_string(),
                s.pose.y.to_string(),
                s.pose.z.to_string(),
                s.budget_left.to_string(),
                s.pair.to_string(),
            ])?;
        }
        out.flush()
    })
    .map_err(|e| AlError::io(&csv_path, e))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn near(a: &Pose, b: &Pose) -> bool {
        a.distance(b) < 1e-9
    }

    const TRO: SensorStream = SensorStream {
        frequency: 0.2,
        spacing: StreamSpacing::Periods,
    };

    /// The T-RO example: 50 m at 2 m/s and 0.2 Hz is 4 images, every 10 m, ends excluded.
    #[test]
    fn stream_poses_of_a_hop_are_hand_computed() {
        let a = Pose::new(10.0, 20.0, 30.0);
        let poses = stream_poses(&a, &Pose::new(60.0, 20.0, 30.0), &TRO, 2.0);
        let expected = [20.0, 30.0, 40.0, 50.0].map(|x| Pose::new(x, 20.0, 30.0));
        assert_eq!(poses.len(), 4);
        assert!(
            poses.iter().zip(&expected).all(|(p, e)| near(p, e)),
            "{poses:?}"
        );
        // 49.9 m: floor(4.99) = 4 periods, 3 images spaced 49.9 / 4.
        let poses = stream_poses(&a, &Pose::new(10.0, 69.9, 30.0), &TRO, 2.0);
        assert_eq!(poses.len(), 3);
        assert!(near(&poses[0], &Pose::new(10.0, 20.0 + 49.9 / 4.0, 30.0)));
        // A climbing hop of 50 m (30 across, 40 up) interpolates the altitude too.
        let poses = stream_poses(&a, &Pose::new(40.0, 20.0, 70.0), &TRO, 2.0);
        assert_eq!(poses.len(), 4);
        assert!(near(&poses[0], &Pose::new(16.0, 20.0, 38.0)), "{poses:?}");
        // Under two periods of flight, and a zero-length hop: none.
        assert!(stream_poses(&a, &Pose::new(29.9, 20.0, 30.0), &TRO, 2.0).is_empty());
        assert_eq!(
            stream_poses(&a, &Pose::new(30.0, 20.0, 30.0), &TRO, 2.0).len(),
            1
        );
        assert!(stream_poses(&a, &a, &TRO, 2.0).is_empty());
    }

    /// The successor's example: at 2 m/s and 0.1 Hz an image every 20.01 m (667 path
    /// samples of 0.03 m), counted from the hop's start, the end excluded.
    #[test]
    fn distance_spaced_stream_poses_are_hand_computed() {
        let ssl = SensorStream {
            frequency: 0.1,
            spacing: StreamSpacing::Distance,
        };
        let a = Pose::new(0.0, 0.0, 30.0);
        let poses = stream_poses(&a, &Pose::new(100.0, 0.0, 30.0), &ssl, 2.0);
        let expected = [20.01, 40.02, 60.03, 80.04].map(|x| Pose::new(x, 0.0, 30.0));
        assert_eq!(poses.len(), 4);
        assert!(
            poses.iter().zip(&expected).all(|(p, e)| near(p, e)),
            "{poses:?}"
        );
        // Exactly 20.01 m: the end is the waypoint's image, not the stream's.
        assert!(stream_poses(&a, &Pose::new(20.01, 0.0, 30.0), &ssl, 2.0).is_empty());
        assert_eq!(
            stream_poses(&a, &Pose::new(20.02, 0.0, 30.0), &ssl, 2.0).len(),
            1
        );
        // A spacing of a whole number of samples (3 m = 100 x 0.03 m) is not rounded up.
        let whole = SensorStream {
            frequency: 1.0,
            spacing: StreamSpacing::Distance,
        };
        let poses = stream_poses(&a, &Pose::new(10.0, 0.0, 30.0), &whole, 3.0);
        assert_eq!(poses.len(), 3);
        assert!(near(&poses[0], &Pose::new(3.0, 0.0, 30.0)), "{poses:?}");
        assert!(stream_poses(&a, &a, &ssl, 2.0).is_empty());
    }
}
