//! The informed prior's replay cost per image beyond the segmenter, at paper scale:
//! a 6000 x 6000 map at 0.15 m, 400 x 400 px images from 30 m (60 m footprints), one
//! earlier mission of labelled images 50 m apart with the stream at 0.2 Hz and 2 m/s
//! between them (4 stream images per hop), replayed into fresh maps.
//!
//! ```text
//! cargo run --release -p ipp-bench --example prior_bench -- [LABELLED] [REPEATS] [SEGMENT_MS]
//! ```
//! `SEGMENT_MS` (default 0) is the stand-in segmenter's time per image (a sleep,
//! subtracted with the rest of its time): a real network's, during which the map's
//! background thread makes fresh memory resident.

use ipp_bench::prior::bench_prior_replay;
use ipp_core::{CameraConfig, UavSpec};
use ipp_map::MapperConfig;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let labelled: usize = args.first().map_or(Ok(40), |s| s.parse())?;
    let repeats: usize = args.get(1).map_or(Ok(7), |s| s.parse())?;
    let segment_ms: u64 = args.get(2).map_or(Ok(0), |s| s.parse())?;
    let b = bench_prior_replay(
        &MapperConfig::default(),
        &CameraConfig::default(),
        &UavSpec::default(),
        30.0,
        50.0,
        0.2,
        labelled,
        repeats,
        std::time::Duration::from_millis(segment_ms),
    )?;
    println!(
        "replay of {} stream + {} labelled images, {} replays into fresh 6000 x 6000 maps, segmenter {segment_ms} ms",
        b.stream_images, b.labelled_images, b.beyond_segmenter.runs
    );
    println!(
        "beyond the segmenter: median {:.3} ms per image (max {:.3})",
        b.beyond_segmenter.median_ms, b.beyond_segmenter.max_ms
    );
    println!(
        "of which PNG decoding of one 400 x 400 image: median {:.3} ms (max {:.3})",
        b.decode.median_ms, b.decode.max_ms
    );
    Ok(())
}
