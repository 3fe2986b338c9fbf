//! Times ipp-seg's ERFNet and the PyTorch twin side by side and prints the comparison JSON:
//! `cargo run --release -p ipp-bench --features net --example bench_net -- [threads] [reps] [nchw|nhwc] [bf16]`.

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let num_threads = args.next().map(|a| a.parse()).transpose()?;
    let reps = args.next().map(|a| a.parse()).transpose()?.unwrap_or(7);
    let channels_last = args.next().as_deref() != Some("nchw");
    let bf16 = args.next().as_deref() == Some("bf16");
    let opts = ipp_bench::net::BenchOptions {
        num_threads,
        reps,
        channels_last,
        bf16,
        ..ipp_bench::net::BenchOptions::default()
    };
    let python = ipp_seg::venv_python();
    let report = match ipp_seg::check_torch(&python) {
        Ok(()) => {
            serde_json::to_string_pretty(&ipp_bench::net::compare_with_pytorch(&python, &opts)?)?
        }
        Err(reason) => {
            eprintln!("PyTorch not available ({reason}); timing ipp-seg only");
            serde_json::to_string_pretty(&ipp_bench::net::bench_net(&opts)?)?
        }
    };
    println!("{report}");
    Ok(())
}
