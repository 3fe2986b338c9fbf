//! `ipp bench growth` without the network part, in a process without libtorch, so that the
//! peak RSS column is the maps' own memory plus a small binary (the `ipp` binary starts at
//! about 115 MiB): `cargo run --release -p ipp-bench --example growth [-- --json]`.

use ipp_bench::growth::{GrowthConfig, bench_growth};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let report = bench_growth(&GrowthConfig::default())?;
    if std::env::args().any(|a| a == "--json") {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        print!("{}", report.to_markdown());
    }
    Ok(())
}
