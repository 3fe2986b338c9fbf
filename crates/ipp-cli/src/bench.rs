//! `ipp bench plan`, `ipp bench net`, `ipp bench growth` and `ipp bench novelty`: speed
//! figures printed as a table or JSON (harnesses in the `ipp-bench` crate).

use anyhow::{Context, Result};
use clap::Subcommand;
use ipp_al::{MissionLog, StepRecord, write_path_png};
use ipp_bench::growth::{GrowthConfig, bench_growth};
use ipp_bench::net::{BenchOptions, McTiming, bench_mc_samples};
use ipp_bench::novelty::{NoveltyBenchConfig, bench_novelty};
use ipp_bench::plan::{BenchConfig, BenchScale, FlownMission, bench_plan_with};
use ipp_core::fsutil::{open_output_dir, write_atomic};
use ipp_core::{Camera, Palette};
use std::path::{Path, PathBuf};

#[derive(Subcommand, Debug)]
pub enum BenchCommand {
    /// One network-free mission per planner with seeded synthetic predictions:
    /// replan and map-update medians, steps, peak RSS.
    Plan {
        /// paper (6000^2 cells, 400^2 images) or demo.
        #[arg(long, value_enum, default_value = "paper")]
        scale: Scale,
        /// Only these planners (comma-separated names).
        #[arg(long, value_delimiter = ',')]
        planners: Vec<String>,
        /// Print JSON instead of a table.
        #[arg(long)]
        json: bool,
        /// Also write each planner's flight to DIR/<planner>/: poses.csv and poses.npy,
        /// the final maps (PNG and .npy) and path.png, as a run's mission folder. DIR must
        /// be absent or empty.
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
        /// Replace an earlier bench output at --out (only a folder this tool created).
        #[arg(long, requires = "out")]
        force: bool,
    },
    /// How each cost grows with its work: map init, update, replan and peak RSS against
    /// map and image size; fixed-horizon replan against horizon and CMA-ES population; MC
    /// inference against the number of samples T. Prints tables, writes CSV with --out.
    Growth(GrowthArgs),
    /// ERFNet speed (MC forward 8x3x128^2, forward 1x3x400^2, train step 8x3x128^2) in f32
    /// and bf16, side by side with the same net in PyTorch when the venv's torch is importable.
    Net(NetArgs),
    /// Novelty scoring of one image against a bank of labelled images' features (seeded
    /// random unit features, paper scale: 50x50 cells x 128-d, 250 images): exact s/image,
    /// GFLOP/s, memory; each approximate index's build time, ms/image and recall@k.
    Novelty(NoveltyArgs),
}

#[derive(clap::Args, Debug)]
pub struct NoveltyArgs {
    /// Labelled images in the bank [default: 250, with --quick 8].
    #[arg(long, value_parser = crate::positive)]
    bank_images: Option<usize>,
    /// A small case that runs in about a second (20x20 cells per image, 8 images).
    #[arg(long)]
    quick: bool,
    /// Timed scorings per path (the median counts).
    #[arg(long, default_value_t = 3, value_parser = crate::positive)]
    reps: usize,
    /// Draw the features around N random centres instead of uniformly (an encoder's
    /// features are clustered; uniform ones are the approximate index's worst case).
    #[arg(long, value_parser = crate::positive)]
    clusters: Option<usize>,
    /// Skip the approximate index.
    #[arg(long)]
    no_approximate: bool,
    /// Graph edges per node of the approximate index (HNSW M).
    #[arg(long, value_parser = crate::positive)]
    connectivity: Option<usize>,
    /// Candidate list while building the index (HNSW ef_construction).
    #[arg(long, value_parser = crate::positive)]
    expansion_add: Option<usize>,
    /// Candidate lists while searching (HNSW ef): the one built index is measured at
    /// each, e.g. `--expansion-search 48,128` [default: the index config's].
    #[arg(long, value_delimiter = ',', value_parser = crate::positive)]
    expansion_search: Vec<usize>,
    /// Storage of the index's vectors: f32, bf16, f16 or i8.
    #[arg(long)]
    quantization: Option<String>,
    /// Skip the inverted file.
    #[arg(long)]
    no_inverted_file: bool,
    /// Lists of the inverted file [default: the square root of the bank size].
    #[arg(long, value_parser = crate::positive)]
    lists: Option<usize>,
    /// Lists probed per query: the one built inverted file is measured at each, e.g.
    /// `--probes 8,16,32` [default: the index config's].
    #[arg(long, value_delimiter = ',', value_parser = crate::positive)]
    probes: Vec<usize>,
    /// Print JSON instead of a table.
    #[arg(long)]
    json: bool,
}

#[derive(clap::Args, Debug)]
pub struct NetArgs {
    /// Intra-op threads for both engines [default: libtorch's].
    #[arg(long, value_parser = crate::thread_count)]
    threads: Option<usize>,
    /// Timed repetitions per case and round.
    #[arg(long, default_value_t = 7, value_parser = crate::positive)]
    reps: usize,
    /// Comparison rounds (the best round's median counts per case).
    #[arg(long, default_value_t = 3, value_parser = crate::positive)]
    rounds: usize,
    /// NCHW instead of channels-last, for both engines.
    #[arg(long)]
    nchw: bool,
    /// Precisions to time (comma-separated: f32, bf16).
    #[arg(long, value_delimiter = ',', default_value = "f32,bf16")]
    precision: Vec<BenchPrecision>,
    /// Channel multiplier of the network (1 = the paper's ERFNet; the demo uses 0.5).
    #[arg(long, default_value_t = 1.0)]
    width: f64,
    /// Where both engines run: auto (the GPU when libtorch sees one), cpu or cuda.
    #[arg(long, default_value = "auto", value_parser = crate::parse_device)]
    device: ipp_seg::DeviceChoice,
    /// Also time the paper's workloads: the MC forward of T = 50 samples of one 400 px
    /// image and a training step of 8 images at 400 px (seconds per repetition on a CPU).
    #[arg(long)]
    paper_scale: bool,
    /// Time only our network.
    #[arg(long)]
    no_pytorch: bool,
    /// Print JSON instead of a table.
    #[arg(long)]
    json: bool,
}

#[derive(clap::Args, Debug)]
pub struct GrowthArgs {
    /// Map sides, cells (comma-separated).
    #[arg(long, value_delimiter = ',', default_value = "1500,3000,6000,12000", value_parser = crate::positive)]
    map_sizes: Vec<usize>,
    /// Image sides, pixels (comma-separated).
    #[arg(long, value_delimiter = ',', default_value = "100,200,400", value_parser = crate::positive)]
    image_sizes: Vec<usize>,
    /// Fixed-horizon horizon lengths (comma-separated).
    #[arg(long, value_delimiter = ',', default_value = "1,2,5,10,20", value_parser = crate::positive)]
    horizons: Vec<usize>,
    /// CMA-ES population sizes (comma-separated, at least 2).
    #[arg(long, value_delimiter = ',', default_value = "4,8,12,24,48", value_parser = crate::positive)]
    populations: Vec<usize>,
    /// MC-dropout sample counts T (comma-separated).
    #[arg(long, value_delimiter = ',', default_value = "1,2,5,10,20", value_parser = crate::positive)]
    mc_samples: Vec<usize>,
    /// Skip the network timing (MC inference against T).
    #[arg(long)]
    no_mc: bool,
    /// Image side of the MC inference, pixels (the demo's).
    #[arg(long, default_value_t = 96, value_parser = crate::positive)]
    mc_image: usize,
    /// Channel multiplier of the MC network (the coarse demo's quarter width; the demo uses 0.5).
    #[arg(long, default_value_t = 0.25)]
    mc_width: f64,
    /// Intra-op threads of libtorch [default: libtorch's].
    #[arg(long, value_parser = crate::thread_count)]
    threads: Option<usize>,
    /// Write sizes.csv, replans.csv and mc.csv to this folder (absent or empty).
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// Replace an earlier output at --out (only a folder this tool created).
    #[arg(long, requires = "out")]
    force: bool,
    /// Print JSON instead of tables.
    #[arg(long)]
    json: bool,
}

#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
enum BenchPrecision {
    F32,
    Bf16,
}

#[derive(clap::ValueEnum, Clone, Copy, Debug)]
pub enum Scale {
    Paper,
    Demo,
}

/// One precision's timings: ours, and PyTorch's when it ran.
#[derive(serde::Serialize)]
struct PrecisionRun {
    bf16: bool,
    ours: ipp_bench::net::BenchReport,
    pytorch: Option<ipp_bench::net::BenchComparison>,
}

impl PrecisionRun {
    fn label(&self) -> &'static str {
        if self.bf16 { "bf16" } else { "f32" }
    }
}

fn bench_net(args: &NetArgs) -> Result<()> {
    let python = ipp_seg::venv_python();
    let pytorch = if args.no_pytorch {
        Err("--no-pytorch".to_owned())
    } else {
        ipp_seg::check_torch(&python)
    };
    if let Err(reason) = &pytorch {
        eprintln!("PyTorch not timed ({reason})");
    }
    let mut runs = Vec::new();
    for &precision in &args.precision {
        let opts = BenchOptions {
            num_threads: args.threads,
            reps: args.reps,
            rounds: args.rounds,
            channels_last: !args.nchw,
            bf16: precision == BenchPrecision::Bf16,
            width_multiplier: args.width,
            device: args.device,
            paper_scale: args.paper_scale,
            ..BenchOptions::default()
        };
        runs.push(match pytorch {
            Ok(()) => {
                let c = ipp_bench::net::compare_with_pytorch(&python, &opts)?;
                PrecisionRun {
                    bf16: opts.bf16,
                    ours: c.ours.clone(),
                    pytorch: Some(c),
                }
            }
            Err(_) => PrecisionRun {
                bf16: opts.bf16,
                ours: ipp_bench::net::bench_net(&opts)?,
                pytorch: None,
            },
        });
    }
    if args.json {
        println!("{}", serde_json::to_string_pretty(&runs)?);
        return Ok(());
    }
    let Some(first) = runs.first() else {
        anyhow::bail!("--precision names no precision");
    };
    println!(
        "torch {} on {}, {} threads, {}, width {} (demo_ cases: {}); best-round medians over {} rounds of {}",
        first.ours.torch_version,
        first.ours.device,
        first.ours.num_threads,
        if first.ours.channels_last {
            "channels-last"
        } else {
            "NCHW"
        },
        args.width,
        ipp_bench::net::DEMO_WIDTH,
        args.rounds,
        args.reps
    );
    println!("CPU: {}", first.ours.cpu);
    for run in &runs {
        if let Some(peak) = run.ours.gemm_peak_gflops {
            println!("GEMM peak {}: {peak:.0} GFLOP/s", run.label());
        }
    }
    println!(
        "\n| case | precision | ours [ms] | PyTorch [ms] | ours / PyTorch | ours GFLOP/s | of GEMM peak |\n|---|---|---|---|---|---|---|"
    );
    for run in &runs {
        for (i, ours) in run.ours.cases.iter().enumerate() {
            let (theirs, ratio) = match &run.pytorch {
                Some(c) => (
                    format!("{:.1}", c.pytorch.cases[i].median_ms),
                    format!("{:.2}", c.ratios[i].1),
                ),
                None => ("-".into(), "-".into()),
            };
            let of_peak = run.ours.gemm_peak_gflops.map_or("-".into(), |peak| {
                format!("{:.1} %", 100.0 * ours.gflops() / peak)
            });
            println!(
                "| {} | {} | {:.1} | {theirs} | {ratio} | {:.1} | {of_peak} |",
                ours.name,
                run.label(),
                ours.median_ms,
                ours.gflops()
            );
        }
    }
    if let (Some(f32_run), Some(bf16_run)) =
        (runs.iter().find(|r| !r.bf16), runs.iter().find(|r| r.bf16))
    {
        println!("\n| case | ours bf16 / f32 | PyTorch bf16 / f32 |\n|---|---|---|");
        for (i, case) in f32_run.ours.cases.iter().enumerate() {
            let theirs = match (&f32_run.pytorch, &bf16_run.pytorch) {
                (Some(a), Some(b)) => format!(
                    "{:.2}",
                    b.pytorch.cases[i].median_ms / a.pytorch.cases[i].median_ms
                ),
                _ => "-".into(),
            };
            println!(
                "| {} | {:.2} | {theirs} |",
                case.name,
                bf16_run.ours.cases[i].median_ms / case.median_ms
            );
        }
    }
    Ok(())
}

/// Writes one planner's flight as a run's mission folder: maps, poses, path plot.
fn write_flight(out: &Path, camera: &Camera, mission: &FlownMission<'_>) -> Result<()> {
    let dir = out.join(mission.planner.name());
    let log = MissionLog {
        mission: 0,
        steps: mission
            .steps
            .iter()
            .enumerate()
            .map(|(pair, s)| StepRecord {
                pose: s.pose,
                pair,
                budget_left: s.budget_left,
                stream: 0,
            })
            .collect(),
        flown: mission.finished,
        awaiting_labels: false,
        unlabelled: Vec::new(),
        pseudo_labels: Vec::new(),
        result: None,
    };
    let files = mission.map.export(&dir, &Palette::potsdam())?;
    ipp_al::mission::write_poses(&dir, &log)?;
    write_path_png(&files.semantic_png, &log, mission.map.grid(), camera)?;
    Ok(())
}

fn bench_plan(cfg: &BenchConfig, json: bool, out: Option<&Path>, force: bool) -> Result<()> {
    if let Some(out) = out {
        open_output_dir(out, "bench", force)?;
    }
    let camera = Camera::new(&cfg.sensor)?;
    let report = bench_plan_with(cfg, |mission| -> Result<()> {
        match out {
            Some(out) => write_flight(out, &camera, &mission),
            None => Ok(()),
        }
    })?;
    if json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        print!("{}", report.to_markdown());
    }
    if let Some(out) = out {
        eprintln!("flights written to {}", out.display());
    }
    Ok(())
}

/// `rows` as CSV at `path`, atomically.
fn write_csv<T: serde::Serialize>(path: &Path, rows: &[T]) -> Result<()> {
    write_atomic(path, |w| {
        let mut csv = csv::Writer::from_writer(w);
        for row in rows {
            csv.serialize(row).map_err(std::io::Error::other)?;
        }
        csv.flush()
    })
    .with_context(|| format!("cannot write {}", path.display()))
}

fn bench_growth_cmd(args: &GrowthArgs) -> Result<()> {
    let cfg = GrowthConfig {
        map_sizes: args.map_sizes.clone(),
        image_sizes: args.image_sizes.clone(),
        horizons: args.horizons.clone(),
        populations: args.populations.clone(),
        ..GrowthConfig::default()
    };
    if let Some(p) = cfg.populations.iter().find(|&&p| p < 2) {
        anyhow::bail!("--populations: {p} is too small (CMA-ES needs at least 2)");
    }
    if let Some(out) = &args.out {
        open_output_dir(out, "bench", args.force)?;
    }
    let report = bench_growth(&cfg)?;
    let opts = BenchOptions {
        num_threads: args.threads,
        width_multiplier: args.mc_width,
        reps: 5,
        ..BenchOptions::default()
    };
    let mc: Vec<McTiming> = if args.no_mc {
        Vec::new()
    } else {
        let image = u32::try_from(args.mc_image).context("--mc-image is too large")?;
        bench_mc_samples(
            &opts,
            image,
            &args.mc_samples,
            ipp_seg::NetworkConfig::default().mc_batch_size,
        )?
    };
    if let Some(out) = &args.out {
        write_csv(&out.join("sizes.csv"), &report.sizes)?;
        write_csv(&out.join("replans.csv"), &report.replans)?;
        write_csv(&out.join("mc.csv"), &mc)?;
    }
    if args.json {
        #[derive(serde::Serialize)]
        struct Growth<'a> {
            #[serde(flatten)]
            report: &'a ipp_bench::growth::GrowthReport,
            mc: &'a [McTiming],
        }
        let growth = Growth {
            report: &report,
            mc: &mc,
        };
        println!("{}", serde_json::to_string_pretty(&growth)?);
        return Ok(());
    }
    print!("{}", report.to_markdown());
    if !mc.is_empty() {
        println!(
            "\nMC inference of one {0}x{0} image, width {1}, {2} samples per forward pass (median of {3}):\n\n| T | median [ms] | min [ms] | per sample [ms] |\n|---|---|---|---|",
            args.mc_image,
            args.mc_width,
            ipp_seg::NetworkConfig::default().mc_batch_size,
            opts.reps
        );
        for m in &mc {
            println!(
                "| {} | {:.2} | {:.2} | {:.2} |",
                m.samples,
                m.median_ms,
                m.min_ms,
                m.median_ms / m.samples as f64
            );
        }
    }
    Ok(())
}

fn bench_novelty_cmd(args: &NoveltyArgs) -> Result<()> {
    let mut cfg = if args.quick {
        NoveltyBenchConfig::quick()
    } else {
        NoveltyBenchConfig::paper()
    };
    cfg.reps = args.reps;
    cfg.clusters = args.clusters;
    if let Some(n) = args.bank_images {
        cfg.bank_images = n;
    }
    if args.no_approximate {
        cfg.approximate = None;
    }
    if let Some(a) = cfg.approximate.as_mut() {
        a.connectivity = args.connectivity.unwrap_or(a.connectivity);
        a.expansion_add = args.expansion_add.unwrap_or(a.expansion_add);
        if let Some(q) = &args.quantization {
            a.quantization = serde_json::from_value(serde_json::Value::String(q.clone()))
                .with_context(|| format!("--quantization {q}: f32, bf16, f16 or i8"))?;
        }
    }
    cfg.expansion_searches.clone_from(&args.expansion_search);
    if args.no_inverted_file {
        cfg.inverted_file = None;
    }
    if let (Some(f), Some(lists)) = (cfg.inverted_file.as_mut(), args.lists) {
        f.lists = lists;
    }
    cfg.probes.clone_from(&args.probes);
    let report = bench_novelty(&cfg)?;
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        print!("{}", report.to_markdown());
    }
    Ok(())
}

pub fn bench(cmd: &BenchCommand) -> Result<()> {
    match cmd {
        BenchCommand::Novelty(args) => bench_novelty_cmd(args),
        BenchCommand::Net(args) => bench_net(args),
        BenchCommand::Growth(args) => bench_growth_cmd(args),
        BenchCommand::Plan {
            scale,
            planners,
            json,
            out,
            force,
        } => {
            let mut cfg = BenchConfig::preset(match scale {
                Scale::Paper => BenchScale::Paper,
                Scale::Demo => BenchScale::Demo,
            });
            if !planners.is_empty() {
                cfg.planners = planners
                    .iter()
                    .map(|p| ipp_plan::PlannerKind::parse(p))
                    .collect::<Result<_, _>>()?;
            }
            bench_plan(&cfg, *json, out.as_deref(), *force)
        }
    }
}
