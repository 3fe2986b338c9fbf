//! Writes everything a map computes, for checking that a change to the update is
//! bit-identical: three seeded sweeps (map grid 1:1 with the image, coarser, finer),
//! each exported (`ipp_map` exports: PNGs and `.npy`) with the bits of 40 block queries.
//!
//! ```text
//! cargo run --release -p ipp-bench --example map_fingerprint -- DIR
//! (cd DIR && find . -type f | sort | xargs sha256sum) > before.sha   # then again after
//! ```

use ipp_bench::map::{sweep_footprints, synthetic_prediction};
use ipp_core::{Palette, Rect};
use ipp_map::{MapperConfig, TerrainMap};
use std::path::PathBuf;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let out = PathBuf::from(
        std::env::args()
            .nth(1)
            .ok_or("usage: map_fingerprint DIR")?,
    );
    let sweeps = [
        ("one-to-one", [1500, 1200], 0.15, [400, 400], 23.0),
        ("coarser", [600, 600], 0.5, [400, 400], 17.0),
        ("finer", [800, 700], 0.1, [100, 100], 9.0),
    ];
    for (name, boundary, gsd, [h, w], step) in sweeps {
        let config = MapperConfig {
            map_boundary: boundary,
            ground_resolution: [gsd, gsd],
            ..MapperConfig::default()
        };
        let mut map = TerrainMap::new(&config)?;
        let pool: Vec<_> = (0..3).map(|s| synthetic_prediction(7, h, w, s)).collect();
        let extent = map.grid().extent();
        let footprints = sweep_footprints(&extent, 60f64.min(extent.width() / 2.0), step, 40);
        for (i, fp) in footprints.iter().enumerate() {
            map.update(&pool[i % pool.len()], fp)?;
        }
        let mut queries = String::new();
        for (i, fp) in footprints.iter().enumerate() {
            let shrink = (i % 5) as f64;
            let block = map.cells_of(&Rect::new(fp.x0 + 3.3, fp.y0 + 1.7, fp.x1 - shrink, fp.y1));
            let s = map.footprint_stats(&block);
            queries += &format!(
                "{} {} {} {}\n",
                s.cells,
                s.uncertainty.to_bits(),
                s.hits,
                s.unknown
            );
        }
        let dir = out.join(name);
        map.export(&dir, &Palette::potsdam())?;
        ipp_core::fsutil::write_atomic_bytes(&dir.join("queries.txt"), queries.as_bytes())?;
    }
    Ok(())
}
