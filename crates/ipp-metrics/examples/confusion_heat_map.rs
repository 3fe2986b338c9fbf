//! Writes a confusion heat map of seven Potsdam-like classes for a visual check of
//! the layout and the embedded font:
//! `cargo run -p ipp-metrics --example confusion_heat_map -- OUT.png`.

use ipp_metrics::ConfusionMatrix;
use ipp_metrics::plot::write_confusion_png;
use ndarray::Array2;
use std::path::PathBuf;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let out = PathBuf::from(
        std::env::args()
            .nth(1)
            .ok_or("usage: confusion_heat_map OUT.png")?,
    );
    let names = [
        "boundary",
        "impervious",
        "building",
        "low veg.",
        "tree",
        "car",
        "clutter",
    ]
    .map(String::from);
    // Mostly right, with the confusions of aerial scenes: low vegetation and trees
    // swap most, clutter spreads everywhere.
    let counts = Array2::from_shape_fn((7, 7), |(truth, predicted)| match (truth, predicted) {
        (t, p) if t == p => 800 - 100 * (t as u64 % 3),
        (3, 4) | (4, 3) => 120,
        (6, _) | (_, 6) => 15,
        _ => 5,
    });
    let matrix = ConfusionMatrix::from_counts(counts, Some(0))?;
    write_confusion_png(&matrix, Some(&names), &out)?;
    println!("{}", out.display());
    Ok(())
}
