// The one translation unit of ipp-seg's C++ shim. Each file below includes a large part of
// libtorch's headers; parsing them once instead of once per file took 15 s instead of 24 s
// for the first two (2-core AMD EPYC, Zen 2), and the compiler's optimisation level changes
// neither.
#include "autocast.cpp"
#include "fused_adamw.cpp"
#include "gelu.cpp"

extern "C" {
// The message of this thread's last failed call of the shim.
const char* ipp_shim_error() { return ipp_shim::last_error.c_str(); }
}
