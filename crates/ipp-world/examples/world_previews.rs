//! Rewrites the README's previews `docs/world_preview.png` (potsdam style) and
//! `docs/world_preview_source.png` (source style) of seed 1 at paper scale:
//! `cargo run --release -p ipp-world --example world_previews`.

use ipp_core::Grid;
use ipp_world::{Style, SyntheticConfig, generate_world, write_preview};
use std::path::PathBuf;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let docs = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../docs");
    let grid = Grid::new(0.15, 6000, 6000)?;
    for (style, name) in [
        (Style::Potsdam, "world_preview.png"),
        (Style::Source, "world_preview_source.png"),
    ] {
        let world = generate_world(&SyntheticConfig::new(1, style), grid);
        let path = docs.join(name);
        write_preview(&world, &path)?;
        println!(
            "{} ({} bytes)",
            path.display(),
            std::fs::metadata(&path)?.len()
        );
    }
    Ok(())
}
