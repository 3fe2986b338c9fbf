//! `ipp bench novelty` in a process without libtorch (its peak-memory figure is then the
//! scoring's own), with the bank size and index parameters as arguments.
//!
//! ```text
//! cargo run --release -p ipp-bench --example novelty_bench -- [--quick] [--bank-images N]
//!     [--reps N] [--clusters N] [--no-approximate] [--connectivity M] [--expansion-add E]
//!     [--expansion-search E[,E...]] [--quantization f32|bf16|f16|i8]
//!     [--no-inverted-file] [--lists L] [--probes P[,P...]] [--json]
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
    let list = |name: &str| -> Result<Vec<usize>, Box<dyn std::error::Error>> {
        match args.iter().position(|a| a == name) {
            None => Ok(Vec::new()),
            Some(i) => {
                let list = args.get(i + 1).ok_or(format!("{name} needs a value"))?;
                Ok(list
                    .split(',')
                    .map(|v| v.parse().map_err(|e| format!("{name} {v}: {e}")))
                    .collect::<Result<_, _>>()?)
            }
        }
    };
    cfg.expansion_searches = list("--expansion-search")?;
    if flag("--no-inverted-file") {
        cfg.inverted_file = None;
    }
    if let (Some(f), Some(lists)) = (cfg.inverted_file.as_mut(), value("--lists")?) {
        f.lists = lists;
    }
    cfg.probes = list("--probes")?;
    let report = bench_novelty(&cfg)?;
    if flag("--json") {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        print!("{}", report.to_markdown());
    }
    Ok(())
}
