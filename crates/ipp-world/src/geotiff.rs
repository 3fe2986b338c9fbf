//! The geo-reference a GeoTIFF orthomosaic carries: where its top-left corner lies in
//! WGS-84 and which way its up direction points, so a survey over a real orthomosaic
//! needs no hand-measured `geo` section. The GeoTIFF tags read are ModelPixelScale
//! (33550), ModelTiepoint (33922) and the GeoKeyDirectory (34735), whose model type,
//! raster type and coordinate system keys say how to read the tie point: a UTM zone of
//! WGS-84 (EPSG 32601-32660 north, 32701-32760 south, converted with the `utm` crate) or
//! WGS-84 latitude and longitude (EPSG 4326). A raster whose rows run along grid north
//! is turned by the meridian convergence at its corner, which the heading returns
//! (about 1.5 degrees at Potsdam in UTM zone 33, 24 m over 900 m). A rotated or sheared
//! raster (ModelTransformation, 34264) is refused.

use crate::{Result, WorldError};
use ipp_core::GeoReference;
use std::path::Path;
use tiff::tags::Tag;

/// ModelPixelScaleTag, ModelTiepointTag, ModelTransformationTag, GeoKeyDirectoryTag.
const PIXEL_SCALE: u16 = 33550;
const TIEPOINT: u16 = 33922;
const TRANSFORMATION: u16 = 34264;
const GEO_KEYS: u16 = 34735;

/// GeoKey ids: GTModelTypeGeoKey, GTRasterTypeGeoKey, GeographicTypeGeoKey,
/// ProjectedCSTypeGeoKey.
const MODEL_TYPE: u16 = 1024;
const RASTER_TYPE: u16 = 1025;
const GEOGRAPHIC_TYPE: u16 = 2048;
const PROJECTED_TYPE: u16 = 3072;

/// EPSG code of WGS-84 latitude and longitude.
const EPSG_WGS84: u16 = 4326;

/// Where a GeoTIFF's top-left corner lies and how its raster is turned.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GeoTiffOrigin {
    /// Latitude and longitude of the raster's top-left corner (not its first pixel's
    /// centre), degrees, WGS-84.
    pub lat_lon: [f64; 2],
    /// Compass bearing of the raster's up direction, degrees clockwise from north.
    pub heading_deg: f64,
    /// Ground size of a pixel along the columns and rows, metres (projected rasters
    /// only; a geographic raster's pixels are degrees).
    pub pixel_size_m: Option<[f64; 2]>,
}

/// The coordinate system of a GeoTIFF's model space.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Model {
    /// A UTM zone of WGS-84.
    Utm { zone: u8, north: bool },
    /// WGS-84 longitude (x) and latitude (y), degrees.
    Geographic,
}

impl Model {
    /// Latitude and longitude of model point `(x, y)`.
    fn lat_lon(self, x: f64, y: f64) -> std::result::Result<[f64; 2], String> {
        match self {
            Model::Geographic => Ok([y, x]),
            Model::Utm { zone, north } => {
                // Any band letter of the hemisphere: the utm crate reads only which one.
                let letter = if north { 'N' } else { 'M' };
                utm::wsg84_utm_to_lat_lon(x, y, zone, letter)
                    .map(|(lat, lon)| [lat, lon])
                    .map_err(|e| format!("UTM point ({x}, {y}) of zone {zone}: {e:?}"))
            }
        }
    }
}

/// The geo-reference of the GeoTIFF at `path`; `Ok(None)` for a TIFF without GeoTIFF
/// tags, an error naming the file for tags this reader cannot follow.
pub fn read_geotiff_origin(path: &Path) -> Result<Option<GeoTiffOrigin>> {
    let bad = |reason: String| WorldError::GeoTiff {
        path: path.to_owned(),
        reason,
    };
    let mut decoder = crate::image_io::tiff_decoder(path)?;
    let Some(tie) = decoder
        .find_tag(Tag::Unknown(TIEPOINT))
        .map_err(WorldError::tiff(path))?
    else {
        if decoder
            .find_tag(Tag::Unknown(TRANSFORMATION))
            .map_err(WorldError::tiff(path))?
            .is_some()
        {
            return Err(bad(
                "its raster is placed by a ModelTransformation (rotated or sheared): only \
                 north-up rasters with a tie point and a pixel scale are read"
                    .to_owned(),
            ));
        }
        return Ok(None);
    };
    let tie = tie.into_f64_vec().map_err(WorldError::tiff(path))?;
    let scale = decoder
        .get_tag_f64_vec(Tag::Unknown(PIXEL_SCALE))
        .map_err(WorldError::tiff(path))?;
    let keys = decoder
        .get_tag_u16_vec(Tag::Unknown(GEO_KEYS))
        .map_err(WorldError::tiff(path))?;
    let Some(&[i, j, _, x, y, _]) = tie.get(..6) else {
        return Err(bad(format!(
            "ModelTiepoint has {} values, not 6",
            tie.len()
        )));
    };
    let Some(&[sx, sy]) = scale.get(..2) else {
        return Err(bad(format!(
            "ModelPixelScale has {} values, needs at least 2",
            scale.len()
        )));
    };
    if !(sx > 0.0 && sy > 0.0 && sx.is_finite() && sy.is_finite()) {
        return Err(bad(format!("ModelPixelScale ({sx}, {sy}) is not positive")));
    }
    let key = |id: u16| geo_key(&keys, id);
    let model = match (key(MODEL_TYPE), key(PROJECTED_TYPE), key(GEOGRAPHIC_TYPE)) {
        (Some(1), Some(code), _) => match code {
            32601..=32660 => Model::Utm {
                zone: (code - 32600) as u8,
                north: true,
            },
            32701..=32760 => Model::Utm {
                zone: (code - 32700) as u8,
                north: false,
            },
            _ => {
                return Err(bad(format!(
                    "its projection is EPSG {code}: only the WGS-84 UTM zones (EPSG \
                     32601-32660, 32701-32760) and WGS-84 latitude/longitude (EPSG 4326) \
                     are read; reproject it (gdalwarp -t_srs EPSG:326ZZ)"
                )));
            }
        },
        (Some(2), _, Some(EPSG_WGS84)) => Model::Geographic,
        (model, projected, geographic) => {
            return Err(bad(format!(
                "its GeoKeys (model type {model:?}, projected system {projected:?}, \
                 geographic system {geographic:?}) name no UTM zone of WGS-84 and not \
                 WGS-84 latitude/longitude"
            )));
        }
    };
    // The tie point ties raster (i, j) to model (x, y); a PixelIsPoint raster's raster
    // coordinates are pixel centres, so its corner lies half a pixel further out.
    let half = if key(RASTER_TYPE) == Some(2) {
        0.5
    } else {
        0.0
    };
    let corner = (x - (i + half) * sx, y + (j + half) * sy);
    let lat_lon = model.lat_lon(corner.0, corner.1).map_err(bad)?;
    // The raster's up direction is the model's +y: its bearing at the corner, from a
    // point 100 pixels up the model's y axis, placed in the corner's north-up frame
    // (x east, y south).
    let [up_lat, up_lon] = model
        .lat_lon(corner.0, corner.1 + 100.0 * sy)
        .map_err(bad)?;
    let north_up = GeoReference {
        origin: [lat_lon[0], lat_lon[1], 0.0],
        heading_deg: 0.0,
    };
    let up = north_up.to_world(up_lat, up_lon, 0.0);
    let heading_deg = up.x.atan2(-up.y).to_degrees();
    let pixel_size_m = matches!(model, Model::Utm { .. }).then_some([sx, sy]);
    Ok(Some(GeoTiffOrigin {
        lat_lon,
        heading_deg,
        pixel_size_m,
    }))
}

/// The value of GeoKey `id` stored in the directory itself (location 0), if any.
fn geo_key(keys: &[u16], id: u16) -> Option<u16> {
    keys.get(4..)?
        .chunks_exact(4)
        .find(|k| k[0] == id && k[1] == 0)
        .map(|k| k[3])
}

#[cfg(test)]
mod tests {
    use super::*;
    use tiff::encoder::{TiffEncoder, colortype};

    /// Writes a 4 x 3 RGB GeoTIFF with the given tags.
    fn geotiff(path: &Path, tie: &[f64], scale: &[f64], keys: &[u16]) {
        let file = std::fs::File::create(path).unwrap();
        let mut encoder = TiffEncoder::new(file).unwrap();
        let mut image = encoder.new_image::<colortype::RGB8>(4, 3).unwrap();
        let dir = image.encoder();
        dir.write_tag(Tag::Unknown(TIEPOINT), tie).unwrap();
        dir.write_tag(Tag::Unknown(PIXEL_SCALE), scale).unwrap();
        dir.write_tag(Tag::Unknown(GEO_KEYS), keys).unwrap();
        image.write_data(&[0u8; 4 * 3 * 3]).unwrap();
    }

    /// GeoKey directory of a projected raster in EPSG `code`, PixelIsArea.
    fn projected(code: u16) -> Vec<u16> {
        vec![
            1,
            1,
            0,
            3,
            MODEL_TYPE,
            0,
            1,
            1,
            RASTER_TYPE,
            0,
            1,
            1,
            PROJECTED_TYPE,
            0,
            1,
            code,
        ]
    }

    /// A UTM raster's corner and grid-north heading come back as the `utm` crate's
    /// forward projection of a known place puts them (Potsdam, zone 33 north), to
    /// 1e-6 degrees (the crate's inverse is good to about 2 cm).
    #[test]
    fn a_utm_geotiff_gives_its_corner_and_the_meridian_convergence() {
        let tmp = tempfile::tempdir().unwrap();
        let path = tmp.path().join("ortho.tif");
        let (lat, lon) = (52.40, 13.06);
        let (northing, easting, _) = utm::to_utm_wgs84(lat, lon, 33);
        // The tie point names pixel (2, 1) of a 0.05 m raster.
        geotiff(
            &path,
            &[2.0, 1.0, 0.0, easting + 0.1, northing - 0.05, 0.0],
            &[0.05, 0.05, 0.0],
            &projected(32633),
        );
        let o = read_geotiff_origin(&path).unwrap().unwrap();
        assert!(
            (o.lat_lon[0] - lat).abs() < 1e-6 && (o.lat_lon[1] - lon).abs() < 1e-6,
            "{o:?}"
        );
        // The raster's up direction is grid north, which west of the zone's 15 degree
        // meridian lies west of true north by the convergence atan(tan(dlon) sin(lat)).
        let convergence = ((lon - 15.0_f64).to_radians().tan() * lat.to_radians().sin())
            .atan()
            .to_degrees();
        assert!(convergence < -1.5, "{convergence}");
        assert!((o.heading_deg - convergence).abs() < 0.01, "{o:?}");
        assert_eq!(o.pixel_size_m, Some([0.05, 0.05]));
    }

    /// WGS-84 latitude/longitude rasters, PixelIsPoint corners, plain TIFFs and tags
    /// this reader cannot follow.
    #[test]
    fn geographic_plain_and_unreadable_geotiffs() {
        let tmp = tempfile::tempdir().unwrap();
        let path = tmp.path().join("ortho.tif");
        let keys = [
            1,
            1,
            0,
            3,
            MODEL_TYPE,
            0,
            1,
            2,
            RASTER_TYPE,
            0,
            1,
            2,
            GEOGRAPHIC_TYPE,
            0,
            1,
            4326,
        ];
        geotiff(
            &path,
            &[0.0, 0.0, 0.0, 7.1, 50.7, 0.0],
            &[1e-6, 1e-6, 0.0],
            &keys,
        );
        let o = read_geotiff_origin(&path).unwrap().unwrap();
        // PixelIsPoint: the corner is half a pixel up and left of the first centre.
        assert!((o.lat_lon[0] - (50.7 + 0.5e-6)).abs() < 1e-12, "{o:?}");
        assert!((o.lat_lon[1] - (7.1 - 0.5e-6)).abs() < 1e-12, "{o:?}");
        assert!(
            o.heading_deg.abs() < 1e-9 && o.pixel_size_m.is_none(),
            "{o:?}"
        );

        let plain = tmp.path().join("plain.tif");
        let file = std::fs::File::create(&plain).unwrap();
        TiffEncoder::new(file)
            .unwrap()
            .write_image::<colortype::RGB8>(2, 2, &[0u8; 12])
            .unwrap();
        assert_eq!(read_geotiff_origin(&plain).unwrap(), None);

        geotiff(
            &path,
            &[0.0, 0.0, 0.0, 1.0, 2.0, 0.0],
            &[0.1, 0.1, 0.0],
            &projected(25833),
        );
        let err = read_geotiff_origin(&path).unwrap_err().to_string();
        assert!(
            err.contains("ortho.tif") && err.contains("EPSG 25833"),
            "{err}"
        );
        geotiff(
            &path,
            &[0.0, 0.0, 0.0, 1.0, 2.0, 0.0],
            &[0.0, 0.1, 0.0],
            &projected(32633),
        );
        let err = read_geotiff_origin(&path).unwrap_err().to_string();
        assert!(err.contains("not positive"), "{err}");
    }
}
