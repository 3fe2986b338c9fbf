//! Pseudo labels (the semi-supervised successor, RA-L 2024): after each mission, labels
//! for images nobody labelled, rendered from the mission's map (or a fresh prediction
//! of the network that flew it) at the pixels it is most certain of. They are rebuilt
//! for every retraining from that mission's map, over every mission's images so far
//! ([`PseudoImageSource`]), and trained in mixed batches with the human labels.
//!
//! Per image: the candidates are the pixels the map has observed (every pixel for a
//! prediction), whose most probable class is not the ignore class and whose uncertainty
//! is below `uncertainty_threshold`; of those, a per-image sampler ranked from the least
//! uncertain end ([`Preference::LeastUncertain`]) takes the mission's pixel count, or
//! `distribution_alignment` labels every candidate under its class's threshold (over all
//! the retraining's images at once), or, with `sparse_annotations: false`, every
//! candidate is taken. A chosen pixel's label is its most probable class; the others are
//! the ignore class. An image left without a chosen pixel is not trained on.
//!
//! The labels are written as class-index PNGs to
//! `missions/mission_NN/pseudo_labels/` (`stream_MM_IIII.png` for stream image `IIII` of
//! mission `MM`, `pair_PPPPP.png` for a waypoint pair), each with the uncertainty it was
//! rendered with (`<name>_uncertainty.npy`), and journaled with the mission
//! ([`PseudoRecord`]), so a resume trains on the very labels the map gave.

use crate::annotation::{PseudoImageSource, PseudoLabels};
use crate::mission::StoredImage;
use crate::seeds::{self, Stream};
use crate::{AlError, RunDir};
use image::{GrayImage, Luma};
use ipp_annotate::{ImageScores, Preference, align_distribution, sample};
use ipp_core::fsutil::{write_atomic, write_png};
use ndarray::{Array2, Array3};
use ndarray_npy::WriteNpyExt;
use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::SeedableRng;
use serde::{Deserialize, Serialize};
use std::path::PathBuf;

/// The image file of `image` in `dir`.
#[must_use]
pub fn image_path(dir: &RunDir, image: &StoredImage) -> PathBuf {
    match *image {
        StoredImage::Stream { mission, index, .. } => dir.stream(mission, index),
        StoredImage::Labelled { pair, .. } => dir.pair(pair).0,
    }
}

/// The name the pseudo label of `image` takes (without extension).
fn label_name(image: &StoredImage) -> String {
    match *image {
        StoredImage::Stream { mission, index, .. } => format!("stream_{mission:02}_{index:04}"),
        StoredImage::Labelled { pair, .. } => format!("pair_{pair:05}"),
    }
}

/// One pseudo-labelled image of a retraining, as the mission's journal keeps it.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PseudoRecord {
    /// The image, relative to the run folder.
    pub image: String,
    /// Its class-index pseudo label, relative to the run folder.
    pub label: String,
    /// The uncertainty its labels were rendered with (`H x W` f32 `.npy`, relative to the
    /// run folder), which uncertainty-aware label smoothing weighs each pixel by.
    pub uncertainty: String,
    /// Pixels with a pseudo label (the rest is the ignore class).
    pub pixels: u64,
}

/// What one mission's pseudo labelling needs besides the images.
#[derive(Debug, Clone)]
pub struct PseudoContext {
    /// The run seed: each image's pixel draw derives from it.
    pub run_seed: u64,
    /// The mission just flown, whose map the labels come from.
    pub mission: usize,
    /// Missions of the run (the pixel schedule's length).
    pub missions: usize,
    /// The class that is no label (never pseudo-labelled).
    pub ignore: u8,
    /// Prior class frequencies for `distribution_alignment` (the human labels'; the
    /// ignore class is zeroed by the alignment).
    pub class_frequencies: Vec<f64>,
}

/// One image's scores: class probabilities `K x H x W`, uncertainty `H x W` and whether
/// each pixel has been observed `H x W`.
pub type PseudoScores = (Array3<f32>, Array2<f32>, Array2<bool>);

/// The images `cfg.image_source` names among `stream` (every mission's stream images so
/// far) and `waypoints` (every mission's pairs so far), as [`stored_images`] lists them.
///
/// [`stored_images`]: crate::mission::stored_images
#[must_use]
pub fn pseudo_images(
    cfg: &PseudoLabels,
    (stream, waypoints): (Vec<StoredImage>, Vec<StoredImage>),
) -> Vec<StoredImage> {
    match cfg.image_source {
        PseudoImageSource::InBetween => stream,
        PseudoImageSource::Waypoint => waypoints,
    }
}

/// Renders, writes and returns the pseudo labels of `images` after `ctx.mission`, each
/// scored by `scores` (called once per image, in order, with its place in `images`). Deterministic for
/// deterministic scores: a resume that redoes it writes the same files.
pub fn render_pseudo_labels(
    dir: &RunDir,
    cfg: &PseudoLabels,
    ctx: &PseudoContext,
    images: &[StoredImage],
    mut scores: impl FnMut(usize, &StoredImage) -> Result<PseudoScores, AlError>,
) -> Result<Vec<PseudoRecord>, AlError> {
    let fail = |image: &StoredImage, reason: String| AlError::Mission {
        mission: ctx.mission,
        reason: format!(
            "pseudo-labelling {}: {reason}",
            image_path(dir, image).display()
        ),
    };
    let folder = dir.mission(ctx.mission).join("pseudo_labels");
    // Rebuilt in full: a resume that redoes the mission leaves no label of an earlier try.
    match std::fs::remove_dir_all(&folder) {
        Err(e) if e.kind() != std::io::ErrorKind::NotFound => {
            return Err(AlError::io(&folder, e));
        }
        _ => {}
    }
    std::fs::create_dir_all(&folder).map_err(|e| AlError::io(&folder, e))?;
    let n = cfg.pixels_after(ctx.mission, ctx.missions);
    let aligned = cfg.sparse_annotations
        && cfg.sampling_method.name == ipp_annotate::SamplingMethod::DistributionAlignment;
    // The alignment ranks all images at once; the per-image rules need one at a time.
    let mut kept: Vec<(Array3<f32>, Array2<bool>)> = Vec::new();
    let mut chosen: Vec<(Array2<u8>, Array2<f32>, Array2<bool>)> = Vec::new();
    for (i, image) in images.iter().enumerate() {
        let (probabilities, uncertainty, known) = scores(i, image)?;
        let classes = ipp_core::most_probable_class(&probabilities);
        let candidates = ndarray::Zip::from(&known)
            .and(&classes)
            .and(&uncertainty)
            .map_collect(|&k, &c, &u| k && c != ctx.ignore && u < cfg.uncertainty_threshold as f32);
        if aligned {
            kept.push((probabilities, candidates));
            chosen.push((classes, uncertainty, Array2::default((0, 0))));
            continue;
        }
        let mask = if cfg.sparse_annotations {
            let ranked =
                ImageScores::new(probabilities.view(), uncertainty.view(), candidates.view())
                    .map_err(|e| fail(image, e.to_string()))?;
            let mut rng = ChaCha8Rng::seed_from_u64(seeds::derive(
                ctx.run_seed,
                Stream::PseudoLabels,
                ctx.mission,
                i,
            ));
            sample(
                &cfg.sampling_method,
                &ranked,
                n,
                Preference::LeastUncertain,
                &mut rng,
            )
            .map_err(|e| fail(image, e.to_string()))?
            .mask
        } else {
            candidates
        };
        chosen.push((classes, uncertainty, mask));
    }
    if aligned && !kept.is_empty() {
        let scored = kept
            .iter()
            .zip(&chosen)
            .zip(images)
            .map(|(((p, m), (_, u, _)), image)| {
                ImageScores::new(p.view(), u.view(), m.view())
                    .map_err(|e| fail(image, e.to_string()))
            })
            .collect::<Result<Vec<_>, _>>()?;
        let alignment = align_distribution(
            &scored,
            n,
            &ctx.class_frequencies,
            Some(usize::from(ctx.ignore)),
        )
        .map_err(|e| AlError::Mission {
            mission: ctx.mission,
            reason: format!("aligning the pseudo labels' class distribution: {e}"),
        })?;
        for ((_, _, mask), aligned) in chosen.iter_mut().zip(alignment.masks) {
            *mask = aligned;
        }
    }
    let mut records = Vec::new();
    for (image, (classes, uncertainty, mask)) in images.iter().zip(chosen) {
        let pixels = mask.iter().filter(|&&m| m).count();
        if pixels == 0 {
            continue;
        }
        let (h, w) = classes.dim();
        let label = GrayImage::from_fn(w as u32, h as u32, |x, y| {
            let at = [y as usize, x as usize];
            Luma([if mask[at] { classes[at] } else { ctx.ignore }])
        });
        let name = label_name(image);
        let path = folder.join(format!("{name}.png"));
        write_png(&path, &label).map_err(|e| AlError::io(&path, e))?;
        let weights = folder.join(format!("{name}_uncertainty.npy"));
        write_atomic(&weights, |w| {
            uncertainty.write_npy(w).map_err(std::io::Error::other)
        })
        .map_err(|e| AlError::io(&weights, e))?;
        records.push(PseudoRecord {
            image: relative(dir, &image_path(dir, image)),
            label: relative(dir, &path),
            uncertainty: relative(dir, &weights),
            pixels: pixels as u64,
        });
    }
    Ok(records)
}

/// The path of `path` inside the run folder, as the journal spells it.
fn relative(dir: &RunDir, path: &std::path::Path) -> String {
    path.strip_prefix(dir.root())
        .unwrap_or(path)
        .to_string_lossy()
        .into_owned()
}

/// Class frequencies of the labelled pixels of `labels` (`K` classes; the ignore class
/// counted too, the alignment zeroes it), normalised to sum to 1 (all 0 for no pixel).
#[must_use]
pub fn class_frequencies<'a>(
    labels: impl IntoIterator<Item = &'a GrayImage>,
    k: usize,
) -> Vec<f64> {
    let mut counts = vec![0u64; k];
    for label in labels {
        for &c in label.iter() {
            if let Some(n) = counts.get_mut(usize::from(c)) {
                *n += 1;
            }
        }
    }
    let total: u64 = counts.iter().sum();
    counts
        .iter()
        .map(|&n| {
            if total == 0 {
                0.0
            } else {
                n as f64 / total as f64
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::OpenMode;
    use ndarray::Array3;

    /// Class 1 left of column 2, class 2 right of it, on a 4 x 4 image; uncertainty
    /// rising with the pixel's row-major index.
    fn scores() -> PseudoScores {
        let probs = Array3::from_shape_fn((3, 4, 4), |(c, _, x)| {
            let class = if x < 2 { 1 } else { 2 };
            if c == class { 0.8 } else { 0.1 }
        });
        let uncertainty = Array2::from_shape_fn((4, 4), |(y, x)| (y * 4 + x) as f32 / 16.0);
        (probs, uncertainty, Array2::from_elem((4, 4), true))
    }

    fn context(mission: usize) -> PseudoContext {
        PseudoContext {
            run_seed: 3,
            mission,
            missions: 3,
            ignore: 0,
            class_frequencies: vec![0.0, 0.5, 0.5],
        }
    }

    fn image(index: usize) -> StoredImage {
        StoredImage::Stream {
            mission: 0,
            index,
            pose: ipp_core::Pose::new(0.0, 0.0, 1.0),
        }
    }

    fn read_label(dir: &RunDir, record: &PseudoRecord) -> GrayImage {
        image::open(dir.root().join(&record.label))
            .unwrap()
            .to_luma8()
    }

    #[test]
    fn the_schedule_is_the_references_linspace() {
        let cfg = PseudoLabels {
            min_pixels_per_image: 100,
            max_pixels_per_image: 1000,
            ..PseudoLabels::default()
        };
        let counts: Vec<usize> = (0..4).map(|m| cfg.pixels_after(m, 4)).collect();
        assert_eq!(counts, [100, 400, 700, 1000]);
        assert_eq!(cfg.pixels_after(0, 1), 100);
        // numpy: int(linspace(100, 1001, 3)[1]) = int(550.5) = 550.
        let odd = PseudoLabels {
            max_pixels_per_image: 1001,
            ..cfg
        };
        assert_eq!(odd.pixels_after(1, 3), 550);
    }

    #[test]
    fn the_least_uncertain_candidates_get_their_class_and_the_rest_is_ignored() {
        let tmp = tempfile::tempdir().unwrap();
        let dir = RunDir::open(&tmp.path().join("run"), OpenMode::New).unwrap();
        // Dense: every observed pixel below the threshold that is not predicted as the
        // ignore class.
        let dense = PseudoLabels {
            use_pseudo_labels: true,
            sparse_annotations: false,
            uncertainty_threshold: 0.5,
            ..PseudoLabels::default()
        };
        let unobserved = |mut s: PseudoScores| {
            s.2[[0, 0]] = false;
            s
        };
        let records = render_pseudo_labels(&dir, &dense, &context(0), &[image(1)], |_, _| {
            Ok(unobserved(scores()))
        })
        .unwrap();
        assert_eq!(records.len(), 1);
        assert_eq!(records[0].image, "missions/mission_00/stream/0001.png");
        assert_eq!(
            records[0].label,
            "missions/mission_00/pseudo_labels/stream_00_0001.png"
        );
        // Rows 0 and 1 (uncertainty < 0.5) but the unobserved corner.
        assert_eq!(records[0].pixels, 7);
        let weights: Array2<f32> =
            ndarray_npy::read_npy(dir.root().join(&records[0].uncertainty)).unwrap();
        assert_eq!(weights, scores().1);
        let label = read_label(&dir, &records[0]);
        assert_eq!(
            label.as_raw(),
            &[0, 1, 2, 2, 1, 1, 2, 2, 0, 0, 0, 0, 0, 0, 0, 0]
        );

        // Sparse: uncertainty_random over the 25 % least uncertain (4 pixels, row 0),
        // 2 drawn after mission 0 (min), 3 after mission 2 (max).
        let sparse = PseudoLabels {
            use_pseudo_labels: true,
            min_pixels_per_image: 2,
            max_pixels_per_image: 3,
            sampling_method: ipp_annotate::SamplingMethodConfig {
                pixel_share: 0.25,
                ..ipp_annotate::SamplingMethodConfig::pseudo_labels()
            },
            ..PseudoLabels::default()
        };
        for (mission, expected) in [(0, 2), (2, 3)] {
            let records =
                render_pseudo_labels(&dir, &sparse, &context(mission), &[image(0)], |_, _| {
                    Ok(scores())
                })
                .unwrap();
            assert_eq!(records[0].pixels, expected);
            let label = read_label(&dir, &records[0]);
            let labelled: Vec<usize> = (0..16).filter(|&i| label.as_raw()[i] != 0).collect();
            assert!(labelled.iter().all(|&i| i < 4), "{labelled:?}");
            for &i in &labelled {
                assert_eq!(label.as_raw()[i], if i % 4 < 2 { 1 } else { 2 });
            }
            let again =
                render_pseudo_labels(&dir, &sparse, &context(mission), &[image(0)], |_, _| {
                    Ok(scores())
                })
                .unwrap();
            assert_eq!(read_label(&dir, &again[0]), label, "seeded");
        }
    }

    #[test]
    fn an_image_without_a_candidate_is_left_out_and_old_labels_go() {
        let tmp = tempfile::tempdir().unwrap();
        let dir = RunDir::open(&tmp.path().join("run"), OpenMode::New).unwrap();
        let cfg = PseudoLabels {
            use_pseudo_labels: true,
            sparse_annotations: false,
            ..PseudoLabels::default()
        };
        let folder = dir.mission(0).join("pseudo_labels");
        std::fs::create_dir_all(&folder).unwrap();
        std::fs::write(folder.join("stream_00_0009.png"), b"stale").unwrap();
        let never_seen = |_: usize, _: &StoredImage| {
            let (p, u, _) = scores();
            Ok((p, u, Array2::from_elem((4, 4), false)))
        };
        let records =
            render_pseudo_labels(&dir, &cfg, &context(0), &[image(0)], never_seen).unwrap();
        assert!(records.is_empty());
        assert_eq!(
            std::fs::read_dir(&folder).unwrap().count(),
            0,
            "no label, no weights"
        );
    }

    #[test]
    fn distribution_alignment_labels_each_class_up_to_its_quota() {
        let tmp = tempfile::tempdir().unwrap();
        let dir = RunDir::open(&tmp.path().join("run"), OpenMode::New).unwrap();
        let cfg = PseudoLabels {
            use_pseudo_labels: true,
            min_pixels_per_image: 4,
            max_pixels_per_image: 4,
            sampling_method: ipp_annotate::SamplingMethodConfig {
                name: ipp_annotate::SamplingMethod::DistributionAlignment,
                ..ipp_annotate::SamplingMethodConfig::pseudo_labels()
            },
            ..PseudoLabels::default()
        };
        // alpha = 4 / 16 over 2 images: 8 pixels, 4 per class at frequencies 1/2, 1/2:
        // the 4 least uncertain pixels of each class over both images.
        let records =
            render_pseudo_labels(&dir, &cfg, &context(0), &[image(0), image(1)], |_, _| {
                Ok(scores())
            })
            .unwrap();
        let total: u64 = records.iter().map(|r| r.pixels).sum();
        assert_eq!(total, 8);
        let label = read_label(&dir, &records[0]);
        assert_eq!(
            &label.as_raw()[..8],
            &[1, 1, 2, 2, 0, 0, 0, 0],
            "rows 0 of both images hold the lowest uncertainties"
        );
    }

    #[test]
    fn frequencies_count_every_class() {
        let a = GrayImage::from_raw(2, 1, vec![1, 2]).unwrap();
        let b = GrayImage::from_raw(2, 1, vec![2, 0]).unwrap();
        assert_eq!(class_frequencies([&a, &b], 3), [0.25, 0.25, 0.5]);
        assert_eq!(class_frequencies([], 2), [0.0, 0.0]);
    }
}
