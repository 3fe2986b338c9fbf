//! Reading and writing the images of worlds and datasets: RGB images, label images
//! (palette colours or class indices) and fast PNGs.

use crate::config::AnnoFormat;
use crate::{Result, WorldError};
use image::codecs::png::{CompressionType, FilterType as PngFilter, PngEncoder};
use image::{GrayImage, ImageEncoder, RgbImage};
use ipp_core::Palette;
use ipp_core::fsutil::write_atomic_with;
use std::path::Path;

pub(crate) fn open_image(path: &Path, what: &'static str) -> Result<image::DynamicImage> {
    if !path.is_file() {
        return Err(WorldError::MissingFile {
            what,
            path: path.to_owned(),
        });
    }
    image::ImageReader::open(path)
        .map_err(WorldError::io(path))?
        .with_guessed_format()
        .map_err(WorldError::io(path))?
        .decode()
        .map_err(WorldError::image(path))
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
}
