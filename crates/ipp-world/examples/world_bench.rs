//! Times paper-scale (6000 x 6000 px, 0.15 m/px) generation of both styles of seed 1
//! and prints peak RSS and the class shares the crate docs quote:
//! `RAYON_NUM_THREADS=2 cargo run --release -p ipp-world --example world_bench`.

use ipp_core::Grid;
use ipp_world::{Style, SyntheticConfig, generate_world};
use std::time::Instant;

/// Peak resident memory of this process, MiB.
fn peak_rss_mib() -> Option<f64> {
    ipp_core::measure::peak_rss_bytes().map(|b| b as f64 / (1024.0 * 1024.0))
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let grid = Grid::new(0.15, 6000, 6000)?;
    for style in [Style::Potsdam, Style::Source] {
        let start = Instant::now();
        let world = generate_world(&SyntheticConfig::new(1, style), grid);
        let secs = start.elapsed().as_secs_f64();
        let shares: Vec<f64> = world
            .class_fractions()
            .iter()
            .map(|v| (v * 1000.0).round() / 10.0)
            .collect();
        println!(
            "{style:?} 6000x6000 @0.15 m/px: {secs:.2} s on {} threads, peak RSS {:.0} MiB, class shares {shares:?}",
            rayon::current_num_threads(),
            peak_rss_mib().unwrap_or(f64::NAN),
        );
    }
    Ok(())
}
