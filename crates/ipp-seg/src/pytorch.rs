//! The Python side: the venv made by `scripts/torch-env.sh` and the scripts in `tools/`.

use std::path::{Path, PathBuf};

/// The libtorch version `tch` 0.26 is built for (and torch-env.sh installs).
pub const TORCH_VERSION: &str = "2.13.0";

/// The repository root this crate was built in.
fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// `tools/` with the PyTorch twins of the network (`erfnet_torch.py`, ...).
#[must_use]
pub fn tools_dir() -> PathBuf {
    repo_root().join("tools")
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::net::{FLOAT, Mode};
    use crate::{Architecture, DropoutVariant, ErfNet, save_checkpoint};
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
}
