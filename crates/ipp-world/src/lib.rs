//! Worlds, the simulated camera and oracle, and dataset generation.
//!
//! A [`World`] is an RGB orthomosaic, a class-index label raster of the same size,
//! a gsd (metres per pixel) and a [`Palette`](ipp_core::Palette). Load one with
//! [`World::load`] from the `simulator` config section ([`SimulatorConfig`]):
//!
//! | `simulator.name` | source |
//! |---|---|
//! | `synthetic` (default) | [`generate_world`]: procedural town, `simulator.synthetic.{seed, style}` |
//! | `potsdam` | ISPRS Potsdam tiles, `simulator.potsdam.{path_to_orthomosaic, path_to_anno, orth_tile_list, resize_flag, resize}` |
//! | `generic` | [`load_generic`]: any orthomosaic + label image, `simulator.generic.{path_to_orthomosaic, path_to_anno, anno_format, palette, bands, class_merge}` |
//!
//! Shared keys: `simulator.gsd` (0.15), `simulator.world_range` (`[6000, 6000]` px;
//! a loaded world of another size is an error), `simulator.sensor.{resolution, angle}`
//! (`[400, 400]`, `[45, 45]` half angles), `simulator.max_off_palette_fraction` (0.05,
//! see below). Unknown keys are rejected with their name.
//!
//! # Classes
//! Potsdam's: 0 boundary/ignore (black), 1 impervious surfaces (255,255,255),
//! 2 building (0,0,255), 3 low vegetation (0,255,255), 4 tree (0,255,0), 5 car
//! (255,255,0), 6 clutter (255,0,0). Colour labels are matched exactly. Real label
//! images that were resampled, compressed or hand-edited carry a few other colours:
//! those pixels become class 0 (ignore, as the reference maps them) and are counted
//! ([`World::off_palette_pixels`], [`LabelledSplit::off_palette_pixels`]) for the
//! caller to report; a label image with a larger share of them than
//! `simulator.max_off_palette_fraction` is an error naming the file, the share, the
//! most frequent colours and the key (the palette is then probably wrong).
//!
//! # ISPRS Potsdam
//! `orth_tile_list` is a list of rows of tile ids (default `2_10..4_12`, 3 x 3).
//! Each id is looked up as `top_potsdam_{id}_RGB.tif` / `top_potsdam_{id}_label.tif`
//! (public release) or `potsdam_{id}_RGB.tif` / `potsdam_{id}_label.tif` (reference).
//! With `resize_flag`, every tile is resized to `resize` (`[2000, 2000]`: 6000 px
//! tiles at 5 cm become 15 cm): RGB with a triangle filter widened to the scale
//! (area-like), labels decoded at full resolution and resized by NEAREST neighbour.
//! Missing tiles, tiles of different sizes and RGB/label size mismatches are typed
//! [`WorldError`]s naming the file.
//!
//! # Generic worlds: bands and class merges
//! `bands: [r, g, b]` picks the orthomosaic's bands (0-based) that become red, green
//! and blue; absent, the first three (a grey image's one band three times). A TIFF of
//! bands the image crate has no colour type for (a six-band multispectral mosaic, RGB
//! plus near-infrared) is read with the tiff crate, pixel-interleaved or planar; every
//! band must be 8- or 16-bit unsigned. 16-bit samples become 8-bit as round(v / 257)
//! (the full 16-bit range onto 0..=255, the image crate's own scale): a mosaic that
//! uses a small part of the range comes out dark and should be stretched beforehand.
//! A band index the image lacks is a [`WorldError::BandOutOfRange`] naming the file.
//!
//! `class_merge` maps the labels of a dataset with more or other classes onto the
//! palette: rows `{class, values: [...]}` for an `index` label image (8- or 16-bit grey
//! values as stored) or `{class, colours: [[r, g, b], ...]}` for a `colour` one. A
//! label in no row becomes class 0 (ignore) and is counted with the off-palette pixels
//! ([`World::off_palette_pixels`]); more than `simulator.max_off_palette_fraction` of
//! them is a [`WorldError::Unmerged`] naming the file and the most frequent labels. A
//! row whose class is not in the palette, a label listed twice or a row of the other
//! format is a config error. [`rit18_palette`] and [`rit18_class_merge`] are RIT-18's
//! 19 labels merged into 6 classes as the T-RO framework does.
//!
//! # World folders
//! [`World::write`] writes `rgb.png`, a colour `labels.png` and `world.yaml`, which is
//! a `simulator` section with `name: generic` (plus the generator's `synthetic`
//! settings as provenance); [`World::open`] reads it back through the generic
//! loader, paths relative to the YAML.
//!
//! # The synthetic world
//! A main road grid (spacing 170-290 m, 10-14 m asphalt with dashed centre lines,
//! sidewalks, street trees) cuts the world into districts; every district kind
//! appears once near the centre, the rest are drawn by weight:
//! - old town: perimeter blocks of terraced houses (red/brown tile roofs with
//!   ridges, hips, chimneys, skylights), paved or green courtyards with sheds, bins,
//!   a few trees, dense kerbside parking;
//! - suburb: detached houses on 16-26 m lots with lawns, driveways (often with a
//!   car), garages, terraces, garden trees, hedges, pools, sheds, trampolines;
//! - industrial: flat-roofed halls (grey roofs that look like asphalt and concrete,
//!   rooftop units, skylight rows), concrete or asphalt yards, parking lots with
//!   painted bays 50-90 % full of cars, storage yards of containers and stacks;
//! - park: mown lawns, groves and solitary trees, paths, a pond, a playground.
//!
//! 5 % of non-park blocks are building sites (bare soil, heaps, containers, a
//! concrete shell): clutter comes in dense patches, cars concentrate in parking lots
//! and old-town streets. Cars are 1.75-1.95 m x 4.2-4.9 m (about 13 x 30 px at
//! 0.15 m). Trees cast shadows from a lifted canopy, buildings from their full
//! height; shadows darken the image only. Trees overhanging roads or roofs are
//! labelled tree, as in Potsdam. Labels have NO boundary (ignore) lines: class 0
//! never occurs (Potsdam's full-reference `_label.tif` has none either; the eroded
//! variant is a separate product). Layout and textures are in metres, so one seed
//! gives the same town at any gsd: a demo world is the paper world, coarser.
//!
//! Styles ([`Style`]): `potsdam` (target domain) and `source` (pretraining domain:
//! grey slate roofs, drier vegetation, warmer camera tint, darker asphalt, the sun
//! from the other side and lower, a street grid rotated 15-35 degrees, more old town
//! and industry, fewer parks and trees, narrower blocks, more cars). Both use the
//! Potsdam class set.
//!
//! Class shares of seed 1 at 6000 x 6000 px, 0.15 m/px (in %, classes 0..6):
//! potsdam `[0, 30.8, 14.5, 36.8, 13.4, 1.9, 2.6]`, source `[0, 48.3, 20.1, 18.0,
//! 5.1, 4.0, 4.5]` (printed by the `world_bench` example below).
//!
//! Scales: paper = 6000 x 6000 px at 0.15 m/px (900 m), 400 px images at 30 m
//! (1 image px = 1 world px). A sensible demo: 1440 x 1440 px at 0.625 m/px (the
//! same 900 m), 96 x 96 px images at 30 m (again 1:1, divisible by 8 for ERFNet);
//! generation takes about 0.3 s.
//!
//! # Simulated camera and oracle
//! [`SimulatedCamera`] implements [`Sensor`](ipp_core::Sensor): `capture` renders
//! the footprint at sensor resolution by area averaging (an image pixel covering
//! at least one world pixel) or bilinear interpolation (zoomed in); `label` takes
//! the world label under each image pixel centre (nearest). A footprint leaving the
//! world is `CoreError::FootprintOutOfBounds`. At paper scale a capture equals the
//! world crop exactly.
//!
//! # Datasets
//! [`generate_dataset`] cuts the world into three disjoint bands along
//! `dataset.split_axis` (default x: training | validation | test, fractions
//! 0.5 / 0.15 / 0.35), samples uniform poses at `dataset.altitude` (30 m) whose
//! footprint lies wholly inside the band, and writes
//! `{training_set,validation_set,test_set}/{image/rgb_%05d.png, anno/gt_%05d.png,
//! poses.csv}` plus `split.yaml` (bands in metres, counts, seed, image size). Image
//! size = `simulator.sensor.resolution`. Annotations are COLOUR label PNGs in the
//! world palette (what the reference stores for Potsdam), decoded by [`load_split`].
//! A non-empty output folder is refused unless `force`, and even then only a folder
//! this tool made (its `.ipp-output` marker, see `ipp_core::fsutil`) is replaced; the
//! dataset is written to a sibling temporary folder and renamed into place. For the paper's setup (missions
//! over a whole 900 m training area), generate validation/test from a second world
//! (another seed) with `fractions.training_set: 0` and `counts.training_set: 0`.
//!
//! # Differences from the reference
//! - Labels are resized by nearest neighbour (the reference resizes them bilinearly,
//!   inventing colours at class borders, which it then maps to ignore).
//! - RGB tiles are shrunk with an area-like filter (reference: bilinear `cv2.resize`).
//! - `gsd`, `world_range` and `sensor` sit once under `simulator`, not per world.
//! - Train/val/test come from disjoint areas (as the paper, unlike the T-RO code).
//! - The default world is synthetic because the Potsdam data cannot be shipped.
//! - A class merge (RIT-18) is applied once to the full-resolution label image; the
//!   T-RO code merges each training image after resizing its labels bilinearly, and a
//!   label outside its table raises where ours loads as ignore.
//!
//! # Examples
//! `RAYON_NUM_THREADS=2 cargo run --release -p ipp-world --example world_bench` times
//! 6000 x 6000 generation (both styles, with peak RSS);
//! `cargo run --release -p ipp-world --example world_previews` rewrites
//! `docs/world_preview.png` / `docs/world_preview_source.png`.

mod camera;
pub mod config;
mod dataset;
mod error;
mod generic;
mod geotiff;
mod image_io;
mod load;
mod merge;
mod online;
mod potsdam;
mod replay;
mod rit18;
mod synth;
mod world;

pub use camera::SimulatedCamera;
pub use config::{
    AnnoFormat, ClassMerge, ClutterPlacement, DatasetConfig, GenericConfig, PotsdamConfig,
    SimulatorConfig, SplitAxis, SplitCounts, SplitFractions, Style, SyntheticConfig, WorldKind,
};
pub use dataset::{
    LabelledSplit, SPLITS, SplitArea, SplitSummary, generate_dataset, keep_labelled,
    label_mask_path, load_split, read_label_mask, split_areas,
};
pub use error::{Result, WorldError};
pub use generic::load_generic;
pub use geotiff::{GeoTiffOrigin, read_geotiff_origin};
pub use image_io::read_label_image;
pub use merge::{SourceLabel, Unmerged};
pub use online::{ONLINE_POSE_TOLERANCE_M, OnlineVehicle};
pub use replay::{FLIGHT_POSES, FlightImage, ReplayedFlight, has_flight, write_geotagged_jpeg};
pub use rit18::{rit18_class_merge, rit18_palette};
pub use synth::{generate_world, write_preview};
pub use world::{WORLD_LABELS, WORLD_RGB, WORLD_YAML, World};
