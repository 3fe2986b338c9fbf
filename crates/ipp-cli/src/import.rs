//! `ipp config import` and `ipp checkpoint import`: the reference's configurations and
//! released weights in our formats.

use crate::network::claim_checkpoint_out;
use crate::studies::parse_variant;
use anyhow::{Context, Result, bail};
use ipp_al_erfnet::import::{IMPORT_HEADER, NetworkFile, import_file};
use ipp_core::fsutil::claim_output_file;
use ipp_seg::{DropoutVariant, LightningImport, import_lightning_checkpoint, venv_python};
use std::path::{Path, PathBuf};

#[derive(clap::Subcommand, Debug)]
pub enum ConfigCommand {
    /// Convert a reference config.yaml (IROS dmar-bonn/ipp-al, T-RO
    /// dmar-bonn/ipp-al-framework or RA-L 2024 dmar-bonn/ipp-ssl) into our experiment
    /// YAML; relative paths in it are taken relative to the working directory, as the
    /// reference's scripts open them.
    Import {
        /// The reference's config/config.yaml.
        file: PathBuf,
        /// Where to write our YAML (default: standard output).
        #[arg(long, short)]
        out: Option<PathBuf>,
        /// Replace an earlier import at --out (never a file this tool did not write).
        #[arg(long)]
        force: bool,
    },
}

#[derive(clap::Subcommand, Debug)]
pub enum CheckpointCommand {
    /// Convert a released PyTorch Lightning .ckpt of the reference network into our
    /// safetensors checkpoint (runs tools/ckpt_to_safetensors.py with the venv's Python,
    /// then loads the result to check it).
    Import {
        /// The Lightning checkpoint.
        file: PathBuf,
        /// Where to write the safetensors checkpoint.
        #[arg(long, short)]
        out: PathBuf,
        /// Replace an earlier checkpoint of this tool at --out (never another file).
        #[arg(long)]
        force: bool,
        /// Channel multiplier of the network in the file (1.0 = the paper's ERFNet).
        #[arg(long, default_value_t = 1.0)]
        width: f64,
        /// Dropout placement to record: standard, center, classifier or all.
        #[arg(long, default_value = "all", value_parser = parse_variant)]
        epistemic_version: DropoutVariant,
        /// Dropout probability to record.
        #[arg(long, default_value_t = 0.5)]
        dropout_prob: f64,
        /// Unpickle with the file's own code instead of torch's weights-only loader
        /// (only for files you trust).
        #[arg(long)]
        allow_pickle: bool,
    },
}

pub fn config(command: &ConfigCommand) -> Result<()> {
    let ConfigCommand::Import { file, out, force } = command;
    if let Some(out) = out {
        if same_file(out, file) {
            bail!("--out {} is the input file: choose another", file.display());
        }
        claim_output_file(out, *force, |p| {
            let text = std::fs::read_to_string(p).unwrap_or_default();
            if text.starts_with(IMPORT_HEADER) {
                Ok(())
            } else {
                Err(format!("its first line is not '{IMPORT_HEADER} ...'"))
            }
        })?;
    }
    let cwd = std::env::current_dir().context("the working directory")?;
    let im = import_file(file, &cwd)?;
    eprintln!("{}: {} layout", file.display(), im.layout);
    for d in &im.ignored {
        eprintln!("ignored: {d}");
    }
    match &im.network_file {
        Some(NetworkFile::Read { path, taken }) if taken.is_empty() => eprintln!(
            "network config {}: none of its model/train keys is set",
            path.display()
        ),
        Some(NetworkFile::Read { path, taken }) => {
            eprintln!(
                "network config {}: took {}",
                path.display(),
                taken.join(", ")
            );
        }
        Some(NetworkFile::Missing { path }) => eprintln!(
            "network config {} not found: network and training keep their defaults",
            path.display()
        ),
        None => {}
    }
    for note in &im.notes {
        eprintln!("note: {note}");
    }
    match out {
        Some(out) => {
            ipp_core::fsutil::write_atomic_bytes(out, im.yaml.as_bytes())
                .with_context(|| format!("writing {}", out.display()))?;
            println!("wrote {}", out.display());
        }
        None => print!("{}", im.yaml),
    }
    Ok(())
}

/// Whether `a` and `b` name one existing file.
fn same_file(a: &Path, b: &Path) -> bool {
    matches!((a.canonicalize(), b.canonicalize()), (Ok(a), Ok(b)) if a == b)
}

pub fn checkpoint(command: &CheckpointCommand) -> Result<()> {
    let CheckpointCommand::Import {
        file,
        out,
        force,
        width,
        epistemic_version,
        dropout_prob,
        allow_pickle,
    } = command;
    claim_checkpoint_out(out, *force)?;
    let settings = LightningImport {
        width_multiplier: *width,
        epistemic_version: *epistemic_version,
        dropout_prob: *dropout_prob,
        allow_pickle: *allow_pickle,
    };
    let imported = import_lightning_checkpoint(&venv_python(), file, out, &settings)?;
    if !imported.skipped.is_empty() {
        eprintln!(
            "left out tensors outside the network: {}",
            imported.skipped.join(", ")
        );
    }
    println!(
        "converted {} ({} classes, {} parameters) -> {}",
        file.display(),
        imported.net.num_classes(),
        imported.net.num_parameters(),
        out.display()
    );
    Ok(())
}
