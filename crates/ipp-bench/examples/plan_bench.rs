//! `ipp bench plan` in a process without libtorch, so that its peak RSS is the
//! missions' own memory plus a small binary (the `ipp` binary starts at ~115 MiB).
//!
//! ```text
//! cargo run --release -p ipp-bench --example plan_bench -- [paper|demo] [--json]
//! ```

use ipp_bench::plan::{BenchConfig, BenchScale, bench_plan};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let scale = match args
        .iter()
        .find(|a| !a.starts_with("--"))
        .map(String::as_str)
    {
        None | Some("paper") => BenchScale::Paper,
        Some("demo") => BenchScale::Demo,
        Some(other) => return Err(format!("unknown scale '{other}' (paper or demo)").into()),
    };
    let report = bench_plan(&BenchConfig::preset(scale))?;
    if args.iter().any(|a| a == "--json") {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        print!("{}", report.to_markdown());
    }
    Ok(())
}
