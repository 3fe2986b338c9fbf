//! Image <-> tensor conversions: RGB scaled to [0, 1] with no normalisation (the reference's input),
//! labels as class indices.

use crate::{Result, SegError};
use image::{GrayImage, RgbImage};
use tch::{Kind, Tensor};

/// `3 x H x W` uint8 tensor of an RGB image (scaled to float later, per batch, to save memory).
pub fn image_u8(image: &RgbImage) -> Result<Tensor> {
    let (w, h) = image.dimensions();
    Ok(Tensor::f_from_slice(image.as_raw())?
        .f_reshape([i64::from(h), i64::from(w), 3])?
        .f_permute([2, 0, 1])?
        .f_contiguous()?)
}

/// uint8 images `N x 3 x H x W` -> float in [0, 1].
pub fn to_unit_float(images: &Tensor) -> Result<Tensor> {
    Ok(images.f_to_kind(Kind::Float)?.f_div_scalar(255.0)?)
}

/// `H x W` int64 class indices, each checked to be below `num_classes`.
pub fn label_tensor(label: &GrayImage, num_classes: usize) -> Result<Tensor> {
    if let Some((i, &value)) = label
        .as_raw()
        .iter()
        .enumerate()
        .find(|&(_, &v)| usize::from(v) >= num_classes)
    {
        let w = label.width() as usize;
        return Err(SegError::Label {
            value,
            x: (i % w) as u32,
            y: (i / w) as u32,
            num_classes,
        });
    }
    let (w, h) = label.dimensions();
    Ok(Tensor::f_from_slice(label.as_raw())?
        .f_reshape([i64::from(h), i64::from(w)])?
        .f_to_kind(Kind::Int64)?)
}

/// Checks that every image and label of a dataset has the size of the first image.
pub fn check_pairs(pairs: &[(RgbImage, GrayImage)], what: &'static str) -> Result<(u32, u32)> {
    let first = pairs.first().ok_or(SegError::EmptyDataset(what))?;
    let dims = first.0.dimensions();
    for (i, (img, label)) in pairs.iter().enumerate() {
        for (part, d) in [("image", img.dimensions()), ("label", label.dimensions())] {
            if d != dims {
                return Err(SegError::Shape {
                    what: format!("{what} {part} #{i} (width, height)"),
                    expected: vec![i64::from(dims.0), i64::from(dims.1)],
                    actual: vec![i64::from(d.0), i64::from(d.1)],
                });
            }
        }
    }
    Ok(dims)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn layouts_and_label_checks() {
        let _torch = crate::torch_test_lock();
        let mut img = RgbImage::new(2, 1);
        img.put_pixel(1, 0, image::Rgb([255, 0, 51]));
        let t = to_unit_float(&image_u8(&img).unwrap().unsqueeze(0)).unwrap();
        assert_eq!(t.size(), [1, 3, 1, 2]);
        assert_eq!(t.double_value(&[0, 0, 0, 1]), 1.0);
        assert!((t.double_value(&[0, 2, 0, 1]) - 0.2).abs() < 1e-6);
        let label = GrayImage::from_raw(2, 2, vec![0, 1, 2, 3]).unwrap();
        assert_eq!(label_tensor(&label, 4).unwrap().int64_value(&[1, 1]), 3);
        match label_tensor(&label, 3) {
            Err(SegError::Label {
                value: 3,
                x: 1,
                y: 1,
                ..
            }) => {}
            other => panic!("{other:?}"),
        }
        let pairs = vec![
            (RgbImage::new(8, 8), GrayImage::new(8, 8)),
            (RgbImage::new(8, 8), GrayImage::new(8, 16)),
        ];
        assert!(
            check_pairs(&pairs, "training set")
                .unwrap_err()
                .to_string()
                .contains("label #1")
        );
        assert!(matches!(
            check_pairs(&[], "test set"),
            Err(SegError::EmptyDataset("test set"))
        ));
    }
}
