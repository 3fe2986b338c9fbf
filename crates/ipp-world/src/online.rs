//! A vehicle in the loop: the planner's poses go out as JSON lines, the images the
//! vehicle took come back as JSON lines, so an adaptive planner flies closed loop on a
//! real UAV (`flights.source: online`). The protocol, one JSON object per line:
//!
//! - out: `{"next": {"x": .., "y": .., "z": .., "lat": .., "lon": .., "alt": ..}}`, the
//!   next measurement pose in the world frame (metres) and, with the run's `geo`, in
//!   WGS-84 (degrees, ellipsoidal metres); `{"done": true}` when the mission is over;
//! - in: `{"image": "PATH", "x": .., "y": .., "z": ..}` or `{"image": "PATH", "lat": ..,
//!   "lon": .., "alt": ..}` (optionally `"time"`), the image the vehicle took at the pose
//!   last sent, and where it really was.
//!
//! The image is resampled to the camera's resolution and fused at the pose that was sent
//! (the vehicle's reported pose is checked against it), so a resumed mission replans
//! exactly as the first time.

use crate::replay::resampled_capture;
use crate::{Result, WorldError};
use ipp_core::{Camera, Capture, GeoReference, Pose, Sensor, SensorError};
use serde::Deserialize;
use std::io::{BufRead, Write};
use std::path::PathBuf;

/// How far, in metres, the pose a vehicle reports may lie from the pose it was sent to.
pub const ONLINE_POSE_TOLERANCE_M: f64 = 5.0;

/// One line a vehicle sends: the image it took and where.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Taken {
    image: PathBuf,
    x: Option<f64>,
    y: Option<f64>,
    z: Option<f64>,
    lat: Option<f64>,
    lon: Option<f64>,
    alt: Option<f64>,
    /// When the image was taken, in any form the vehicle uses: accepted, not used.
    #[serde(rename = "time", default)]
    _time: Option<serde::de::IgnoredAny>,
}

/// The vehicle at the other end of `input` and `output`.
pub struct OnlineVehicle<R, W> {
    input: R,
    output: W,
    camera: Camera,
    geo: Option<GeoReference>,
    line: usize,
}

impl<R: BufRead, W: Write> OnlineVehicle<R, W> {
    /// A vehicle that reads its lines from `input` and is sent poses on `output`.
    pub fn new(input: R, output: W, camera: Camera, geo: Option<GeoReference>) -> Self {
        Self {
            input,
            output,
            camera,
            geo,
            line: 0,
        }
    }

    fn send(&mut self, value: &serde_json::Value) -> Result<()> {
        let io = |e: std::io::Error| WorldError::Io {
            path: PathBuf::from("<standard output>"),
            cause: e,
        };
        writeln!(self.output, "{value}").map_err(io)?;
        self.output.flush().map_err(io)
    }

    fn bad(&self, reason: String) -> WorldError {
        WorldError::Flight {
            path: PathBuf::from(format!("<standard input, line {}>", self.line)),
            reason,
        }
    }

    /// Sends `pose` and reads back the image taken there.
    fn fly_to(&mut self, pose: &Pose) -> Result<Capture> {
        let mut next = serde_json::json!({ "x": pose.x, "y": pose.y, "z": pose.z });
        if let Some(geo) = &self.geo {
            let [lat, lon, alt] = geo.to_wgs84(pose);
            next["lat"] = lat.into();
            next["lon"] = lon.into();
            next["alt"] = alt.into();
        }
        self.send(&serde_json::json!({ "next": next }))?;
        let mut text = String::new();
        self.line += 1;
        let read = self
            .input
            .read_line(&mut text)
            .map_err(|e| WorldError::Io {
                path: PathBuf::from("<standard input>"),
                cause: e,
            })?;
        if read == 0 {
            return Err(self.bad(format!(
                "the vehicle closed its input before the image at {pose}"
            )));
        }
        let taken: Taken = serde_json::from_str(text.trim())
            .map_err(|e| self.bad(format!("not an image line ({e})")))?;
        let reported = match (taken.x, taken.y, taken.z, taken.lat, taken.lon, taken.alt) {
            (Some(x), Some(y), Some(z), None, None, None) => Pose::new(x, y, z),
            (None, None, None, Some(lat), Some(lon), Some(alt)) => match &self.geo {
                Some(geo) => geo.to_world(lat, lon, alt),
                None => return Err(self.bad("a WGS-84 pose needs the run's `geo`".into())),
            },
            _ => {
                return Err(self.bad(
                    "the pose is either `x, y, z` (world frame) or `lat, lon, alt` (WGS-84)".into(),
                ));
            }
        };
        let off = reported.distance(pose);
        if !off.is_finite() || off > ONLINE_POSE_TOLERANCE_M {
            return Err(self.bad(format!(
                "the image was taken at {reported}, {off:.1} m from the pose {pose} it was sent to (at most {ONLINE_POSE_TOLERANCE_M} m)"
            )));
        }
        let image = image::open(&taken.image).map_err(|cause| WorldError::Image {
            path: taken.image.clone(),
            cause,
        })?;
        Ok(resampled_capture(&self.camera, pose, &image))
    }
}

impl<R: BufRead, W: Write> Sensor for OnlineVehicle<R, W> {
    fn capture(&mut self, pose: &Pose) -> std::result::Result<Capture, SensorError> {
        self.fly_to(pose)
            .map_err(|e| SensorError::Device(Box::new(e)))
    }

    /// Tells the vehicle the mission is over: `{"done": true}`.
    fn mission_over(&mut self) -> std::result::Result<(), SensorError> {
        self.send(&serde_json::json!({ "done": true }))
            .map_err(|e| SensorError::Device(Box::new(e)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use image::{Rgb, RgbImage};
    use ipp_core::CameraConfig;
    use std::io::Cursor;

    fn camera() -> Camera {
        Camera::new(&CameraConfig {
            resolution: [8, 8],
            ..CameraConfig::default()
        })
        .unwrap()
    }

    #[test]
    fn poses_go_out_images_come_back_and_bad_lines_are_named() {
        let tmp = tempfile::tempdir().unwrap();
        let image = tmp.path().join("a.png");
        RgbImage::from_pixel(16, 16, Rgb([9, 9, 9]))
            .save(&image)
            .unwrap();
        let geo = GeoReference {
            origin: [50.7, 7.1, 60.0],
            heading_deg: 0.0,
        };
        let pose = Pose::new(30.0, 40.0, 10.0);
        let line = format!(
            "{{\"image\": {:?}, \"x\": 30.5, \"y\": 40.0, \"z\": 10.0}}\n",
            image
        );
        let mut sent = Vec::new();
        let mut vehicle = OnlineVehicle::new(Cursor::new(line), &mut sent, camera(), Some(geo));
        let capture = vehicle.capture(&pose).unwrap();
        assert_eq!(capture.image.dimensions(), (8, 8));
        assert_eq!(capture.pose, pose, "fused at the pose sent");
        vehicle.mission_over().unwrap();
        let sent = String::from_utf8(sent).unwrap();
        let lines: Vec<serde_json::Value> = sent
            .lines()
            .map(|l| serde_json::from_str(l).unwrap())
            .collect();
        assert_eq!(lines[0]["next"]["x"], 30.0);
        let [lat, _, _] = geo.to_wgs84(&pose);
        assert_eq!(lines[0]["next"]["lat"], lat);
        assert_eq!(lines[1]["done"], true);

        let cases = [
            ("".to_owned(), "closed its input"),
            ("not json\n".to_owned(), "line 1>: not an image line"),
            (
                format!("{{\"image\": {image:?}, \"x\": 90.0, \"y\": 40.0, \"z\": 10.0}}\n"),
                "60.0 m from the pose",
            ),
            (
                format!("{{\"image\": {image:?}, \"lat\": 50.7, \"lon\": 7.1, \"alt\": 70.0}}\n"),
                "needs the run's `geo`",
            ),
            (
                format!("{{\"image\": {image:?}, \"x\": 30.0, \"lat\": 50.7}}\n"),
                "either `x, y, z`",
            ),
        ];
        for (input, needle) in cases {
            let mut vehicle = OnlineVehicle::new(Cursor::new(input), Vec::new(), camera(), None);
            let err = vehicle.capture(&pose).unwrap_err().to_string();
            assert!(err.contains(needle), "{needle}: {err}");
        }
    }
}
