//! Checkpoints: safetensors files whose tensor names and dtypes are the PyTorch `state_dict`
//! of the reference ERFNet (float32 parameters and BN statistics, int64
//! `num_batches_tracked`), so `model.load_state_dict(safetensors.torch.load_file(path))`
//! works in PyTorch; the architecture travels in the header metadata as JSON.

use crate::net::OUTPUT_LAYER;
use crate::{Architecture, Backend, ErfNet, Result, SegError};
use safetensors::{Dtype, SafeTensors, tensor::TensorView};
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use tch::{Device, Kind, Tensor};

/// Metadata key holding the [`Architecture`] as JSON.
pub const ARCHITECTURE_KEY: &str = "ipp_seg.architecture";

const BATCH_COUNTER: &str = "num_batches_tracked";

/// Where member `m` of an ensemble saved as `path` lives: member 0 at `path` itself (so
/// it loads as a single network), member `m` at `<stem>.member<m>.<ext>` beside it.
#[must_use]
pub fn member_path(path: &Path, member: usize) -> PathBuf {
    if member == 0 {
        return path.to_path_buf();
    }
    let stem = path.file_stem().unwrap_or_default().to_string_lossy();
    let name = match path.extension() {
        Some(ext) => format!("{stem}.member{member}.{}", ext.to_string_lossy()),
        None => format!("{stem}.member{member}"),
    };
    path.with_file_name(name)
}

/// Writes `net` to `path` atomically (temp file + rename).
pub fn save_checkpoint(net: &ErfNet, path: &Path) -> Result<()> {
    let mut blobs: Vec<(String, Dtype, Vec<usize>, Vec<u8>)> = Vec::new();
    for (name, t) in net.var_store().variables() {
        let t = t.f_to_device(Device::Cpu)?.f_contiguous()?;
        let shape = t.size().iter().map(|&d| d as usize).collect();
        let flat = t.f_flatten(0, -1)?;
        let (dtype, bytes) = if name.ends_with(BATCH_COUNTER) {
            let v = Vec::<i64>::try_from(flat.f_to_kind(Kind::Int64)?)?;
            (Dtype::I64, v.iter().flat_map(|x| x.to_le_bytes()).collect())
        } else {
            let v = Vec::<f32>::try_from(flat.f_to_kind(Kind::Float)?)?;
            (Dtype::F32, v.iter().flat_map(|x| x.to_le_bytes()).collect())
        };
        blobs.push((name, dtype, shape, bytes));
    }
    let views = blobs
        .iter()
        .map(|(name, dtype, shape, bytes)| {
            TensorView::new(*dtype, shape.clone(), bytes).map(|v| (name.as_str(), v))
        })
        .collect::<Result<Vec<_>, _>>()
        .map_err(|e| SegError::checkpoint(path, e))?;
    let arch =
        serde_json::to_string(net.architecture()).map_err(|e| SegError::checkpoint(path, e))?;
    let metadata = HashMap::from([
        ("format".to_owned(), "pt".to_owned()),
        (ARCHITECTURE_KEY.to_owned(), arch),
    ]);
    let bytes =
        safetensors::serialize(views, Some(metadata)).map_err(|e| SegError::checkpoint(path, e))?;
    let bytes = with_sorted_header(bytes).map_err(|reason| SegError::checkpoint(path, reason))?;
    ipp_core::fsutil::write_atomic_bytes(path, &bytes).map_err(|e| SegError::io(path, e))
}

/// The same safetensors bytes with the header's keys in sorted order, so that identical
/// weights give identical files: `safetensors::serialize` takes the metadata as a `HashMap`
/// and writes it in that map's per-process random order. The header keeps its length (the
/// same keys and values, compact JSON, space-padded as before).
fn with_sorted_header(mut bytes: Vec<u8>) -> std::result::Result<Vec<u8>, String> {
    use std::collections::BTreeMap;
    let size: [u8; 8] = bytes
        .get(..8)
        .and_then(|b| b.try_into().ok())
        .ok_or("no header length")?;
    let end = usize::try_from(u64::from_le_bytes(size))
        .ok()
        .and_then(|n| n.checked_add(8))
        .filter(|&end| end <= bytes.len())
        .ok_or("header length beyond the file")?;
    let mut header: BTreeMap<String, serde_json::Value> =
        serde_json::from_slice(&bytes[8..end]).map_err(|e| e.to_string())?;
    if let Some(meta) = header.get_mut("__metadata__") {
        let sorted: BTreeMap<String, String> =
            serde_json::from_value(meta.take()).map_err(|e| e.to_string())?;
        *meta = serde_json::to_value(sorted).map_err(|e| e.to_string())?;
    }
    let text = serde_json::to_vec(&header).map_err(|e| e.to_string())?;
    if text.len() > end - 8 {
        return Err("the sorted header is longer than the original".into());
    }
    bytes[8..8 + text.len()].copy_from_slice(&text);
    bytes[8 + text.len()..end].fill(b' ');
    Ok(bytes)
}

/// A checkpoint file read into memory.
struct CheckpointFile {
    bytes: Vec<u8>,
}

impl CheckpointFile {
    fn read(path: &Path) -> Result<Self> {
        let bytes = std::fs::read(path).map_err(|e| SegError::io(path, e))?;
        Ok(Self { bytes })
    }

    fn tensors(&self, path: &Path) -> Result<SafeTensors<'_>> {
        SafeTensors::deserialize(&self.bytes).map_err(|e| SegError::checkpoint(path, e))
    }

    fn architecture(&self, path: &Path) -> Result<Architecture> {
        let (_, meta) =
            SafeTensors::read_metadata(&self.bytes).map_err(|e| SegError::checkpoint(path, e))?;
        let json = meta
            .metadata()
            .as_ref()
            .and_then(|m| m.get(ARCHITECTURE_KEY))
            .ok_or_else(|| {
                SegError::checkpoint(
                    path,
                    format!("no '{ARCHITECTURE_KEY}' entry in the metadata"),
                )
            })?;
        let arch: Architecture = serde_json::from_str(json)
            .map_err(|e| SegError::checkpoint(path, format!("bad '{ARCHITECTURE_KEY}': {e}")))?;
        arch.validate()?;
        Ok(arch)
    }
}

/// The architecture recorded in a checkpoint.
pub fn read_architecture(path: &Path) -> Result<Architecture> {
    CheckpointFile::read(path)?.architecture(path)
}

/// Loads a checkpoint as written by [`save_checkpoint`].
pub fn load_checkpoint(path: &Path, backend: &Backend) -> Result<ErfNet> {
    let file = CheckpointFile::read(path)?;
    let arch = file.architecture(path)?;
    let mut net = ErfNet::new(arch, backend)?;
    copy_into(&mut net, &file, path, false)?;
    Ok(net)
}

/// Starts fine-tuning from a (pre-trained) checkpoint with the architecture `target`: the
/// dropout settings come from `target`; when `target.num_classes` differs from the
/// checkpoint's, the output layer stays freshly initialised (as the reference does when it
/// fine-tunes its Cityscapes-pretrained network). The width must match the checkpoint's.
pub fn load_for_finetuning(
    path: &Path,
    target: Architecture,
    backend: &Backend,
    output: OutputLayer,
) -> Result<ErfNet> {
    let file = CheckpointFile::read(path)?;
    let source = file.architecture(path)?;
    if source.width_multiplier != target.width_multiplier {
        return Err(SegError::checkpoint(
            path,
            format!(
                "width_multiplier {} does not match the configured {}",
                source.width_multiplier, target.width_multiplier
            ),
        ));
    }
    let mut net = ErfNet::new(target, backend)?;
    copy_into(
        &mut net,
        &file,
        path,
        output == OutputLayer::Fresh || source.num_classes != target.num_classes,
    )?;
    Ok(net)
}

/// Whether fine-tuning keeps the checkpoint's output layer.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OutputLayer {
    /// Keep it when the class count matches (the single network's fine-tuning).
    FromCheckpoint,
    /// A freshly initialised one (seeded by the training seed): the diversity of an
    /// ensemble's members, as the T-RO members get from their fresh 20-to-K layer.
    Fresh,
}

/// Copies every tensor of `file` into `net` by name, checking shapes; `skip_output` leaves the
/// output layer as initialised.
fn copy_into(
    net: &mut ErfNet,
    file: &CheckpointFile,
    path: &Path,
    skip_output: bool,
) -> Result<()> {
    let st = file.tensors(path)?;
    let mut vars = net.var_store().variables();
    for name in st.names() {
        if !vars.contains_key(name) {
            return Err(SegError::checkpoint(
                path,
                format!("unexpected tensor '{name}' (not in the ERFNet state_dict)"),
            ));
        }
    }
    tch::no_grad(|| {
        for (name, var) in &mut vars {
            if skip_output && name.starts_with(OUTPUT_LAYER) {
                continue;
            }
            let view = st.tensor(name).map_err(|_| SegError::MissingTensor {
                path: path.to_owned(),
                name: name.clone(),
            })?;
            let src = to_tensor(&view, path, name)?;
            if src.size() != var.size() {
                return Err(SegError::Shape {
                    what: format!("tensor '{name}' in {}", path.display()),
                    expected: var.size(),
                    actual: src.size(),
                });
            }
            // copy_ keeps the variable's (possibly channels-last) strides.
            var.f_copy_(&src.f_to_device(var.device())?)?;
        }
        Ok(())
    })
}

fn to_tensor(view: &TensorView<'_>, path: &Path, name: &str) -> Result<Tensor> {
    let shape: Vec<i64> = view.shape().iter().map(|&d| d as i64).collect();
    let data = view.data();
    let t = match view.dtype() {
        Dtype::F32 => {
            let values: Vec<f32> = data
                .chunks_exact(4)
                .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
                .collect();
            // Every command that loads a checkpoint refuses broken weights here, before a
            // NaN can reach a prediction, a map or a metric.
            if let Some(bad) = values.iter().find(|v| !v.is_finite()) {
                return Err(SegError::checkpoint(
                    path,
                    format!("tensor '{name}' holds {bad} values: the weights are broken"),
                ));
            }
            Tensor::f_from_slice(&values)?
        }
        Dtype::I64 => Tensor::f_from_slice(
            &data
                .chunks_exact(8)
                .map(|b| i64::from_le_bytes(b.try_into().expect("chunks of 8")))
                .collect::<Vec<_>>(),
        )?
        .f_to_kind(Kind::Float)?,
        other => {
            return Err(SegError::checkpoint(
                path,
                format!(
                    "tensor '{name}' has dtype {other:?}; expected F32 (or I64 for {BATCH_COUNTER})"
                ),
            ));
        }
    };
    Ok(t.f_reshape(shape)?)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::net::{FLOAT, Mode, tiny};

    /// A checkpoint with a NaN or infinite weight is refused on loading, naming the tensor.
    #[test]
    fn non_finite_weights_are_refused_on_loading() {
        let _torch = crate::torch_test_lock();
        let dir = tempfile::tempdir().unwrap();
        let net = ErfNet::new(tiny(4), &Backend::cpu()).unwrap();
        let name = "decoder.output_conv.bias";
        for bad in [f64::NAN, f64::INFINITY] {
            tch::no_grad(|| {
                let _ = net.var_store().variables()[name].shallow_clone().fill_(bad);
            });
            let path = dir.path().join("broken.safetensors");
            save_checkpoint(&net, &path).unwrap();
            let err = load_checkpoint(&path, &Backend::cpu())
                .unwrap_err()
                .to_string();
            assert!(err.contains(name) && err.contains("broken"), "{err}");
        }
    }

    /// The metadata map's random order no longer shows in the file.
    #[test]
    fn identical_weights_give_identical_files() {
        let _torch = crate::torch_test_lock();
        tch::manual_seed(7);
        let dir = tempfile::tempdir().unwrap();
        let net = ErfNet::new(tiny(4), &Backend::cpu()).unwrap();
        let files: Vec<Vec<u8>> = (0..8)
            .map(|i| {
                let path = dir.path().join(format!("net{i}.safetensors"));
                save_checkpoint(&net, &path).unwrap();
                std::fs::read(&path).unwrap()
            })
            .collect();
        assert!(files.windows(2).all(|w| w[0] == w[1]));
        let (_, meta) = SafeTensors::read_metadata(&files[0]).unwrap();
        let keys: Vec<_> = meta.metadata().as_ref().unwrap().keys().cloned().collect();
        assert_eq!(keys.len(), 2);
        let loaded = load_checkpoint(&dir.path().join("net0.safetensors"), &Backend::cpu());
        assert!(loaded.is_ok(), "the rewritten header still loads");
    }

    #[test]
    fn round_trip_keeps_outputs_and_buffers() {
        let _torch = crate::torch_test_lock();
        tch::manual_seed(7);
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("net.safetensors");
        let net = ErfNet::new(tiny(4), &Backend::cpu()).unwrap();
        let x = Tensor::rand([2, 3, 16, 16], (FLOAT, Device::Cpu));
        let _ = net.forward(&x, Mode::Train).unwrap(); // move BN statistics off their init
        save_checkpoint(&net, &path).unwrap();
        assert_eq!(read_architecture(&path).unwrap(), tiny(4));
        let back = load_checkpoint(&path, &Backend::nchw_cpu()).unwrap();
        let (a, b) = tch::no_grad(|| {
            (
                net.forward(&x, Mode::Eval).unwrap(),
                back.forward(&x, Mode::Eval).unwrap(),
            )
        });
        assert!(a.allclose(&b, 1e-5, 1e-6, false));
        let counter = "encoder.layers.3.bn1.num_batches_tracked";
        assert_eq!(back.var_store().variables()[counter].double_value(&[]), 1.0);
        let st_bytes = std::fs::read(&path).unwrap();
        let st = SafeTensors::deserialize(&st_bytes).unwrap();
        assert_eq!(st.tensor(counter).unwrap().dtype(), Dtype::I64);
    }

    #[test]
    fn finetuning_replaces_only_the_output_layer_when_classes_differ() {
        let _torch = crate::torch_test_lock();
        tch::manual_seed(8);
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("pre.safetensors");
        let pre = ErfNet::new(tiny(5), &Backend::nchw_cpu()).unwrap();
        save_checkpoint(&pre, &path).unwrap();
        let keep = OutputLayer::FromCheckpoint;
        let fine = load_for_finetuning(&path, tiny(3), &Backend::nchw_cpu(), keep).unwrap();
        let (p, f) = (pre.var_store().variables(), fine.var_store().variables());
        let w = "decoder.layers.5.conv1x3_2.weight";
        assert!(p[w].allclose(&f[w], 0.0, 0.0, false));
        assert_eq!(f["decoder.output_conv.weight"].size(), [4, 3, 2, 2]);
        // Same class count: everything is copied.
        let same = load_for_finetuning(&path, tiny(5), &Backend::nchw_cpu(), keep).unwrap();
        let b = "decoder.output_conv.bias";
        assert!(p[b].allclose(&same.var_store().variables()[b], 0.0, 0.0, false));
        // An ensemble member asks for a fresh output layer whatever the class count.
        let fresh =
            load_for_finetuning(&path, tiny(5), &Backend::nchw_cpu(), OutputLayer::Fresh).unwrap();
        let fv = fresh.var_store().variables();
        let o = "decoder.output_conv.weight";
        assert!(!p[o].allclose(&fv[o], 0.0, 0.0, false));
        assert!(p[w].allclose(&fv[w], 0.0, 0.0, false));
        let wide = Architecture {
            width_multiplier: 0.5,
            ..tiny(5)
        };
        assert!(load_for_finetuning(&path, wide, &Backend::nchw_cpu(), keep).is_err());
    }

    #[test]
    fn bad_files_are_typed_errors() {
        let _torch = crate::torch_test_lock();
        let dir = tempfile::tempdir().unwrap();
        let missing = dir.path().join("nope.safetensors");
        assert!(matches!(
            load_checkpoint(&missing, &Backend::nchw_cpu()),
            Err(SegError::Io { .. })
        ));
        let garbage = dir.path().join("garbage.safetensors");
        std::fs::write(&garbage, b"not a safetensors file").unwrap();
        assert!(matches!(
            load_checkpoint(&garbage, &Backend::nchw_cpu()),
            Err(SegError::Checkpoint { .. })
        ));
        // A file lacking one tensor names it.
        let net = ErfNet::new(tiny(3), &Backend::nchw_cpu()).unwrap();
        let full = dir.path().join("full.safetensors");
        save_checkpoint(&net, &full).unwrap();
        let bytes = std::fs::read(&full).unwrap();
        let st = SafeTensors::deserialize(&bytes).unwrap();
        let (_, meta) = SafeTensors::read_metadata(&bytes).unwrap();
        let kept: Vec<_> = st
            .tensors()
            .into_iter()
            .filter(|(n, _)| n != "decoder.output_conv.bias")
            .collect();
        let partial = dir.path().join("partial.safetensors");
        std::fs::write(
            &partial,
            safetensors::serialize(kept, meta.metadata().clone()).unwrap(),
        )
        .unwrap();
        match load_checkpoint(&partial, &Backend::nchw_cpu()) {
            Err(SegError::MissingTensor { name, .. }) => {
                assert_eq!(name, "decoder.output_conv.bias")
            }
            other => panic!("expected MissingTensor, got {other:?}"),
        }
    }
}
