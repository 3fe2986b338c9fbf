//! A real flight replayed: the images a UAV took and the poses it took them at, read
//! from a folder, served through the [`Sensor`] trait so the mapper fuses them like
//! the simulator's. The folder holds the images and `poses.csv`, one row per image in
//! flight order, with the header `image,x,y,z` (world frame, metres) or
//! `image,lat,lon,alt` (WGS-84 degrees and ellipsoidal metres, turned into the world
//! frame by the run's [`GeoReference`]); without `poses.csv` the JPEG images' EXIF GPS
//! tags (latitude, longitude, altitude) give the poses, the images in file-name order. Each image is resampled to the camera's
//! resolution, so that, taken from its pose with the camera's field of view, it covers
//! the pose's footprint at the world's ground resolution. A replayed flight has no
//! oracle: its labels come from a person.

use crate::{Result, WorldError};
use image::imageops::FilterType;
use image::{DynamicImage, RgbImage};
use ipp_core::{Camera, Capture, GeoReference, Pose, Sensor, SensorError};
use std::path::{Path, PathBuf};

/// The name of a flight folder's pose table.
pub const FLIGHT_POSES: &str = "poses.csv";

/// One image of a flight and where it was taken.
#[derive(Debug, Clone, PartialEq)]
pub struct FlightImage {
    /// The image file.
    pub path: PathBuf,
    /// Where it was taken, in the world frame.
    pub pose: Pose,
}

/// A flight read from its folder (see the module docs).
#[derive(Debug, Clone)]
pub struct ReplayedFlight {
    folder: PathBuf,
    images: Vec<FlightImage>,
    camera: Camera,
}

impl ReplayedFlight {
    /// Reads `folder/poses.csv`; `geo` turns WGS-84 rows into world poses (a WGS-84
    /// table without it is an error). Every named image must exist; a row that is not
    /// three finite numbers after its file name is an error naming the line.
    pub fn open(folder: &Path, camera: Camera, geo: Option<&GeoReference>) -> Result<Self> {
        let table = folder.join(FLIGHT_POSES);
        if !table.is_file() {
            let images = exif_flight(folder, geo)?;
            return Ok(Self {
                folder: folder.to_path_buf(),
                images,
                camera,
            });
        }
        let bad = |reason: String| WorldError::Flight {
            path: table.clone(),
            reason,
        };
        let mut reader = csv::Reader::from_path(&table).map_err(|e| bad(e.to_string()))?;
        let header: Vec<String> = reader
            .headers()
            .map_err(|e| bad(e.to_string()))?
            .iter()
            .map(|h| h.trim().to_lowercase())
            .collect();
        let wgs84 = match header.iter().map(String::as_str).collect::<Vec<_>>()[..] {
            ["image", "x", "y", "z"] => false,
            ["image", "lat", "lon", "alt"] => true,
            _ => {
                return Err(bad(format!(
                    "header {header:?}: expected `image,x,y,z` (world frame) or `image,lat,lon,alt` (WGS-84)"
                )));
            }
        };
        let geo = match (wgs84, geo) {
            (true, None) => {
                return Err(bad(
                    "WGS-84 rows need the run's `geo` section to place them in the world".into(),
                ));
            }
            (_, geo) => geo,
        };
        let mut images = Vec::new();
        for (i, row) in reader.records().enumerate() {
            let line = i + 2;
            let row = row.map_err(|e| bad(format!("line {line}: {e}")))?;
            let number = |k: usize| -> Result<f64> {
                row.get(k)
                    .and_then(|v| v.trim().parse::<f64>().ok())
                    .filter(|v| v.is_finite())
                    .ok_or_else(|| {
                        bad(format!(
                            "line {line}: column {} is not a finite number",
                            header[k]
                        ))
                    })
            };
            let (a, b, c) = (number(1)?, number(2)?, number(3)?);
            let pose = match geo {
                Some(geo) if wgs84 => geo.to_world(a, b, c),
                _ => Pose::new(a, b, c),
            };
            let path = folder.join(row.get(0).unwrap_or_default().trim());
            if !path.is_file() {
                return Err(WorldError::MissingFile {
                    what: "flight image",
                    path,
                });
            }
            images.push(FlightImage { path, pose });
        }
        if images.is_empty() {
            return Err(bad("lists no image".into()));
        }
        Ok(Self {
            folder: folder.to_path_buf(),
            images,
            camera,
        })
    }

    /// The flight's images in flight order.
    #[must_use]
    pub fn images(&self) -> &[FlightImage] {
        &self.images
    }

    /// The poses the images were taken at, in flight order.
    #[must_use]
    pub fn poses(&self) -> Vec<Pose> {
        self.images.iter().map(|i| i.pose).collect()
    }
}

/// Whether `folder` holds a flight: its `poses.csv`, or JPEG images to read EXIF GPS from.
#[must_use]
pub fn has_flight(folder: &Path) -> bool {
    folder.join(FLIGHT_POSES).is_file() || jpegs(folder).is_ok_and(|j| !j.is_empty())
}

/// The JPEG files of `folder`, in file-name order.
fn jpegs(folder: &Path) -> Result<Vec<PathBuf>> {
    let mut files = Vec::new();
    for entry in std::fs::read_dir(folder).map_err(WorldError::io(folder))? {
        let path = entry.map_err(WorldError::io(folder))?.path();
        let jpeg = path
            .extension()
            .and_then(|e| e.to_str())
            .is_some_and(|e| e.eq_ignore_ascii_case("jpg") || e.eq_ignore_ascii_case("jpeg"));
        if jpeg {
            files.push(path);
        }
    }
    files.sort();
    Ok(files)
}

/// A flight without `poses.csv`: each JPEG of `folder` at the position of its EXIF GPS
/// tags, placed in the world by `geo`.
fn exif_flight(folder: &Path, geo: Option<&GeoReference>) -> Result<Vec<FlightImage>> {
    let table = folder.join(FLIGHT_POSES);
    let files = jpegs(folder)?;
    if files.is_empty() {
        return Err(WorldError::MissingFile {
            what: "flight pose table (and no JPEG images with GPS tags)",
            path: table,
        });
    }
    let geo = geo.ok_or_else(|| WorldError::Flight {
        path: folder.to_path_buf(),
        reason: "GPS positions of the images need the run's `geo` to place them in the world"
            .into(),
    })?;
    files
        .into_iter()
        .map(|path| {
            let [lat, lon, alt] = gps_position(&path)?;
            Ok(FlightImage {
                pose: geo.to_world(lat, lon, alt),
                path,
            })
        })
        .collect()
}

/// Latitude and longitude (degrees, signed by their references) and altitude (metres,
/// negative below sea level) of a JPEG's EXIF GPS tags.
fn gps_position(path: &Path) -> Result<[f64; 3]> {
    use exif::{In, Tag, Value};
    let bad = |reason: String| WorldError::Flight {
        path: path.to_owned(),
        reason,
    };
    let file = std::fs::File::open(path).map_err(WorldError::io(path))?;
    let exif = exif::Reader::new()
        .read_from_container(&mut std::io::BufReader::new(file))
        .map_err(|e| bad(format!("no EXIF GPS position ({e})")))?;
    let field = |tag: Tag| {
        exif.get_field(tag, In::PRIMARY)
            .map(|f| &f.value)
            .ok_or_else(|| bad(format!("no EXIF tag {tag}")))
    };
    let rationals = |tag: Tag| match field(tag)? {
        Value::Rational(v) => Ok(v.iter().map(exif::Rational::to_f64).collect::<Vec<_>>()),
        _ => Err(bad(format!("EXIF tag {tag} is not a rational"))),
    };
    let reference = |tag: Tag| match field(tag)? {
        Value::Ascii(v) => Ok(v.first().and_then(|s| s.first()).copied().unwrap_or(b' ')),
        _ => Err(bad(format!("EXIF tag {tag} is not text"))),
    };
    let degrees = |value: Tag, sign: Tag, negative: u8| -> Result<f64> {
        let [d, m, s] = rationals(value)?[..] else {
            return Err(bad(format!(
                "EXIF tag {value} is not degrees, minutes, seconds"
            )));
        };
        let magnitude = d + m / 60.0 + s / 3600.0;
        Ok(if reference(sign)? == negative {
            -magnitude
        } else {
            magnitude
        })
    };
    let lat = degrees(Tag::GPSLatitude, Tag::GPSLatitudeRef, b'S')?;
    let lon = degrees(Tag::GPSLongitude, Tag::GPSLongitudeRef, b'W')?;
    let alt = rationals(Tag::GPSAltitude)?.first().copied().unwrap_or(0.0);
    let below = matches!(field(Tag::GPSAltitudeRef), Ok(Value::Byte(v)) if v.first() == Some(&1));
    let position = [lat, lon, if below { -alt } else { alt }];
    if position.iter().all(|v| v.is_finite()) {
        Ok(position)
    } else {
        Err(bad(format!("EXIF GPS position {position:?} is not finite")))
    }
}

/// Writes `rgb` as a JPEG (quality 95) whose EXIF GPS tags hold `lat, lon, alt` (degrees,
/// metres) as cameras write them: degrees, minutes and seconds (to the microsecond) with
/// their hemisphere, and the altitude to the millimetre with its sign as a reference. A
/// simulated flight written this way is read back as a camera's photos would be.
pub fn write_geotagged_jpeg(path: &Path, rgb: &RgbImage, [lat, lon, alt]: [f64; 3]) -> Result<()> {
    use exif::experimental::Writer;
    use exif::{Field, In, Rational, Tag, Value};
    let bad = |reason: String| WorldError::Flight {
        path: path.to_owned(),
        reason,
    };
    if !(-90.0..=90.0).contains(&lat) || !(-180.0..=180.0).contains(&lon) || !alt.is_finite() {
        return Err(bad(format!(
            "GPS position {:?} is not a WGS-84 position",
            [lat, lon, alt]
        )));
    }
    // Whole degrees and minutes, the seconds in millionths: a camera's resolution.
    let dms = |v: f64| {
        let v = v.abs();
        let (degrees, minutes) = (v.trunc(), (v.fract() * 60.0).trunc());
        let micro = ((v * 3600.0 - degrees * 3600.0 - minutes * 60.0) * 1e6).round();
        Value::Rational(vec![
            Rational::from((degrees as u32, 1)),
            Rational::from((minutes as u32, 1)),
            Rational::from((micro as u32, 1_000_000)),
        ])
    };
    let text = |s: &str| Value::Ascii(vec![s.as_bytes().to_vec()]);
    let fields = [
        (Tag::GPSLatitudeRef, text(if lat < 0.0 { "S" } else { "N" })),
        (Tag::GPSLatitude, dms(lat)),
        (
            Tag::GPSLongitudeRef,
            text(if lon < 0.0 { "W" } else { "E" }),
        ),
        (Tag::GPSLongitude, dms(lon)),
        (Tag::GPSAltitudeRef, Value::Byte(vec![u8::from(alt < 0.0)])),
        (
            Tag::GPSAltitude,
            Value::Rational(vec![Rational::from((
                (alt.abs() * 1000.0).round() as u32,
                1000,
            ))]),
        ),
    ]
    .map(|(tag, value)| Field {
        tag,
        ifd_num: In::PRIMARY,
        value,
    });
    let mut writer = Writer::new();
    for f in &fields {
        writer.push_field(f);
    }
    let mut tiff = std::io::Cursor::new(Vec::new());
    writer
        .write(&mut tiff, false)
        .map_err(|e| bad(format!("cannot write the EXIF tags ({e})")))?;
    let mut jpeg = Vec::new();
    image::codecs::jpeg::JpegEncoder::new_with_quality(&mut jpeg, 95)
        .encode_image(rgb)
        .map_err(WorldError::image(path))?;
    // SOI, then the APP1 segment with the EXIF data, then the rest of the JPEG.
    let payload = [b"Exif\0\0".as_slice(), tiff.get_ref()].concat();
    let length = u16::try_from(payload.len() + 2)
        .map_err(|_| bad("the EXIF tags do not fit one JPEG segment".into()))?
        .to_be_bytes();
    let file = [&jpeg[..2], &[0xFF, 0xE1], &length, &payload, &jpeg[2..]].concat();
    ipp_core::fsutil::write_atomic_bytes(path, &file).map_err(WorldError::io(path))
}

/// A real camera's `image` taken at `pose` as the capture of `camera`: resampled to the
/// camera's resolution, so that it covers the pose's footprint at the camera's ground
/// resolution (the real camera's field of view must be the configured one).
pub(crate) fn resampled_capture(camera: &Camera, pose: &Pose, image: &DynamicImage) -> Capture {
    let [w, h] = camera
        .resolution()
        .map(|n| u32::try_from(n).unwrap_or(u32::MAX));
    let footprint = camera.footprint(pose);
    Capture {
        pose: *pose,
        gsd: [
            footprint.width() / f64::from(w),
            footprint.height() / f64::from(h),
        ],
        footprint,
        image: image.resize_exact(w, h, FilterType::Triangle).into_rgb8(),
    }
}

impl Sensor for ReplayedFlight {
    /// The flight's image taken at `pose` (a pose of [`Self::poses`]), resampled to the
    /// camera's resolution.
    fn capture(&mut self, pose: &Pose) -> std::result::Result<Capture, SensorError> {
        let taken = self
            .images
            .iter()
            .find(|i| i.pose.distance(pose) < 1e-6)
            .ok_or_else(|| {
                SensorError::Device(
                    format!(
                        "the flight in {} has no image taken at {pose}",
                        self.folder.display()
                    )
                    .into(),
                )
            })?;
        let image = image::open(&taken.path).map_err(|e| {
            SensorError::Device(format!("flight image {}: {e}", taken.path.display()).into())
        })?;
        Ok(resampled_capture(&self.camera, pose, &image))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use image::Rgb;
    use ipp_core::CameraConfig;

    fn camera() -> Camera {
        Camera::new(&CameraConfig {
            resolution: [8, 8],
            ..CameraConfig::default()
        })
        .unwrap()
    }

    fn folder(poses_csv: &str) -> tempfile::TempDir {
        let tmp = tempfile::tempdir().unwrap();
        RgbImage::from_fn(16, 16, |x, _| Rgb([(x * 16) as u8, 0, 0]))
            .save(tmp.path().join("a.png"))
            .unwrap();
        std::fs::write(tmp.path().join(FLIGHT_POSES), poses_csv).unwrap();
        tmp
    }

    #[test]
    fn a_flight_serves_its_images_at_its_poses_resampled_to_the_camera() {
        let tmp = folder("image,x,y,z\na.png,30,40,10\n");
        let mut flight = ReplayedFlight::open(tmp.path(), camera(), None).unwrap();
        assert_eq!(flight.poses(), vec![Pose::new(30.0, 40.0, 10.0)]);
        let capture = flight.capture(&Pose::new(30.0, 40.0, 10.0)).unwrap();
        assert_eq!(capture.image.dimensions(), (8, 8));
        // The source's left-to-right ramp survives the resampling.
        let red: Vec<u8> = (0..8).map(|x| capture.image.get_pixel(x, 0).0[0]).collect();
        assert!(red.windows(2).all(|w| w[0] < w[1]), "{red:?}");
        assert!(
            flight
                .label(&Pose::new(30.0, 40.0, 10.0))
                .unwrap()
                .is_none()
        );
        let elsewhere = flight.capture(&Pose::new(31.0, 40.0, 10.0)).unwrap_err();
        assert!(
            elsewhere.to_string().contains("no image taken at"),
            "{elsewhere}"
        );

        let geo = GeoReference {
            origin: [50.7, 7.1, 60.0],
            heading_deg: 0.0,
        };
        let [lat, lon, alt] = geo.to_wgs84(&Pose::new(30.0, 40.0, 10.0));
        let tmp = folder(&format!("image,lat,lon,alt\na.png,{lat},{lon},{alt}\n"));
        let flight = ReplayedFlight::open(tmp.path(), camera(), Some(&geo)).unwrap();
        assert!(flight.poses()[0].distance(&Pose::new(30.0, 40.0, 10.0)) < 1e-6);
    }

    #[test]
    fn jpegs_with_gps_tags_need_no_pose_table() {
        let geo = GeoReference {
            origin: [-33.9, 151.2, 12.0],
            heading_deg: 0.0,
        };
        let tmp = tempfile::tempdir().unwrap();
        let poses = [Pose::new(30.0, 40.0, 10.0), Pose::new(60.0, 40.0, 10.0)];
        for (i, pose) in poses.iter().enumerate() {
            let rgb = RgbImage::from_pixel(16, 16, Rgb([100, 50, 25]));
            write_geotagged_jpeg(
                &tmp.path().join(format!("DJI_{i:04}.JPG")),
                &rgb,
                geo.to_wgs84(pose),
            )
            .unwrap();
        }
        assert!(has_flight(tmp.path()));
        let mut flight = ReplayedFlight::open(tmp.path(), camera(), Some(&geo)).unwrap();
        for (read, pose) in flight.poses().iter().zip(&poses) {
            // Seconds to the microsecond and altitude to the millimetre: about 3 cm.
            assert!(read.distance(pose) < 0.05, "{read} against {pose}");
        }
        let at = flight.poses()[1];
        assert_eq!(flight.capture(&at).unwrap().image.dimensions(), (8, 8));
        let without = ReplayedFlight::open(tmp.path(), camera(), None).unwrap_err();
        assert!(
            without.to_string().contains("need the run's `geo`"),
            "{without}"
        );
        // A JPEG without GPS tags is named.
        image::RgbImage::new(4, 4)
            .save(tmp.path().join("DJI_0002.jpg"))
            .unwrap();
        let untagged = ReplayedFlight::open(tmp.path(), camera(), Some(&geo)).unwrap_err();
        assert!(untagged.to_string().contains("DJI_0002.jpg"), "{untagged}");
    }

    #[test]
    fn bad_pose_tables_are_named() {
        let cases = [
            ("image,east,north\na.png,1,2\n", "expected `image,x,y,z`"),
            ("image,x,y,z\na.png,1,two,3\n", "line 2: column y"),
            ("image,x,y,z\nb.png,1,2,3\n", "b.png"),
            ("image,x,y,z\n", "lists no image"),
            ("image,lat,lon,alt\na.png,50,7,60\n", "need the run's `geo`"),
        ];
        for (table, needle) in cases {
            let tmp = folder(table);
            let err = ReplayedFlight::open(tmp.path(), camera(), None)
                .unwrap_err()
                .to_string();
            assert!(err.contains(needle), "{table:?}: {err}");
        }
    }
}
