//! Novelty scoring speed (behind `ipp bench novelty`): the exact path against the two
//! approximate indexes (HNSW graph, inverted file), side by side on the same seeded
//! random unit features.
//!
//! The bank holds `bank_images` images of `cells` feature vectors each (the paper: 250
//! images of 50 x 50 cells, 128-d, = 625,000 vectors); the query is one more such image.
//! Features are uniform draws in `[-1, 1)^d` scaled to unit length, or with `clusters`
//! draws around that many random centres. Uniform features are the hard case for an
//! approximate index: in 128 dimensions their distances concentrate (every vector is about
//! equally far from every other), so a graph search finds few true neighbours; clustered
//! ones, closer to an encoder's, reach a far higher recall at the same settings.
//!
//! Exact: the median over `reps` scorings of the query image, its GFLOP/s (`2 n m d`
//! FLOP), the bank's memory and the peak extra RSS of one scoring. Approximate: each index's
//! build time, the median search time per image, and recall@k against the exact k nearest.

use ipp_core::measure::{median, peak_rss_bytes, reset_peak_rss, rss_bytes};
use ipp_novelty::{
    ApproximateConfig, FeatureBank, IndexConfig, InvertedFileConfig, NoveltyError, NoveltyScorer,
    ScoreFnConfig,
};
use ndarray::{Array2, Array3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;
use std::time::Instant;

/// What to measure.
#[derive(Debug, Clone, PartialEq)]
pub struct NoveltyBenchConfig {
    /// Labelled images in the bank.
    pub bank_images: usize,
    /// Feature map side: `side x side` cells per image (50 for a 400 px image).
    pub side: usize,
    /// Feature dimension (ERFNet's encoder: 128).
    pub dim: usize,
    /// Timed scorings per path (their median counts).
    pub reps: usize,
    /// The score function; its `index` is ignored (both paths are measured).
    pub score_fn: ScoreFnConfig,
    /// The approximate path's index; `None` skips it.
    pub approximate: Option<ApproximateConfig>,
    /// Search breadths (HNSW ef) to measure the one built index at, in order; empty:
    /// the index config's `expansion_search` alone.
    pub expansion_searches: Vec<usize>,
    /// The inverted file; `None` skips it.
    pub inverted_file: Option<InvertedFileConfig>,
    /// Lists probed per query to measure the one built inverted file at, in order;
    /// empty: the config's `probes` alone.
    pub probes: Vec<usize>,
    /// Draw the features around this many random unit centres (uniform noise in [-0.3, 0.3)
    /// per component around a centre, then scaled to unit length) instead of uniformly: closer
    /// to an encoder's clustered features than uniform noise.
    pub clusters: Option<usize>,
    /// Seed of the random features (bank and query).
    pub seed: u64,
}

impl NoveltyBenchConfig {
    /// Paper scale: 250 images of 50 x 50 cells, 128-d; 3 reps.
    #[must_use]
    pub fn paper() -> Self {
        Self {
            bank_images: 250,
            side: 50,
            dim: 128,
            reps: 3,
            score_fn: ScoreFnConfig::default(),
            approximate: Some(ApproximateConfig::default()),
            expansion_searches: Vec::new(),
            inverted_file: Some(InvertedFileConfig::default()),
            probes: Vec::new(),
            clusters: None,
            seed: 0,
        }
    }

    /// A case that runs in well under a second: 8 images of 20 x 20 cells, 128-d.
    #[must_use]
    pub fn quick() -> Self {
        Self {
            bank_images: 8,
            side: 20,
            ..Self::paper()
        }
    }
}

/// The measured figures.
#[derive(Debug, Clone, Serialize)]
pub struct NoveltyBenchReport {
    /// Vectors in the bank, `bank_images x side^2`.
    pub bank_vectors: usize,
    /// Feature clusters (None: uniform features).
    pub clusters: Option<usize>,
    /// Query vectors per scoring: the cells of one image, `side^2`.
    pub queries: usize,
    /// Feature dimension.
    pub dim: usize,
    /// Neighbours per query of the density mode (the `k` of recall@k).
    pub knn: usize,
    /// Rayon threads the scorings ran on.
    pub threads: usize,
    /// Bytes of the bank's vectors.
    pub bank_memory_bytes: usize,
    /// Median seconds of one exact scoring of the query image.
    pub exact_s: f64,
    /// Every exact timing, seconds.
    pub exact_samples_s: Vec<f64>,
    /// `2 n m d / exact_s` in GFLOP/s.
    pub exact_gflops: f64,
    /// Median CPU seconds (all threads) of one exact scoring: on a loaded machine
    /// `exact_cpu_s / threads` is what the scoring takes with its cores to itself.
    pub exact_cpu_s: Option<f64>,
    /// Peak RSS during one exact scoring above the RSS before it, bytes (None where the
    /// OS does not report it or refuses the peak reset).
    pub exact_peak_extra_bytes: Option<u64>,
    /// The HNSW graph's figures; `None` when it was skipped.
    pub approximate: Option<ApproximateReport>,
    /// The inverted file's figures; `None` when it was skipped.
    pub inverted_file: Option<InvertedFileReport>,
}

/// The inverted file: its build and its searches.
#[derive(Debug, Clone, Serialize)]
pub struct InvertedFileReport {
    /// Lists the bank was split into.
    pub lists: usize,
    /// Build time (k-means and list assignment), seconds.
    pub build_s: f64,
    /// Bytes the index holds ([`NoveltyScorer::memory_bytes`]).
    pub index_memory_bytes: usize,
    /// One row per probe count, in the order measured.
    pub searches: Vec<ProbeReport>,
}

/// The built inverted file searched with one probe count.
#[derive(Debug, Clone, Serialize)]
pub struct ProbeReport {
    /// Lists probed per query (clamped to `1..=lists`).
    pub probes: usize,
    /// Median milliseconds of one scoring of the query image.
    pub ms_per_image: f64,
    /// Share of the exact `knn` nearest found, over all queries.
    pub recall: f64,
}

/// The HNSW graph: its build and its searches.
#[derive(Debug, Clone, Serialize)]
pub struct ApproximateReport {
    /// The graph's build parameters.
    pub config: ApproximateConfigReport,
    /// Build time, seconds.
    pub build_s: f64,
    /// Bytes the index holds ([`NoveltyScorer::memory_bytes`]).
    pub index_memory_bytes: usize,
    /// One row per search breadth, in the order measured.
    pub searches: Vec<SearchReport>,
}

/// The built index searched at one breadth.
#[derive(Debug, Clone, Serialize)]
pub struct SearchReport {
    /// Search breadth (HNSW ef), raised to `knn` where smaller.
    pub expansion_search: usize,
    /// Median milliseconds of one scoring of the query image.
    pub ms_per_image: f64,
    /// Share of the exact `knn` nearest found, over all queries.
    pub recall: f64,
}

/// The index parameters as printed.
#[derive(Debug, Clone, Serialize)]
pub struct ApproximateConfigReport {
    /// Graph edges per node (HNSW `M`).
    pub connectivity: usize,
    /// Candidate list size while inserting (HNSW `ef_construction`).
    pub expansion_add: usize,
    /// Storage type of the vectors, lower case (`bf16`).
    pub quantization: String,
}

/// Spread of a clustered feature around its centre, per component (centres have
/// components of about `1 / sqrt(3)`): cosine distances to the centre of about 0.1.
const CLUSTER_SPREAD: f32 = 0.3;

/// `n` random unit rows of dimension `d`: uniform draws in `[-1, 1)^d`, or with `centres`
/// (rows `d`-wide) a uniformly chosen centre plus uniform noise of [`CLUSTER_SPREAD`];
/// scaled to unit length.
fn unit_rows(
    rng: &mut ChaCha8Rng,
    n: usize,
    d: usize,
    centres: Option<&Array2<f32>>,
) -> Array2<f32> {
    let mut rows = Array2::from_shape_fn((n, d), |_| rng.random_range(-1.0_f32..1.0));
    if let Some(c) = centres {
        for mut row in rows.rows_mut() {
            let centre = c.row(rng.random_range(0..c.nrows()));
            row.zip_mut_with(&centre, |v, &m| *v = m + CLUSTER_SPREAD * *v);
        }
    }
    for mut row in rows.rows_mut() {
        let norm = row.iter().map(|v| v * v).sum::<f32>().sqrt();
        row.mapv_inplace(|v| v / norm);
    }
    rows
}

/// CPU seconds (user + system, all threads) this process used so far, from
/// `/proc/self/stat` (Linux; its clock ticks are `USER_HZ` = 100 on x86-64 and arm64).
fn process_cpu_s() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    // Fields after the parenthesised command name; utime and stime are fields 14 and 15.
    let rest = stat.rsplit_once(')')?.1;
    let mut fields = rest.split_whitespace().skip(11);
    let utime: f64 = fields.next()?.parse().ok()?;
    let stime: f64 = fields.next()?.parse().ok()?;
    Some((utime + stime) / 100.0)
}

/// Timings of `reps` runs of `f`: wall-clock median and samples, and the median CPU seconds
/// (all threads) per run where the OS reports them.
struct Timed {
    median_s: f64,
    samples_s: Vec<f64>,
    cpu_s: Option<f64>,
}

fn timed(
    mut f: impl FnMut() -> Result<(), NoveltyError>,
    reps: usize,
) -> Result<Timed, NoveltyError> {
    let mut samples_s = Vec::with_capacity(reps);
    let mut cpu = Vec::with_capacity(reps);
    for _ in 0..reps.max(1) {
        let (t, c) = (Instant::now(), process_cpu_s());
        f()?;
        samples_s.push(t.elapsed().as_secs_f64());
        if let (Some(c0), Some(c1)) = (c, process_cpu_s()) {
            cpu.push(c1 - c0);
        }
    }
    Ok(Timed {
        median_s: median(&samples_s).unwrap_or(f64::NAN),
        cpu_s: median(&cpu),
        samples_s,
    })
}

/// Runs the benchmark.
pub fn bench_novelty(cfg: &NoveltyBenchConfig) -> Result<NoveltyBenchReport, NoveltyError> {
    let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed);
    let cells = cfg.side * cfg.side;
    let centres = cfg
        .clusters
        .map(|n| unit_rows(&mut rng, n.max(1), cfg.dim, None));
    let mut bank = FeatureBank::new(cfg.dim);
    for _ in 0..cfg.bank_images {
        bank.push_rows(unit_rows(&mut rng, cells, cfg.dim, centres.as_ref()).view())?;
    }
    // The query image as the segmenter returns it: C x h x w.
    let query = unit_rows(&mut rng, cells, cfg.dim, centres.as_ref())
        .reversed_axes()
        .as_standard_layout()
        .into_shape_with_order((cfg.dim, cfg.side, cfg.side))
        .expect("d x side^2 reshapes to d x side x side")
        .to_owned();
    let query: Array3<f32> = query;
    let bank_vectors = bank.len();
    let bank_memory_bytes = bank.memory_bytes();
    let exact_cfg = ScoreFnConfig {
        index: IndexConfig::Exact,
        ..cfg.score_fn.clone()
    };
    let exact = NoveltyScorer::new(&exact_cfg, bank.clone())?;

    let before = rss_bytes();
    let reset = reset_peak_rss();
    exact.score_image(query.view())?;
    let exact_peak_extra_bytes = match (reset, before, peak_rss_bytes()) {
        (true, Some(b), Some(p)) => Some(p.saturating_sub(b)),
        _ => None,
    };
    let exact_t = timed(|| exact.score_image(query.view()).map(drop), cfg.reps)?;
    let flop = 2.0 * cells as f64 * bank_vectors as f64 * cfg.dim as f64;

    let queries = query
        .view()
        .into_shape_with_order((cfg.dim, cells))
        .expect("standard layout")
        .reversed_axes();
    let truth = if cfg.approximate.is_some() || cfg.inverted_file.is_some() {
        exact.neighbours(queries)?
    } else {
        Vec::new()
    };
    let wanted: usize = truth.iter().map(Vec::len).sum();
    // Median ms per image and recall@k of an approximate scorer at its current setting.
    let measure = |scorer: &NoveltyScorer| -> Result<(f64, f64), NoveltyError> {
        let s = timed(|| scorer.score_image(query.view()).map(drop), cfg.reps)?.median_s;
        let found = scorer.neighbours(queries)?;
        let hits: usize = truth
            .iter()
            .zip(&found)
            .map(|(t, f)| f.iter().filter(|r| t.contains(r)).count())
            .sum();
        Ok((s * 1e3, hits as f64 / wanted.max(1) as f64))
    };
    let build = |index: IndexConfig, bank: FeatureBank| {
        let t = Instant::now();
        let scorer = NoveltyScorer::new(
            &ScoreFnConfig {
                index,
                ..cfg.score_fn.clone()
            },
            bank,
        )?;
        Ok::<_, NoveltyError>((scorer, t.elapsed().as_secs_f64()))
    };

    let approximate = match &cfg.approximate {
        Some(a) => {
            let (approx, build_s) = build(IndexConfig::Approximate(a.clone()), bank.clone())?;
            let breadths = if cfg.expansion_searches.is_empty() {
                vec![a.expansion_search]
            } else {
                cfg.expansion_searches.clone()
            };
            let mut searches = Vec::with_capacity(breadths.len());
            for expansion_search in breadths {
                approx.set_expansion_search(expansion_search);
                let (ms_per_image, recall) = measure(&approx)?;
                searches.push(SearchReport {
                    expansion_search: expansion_search.max(exact.knn()),
                    ms_per_image,
                    recall,
                });
            }
            Some(ApproximateReport {
                config: ApproximateConfigReport {
                    connectivity: a.connectivity,
                    expansion_add: a.expansion_add,
                    quantization: format!("{:?}", a.quantization).to_lowercase(),
                },
                build_s,
                index_memory_bytes: approx.memory_bytes(),
                searches,
            })
        }
        None => None,
    };
    let inverted_file = match &cfg.inverted_file {
        Some(f) => {
            let (index, build_s) = build(IndexConfig::InvertedFile(f.clone()), bank)?;
            let lists = index.lists().unwrap_or(0);
            let probe_counts = if cfg.probes.is_empty() {
                vec![f.probes]
            } else {
                cfg.probes.clone()
            };
            let mut searches = Vec::with_capacity(probe_counts.len());
            for probes in probe_counts {
                index.set_probes(probes);
                let (ms_per_image, recall) = measure(&index)?;
                searches.push(ProbeReport {
                    probes: probes.clamp(1, lists),
                    ms_per_image,
                    recall,
                });
            }
            Some(InvertedFileReport {
                lists,
                build_s,
                index_memory_bytes: index.memory_bytes(),
                searches,
            })
        }
        None => None,
    };
    Ok(NoveltyBenchReport {
        bank_vectors,
        clusters: cfg.clusters,
        queries: cells,
        dim: cfg.dim,
        knn: exact.knn(),
        threads: rayon::current_num_threads(),
        bank_memory_bytes,
        exact_s: exact_t.median_s,
        exact_gflops: flop / exact_t.median_s / 1e9,
        exact_cpu_s: exact_t.cpu_s,
        exact_samples_s: exact_t.samples_s,
        exact_peak_extra_bytes,
        approximate,
        inverted_file,
    })
}

const MIB: f64 = 1024.0 * 1024.0;

impl NoveltyBenchReport {
    /// The figures as a Markdown table.
    #[must_use]
    pub fn to_markdown(&self) -> String {
        let mut s = format!(
            "{} queries x {}-d against {} bank vectors ({:.0} MiB, {}), k = {}, {} threads\n\n\
             | path | per image | GFLOP/s | CPU s per image | build [s] | memory [MiB] | recall@{} |\n|---|---|---|---|---|---|---|\n",
            self.queries,
            self.dim,
            self.bank_vectors,
            self.bank_memory_bytes as f64 / MIB,
            self.clusters.map_or("uniform features".into(), |c| format!(
                "features in {c} clusters"
            )),
            self.knn,
            self.threads,
            self.knn,
        );
        s += &format!(
            "| exact | {:.3} s | {:.1} | {} | - | {} extra | 1 |\n",
            self.exact_s,
            self.exact_gflops,
            self.exact_cpu_s.map_or("-".into(), |c| format!("{c:.2}")),
            self.exact_peak_extra_bytes
                .map_or("-".into(), |b| format!("{:.1}", b as f64 / MIB)),
        );
        if let Some(a) = &self.approximate {
            for search in &a.searches {
                s += &format!(
                    "| approximate (M {}, ef_add {}, ef {}, {}) | {:.1} ms | - | - | {:.2} | {:.0} index | {:.3} |\n",
                    a.config.connectivity,
                    a.config.expansion_add,
                    search.expansion_search,
                    a.config.quantization,
                    search.ms_per_image,
                    a.build_s,
                    a.index_memory_bytes as f64 / MIB,
                    search.recall,
                );
            }
        }
        if let Some(f) = &self.inverted_file {
            for search in &f.searches {
                s += &format!(
                    "| inverted file ({} lists, {} probed) | {:.1} ms | - | - | {:.2} | {:.0} index | {:.3} |\n",
                    f.lists,
                    search.probes,
                    search.ms_per_image,
                    f.build_s,
                    f.index_memory_bytes as f64 / MIB,
                    search.recall,
                );
            }
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quick_case_measures_both_paths() {
        let cfg = NoveltyBenchConfig {
            reps: 1,
            ..NoveltyBenchConfig::quick()
        };
        let r = bench_novelty(&cfg).unwrap();
        assert_eq!(
            (r.bank_vectors, r.queries, r.dim, r.knn),
            (3200, 400, 128, 20)
        );
        assert_eq!(r.bank_memory_bytes, 3200 * 128 * 4);
        assert!(r.exact_s > 0.0 && r.exact_gflops > 0.0);
        let a = &r.approximate.as_ref().unwrap().searches[0];
        assert!(a.recall > 0.5 && a.recall <= 1.0, "recall {}", a.recall);
        assert!(r.to_markdown().contains("| exact |"));
        // Clustered features are the easier case for the index; a broader search of the
        // same index finds more of the true neighbours.
        let clustered = bench_novelty(&NoveltyBenchConfig {
            clusters: Some(16),
            expansion_searches: vec![20, 200],
            probes: vec![1, 16, usize::MAX],
            ..cfg
        })
        .unwrap();
        // The inverted file: more probed lists find more; all of them is the exact search.
        let f = clustered.inverted_file.as_ref().unwrap();
        assert_eq!(f.lists, 57, "round(sqrt(3200))");
        let recalls: Vec<f64> = f.searches.iter().map(|s| s.recall).collect();
        assert_eq!(f.searches[2].probes, 57);
        assert!(recalls[0] < recalls[1] && recalls[2] == 1.0, "{recalls:?}");
        assert!(
            clustered
                .to_markdown()
                .contains("| inverted file (57 lists, 16 probed) |")
        );
        let searches = clustered.approximate.unwrap().searches;
        let (narrow, broad) = (&searches[0], &searches[1]);
        assert_eq!((narrow.expansion_search, broad.expansion_search), (20, 200));
        assert!(
            narrow.recall > a.recall,
            "{} vs uniform {}",
            narrow.recall,
            a.recall
        );
        assert!(
            broad.recall > narrow.recall,
            "{} vs {}",
            broad.recall,
            narrow.recall
        );
    }
}
