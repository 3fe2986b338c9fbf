// The exact (erf) GELU and its gradient for CPU tensors in f32 and bf16, as one autograd
// function. libtorch's kernel evaluates erf as Abramowitz-Stegun 7.1.26 around a Sleef exp,
// and its backward pass evaluates that exp twice; here one cheaper exp serves both the erf
// and the Gaussian density, with the same erf formula (so the same 1.5e-7 bound). The GELU
// was about a fifth of a training step's time; with these kernels the demo's training step
// took 0.90-0.93 of its time with libtorch's (2-core AMD EPYC, Zen 2, AVX2;
// docs/PERFORMANCE.md).
#include <ATen/ATen.h>
#include <ATen/TensorIterator.h>
#include <torch/csrc/autograd/custom_function.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include "guard.h"

namespace {
using ipp_shim::guarded;

// exp(u) for u <= 0 (Cephes' expf: Cody-Waite reduction by ln 2, degree-5 polynomial, the
// power of two set in the exponent bits). Below -80 the result stays at exp(-80) = 1.8e-35,
// where every caller only needs "negligible": for inputs up to about 1,600 in magnitude that
// keeps this and the products the callers form with it normal floats (arithmetic on
// subnormals is many times slower on x86).
inline float exp_nonpositive(float u) {
  u = u > -80.0f ? u : -80.0f;
  // Adding and removing 1.5 * 2^23 rounds to the nearest integer without a branch.
  const float round_shift = 12582912.0f;
  const float n = (u * 1.44269504088896341f + round_shift) - round_shift;
  float r = u - n * 0.693145751953125f;
  r = r - n * 1.428606765330187045e-06f;
  float p = 1.9875691500e-4f;
  p = p * r + 1.3981999507e-3f;
  p = p * r + 8.3334519073e-3f;
  p = p * r + 4.1665795894e-2f;
  p = p * r + 1.6666665459e-1f;
  p = p * r + 5.0000001201e-1f;
  p = p * r * r + r + 1.0f;
  return p * __builtin_bit_cast(float, (static_cast<int32_t>(n) + 127) << 23);
}

// The standard normal CDF at x, given e = exp(-x^2 / 2): 0.5 (1 + erf(x / sqrt 2)) with
// Abramowitz-Stegun 7.1.26, erf(z) = 1 - poly(1 / (1 + p z)) exp(-z^2) for z >= 0.
inline float normal_cdf(float x, float e) {
  const float z = __builtin_fabsf(x) * 0.70710678118654752f;
  const float t = 1.0f / (1.0f + 0.3275911f * z);
  const float poly =
      t * (0.254829592f +
           t * (-0.284496736f + t * (1.421413741f + t * (-1.453152027f + t * 1.061405429f))));
  return 0.5f * (1.0f + __builtin_copysignf(1.0f - poly * e, x));
}

constexpr float kInvSqrt2Pi = 0.3989422804014327f;

// Element access in f32 for both storage types; bf16 as its raw bits, rounded to nearest
// even on the way back as c10::BFloat16 does (NaN kept quiet).
inline float widen(float v) { return v; }
inline float widen(uint16_t bits) {
  return __builtin_bit_cast(float, static_cast<uint32_t>(bits) << 16);
}
template <typename T>
inline T narrow(float v);
template <>
inline float narrow<float>(float v) {
  return v;
}
template <>
inline uint16_t narrow<uint16_t>(float v) {
  const uint32_t bits = __builtin_bit_cast(uint32_t, v);
  const uint32_t rounded = (bits + 0x7FFFu + ((bits >> 16) & 1u)) >> 16;
  return static_cast<uint16_t>(v != v ? 0x7FC0u : rounded);
}

template <typename T>
inline __attribute__((always_inline)) void forward_loop(const T* x, T* y, int64_t n) {
  for (int64_t i = 0; i < n; ++i) {
    const float v = widen(x[i]);
    y[i] = narrow<T>(v * normal_cdf(v, exp_nonpositive(-0.5f * v * v)));
  }
}

template <typename T>
inline __attribute__((always_inline)) void backward_loop(const T* grad, const T* x, T* dx,
                                                         int64_t n) {
  for (int64_t i = 0; i < n; ++i) {
    const float v = widen(x[i]);
    const float e = exp_nonpositive(-0.5f * v * v);
    dx[i] = narrow<T>(widen(grad[i]) * (normal_cdf(v, e) + v * e * kInvSqrt2Pi));
  }
}

// One copy of the loops per instruction set (the compiler vectorises each for its target;
// the shim is built with -fno-trapping-math so that the clamp and the sign select become
// vector blends), picked once from the CPU at run time.
struct Kernels {
  void (*forward_f32)(const float*, float*, int64_t);
  void (*forward_bf16)(const uint16_t*, uint16_t*, int64_t);
  void (*backward_f32)(const float*, const float*, float*, int64_t);
  void (*backward_bf16)(const uint16_t*, const uint16_t*, uint16_t*, int64_t);
};

#define IPP_GELU_KERNELS(isa, target_attribute)                                            \
  target_attribute void forward_f32_##isa(const float* x, float* y, int64_t n) {           \
    forward_loop(x, y, n);                                                                  \
  }                                                                                         \
  target_attribute void forward_bf16_##isa(const uint16_t* x, uint16_t* y, int64_t n) {    \
    forward_loop(x, y, n);                                                                  \
  }                                                                                         \
  target_attribute void backward_f32_##isa(const float* g, const float* x, float* dx,      \
                                           int64_t n) {                                     \
    backward_loop(g, x, dx, n);                                                             \
  }                                                                                         \
  target_attribute void backward_bf16_##isa(const uint16_t* g, const uint16_t* x,          \
                                            uint16_t* dx, int64_t n) {                      \
    backward_loop(g, x, dx, n);                                                             \
  }                                                                                         \
  constexpr Kernels kernels_##isa{forward_f32_##isa, forward_bf16_##isa, backward_f32_##isa, \
                                  backward_bf16_##isa};

IPP_GELU_KERNELS(baseline, )
#if defined(__x86_64__)
IPP_GELU_KERNELS(avx2, __attribute__((target("avx2,fma"))))
IPP_GELU_KERNELS(avx512, __attribute__((target("avx512f,avx512bw,avx512dq,avx512vl,avx2,fma"))))
#endif
#undef IPP_GELU_KERNELS

// The variants this CPU runs, fastest first.
std::vector<const Kernels*> supported() {
  std::vector<const Kernels*> out;
#if defined(__x86_64__)
  __builtin_cpu_init();
  if (__builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512bw") &&
      __builtin_cpu_supports("avx512dq") && __builtin_cpu_supports("avx512vl"))
    out.push_back(&kernels_avx512);
  if (__builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma")) out.push_back(&kernels_avx2);
#endif
  out.push_back(&kernels_baseline);
  return out;
}

const Kernels& kernels() {
  static const Kernels picked = *supported().front();
  return picked;
}

// Whether the kernels above serve `x`: a CPU tensor in f32 or bf16. Anything else goes to
// libtorch's own kernels.
bool ours(const at::Tensor& x) {
  return x.device().is_cpu() &&
         (x.scalar_type() == at::kFloat || x.scalar_type() == at::kBFloat16);
}

// Runs `kernel` over `iter`'s elements on libtorch's intra-op threads: TensorIterator picks
// the output's layout as libtorch's own element-wise ops do (channels-last stays
// channels-last), merges dimensions and cuts the work into contiguous runs. Its
// `for_each` is compiled inside libtorch, with OpenMP; `at::parallel_for` in this unit would
// run on one thread, as the shim is compiled without OpenMP. A run that is not contiguous
// (a strided view) goes element by element through the same kernel.
template <typename T, typename Kernel>
void run(at::TensorIterator& iter, const Kernel& kernel) {
  const int ntensors = iter.ntensors();
  iter.for_each([&](char** data, const int64_t* strides, int64_t n) {
    bool contiguous = true;
    for (int t = 0; t < ntensors; ++t) contiguous = contiguous && strides[t] == sizeof(T);
    if (contiguous) {
      kernel(data, n);
      return;
    }
    char* element[3];
    for (int64_t i = 0; i < n; ++i) {
      for (int t = 0; t < ntensors; ++t) element[t] = data[t] + i * strides[t];
      kernel(element, 1);
    }
  });
}

// One pass of a forward (output, input) or backward (output, upstream gradient, input)
// kernel over `iter`, its storage type taken from the kernel.
template <typename T>
void pass(at::TensorIterator& iter, void (*forward)(const T*, T*, int64_t)) {
  run<T>(iter, [&](char** d, int64_t n) {
    forward(reinterpret_cast<const T*>(d[1]), reinterpret_cast<T*>(d[0]), n);
  });
}
template <typename T>
void pass(at::TensorIterator& iter, void (*backward)(const T*, const T*, T*, int64_t)) {
  run<T>(iter, [&](char** d, int64_t n) {
    backward(reinterpret_cast<const T*>(d[1]), reinterpret_cast<const T*>(d[2]),
             reinterpret_cast<T*>(d[0]), n);
  });
}

at::Tensor gelu_cpu(const at::Tensor& x) {
  if (!ours(x)) return at::gelu(x);
  at::Tensor y;  // allocated by the iterator
  at::TensorIterator iter = at::TensorIteratorConfig().add_output(y).add_const_input(x).build();
  const Kernels& k = kernels();
  x.scalar_type() == at::kFloat ? pass(iter, k.forward_f32) : pass(iter, k.forward_bf16);
  return iter.output();
}

at::Tensor gelu_backward_cpu(const at::Tensor& grad, const at::Tensor& x) {
  if (!ours(x)) return at::gelu_backward(grad, x);
  at::Tensor dx;  // allocated by the iterator
  at::TensorIterator iter = at::TensorIteratorConfig()
                                .add_output(dx)
                                .add_const_input(grad)
                                .add_const_input(x)
                                .build();
  const Kernels& k = kernels();
  x.scalar_type() == at::kFloat ? pass(iter, k.backward_f32) : pass(iter, k.backward_bf16);
  return iter.output();
}

// libtorch's public C++ autograd API. A hand-written `torch::autograd::Node` compiles in
// 7-8 s less, but how libtorch holds nodes changed between releases (std::shared_ptr in
// 2.11, c10::intrusive_ptr in 2.13), and the GPU machines run another release than the CPU
// build.
struct Gelu : torch::autograd::Function<Gelu> {
  static at::Tensor forward(torch::autograd::AutogradContext* ctx, const at::Tensor& x) {
    ctx->save_for_backward({x});
    return gelu_cpu(x);
  }
  static torch::autograd::variable_list backward(torch::autograd::AutogradContext* ctx,
                                                 torch::autograd::variable_list grads) {
    if (!grads[0].defined()) return {at::Tensor()};  // nothing downstream used the output
    return {gelu_backward_cpu(grads[0], ctx->get_saved_variables()[0])};
  }
};
}  // namespace

extern "C" {

// GELU of `*x` (an `at::Tensor*`, tch's handle) into a new handle at `*out`, recorded for
// autograd when `x` requires a gradient. Returns 0, or -1 with the message for
// `ipp_shim_error`.
int ipp_gelu(void* x, void** out) {
  return guarded([&] { *out = new at::Tensor(Gelu::apply(*static_cast<at::Tensor*>(x))); });
}

// Runs every variant this CPU supports (the one `ipp_gelu` picks and the slower ones, which
// other CPUs pick) forward and backward in f32 over `n` values at `x` with upstream gradient
// `grad`, and writes the largest difference from the portable variant to `*max_diff` and the
// number of variants to `*variants`. For tests.
int ipp_gelu_variants_differ(const float* x, const float* grad, int64_t n, float* max_diff,
                             int* variants) {
  return guarded([&] {
    const std::vector<const Kernels*> all = supported();
    std::vector<float> ref_y(n), ref_dx(n), y(n), dx(n);
    kernels_baseline.forward_f32(x, ref_y.data(), n);
    kernels_baseline.backward_f32(grad, x, ref_dx.data(), n);
    float worst = 0.0f;
    for (const Kernels* k : all) {
      k->forward_f32(x, y.data(), n);
      k->backward_f32(grad, x, dx.data(), n);
      for (int64_t i = 0; i < n; ++i) {
        worst = std::max({worst, std::fabs(y[i] - ref_y[i]), std::fabs(dx[i] - ref_dx[i])});
      }
    }
    *max_diff = worst;
    *variants = static_cast<int>(all.size());
  });
}

}  // extern "C"
