//! Heavy runs, ignored by default. Run them with
//! `RAYON_NUM_THREADS=2 cargo test --release -p ipp-world --test heavy -- --ignored --nocapture`.

use ipp_core::Grid;
use ipp_world::{Style, SyntheticConfig, generate_world, write_preview};
use std::path::PathBuf;
use std::time::Instant;

/// Peak resident memory of this process, MiB.
fn peak_rss_mib() -> Option<f64> {
    ipp_core::measure::peak_rss_bytes().map(|b| b as f64 / (1024.0 * 1024.0))
}

#[test]
#[ignore = "paper-scale benchmark, seconds in release mode"]
fn bench_generate_paper_scale() {
    let grid = Grid::new(0.15, 6000, 6000).unwrap();
    for style in [Style::Potsdam, Style::Source] {
        let start = Instant::now();
        let world = generate_world(&SyntheticConfig { seed: 1, style }, grid);
        let secs = start.elapsed().as_secs_f64();
        let f = world.class_fractions();
        println!(
            "{style:?} 6000x6000 @0.15 m/px: {secs:.2} s on {} threads, peak RSS {:.0} MiB, class shares {:?}",
            rayon::current_num_threads(),
            peak_rss_mib().unwrap_or(f64::NAN),
            f.iter()
                .map(|v| (v * 1000.0).round() / 10.0)
                .collect::<Vec<_>>()
        );
    }
}

#[test]
#[ignore = "writes docs/world_preview*.png of the repository"]
fn write_docs_previews() {
    let docs = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../docs");
    let grid = Grid::new(0.15, 6000, 6000).unwrap();
    for (style, name) in [
        (Style::Potsdam, "world_preview.png"),
        (Style::Source, "world_preview_source.png"),
    ] {
        let world = generate_world(&SyntheticConfig { seed: 1, style }, grid);
        let path = docs.join(name);
        write_preview(&world, &path).unwrap();
        println!(
            "{} ({} bytes)",
            path.display(),
            std::fs::metadata(&path).unwrap().len()
        );
    }
}
