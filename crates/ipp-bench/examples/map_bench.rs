//! Mapper micro-benchmark: init and per-image update medians, block-query time,
//! memory and peak RSS on a synthetic boustrophedon mission.
//!
//! ```text
//! cargo run --release -p ipp-bench --example map_bench -- [paper|demo] [IMAGES] [STEP_M] [PAUSE_MS] [kalman|log_odds]
//! ```
//! `PAUSE_MS` (default 0) sleeps between updates, standing in for the rest of a
//! mission step; the map's background threads use it to make fresh memory resident.
//! The last argument is `mapper.fusion` (default `kalman`).
//! `paper`: 6000 x 6000 cells at 0.15 m, 7 classes, 400 x 400 images with 60 m
//! footprints (1:1). `demo`: 600 x 600 cells at 1.5 m, 64 x 64 images of 60 m.

use ipp_bench::map::bench_mapper_paced;
use ipp_core::measure::peak_rss_bytes;
use ipp_map::{MapperConfig, SemanticFusion};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let scale = args.first().map_or("paper", String::as_str);
    let images: usize = args.get(1).map_or(Ok(85), |s| s.parse())?;
    let step: f64 = args.get(2).map_or(Ok(40.0), |s| s.parse())?;
    let pause_ms: u64 = args.get(3).map_or(Ok(0), |s| s.parse())?;
    let fusion = match args.get(4).map_or("kalman", String::as_str) {
        "kalman" => SemanticFusion::Kalman,
        "log_odds" => SemanticFusion::LogOdds,
        other => return Err(format!("unknown fusion '{other}' (kalman or log_odds)").into()),
    };
    let (mut config, image) = match scale {
        "paper" => (MapperConfig::default(), [400, 400]),
        "demo" => (
            MapperConfig {
                map_boundary: [600, 600],
                ground_resolution: [1.5, 1.5],
                ..MapperConfig::default()
            },
            [64, 64],
        ),
        other => return Err(format!("unknown scale '{other}' (paper or demo)").into()),
    };
    config.fusion = fusion;
    let pause = std::time::Duration::from_millis(pause_ms);
    let b = bench_mapper_paced(&config, image, 60.0, step, images, 21, pause)?;
    let mib = |b: usize| b as f64 / (1 << 20) as f64;
    println!(
        "scale {scale}: {images} images, {step} m apart, {pause_ms} ms pause, map {:?} cells, {} classes, {fusion:?} fusion",
        config.map_boundary, config.class_number
    );
    println!(
        "init    median {:.3} ms  max {:.3} ms  ({} runs)",
        b.init.median_ms, b.init.max_ms, b.init.runs
    );
    println!(
        "update  median {:.3} ms  max {:.3} ms  ({} runs)",
        b.update.median_ms, b.update.max_ms, b.update.runs
    );
    println!("query   {:.0} ns per footprint_stats", b.query_ns);
    println!(
        "memory  {} tiles, layers {:.1} MiB, tables {:.1} MiB, index {:.1} MiB; observed {} cells",
        b.memory.tiles,
        mib(b.memory.layers),
        mib(b.memory.tables),
        mib(b.memory.index),
        b.observed_cells
    );
    if let Some(rss) = peak_rss_bytes() {
        println!("peak RSS {:.1} MiB", mib(rss as usize));
    }
    Ok(())
}
