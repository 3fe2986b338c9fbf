//! Reading and writing the images of worlds and datasets: RGB images, label images
//! (palette colours or class indices) and fast PNGs.

use crate::config::{AnnoFormat, MAX_IMAGE_SIDE};
use crate::{Result, WorldError};
use image::codecs::png::{CompressionType, FilterType as PngFilter, PngEncoder};
use image::{GrayImage, ImageDecoder, ImageEncoder, Rgb, RgbImage};
use ipp_core::fsutil::write_atomic_with;
use ipp_core::memory::check_fits_in_memory;
use ipp_core::{ColourTable, Palette};
use std::fs::File;
use std::path::Path;

/// Decodes an image of up to [`MAX_IMAGE_SIDE`] px a side, as large as the memory
/// available now allows (the image crate's default 512 MiB cap would refuse a valid
/// 14,000 px orthomosaic); a larger one is refused before decoding, naming its size.
pub(crate) fn open_image(path: &Path, what: &'static str) -> Result<image::DynamicImage> {
    decode_image(image_reader(path, what)?, path, what)
}

/// [`open_image`] with the reader already made.
fn decode_image(
    mut reader: image::ImageReader<std::io::BufReader<File>>,
    path: &Path,
    what: &'static str,
) -> Result<image::DynamicImage> {
    reader.no_limits();
    let decoder = reader.into_decoder().map_err(WorldError::image(path))?;
    let (width, height) = decoder.dimensions();
    check_size(path, what, width, height, decoder.total_bytes())?;
    image::DynamicImage::from_decoder(decoder).map_err(WorldError::image(path))
}

/// A reader of the image at `path` that knows its format, or why there is none.
fn image_reader(
    path: &Path,
    what: &'static str,
) -> Result<image::ImageReader<std::io::BufReader<File>>> {
    if !path.is_file() {
        return Err(WorldError::MissingFile {
            what,
            path: path.to_owned(),
        });
    }
    image::ImageReader::open(path)
        .map_err(WorldError::io(path))?
        .with_guessed_format()
        .map_err(WorldError::io(path))
}

/// Refuses an image of `width` x `height` px needing `bytes` to decode when a side
/// exceeds [`MAX_IMAGE_SIDE`] or the memory available now cannot hold it.
fn check_size(path: &Path, what: &str, width: u32, height: u32, bytes: u64) -> Result<()> {
    let too_large = |reason: String| WorldError::TooLarge {
        path: path.to_owned(),
        reason,
    };
    if width.max(height) > MAX_IMAGE_SIDE {
        return Err(too_large(format!(
            "{width} x {height} px: a side exceeds the {MAX_IMAGE_SIDE} px this tool reads"
        )));
    }
    check_fits_in_memory(
        &format!("decoding this {width} x {height} px {what}"),
        bytes,
    )
    .map_err(too_large)
}

/// Reads an orthomosaic and makes `bands` (0-based; default the first three, a grey
/// image's one band three times) its red, green and blue. A TIFF of bands the image
/// crate has no colour type for (grey with extra bands: a multispectral mosaic) is
/// read with the tiff crate. 16-bit samples become 8-bit as round(v / 257), the image
/// crate's own 16-to-8-bit scale: the full 16-bit range onto 0..=255.
pub(crate) fn read_orthomosaic(path: &Path, bands: Option<[usize; 3]>) -> Result<RgbImage> {
    let reader = image_reader(path, "orthomosaic")?;
    let raster = if reader.format() == Some(image::ImageFormat::Tiff) && needs_band_reader(path)? {
        read_tiff_bands(path)?
    } else {
        Bands::from_image(decode_image(reader, path, "orthomosaic")?, path)?
    };
    raster.into_rgb(bands, path)
}

/// The samples of an orthomosaic, `count` bands per pixel.
struct Bands {
    width: u32,
    height: u32,
    count: usize,
    /// One plane per band (a planar TIFF) instead of the bands of a pixel side by side.
    planar: bool,
    samples: Samples,
}

enum Samples {
    U8(Vec<u8>),
    U16(Vec<u16>),
}

impl Bands {
    /// Checks that `samples` holds `count` bands of every pixel, so indexing cannot fail.
    fn new(
        width: u32,
        height: u32,
        count: usize,
        planar: bool,
        samples: Samples,
        path: &Path,
    ) -> Result<Self> {
        let expected = width as usize * height as usize * count;
        let found = match &samples {
            Samples::U8(v) => v.len(),
            Samples::U16(v) => v.len(),
        };
        if found != expected || count == 0 {
            return Err(WorldError::Samples {
                path: path.to_owned(),
                reason: format!(
                    "decoded {found} samples where {width} x {height} px of {count} band(s) are {expected}"
                ),
            });
        }
        Ok(Self {
            width,
            height,
            count,
            planar,
            samples,
        })
    }

    /// The channels of an image the image crate decoded; float images through its own
    /// conversion to 8-bit RGB.
    fn from_image(img: image::DynamicImage, path: &Path) -> Result<Self> {
        use image::DynamicImage as D;
        let (width, height) = (img.width(), img.height());
        let count = usize::from(img.color().channel_count());
        let (count, samples) = match img {
            D::ImageLuma8(i) => (count, Samples::U8(i.into_raw())),
            D::ImageLumaA8(i) => (count, Samples::U8(i.into_raw())),
            D::ImageRgb8(i) => (count, Samples::U8(i.into_raw())),
            D::ImageRgba8(i) => (count, Samples::U8(i.into_raw())),
            D::ImageLuma16(i) => (count, Samples::U16(i.into_raw())),
            D::ImageLumaA16(i) => (count, Samples::U16(i.into_raw())),
            D::ImageRgb16(i) => (count, Samples::U16(i.into_raw())),
            D::ImageRgba16(i) => (count, Samples::U16(i.into_raw())),
            other => (3, Samples::U8(other.into_rgb8().into_raw())),
        };
        Self::new(width, height, count, false, samples, path)
    }

    /// The three `bands` as an RGB image; a band the image lacks names the file.
    fn into_rgb(self, bands: Option<[usize; 3]>, path: &Path) -> Result<RgbImage> {
        let Self {
            width,
            height,
            count,
            planar,
            samples,
        } = self;
        let chosen = bands.unwrap_or(if count >= 3 { [0, 1, 2] } else { [0; 3] });
        if let Some(&band) = chosen.iter().find(|&&b| b >= count) {
            return Err(WorldError::BandOutOfRange {
                path: path.to_owned(),
                band,
                count,
            });
        }
        let pixels = width as usize * height as usize;
        let at = |px: usize, band: usize| {
            if planar {
                band * pixels + px
            } else {
                px * count + band
            }
        };
        let pick = |x: u32, y: u32| y as usize * width as usize + x as usize;
        match samples {
            // An RGB image read as it is: no copy.
            Samples::U8(v) if count == 3 && !planar && chosen == [0, 1, 2] => {
                RgbImage::from_raw(width, height, v).ok_or_else(|| WorldError::Samples {
                    path: path.to_owned(),
                    reason: "RGB samples do not fill the image".to_owned(),
                })
            }
            Samples::U8(v) => Ok(RgbImage::from_fn(width, height, |x, y| {
                Rgb(chosen.map(|b| v[at(pick(x, y), b)]))
            })),
            Samples::U16(v) => Ok(RgbImage::from_fn(width, height, |x, y| {
                Rgb(chosen.map(|b| to_8_bit(v[at(pick(x, y), b)])))
            })),
        }
    }
}

/// round(v / 257): 65535 -> 255, with the image crate's rounding.
fn to_8_bit(v: u16) -> u8 {
    ((u32::from(v) * 255 + 32_767) / 65_535) as u8
}

/// The tiff crate's decoder for `path`, without its 256 MiB buffer cap ([`check_size`]
/// checks the image against the memory available instead).
pub(crate) fn tiff_decoder(
    path: &Path,
) -> Result<tiff::decoder::Decoder<std::io::BufReader<File>>> {
    let file = File::open(path).map_err(WorldError::io(path))?;
    Ok(tiff::decoder::Decoder::new(std::io::BufReader::new(file))
        .map_err(WorldError::tiff(path))?
        .with_limits(tiff::decoder::Limits::unlimited()))
}

/// Whether a TIFF holds bands the image crate has no colour type for: grey with
/// extra bands, as multispectral mosaics are stored.
fn needs_band_reader(path: &Path) -> Result<bool> {
    Ok(matches!(
        tiff_decoder(path)?.colortype(),
        Ok(tiff::ColorType::Multiband { .. })
    ))
}

/// Every band of a TIFF, 8 or 16 bits unsigned, pixel-interleaved or planar.
fn read_tiff_bands(path: &Path) -> Result<Bands> {
    use tiff::decoder::{DecodingResult, DecodingSampleType};
    let err = |cause| WorldError::Tiff {
        path: path.to_owned(),
        cause,
    };
    let mut decoder = tiff_decoder(path)?;
    let (width, height) = decoder.dimensions().map_err(err)?;
    let colour = decoder.colortype().map_err(err)?;
    let (count, depth) = (colour.num_samples(), colour.bit_depth());
    let layout = decoder.image_buffer_layout().map_err(err)?;
    let bytes = match (depth, layout.sample_type) {
        (8, Some(DecodingSampleType::U8)) => 1,
        (16, Some(DecodingSampleType::U16)) => 2,
        (_, kind) => {
            return Err(WorldError::Samples {
                path: path.to_owned(),
                reason: format!(
                    "{depth}-bit samples of type {kind:?}: the bands of an orthomosaic must be 8- or 16-bit unsigned integers"
                ),
            });
        }
    };
    let total = u64::from(width) * u64::from(height) * u64::from(count) * bytes;
    check_size(path, "orthomosaic", width, height, total)?;
    let mut result = DecodingResult::U8(Vec::new());
    decoder.read_image_to_buffer(&mut result).map_err(err)?;
    let samples = match result {
        DecodingResult::U8(v) => Samples::U8(v),
        DecodingResult::U16(v) => Samples::U16(v),
        _ => {
            return Err(WorldError::Samples {
                path: path.to_owned(),
                reason: "decoded samples other than 8- or 16-bit unsigned integers".to_owned(),
            });
        }
    };
    let planar = layout.planes > 1;
    Bands::new(width, height, usize::from(count), planar, samples, path)
}

pub(crate) fn read_rgb(path: &Path, what: &'static str) -> Result<RgbImage> {
    Ok(open_image(path, what)?.into_rgb8())
}

/// A label image as class indices and its number of off-palette pixels: colours
/// decoded through the palette (colours outside it become class 0; more than
/// `max_off_fraction` of them is an error), or indices checked against it.
pub(crate) fn read_labels(
    path: &Path,
    format: AnnoFormat,
    palette: &Palette,
    max_off_fraction: f64,
) -> Result<(GrayImage, u64)> {
    let img = open_image(path, "label image")?;
    decode_labels(img, format, &palette.colour_table(), path, max_off_fraction)
}

/// A label image whose encoding follows from its channels: single-channel images hold
/// class indices (as the collected pairs of a run), others colours of `table` (a
/// palette's, or a labelling tool's label map). The one reader of label files that a
/// dataset, `ipp train` and a person's labels share.
pub fn read_label_image(
    path: &Path,
    table: &ColourTable,
    max_off_fraction: f64,
) -> Result<(GrayImage, u64)> {
    let img = open_image(path, "label image")?;
    let format = if img.color().channel_count() == 1 {
        AnnoFormat::Index
    } else {
        AnnoFormat::Colour
    };
    decode_labels(img, format, table, path, max_off_fraction)
}

/// Decodes a label image read from `path` as `format` (see [`read_labels`]).
fn decode_labels(
    img: image::DynamicImage,
    format: AnnoFormat,
    table: &ColourTable,
    path: &Path,
    max_off_fraction: f64,
) -> Result<(GrayImage, u64)> {
    match format {
        AnnoFormat::Colour => {
            let (labels, off) = table.decode(&img.into_rgb8());
            if off.fraction() > max_off_fraction {
                return Err(WorldError::OffPalette {
                    path: path.to_owned(),
                    found: off,
                    limit: max_off_fraction,
                });
            }
            Ok((labels, off.pixels))
        }
        AnnoFormat::Index => {
            let labels = img.into_luma8();
            check_indices(&labels, table.classes(), path)?;
            Ok((labels, 0))
        }
    }
}

/// Refuses a class-index label image holding an index of none of the `classes` classes.
pub(crate) fn check_indices(labels: &GrayImage, classes: usize, path: &Path) -> Result<()> {
    let bad: Vec<u8> = labels
        .as_raw()
        .iter()
        .copied()
        .filter(|&v| usize::from(v) >= classes)
        .collect();
    match bad.iter().max() {
        None => Ok(()),
        Some(&index) => Err(WorldError::LabelIndex {
            path: path.to_owned(),
            index,
            count: bad.len() as u64,
            classes,
        }),
    }
}

/// PNG with fast compression (worlds are large and written often), written atomically.
pub(crate) fn write_png_rgb(img: &RgbImage, path: &Path) -> Result<()> {
    write_atomic_with(
        path,
        |file| {
            PngEncoder::new_with_quality(file, CompressionType::Fast, PngFilter::Adaptive)
                .write_image(
                    img.as_raw(),
                    img.width(),
                    img.height(),
                    image::ExtendedColorType::Rgb8,
                )
                .map_err(WorldError::image(path))
        },
        WorldError::io(path),
    )
}

/// Nearest-neighbour resize that samples the source pixel under each target
/// pixel's centre: labels must never be blended.
#[must_use]
pub(crate) fn resize_nearest(src: &GrayImage, width: u32, height: u32) -> GrayImage {
    let pick = |i: u32, dst: u32, src_len: u32| {
        (((f64::from(i) + 0.5) * f64::from(src_len) / f64::from(dst)) as u32).min(src_len - 1)
    };
    GrayImage::from_fn(width, height, |x, y| {
        *src.get_pixel(pick(x, width, src.width()), pick(y, height, src.height()))
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use image::Luma;

    #[test]
    fn nearest_resize_never_invents_values() {
        let src = GrayImage::from_fn(6, 6, |x, _| Luma([(x / 3) as u8 * 5]));
        let small = resize_nearest(&src, 2, 3);
        assert_eq!(small.as_raw(), &vec![0, 5, 0, 5, 0, 5]);
        let big = resize_nearest(&src, 12, 1);
        assert!(big.as_raw().iter().all(|v| *v == 0 || *v == 5));
    }

    /// Above the image crate's default 512 MiB cap but within `world_range`: decoded.
    /// Over the side limit: refused from the header, naming the size.
    #[test]
    fn large_images_decode_up_to_the_side_limit() {
        let tmp = tempfile::tempdir().unwrap();
        let big = tmp.path().join("ortho.png");
        let side = 24_000; // 576 MB as 8-bit grey
        let fast = |path: &Path, img: &GrayImage| {
            let file = std::io::BufWriter::new(std::fs::File::create(path).unwrap());
            PngEncoder::new_with_quality(file, CompressionType::Fast, PngFilter::NoFilter)
                .write_image(
                    img.as_raw(),
                    img.width(),
                    img.height(),
                    image::ExtendedColorType::L8,
                )
                .unwrap();
        };
        fast(&big, &GrayImage::new(side, side));
        let img = open_image(&big, "orthomosaic").unwrap();
        assert_eq!((img.width(), img.height()), (side, side));
        drop(img);
        let wide = tmp.path().join("wide.png");
        fast(&wide, &GrayImage::new(MAX_IMAGE_SIDE + 1, 1));
        let err = open_image(&wide, "orthomosaic").unwrap_err().to_string();
        assert!(
            err.contains("wide.png") && err.contains("65537 x 1 px") && err.contains("65536"),
            "{err}"
        );
    }
}
