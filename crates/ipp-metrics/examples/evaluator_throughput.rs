//! Times [`Evaluator::add`] on 400 x 400 images of 7 classes (the paper's image size):
//! `cargo run --release -p ipp-metrics --example evaluator_throughput`.

use ipp_metrics::Evaluator;
use ndarray::{Array2, Array3};
use std::time::Instant;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let (k, h, w) = (7, 400, 400);
    let probs = Array3::from_shape_fn((k, h, w), |(c, y, x)| {
        ((c * 31 + y * 7 + x) % 11) as f32 + 1.0
    });
    let labels = Array2::from_shape_fn((h, w), |(y, x)| ((y + x) % k) as u8);
    let mut eval = Evaluator::new(k)?;
    let images = 50;
    let start = Instant::now();
    for _ in 0..images {
        eval.add(probs.view(), labels.view())?;
    }
    let per_image = start.elapsed().as_secs_f64() / f64::from(images) * 1e3;
    println!("Evaluator::add, K = {k}, {h}x{w}: {per_image:.2} ms per image");
    Ok(())
}
