//! Compiles `csrc/autocast.cpp`, `csrc/fused_adamw.cpp` and `csrc/gelu.cpp` (as one unit,
//! `csrc/shim.cpp`), the CPU autocast switch, the fused AdamW kernel that tch does not wrap
//! and the GELU kernels, against the libtorch that torch-sys links (its `links = "tch"`
//! metadata gives the lib folder; the headers sit beside it), with torch-sys's own compiler
//! flags, and records those headers' version for reports (`IPP_LIBTORCH_VERSION`).

use std::path::{Path, PathBuf};

fn main() {
    for file in [
        "shim.cpp",
        "guard.h",
        "autocast.cpp",
        "fused_adamw.cpp",
        "gelu.cpp",
    ] {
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
        // The GELU loops vectorise only when float compares may not trap (nothing here reads
        // the floating-point exception flags), and only at -O3, which every profile gets:
        // the unit's build time is libtorch's headers, not optimisation.
        .flag("-fno-trapping-math")
        .opt_level(3)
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
