use crate::config_error::{ensure, positive};
use crate::{ConfigError, CoreError, Pose, Rect, Result, WithinSection};
use serde::{Deserialize, Serialize};

/// Camera as configured (reference key names: `sensor.resolution`, `sensor.angle`,
/// and the T-RO `sensor.frequency`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CameraConfig {
    /// Image size `[width, height]` in pixels.
    pub resolution: [usize; 2],
    /// Field-of-view HALF angle `[along x, along y]` in degrees, as the reference
    /// uses it: half footprint = z * tan(angle).
    pub angle: [f64; 2],
    /// Images per second of the continuous sensor stream (T-RO `sensor.frequency`,
    /// 0.2 Hz), taken between waypoints when `mapper.map_continuous_sensor_stream` is on.
    pub frequency: f64,
}

impl Default for CameraConfig {
    fn default() -> Self {
        Self {
            resolution: [400, 400],
            angle: [45.0, 45.0],
            frequency: 0.2,
        }
    }
}

impl CameraConfig {
    /// Checks the image size and the half angles; keys relative to the section.
    pub fn validate(&self) -> Result<(), ConfigError> {
        ensure(
            !self.resolution.contains(&0),
            "resolution",
            self.resolution,
            "both sizes must be positive",
        )?;
        ensure(
            self.angle.iter().all(|a| *a > 0.0 && *a < 90.0),
            "angle",
            self.angle,
            "both must lie in (0, 90) degrees (it is the half angle)",
        )?;
        // Checked whether the stream is on or not: a wrong value is a mistake either way.
        positive("frequency", self.frequency)
    }
}

/// A nadir pinhole camera. Validated at construction so the footprint maths
/// never sees a degenerate angle.
#[derive(Debug, Clone, PartialEq)]
pub struct Camera {
    width: usize,
    height: usize,
    tan_half: [f64; 2],
}

impl Camera {
    /// The camera of `config`; an invalid one is reported under the reference's
    /// section name `sensor`.
    pub fn new(config: &CameraConfig) -> Result<Self, ConfigError> {
        config.validate().within("sensor")?;
        let [width, height] = config.resolution;
        Ok(Self {
            width,
            height,
            tan_half: config.angle.map(|a| a.to_radians().tan()),
        })
    }

    /// Image size `[width, height]` in pixels.
    #[must_use]
    pub fn resolution(&self) -> [usize; 2] {
        [self.width, self.height]
    }

    /// Half the footprint size `[x, y]` in metres at altitude `z`.
    #[must_use]
    pub fn half_extent(&self, z: f64) -> [f64; 2] {
        [z * self.tan_half[0], z * self.tan_half[1]]
    }

    /// Ground rectangle seen from `pose`, centred below the UAV.
    #[must_use]
    pub fn footprint(&self, pose: &Pose) -> Rect {
        let [hx, hy] = self.half_extent(pose.z);
        Rect::new(pose.x - hx, pose.y - hy, pose.x + hx, pose.y + hy)
    }

    /// Metres per image pixel `[x, y]` at altitude `z`.
    #[must_use]
    pub fn gsd(&self, z: f64) -> [f64; 2] {
        let [hx, hy] = self.half_extent(z);
        [2.0 * hx / self.width as f64, 2.0 * hy / self.height as f64]
    }

    /// Footprint of `pose`, or a typed error when it leaves `world` or the pose is not finite.
    pub fn checked_footprint(&self, pose: &Pose, world: &Rect) -> Result<Rect> {
        if !pose.is_valid() {
            return Err(CoreError::InvalidPose { pose: *pose });
        }
        let footprint = self.footprint(pose);
        if world.contains(&footprint) {
            Ok(footprint)
        } else {
            Err(CoreError::FootprintOutOfBounds {
                pose: *pose,
                footprint,
                world: *world,
            })
        }
    }

    /// Horizontal positions at altitude `z` whose footprint stays inside `world`
    /// shrunk by `margin` metres on each side. The reference plans within a margin of
    /// `z * tan(angle) + 1` m, i.e. this with `margin = 1`.
    #[must_use]
    pub fn valid_positions(&self, world: &Rect, z: f64, margin: f64) -> Rect {
        let [hx, hy] = self.half_extent(z);
        Rect::new(
            world.x0 + hx + margin,
            world.y0 + hy + margin,
            world.x1 - hx - margin,
            world.y1 - hy - margin,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn paper_scale_footprint_is_60_m_and_one_pixel_per_world_pixel() {
        let cam = Camera::new(&CameraConfig::default()).unwrap();
        let fp = cam.footprint(&Pose::new(30.0, 30.0, 30.0));
        assert_relative_eq!(fp.x0, 0.0, epsilon = 1e-9);
        assert_relative_eq!(fp.x1, 60.0, epsilon = 1e-9);
        assert_relative_eq!(fp.height(), 60.0, epsilon = 1e-9);
        let [gx, gy] = cam.gsd(30.0);
        assert_relative_eq!(gx, 0.15, epsilon = 1e-12);
        assert_relative_eq!(gy, 0.15, epsilon = 1e-12);
    }

    #[test]
    fn footprint_leaving_world_is_an_error() {
        let cam = Camera::new(&CameraConfig::default()).unwrap();
        let world = Rect::new(0.0, 0.0, 900.0, 900.0);
        assert!(
            cam.checked_footprint(&Pose::new(30.0, 30.0, 30.0), &world)
                .is_ok()
        );
        let err = cam
            .checked_footprint(&Pose::new(29.0, 30.0, 30.0), &world)
            .unwrap_err();
        assert!(matches!(err, CoreError::FootprintOutOfBounds { .. }));
        assert!(err.to_string().contains("leaves the world"));
        assert!(matches!(
            cam.checked_footprint(&Pose::new(f64::NAN, 30.0, 30.0), &world),
            Err(CoreError::InvalidPose { .. })
        ));
    }

    #[test]
    fn valid_positions_match_reference_margin() {
        let cam = Camera::new(&CameraConfig::default()).unwrap();
        let area = cam.valid_positions(&Rect::new(0.0, 0.0, 900.0, 900.0), 30.0, 1.0);
        assert_relative_eq!(area.x0, 31.0, epsilon = 1e-9);
        assert_relative_eq!(area.x1, 869.0, epsilon = 1e-9);
    }

    #[test]
    fn bad_camera_config_is_rejected() {
        let bad = CameraConfig {
            angle: [90.0, 45.0],
            ..CameraConfig::default()
        };
        assert_eq!(
            Camera::new(&bad).unwrap_err().to_string(),
            "config error: sensor.angle = [90.0, 45.0]: both must lie in (0, 90) degrees (it is the half angle)"
        );
        let bad = CameraConfig {
            resolution: [0, 400],
            ..CameraConfig::default()
        };
        let err = bad.validate().unwrap_err();
        assert_eq!(
            (err.key.as_str(), err.value.as_str()),
            ("resolution", "[0, 400]")
        );
        let bad = CameraConfig {
            frequency: f64::NAN,
            ..CameraConfig::default()
        };
        assert_eq!(
            Camera::new(&bad).unwrap_err().to_string(),
            "config error: sensor.frequency = NaN: must be positive and finite"
        );
    }
}
