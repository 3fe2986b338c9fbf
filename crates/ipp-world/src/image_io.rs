//! Reading and writing the images of worlds and datasets: RGB images, label images
//! (palette colours or class indices) and fast PNGs.

use crate::config::{AnnoFormat, MAX_IMAGE_SIDE};
use crate::{Result, WorldError};
use image::codecs::png::{CompressionType, FilterType as PngFilter, PngEncoder};
use image::{GrayImage, ImageDecoder, ImageEncoder, RgbImage};
use ipp_core::Palette;
use ipp_core::fsutil::write_atomic_with;
use ipp_core::memory::check_fits_in_memory;
use std::path::Path;

/// Decodes an image of up to [`MAX_IMAGE_SIDE`] px a side, as large as the memory
/// available now allows (the image crate's default 512 MiB cap would refuse a valid
/// 14,000 px orthomosaic); a larger one is refused before decoding, naming its size.
pub(crate) fn open_image(path: &Path, what: &'static str) -> Result<image::DynamicImage> {
    if !path.is_file() {
        return Err(WorldError::MissingFile {
            what,
            path: path.to_owned(),
        });
    }
    let mut reader = image::ImageReader::open(path)
        .map_err(WorldError::io(path))?
        .with_guessed_format()
        .map_err(WorldError::io(path))?;
    reader.no_limits();
    let decoder = reader.into_decoder().map_err(WorldError::image(path))?;
    let (width, height) = decoder.dimensions();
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
        decoder.total_bytes(),
    )
    .map_err(too_large)?;
    image::DynamicImage::from_decoder(decoder).map_err(WorldError::image(path))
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
    decode_labels(img, format, palette, path, max_off_fraction)
}

/// A label image whose encoding follows from its channels: single-channel images
/// hold class indices (as the collected pairs of a run), others palette colours.
pub(crate) fn read_labels_any(
    path: &Path,
    palette: &Palette,
    max_off_fraction: f64,
) -> Result<(GrayImage, u64)> {
    let img = open_image(path, "label image")?;
    let format = if img.color().channel_count() == 1 {
        AnnoFormat::Index
    } else {
        AnnoFormat::Colour
    };
    decode_labels(img, format, palette, path, max_off_fraction)
}

/// Decodes a label image read from `path` as `format` (see [`read_labels`]).
fn decode_labels(
    img: image::DynamicImage,
    format: AnnoFormat,
    palette: &Palette,
    path: &Path,
    max_off_fraction: f64,
) -> Result<(GrayImage, u64)> {
    match format {
        AnnoFormat::Colour => {
            let (labels, off) = palette.decode(&img.into_rgb8());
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
            check_indices(&labels, palette, path)?;
            Ok((labels, 0))
        }
    }
}

pub(crate) fn check_indices(labels: &GrayImage, palette: &Palette, path: &Path) -> Result<()> {
    let classes = palette.len();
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
