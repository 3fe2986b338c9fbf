//! Class merge tables (`simulator.generic.class_merge`): the labels of a dataset with
//! more or other classes than the palette (RIT-18's 19), each mapped onto one class.

use crate::config::{AnnoFormat, ClassMerge};
use crate::{Result, WorldError};
use image::{DynamicImage, GrayImage};
use ipp_core::{ConfigError, Palette, UnknownLabels, remap_labels};
use std::collections::HashMap;
use std::fmt;
use std::path::Path;

/// A label of a source label image: a grey value or a colour.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SourceLabel {
    /// A grey value of an `index` label image, 8- or 16-bit as stored.
    Value(u16),
    /// An `[r, g, b]` colour of a `colour` label image.
    Colour([u8; 3]),
}

impl fmt::Display for SourceLabel {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Value(v) => write!(f, "{v}"),
            Self::Colour([r, g, b]) => write!(f, "({r},{g},{b})"),
        }
    }
}

/// The label pixels that no row of a merge table covers: they become class 0 (ignore),
/// as off-palette colours do, and the caller decides how many are too many.
pub type Unmerged = UnknownLabels<SourceLabel>;

/// A checked merge table: each source label maps to exactly one class of the palette.
#[derive(Debug, Clone)]
pub(crate) struct MergeTable {
    format: AnnoFormat,
    /// Index labels: the class of every 16-bit value, `None` where no row lists it
    /// (a look-up per pixel, not a hash: RIT-18 has 23 million label pixels).
    values: Vec<Option<u8>>,
    /// Colour labels: the class of every listed colour.
    colours: HashMap<[u8; 3], u8>,
}

impl MergeTable {
    /// Checks `rows` against the label `format` and the `palette`; keys are relative to
    /// `simulator.generic`.
    pub(crate) fn new(
        rows: &[ClassMerge],
        format: AnnoFormat,
        palette: &Palette,
    ) -> Result<Self, ConfigError> {
        if rows.is_empty() {
            return Err(ConfigError::new(
                "class_merge",
                rows,
                "lists no rows (leave the key out to read labels without a merge)",
            ));
        }
        let (listed, other) = match format {
            AnnoFormat::Index => ("values", "colours"),
            AnnoFormat::Colour => ("colours", "values"),
        };
        let mut values = match format {
            AnnoFormat::Index => vec![None; 1 << 16],
            AnnoFormat::Colour => Vec::new(),
        };
        let mut colours = HashMap::new();
        for (i, row) in rows.iter().enumerate() {
            let key = format!("class_merge[{i}]");
            if usize::from(row.class) >= palette.len() {
                return Err(ConfigError::new(
                    format!("{key}.class"),
                    row.class,
                    format!("is not a class of the palette (0..={})", palette.len() - 1),
                ));
            }
            let (mine, theirs) = match format {
                AnnoFormat::Index => (row.values.len(), row.colours.len()),
                AnnoFormat::Colour => (row.colours.len(), row.values.len()),
            };
            if theirs > 0 {
                return Err(ConfigError::new(
                    format!("{key}.{other}"),
                    row,
                    format!(
                        "anno_format `{}` labels are matched by `{listed}`",
                        format.name()
                    ),
                ));
            }
            if mine == 0 {
                return Err(ConfigError::new(key, row, format!("lists no `{listed}`")));
            }
            let twice = |label: SourceLabel| {
                ConfigError::new(
                    format!("{key}.{listed}"),
                    row,
                    format!("{label} is listed in an earlier row too"),
                )
            };
            for &v in &row.values {
                let slot = &mut values[usize::from(v)];
                if slot.is_some() {
                    return Err(twice(SourceLabel::Value(v)));
                }
                *slot = Some(row.class);
            }
            for &c in &row.colours {
                if colours.insert(c, row.class).is_some() {
                    return Err(twice(SourceLabel::Colour(c)));
                }
            }
        }
        Ok(Self {
            format,
            values,
            colours,
        })
    }

    /// Class indices of the label image `img` read from `path`, and how many of its
    /// pixels were in no row (now class 0); more than `max_off_fraction` of them is an
    /// error. Index labels are 8- or 16-bit grey values as stored (other pixel types
    /// are converted to 8-bit grey first, as without a table).
    pub(crate) fn decode(
        &self,
        img: DynamicImage,
        path: &Path,
        max_off_fraction: f64,
    ) -> Result<(GrayImage, u64)> {
        let (width, height) = (img.width(), img.height());
        let value_class = |v: u16| self.values[usize::from(v)];
        let (labels, unmerged) = match (self.format, img) {
            (AnnoFormat::Index, DynamicImage::ImageLuma16(grey)) => {
                let source = grey.as_raw().iter().copied();
                unmerged(
                    remap_labels(width, height, source, value_class),
                    SourceLabel::Value,
                )
            }
            (AnnoFormat::Index, other) => {
                let source = other.into_luma8().into_raw().into_iter().map(u16::from);
                unmerged(
                    remap_labels(width, height, source, value_class),
                    SourceLabel::Value,
                )
            }
            (AnnoFormat::Colour, img) => {
                let rgb = img.into_rgb8();
                let source = rgb.pixels().map(|p| p.0);
                let class = |c| self.colours.get(&c).copied();
                unmerged(
                    remap_labels(width, height, source, class),
                    SourceLabel::Colour,
                )
            }
        };
        if unmerged.fraction() > max_off_fraction {
            return Err(WorldError::Unmerged {
                path: path.to_owned(),
                found: unmerged,
                limit: max_off_fraction,
            });
        }
        Ok((labels, unmerged.pixels))
    }
}

/// [`remap_labels`]'s result with the unknown labels named as source labels.
fn unmerged<K>(
    (labels, unknown): (GrayImage, UnknownLabels<K>),
    label: impl Fn(K) -> SourceLabel,
) -> (GrayImage, Unmerged) {
    (labels, unknown.map(label))
}
