use crate::{ColourTable, UnknownLabels};
use image::{GrayImage, Rgb, RgbImage};
use serde::{Deserialize, Serialize};

/// One semantic class: its name and the colour that encodes it in label images.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PaletteEntry {
    /// Display name of the class.
    pub name: String,
    /// RGB colour of the class in colour label images.
    pub colour: [u8; 3],
}

/// Class list with label colours. Class 0 is the ignore class (Potsdam's "boundary").
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(transparent)]
pub struct Palette {
    entries: Vec<PaletteEntry>,
}

/// What [`Palette::decode`] found outside the palette: real label images that were
/// resampled, compressed or hand-edited carry a few such colours, which decode to
/// class 0 (ignore, as the reference does); the caller decides how many are too many.
pub type OffPalette = UnknownLabels<[u8; 3]>;

/// A class index past the end of the palette: an encoder must never guess a colour.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("class index {index} is not in the palette of {classes} classes")]
pub struct UnknownClass {
    /// The class index found.
    pub index: u8,
    /// Classes of the palette.
    pub classes: usize,
}

impl Palette {
    /// Validates that there is at least an ignore class plus one class, at most 255
    /// classes, and no two classes share a colour.
    pub fn new(entries: Vec<PaletteEntry>) -> Result<Self, String> {
        if entries.len() < 2 || entries.len() > 255 {
            return Err(format!(
                "a palette needs 2..=255 classes (class 0 = ignore), got {}",
                entries.len()
            ));
        }
        for (i, a) in entries.iter().enumerate() {
            if let Some(b) = entries[..i].iter().find(|b| b.colour == a.colour) {
                return Err(format!(
                    "classes '{}' and '{}' share the colour {:?}",
                    b.name, a.name, a.colour
                ));
            }
        }
        Ok(Self { entries })
    }

    /// ISPRS Potsdam: 0 boundary/ignore (black), then the six benchmark classes.
    #[must_use]
    pub fn potsdam() -> Self {
        let e = |name: &str, colour| PaletteEntry {
            name: name.to_owned(),
            colour,
        };
        Self {
            entries: vec![
                e("boundary", [0, 0, 0]),
                e("impervious surfaces", [255, 255, 255]),
                e("building", [0, 0, 255]),
                e("low vegetation", [0, 255, 255]),
                e("tree", [0, 255, 0]),
                e("car", [255, 255, 0]),
                e("clutter", [255, 0, 0]),
            ],
        }
    }

    /// Classes, the ignore class 0 included.
    #[must_use]
    pub fn len(&self) -> usize {
        self.entries.len()
    }

    /// Always false for a palette built by [`Palette::new`] (at least two classes).
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }

    /// The classes in index order.
    #[must_use]
    pub fn entries(&self) -> &[PaletteEntry] {
        &self.entries
    }

    /// The label colour of `class`; `None` past the end of the palette.
    #[must_use]
    pub fn colour(&self, class: u8) -> Option<[u8; 3]> {
        self.entries.get(usize::from(class)).map(|e| e.colour)
    }

    /// Colour label image -> class-index image by exact colour matching. Colours in
    /// no entry become class 0 (ignore) and are counted in the returned [`OffPalette`].
    #[must_use]
    pub fn decode(&self, labels: &RgbImage) -> (GrayImage, OffPalette) {
        self.colour_table().decode(labels)
    }

    /// The palette as a [`ColourTable`]: each class's colour to its index.
    #[must_use]
    pub fn colour_table(&self) -> ColourTable {
        let rows = self
            .entries
            .iter()
            .enumerate()
            .map(|(i, e)| (e.colour, i as u8));
        ColourTable::of_palette(rows, self.entries.len())
    }

    /// Class-index image -> colour label image; an index past the palette is an error.
    pub fn encode(&self, classes: &GrayImage) -> Result<RgbImage, UnknownClass> {
        if let Some(&index) = classes
            .as_raw()
            .iter()
            .find(|&&i| usize::from(i) >= self.len())
        {
            return Err(UnknownClass {
                index,
                classes: self.len(),
            });
        }
        let lut: Vec<[u8; 3]> = self.entries.iter().map(|e| e.colour).collect();
        Ok(RgbImage::from_fn(
            classes.width(),
            classes.height(),
            |x, y| Rgb(lut[usize::from(classes.get_pixel(x, y).0[0])]),
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use image::Luma;

    #[test]
    fn round_trip_and_off_palette_colours_become_ignore_and_are_counted() {
        let p = Palette::potsdam();
        let classes = GrayImage::from_fn(4, 3, |x, y| Luma([((x + y) % 7) as u8]));
        let colour = p.encode(&classes).unwrap();
        let clean = OffPalette {
            pixels: 0,
            total: 12,
            examples: Vec::new(),
        };
        assert_eq!(p.decode(&colour), (classes.clone(), clean));

        let mut bad = colour.clone();
        bad.put_pixel(0, 0, Rgb([1, 2, 3]));
        bad.put_pixel(1, 0, Rgb([1, 2, 3]));
        bad.put_pixel(2, 0, Rgb([9, 9, 9]));
        let (decoded, off) = p.decode(&bad);
        assert_eq!(off.pixels, 3);
        assert_eq!(off.examples[0], ([1, 2, 3], 2));
        assert!((off.fraction() - 0.25).abs() < 1e-12);
        assert!(
            off.to_string().contains("3 of 12 label pixels (25.00 %)"),
            "{off}"
        );
        for x in 0..3 {
            assert_eq!(decoded.get_pixel(x, 0).0[0], 0, "stray colour -> ignore");
        }
        assert_eq!(decoded.get_pixel(3, 0), classes.get_pixel(3, 0));
    }

    #[test]
    fn unknown_classes_have_no_colour() {
        let p = Palette::potsdam();
        assert_eq!(p.colour(6), Some([255, 0, 0]));
        assert_eq!(p.colour(7), None);
        let err = p
            .encode(&GrayImage::from_pixel(2, 2, Luma([9])))
            .unwrap_err();
        assert_eq!(
            err,
            UnknownClass {
                index: 9,
                classes: 7
            }
        );
    }

    #[test]
    fn duplicate_colours_rejected() {
        let e = |n: &str| PaletteEntry {
            name: n.into(),
            colour: [1, 1, 1],
        };
        assert!(
            Palette::new(vec![e("a"), e("b")])
                .unwrap_err()
                .contains("share")
        );
    }
}
