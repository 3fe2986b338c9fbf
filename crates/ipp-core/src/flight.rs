use crate::config_error::positive;
use crate::{ConfigError, Pose};
use serde::{Deserialize, Serialize};

/// Kinematic limits of the UAV (reference keys `uav_specifications.max_v/max_a`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct UavSpec {
    /// Maximum speed, m/s.
    pub max_v: f64,
    /// Maximum acceleration and deceleration, m/s^2.
    pub max_a: f64,
}

impl Default for UavSpec {
    fn default() -> Self {
        Self {
            max_v: 2.0,
            max_a: 2.0,
        }
    }
}

impl UavSpec {
    /// Checks both limits; keys relative to the section.
    pub fn validate(&self) -> Result<(), ConfigError> {
        positive("max_v", self.max_v)?;
        positive("max_a", self.max_a)
    }

    /// Time of a straight rest-to-rest flight over `distance` metres with a
    /// trapezoidal (or, when too short to reach `max_v`, triangular) speed profile.
    #[must_use]
    pub fn flight_time_for_distance(&self, distance: f64) -> f64 {
        let (v, a) = (self.max_v, self.max_a);
        let d_acc = (distance / 2.0).min(v * v / (2.0 * a));
        (distance - 2.0 * d_acc) / v + 2.0 * (2.0 * d_acc / a).sqrt()
    }

    /// Flight time between two poses (3D distance). Taking an image costs no time.
    #[must_use]
    pub fn flight_time(&self, from: &Pose, to: &Pose) -> f64 {
        self.flight_time_for_distance(from.distance(to))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use proptest::prelude::*;

    #[test]
    fn zero_distance_costs_nothing() {
        assert_eq!(UavSpec::default().flight_time_for_distance(0.0), 0.0);
    }

    #[test]
    fn short_hop_is_triangular() {
        // d = 1 < v^2/a = 2: t = 2 sqrt(2 * 0.5 / 2) = sqrt(2).
        assert_relative_eq!(
            UavSpec::default().flight_time_for_distance(1.0),
            2.0_f64.sqrt(),
            epsilon = 1e-12
        );
    }

    #[test]
    fn three_dimensional_distance_is_used() {
        let t = UavSpec::default()
            .flight_time(&Pose::new(0.0, 0.0, 30.0), &Pose::new(30.0, 40.0, 30.0));
        assert_relative_eq!(t, 50.0 / 2.0 + 1.0, epsilon = 1e-12);
    }

    #[test]
    fn invalid_spec_is_rejected() {
        assert!(
            UavSpec {
                max_v: 0.0,
                max_a: 2.0
            }
            .validate()
            .is_err()
        );
        assert!(UavSpec::default().validate().is_ok());
    }

    proptest! {
        /// Closed form for v = a = 2 and d >= 2: t = d/2 + 1.
        #[test]
        fn closed_form_for_reference_limits(d in 2.0f64..5000.0) {
            let t = UavSpec::default().flight_time_for_distance(d);
            prop_assert!((t - (d / 2.0 + 1.0)).abs() < 1e-9);
        }

        #[test]
        fn flight_time_is_monotone(d in 0.0f64..1000.0, e in 0.0f64..10.0) {
            let uav = UavSpec::default();
            prop_assert!(uav.flight_time_for_distance(d + e) >= uav.flight_time_for_distance(d) - 1e-12);
        }
    }
}
