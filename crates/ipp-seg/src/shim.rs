//! The C++ shim's error channel (`csrc/guard.h`): each exported call returns -1 after a C++
//! exception and keeps its message per thread.
#![allow(
    unsafe_code,
    reason = "reads the shim's error string; the unsafe block states its contract"
)]

use std::ffi::{CStr, c_char};

unsafe extern "C" {
    fn ipp_shim_error() -> *const c_char;
}

/// The message of this thread's last failed shim call.
pub(crate) fn last_error() -> String {
    // SAFETY: the shim returns a NUL-terminated thread-local string that lives until its
    // next failing call on this thread, which cannot happen while it is copied here.
    let message = unsafe { CStr::from_ptr(ipp_shim_error()) };
    message.to_string_lossy().into_owned()
}
