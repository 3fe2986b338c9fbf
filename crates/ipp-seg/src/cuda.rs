//! Whether libtorch sees an NVIDIA GPU.
//!
//! libtorch registers its CUDA backend when `libtorch_cuda.so` is loaded. rustc links with
//! `--as-needed`, which drops that library from every binary, test and example that names
//! none of its symbols, so without this module libtorch would see no GPU in any of them.
//! [`is_available`] loads it at run time, once, when the NVIDIA driver is present: on a
//! machine without the driver nothing is loaded (no cost, no stubbed library touched).

use std::sync::OnceLock;

/// The driver library every CUDA program needs; its absence means no usable GPU.
const DRIVER: &str = "libcuda.so.1";
/// Found through the binary's rpath into the venv's `torch/lib` (`.cargo/config.toml`)
/// or `LD_LIBRARY_PATH`.
const TORCH_CUDA: &str = "libtorch_cuda.so";

/// True when libtorch can run on a GPU: the driver is installed, libtorch's CUDA library
/// loads (the full CUDA install of `scripts/torch-env.sh`) and it counts at least one device.
#[must_use]
pub fn is_available() -> bool {
    static LOADED: OnceLock<bool> = OnceLock::new();
    *LOADED.get_or_init(|| driver_present() && load_global(TORCH_CUDA)) && tch::Cuda::is_available()
}

/// The first GPU when [`is_available`], else the CPU.
#[must_use]
pub fn device_if_available() -> tch::Device {
    if is_available() {
        tch::Device::Cuda(0)
    } else {
        tch::Device::Cpu
    }
}

fn driver_present() -> bool {
    // SAFETY: the driver's initialisers only set up its own state; the handle is closed
    // again at once (libtorch opens the driver itself when it needs it).
    unsafe { libloading::os::unix::Library::open(Some(DRIVER), libloading::os::unix::RTLD_LAZY) }
        .is_ok()
}

/// Opens `name` for the rest of the process (its static initialisers register libtorch's
/// CUDA hooks, which must outlive every tensor), with its symbols global as Python's
/// `import torch` loads it.
fn load_global(name: &str) -> bool {
    use libloading::os::unix::{Library, RTLD_GLOBAL, RTLD_LAZY};
    // SAFETY: libtorch_cuda.so is the CUDA half of the libtorch this process already runs;
    // loading it is what a CUDA build of a libtorch program does at start-up.
    match unsafe { Library::open(Some(name), RTLD_LAZY | RTLD_GLOBAL) } {
        Ok(lib) => {
            std::mem::forget(lib);
            true
        }
        Err(_) => false,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn availability_is_stable_and_matches_the_device_choice() {
        let first = is_available();
        assert_eq!(is_available(), first);
        let expected = if first {
            tch::Device::Cuda(0)
        } else {
            tch::Device::Cpu
        };
        assert_eq!(device_if_available(), expected);
        if !first {
            eprintln!("no CUDA device visible to libtorch: the CUDA tests of this crate skip");
        }
    }
}
