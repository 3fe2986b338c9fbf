//! Compiles `csrc/autocast.cpp` and `csrc/fused_adamw.cpp` (as one unit, `csrc/shim.cpp`),
//! the CPU autocast switch and the fused AdamW kernel that tch does not wrap, against the
//! libtorch that torch-sys links (its `links = "tch"` metadata gives the lib folder; the
//! headers sit beside it), with torch-sys's own compiler flags, and records those headers'
//! version for reports (`IPP_LIBTORCH_VERSION`).

use std::path::{Path, PathBuf};

fn main() {
    for file in ["shim.cpp", "autocast.cpp", "fused_adamw.cpp"] {
        println!("cargo:rerun-if-changed=csrc/{file}");
    }
    let lib = PathBuf::from(
        std::env::var("DEP_TCH_LIBTORCH_LIB")
            .expect("torch-sys reports its libtorch lib folder (links = \"tch\")"),
    );
    let root = lib.parent().expect("libtorch lib folder has a parent");
    let version = libtorch_version(&root.join("include")).unwrap_or_else(|| "unknown".into());
    println!("cargo:rustc-env=IPP_LIBTORCH_VERSION={version}");
    let abi = std::env::var("LIBTORCH_CXX11_ABI").unwrap_or_else(|_| "1".to_owned());
    println!("cargo:rerun-if-env-changed=LIBTORCH_CXX11_ABI");
    cc::Build::new()
        .cpp(true)
        .pic(true)
        .warnings(false)
        .include(root.join("include"))
        .include(root.join("include/torch/csrc/api/include"))
        .flag("-std=c++17")
        .flag(format!("-D_GLIBCXX_USE_CXX11_ABI={abi}"))
        .file("csrc/shim.cpp")
        .compile("ipp_torch_shim");
}

/// `MAJOR.MINOR.PATCH` from libtorch's version header (its place moved in PyTorch 2.10).
fn libtorch_version(include: &Path) -> Option<String> {
    [
        "torch/headeronly/version.h",
        "torch/csrc/api/include/torch/version.h",
    ]
    .iter()
    .find_map(|header| {
        let text = std::fs::read_to_string(include.join(header)).ok()?;
        let part = |name: &str| {
            let prefix = format!("#define TORCH_VERSION_{name} ");
            text.lines()
                .find_map(|l| l.strip_prefix(&prefix).map(|v| v.trim().to_owned()))
        };
        Some(format!(
            "{}.{}.{}",
            part("MAJOR")?,
            part("MINOR")?,
            part("PATCH")?
        ))
    })
}
