//! `ipp bench novelty` in a process without libtorch (its peak-memory figure is then the
//! scoring's own), with the bank size and index parameters as arguments.
//!
//! ```text
//! cargo run --release -p ipp-bench --example novelty_bench -- [--quick] [--bank-images N]
//!     [--reps N] [--clusters N] [--no-approximate] [--connectivity M] [--expansion-add E]
//!     [--expansion-search E[,E...]]
//!     [--quantization f32|bf16|f16|i8] [--json]
//! ```

use ipp_bench::novelty::{NoveltyBenchConfig, bench_novelty};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let flag = |name: &str| args.iter().any(|a| a == name);
    let value = |name: &str| -> Result<Option<usize>, Box<dyn std::error::Error>> {
        match args.iter().position(|a| a == name) {
            None => Ok(None),
            Some(i) => {
                let v = args.get(i + 1).ok_or(format!("{name} needs a value"))?;
                Ok(Some(v.parse().map_err(|e| format!("{name} {v}: {e}"))?))
            }
        }
    };
    let mut cfg = if flag("--quick") {
        NoveltyBenchConfig::quick()
    } else {
        NoveltyBenchConfig::paper()
    };
    cfg.bank_images = value("--bank-images")?.unwrap_or(cfg.bank_images);
    cfg.reps = value("--reps")?.unwrap_or(cfg.reps);
    cfg.clusters = value("--clusters")?;
    if flag("--no-approximate") {
        cfg.approximate = None;
    }
    if let Some(a) = cfg.approximate.as_mut() {
        a.connectivity = value("--connectivity")?.unwrap_or(a.connectivity);
        a.expansion_add = value("--expansion-add")?.unwrap_or(a.expansion_add);
        if let Some(i) = args.iter().position(|a| a == "--quantization") {
            let q = args.get(i + 1).ok_or("--quantization needs a value")?;
            a.quantization = serde_json::from_value(serde_json::Value::String(q.clone()))
                .map_err(|e| format!("--quantization {q}: {e}"))?;
        }
    }
    if let Some(i) = args.iter().position(|a| a == "--expansion-search") {
        let list = args.get(i + 1).ok_or("--expansion-search needs a value")?;
        cfg.expansion_searches = list
            .split(',')
            .map(|v| {
                v.parse()
                    .map_err(|e| format!("--expansion-search {v}: {e}"))
            })
            .collect::<Result<_, _>>()?;
    }
    let report = bench_novelty(&cfg)?;
    if flag("--json") {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        print!("{}", report.to_markdown());
    }
    Ok(())
}
