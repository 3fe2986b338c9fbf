//! Bayesian ERFNet (GELU, BatchNorm eps 1e-3, Dropout2d in the non-bottleneck blocks) with
//! the reference's PyTorch module tree, so the
//! variable names of the [`VarStore`] are the PyTorch `state_dict` keys.

use crate::activation::gelu;
use crate::precision::maybe_bf16;
use crate::{Architecture, Backend, Result, SegError};
use tch::nn::{Init, Path, VarStore};
use tch::{Device, Kind, Tensor};

/// How a forward pass treats BatchNorm and dropout.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    /// BatchNorm uses and updates batch statistics; dropout samples.
    Train,
    /// BatchNorm uses running statistics; dropout off (the deterministic, "non-Bayesian" pass).
    Eval,
    /// MC dropout: BatchNorm uses running statistics, dropout samples (the reference flips some
    /// BatchNorm layers to train mode here: a bug we do not copy).
    McDropout,
}

impl Mode {
    fn batch_stats(self) -> bool {
        self == Self::Train
    }

    fn sample_dropout(self) -> bool {
        self != Self::Eval
    }
}

/// Convolution or transposed convolution with bias, initialised like PyTorch's default
/// (`U(-1/sqrt(fan_in), 1/sqrt(fan_in))` for weight and bias).
#[derive(Debug)]
struct Conv {
    weight: Tensor,
    bias: Tensor,
    stride: [i64; 2],
    padding: [i64; 2],
    dilation: [i64; 2],
    /// `Some(output_padding)` for a transposed convolution.
    transposed: Option<[i64; 2]>,
}

impl Conv {
    fn new(p: &Path, cin: i64, cout: i64, kernel: [i64; 2]) -> Self {
        let fan_in = (cin * kernel[0] * kernel[1]) as f64;
        Self::with_shape(p, [cout, cin, kernel[0], kernel[1]], fan_in, cout)
    }

    fn transposed(
        p: &Path,
        cin: i64,
        cout: i64,
        k: i64,
        stride: i64,
        pad: i64,
        out_pad: i64,
    ) -> Self {
        // PyTorch stores transposed weights as (in, out, k, k) and takes fan_in from dim 1.
        let mut conv = Self::with_shape(p, [cin, cout, k, k], (cout * k * k) as f64, cout);
        conv.stride = [stride; 2];
        conv.padding = [pad; 2];
        conv.transposed = Some([out_pad; 2]);
        conv
    }

    fn with_shape(p: &Path, shape: [i64; 4], fan_in: f64, cout: i64) -> Self {
        let bound = 1.0 / fan_in.sqrt();
        let init = Init::Uniform {
            lo: -bound,
            up: bound,
        };
        Self {
            weight: p.var("weight", &shape, init),
            bias: p.var("bias", &[cout], init),
            stride: [1, 1],
            padding: [0, 0],
            dilation: [1, 1],
            transposed: None,
        }
    }

    fn stride(mut self, s: i64) -> Self {
        self.stride = [s, s];
        self
    }

    fn padding(mut self, padding: [i64; 2]) -> Self {
        self.padding = padding;
        self
    }

    fn dilation(mut self, dilation: [i64; 2]) -> Self {
        self.dilation = dilation;
        self
    }

    /// Multiply-adds x 2 of one image's pass through this layer at input size `hw`, and the
    /// output size: a convolution does `weight.numel()` multiply-adds per output pixel, a
    /// transposed one per input pixel.
    fn flops(&self, [h, w]: [i64; 2]) -> (f64, [i64; 2]) {
        let size = self.weight.size();
        let (kernel, weights) = ([size[2], size[3]], size.iter().product::<i64>());
        let out = |i: usize, input: i64| match self.transposed {
            None => {
                (input + 2 * self.padding[i] - self.dilation[i] * (kernel[i] - 1) - 1)
                    / self.stride[i]
                    + 1
            }
            Some(out_pad) => {
                (input - 1) * self.stride[i] - 2 * self.padding[i]
                    + self.dilation[i] * (kernel[i] - 1)
                    + out_pad[i]
                    + 1
            }
        };
        let out_hw = [out(0, h), out(1, w)];
        let pixels = match self.transposed {
            None => out_hw[0] * out_hw[1],
            Some(_) => h * w,
        };
        (2.0 * (weights * pixels) as f64, out_hw)
    }

    fn forward(&self, x: &Tensor) -> Result<Tensor> {
        Ok(match self.transposed {
            None => x.f_conv2d(
                &self.weight,
                Some(&self.bias),
                self.stride,
                self.padding,
                self.dilation,
                1,
            )?,
            Some(out_pad) => x.f_conv_transpose2d(
                &self.weight,
                Some(&self.bias),
                self.stride,
                self.padding,
                out_pad,
                1,
                self.dilation,
            )?,
        })
    }
}

/// BatchNorm2d, eps 1e-3, momentum 0.1, with PyTorch's buffers (incl. `num_batches_tracked`,
/// kept as a float variable here and written as int64 to checkpoints).
#[derive(Debug)]
struct BatchNorm {
    weight: Tensor,
    bias: Tensor,
    running_mean: Tensor,
    running_var: Tensor,
    num_batches_tracked: Tensor,
}

impl BatchNorm {
    const EPS: f64 = 1e-3;
    const MOMENTUM: f64 = 0.1;

    fn new(p: &Path, c: i64) -> Self {
        Self {
            weight: p.var("weight", &[c], Init::Const(1.0)),
            bias: p.var("bias", &[c], Init::Const(0.0)),
            running_mean: p.zeros_no_train("running_mean", &[c]),
            running_var: p.ones_no_train("running_var", &[c]),
            num_batches_tracked: p.zeros_no_train("num_batches_tracked", &[]),
        }
    }

    fn forward(&self, x: &Tensor, mode: Mode) -> Result<Tensor> {
        let train = mode.batch_stats();
        if train {
            let _ = tch::no_grad(|| self.num_batches_tracked.shallow_clone().f_add_scalar_(1.0))?;
        }
        Ok(x.f_batch_norm(
            Some(&self.weight),
            Some(&self.bias),
            Some(&self.running_mean),
            Some(&self.running_var),
            train,
            Self::MOMENTUM,
            Self::EPS,
            false,
        )?)
    }
}

/// Channel-wise dropout (Dropout2d) that samples whenever `mode` says so, independently of
/// BatchNorm's mode.
fn dropout2d(x: Tensor, p: f64, mode: Mode) -> Result<Tensor> {
    if p > 0.0 && mode.sample_dropout() {
        Ok(x.f_feature_dropout(p, true)?)
    } else {
        Ok(x)
    }
}

/// `concat[conv3x3 stride 2 (out-in ch), maxpool 2x2] -> BN -> GELU`.
#[derive(Debug)]
struct Downsampler {
    conv: Conv,
    bn: BatchNorm,
}

impl Downsampler {
    fn new(p: &Path, cin: i64, cout: i64) -> Self {
        Self {
            conv: Conv::new(&(p / "conv"), cin, cout - cin, [3, 3])
                .stride(2)
                .padding([1, 1]),
            bn: BatchNorm::new(&(p / "bn"), cout),
        }
    }

    fn forward(&self, x: &Tensor, mode: Mode) -> Result<Tensor> {
        let pooled = x.f_max_pool2d([2, 2], [2, 2], [0, 0], [1, 1], false)?;
        let y = Tensor::f_cat(&[self.conv.forward(x)?, pooled], 1)?;
        gelu(&self.bn.forward(&y, mode)?)
    }
}

/// `convT 3x3 stride 2 -> BN -> GELU`.
#[derive(Debug)]
struct Upsampler {
    conv: Conv,
    bn: BatchNorm,
}

impl Upsampler {
    fn new(p: &Path, cin: i64, cout: i64) -> Self {
        Self {
            conv: Conv::transposed(&(p / "conv"), cin, cout, 3, 2, 1, 1),
            bn: BatchNorm::new(&(p / "bn"), cout),
        }
    }

    fn forward(&self, x: &Tensor, mode: Mode) -> Result<Tensor> {
        gelu(&self.bn.forward(&self.conv.forward(x)?, mode)?)
    }
}

/// ERFNet's factorised residual block `non_bottleneck_1d(C, p, d)`.
#[derive(Debug)]
struct NonBottleneck1d {
    conv3x1_1: Conv,
    conv1x3_1: Conv,
    bn1: BatchNorm,
    conv3x1_2: Conv,
    conv1x3_2: Conv,
    bn2: BatchNorm,
    dropout_prob: f64,
}

impl NonBottleneck1d {
    fn new(p: &Path, c: i64, dropout_prob: f64, d: i64) -> Self {
        Self {
            conv3x1_1: Conv::new(&(p / "conv3x1_1"), c, c, [3, 1]).padding([1, 0]),
            conv1x3_1: Conv::new(&(p / "conv1x3_1"), c, c, [1, 3]).padding([0, 1]),
            bn1: BatchNorm::new(&(p / "bn1"), c),
            conv3x1_2: Conv::new(&(p / "conv3x1_2"), c, c, [3, 1])
                .padding([d, 0])
                .dilation([d, 1]),
            conv1x3_2: Conv::new(&(p / "conv1x3_2"), c, c, [1, 3])
                .padding([0, d])
                .dilation([1, d]),
            bn2: BatchNorm::new(&(p / "bn2"), c),
            dropout_prob,
        }
    }

    fn forward(&self, x: &Tensor, mode: Mode) -> Result<Tensor> {
        let y = gelu(&self.conv3x1_1.forward(x)?)?;
        let y = gelu(&self.bn1.forward(&self.conv1x3_1.forward(&y)?, mode)?)?;
        let y = gelu(&self.conv3x1_2.forward(&y)?)?;
        let y = self.bn2.forward(&self.conv1x3_2.forward(&y)?, mode)?;
        let y = dropout2d(y, self.dropout_prob, mode)?;
        gelu(&y.f_add(x)?)
    }
}

#[derive(Debug)]
enum Layer {
    Down(Downsampler),
    Up(Upsampler),
    Block(Box<NonBottleneck1d>),
}

impl Layer {
    /// The convolutions' FLOPs of one image at input size `hw`, and the output size.
    fn flops(&self, hw: [i64; 2]) -> (f64, [i64; 2]) {
        match self {
            Self::Down(l) => l.conv.flops(hw),
            Self::Up(l) => l.conv.flops(hw),
            Self::Block(l) => {
                let convs = [&l.conv3x1_1, &l.conv1x3_1, &l.conv3x1_2, &l.conv1x3_2];
                convs.iter().fold((0.0, hw), |(total, hw), conv| {
                    let (flops, out) = conv.flops(hw);
                    (total + flops, out)
                })
            }
        }
    }

    fn forward(&self, x: &Tensor, mode: Mode) -> Result<Tensor> {
        match self {
            Self::Down(l) => l.forward(x, mode),
            Self::Up(l) => l.forward(x, mode),
            Self::Block(l) => l.forward(x, mode),
        }
    }
}

/// The Bayesian ERFNet. Its [`VarStore`] holds every parameter and buffer under the
/// reference's `state_dict` name (`encoder.initial_block.conv.weight`, ...,
/// `decoder.output_conv.bias`).
#[derive(Debug)]
pub struct ErfNet {
    vs: VarStore,
    arch: Architecture,
    initial_block: Downsampler,
    encoder: Vec<Layer>,
    decoder: Vec<Layer>,
    output_conv: Conv,
    channels_last: bool,
    bf16: bool,
}

/// Prefix of the output layer's tensors: the part fine-tuning replaces when K changes.
pub(crate) const OUTPUT_LAYER: &str = "decoder.output_conv.";

impl ErfNet {
    /// A freshly initialised network (PyTorch's default init) on `backend`'s device.
    pub fn new(arch: Architecture, backend: &Backend) -> Result<Self> {
        arch.validate()?;
        let vs = VarStore::new(backend.device);
        let [c1, c2, c3] = arch.channels();
        let [p1, p2, p3, q1, q2, q3] = arch.epistemic_version.probabilities(arch.dropout_prob);
        let root = vs.root();
        let enc = &root / "encoder";
        let dec = &root / "decoder";
        let block = |parent: &Path, i: usize, c: i64, p: f64, d: i64| {
            Layer::Block(Box::new(NonBottleneck1d::new(
                &(parent / "layers" / i),
                c,
                p,
                d,
            )))
        };
        let down = |i: usize, cin: i64, cout: i64| {
            Layer::Down(Downsampler::new(&(&enc / "layers" / i), cin, cout))
        };
        let mut encoder = vec![down(0, c1, c2)];
        for i in 1..=5 {
            encoder.push(block(&enc, i, c2, p1, 1));
        }
        encoder.push(down(6, c2, c3));
        for (group, p) in [p2, p3].into_iter().enumerate() {
            for (j, d) in [2, 4, 8, 16].into_iter().enumerate() {
                encoder.push(block(&enc, 7 + 4 * group + j, c3, p, d));
            }
        }
        let up = |i: usize, cin: i64, cout: i64| {
            Layer::Up(Upsampler::new(&(&dec / "layers" / i), cin, cout))
        };
        let decoder = vec![
            up(0, c3, c2),
            block(&dec, 1, c2, q1, 1),
            block(&dec, 2, c2, q1, 1),
            up(3, c2, c1),
            block(&dec, 4, c1, q2, 1),
            block(&dec, 5, c1, q3, 1),
        ];
        let output_conv = Conv::transposed(
            &(&dec / "output_conv"),
            c1,
            arch.num_classes as i64,
            2,
            2,
            0,
            0,
        );
        let net = Self {
            initial_block: Downsampler::new(&(&enc / "initial_block"), 3, c1),
            vs,
            arch,
            encoder,
            decoder,
            output_conv,
            channels_last: backend.channels_last,
            bf16: backend.bf16,
        };
        if net.channels_last {
            net.to_channels_last()?;
        }
        Ok(net)
    }

    /// Restrides every 4-d variable to NHWC in place (values unchanged).
    fn to_channels_last(&self) -> Result<()> {
        tch::no_grad(|| -> Result<()> {
            for mut t in self.vs.trainable_variables() {
                if t.dim() == 4 {
                    let nhwc = nhwc(&t)?;
                    t.f_set_data(&nhwc)?;
                }
            }
            Ok(())
        })
    }

    /// Classes, dropout variant and probability, width: what a checkpoint records.
    #[must_use]
    pub fn architecture(&self) -> &Architecture {
        &self.arch
    }

    /// Output classes `K`.
    #[must_use]
    pub fn num_classes(&self) -> usize {
        self.arch.num_classes
    }

    /// Where the weights live.
    #[must_use]
    pub fn device(&self) -> Device {
        self.vs.device()
    }

    /// Whether convolutions run on NHWC tensors.
    #[must_use]
    pub fn channels_last(&self) -> bool {
        self.channels_last
    }

    /// Device, layout and precision, as the network was built.
    #[must_use]
    pub fn backend(&self) -> Backend {
        Backend {
            device: self.device(),
            channels_last: self.channels_last,
            bf16: self.bf16,
        }
    }

    /// Parameters and buffers by `state_dict` name.
    #[must_use]
    pub fn var_store(&self) -> &VarStore {
        &self.vs
    }

    #[cfg(test)]
    pub(crate) fn var_store_mut(&mut self) -> &mut VarStore {
        &mut self.vs
    }

    /// Number of trainable scalars (2,063,411 for K = 7 at width 1).
    #[must_use]
    pub fn num_parameters(&self) -> i64 {
        self.vs
            .trainable_variables()
            .iter()
            .map(Tensor::numel)
            .sum::<usize>() as i64
    }

    /// Floating-point operations of the convolutions in one forward pass of one
    /// `height x width` image (2 per multiply-add; BatchNorm, GELU and the other
    /// element-wise work are not counted). A training step's backward pass computes the
    /// input and the weight gradients of every convolution, about twice this again.
    #[must_use]
    pub fn forward_flops(&self, height: i64, width: i64) -> f64 {
        let (initial, hw) = self.initial_block.conv.flops([height, width]);
        let (body, hw) =
            self.encoder
                .iter()
                .chain(&self.decoder)
                .fold((initial, hw), |(total, hw), layer| {
                    let (flops, out) = layer.flops(hw);
                    (total + flops, out)
                });
        body + self.output_conv.flops(hw).0
    }

    /// Checks an `N x 3 x H x W` input: H and W divisible by 8.
    pub fn check_input(&self, x: &Tensor) -> Result<()> {
        let size = x.size();
        if size.len() != 4 || size[1] != 3 {
            return Err(SegError::Shape {
                what: "network input (N x 3 x H x W)".into(),
                expected: vec![-1, 3, -1, -1],
                actual: size,
            });
        }
        let (h, w) = (size[2] as usize, size[3] as usize);
        if h % 8 != 0 || w % 8 != 0 || h == 0 || w == 0 {
            return Err(SegError::InputSize {
                height: h,
                width: w,
            });
        }
        Ok(())
    }

    /// f32 logits `N x K x H x W` for images `N x 3 x H x W` scaled to [0, 1]; with bf16 the
    /// layers run under autocast and only the logits are cast back, so softmax and the loss
    /// are f32.
    pub fn forward(&self, x: &Tensor, mode: Mode) -> Result<Tensor> {
        Ok(self.forward_parts(x, mode, false)?.0)
    }

    /// [`ErfNet::forward`] that also returns the encoder's output, `N x C x H/8 x W/8` f32
    /// (C = 128 at full width): the per-cell features novelty acquisition compares.
    pub fn forward_with_features(&self, x: &Tensor, mode: Mode) -> Result<(Tensor, Tensor)> {
        let (logits, features) = self.forward_parts(x, mode, true)?;
        Ok((logits, features.expect("requested")))
    }

    fn forward_parts(
        &self,
        x: &Tensor,
        mode: Mode,
        keep_features: bool,
    ) -> Result<(Tensor, Option<Tensor>)> {
        self.check_input(x)?;
        let x = if self.channels_last {
            nhwc(x)?
        } else {
            x.shallow_clone()
        };
        let (logits, features) = maybe_bf16(self.bf16, self.device(), || {
            let mut y = self.initial_block.forward(&x, mode)?;
            for layer in &self.encoder {
                y = layer.forward(&y, mode)?;
            }
            let features = keep_features.then(|| y.shallow_clone());
            for layer in &self.decoder {
                y = layer.forward(&y, mode)?;
            }
            Ok((self.output_conv.forward(&y)?, features))
        })?;
        let features = features.map(|f| f.f_to_kind(Kind::Float)).transpose()?;
        Ok((logits.f_to_kind(Kind::Float)?, features))
    }
}

/// The same tensor in channels-last strides (tch 0.26 has no memory-format setter; this
/// permute/contiguous/permute round trip is what `.to(memory_format=channels_last)` does).
fn nhwc(x: &Tensor) -> Result<Tensor> {
    Ok(x.f_permute([0, 2, 3, 1])?
        .f_contiguous()?
        .f_permute([0, 3, 1, 2])?)
}

/// Float kind of every variable and input.
#[cfg(test)]
pub(crate) const FLOAT: tch::Kind = tch::Kind::Float;

/// A quarter-width architecture with `k` classes, for fast tests.
#[cfg(test)]
pub(crate) fn tiny(k: usize) -> Architecture {
    Architecture {
        num_classes: k,
        width_multiplier: 0.25,
        ..Architecture::default()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::DropoutVariant;

    #[test]
    fn forward_flops_add_up_the_layer_shapes() {
        let _torch = crate::torch_test_lock();
        let net = ErfNet::new(Architecture::default(), &Backend::nchw_cpu()).unwrap();
        // By hand at 128 x 128, full width: the initial 3x3 stride-2 conv (13 filters of
        // 3 x 3 x 3 at 64 x 64), the first downsampler (48 filters of 16 x 3 x 3 at 32 x 32),
        // and 5 blocks of four 64-channel 3-tap convs at 32 x 32 ...
        let initial = 2.0 * (13 * 3 * 9 * 64 * 64) as f64;
        let down1 = 2.0 * (48 * 16 * 9 * 32 * 32) as f64;
        let blocks1 = 5.0 * 4.0 * 2.0 * (64 * 64 * 3 * 32 * 32) as f64;
        let down2 = 2.0 * (64 * 64 * 9 * 16 * 16) as f64;
        let blocks2 = 8.0 * 4.0 * 2.0 * (128 * 128 * 3 * 16 * 16) as f64;
        // ... the decoder's transposed convs per input pixel, its blocks and the output.
        let up1 = 2.0 * (128 * 64 * 9 * 16 * 16) as f64;
        let blocks3 = 2.0 * 4.0 * 2.0 * (64 * 64 * 3 * 32 * 32) as f64;
        let up2 = 2.0 * (64 * 16 * 9 * 32 * 32) as f64;
        let blocks4 = 2.0 * 4.0 * 2.0 * (16 * 16 * 3 * 64 * 64) as f64;
        let output = 2.0 * (16 * 7 * 4 * 64 * 64) as f64;
        let expected =
            initial + down1 + blocks1 + down2 + blocks2 + up1 + blocks3 + up2 + blocks4 + output;
        assert_eq!(net.forward_flops(128, 128), expected);
        // Linear in the pixels.
        assert_eq!(net.forward_flops(256, 128), 2.0 * expected);
    }

    #[test]
    fn paper_parameter_count_and_names() {
        let _torch = crate::torch_test_lock();
        let net = ErfNet::new(Architecture::default(), &Backend::nchw_cpu()).unwrap();
        assert_eq!(net.num_parameters(), 2_063_411);
        let names = net.var_store().variables();
        for name in [
            "encoder.initial_block.conv.weight",
            "encoder.initial_block.bn.running_mean",
            "encoder.initial_block.bn.num_batches_tracked",
            "encoder.layers.0.conv.weight",
            "encoder.layers.1.conv3x1_1.weight",
            "encoder.layers.14.bn2.running_var",
            "decoder.layers.0.conv.weight",
            "decoder.layers.5.conv1x3_2.bias",
            "decoder.output_conv.weight",
        ] {
            assert!(names.contains_key(name), "missing {name}");
        }
        assert_eq!(names["decoder.output_conv.weight"].size(), [16, 7, 2, 2]);
        assert_eq!(names["encoder.layers.6.conv.weight"].size(), [64, 64, 3, 3]);
    }

    #[test]
    fn output_shape_and_modes() {
        let _torch = crate::torch_test_lock();
        tch::manual_seed(1);
        let net = ErfNet::new(tiny(5), &Backend::cpu()).unwrap();
        let x = Tensor::rand([2, 3, 16, 24], (FLOAT, Device::Cpu));
        let eval = tch::no_grad(|| net.forward(&x, Mode::Eval)).unwrap();
        assert_eq!(eval.size(), [2, 5, 16, 24]);
        let again = tch::no_grad(|| net.forward(&x, Mode::Eval)).unwrap();
        assert!(
            eval.allclose(&again, 0.0, 0.0, false),
            "eval pass must be deterministic"
        );
        let mc = tch::no_grad(|| net.forward(&x, Mode::McDropout)).unwrap();
        assert!(
            !eval.allclose(&mc, 1e-4, 1e-4, false),
            "MC pass must sample dropout"
        );
        // MC mode leaves BatchNorm statistics alone; train mode updates them.
        let rm = net.var_store().variables()["encoder.initial_block.bn.running_mean"].copy();
        let _ = tch::no_grad(|| net.forward(&x, Mode::McDropout)).unwrap();
        let after_mc = &net.var_store().variables()["encoder.initial_block.bn.running_mean"];
        assert!(rm.allclose(after_mc, 0.0, 0.0, false));
        let _ = net.forward(&x, Mode::Train).unwrap();
        let vars = net.var_store().variables();
        assert!(!rm.allclose(
            &vars["encoder.initial_block.bn.running_mean"],
            0.0,
            0.0,
            false
        ));
        assert_eq!(
            vars["encoder.initial_block.bn.num_batches_tracked"].double_value(&[]),
            1.0
        );
    }

    #[test]
    fn channels_last_matches_nchw() {
        let _torch = crate::torch_test_lock();
        tch::manual_seed(3);
        let a = ErfNet::new(tiny(3), &Backend::nchw_cpu()).unwrap();
        let mut b = ErfNet::new(tiny(3), &Backend::cpu()).unwrap();
        b.var_store_mut().copy(a.var_store()).unwrap();
        let x = Tensor::rand([1, 3, 16, 16], (FLOAT, Device::Cpu));
        let ya = tch::no_grad(|| a.forward(&x, Mode::Eval)).unwrap();
        let yb = tch::no_grad(|| b.forward(&x, Mode::Eval)).unwrap();
        assert!(ya.allclose(&yb, 1e-4, 1e-5, false));
    }

    #[test]
    fn bf16_forward_is_close_to_f32_and_trains_f32_weights() {
        let _torch = crate::torch_test_lock();
        tch::manual_seed(5);
        let a = ErfNet::new(tiny(5), &Backend::cpu()).unwrap();
        let bf16 = Backend {
            bf16: true,
            ..Backend::cpu()
        };
        let mut b = ErfNet::new(tiny(5), &bf16).unwrap();
        b.var_store_mut().copy(a.var_store()).unwrap();
        let x = Tensor::rand([2, 3, 32, 32], (FLOAT, Device::Cpu));
        let ya = tch::no_grad(|| a.forward(&x, Mode::Eval)).unwrap();
        let yb = tch::no_grad(|| b.forward(&x, Mode::Eval)).unwrap();
        assert_eq!(yb.kind(), FLOAT, "logits come back as f32");
        // bf16 keeps 8 significant bits (0.4 % per rounding); through 23 layers the logits
        // stay within 5 % of their range.
        let range = ya.abs().max().double_value(&[]);
        let err = (&ya - &yb).abs().max().double_value(&[]);
        assert!(
            err <= 0.05 * range,
            "bf16 error {err} vs logit range {range}"
        );
        assert!(err > 0.0, "the bf16 pass must really run in bf16");
        assert!(
            !crate::Autocast::is_enabled(Device::Cpu),
            "autocast ends with the pass"
        );
        // A training pass: gradients reach the f32 master weights.
        b.forward(&x, Mode::Train).unwrap().mean(FLOAT).backward();
        for v in b.var_store().trainable_variables() {
            assert_eq!(v.kind(), FLOAT);
            assert_eq!(v.grad().kind(), FLOAT);
        }
    }

    #[test]
    fn bad_input_sizes_are_typed_errors() {
        let _torch = crate::torch_test_lock();
        let net = ErfNet::new(tiny(3), &Backend::nchw_cpu()).unwrap();
        let x = Tensor::zeros([1, 3, 12, 16], (FLOAT, Device::Cpu));
        assert!(matches!(
            net.forward(&x, Mode::Eval),
            Err(SegError::InputSize {
                height: 12,
                width: 16
            })
        ));
        let x = Tensor::zeros([1, 4, 16, 16], (FLOAT, Device::Cpu));
        assert!(matches!(
            net.forward(&x, Mode::Eval),
            Err(SegError::Shape { .. })
        ));
    }

    #[test]
    fn classifier_variant_has_dropout_only_in_the_last_block() {
        let _torch = crate::torch_test_lock();
        let arch = Architecture {
            epistemic_version: DropoutVariant::Classifier,
            ..tiny(3)
        };
        let net = ErfNet::new(arch, &Backend::nchw_cpu()).unwrap();
        let probs: Vec<f64> = net
            .encoder
            .iter()
            .chain(&net.decoder)
            .filter_map(|l| match l {
                Layer::Block(b) => Some(b.dropout_prob),
                _ => None,
            })
            .collect();
        assert_eq!(probs.len(), 17);
        assert!(probs[..16].iter().all(|&p| p == 0.0));
        assert_eq!(probs[16], 0.5);
    }
}
