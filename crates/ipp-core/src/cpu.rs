//! The CPU a run or a figure came from: its model name and the vector features that decide
//! which kernels libtorch's oneDNN picks (AVX2 and FMA, AVX-512, AVX512-BF16, AMX). The same
//! VM kind has been an Intel Xeon with AMX and an AMD EPYC with AVX2 only, and a network's
//! speed differs several-fold between them, so every run and benchmark records this.

use serde::{Deserialize, Serialize};
use std::sync::OnceLock;

/// The features worth naming beside a figure, in the spelling of Linux's `/proc/cpuinfo`.
const REPORTED: [&str; 6] = [
    "avx2",
    "fma",
    "avx512f",
    "avx512_bf16",
    "amx_bf16",
    "avx_vnni",
];

/// A CPU's model and which of the vector features worth naming beside a figure it has
/// (`avx2`, `fma`, `avx512f`, `avx512_bf16`, `amx_bf16`, `avx_vnni`).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct CpuInfo {
    /// `model name` of `/proc/cpuinfo`, or the architecture where the OS names no model.
    pub model: String,
    /// Those features this CPU has, in that order.
    pub features: Vec<String>,
}

impl CpuInfo {
    /// This machine's CPU, detected once per process.
    #[must_use]
    pub fn this_machine() -> &'static Self {
        static INFO: OnceLock<CpuInfo> = OnceLock::new();
        INFO.get_or_init(|| {
            std::fs::read_to_string("/proc/cpuinfo")
                .map(|text| Self::from_cpuinfo(&text))
                .unwrap_or_else(|_| Self::from_std_detection())
        })
    }

    /// Parses the text of Linux's `/proc/cpuinfo` (its first processor's entry).
    #[must_use]
    pub fn from_cpuinfo(text: &str) -> Self {
        let field = |name: &str| {
            text.lines().find_map(|line| {
                let (key, value) = line.split_once(':')?;
                (key.trim() == name).then(|| value.trim().to_owned())
            })
        };
        let flags = field("flags").unwrap_or_default();
        let flags: Vec<&str> = flags.split_whitespace().collect();
        Self {
            model: field("model name").unwrap_or_else(|| std::env::consts::ARCH.to_owned()),
            features: REPORTED
                .iter()
                .filter(|f| flags.contains(f))
                .map(|f| (*f).to_owned())
                .collect(),
        }
    }

    /// What the standard library can detect where there is no `/proc/cpuinfo` (AMX is
    /// not among it).
    fn from_std_detection() -> Self {
        #[cfg(target_arch = "x86_64")]
        let features = [
            ("avx2", std::is_x86_feature_detected!("avx2")),
            ("fma", std::is_x86_feature_detected!("fma")),
            ("avx512f", std::is_x86_feature_detected!("avx512f")),
            ("avx512_bf16", std::is_x86_feature_detected!("avx512bf16")),
            ("avx_vnni", std::is_x86_feature_detected!("avxvnni")),
        ]
        .into_iter()
        .filter(|(_, present)| *present)
        .map(|(name, _)| name.to_owned())
        .collect();
        #[cfg(not(target_arch = "x86_64"))]
        let features = Vec::new();
        Self {
            model: std::env::consts::ARCH.to_owned(),
            features,
        }
    }

    /// Whether the CPU has `feature` (in `/proc/cpuinfo` spelling, e.g. `avx512_bf16`).
    #[must_use]
    pub fn has(&self, feature: &str) -> bool {
        self.features.iter().any(|f| f == feature)
    }

    /// bf16 dot products run in hardware (AVX512-BF16, which every AMX CPU also has), so
    /// oneDNN's bf16 kernels are real ones; elsewhere libtorch emulates bf16 in f32 at
    /// several times the f32 time.
    #[must_use]
    pub fn has_native_bf16(&self) -> bool {
        self.has("avx512_bf16") || self.has("amx_bf16")
    }

    /// `model (feature feature ...)`, the form printed beside every figure.
    #[must_use]
    pub fn summary(&self) -> String {
        if self.features.is_empty() {
            format!("{} (no AVX2)", self.model)
        } else {
            format!("{} ({})", self.model, self.features.join(" "))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const EPYC_AVX2: &str = "processor\t: 0\nvendor_id\t: AuthenticAMD\nmodel name\t: AMD EPYC 7B13\n\
        flags\t\t: fpu sse2 avx fma avx2 bmi2\n\nprocessor\t: 1\nmodel name\t: other\n";
    const XEON_AMX: &str = "model name\t: Intel(R) Xeon(R) Platinum 8481C CPU @ 2.70GHz\n\
        flags\t\t: avx2 fma avx512f avx512_bf16 amx_bf16 amx_tile avx_vnni\n";

    #[test]
    fn parses_model_and_the_reported_features_of_both_kinds_of_cpu() {
        let epyc = CpuInfo::from_cpuinfo(EPYC_AVX2);
        assert_eq!(epyc.model, "AMD EPYC 7B13");
        assert_eq!(epyc.features, ["avx2", "fma"]);
        assert!(!epyc.has_native_bf16());
        assert_eq!(epyc.summary(), "AMD EPYC 7B13 (avx2 fma)");

        let xeon = CpuInfo::from_cpuinfo(XEON_AMX);
        assert_eq!(
            xeon.features,
            [
                "avx2",
                "fma",
                "avx512f",
                "avx512_bf16",
                "amx_bf16",
                "avx_vnni"
            ]
        );
        assert!(xeon.has_native_bf16());
    }

    #[test]
    fn a_cpuinfo_without_model_or_flags_still_describes_the_machine() {
        let bare = CpuInfo::from_cpuinfo("processor : 0\n");
        assert_eq!(bare.model, std::env::consts::ARCH);
        assert!(bare.features.is_empty());
        assert!(bare.summary().ends_with("(no AVX2)"));
        assert!(!CpuInfo::this_machine().model.is_empty());
    }
}
