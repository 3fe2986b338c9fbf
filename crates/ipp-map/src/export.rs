//! Map exports, streamed row by row so a 6000 x 6000 map never needs a full-size
//! buffer (the `(K, H, W)` f32 mean alone is 1 GB at paper scale). Every file is
//! written to a hidden temporary beside its target and renamed into place.

use crate::map::{Counts, Layer};
use crate::{MapError, TerrainMap};
use ipp_core::Palette;
use ipp_core::fsutil::write_atomic_with;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

/// Colour of never-observed cells in the PNG maps (a grey no Potsdam class uses).
pub const UNOBSERVED_COLOUR: [u8; 3] = [128, 128, 128];

/// Paths written by [`TerrainMap::export`] (with [`TerrainMap::export_with_suffix`],
/// the suffix ends every stem).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct MapFiles {
    /// `semantic.png`: argmax class colours, [`UNOBSERVED_COLOUR`] where never observed.
    pub semantic_png: PathBuf,
    /// `uncertainty.png`: the uncertainty map through [`viridis`].
    pub uncertainty_png: PathBuf,
    /// `hits.png`: updates per cell as grey.
    pub hits_png: PathBuf,
    /// `semantic_mean.npy`: `(K, H, W)` f32 fused class probabilities.
    pub semantic_npy: PathBuf,
    /// `variance.npy`: `(H, W)` f32 posterior variance (constant under log-odds).
    pub variance_npy: PathBuf,
    /// `uncertainty.npy`: `(H, W)` f32 running mean of MI.
    pub uncertainty_npy: PathBuf,
    /// `hits.npy`: `(H, W)` u32 updates per cell.
    pub hits_npy: PathBuf,
    /// `train_count.png`: labelled images per cell as grey.
    pub train_count_png: PathBuf,
    /// `train_count.npy`: `(H, W)` u32 labelled images per cell.
    pub train_count_npy: PathBuf,
}

/// The viridis colormap as a 256-entry LUT, from the degree-6 polynomial fit of
/// matplotlib's viridis (max error about 1/255). Perceptually uniform and monotone
/// in lightness, so uncertainty reads correctly in grey print too.
#[must_use]
pub fn viridis() -> [[u8; 3]; 256] {
    const C: [[f64; 3]; 7] = [
        [
            0.277_727_327_223_417_7,
            0.005_407_344_544_966_578,
            0.334_099_805_335_306_1,
        ],
        [
            0.105_093_043_108_577_4,
            1.404_613_529_898_575,
            1.384_590_162_594_685,
        ],
        [
            -0.330_861_828_725_556_3,
            0.214_847_559_468_213,
            0.095_095_163_028_236_59,
        ],
        [
            -4.634_230_498_983_486,
            -5.799_100_973_351_585,
            -19.332_440_956_279_87,
        ],
        [
            6.228_269_936_347_081,
            14.179_933_366_805_09,
            56.690_552_600_681_05,
        ],
        [
            4.776_384_997_670_288,
            -13.745_145_377_746_01,
            -65.353_032_633_372_34,
        ],
        [
            -5.435_455_855_934_631,
            4.645_852_612_178_535,
            26.312_435_249_583_2,
        ],
    ];
    let mut lut = [[0u8; 3]; 256];
    for (i, entry) in lut.iter_mut().enumerate() {
        let t = i as f64 / 255.0;
        for (ch, out) in entry.iter_mut().enumerate() {
            let v = C.iter().rev().fold(0.0, |acc, c| acc * t + c[ch]);
            *out = (v.clamp(0.0, 1.0) * 255.0).round() as u8;
        }
    }
    lut
}

/// Writes `path` atomically ([`write_atomic_with`]), I/O failures as [`MapError::Io`].
fn write_atomic(
    path: &Path,
    body: impl FnOnce(&mut BufWriter<File>) -> Result<(), MapError>,
) -> Result<(), MapError> {
    write_atomic_with(path, body, |cause| MapError::Io {
        path: path.to_owned(),
        cause,
    })
}

/// Streams an 8-bit PNG whose rows come from `row(r, out)`.
fn write_png(
    path: &Path,
    (width, height): (usize, usize),
    colour: png::ColorType,
    mut row: impl FnMut(usize, &mut [u8]),
) -> Result<(), MapError> {
    let png_err = |cause| MapError::Png {
        path: path.to_owned(),
        cause,
    };
    let too_big = || MapError::Png {
        path: path.to_owned(),
        cause: png::EncodingError::LimitsExceeded,
    };
    let (w, h) = (
        u32::try_from(width).map_err(|_| too_big())?,
        u32::try_from(height).map_err(|_| too_big())?,
    );
    write_atomic(path, |file| {
        let mut enc = png::Encoder::new(file, w, h);
        enc.set_color(colour);
        enc.set_depth(png::BitDepth::Eight);
        let mut writer = enc.write_header().map_err(png_err)?;
        let mut stream = writer.stream_writer().map_err(png_err)?;
        let mut line = vec![0u8; width * colour.samples()];
        for r in 0..height {
            row(r, &mut line);
            stream.write_all(&line).map_err(|cause| MapError::Io {
                path: path.to_owned(),
                cause,
            })?;
        }
        stream.finish().map_err(png_err)?;
        writer.finish().map_err(png_err)
    })
}

/// Writes a native-endian `.npy` of `shape` whose data come as rows from `rows`.
/// The header comes from `ndarray_npy::write_zeroed_npy`, so it is exactly what
/// `ndarray-npy` (and numpy) read; the data are then streamed after it.
fn write_npy<A: ndarray_npy::WritableElement>(
    path: &Path,
    shape: &[usize],
    mut rows: impl FnMut(&mut dyn Write) -> std::io::Result<()>,
) -> Result<(), MapError> {
    write_atomic(path, |file| {
        // Nothing is buffered yet: the header goes straight to the file, which it sizes.
        ndarray_npy::write_zeroed_npy::<A, _>(file.get_ref(), ndarray::IxDyn(shape)).map_err(
            |cause| MapError::Npy {
                path: path.to_owned(),
                cause,
            },
        )?;
        rows(file).map_err(|cause| MapError::Io {
            path: path.to_owned(),
            cause,
        })
    })
}

fn f32_bytes(v: &[f32]) -> Vec<u8> {
    v.iter().flat_map(|x| x.to_ne_bytes()).collect()
}

impl TerrainMap {
    fn dims(&self) -> (usize, usize) {
        (self.grid().width, self.grid().height)
    }

    /// Colour semantic map: argmax class of the fused probabilities ([`TerrainMap::mean`])
    /// through `palette`,
    /// [`UNOBSERVED_COLOUR`] where the cell was never observed.
    pub fn write_semantic_png(&self, path: &Path, palette: &Palette) -> Result<(), MapError> {
        let k = self.num_classes();
        if palette.len() != k {
            return Err(MapError::PaletteMismatch {
                palette: palette.len(),
                map: k,
            });
        }
        // One colour per class: `best < k == palette.len()` indexes it.
        let colours: Vec<[u8; 3]> = palette.entries().iter().map(|e| e.colour).collect();
        let (w, h) = self.dims();
        let mut planes = vec![0.0f32; k * w];
        let mut hits = vec![0u32; w];
        write_png(path, (w, h), png::ColorType::Rgb, |r, line| {
            for (c, chunk) in planes.chunks_mut(w).enumerate() {
                self.layer_row(Layer::Mean(c), r, chunk);
            }
            self.hits_row(r, &mut hits);
            for (col, px) in line.chunks_mut(3).enumerate() {
                let colour = if hits[col] == 0 {
                    UNOBSERVED_COLOUR
                } else {
                    let best = (1..k).fold(0, |best, c| {
                        if planes[c * w + col] > planes[best * w + col] {
                            c
                        } else {
                            best
                        }
                    });
                    colours[best]
                };
                px.copy_from_slice(&colour);
            }
        })
    }

    /// Uncertainty heat map through [`viridis`] over `[0, vmax]` (`None`: the largest
    /// observed value), [`UNOBSERVED_COLOUR`] where never observed.
    pub fn write_uncertainty_png(&self, path: &Path, vmax: Option<f32>) -> Result<(), MapError> {
        let (w, h) = self.dims();
        let mut row = vec![0.0f32; w];
        let mut hits = vec![0u32; w];
        let vmax = match vmax {
            Some(v) => v,
            None => {
                let mut max = 0.0f32;
                for r in 0..h {
                    self.layer_row(Layer::Uncertainty, r, &mut row);
                    max = row.iter().fold(max, |m, &v| m.max(v));
                }
                max
            }
        };
        let scale = if vmax > 0.0 { 255.0 / vmax } else { 0.0 };
        let lut = viridis();
        write_png(path, (w, h), png::ColorType::Rgb, |r, line| {
            self.layer_row(Layer::Uncertainty, r, &mut row);
            self.hits_row(r, &mut hits);
            for ((px, &v), &n) in line.chunks_mut(3).zip(&row).zip(&hits) {
                let colour = if n == 0 {
                    UNOBSERVED_COLOUR
                } else {
                    lut[(v * scale).clamp(0.0, 255.0) as usize]
                };
                px.copy_from_slice(&colour);
            }
        })
    }

    /// Hit map as 8-bit grey, linear from 0 (black) to the largest count (white).
    pub fn write_hits_png(&self, path: &Path) -> Result<(), MapError> {
        self.write_counts_png(path, Counts::Hits)
    }

    /// Train counts (labelled images per cell) as 8-bit grey, as [`Self::write_hits_png`].
    pub fn write_train_count_png(&self, path: &Path) -> Result<(), MapError> {
        self.write_counts_png(path, Counts::Train)
    }

    fn write_counts_png(&self, path: &Path, counts: Counts) -> Result<(), MapError> {
        let (w, h) = self.dims();
        let mut hits = vec![0u32; w];
        let mut max = 0u32;
        for r in 0..h {
            self.count_row(counts, r, &mut hits);
            max = hits.iter().fold(max, |m, &v| m.max(v));
        }
        write_png(path, (w, h), png::ColorType::Grayscale, |r, line| {
            self.count_row(counts, r, &mut hits);
            for (px, &n) in line.iter_mut().zip(&hits) {
                *px = (u64::from(n) * 255 / u64::from(max.max(1))) as u8;
            }
        })
    }

    /// Fused class probabilities ([`TerrainMap::mean`]: Kalman means, or log-odds
    /// sigmoids) as a `(K, H, W)` f32 `.npy`.
    pub fn write_semantic_npy(&self, path: &Path) -> Result<(), MapError> {
        let (w, h) = self.dims();
        let k = self.num_classes();
        let mut row = vec![0.0f32; w];
        write_npy::<f32>(path, &[k, h, w], |out| {
            for c in 0..k {
                for r in 0..h {
                    self.layer_row(Layer::Mean(c), r, &mut row);
                    out.write_all(&f32_bytes(&row))?;
                }
            }
            Ok(())
        })
    }

    fn write_layer_npy(&self, path: &Path, layer: Layer) -> Result<(), MapError> {
        self.write_layer_npy_with(path, layer, |value, _| value)
    }

    /// `layer` as an `(H, W)` f32 `.npy`, each cell through `cell(value, hits)`.
    pub(crate) fn write_layer_npy_with(
        &self,
        path: &Path,
        layer: Layer,
        cell: impl Fn(f32, u32) -> f32,
    ) -> Result<(), MapError> {
        let (w, h) = self.dims();
        let mut row = vec![0.0f32; w];
        let mut hits = vec![0u32; w];
        write_npy::<f32>(path, &[h, w], |out| {
            for r in 0..h {
                self.layer_row(layer, r, &mut row);
                self.hits_row(r, &mut hits);
                for (v, &n) in row.iter_mut().zip(&hits) {
                    *v = cell(*v, n);
                }
                out.write_all(&f32_bytes(&row))?;
            }
            Ok(())
        })
    }

    /// Posterior variance (shared by all classes; the constant `prior_variance` under
    /// log-odds) as an `(H, W)` f32 `.npy`.
    pub fn write_variance_npy(&self, path: &Path) -> Result<(), MapError> {
        self.write_layer_npy(path, Layer::Variance)
    }

    /// Uncertainty map (running mean of MI) as an `(H, W)` f32 `.npy`.
    pub fn write_uncertainty_npy(&self, path: &Path) -> Result<(), MapError> {
        self.write_layer_npy(path, Layer::Uncertainty)
    }

    /// Hit counts as an `(H, W)` u32 `.npy`.
    pub fn write_hits_npy(&self, path: &Path) -> Result<(), MapError> {
        self.write_counts_npy(path, Counts::Hits)
    }

    /// Train counts (labelled images per cell) as an `(H, W)` u32 `.npy`.
    pub fn write_train_count_npy(&self, path: &Path) -> Result<(), MapError> {
        self.write_counts_npy(path, Counts::Train)
    }

    fn write_counts_npy(&self, path: &Path, counts: Counts) -> Result<(), MapError> {
        let (w, h) = self.dims();
        let mut row = vec![0u32; w];
        write_npy::<u32>(path, &[h, w], |out| {
            for r in 0..h {
                self.count_row(counts, r, &mut row);
                let bytes: Vec<u8> = row.iter().flat_map(|x| x.to_ne_bytes()).collect();
                out.write_all(&bytes)?;
            }
            Ok(())
        })
    }

    /// Writes all nine exports into `dir` (created if missing) under fixed names:
    /// `semantic.png`, `uncertainty.png`, `hits.png`, `train_count.png`,
    /// `semantic_mean.npy`, `variance.npy`, `uncertainty.npy`, `hits.npy`,
    /// `train_count.npy`.
    pub fn export(&self, dir: &Path, palette: &Palette) -> Result<MapFiles, MapError> {
        self.export_with_suffix(dir, palette, "")
    }

    /// [`Self::export`] with `suffix` appended to every file stem (`semantic_prior.png`
    /// for `_prior`), so that maps of one mission at two moments sit side by side.
    pub fn export_with_suffix(
        &self,
        dir: &Path,
        palette: &Palette,
        suffix: &str,
    ) -> Result<MapFiles, MapError> {
        std::fs::create_dir_all(dir).map_err(|cause| MapError::Io {
            path: dir.to_owned(),
            cause,
        })?;
        let name = |stem: &str, ext: &str| dir.join(format!("{stem}{suffix}.{ext}"));
        let files = MapFiles {
            semantic_png: name("semantic", "png"),
            uncertainty_png: name("uncertainty", "png"),
            hits_png: name("hits", "png"),
            semantic_npy: name("semantic_mean", "npy"),
            variance_npy: name("variance", "npy"),
            uncertainty_npy: name("uncertainty", "npy"),
            hits_npy: name("hits", "npy"),
            train_count_png: name("train_count", "png"),
            train_count_npy: name("train_count", "npy"),
        };
        self.write_semantic_png(&files.semantic_png, palette)?;
        self.write_uncertainty_png(&files.uncertainty_png, None)?;
        self.write_hits_png(&files.hits_png)?;
        self.write_semantic_npy(&files.semantic_npy)?;
        self.write_variance_npy(&files.variance_npy)?;
        self.write_uncertainty_npy(&files.uncertainty_npy)?;
        self.write_hits_npy(&files.hits_npy)?;
        self.write_train_count_png(&files.train_count_png)?;
        self.write_train_count_npy(&files.train_count_npy)?;
        Ok(files)
    }
}
