//! Train / validation / test datasets sampled from disjoint bands of a world.
//!
//! Layout (as the reference): `{training_set,validation_set,test_set}/image/rgb_%05d.png`
//! and `.../anno/gt_%05d.png`; annotations are COLOUR label PNGs in the world's
//! palette (what the reference stores for Potsdam), decoded by [`load_split`].
//! Each split folder also holds `poses.csv` (`index,x,y,z` in metres) and the root a
//! `split.yaml` naming every band and count.

use crate::config::{DatasetConfig, SplitAxis};
use crate::image_io::{read_label_image, read_rgb, write_png_rgb};
use crate::{Result, SimulatedCamera, WorldError};
use image::{GrayImage, RgbImage};
use ipp_core::fsutil::{
    claim_output_dir, create_output_dir, remove_output_dir, write_atomic_bytes,
};
use ipp_core::memory::check_fits_in_memory;
use ipp_core::{ConfigError, Palette, Pose, Rect, WithinSection};
use ndarray::Array2;
use ndarray_npy::ReadNpyExt;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Folder names of the three splits, in band order.
pub const SPLITS: [&str; 3] = ["training_set", "validation_set", "test_set"];

/// One split's band of the world and what was sampled in it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SplitArea {
    /// Folder name.
    pub name: String,
    /// The band, metres; every footprint lies inside it.
    pub area: Rect,
    /// Number of images.
    pub count: usize,
}

/// Contents of `split.yaml`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SplitSummary {
    /// World size `[width, height]` px.
    pub world_range: [usize; 2],
    /// World ground sampling distance, metres per pixel.
    pub gsd: f64,
    /// Survey altitude of every pose, metres.
    pub altitude: f64,
    /// Image size `[width, height]` px.
    pub resolution: [usize; 2],
    /// Seed of the pose sampling (`dataset.seed`).
    pub seed: u64,
    /// The three bands in [`SPLITS`] order, with their image counts.
    pub splits: Vec<SplitArea>,
}

/// The three bands for `cfg` over `world` (training first), each checked to be
/// wide enough for one footprint at the survey altitude when it is to hold images.
pub fn split_areas(
    world: &Rect,
    camera: &ipp_core::Camera,
    cfg: &DatasetConfig,
) -> Result<Vec<SplitArea>> {
    cfg.validate().within("dataset")?;
    let f = &cfg.fractions;
    let counts = [
        cfg.counts.training_set,
        cfg.counts.validation_set,
        cfg.counts.test_set,
    ];
    let fractions = [f.training_set, f.validation_set, f.test_set];
    let [hx, hy] = camera.half_extent(cfg.altitude);
    let (len, need) = match cfg.split_axis {
        SplitAxis::X => (world.width(), 2.0 * hx),
        SplitAxis::Y => (world.height(), 2.0 * hy),
    };
    let across_need = match cfg.split_axis {
        SplitAxis::X => (world.height(), 2.0 * hy),
        SplitAxis::Y => (world.width(), 2.0 * hx),
    };
    if across_need.0 + 1e-9 < across_need.1 {
        return Err(ConfigError::new(
            "dataset.altitude",
            cfg.altitude,
            format!(
                "the {:.1} m footprint does not fit the {:.1} m world",
                across_need.1, across_need.0
            ),
        )
        .into());
    }
    let mut start = 0.0;
    let mut out = Vec::with_capacity(3);
    for (i, name) in SPLITS.iter().enumerate() {
        let end = if i == 2 {
            len
        } else {
            start + fractions[i] * len
        };
        let area = match cfg.split_axis {
            SplitAxis::X => Rect::new(world.x0 + start, world.y0, world.x0 + end, world.y1),
            SplitAxis::Y => Rect::new(world.x0, world.y0 + start, world.x1, world.y0 + end),
        };
        if counts[i] > 0 && end - start + 1e-9 < need {
            return Err(ConfigError::new(
                format!("dataset.fractions.{name}"),
                fractions[i],
                format!(
                    "band of {:.1} m is narrower than the {need:.1} m footprint at {} m",
                    end - start,
                    cfg.altitude
                ),
            )
            .into());
        }
        out.push(SplitArea {
            name: (*name).to_owned(),
            area,
            count: counts[i],
        });
        start = end;
    }
    Ok(out)
}

/// Refuses counts that cannot make a dataset: more images in a split than its band has
/// distinct camera positions at the world's resolution, or more pairs than fit in the
/// memory available now (training and evaluation load a dataset whole).
fn check_counts(camera: &SimulatedCamera, cfg: &DatasetConfig, splits: &[SplitArea]) -> Result<()> {
    let gsd = camera.world().gsd();
    for split in splits {
        let valid = camera
            .camera()
            .valid_positions(&split.area, cfg.altitude, 0.0);
        let along = |len: f64| (len.max(0.0) / gsd).floor() as u128 + 1;
        let positions = along(valid.x1 - valid.x0) * along(valid.y1 - valid.y0);
        if split.count as u128 > positions {
            return Err(ConfigError::new(
                format!("dataset.counts.{}", split.name),
                split.count,
                format!(
                    "its band holds only {positions} distinct camera positions at the world's {gsd} m/px"
                ),
            )
            .into());
        }
    }
    let [w, h] = camera.camera().resolution();
    let images: usize = splits.iter().map(|s| s.count).sum();
    // An RGB image and its one-channel label.
    let bytes = images as u64 * (w * h * 4) as u64;
    check_fits_in_memory(
        &format!("loading {images} image pairs of {w} x {h} px"),
        bytes,
    )
    .map_err(|reason| ConfigError::new("dataset.counts", images, reason).into())
}

/// Renders the dataset into `out_dir`. Poses are uniform over the positions whose
/// footprint stays inside the split's band. Refuses a non-empty `out_dir` unless
/// `force`, and even then replaces only a folder this tool created (see
/// [`ipp_core::fsutil::remove_output_dir`]); everything is written to a sibling
/// temporary folder first and renamed into place, so an interrupted run leaves no
/// half-written dataset.
pub fn generate_dataset(
    camera: &SimulatedCamera,
    cfg: &DatasetConfig,
    out_dir: &Path,
    force: bool,
) -> Result<SplitSummary> {
    let world = camera.world();
    let splits = split_areas(&world.extent(), camera.camera(), cfg)?;
    check_counts(camera, cfg, &splits)?;
    // Refuse a folder that is not ours before rendering anything.
    claim_output_dir(out_dir, force)?;
    let tmp = temp_sibling(out_dir);
    remove_output_dir(&tmp)?;
    create_output_dir(&tmp, "dataset")?;
    let result = write_all(camera, cfg, &splits, &tmp);
    if let Err(e) = result {
        let _ = remove_output_dir(&tmp);
        return Err(e);
    }
    remove_output_dir(out_dir)?;
    std::fs::rename(&tmp, out_dir).map_err(WorldError::io(out_dir))?;
    Ok(SplitSummary {
        world_range: [world.width(), world.height()],
        gsd: world.gsd(),
        altitude: cfg.altitude,
        resolution: camera.camera().resolution(),
        seed: cfg.seed,
        splits,
    })
}

fn temp_sibling(out_dir: &Path) -> PathBuf {
    let name = out_dir
        .file_name()
        .map_or_else(|| "dataset".into(), |n| n.to_string_lossy().into_owned());
    out_dir.with_file_name(format!(".{name}.partial-{}", std::process::id()))
}

fn write_all(
    camera: &SimulatedCamera,
    cfg: &DatasetConfig,
    splits: &[SplitArea],
    root: &Path,
) -> Result<()> {
    let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed);
    let palette = camera.world().palette();
    for split in splits {
        let valid = camera
            .camera()
            .valid_positions(&split.area, cfg.altitude, 0.0);
        let poses: Vec<Pose> = (0..split.count)
            .map(|_| {
                let x = valid.x0 + rng.random::<f64>() * (valid.x1 - valid.x0).max(0.0);
                let y = valid.y0 + rng.random::<f64>() * (valid.y1 - valid.y0).max(0.0);
                Pose::new(x, y, cfg.altitude)
            })
            .collect();
        let dir = root.join(&split.name);
        for sub in ["image", "anno"] {
            let d = dir.join(sub);
            std::fs::create_dir_all(&d).map_err(WorldError::io(&d))?;
        }
        poses
            .par_iter()
            .enumerate()
            .try_for_each(|(i, pose)| -> Result<()> {
                let image = camera.render(pose)?.image;
                let label = camera.render_label(pose)?;
                write_png_rgb(&image, &dir.join(format!("image/rgb_{i:05}.png")))?;
                write_png_rgb(
                    &palette.encode(&label)?,
                    &dir.join(format!("anno/gt_{i:05}.png")),
                )
            })?;
        let csv: String = std::iter::once("index,x,y,z\n".to_owned())
            .chain(
                poses
                    .iter()
                    .enumerate()
                    .map(|(i, p)| format!("{i},{},{},{}\n", p.x, p.y, p.z)),
            )
            .collect();
        let path = dir.join("poses.csv");
        write_atomic_bytes(&path, csv.as_bytes()).map_err(WorldError::io(&path))?;
    }
    let summary = SplitSummary {
        world_range: [camera.world().width(), camera.world().height()],
        gsd: camera.world().gsd(),
        altitude: cfg.altitude,
        resolution: camera.camera().resolution(),
        seed: cfg.seed,
        splits: splits.to_vec(),
    };
    let path = root.join("split.yaml");
    let text = serde_yaml_ng::to_string(&summary).map_err(WorldError::yaml(&path))?;
    write_atomic_bytes(&path, text.as_bytes()).map_err(WorldError::io(&path))
}

/// A loaded split: `(image, class-index label)` pairs in file order.
#[derive(Debug, Clone, PartialEq)]
pub struct LabelledSplit {
    /// RGB image and class indices into the palette, the same size; sorted by file
    /// name.
    pub pairs: Vec<(RgbImage, GrayImage)>,
    /// Label pixels of all images whose colour was outside the palette (now class 0).
    pub off_palette_pixels: u64,
}

/// The mask of labelled pixels of the sparse label `anno/gt_<stem>.png` of a split: a
/// boolean `H x W` array in `anno_mask/gt_mask_<stem>.npy` (ipp-ssl's layout).
#[must_use]
pub fn label_mask_path(split: &Path, stem: &str) -> PathBuf {
    split.join("anno_mask").join(format!("gt_mask_{stem}.npy"))
}

/// Reads a labelled-pixel mask ([`label_mask_path`]) and checks it is `height x width`.
pub fn read_label_mask(path: &Path, height: usize, width: usize) -> Result<Array2<bool>> {
    let bad = |reason: String| WorldError::LabelMask {
        path: path.to_path_buf(),
        reason,
    };
    let file = std::fs::File::open(path).map_err(WorldError::io(path))?;
    let mask = Array2::<bool>::read_npy(file)
        .map_err(|e| bad(format!("not a boolean 2-D .npy array ({e})")))?;
    if mask.dim() != (height, width) {
        return Err(bad(format!(
            "{} x {} px, but its label is {width} x {height} px",
            mask.ncols(),
            mask.nrows()
        )));
    }
    Ok(mask)
}

/// `label` with every pixel outside `mask` (of the label's size, [`read_label_mask`])
/// set to `ignore`, the class training skips: a sparse label as training reads it.
#[must_use]
pub fn keep_labelled(mut label: GrayImage, mask: &Array2<bool>, ignore: u8) -> GrayImage {
    for (x, y, pixel) in label.enumerate_pixels_mut() {
        if !mask[[y as usize, x as usize]] {
            pixel.0[0] = ignore;
        }
    }
    label
}

/// Loads one split folder (e.g. `dataset/training_set`); labels are colour PNGs
/// decoded with `palette` (each may have up to `max_off_palette_fraction` pixels of
/// other colours, which become class 0), or single-channel PNGs of class indices
/// (what a run's `training_set/` holds). Where the split has `anno_mask/` (sparse
/// labels), each label keeps only the pixels its mask marks; the others become class 0
/// (ignore), and a label without its mask is an error. An unreadable folder entry is
/// an error.
pub fn load_split(
    dir: &Path,
    palette: &Palette,
    max_off_palette_fraction: f64,
) -> Result<LabelledSplit> {
    let image_dir = dir.join("image");
    if !image_dir.is_dir() {
        return Err(WorldError::MissingFile {
            what: "dataset image folder",
            path: image_dir,
        });
    }
    let mut names = Vec::new();
    for entry in std::fs::read_dir(&image_dir).map_err(WorldError::io(&image_dir))? {
        let name = entry
            .map_err(WorldError::io(&image_dir))?
            .file_name()
            .to_string_lossy()
            .into_owned();
        if name.starts_with("rgb_") && name.ends_with(".png") {
            names.push(name);
        }
    }
    names.sort();
    let sparse = dir.join("anno_mask").is_dir();
    let table = palette.colour_table();
    let loaded: Vec<((RgbImage, GrayImage), u64)> = names
        .par_iter()
        .map(|name| {
            let image = read_rgb(&image_dir.join(name), "dataset image")?;
            let gt = dir.join("anno").join(name.replacen("rgb_", "gt_", 1));
            let (label, off) = read_label_image(&gt, &table, max_off_palette_fraction)?;
            if label.dimensions() != image.dimensions() {
                return Err(WorldError::SizeMismatch {
                    path: gt,
                    found: label.dimensions().into(),
                    expected: image.dimensions().into(),
                    expected_from: name.clone(),
                });
            }
            if sparse {
                let stem = name.trim_start_matches("rgb_").trim_end_matches(".png");
                let path = label_mask_path(dir, stem);
                if !path.is_file() {
                    return Err(WorldError::MissingFile {
                        what: "labelled-pixel mask of a sparse label",
                        path,
                    });
                }
                let (w, h) = label.dimensions();
                let mask = read_label_mask(&path, h as usize, w as usize)?;
                return Ok(((image, keep_labelled(label, &mask, 0)), off));
            }
            Ok(((image, label), off))
        })
        .collect::<Result<_>>()?;
    let off_palette_pixels = loaded.iter().map(|l| l.1).sum();
    Ok(LabelledSplit {
        pairs: loaded.into_iter().map(|l| l.0).collect(),
        off_palette_pixels,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::World;
    use crate::config::{SplitCounts, SplitFractions};
    use image::{Luma, Rgb};
    use ipp_core::CameraConfig;
    use ipp_core::fsutil::OutputDirError;
    use std::sync::Arc;

    /// 120 m x 30 m world at 0.5 m/px whose red channel encodes the column, so
    /// each image reveals which band it came from.
    fn world() -> Arc<World> {
        let rgb = RgbImage::from_fn(240, 60, |x, _| Rgb([x as u8, 0, 0]));
        let labels = GrayImage::from_fn(240, 60, |x, _| Luma([1 + (x / 80) as u8]));
        Arc::new(World::new(rgb, labels, 0.5, Palette::potsdam()).unwrap())
    }

    fn camera() -> SimulatedCamera {
        let world = world();
        let cfg = CameraConfig {
            resolution: [8, 8],
            angle: [45.0, 45.0],
            ..CameraConfig::default()
        };
        SimulatedCamera::new(world, &cfg).unwrap()
    }

    fn cfg() -> DatasetConfig {
        DatasetConfig {
            altitude: 5.0,
            counts: SplitCounts {
                training_set: 12,
                validation_set: 3,
                test_set: 5,
            },
            fractions: SplitFractions {
                training_set: 0.5,
                validation_set: 0.25,
                test_set: 0.25,
            },
            split_axis: SplitAxis::X,
            seed: 7,
        }
    }

    /// The camera of [`world`], and the `test_set` split of a dataset of [`cfg`] in a
    /// temporary folder (kept while the returned guard lives).
    fn generated_test_split() -> (SimulatedCamera, tempfile::TempDir, PathBuf) {
        let cam = camera();
        let tmp = tempfile::tempdir().unwrap();
        let out = tmp.path().join("ds");
        generate_dataset(&cam, &cfg(), &out, false).unwrap();
        let split = out.join("test_set");
        (cam, tmp, split)
    }

    #[test]
    fn index_labels_load_like_colour_labels() {
        let (cam, _tmp, split) = generated_test_split();
        let palette = cam.world().palette();
        let colour = load_split(&split, palette, 0.0).unwrap();
        assert_eq!(colour.off_palette_pixels, 0);
        // Rewrite the labels as single-channel class indices, as a run stores them.
        for entry in std::fs::read_dir(split.join("anno")).unwrap() {
            let path = entry.unwrap().path();
            let (labels, _) = read_label_image(&path, &palette.colour_table(), 0.0).unwrap();
            labels.save(&path).unwrap();
            assert_eq!(image::open(&path).unwrap().color(), image::ColorType::L8);
        }
        assert_eq!(load_split(&split, palette, 0.0).unwrap(), colour);
    }

    #[test]
    fn sparse_labels_keep_only_their_masked_pixels() {
        let (cam, _tmp, split) = generated_test_split();
        let palette = cam.world().palette();
        let dense = load_split(&split, palette, 0.0).unwrap();
        let (w, h) = dense.pairs[0].1.dimensions();
        let mut names: Vec<String> = std::fs::read_dir(split.join("anno"))
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        names.sort();
        std::fs::create_dir_all(split.join("anno_mask")).unwrap();
        // Each mask marks the first row's first `i + 1` pixels.
        let stem = |name: &str| {
            name.trim_start_matches("gt_")
                .trim_end_matches(".png")
                .to_owned()
        };
        for (i, name) in names.iter().enumerate() {
            let mask = Array2::from_shape_fn((h as usize, w as usize), |(r, c)| r == 0 && c <= i);
            ndarray_npy::write_npy(label_mask_path(&split, &stem(name)), &mask).unwrap();
        }
        let sparse = load_split(&split, palette, 0.0).unwrap();
        for (i, ((_, whole), (_, kept))) in dense.pairs.iter().zip(&sparse.pairs).enumerate() {
            for (x, y, p) in kept.enumerate_pixels() {
                let marked = y == 0 && x as usize <= i;
                assert_eq!(
                    p.0[0],
                    if marked {
                        whole.get_pixel(x, y).0[0]
                    } else {
                        0
                    }
                );
            }
        }
        // A mask of another size, and a label without a mask, are errors naming the file.
        let last = label_mask_path(&split, &stem(names.last().unwrap()));
        ndarray_npy::write_npy(&last, &Array2::from_elem((2, 3), true)).unwrap();
        let err = load_split(&split, palette, 0.0).unwrap_err().to_string();
        assert!(
            err.contains("gt_mask_") && err.contains("3 x 2 px"),
            "{err}"
        );
        std::fs::remove_file(&last).unwrap();
        let err = load_split(&split, palette, 0.0).unwrap_err().to_string();
        assert!(
            err.contains("labelled-pixel mask of a sparse label not found"),
            "{err}"
        );
    }

    #[test]
    fn splits_are_disjoint_and_footprints_stay_inside() {
        let cam = camera();
        let tmp = tempfile::tempdir().unwrap();
        let out = tmp.path().join("ds");
        let summary = generate_dataset(&cam, &cfg(), &out, false).unwrap();
        let bands: Vec<(f64, f64)> = summary
            .splits
            .iter()
            .map(|s| (s.area.x0, s.area.x1))
            .collect();
        assert_eq!(bands, vec![(0.0, 60.0), (60.0, 90.0), (90.0, 120.0)]);
        for s in &summary.splits {
            let pairs = load_split(&out.join(&s.name), cam.world().palette(), 0.0)
                .unwrap()
                .pairs;
            assert_eq!(pairs.len(), s.count);
            let poses = std::fs::read_to_string(out.join(&s.name).join("poses.csv")).unwrap();
            for line in poses.lines().skip(1) {
                let v: Vec<f64> = line.split(',').map(|t| t.parse().unwrap()).collect();
                let fp = cam.camera().footprint(&Pose::new(v[1], v[2], v[3]));
                assert!(
                    s.area.contains(&fp),
                    "{} footprint {fp} outside {}",
                    s.name,
                    s.area
                );
            }
            for (img, lab) in &pairs {
                // red = world column / 2 (0.5 m px): every pixel's column is in the band.
                assert!(
                    img.pixels()
                        .all(|p| f64::from(p[0]) * 0.5 >= s.area.x0 - 0.5
                            && f64::from(p[0]) * 0.5 < s.area.x1 + 0.5)
                );
                assert_eq!(lab.dimensions(), (8, 8));
            }
        }
        let yaml = std::fs::read_to_string(out.join("split.yaml")).unwrap();
        let back: SplitSummary = serde_yaml_ng::from_str(&yaml).unwrap();
        assert_eq!(back, summary);
        // Same seed, same dataset.
        let again = tmp.path().join("ds2");
        generate_dataset(&cam, &cfg(), &again, false).unwrap();
        let a = std::fs::read(out.join("test_set/image/rgb_00004.png")).unwrap();
        assert_eq!(
            a,
            std::fs::read(again.join("test_set/image/rgb_00004.png")).unwrap()
        );
    }

    #[test]
    fn counts_beyond_the_band_or_the_memory_are_refused_before_any_file() {
        let cam = camera();
        let tmp = tempfile::tempdir().unwrap();
        let out = tmp.path().join("ds");
        let mut huge = cfg();
        huge.counts.test_set = 1_000_000_000_000;
        let err = generate_dataset(&cam, &huge, &out, false)
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("dataset.counts.test_set") && err.contains("distinct camera positions"),
            "{err}"
        );
        // The test world's bands hold few positions, so the memory check is seen with
        // a camera whose images are large.
        let big = SimulatedCamera::new(
            world(),
            &CameraConfig {
                resolution: [8192, 8192],
                angle: [45.0, 45.0],
                ..CameraConfig::default()
            },
        )
        .unwrap();
        let mut many = cfg();
        many.altitude = 1e-3;
        many.counts.training_set = 5_000;
        let err = generate_dataset(&big, &many, &out, false)
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("loading 5008 image pairs of 8192 x 8192 px needs"),
            "{err}"
        );
        assert_eq!(
            std::fs::read_dir(tmp.path()).unwrap().count(),
            0,
            "nothing written"
        );
    }

    #[test]
    fn force_replaces_only_a_dataset_this_tool_wrote() {
        let cam = camera();
        let tmp = tempfile::tempdir().unwrap();
        let out = tmp.path().join("ds");
        std::fs::create_dir_all(&out).unwrap();
        std::fs::write(out.join("keep.txt"), "x").unwrap();
        let err = generate_dataset(&cam, &cfg(), &out, false).unwrap_err();
        assert!(
            matches!(err, WorldError::OutputDir(OutputDirError::NotEmpty { .. })),
            "{err}"
        );
        let err = generate_dataset(&cam, &cfg(), &out, true).unwrap_err();
        assert!(err.to_string().contains("refusing to delete"), "{err}");
        assert!(
            out.join("keep.txt").exists(),
            "a user's file survives --force"
        );
        std::fs::remove_file(out.join("keep.txt")).unwrap();
        generate_dataset(&cam, &cfg(), &out, false).unwrap();
        let first = std::fs::read(out.join("split.yaml")).unwrap();
        let mut other = cfg();
        other.seed = 8;
        generate_dataset(&cam, &other, &out, true).unwrap();
        assert_ne!(std::fs::read(out.join("split.yaml")).unwrap(), first);
        let leftovers: Vec<_> = std::fs::read_dir(tmp.path()).unwrap().collect();
        assert_eq!(leftovers.len(), 1, "temporary folder left behind");
    }

    #[test]
    fn narrow_bands_and_missing_folders_are_errors() {
        let cam = camera();
        let mut c = cfg();
        c.fractions = SplitFractions {
            training_set: 0.9,
            validation_set: 0.05,
            test_set: 0.05,
        };
        let err = split_areas(&cam.world().extent(), cam.camera(), &c)
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("fractions.validation_set") && err.contains("narrower"),
            "{err}"
        );
        c.counts.validation_set = 0;
        c.counts.test_set = 0;
        c.fractions = SplitFractions {
            training_set: 1.0,
            validation_set: 0.0,
            test_set: 0.0,
        };
        assert!(split_areas(&cam.world().extent(), cam.camera(), &c).is_ok());
        let err = load_split(
            Path::new("/nonexistent/ds/test_set"),
            &Palette::potsdam(),
            0.05,
        )
        .unwrap_err();
        assert!(err.to_string().contains("dataset image folder not found"));
    }
}
