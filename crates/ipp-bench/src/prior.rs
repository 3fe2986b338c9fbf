//! The informed prior's replay cost beyond the segmenter (`cargo run --release -p
//! ipp-bench --example prior_bench`): [`ipp_al::mission::replay_prior`] over a
//! journaled earlier mission (labelled images and stream images), with a segmenter
//! that hands out a stored prediction and times itself, so what is left is the replay's
//! own work: PNG decoding of each stored image, the map update, the train counts of
//! the labelled images, reseeding.

use crate::map::{Timing, synthetic_prediction};
use image::RgbImage;
use ipp_al::mission::{
    MissionMaps, MissionSpec, MissionStore, SensorStream, replay_prior, stream_poses,
};
use ipp_al::{AlError, MissionLog, StepRecord};
use ipp_core::{Camera, CameraConfig, Pose, Prediction, SegmentError, Segmenter, UavSpec};
use ipp_map::{MapperConfig, TerrainMap};
use std::collections::BTreeMap;
use std::time::{Duration, Instant};

/// Stored images as PNG bytes, decoded on every load as the run folder's are (the
/// files themselves would come from the page cache).
#[derive(Default)]
struct PngStore {
    pairs: BTreeMap<usize, Vec<u8>>,
    streams: BTreeMap<(usize, usize), Vec<u8>>,
}

fn encode(image: &RgbImage) -> Result<Vec<u8>, AlError> {
    let mut png = std::io::Cursor::new(Vec::new());
    image
        .write_to(&mut png, image::ImageFormat::Png)
        .map_err(|e| AlError::Learner(e.into()))?;
    Ok(png.into_inner())
}

fn decode(bytes: &[u8]) -> Result<RgbImage, AlError> {
    Ok(image::load_from_memory(bytes)
        .map_err(|e| AlError::Learner(e.into()))?
        .to_rgb8())
}

impl MissionStore for PngStore {
    fn store_pair(
        &mut self,
        index: usize,
        image: &RgbImage,
        _label: Option<&image::GrayImage>,
    ) -> Result<(), AlError> {
        self.pairs.insert(index, encode(image)?);
        Ok(())
    }

    fn load_image(&self, index: usize) -> Result<RgbImage, AlError> {
        decode(&self.pairs[&index])
    }

    fn store_stream(
        &mut self,
        mission: usize,
        index: usize,
        image: &RgbImage,
    ) -> Result<(), AlError> {
        self.streams.insert((mission, index), encode(image)?);
        Ok(())
    }

    fn load_stream(&self, mission: usize, index: usize) -> Result<RgbImage, AlError> {
        decode(&self.streams[&(mission, index)])
    }

    fn commit(&mut self, _log: &MissionLog) -> Result<(), AlError> {
        Ok(())
    }
}

/// A segmenter that answers a stored prediction after sleeping `pause` (standing in
/// for a network's time, during which the map's background thread prepares memory)
/// and adds the time it takes (the sleep and the copy of the prediction) to `spent`.
struct TimedSegmenter {
    prediction: Prediction,
    pause: Duration,
    spent: Duration,
}

impl Segmenter for TimedSegmenter {
    fn num_classes(&self) -> usize {
        self.prediction.probabilities.dim().0
    }

    fn segment(&mut self, _image: &RgbImage) -> Result<Prediction, SegmentError> {
        let t = Instant::now();
        if !self.pause.is_zero() {
            std::thread::sleep(self.pause);
        }
        let p = self.prediction.clone();
        self.spent += t.elapsed();
        Ok(p)
    }
}

/// What [`bench_prior_replay`] measured.
#[derive(Debug, Clone, PartialEq)]
pub struct PriorBench {
    /// Stream images per replay, replayed first.
    pub stream_images: usize,
    /// Labelled images per replay, replayed after the stream images.
    pub labelled_images: usize,
    /// Replay time per image minus the segmenter's, one value per replay.
    pub beyond_segmenter: Timing,
    /// Of which: PNG decoding of one stored image, timed alone.
    pub decode: Timing,
}

/// Replays, `repeats` times into a fresh `config` map, one earlier mission of
/// `labelled` images `step` metres apart on a boustrophedon at `altitude` through
/// `camera` (with the stream at `frequency` Hz and `uav.max_v` between them), with a
/// segmenter that takes `segment_pause` per image.
#[allow(clippy::too_many_arguments)]
pub fn bench_prior_replay(
    config: &MapperConfig,
    camera: &CameraConfig,
    uav: &UavSpec,
    altitude: f64,
    step: f64,
    frequency: f64,
    labelled: usize,
    repeats: usize,
    segment_pause: Duration,
) -> Result<PriorBench, AlError> {
    let cam = Camera::new(camera)?;
    let extent = TerrainMap::new(config)?.grid().extent();
    let area = cam.valid_positions(&extent, altitude, 1.0);
    // Waypoints: the corners of zero-size "footprints" of a sweep over the flight area.
    let sweep = crate::map::sweep_footprints(&area, 0.0, step, labelled);
    let [w, h] = camera.resolution;
    // High-entropy pixels, as aerial images are (a flat image would decode faster).
    let image = RgbImage::from_fn(w as u32, h as u32, |x, y| {
        let v = (x.wrapping_mul(2_654_435_761) ^ y.wrapping_mul(40_503)) >> 3;
        image::Rgb([v as u8, (v >> 8) as u8, (v >> 16) as u8])
    });
    let mut store = PngStore::default();
    let mut steps = Vec::with_capacity(sweep.len());
    let mut streamed = 0;
    for (i, at) in sweep.iter().enumerate() {
        let pose = Pose::new(at.x0, at.y0, altitude);
        let stream = steps.last().map_or(0, |s: &StepRecord| {
            stream_poses(&s.pose, &pose, &stream_of(frequency), uav.max_v).len()
        });
        for k in streamed..streamed + stream {
            store.store_stream(0, k, &image)?;
        }
        streamed += stream;
        store.store_pair(i, &image, None)?;
        steps.push(StepRecord {
            pose,
            pair: i,
            budget_left: 0.0,
            stream,
        });
    }
    let earlier = [MissionLog {
        mission: 0,
        steps,
        flown: true,
        awaiting_labels: false,
        unlabelled: Vec::new(),
        pseudo_labels: Vec::new(),
        result: None,
    }];
    let spec = MissionSpec {
        mission: 1,
        start: earlier[0].steps[0].pose,
        budget: 0.0,
        camera: &cam,
        uav,
        world: extent,
        run_seed: 0,
        first_pair: 0,
        annotator: ipp_al::Annotator::Oracle,
        stream: Some(stream_of(frequency)),
    };
    let mut segmenter = TimedSegmenter {
        prediction: synthetic_prediction(config.class_number, h, w, 0),
        pause: segment_pause,
        spent: Duration::ZERO,
    };
    let mut per_image = Vec::with_capacity(repeats);
    for _ in 0..repeats {
        let mut maps = MissionMaps {
            terrain: TerrainMap::new(config)?,
            novelty: None,
        };
        segmenter.spent = Duration::ZERO;
        let t = Instant::now();
        let n = replay_prior(&spec, &mut segmenter, &mut maps, &earlier, &store)?;
        let beyond = t.elapsed().saturating_sub(segmenter.spent);
        per_image.push(beyond.as_secs_f64() * 1e3 / n as f64);
    }
    let bytes = &store.pairs[&0];
    let mut decode_ms = Vec::new();
    for _ in 0..repeats.max(5) {
        let t = Instant::now();
        std::hint::black_box(decode(bytes)?);
        decode_ms.push(t.elapsed().as_secs_f64() * 1e3);
    }
    Ok(PriorBench {
        stream_images: streamed,
        labelled_images: sweep.len(),
        beyond_segmenter: Timing::of(&per_image),
        decode: Timing::of(&decode_ms),
    })
}

/// The T-RO sensor stream at `frequency`, as the benchmark's missions fly it.
fn stream_of(frequency: f64) -> SensorStream {
    SensorStream {
        frequency,
        spacing: ipp_map::StreamSpacing::Periods,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn small_replay_bench_runs() {
        let config = MapperConfig {
            map_boundary: [400, 400],
            ground_resolution: [0.5, 0.5],
            class_number: 3,
            ..MapperConfig::default()
        };
        let camera = CameraConfig {
            resolution: [40, 40],
            ..CameraConfig::default()
        };
        let b = bench_prior_replay(
            &config,
            &camera,
            &UavSpec::default(),
            10.0,
            30.0,
            0.2,
            6,
            2,
            Duration::ZERO,
        )
        .unwrap();
        // 30 m hops at 2 m/s and 0.2 Hz: 3 periods, 2 stream images per hop.
        assert_eq!((b.labelled_images, b.stream_images), (6, 10));
        assert_eq!(b.beyond_segmenter.runs, 2);
        assert!(b.beyond_segmenter.median_ms > 0.0 && b.decode.median_ms > 0.0);
    }
}
