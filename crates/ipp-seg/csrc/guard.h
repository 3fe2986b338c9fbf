// The shim's one error channel: every exported call runs its body through `guarded`, which
// turns a C++ exception into the return code -1 and keeps its message for `ipp_shim_error`
// (defined in shim.cpp), so no exception crosses into Rust.
#pragma once

#include <exception>
#include <string>

namespace ipp_shim {

inline thread_local std::string last_error;

template <typename Body>
int guarded(Body&& body) {
  try {
    body();
    return 0;
  } catch (const std::exception& e) {
    last_error = e.what();
    return -1;
  } catch (...) {
    last_error = "unknown C++ exception";
    return -1;
  }
}

}  // namespace ipp_shim
