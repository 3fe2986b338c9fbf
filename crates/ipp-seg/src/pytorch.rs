//! The Python side: the venv made by `scripts/torch-env.sh` and the scripts in `tools/`.

use crate::{Architecture, Backend, DropoutVariant, ErfNet, Result, SegError, load_checkpoint};
use std::path::{Path, PathBuf};

/// The version of the libtorch headers this crate was compiled against: 2.13.0 (the one
/// `tch` 0.26 is built for, which torch-env.sh installs) unless `LIBTORCH` named another.
pub const TORCH_VERSION: &str = env!("IPP_LIBTORCH_VERSION");

/// The repository root this crate was built in.
fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// `tools/` with the PyTorch twins of the network (`erfnet_torch.py`, ...): `$IPP_TOOLS_DIR`
/// (for a binary run outside the checkout it was built in), else the checkout's.
#[must_use]
pub fn tools_dir() -> PathBuf {
    std::env::var_os("IPP_TOOLS_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| repo_root().join("tools"))
}

/// The Python to run the tools with: `$IPP_PYTHON`, else the repository's `.venv`.
#[must_use]
pub fn venv_python() -> PathBuf {
    std::env::var_os("IPP_PYTHON")
        .map(PathBuf::from)
        .unwrap_or_else(|| repo_root().join(".venv/bin/python"))
}

/// `Ok` when `python` imports torch, safetensors and numpy; else why not (for skip messages).
pub fn check_torch(python: &Path) -> Result<(), String> {
    let out = std::process::Command::new(python)
        .args(["-c", "import torch, safetensors, numpy"])
        .output()
        .map_err(|e| format!("cannot run {}: {e}", python.display()))?;
    if out.status.success() {
        Ok(())
    } else {
        let err = String::from_utf8_lossy(&out.stderr);
        Err(format!(
            "{} cannot import torch/safetensors/numpy: {}",
            python.display(),
            err.lines().last().unwrap_or("")
        ))
    }
}

/// What a Lightning checkpoint does not say about the network: its tensors give the
/// class count, and must fit this width; the dropout settings change no tensor.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LightningImport {
    /// Channel width of the checkpoint's network (1.0: the reference ERFNet).
    pub width_multiplier: f64,
    /// Where the network's dropout layers sit, recorded in our checkpoint.
    pub epistemic_version: DropoutVariant,
    /// Their dropout probability, recorded in our checkpoint.
    pub dropout_prob: f64,
    /// Unpickle with the file's own code instead of torch's weights-only loader (only
    /// for trusted files).
    pub allow_pickle: bool,
}

impl Default for LightningImport {
    /// The paper's network: width 1.0, dropout `all` with p = 0.5.
    fn default() -> Self {
        let arch = Architecture::default();
        Self {
            width_multiplier: arch.width_multiplier,
            epistemic_version: arch.epistemic_version,
            dropout_prob: arch.dropout_prob,
            allow_pickle: false,
        }
    }
}

/// A converted reference checkpoint.
#[derive(Debug)]
pub struct ImportedCheckpoint {
    /// The written checkpoint, loaded on the CPU.
    pub net: ErfNet,
    /// Tensors of the Lightning module outside its `model.` (e.g. a loss's class
    /// weights), left out.
    pub skipped: Vec<String>,
}

/// Converts a PyTorch Lightning `.ckpt` of the reference network (`state_dict` keys with
/// the `model.` prefix) into our safetensors checkpoint at `output`, with
/// `tools/ckpt_to_safetensors.py` run by `python` (unpickling needs torch), then loads
/// the result into our ERFNet on the CPU to check it. A file that lacks
/// tensors, has unexpected ones or other shapes is an error listing them, and
/// `output` is not written.
pub fn import_lightning_checkpoint(
    python: &Path,
    input: &Path,
    output: &Path,
    settings: &LightningImport,
) -> Result<ImportedCheckpoint> {
    let failed = |reason: String| SegError::Convert {
        path: input.to_owned(),
        reason,
    };
    // The class count comes from the file; any valid count checks the other values.
    Architecture {
        num_classes: 2,
        epistemic_version: settings.epistemic_version,
        dropout_prob: settings.dropout_prob,
        width_multiplier: settings.width_multiplier,
    }
    .validate()?;
    if !input.is_file() {
        return Err(failed("no such file".to_owned()));
    }
    let mut command = std::process::Command::new(python);
    command
        .arg(tools_dir().join("ckpt_to_safetensors.py"))
        .args([input, output])
        .args(["--width", &settings.width_multiplier.to_string()])
        .args(["--epistemic-version", settings.epistemic_version.name()])
        .args(["--dropout-prob", &settings.dropout_prob.to_string()]);
    if settings.allow_pickle {
        command.arg("--allow-pickle");
    }
    let out = command
        .output()
        .map_err(|e| failed(format!("cannot run {}: {e}", python.display())))?;
    if !out.status.success() {
        let stderr = String::from_utf8_lossy(&out.stderr);
        let reason = stderr
            .lines()
            .rev()
            .find(|l| !l.trim().is_empty())
            .map(|l| l.trim().trim_start_matches("error: ").to_owned())
            .unwrap_or_else(|| format!("the converter exited with {}", out.status));
        // Not checked beforehand: importing torch once more costs seconds.
        let reason = if reason.contains("No module named") {
            format!("unpickling needs PyTorch, {}: {reason}", python.display())
        } else {
            reason
        };
        return Err(failed(reason));
    }
    let net = load_checkpoint(output, &Backend::nchw_cpu())?;
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap_or_default();
    let skipped = report["skipped"]
        .as_array()
        .map(|names| {
            names
                .iter()
                .filter_map(|n| n.as_str().map(str::to_owned))
                .collect()
        })
        .unwrap_or_default();
    Ok(ImportedCheckpoint { net, skipped })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::net::{FLOAT, Mode};
    use crate::save_checkpoint;
    use tch::{Device, Tensor};

    /// Our checkpoint loaded into the PyTorch ERFNet gives our output (needs the venv).
    #[test]
    fn pytorch_round_trip() {
        let python = venv_python();
        if let Err(reason) = check_torch(&python) {
            // CI installs torch (`make test` runs torch-env.sh first): a missing twin
            // there is a broken setup, not a reason to pass.
            assert!(std::env::var_os("CI").is_none(), "CI is set but {reason}");
            eprintln!("skipping the PyTorch round trip (set CI to make this fail): {reason}");
            return;
        }
        let _torch = crate::torch_test_lock();
        tch::manual_seed(21);
        let arch = Architecture {
            num_classes: 5,
            width_multiplier: 0.25,
            epistemic_version: DropoutVariant::Standard,
            dropout_prob: 0.3,
        };
        let net = ErfNet::new(arch, &crate::Backend::cpu()).unwrap();
        let x = Tensor::rand([2, 3, 16, 24], (FLOAT, Device::Cpu));
        for _ in 0..3 {
            let _ = net.forward(&x, Mode::Train).unwrap(); // non-trivial BN statistics
        }
        let y = tch::no_grad(|| net.forward(&x, Mode::Eval)).unwrap();
        let dir = tempfile::tempdir().unwrap();
        let (ckpt, xin, yout) = (
            dir.path().join("net.safetensors"),
            dir.path().join("x.npy"),
            dir.path().join("y.npy"),
        );
        save_checkpoint(&net, &ckpt).unwrap();
        let to_nd = |t: &Tensor| {
            let v = Vec::<f32>::try_from(t.contiguous().flatten(0, -1)).unwrap();
            let shape: Vec<usize> = t.size().iter().map(|&d| d as usize).collect();
            ndarray::ArrayD::from_shape_vec(shape, v).unwrap()
        };
        ndarray_npy::write_npy(&xin, &to_nd(&x)).unwrap();
        ndarray_npy::write_npy(&yout, &to_nd(&y)).unwrap();
        let out = std::process::Command::new(&python)
            .arg(tools_dir().join("erfnet_roundtrip.py"))
            .args([&ckpt, &xin, &yout])
            .output()
            .unwrap();
        let stdout = String::from_utf8_lossy(&out.stdout);
        assert!(
            out.status.success(),
            "{stdout}{}",
            String::from_utf8_lossy(&out.stderr)
        );
        eprintln!("erfnet_roundtrip.py: {}", stdout.trim());
        let report: serde_json::Value = serde_json::from_str(stdout.trim()).unwrap();
        assert_eq!(report["parameters"], net.num_parameters());
    }

    /// Writes, with the venv's torch, a random 20-class ERFNet as the reference releases
    /// it (a Lightning `.ckpt`), an input and PyTorch's eval-mode output on it, and the
    /// same checkpoint without one tensor.
    const LIGHTNING_CKPTS: &str = r#"
import argparse, sys, numpy as np, torch
sys.path.insert(0, sys.argv[1])
from erfnet_torch import ERFNet
out = sys.argv[2]
torch.manual_seed(3)
net = ERFNet(num_classes=20, epistemic_version="all", dropout_prob=0.5, width_multiplier=0.25)
x = torch.rand(2, 3, 16, 24)
for _ in range(3):
    net(x)  # non-trivial BatchNorm statistics
net.eval()
with torch.no_grad():
    y = net(x)
np.save(f"{out}/x.npy", x.numpy())
np.save(f"{out}/y.npy", y.numpy())
state = {"model." + k: v for k, v in net.state_dict().items()}
state["criterion.weight"] = torch.ones(20)
meta = {"epoch": 3, "pytorch-lightning_version": "1.5.10"}
torch.save({"state_dict": state, **meta}, f"{out}/net.ckpt")
# Lightning stores hyper-parameters as objects that the weights-only loader refuses.
torch.save({"state_dict": state, "hparams": argparse.Namespace(lr=0.1), **meta}, f"{out}/hparams.ckpt")
del state["model.encoder.layers.3.bn1.running_var"]
torch.save({"state_dict": state, **meta}, f"{out}/broken.ckpt")
"#;

    /// A Lightning checkpoint converts to ours and gives PyTorch's output; a missing
    /// tensor is named (needs the venv).
    #[test]
    fn lightning_checkpoint_converts_to_the_same_network() {
        let python = venv_python();
        if let Err(reason) = check_torch(&python) {
            assert!(std::env::var_os("CI").is_none(), "CI is set but {reason}");
            eprintln!(
                "skipping the Lightning checkpoint import (set CI to make this fail): {reason}"
            );
            return;
        }
        let _torch = crate::torch_test_lock();
        let dir = tempfile::tempdir().unwrap();
        let made = std::process::Command::new(&python)
            .args(["-c", LIGHTNING_CKPTS])
            .arg(tools_dir())
            .arg(dir.path())
            .output()
            .unwrap();
        assert!(
            made.status.success(),
            "{}",
            String::from_utf8_lossy(&made.stderr)
        );
        let settings = LightningImport {
            width_multiplier: 0.25,
            ..LightningImport::default()
        };
        let out = dir.path().join("net.safetensors");
        let imported =
            import_lightning_checkpoint(&python, &dir.path().join("net.ckpt"), &out, &settings)
                .unwrap();
        assert_eq!(imported.skipped, ["criterion.weight"]);
        let net = imported.net;
        assert_eq!(net.num_classes(), 20);
        assert_eq!(net.architecture().epistemic_version, DropoutVariant::All);
        let read = |name: &str| {
            let a: ndarray::ArrayD<f32> = ndarray_npy::read_npy(dir.path().join(name)).unwrap();
            let shape: Vec<i64> = a.shape().iter().map(|&d| d as i64).collect();
            Tensor::from_slice(a.as_slice().unwrap()).reshape(shape)
        };
        let (x, expected) = (read("x.npy"), read("y.npy"));
        let y = tch::no_grad(|| net.forward(&x, Mode::Eval)).unwrap();
        assert_eq!(y.size(), expected.size());
        let diff = (y - expected).abs().max().double_value(&[]);
        assert!(diff <= 1e-4, "max |ours - PyTorch| = {diff}");

        let broken = dir.path().join("broken.safetensors");
        let err = import_lightning_checkpoint(
            &python,
            &dir.path().join("broken.ckpt"),
            &broken,
            &settings,
        )
        .unwrap_err()
        .to_string();
        assert!(
            err.contains("1 tensor(s) missing: encoder.layers.3.bn1.running_var"),
            "{err}"
        );
        assert!(!broken.exists(), "nothing written for a broken checkpoint");

        // Only a real checkpoint that the weights-only loader refuses gets the hint.
        let hparams = dir.path().join("hparams.ckpt");
        let err = import_lightning_checkpoint(&python, &hparams, &broken, &settings)
            .unwrap_err()
            .to_string();
        assert!(err.contains("pass --allow-pickle"), "{err}");
        let trusted = LightningImport {
            allow_pickle: true,
            ..settings
        };
        import_lightning_checkpoint(&python, &hparams, &broken, &trusted).unwrap();
        let garbage = dir.path().join("garbage.ckpt");
        std::fs::write(&garbage, b"\x89 not a checkpoint at all").unwrap();
        let zip_without_pickle = dir.path().join("photos.ckpt");
        std::fs::write(&zip_without_pickle, b"PK\x03\x04 truncated").unwrap();
        for (file, says) in [
            (&garbage, "neither a zip archive nor a pickle"),
            (&zip_without_pickle, "a broken zip archive"),
        ] {
            for allow_pickle in [false, true] {
                let settings = LightningImport {
                    allow_pickle,
                    ..settings
                };
                let err = import_lightning_checkpoint(&python, file, &broken, &settings)
                    .unwrap_err()
                    .to_string();
                assert!(
                    err.contains(says) && !err.contains("--allow-pickle"),
                    "{err}"
                );
            }
        }
    }
}
