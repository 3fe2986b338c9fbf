//! The network on a GPU against the same network on the CPU. Each test runs when libtorch
//! sees a CUDA device (the full install of `scripts/torch-env.sh` on a machine with an
//! NVIDIA driver) and otherwise returns at once, printing that it skipped.
//!
//! Tolerances: libtorch lets cuDNN convolutions use TF32 on Ampere and later GPUs (10-bit
//! mantissa), and its kernels sum in other orders than oneDNN's, so f32 outputs differ from
//! the CPU's in the third decimal; bf16 autocast (8-bit mantissa) differs more.
#![cfg(test)]

use image::{GrayImage, RgbImage};
use ipp_core::Segmenter;
use ipp_seg::{
    Architecture, Backend, BayesianSegmenter, Device, DropoutVariant, ErfNet, Mode, TrainingConfig,
    load_checkpoint, pretrain, save_checkpoint,
};
use tch::{Kind, Tensor};

/// The GPU backend, or `None` (after saying so) when there is no GPU.
fn gpu(test: &str) -> Option<Backend> {
    if ipp_seg::cuda::is_available() {
        Some(Backend {
            device: Device::Cuda(0),
            ..Backend::cpu()
        })
    } else {
        eprintln!("{test}: skipped, libtorch sees no CUDA device (CPU install or no GPU)");
        None
    }
}

fn arch(num_classes: usize) -> Architecture {
    Architecture {
        num_classes,
        width_multiplier: 0.25,
        dropout_prob: 0.2,
        epistemic_version: DropoutVariant::All,
    }
}

/// The same weights on the CPU and on `gpu`, through a checkpoint file.
fn twins(gpu: &Backend, dir: &tempfile::TempDir) -> (ErfNet, ErfNet) {
    tch::manual_seed(3);
    let cpu = ErfNet::new(arch(5), &Backend::cpu()).unwrap();
    let path = dir.path().join("twin.safetensors");
    save_checkpoint(&cpu, &path).unwrap();
    let on_gpu = load_checkpoint(&path, gpu).unwrap();
    assert_eq!(on_gpu.device(), Device::Cuda(0));
    (cpu, on_gpu)
}

/// Softmax of the eval-mode logits of `x`, on the CPU.
fn eval_probabilities(net: &ErfNet, x: &Tensor) -> Tensor {
    let x = x.to_device(net.device());
    tch::no_grad(|| net.forward(&x, Mode::Eval))
        .unwrap()
        .softmax(1, Kind::Float)
        .to_device(Device::Cpu)
}

/// Asserts that `net`'s eval probabilities of `x` lie within `max_diff` of `reference`
/// and agree with it on the arg-max class of more than `min_agree` of the pixels.
fn assert_close(
    what: &str,
    reference: &Tensor,
    net: &ErfNet,
    x: &Tensor,
    max_diff: f64,
    min_agree: f64,
) {
    let probabilities = eval_probabilities(net, x);
    let diff = (reference - &probabilities).abs().max().double_value(&[]);
    let agree = reference
        .argmax(1, false)
        .eq_tensor(&probabilities.argmax(1, false))
        .to_kind(Kind::Float)
        .mean(Kind::Float)
        .double_value(&[]);
    eprintln!("{what}: max |dp| {diff:.2e}, arg-max agreement {agree:.4}");
    assert!(diff < max_diff, "{what}: max |dp| {diff}");
    assert!(agree > min_agree, "{what}: arg-max agreement {agree}");
}

#[test]
fn gpu_forward_matches_the_cpu() {
    let Some(gpu) = gpu("gpu_forward_matches_the_cpu") else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let (cpu, on_gpu) = twins(&gpu, &dir);
    let x = Tensor::rand([2, 3, 64, 48], (Kind::Float, Device::Cpu));
    let reference = eval_probabilities(&cpu, &x);
    assert_close("f32 GPU vs CPU", &reference, &on_gpu, &x, 1e-2, 0.99);
    let bf16 = load_checkpoint(
        &dir.path().join("twin.safetensors"),
        &Backend { bf16: true, ..gpu },
    )
    .unwrap();
    assert_close("bf16 GPU vs f32 CPU", &reference, &bf16, &x, 5e-2, 0.95);
}

#[test]
fn gpu_mc_dropout_is_seeded_normalised_and_bounded() {
    let Some(gpu) = gpu("gpu_mc_dropout_is_seeded_normalised_and_bounded") else {
        return;
    };
    tch::manual_seed(5);
    let net = ErfNet::new(arch(5), &gpu).unwrap();
    let mut seg = BayesianSegmenter::new(net, 8, 3).unwrap();
    let image = RgbImage::from_fn(40, 32, |x, y| {
        image::Rgb([(x * 6) as u8, (y * 8) as u8, 90])
    });
    seg.reseed(9);
    let a = seg.segment(&image).unwrap();
    assert_eq!(a.probabilities.dim(), (5, 32, 40));
    for s in a.probabilities.sum_axis(ndarray::Axis(0)) {
        assert!((s - 1.0).abs() < 1e-4, "probabilities sum to {s}");
    }
    let ln_k = 5f32.ln() + 1e-4;
    assert!(a.uncertainty.iter().all(|&u| (0.0..=ln_k).contains(&u)));
    assert!(
        a.uncertainty.iter().any(|&u| u > 0.0),
        "dropout samples differ"
    );
    // Same seed, same dropout masks; some cuDNN kernels (the transposed convolutions) may
    // sum in another order from call to call, hence a tolerance.
    let max_diff = |b: &ipp_core::Prediction| {
        let p = (&a.probabilities - &b.probabilities).mapv(f32::abs);
        let u = (&a.uncertainty - &b.uncertainty).mapv(f32::abs);
        p.iter().chain(u.iter()).fold(0f32, |m, &d| m.max(d))
    };
    seg.reseed(9);
    let again = max_diff(&seg.segment(&image).unwrap());
    seg.reseed(10);
    let other = max_diff(&seg.segment(&image).unwrap());
    eprintln!("MC on the GPU: same seed max |d| {again:.2e}, another seed {other:.2e}");
    assert!(again < 1e-5, "same seed: max |d| {again}");
    assert!(
        other > 1e-4,
        "another seed draws other masks: max |d| {other}"
    );
}

/// 32 x 32 px: left of `split` dark class 1, the rest bright class 2, top row ignored.
fn toy_pair(split: u32) -> (RgbImage, GrayImage) {
    let img = RgbImage::from_fn(32, 32, |x, _| {
        if x < split {
            image::Rgb([20, 30, 40])
        } else {
            image::Rgb([230, 220, 210])
        }
    });
    let label = GrayImage::from_fn(32, 32, |x, y| {
        image::Luma([match (y, x < split) {
            (0, _) => 0,
            (_, true) => 1,
            _ => 2,
        }])
    });
    (img, label)
}

#[test]
fn gpu_training_learns_and_its_checkpoint_runs_on_the_cpu() {
    let Some(gpu) = gpu("gpu_training_learns_and_its_checkpoint_runs_on_the_cpu") else {
        return;
    };
    let pairs: Vec<_> = (0..6).map(|i| toy_pair(8 + (i % 3) * 8)).collect();
    let cfg = TrainingConfig {
        lr: 1e-2,
        batch_size: 2,
        max_epoch: 30,
        patience: 30,
        progress: false,
        ..TrainingConfig::default()
    };
    for bf16 in [false, true] {
        let backend = Backend { bf16, ..gpu };
        let (net, report) = pretrain(arch(3), &backend, &pairs, &pairs[..3], &cfg).unwrap();
        eprintln!(
            "bf16 {bf16}: best validation mIoU {:.3} at epoch {}",
            report.best_val_miou, report.best_epoch
        );
        assert!(
            report.best_val_miou > 0.8,
            "toy task not learnt: {report:?}"
        );
        assert!(report.epochs.last().unwrap().train_loss < report.epochs[0].train_loss);

        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("trained.safetensors");
        save_checkpoint(&net, &path).unwrap();
        let on_cpu = load_checkpoint(&path, &Backend::cpu()).unwrap();
        let x = Tensor::rand([1, 3, 32, 32], (Kind::Float, Device::Cpu));
        let what = format!("bf16 {bf16}: trained on the GPU, run on the CPU");
        assert_close(
            &what,
            &eval_probabilities(&net, &x),
            &on_cpu,
            &x,
            f64::INFINITY,
            0.95,
        );
    }
}
