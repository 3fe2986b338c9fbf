//! `annotations.{human,pseudo}.sampling_method` of the reference configuration: which
//! sampler chooses the labelled pixels, and its two parameters.

use ipp_core::ConfigError;
use ipp_core::config_error::{at_least, ensure};
use serde::{Deserialize, Serialize};

/// Which sampler chooses an image's labelled pixels (reference `sampling_method.name`;
/// the crate docs give each one's rule).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SamplingMethod {
    /// `n` pixels drawn uniformly from the sampling mask.
    Random,
    /// The `n` pixels of highest region impurity in the sampling mask.
    RegionImpurity,
    /// `n` pixels drawn from the top (human) or bottom (pseudo) `pixel_share` of the
    /// image by region impurity: the reference's human-label default.
    #[default]
    RegionImpurityRandom,
    /// `n` pixels drawn from the top or bottom `pixel_share` by uncertainty: the
    /// reference's pseudo-label default.
    UncertaintyRandom,
    /// As [`Self::UncertaintyRandom`], ranked by the uncertainty summed over the
    /// `kernel_size` window.
    RegionUncertaintyRandom,
    /// A random `pixel_share` of the sampling mask, then its `n` most (human) or least
    /// (pseudo) uncertain pixels.
    RandomUncertainty,
    /// Class-wise uncertainty thresholds over a set of images that match the prior class
    /// frequencies ([`crate::align_distribution`]); pseudo labels only.
    DistributionAlignment,
}

/// One `sampling_method` section: the sampler and its parameters (each sampler reads
/// the ones it needs).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SamplingMethodConfig {
    /// The sampler.
    pub name: SamplingMethod,
    /// Share of the image's pixels a share-based sampler ranks or draws first, in
    /// `(0, 1]`: `m = floor(pixel_share * H * W)`.
    pub pixel_share: f64,
    /// Side of the square window of the region impurity and the region uncertainty, odd.
    pub kernel_size: usize,
}

impl Default for SamplingMethodConfig {
    /// The reference's human-label section: `region_impurity_random`, 5 % of the
    /// pixels, 3 x 3 windows.
    fn default() -> Self {
        Self {
            name: SamplingMethod::default(),
            pixel_share: 0.05,
            kernel_size: 3,
        }
    }
}

impl SamplingMethodConfig {
    /// The reference's pseudo-label section: `uncertainty_random` over the 5 % least
    /// uncertain pixels.
    #[must_use]
    pub fn pseudo_labels() -> Self {
        Self {
            name: SamplingMethod::UncertaintyRandom,
            ..Self::default()
        }
    }

    /// Checks every value; keys are relative to the section.
    pub fn validate(&self) -> Result<(), ConfigError> {
        validate_pixel_share(self.pixel_share)?;
        validate_kernel_size(self.kernel_size)
    }
}

/// `pixel_share` must lie in `(0, 1]` (NaN fails).
pub(crate) fn validate_pixel_share(share: f64) -> Result<(), ConfigError> {
    ensure(
        share > 0.0 && share <= 1.0,
        "pixel_share",
        share,
        "must lie in (0, 1]",
    )
}

/// `kernel_size` must be odd (so the window is centred on its pixel) and at least 1.
pub(crate) fn validate_kernel_size(kernel_size: usize) -> Result<(), ConfigError> {
    at_least("kernel_size", kernel_size, 1)?;
    ensure(
        kernel_size % 2 == 1,
        "kernel_size",
        kernel_size,
        "must be odd",
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(yaml: &str) -> Result<SamplingMethodConfig, serde_yaml_ng::Error> {
        serde_yaml_ng::from_str(yaml)
    }

    #[test]
    fn reference_sections_parse() {
        let human =
            parse("name: region_impurity_random\npixel_share: 0.05\nkernel_size: 3\n").unwrap();
        assert_eq!(human, SamplingMethodConfig::default());
        // The reference's pseudo section has no kernel_size: the default fills it.
        let pseudo = parse("name: \"uncertainty_random\"\npixel_share: 0.05\n").unwrap();
        assert_eq!(pseudo, SamplingMethodConfig::pseudo_labels());
        assert_eq!(parse("{}").unwrap(), SamplingMethodConfig::default());
    }

    #[test]
    fn every_name_round_trips() {
        let names = [
            ("random", SamplingMethod::Random),
            ("region_impurity", SamplingMethod::RegionImpurity),
            (
                "region_impurity_random",
                SamplingMethod::RegionImpurityRandom,
            ),
            ("uncertainty_random", SamplingMethod::UncertaintyRandom),
            (
                "region_uncertainty_random",
                SamplingMethod::RegionUncertaintyRandom,
            ),
            ("random_uncertainty", SamplingMethod::RandomUncertainty),
            (
                "distribution_alignment",
                SamplingMethod::DistributionAlignment,
            ),
        ];
        for (text, name) in names {
            let config = parse(&format!(
                "name: {text}\npixel_share: 0.25\nkernel_size: 5\n"
            ))
            .unwrap();
            assert_eq!(config.name, name);
            assert_eq!((config.pixel_share, config.kernel_size), (0.25, 5));
            let written = serde_yaml_ng::to_string(&config).unwrap();
            assert!(written.contains(&format!("name: {text}")), "{written}");
            assert_eq!(parse(&written).unwrap(), config);
        }
    }

    #[test]
    fn unknown_keys_and_names_are_refused() {
        let err = parse("name: random\npixel_shares: 0.1\n").unwrap_err();
        assert!(err.to_string().contains("pixel_shares"), "{err}");
        let err = parse("name: entropy\n").unwrap_err();
        assert!(err.to_string().contains("entropy"), "{err}");
        assert!(parse("name: RegionImpurity\n").is_err());
    }

    #[test]
    fn validate_names_the_key() {
        assert!(SamplingMethodConfig::default().validate().is_ok());
        let with = |pixel_share, kernel_size| SamplingMethodConfig {
            pixel_share,
            kernel_size,
            ..SamplingMethodConfig::default()
        };
        assert!(with(1.0, 1).validate().is_ok());
        for share in [0.0, -0.1, 1.5, f64::NAN, f64::INFINITY] {
            let err = with(share, 3).validate().unwrap_err();
            assert_eq!(err.key, "pixel_share", "{err}");
            assert_eq!(err.reason, "must lie in (0, 1]");
        }
        let err = with(0.05, 0).validate().unwrap_err();
        assert_eq!(
            err.to_string(),
            "config error: kernel_size = 0: must be at least 1"
        );
        let err = with(0.05, 4).validate().unwrap_err();
        assert_eq!(
            err.to_string(),
            "config error: kernel_size = 4: must be odd"
        );
        // A NaN share parsed from YAML is caught by validate, not by serde.
        let nan = parse("pixel_share: .nan\n").unwrap();
        assert_eq!(nan.validate().unwrap_err().key, "pixel_share");
    }
}
