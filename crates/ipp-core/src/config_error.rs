//! The one error every configuration check returns: the full key path, the value
//! found there and what is wrong with it. A section's `validate` names keys relative
//! to itself; the section that holds it prefixes its own name ([`WithinSection`]), so
//! a check is written once and reports `evaluation.simulator.sensor.resolution` or
//! `simulator.sensor.resolution` depending on where the sub-config sits.

use std::fmt::Debug;

/// A configuration value that is out of range or inconsistent with another one.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("config error: {key} = {value}: {reason}")]
pub struct ConfigError {
    /// Dotted key path, e.g. `training.lr`.
    pub key: String,
    /// The offending value as written in Rust debug notation (`-1.0`, `[0, 96]`), cut to
    /// [`ConfigError::shorten`]'s length.
    pub value: String,
    /// What the value must satisfy.
    pub reason: String,
}

impl ConfigError {
    /// The error for `key` = `value` (shortened, see [`Self::shorten`]), which must
    /// satisfy `reason`.
    pub fn new(key: impl Into<String>, value: impl Debug, reason: impl Into<String>) -> Self {
        Self {
            key: key.into(),
            value: Self::shorten(&format!("{value:?}")),
            reason: reason.into(),
        }
    }

    /// `text` as an error message quotes it: whole up to 80 characters, else its first 60
    /// and how long it is, so a pasted blob or a 100,000-digit number does not flood the
    /// terminal.
    #[must_use]
    pub fn shorten(text: &str) -> String {
        const WHOLE: usize = 80;
        const KEPT: usize = 60;
        let length = text.chars().count();
        if length <= WHOLE {
            text.to_owned()
        } else {
            let kept: String = text.chars().take(KEPT).collect();
            format!("{kept}... ({length} characters)")
        }
    }

    /// The same error seen from the section that holds the checked one.
    #[must_use]
    pub fn within(mut self, section: &str) -> Self {
        self.key = format!("{section}.{}", self.key);
        self
    }
}

/// `Ok` when `valid`, else the [`ConfigError`] for `key` = `value`: the one shape of
/// every field check.
pub fn ensure(valid: bool, key: &str, value: impl Debug, reason: &str) -> Result<(), ConfigError> {
    if valid {
        Ok(())
    } else {
        Err(ConfigError::new(key, value, reason))
    }
}

/// `key` = `value` must be positive and finite.
pub fn positive(key: &str, value: f64) -> Result<(), ConfigError> {
    ensure(
        value > 0.0 && value.is_finite(),
        key,
        value,
        "must be positive and finite",
    )
}

/// `key` = `value` must be at least `min`.
pub fn at_least(key: &str, value: usize, min: usize) -> Result<(), ConfigError> {
    if value >= min {
        Ok(())
    } else {
        Err(ConfigError::new(
            key,
            value,
            format!("must be at least {min}"),
        ))
    }
}

/// Prefixes the key of a sub-section's error with the section's name.
pub trait WithinSection<T> {
    /// `self` with a failing key `k` reported as `section.k`.
    fn within(self, section: &str) -> Result<T, ConfigError>;
}

impl<T> WithinSection<T> for Result<T, ConfigError> {
    fn within(self, section: &str) -> Result<T, ConfigError> {
        self.map_err(|e| e.within(section))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn long_values_are_cut_in_messages() {
        let digits = "9".repeat(100_000);
        let err = ConfigError::new("seed", &digits, "too large");
        assert!(err.to_string().len() < 200, "{err}");
        assert!(err.value.ends_with("(100002 characters)"), "{}", err.value);
        assert_eq!(ConfigError::shorten("[0, 96]"), "[0, 96]");
    }

    #[test]
    fn message_names_the_full_path_and_the_value() {
        let err = ensure(false, "lr", -1.0, "must be positive and finite")
            .within("training")
            .within("pretraining")
            .unwrap_err();
        assert_eq!(
            err.to_string(),
            "config error: pretraining.training.lr = -1.0: must be positive and finite"
        );
        assert!(ensure(true, "lr", 1.0, "never shown").is_ok());
        assert!(positive("lr", f64::NAN).is_err() && positive("lr", 1e-4).is_ok());
        assert_eq!(
            at_least("batch_size", 0, 1).unwrap_err().to_string(),
            "config error: batch_size = 0: must be at least 1"
        );
        assert_eq!(
            ConfigError::new("resolution", [0, 96], "x").value,
            "[0, 96]"
        );
    }
}
