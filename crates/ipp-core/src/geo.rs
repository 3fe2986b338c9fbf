//! [`GeoReference`]: where the world frame lies on the Earth, so that poses become
//! WGS-84 coordinates a ground station flies (and GPS positions become poses). The
//! world frame is local: metres from the orthomosaic's top-left corner, `x` along the
//! image columns, `y` along the rows; the reference places that corner in WGS-84 and
//! turns the frame by the compass bearing of the image's up direction. The conversion
//! goes through the local east-north-up tangent plane at the corner (`map_3d`, via
//! ECEF), exact to millimetres over the few kilometres a survey spans.

use crate::{ConfigError, Pose};
use map_3d::Ellipsoid;
use serde::{Deserialize, Serialize};

/// The world frame's place on the Earth (YAML section `geo`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GeoReference {
    /// The world origin (the orthomosaic's top-left corner): latitude and longitude in
    /// degrees, ellipsoidal altitude of the ground there in metres (WGS-84).
    pub origin: [f64; 3],
    /// Compass bearing of the image's up direction (the world's -y axis), degrees
    /// clockwise from north; 0 puts north up and east right.
    #[serde(default)]
    pub heading_deg: f64,
}

impl GeoReference {
    /// Checks latitude, longitude, altitude and heading; keys are relative to the section.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let [lat, lon, alt] = self.origin;
        if !(-90.0..=90.0).contains(&lat) || !(-180.0..=180.0).contains(&lon) || !alt.is_finite() {
            return Err(ConfigError::new(
                "origin",
                self.origin,
                "must be [latitude in -90..=90, longitude in -180..=180, a finite altitude in metres]",
            ));
        }
        if !self.heading_deg.is_finite() {
            return Err(ConfigError::new(
                "heading_deg",
                self.heading_deg,
                "must be a finite bearing in degrees",
            ));
        }
        Ok(())
    }

    /// East and north metres of the world offset `(x, y)` from the origin.
    fn east_north(&self, x: f64, y: f64) -> (f64, f64) {
        let (sin, cos) = self.heading_deg.to_radians().sin_cos();
        // Image up (-y) points along the bearing, image right (+x) 90 degrees clockwise of it.
        (x * cos - y * sin, -x * sin - y * cos)
    }

    /// WGS-84 latitude and longitude (degrees) and ellipsoidal altitude (metres) of the
    /// world-frame pose `pose` (its `z` is the height above the ground at the origin).
    #[must_use]
    pub fn to_wgs84(&self, pose: &Pose) -> [f64; 3] {
        let [lat0, lon0, alt0] = self.origin;
        let (east, north) = self.east_north(pose.x, pose.y);
        let (lat, lon, alt) = map_3d::enu2geodetic(
            east,
            north,
            pose.z,
            lat0.to_radians(),
            lon0.to_radians(),
            alt0,
            Ellipsoid::WGS84,
        );
        [lat.to_degrees(), lon.to_degrees(), alt]
    }

    /// The world-frame pose of a WGS-84 position (the inverse of [`Self::to_wgs84`]).
    #[must_use]
    pub fn to_world(&self, lat: f64, lon: f64, alt: f64) -> Pose {
        let [lat0, lon0, alt0] = self.origin;
        let (east, north, up) = map_3d::geodetic2enu(
            lat.to_radians(),
            lon.to_radians(),
            alt,
            lat0.to_radians(),
            lon0.to_radians(),
            alt0,
            Ellipsoid::WGS84,
        );
        // The rotation of `east_north` is orthonormal: its inverse is its transpose.
        let (sin, cos) = self.heading_deg.to_radians().sin_cos();
        Pose::new(east * cos - north * sin, -east * sin - north * cos, up)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn east_is_right_and_south_is_down_at_heading_zero() {
        let geo = GeoReference {
            origin: [50.7, 7.1, 60.0],
            heading_deg: 0.0,
        };
        let [lat0, lon0, _] = geo.to_wgs84(&Pose::new(0.0, 0.0, 0.0));
        assert!((lat0 - 50.7).abs() < 1e-12 && (lon0 - 7.1).abs() < 1e-12);
        // 1 km east and 1 km south: a degree of latitude is about 111.2 km, one of
        // longitude at 50.7 degrees about 70.6 km.
        let [lat, lon, alt] = geo.to_wgs84(&Pose::new(1000.0, 1000.0, 30.0));
        assert!((lat0 - lat - 1000.0 / 111_200.0).abs() < 2e-5, "{lat}");
        assert!((lon - lon0 - 1000.0 / 70_600.0).abs() < 2e-4, "{lon}");
        // The tangent plane lies below the ellipsoid 1.4 km away by about 0.16 m.
        assert!((alt - 90.0).abs() < 0.2, "{alt}");
    }

    #[test]
    fn a_turned_frame_round_trips() {
        for heading_deg in [0.0, 90.0, 33.0, -140.0] {
            let geo = GeoReference {
                origin: [-33.9, 151.2, 12.0],
                heading_deg,
            };
            let pose = Pose::new(250.0, 80.0, 30.0);
            let [lat, lon, alt] = geo.to_wgs84(&pose);
            let back = geo.to_world(lat, lon, alt);
            assert!(back.distance(&pose) < 1e-6, "{heading_deg}: {back}");
        }
        // At heading 90 the image's up points east: the world's -y axis.
        let east_up = GeoReference {
            origin: [0.0, 0.0, 0.0],
            heading_deg: 90.0,
        };
        let [lat, lon, _] = east_up.to_wgs84(&Pose::new(0.0, -100.0, 0.0));
        assert!(lat.abs() < 1e-9 && lon > 0.0, "{lat} {lon}");
    }

    #[test]
    fn out_of_range_references_are_named() {
        let bad = GeoReference {
            origin: [91.0, 0.0, 0.0],
            heading_deg: 0.0,
        };
        assert!(bad.validate().unwrap_err().to_string().contains("origin"));
        let nan = GeoReference {
            origin: [0.0, 0.0, 0.0],
            heading_deg: f64::NAN,
        };
        assert!(
            nan.validate()
                .unwrap_err()
                .to_string()
                .contains("heading_deg")
        );
    }
}
