//! Keep libtorch's CUDA library linked: rustc links with `--as-needed`, which drops
//! `libtorch_cuda.so` (nothing references it directly), and libtorch then sees no
//! GPU. With the full CUDA install (`TORCH_ENV_MODE=full scripts/torch-env.sh`)
//! `-ltorch` is the real `libtorch.so`, which needs `libtorch_cuda.so`; with the
//! CPU install it resolves to `libtorch_cpu.so` and changes nothing.
fn main() {
    println!("cargo:rustc-link-arg-bins=-Wl,--no-as-needed");
    println!("cargo:rustc-link-arg-bins=-ltorch");
    println!("cargo:rustc-link-arg-bins=-Wl,--as-needed");
}
