// One call of libtorch's fused AdamW kernel (`at::_fused_adamw_`, PyTorch's
// `torch.optim.AdamW(fused=True)`) over every parameter, which tch 0.26 does not wrap. The
// C++ `torch::optim::AdamW` that tch's optimiser uses runs about ten small ops per parameter
// tensor; for ERFNet's 226 tensors that update takes 3.4 ms of a 45 ms demo training step on
// an AMD EPYC (Zen 5), the fused one 1.3 ms (docs/PERFORMANCE.md).
#include <ATen/ATen.h>
#include <c10/core/GradMode.h>
#include <ATen/ops/_fused_adamw.h>

#include <vector>

#include "guard.h"

namespace {
using ipp_shim::guarded;

// tch's tensor handles are `at::Tensor*` (torch-sys's `typedef torch::Tensor *tensor`).
std::vector<at::Tensor> list(void* const* handles, int n) {
  std::vector<at::Tensor> out;
  out.reserve(n);
  for (int i = 0; i < n; ++i) out.push_back(*static_cast<at::Tensor*>(handles[i]));
  return out;
}
}  // namespace

extern "C" {

// Updates `n` parameters in place from their gradients, first and second moments and step
// counts (float scalars, already incremented for this step), as AdamW without amsgrad.
// Returns 0, or -1 when libtorch refuses (mismatched lists, devices or dtypes), leaving the
// message for `ipp_shim_error`.
int ipp_fused_adamw(void* const* params, void* const* grads, void* const* exp_avgs,
                    void* const* exp_avg_sqs, void* const* steps, int n, double lr, double beta1,
                    double beta2, double weight_decay, double eps) {
  return guarded([&] {
    c10::NoGradGuard no_grad;
    at::_fused_adamw_(list(params, n), list(grads, n), list(exp_avgs, n), list(exp_avg_sqs, n),
                      {}, list(steps, n), lr, beta1, beta2, weight_decay, eps,
                      /*amsgrad=*/false, /*maximize=*/false);
  });
}

// Drops the gradients of `n` tensors (`zero_grad(set_to_none=True)`), so the next backward
// pass writes fresh ones instead of adding into zeroed buffers. Returns 0, or -1 as above.
int ipp_clear_grads(void* const* tensors, int n) {
  return guarded([&] {
    for (int i = 0; i < n; ++i) static_cast<at::Tensor*>(tensors[i])->mutable_grad().reset();
  });
}

}  // extern "C"
