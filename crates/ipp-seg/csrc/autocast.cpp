// Switches libtorch's autocast for one device type. tch 0.26 wraps only the CUDA switch
// (`at::autocast::set_enabled`); PyTorch's `torch.autocast("cpu", dtype=torch.bfloat16)` is
// `set_autocast_enabled(kCPU, true)` + `set_autocast_dtype(kCPU, kBFloat16)` +
// `increment_nesting()`, undone on exit with the cache cleared at nesting 0. These two
// functions are that pair; `src/precision.rs` wraps them in a guard. The state they touch is
// thread-local in libtorch.
#include <ATen/autocast_mode.h>
#include <c10/core/DeviceType.h>
#include <c10/core/ScalarType.h>

namespace {
bool device_of(int code, c10::DeviceType* out) {
  switch (code) {
    case 0: *out = c10::DeviceType::CPU; return true;
    case 1: *out = c10::DeviceType::CUDA; return true;
    default: return false;
  }
}
}  // namespace

extern "C" {

// Enables bf16 autocast on `device` (0 CPU, 1 CUDA) and writes the previous state to
// `prev_enabled` / `prev_dtype` (an opaque c10::ScalarType code for `ipp_autocast_exit`).
// Returns 0, or -1 for an unknown device or a libtorch error (then nothing changed).
int ipp_autocast_enter_bf16(int device, int* prev_enabled, int* prev_dtype) {
  c10::DeviceType dev;
  if (!device_of(device, &dev)) return -1;
  try {
    bool was = at::autocast::is_autocast_enabled(dev);
    at::ScalarType was_dtype = at::autocast::get_autocast_dtype(dev);
    at::autocast::set_autocast_dtype(dev, at::kBFloat16);
    at::autocast::set_autocast_enabled(dev, true);
    at::autocast::increment_nesting();
    *prev_enabled = was ? 1 : 0;
    *prev_dtype = static_cast<int>(was_dtype);
    return 0;
  } catch (...) {
    return -1;
  }
}

// Restores the state `ipp_autocast_enter_bf16` reported; clears the cast-weight cache when the
// outermost region closes. Returns 0, or -1 as above.
int ipp_autocast_exit(int device, int prev_enabled, int prev_dtype) {
  c10::DeviceType dev;
  if (!device_of(device, &dev)) return -1;
  try {
    if (at::autocast::decrement_nesting() == 0) at::autocast::clear_cache();
    at::autocast::set_autocast_enabled(dev, prev_enabled != 0);
    at::autocast::set_autocast_dtype(dev, static_cast<at::ScalarType>(prev_dtype));
    return 0;
  } catch (...) {
    return -1;
  }
}

// Whether autocast is on for `device` on this thread (-1 for an unknown device).
int ipp_autocast_is_enabled(int device) {
  c10::DeviceType dev;
  if (!device_of(device, &dev)) return -1;
  try {
    return at::autocast::is_autocast_enabled(dev) ? 1 : 0;
  } catch (...) {
    return -1;
  }
}

}  // extern "C"
