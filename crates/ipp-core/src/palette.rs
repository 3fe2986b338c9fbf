use image::{GrayImage, Luma, Rgb, RgbImage};
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use std::fmt;

/// One semantic class: its name and the colour that encodes it in label images.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PaletteEntry {
    pub name: String,
    pub colour: [u8; 3],
}

/// Class list with label colours. Class 0 is the ignore class (Potsdam's "boundary").
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(transparent)]
pub struct Palette {
    entries: Vec<PaletteEntry>,
}

/// Label image pixels whose colour is in no palette entry: counted, with the most
/// frequent offending colours, so the user can see what is wrong with the file.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LabelDecodeError {
    pub unknown_pixels: u64,
    pub total_pixels: u64,
    /// Up to five `(colour, count)` pairs, most frequent first.
    pub examples: Vec<([u8; 3], u64)>,
}

impl fmt::Display for LabelDecodeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} of {} label pixels have a colour not in the palette (most frequent:",
            self.unknown_pixels, self.total_pixels
        )?;
        for (c, n) in &self.examples {
            write!(f, " ({},{},{}) x{n}", c[0], c[1], c[2])?;
        }
        write!(f, ")")
    }
}

impl std::error::Error for LabelDecodeError {}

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

    #[must_use]
    pub fn len(&self) -> usize {
        self.entries.len()
    }

    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }

    #[must_use]
    pub fn entries(&self) -> &[PaletteEntry] {
        &self.entries
    }

    #[must_use]
    pub fn colour(&self, class: u8) -> [u8; 3] {
        self.entries
            .get(usize::from(class))
            .map_or([0, 0, 0], |e| e.colour)
    }

    /// Colour label image -> class-index image. Exact colour matching; every
    /// unknown colour is counted and reported rather than silently mapped.
    pub fn decode(&self, labels: &RgbImage) -> Result<GrayImage, LabelDecodeError> {
        let lookup: HashMap<[u8; 3], u8> = self
            .entries
            .iter()
            .enumerate()
            .map(|(i, e)| (e.colour, i as u8))
            .collect();
        let mut unknown: HashMap<[u8; 3], u64> = HashMap::new();
        let out = GrayImage::from_fn(labels.width(), labels.height(), |x, y| {
            let c = labels.get_pixel(x, y).0;
            match lookup.get(&c) {
                Some(&i) => Luma([i]),
                None => {
                    *unknown.entry(c).or_default() += 1;
                    Luma([0])
                }
            }
        });
        if unknown.is_empty() {
            return Ok(out);
        }
        let mut examples: Vec<_> = unknown.into_iter().collect();
        examples.sort_by(|a, b| b.1.cmp(&a.1).then(a.0.cmp(&b.0)));
        Err(LabelDecodeError {
            unknown_pixels: examples.iter().map(|e| e.1).sum(),
            total_pixels: u64::from(labels.width()) * u64::from(labels.height()),
            examples: examples.into_iter().take(5).collect(),
        })
    }

    /// Class-index image -> colour label image (indices past the palette become black).
    #[must_use]
    pub fn encode(&self, classes: &GrayImage) -> RgbImage {
        RgbImage::from_fn(classes.width(), classes.height(), |x, y| {
            Rgb(self.colour(classes.get_pixel(x, y).0[0]))
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_and_unknown_colours_are_counted() {
        let p = Palette::potsdam();
        let classes = GrayImage::from_fn(4, 3, |x, y| Luma([((x + y) % 7) as u8]));
        let colour = p.encode(&classes);
        assert_eq!(p.decode(&colour).unwrap(), classes);

        let mut bad = colour.clone();
        bad.put_pixel(0, 0, Rgb([1, 2, 3]));
        bad.put_pixel(1, 0, Rgb([1, 2, 3]));
        bad.put_pixel(2, 0, Rgb([9, 9, 9]));
        let err = p.decode(&bad).unwrap_err();
        assert_eq!(err.unknown_pixels, 3);
        assert_eq!(err.examples[0], ([1, 2, 3], 2));
        assert!(err.to_string().contains("3 of 12 label pixels"));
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
