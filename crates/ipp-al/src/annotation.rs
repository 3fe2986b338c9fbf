//! Who labels the images a mission chose (`annotations`). The oracle (the simulator's
//! label image) labels each image as it is taken; a person labels them after the
//! mission: the loop hands the mission's images over in `missions/mission_NN/to_label/`
//! and stops with [`AlError::AwaitingLabels`]; `ipp run --resume` then takes the labels
//! back from `missions/mission_NN/labels/`, checks every one and only then retrains.
//!
//! Two label layouts are read back:
//! - [`LabelFormat::Png`]: one PNG per image, named as the image (`rgb_00012.png`), in
//!   the palette's colours or as class indices (single channel), as `ipp train` reads;
//! - [`LabelFormat::Cvat`]: CVAT's "Segmentation mask 1.1" export unpacked into
//!   `labels/`: `labelmap.txt` (label name to colour) and `SegmentationClass/<image
//!   stem>.png`, the label names mapped to classes by `annotations.label_classes`, else
//!   by the palette's class names; CVAT's `background` (unlabelled pixels) is class 0.

use crate::{AlError, RunDir};
use image::GrayImage;
use ipp_core::fsutil::{write_atomic, write_png};
use ipp_core::{ColourTable, Palette};
use ipp_world::read_label_image;
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, HashMap};
use std::fmt::Write as _;
use std::ops::Range;
use std::path::{Path, PathBuf};

/// The exit status of `ipp run` when a mission's images wait for a person's labels: a
/// script tells it from a failure (1) and from a stop on request (75).
pub const EXIT_AWAITING_LABELS: i32 = 3;

/// Who labels the images a mission takes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Annotator {
    /// The sensor's oracle labels each image as it is taken (the simulator's label image).
    #[default]
    Oracle,
    /// A person labels the images after the mission; the run waits for the labels.
    Person,
}

/// The layout a person's labels come back in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LabelFormat {
    /// One PNG per image, named as the image: palette colours or class indices.
    #[default]
    Png,
    /// CVAT's "Segmentation mask 1.1" export: `labelmap.txt` and `SegmentationClass/`.
    Cvat,
}

/// The `annotations` section of the configuration.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AnnotationConfig {
    /// Who labels the images: the oracle (default) or a person.
    pub annotator: Annotator,
    /// The layout a person's labels come back in (default one PNG per image); unused
    /// under the oracle.
    pub format: LabelFormat,
    /// CVAT label name -> class index, for label names that are not the name of a
    /// palette class (names match the palette's case-insensitively otherwise).
    pub label_classes: BTreeMap<String, u8>,
    /// Which pixels of each image the annotator labels: all of them (the paper), or a
    /// few chosen ones (the semi-supervised successor, see [`crate::sparse`]).
    pub human: HumanLabels,
    /// Labels the network gives itself from the map after each mission (the
    /// semi-supervised successor, see [`crate::pseudo`]); off by default.
    pub pseudo: PseudoLabels,
}

impl AnnotationConfig {
    /// Checks the human and pseudo labels' settings; keys are relative to the section.
    pub fn validate(&self) -> Result<(), ipp_core::ConfigError> {
        use ipp_core::config_error::WithinSection as _;
        self.human.validate().within("human")?;
        self.pseudo.validate().within("pseudo")
    }
}

/// `annotations.human`: whole images, or sparse pixel labels (the reference ipp-ssl's
/// keys). Only the pixels chosen are trained on; the others are the ignore class.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct HumanLabels {
    /// Train on the annotator's labels (always: the reference's `false`, training on
    /// pseudo labels alone, is refused). Written only when set, so configurations that
    /// predate the key read and resume as they were.
    #[serde(skip_serializing_if = "is_true")]
    pub use_human_labels: bool,
    /// Label only `pixels_per_image` chosen pixels of each image. Off by default (every
    /// pixel, the paper's loop); ipp-ssl's default is on.
    pub sparse_annotations: bool,
    /// Pixels labelled per image (ipp-ssl: 1000 of a 400 x 400 image, 0.625 %).
    pub pixels_per_image: usize,
    /// Where the class probabilities and uncertainty the sampler ranks come from.
    pub uncertainty_source: UncertaintySource,
    /// The pixel sampler (`name`, `pixel_share`, `kernel_size`); `distribution_alignment`
    /// works on a set of images and labels pseudo labels only.
    pub sampling_method: ipp_annotate::SamplingMethodConfig,
}

impl Default for HumanLabels {
    fn default() -> Self {
        Self {
            use_human_labels: true,
            sparse_annotations: false,
            pixels_per_image: 1000,
            uncertainty_source: UncertaintySource::Prediction,
            sampling_method: ipp_annotate::SamplingMethodConfig::default(),
        }
    }
}

impl HumanLabels {
    /// Checks the pixel count and the sampler (when sparse).
    pub fn validate(&self) -> Result<(), ipp_core::ConfigError> {
        use ipp_core::config_error::WithinSection as _;
        if !self.use_human_labels {
            return Err(ipp_core::ConfigError::new(
                "use_human_labels",
                false,
                "training on pseudo labels alone is not supported: every retraining trains on the annotator's labels, with or without pseudo labels",
            ));
        }
        if !self.sparse_annotations {
            return Ok(());
        }
        ipp_core::config_error::at_least("pixels_per_image", self.pixels_per_image, 1)?;
        self.sampling_method.validate().within("sampling_method")?;
        if self.sampling_method.name == ipp_annotate::SamplingMethod::DistributionAlignment {
            return Err(ipp_core::ConfigError::new(
                "sampling_method.name",
                "distribution_alignment",
                "aligns pseudo labels over a set of images; a person's pixels need a per-image sampler",
            ));
        }
        Ok(())
    }
}

/// The scores a sparse labelling ranks an image's pixels by.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum UncertaintySource {
    /// The prediction of the network that flew the mission, with the MC masks the
    /// image was mapped with (so the very probabilities and uncertainty the mission saw).
    #[default]
    Prediction,
    /// The mission's map over the image's footprint once the mission is flown (its
    /// fused probabilities and running-mean uncertainty, [`ipp_map::TerrainMap::render`]).
    Map,
}

/// `annotations.pseudo` (the reference ipp-ssl's keys): after each mission, labels
/// rendered from its map (or the network's prediction) for images nobody labelled, at
/// the pixels the map is most certain of, rebuilt for every retraining and trained in
/// mixed batches with the human labels ([`crate::pseudo`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PseudoLabels {
    /// Render and train on pseudo labels. Off by default (the paper has none); ipp-ssl's
    /// default is on.
    pub use_pseudo_labels: bool,
    /// The reference's first training on human labels only, meant to start the combined
    /// one (its checkpoint is never loaded there); only `false` is accepted.
    pub fine_tuning: bool,
    /// The reference's re-inference of every image into the map before pseudo
    /// labelling (needs `fine_tuning`); only `false` is accepted.
    pub map_replay: bool,
    /// Pixels whose uncertainty is at least this get no pseudo label. The reference's
    /// 10.0 exceeds the BALD maximum `ln K` (1.95 for 7 classes), so it filters nothing.
    pub uncertainty_threshold: f64,
    /// Where the class probabilities and uncertainty come from: the map after the
    /// mission (default) or a fresh prediction of the network that flew it.
    pub uncertainty_source: UncertaintySource,
    /// Which images get pseudo labels: every mission's stream images (default) or
    /// every mission's labelled waypoint images.
    pub image_source: PseudoImageSource,
    /// Label only a few chosen pixels per image (default); `false` labels every pixel
    /// that passes the threshold.
    pub sparse_annotations: bool,
    /// Pixels per image after the first mission; mission `m` of `M` labels
    /// `floor(min + (max - min) m / (M - 1))`, the reference's `linspace` schedule.
    pub min_pixels_per_image: usize,
    /// Pixels per image after the last mission.
    pub max_pixels_per_image: usize,
    /// The pixel sampler: a per-image one, ranked from the least uncertain end, or
    /// `distribution_alignment` over all of a retraining's pseudo-labelled images.
    pub sampling_method: ipp_annotate::SamplingMethodConfig,
}

impl Default for PseudoLabels {
    /// The reference's section with `use_pseudo_labels` off.
    fn default() -> Self {
        Self {
            use_pseudo_labels: false,
            fine_tuning: false,
            map_replay: false,
            uncertainty_threshold: 10.0,
            uncertainty_source: UncertaintySource::Map,
            image_source: PseudoImageSource::InBetween,
            sparse_annotations: true,
            min_pixels_per_image: 1000,
            max_pixels_per_image: 1000,
            sampling_method: ipp_annotate::SamplingMethodConfig::pseudo_labels(),
        }
    }
}

impl PseudoLabels {
    /// Checks every value (when pseudo labels are on); keys are relative to the section.
    pub fn validate(&self) -> Result<(), ipp_core::ConfigError> {
        use ipp_core::ConfigError;
        use ipp_core::config_error::WithinSection as _;
        if !self.use_pseudo_labels {
            return Ok(());
        }
        for (key, on) in [
            ("fine_tuning", self.fine_tuning),
            ("map_replay", self.map_replay),
        ] {
            if on {
                return Err(ConfigError::new(
                    key,
                    true,
                    "is not supported: pseudo labels are rendered from the mission's own map and trained on together with the human labels in one retraining",
                ));
            }
        }
        ipp_core::config_error::positive("uncertainty_threshold", self.uncertainty_threshold)?;
        if self.sparse_annotations {
            ipp_core::config_error::at_least("max_pixels_per_image", self.max_pixels_per_image, 1)?;
            if self.min_pixels_per_image > self.max_pixels_per_image {
                return Err(ConfigError::new(
                    "min_pixels_per_image",
                    self.min_pixels_per_image,
                    format!(
                        "must be at most max_pixels_per_image ({})",
                        self.max_pixels_per_image
                    ),
                ));
            }
            self.sampling_method.validate().within("sampling_method")?;
        }
        Ok(())
    }

    /// Pixels per pseudo-labelled image after mission `mission` of `missions`: the
    /// reference's `int(linspace(min, max, missions)[mission])`.
    #[must_use]
    pub fn pixels_after(&self, mission: usize, missions: usize) -> usize {
        let (min, max) = (self.min_pixels_per_image, self.max_pixels_per_image);
        if missions < 2 {
            return min;
        }
        let t = mission.min(missions - 1) as f64 / (missions - 1) as f64;
        (min as f64 + (max as f64 - min as f64) * t).floor() as usize
    }
}

/// Which images get pseudo labels (`annotations.pseudo.image_source`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PseudoImageSource {
    /// The continuous sensor stream's images of every mission so far, taken in between
    /// the waypoints (needs `mapper.map_continuous_sensor_stream`).
    #[default]
    InBetween,
    /// The labelled waypoint images of every mission so far, which then train with both
    /// their human and their pseudo labels.
    Waypoint,
}

#[allow(clippy::trivially_copy_pass_by_ref)] // serde's skip_serializing_if passes a reference
const fn is_true(value: &bool) -> bool {
    *value
}

/// Where a mission's images wait for labels.
#[must_use]
pub fn to_label_dir(dir: &RunDir, mission: usize) -> PathBuf {
    dir.mission(mission).join("to_label")
}

/// Where a person puts a mission's labels.
#[must_use]
pub fn labels_dir(dir: &RunDir, mission: usize) -> PathBuf {
    dir.mission(mission).join("labels")
}

/// The file name a pair's image and its label share in the hand-over.
fn image_name(pair: usize) -> String {
    format!("rgb_{pair:05}.png")
}

/// Writes `to_label/` for the pairs `pairs` of `mission`: the images, a CVAT
/// `labelmap.txt` of the palette (the labels to create in the labelling tool), a Label
/// Studio task list and a README saying what to put where. Rewritten in full on every
/// call, so a resume without labels hands the same images over again.
pub fn hand_over(
    dir: &RunDir,
    mission: usize,
    pairs: Range<usize>,
    palette: &Palette,
    cfg: &AnnotationConfig,
) -> Result<PathBuf, AlError> {
    let out = to_label_dir(dir, mission);
    let images = out.join("images");
    std::fs::create_dir_all(&images).map_err(|e| AlError::io(&images, e))?;
    let pixels = out.join("pixels");
    if cfg.human.sparse_annotations {
        std::fs::create_dir_all(&pixels).map_err(|e| AlError::io(&pixels, e))?;
    }
    let mut tasks = Vec::new();
    for pair in pairs.clone() {
        let (from, _) = dir.pair(pair);
        let to = images.join(image_name(pair));
        std::fs::copy(&from, &to).map_err(|e| AlError::io(&from, e))?;
        if cfg.human.sparse_annotations {
            // White where a label is wanted: the only pixels training will read.
            let (width, height) =
                image::image_dimensions(&from).map_err(|cause| AlError::Image {
                    path: from.clone(),
                    cause,
                })?;
            let mask = crate::sparse::read_mask(dir, pair, height, width)?;
            let (h, w) = mask.dim();
            let png = GrayImage::from_fn(w as u32, h as u32, |x, y| {
                image::Luma([255 * u8::from(mask[[y as usize, x as usize]])])
            });
            let path = pixels.join(image_name(pair));
            write_png(&path, &png).map_err(|e| AlError::io(&path, e))?;
        }
        let absolute = std::path::absolute(&to).map_err(|e| AlError::io(&to, e))?;
        tasks.push(serde_json::json!({ "data": { "image": absolute } }));
    }
    let labelmap = out.join("labelmap.txt");
    write_atomic(&labelmap, |w| {
        w.write_all(cvat_labelmap(palette).as_bytes())
    })
    .map_err(|e| AlError::io(&labelmap, e))?;
    let tasks_path = out.join("label_studio_tasks.json");
    write_atomic(&tasks_path, |w| {
        serde_json::to_writer_pretty(w, &tasks).map_err(std::io::Error::other)
    })
    .map_err(|e| AlError::io(&tasks_path, e))?;
    let readme = out.join("README.txt");
    let text = hand_over_readme(dir, mission, pairs.len(), palette, cfg);
    write_atomic(&readme, |w| w.write_all(text.as_bytes())).map_err(|e| AlError::io(&readme, e))?;
    Ok(out)
}

/// CVAT's `labelmap.txt` for the palette: one `name:r,g,b::` line per class.
fn cvat_labelmap(palette: &Palette) -> String {
    let mut text = String::from("# label:color_rgb:parts:actions\n");
    for e in palette.entries() {
        let [r, g, b] = e.colour;
        let _ = writeln!(text, "{}:{r},{g},{b}::", e.name);
    }
    text
}

fn hand_over_readme(
    dir: &RunDir,
    mission: usize,
    count: usize,
    palette: &Palette,
    cfg: &AnnotationConfig,
) -> String {
    let labels = labels_dir(dir, mission);
    let mut classes = String::new();
    for (c, e) in palette.entries().iter().enumerate() {
        let [r, g, b] = e.colour;
        let _ = writeln!(classes, "  {c}  {:<24} colour {r},{g},{b}", e.name);
    }
    let layout = match cfg.format {
        LabelFormat::Png => format!(
            "Put one label PNG per image into {}, named as the image (rgb_00012.png), \
             of the image's size: in the class colours below, or as a single-channel image \
             of class indices. Class 0 is ignored by training.",
            labels.display()
        ),
        LabelFormat::Cvat => format!(
            "In CVAT, create a task with the labels of labelmap.txt (or import it), upload \
             images/, label, export the task as \"Segmentation mask 1.1\" and unpack the \
             export into {}, so that it holds labelmap.txt and SegmentationClass/.",
            labels.display()
        ),
    };
    let sparse = if cfg.human.sparse_annotations {
        format!(
            "\n\nOnly the white pixels of pixels/<image name> ({} per image) are used: label \
             at least those; every other pixel of a label is ignored.",
            cfg.human.pixels_per_image
        )
    } else {
        String::new()
    };
    format!(
        "Mission {mission}: {count} images in images/ wait for labels.\n\n{layout}{sparse}\n\n\
         Classes:\n{classes}\nlabel_studio_tasks.json lists the images as Label Studio tasks \
         (its brush export is read back only as PNG masks in the layout above).\n\n\
         Then continue the run:  ipp run --resume {}\n",
        dir.root().display()
    )
}

/// The labels a person gave back for a mission.
#[derive(Debug, Clone, PartialEq)]
pub struct TakenLabels {
    /// `(pair, class-index label)` of every labelled image, in pair order.
    pub labels: Vec<(usize, GrayImage)>,
    /// The pairs left without a label (only with `partial`).
    pub unlabelled: Vec<usize>,
}

/// The labels of pairs `pairs` of `mission` from `labels/` as class-index images, each
/// checked against its image's size and the palette. `None` when the folder holds no
/// labels yet; an unreadable or wrong label is an error naming the file, and so is a
/// missing one unless `partial` allows a partial labelling (`ipp run --resume DIR
/// --partial-labels`), whose unlabelled pairs are then listed.
pub fn take_back(
    dir: &RunDir,
    mission: usize,
    pairs: Range<usize>,
    palette: &Palette,
    cfg: &AnnotationConfig,
    max_off_palette_fraction: f64,
    partial: bool,
) -> Result<Option<TakenLabels>, AlError> {
    let root = labels_dir(dir, mission);
    let (masks, table) = match cfg.format {
        LabelFormat::Png => (root.clone(), None),
        LabelFormat::Cvat => (
            root.join("SegmentationClass"),
            Some(root.join("labelmap.txt")),
        ),
    };
    let present =
        |p: &Path| p.is_dir() && std::fs::read_dir(p).is_ok_and(|mut d| d.next().is_some());
    if !present(&masks) {
        return Ok(None);
    }
    let (labelled, unlabelled): (Vec<usize>, Vec<usize>) = pairs
        .clone()
        .partition(|&pair| masks.join(image_name(pair)).is_file());
    if labelled.is_empty() || (!unlabelled.is_empty() && !partial) {
        let names: Vec<String> = unlabelled.iter().copied().map(image_name).collect();
        return Err(AlError::Labels {
            path: masks,
            reason: format!(
                "{} of the mission's {} images have no label: {} (label them, or resume with --partial-labels to train on the labelled ones{})",
                unlabelled.len(),
                pairs.len(),
                names.join(", "),
                if labelled.is_empty() {
                    ", of which there are none"
                } else {
                    ""
                }
            ),
        });
    }
    // Read as `ipp train` and the datasets read labels: colours of the table, or class
    // indices in a single-channel image.
    let colours = match table {
        None => palette.colour_table(),
        Some(path) => cvat_table(&path, palette, &cfg.label_classes)?,
    };
    let labels = labelled
        .into_iter()
        .map(|pair| {
            let path = masks.join(image_name(pair));
            let (image_path, _) = dir.pair(pair);
            let image = image::image_dimensions(&image_path).map_err(|cause| AlError::Image {
                path: image_path.clone(),
                cause,
            })?;
            let (label, _) = read_label_image(&path, &colours, max_off_palette_fraction)
                .map_err(|e| AlError::World(Box::new(e)))?;
            if label.dimensions() != image {
                return Err(AlError::Labels {
                    path,
                    reason: format!(
                        "{} x {} px, but its image {} is {} x {} px",
                        label.width(),
                        label.height(),
                        image_path.display(),
                        image.0,
                        image.1
                    ),
                });
            }
            Ok((pair, label))
        })
        .collect::<Result<Vec<_>, _>>()?;
    Ok(Some(TakenLabels { labels, unlabelled }))
}

/// The label CVAT's export gives the pixels nobody labelled.
const CVAT_BACKGROUND: &str = "background";

/// CVAT's `labelmap.txt` at `path` as a colour table onto the palette's classes: each
/// label name is a key of `names`, a palette class's name (case-insensitive), or CVAT's
/// `background`, which is class 0 (ignore).
fn cvat_table(
    path: &Path,
    palette: &Palette,
    names: &BTreeMap<String, u8>,
) -> Result<ColourTable, AlError> {
    let text = std::fs::read_to_string(path).map_err(|e| AlError::io(path, e))?;
    let bad = |line: usize, reason: String| AlError::Labels {
        path: path.to_owned(),
        reason: format!("line {line}: {reason}"),
    };
    let by_name: HashMap<String, u8> = palette
        .entries()
        .iter()
        .enumerate()
        .map(|(c, e)| (e.name.to_lowercase(), c as u8))
        .collect();
    let mut rows = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let line_no = i + 1;
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let mut fields = line.split(':');
        let (Some(name), Some(colour)) = (fields.next(), fields.next()) else {
            return Err(bad(line_no, "expected `name:r,g,b:parts:actions`".into()));
        };
        let channels: Vec<u8> = colour
            .split(',')
            .map(|v| v.trim().parse::<u8>())
            .collect::<Result<_, _>>()
            .map_err(|_| {
                bad(
                    line_no,
                    format!("colour `{colour}` is not r,g,b in 0..=255"),
                )
            })?;
        let [r, g, b] = channels[..] else {
            return Err(bad(line_no, format!("colour `{colour}` is not r,g,b")));
        };
        // CVAT's export always lists `background`, its colour for unlabelled pixels.
        let unlabelled = name.eq_ignore_ascii_case(CVAT_BACKGROUND).then_some(0);
        let class = names
            .get(name)
            .copied()
            .or_else(|| by_name.get(&name.to_lowercase()).copied())
            .or(unlabelled)
            .ok_or_else(|| {
                bad(
                    line_no,
                    format!(
                        "label `{name}` is no class of the palette ({}) and not in `annotations.label_classes`",
                        palette
                            .entries()
                            .iter()
                            .map(|e| e.name.as_str())
                            .collect::<Vec<_>>()
                            .join(", ")
                    ),
                )
            })?;
        if usize::from(class) >= palette.len() {
            return Err(bad(
                line_no,
                format!(
                    "label `{name}` maps to class {class}, but the palette has {} classes",
                    palette.len()
                ),
            ));
        }
        rows.push(([r, g, b], class));
    }
    ColourTable::new(rows, palette.len()).map_err(|reason| AlError::Labels {
        path: path.to_owned(),
        reason,
    })
}

/// Writes the taken-back labels as the run's class-index label files.
pub fn store_labels(dir: &RunDir, taken: &TakenLabels) -> Result<Vec<PathBuf>, AlError> {
    taken
        .labels
        .iter()
        .map(|(pair, label)| {
            let (_, path) = dir.pair(*pair);
            write_png(&path, label).map_err(|e| AlError::io(&path, e))?;
            Ok(path)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::OpenMode;
    use image::{Luma, Rgb, RgbImage};

    /// A run folder with the images of pairs 0..2 (4 x 2 px) of mission 0.
    fn run_with_images(tmp: &Path) -> RunDir {
        let dir = RunDir::open(&tmp.join("run"), OpenMode::New).unwrap();
        for pair in 0..2 {
            let (image, _) = dir.pair(pair);
            std::fs::create_dir_all(image.parent().unwrap()).unwrap();
            RgbImage::new(4, 2).save(&image).unwrap();
        }
        dir
    }

    #[test]
    fn png_labels_come_back_in_colours_or_indices_and_bad_ones_are_named() {
        let tmp = tempfile::tempdir().unwrap();
        let dir = run_with_images(tmp.path());
        let palette = Palette::potsdam();
        let cfg = AnnotationConfig::default();
        let take = |dir: &RunDir| take_back(dir, 0, 0..2, &palette, &cfg, 0.05, false);
        let handed = hand_over(&dir, 0, 0..2, &palette, &cfg).unwrap();
        assert!(handed.join("images/rgb_00001.png").is_file());
        assert!(read(&handed.join("labelmap.txt")).contains("building:0,0,255::"));
        assert!(read(&handed.join("label_studio_tasks.json")).contains("rgb_00000.png"));
        assert!(take(&dir).unwrap().is_none(), "no labels yet");

        let labels = labels_dir(&dir, 0);
        std::fs::create_dir_all(&labels).unwrap();
        let building = palette.colour(2).unwrap();
        RgbImage::from_pixel(4, 2, Rgb(building))
            .save(labels.join("rgb_00000.png"))
            .unwrap();
        let missing = take(&dir).unwrap_err().to_string();
        assert!(
            missing.contains("1 of the mission's 2 images")
                && missing.contains("rgb_00001.png")
                && missing.contains("--partial-labels"),
            "{missing}"
        );
        // With a partial labelling allowed, the labelled image comes back and the other
        // is listed.
        let partial = take_back(&dir, 0, 0..2, &palette, &cfg, 0.05, true)
            .unwrap()
            .unwrap();
        assert_eq!(partial.unlabelled, vec![1]);
        assert_eq!(partial.labels.len(), 1);
        assert_eq!(partial.labels[0].0, 0);
        GrayImage::from_pixel(4, 2, Luma([3]))
            .save(labels.join("rgb_00001.png"))
            .unwrap();
        let back = take(&dir).unwrap().unwrap();
        assert!(back.unlabelled.is_empty());
        assert_eq!(back.labels[0].1, GrayImage::from_pixel(4, 2, Luma([2])));
        assert_eq!(back.labels[1].1, GrayImage::from_pixel(4, 2, Luma([3])));

        GrayImage::from_pixel(4, 2, Luma([9]))
            .save(labels.join("rgb_00001.png"))
            .unwrap();
        let index = take(&dir).unwrap_err().to_string();
        assert!(
            index.contains("rgb_00001.png") && index.contains("class index 9"),
            "{index}"
        );
        GrayImage::from_pixel(3, 2, Luma([1]))
            .save(labels.join("rgb_00001.png"))
            .unwrap();
        let size = take(&dir).unwrap_err().to_string();
        assert!(
            size.contains("3 x 2 px") && size.contains("4 x 2 px"),
            "{size}"
        );
        RgbImage::from_pixel(4, 2, Rgb([1, 2, 3]))
            .save(labels.join("rgb_00001.png"))
            .unwrap();
        let off = take(&dir).unwrap_err().to_string();
        assert!(off.contains("max_off_palette_fraction"), "{off}");
    }

    #[test]
    fn a_sparse_hand_over_marks_the_pixels_to_label() {
        let tmp = tempfile::tempdir().unwrap();
        let dir = run_with_images(tmp.path());
        let mut cfg = AnnotationConfig::default();
        cfg.human.sparse_annotations = true;
        cfg.human.pixels_per_image = 2;
        for pair in 0..2 {
            let mut mask = ndarray::Array2::from_elem((2, 4), false);
            mask[[pair, 3 - pair]] = true;
            mask[[1, 1]] = true;
            let path = dir.label_mask(pair);
            std::fs::create_dir_all(path.parent().unwrap()).unwrap();
            ndarray_npy::write_npy(&path, &mask).unwrap();
        }
        let handed = hand_over(&dir, 0, 0..2, &Palette::potsdam(), &cfg).unwrap();
        let marked = image::open(handed.join("pixels/rgb_00001.png"))
            .unwrap()
            .to_luma8();
        let white: Vec<(u32, u32)> = marked
            .enumerate_pixels()
            .filter(|(_, _, p)| p.0[0] == 255)
            .map(|(x, y, _)| (x, y))
            .collect();
        assert_eq!(white, [(1, 1), (2, 1)]);
        assert!(read(&handed.join("README.txt")).contains("Only the white pixels of pixels/"));
    }

    #[test]
    fn cvat_label_names_map_by_the_palette_or_the_table() {
        let tmp = tempfile::tempdir().unwrap();
        let dir = run_with_images(tmp.path());
        let palette = Palette::potsdam();
        let mut cfg = AnnotationConfig {
            annotator: Annotator::Person,
            format: LabelFormat::Cvat,
            ..AnnotationConfig::default()
        };
        let labels = labels_dir(&dir, 0);
        std::fs::create_dir_all(labels.join("SegmentationClass")).unwrap();
        // CVAT's own colours and names: "Building" is a palette class by name, "shed"
        // is not.
        std::fs::write(
            labels.join("labelmap.txt"),
            "# label:color_rgb:parts:actions\nbackground:0,0,0::\nBuilding:250,50,83::\nshed:10,20,30::\n",
        )
        .unwrap();
        for pair in 0..2 {
            RgbImage::from_fn(4, 2, |x, _| {
                Rgb(if x < 2 { [250, 50, 83] } else { [10, 20, 30] })
            })
            .save(labels.join(format!("SegmentationClass/rgb_{pair:05}.png")))
            .unwrap();
        }
        let take = |cfg: &AnnotationConfig| take_back(&dir, 0, 0..2, &palette, cfg, 0.05, false);
        let unknown = take(&cfg).unwrap_err().to_string();
        assert!(
            unknown.contains("line 4") && unknown.contains("`shed`"),
            "{unknown}"
        );
        cfg.label_classes.insert("shed".into(), 2);
        let back = take(&cfg).unwrap().unwrap();
        assert_eq!(
            back.labels[1].1,
            GrayImage::from_pixel(4, 2, Luma([2])),
            "both building"
        );
        cfg.label_classes.insert("shed".into(), 7);
        let past = take(&cfg).unwrap_err().to_string();
        assert!(past.contains("class 7"), "{past}");
    }

    fn read(path: &Path) -> String {
        std::fs::read_to_string(path).unwrap()
    }
}
