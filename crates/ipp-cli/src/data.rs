//! `ipp world ...` and `ipp dataset ...`.

use crate::{ConfigArg, Overrides, warn_off_palette};
use anyhow::Result;
use clap::Subcommand;
use ipp_core::WithinSection;
use ipp_world::{SimulatedCamera, Style, World, WorldKind, generate_dataset, write_preview};
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Instant;

#[derive(Subcommand, Debug)]
pub enum WorldCommand {
    /// Generate a synthetic world: rgb.png, labels.png, world.yaml (+ a preview PNG).
    Generate {
        #[command(flatten)]
        config: ConfigArg,
        /// Output folder.
        #[arg(long, short)]
        out: PathBuf,
        /// Which section's world: the mission world, the evaluation world or the pretraining source world.
        #[arg(long, value_enum, default_value = "mission")]
        which: Which,
        /// Override the style (potsdam = target domain, source = pretraining domain).
        #[arg(long, value_parser = parse_style)]
        style: Option<Style>,
        /// Override the world size in pixels (square).
        #[arg(long)]
        size: Option<usize>,
        /// Override metres per pixel.
        #[arg(long)]
        gsd: Option<f64>,
        /// Override the world seed.
        #[arg(long)]
        seed: Option<u64>,
        /// Also write a 1000 x 1000 preview (RGB beside labels) here.
        #[arg(long)]
        preview: Option<PathBuf>,
    },
}

#[derive(Subcommand, Debug)]
pub enum DatasetCommand {
    /// Render train/validation/test images + labels from disjoint bands of a world.
    Generate {
        #[command(flatten)]
        config: ConfigArg,
        /// Output folder ({training_set,validation_set,test_set}/{image,anno}, split.yaml).
        #[arg(long, short)]
        out: PathBuf,
        /// Which section's world and dataset: the pretraining source or the evaluation sets.
        #[arg(long, value_enum, default_value = "pretraining")]
        which: Which,
        /// Replace an earlier dataset in the output folder (only a folder this tool
        /// created: one holding its `.ipp-output` marker).
        #[arg(long)]
        force: bool,
    },
}

#[derive(clap::ValueEnum, Clone, Copy, Debug)]
pub enum Which {
    Mission,
    Evaluation,
    Pretraining,
}

fn parse_style(s: &str) -> Result<Style, String> {
    match s {
        "potsdam" => Ok(Style::Potsdam),
        "source" => Ok(Style::Source),
        other => Err(format!("unknown style '{other}' (potsdam, source)")),
    }
}

fn simulator(cfg: &ipp_al_erfnet::ExperimentConfig, which: Which) -> ipp_world::SimulatorConfig {
    match which {
        Which::Mission => cfg.simulator.clone(),
        Which::Evaluation => cfg.evaluation.simulator.clone(),
        Which::Pretraining => cfg.pretraining.simulator.clone(),
    }
}

impl Which {
    /// Key path of the section [`simulator`] reads, for error messages.
    fn simulator_section(self) -> &'static str {
        match self {
            Which::Mission => "simulator",
            Which::Evaluation => "evaluation.simulator",
            Which::Pretraining => "pretraining.simulator",
        }
    }
}

pub fn world(cmd: &WorldCommand) -> Result<()> {
    let WorldCommand::Generate {
        config,
        out,
        which,
        style,
        size,
        gsd,
        seed,
        preview,
    } = cmd;
    let cfg = config.load(&Overrides::default())?;
    let mut sim = simulator(&cfg, *which);
    sim.name = WorldKind::Synthetic;
    if let Some(s) = style {
        sim.synthetic.style = *s;
    }
    if let Some(n) = size {
        sim.world_range = [*n, *n];
    }
    if let Some(g) = gsd {
        sim.gsd = *g;
    }
    if let Some(s) = seed {
        sim.synthetic.seed = *s;
    }
    sim.validate().within(which.simulator_section())?;
    let t = Instant::now();
    let world = World::load(&sim)?;
    let generated = t.elapsed().as_secs_f64();
    let yaml = world.write(out, Some(&sim.synthetic))?;
    if let Some(p) = preview {
        write_preview(&world, p)?;
    }
    println!(
        "world {}x{} px at {} m/px generated in {generated:.2} s -> {}",
        world.width(),
        world.height(),
        world.gsd(),
        yaml.display()
    );
    let names = world.palette().entries().iter().map(|e| e.name.as_str());
    for (name, f) in names.zip(world.class_fractions()) {
        println!("  {name:<20} {:5.1} %", 100.0 * f);
    }
    Ok(())
}

pub fn dataset(cmd: &DatasetCommand) -> Result<()> {
    let DatasetCommand::Generate {
        config,
        out,
        which,
        force,
    } = cmd;
    let cfg = config.load(&Overrides::default())?;
    let (sim, data) = match which {
        Which::Pretraining => (&cfg.pretraining.simulator, &cfg.pretraining.dataset),
        Which::Evaluation | Which::Mission => (&cfg.evaluation.simulator, &cfg.evaluation.dataset),
    };
    let world = Arc::new(ipp_al_erfnet::prepare::obtain_world(sim, &cfg.cache_dir)?);
    warn_off_palette("world", world.off_palette_pixels());
    let camera = SimulatedCamera::new(world, &sim.sensor)?;
    let t = Instant::now();
    let summary = generate_dataset(&camera, data, out, *force)?;
    println!(
        "dataset written to {} in {:.1} s ({}x{} px images at {} m):",
        out.display(),
        t.elapsed().as_secs_f64(),
        summary.resolution[0],
        summary.resolution[1],
        summary.altitude
    );
    for s in &summary.splits {
        println!("  {:<15} {:>6} images from {}", s.name, s.count, s.area);
    }
    Ok(())
}
