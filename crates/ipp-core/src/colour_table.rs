//! [`ColourTable`]: the colours of a label image mapped to class indices. A palette is
//! one (a colour per class); a labelling tool's label map is another, in which several
//! labels may share a class. Both decode through the same look-up.

use crate::OffPalette;
use image::{GrayImage, Luma, RgbImage};
use std::collections::HashMap;
use std::fmt;
use std::hash::Hash;

/// Label colours and the class each stands for, out of `classes` classes.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ColourTable {
    lookup: HashMap<[u8; 3], u8>,
    classes: usize,
}

impl ColourTable {
    /// The table of `rows` (colour, class); a class at or past `classes`, or a colour
    /// listed twice for different classes, is an error that names it.
    pub fn new(
        rows: impl IntoIterator<Item = ([u8; 3], u8)>,
        classes: usize,
    ) -> Result<Self, String> {
        let mut lookup = HashMap::new();
        for (colour, class) in rows {
            let [r, g, b] = colour;
            if usize::from(class) >= classes {
                return Err(format!(
                    "colour ({r},{g},{b}) maps to class {class}, but there are only {classes} classes"
                ));
            }
            if let Some(other) = lookup.insert(colour, class).filter(|&c| c != class) {
                return Err(format!(
                    "colour ({r},{g},{b}) stands for class {other} and for class {class}"
                ));
            }
        }
        Ok(Self { lookup, classes })
    }

    /// A palette's table: its colours are distinct by [`Palette::new`](crate::Palette::new),
    /// and a palette deserialised without it keeps the last class of a repeated colour.
    pub(crate) fn of_palette(
        rows: impl IntoIterator<Item = ([u8; 3], u8)>,
        classes: usize,
    ) -> Self {
        Self {
            lookup: rows.into_iter().collect(),
            classes,
        }
    }

    /// Classes the table maps onto (the ignore class 0 included).
    #[must_use]
    pub fn classes(&self) -> usize {
        self.classes
    }

    /// Colour label image -> class-index image by exact colour matching. Colours in no
    /// row become class 0 (ignore) and are counted in the returned [`OffPalette`].
    #[must_use]
    pub fn decode(&self, labels: &RgbImage) -> (GrayImage, OffPalette) {
        remap_labels(
            labels.width(),
            labels.height(),
            labels.pixels().map(|p| p.0),
            |c| self.lookup.get(&c).copied(),
        )
    }
}

/// What [`remap_labels`] did not know: how many pixels, of how many, and the most
/// frequent of their source labels. The colours outside a palette are one
/// ([`OffPalette`]), the labels in no row of a merge table another.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct UnknownLabels<K> {
    /// Pixels whose source label `class_of` did not know (now class 0).
    pub pixels: u64,
    /// All pixels of the image.
    pub total: u64,
    /// Up to five `(label, count)` pairs, most frequent first (ties by label).
    pub examples: Vec<(K, u64)>,
}

impl<K> UnknownLabels<K> {
    /// Share of unknown pixels, in `[0, 1]`.
    #[must_use]
    pub fn fraction(&self) -> f64 {
        if self.total == 0 {
            0.0
        } else {
            self.pixels as f64 / self.total as f64
        }
    }

    /// The same counts with each example label turned by `f`.
    #[must_use]
    pub fn map<L>(self, f: impl Fn(K) -> L) -> UnknownLabels<L> {
        UnknownLabels {
            pixels: self.pixels,
            total: self.total,
            examples: self.examples.into_iter().map(|(k, n)| (f(k), n)).collect(),
        }
    }

    /// `N of M label pixels (p %) {what} (most frequent: ...)`, each example written by
    /// `label`.
    #[must_use]
    pub fn describe(&self, what: &str, label: impl Fn(&K) -> String) -> String {
        let mut text = format!(
            "{} of {} label pixels ({:.2} %) {what}",
            self.pixels,
            self.total,
            100.0 * self.fraction()
        );
        if !self.examples.is_empty() {
            text.push_str(" (most frequent:");
            for (k, n) in &self.examples {
                text.push_str(&format!(" {} x{n}", label(k)));
            }
            text.push(')');
        }
        text
    }
}

impl fmt::Display for OffPalette {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let colour = |[r, g, b]: &[u8; 3]| format!("({r},{g},{b})");
        f.write_str(&self.describe("have a colour not in the palette", colour))
    }
}

/// Maps every source label of a `width` x `height` label image (row-major `source`)
/// through `class_of` into a class-index image; the labels it does not know become
/// class 0 (ignore) and are counted. The one decoding loop of palettes, label maps and
/// merge tables.
pub fn remap_labels<K: Copy + Eq + Hash + Ord>(
    width: u32,
    height: u32,
    source: impl Iterator<Item = K>,
    class_of: impl Fn(K) -> Option<u8>,
) -> (GrayImage, UnknownLabels<K>) {
    let mut unknown: HashMap<K, u64> = HashMap::new();
    let mut labels = GrayImage::new(width, height);
    for (out, k) in labels.pixels_mut().zip(source) {
        *out = Luma([class_of(k).unwrap_or_else(|| {
            *unknown.entry(k).or_default() += 1;
            0
        })]);
    }
    let mut examples: Vec<(K, u64)> = unknown.into_iter().collect();
    examples.sort_by(|a, b| b.1.cmp(&a.1).then(a.0.cmp(&b.0)));
    let unknown = UnknownLabels {
        pixels: examples.iter().map(|e| e.1).sum(),
        total: u64::from(width) * u64::from(height),
        examples: examples.into_iter().take(5).collect(),
    };
    (labels, unknown)
}

#[cfg(test)]
mod tests {
    use super::*;
    use image::Rgb;

    #[test]
    fn shared_classes_decode_and_conflicts_are_named() {
        let table = ColourTable::new([([1, 1, 1], 1), ([2, 2, 2], 1), ([3, 3, 3], 2)], 3).unwrap();
        let image = RgbImage::from_fn(4, 1, |x, _| Rgb([x as u8; 3]));
        let (label, off) = table.decode(&image);
        assert_eq!(label.as_raw(), &[0, 1, 1, 2]);
        assert_eq!((off.pixels, off.total), (1, 4));
        assert_eq!(off.examples, vec![([0, 0, 0], 1)]);
        let twice = ColourTable::new([([1, 1, 1], 1), ([1, 1, 1], 2)], 3).unwrap_err();
        assert!(
            twice.contains("(1,1,1)") && twice.contains("class 1"),
            "{twice}"
        );
        let past = ColourTable::new([([1, 1, 1], 3)], 3).unwrap_err();
        assert!(past.contains("only 3 classes"), "{past}");
    }
}
