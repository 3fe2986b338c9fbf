//! [`NoveltyScorer`]: a bank prepared for one score function.
//!
//! Every name and mode reduces to "the `k` largest keys of a row", with a key that is a
//! signed inner product: for the cosine names `key = sign * q^.b^` (unit vectors), for the
//! Euclidean one `key = sign * (|b|^2 - 2 q.b)` (the squared distance less the row's
//! constant `|q|^2`). The sign makes the wanted values the largest keys, so one kernel
//! serves the `k` nearest, the `k` farthest and the maximum.

use crate::approx::ApproxIndex;
use crate::bank::{check_rows, image_rows};
use crate::exact::{SqrtSum, TopK, stream};
use crate::found::Found;
use crate::ivf::InvertedFile;
use crate::{FeatureBank, IndexConfig, NoveltyError, ScoreFnConfig, ScoreMode, ScoreName};
use ipp_core::WithinSection;
use ndarray::{Array1, Array2, ArrayView2, ArrayView3, Axis};

/// Bank + score function, ready to score (an approximate index is built here).
#[derive(Debug)]
pub struct NoveltyScorer {
    name: ScoreName,
    mode: ScoreMode,
    dim: usize,
    len: usize,
    /// Neighbours per query: the density mode's effective k, 1 for maximum.
    k: usize,
    /// +1 or -1: multiplies `q^.b^` (cosine) or `|b|^2 - 2 q.b` (Euclidean) into a key.
    sign: f32,
    engine: Engine,
}

#[derive(Debug)]
enum Engine {
    /// No bank vector: every score is 0.
    Empty,
    /// Every bank row (unit rows for the cosine names, raw ones for the Euclidean one,
    /// with `bias = sign * |b|^2`, else empty).
    Exact {
        rows: Vec<f32>,
        bias: Vec<f32>,
    },
    /// Mode mean of a cosine name: the mean over the bank of `q^.b^` is `q^ . mean(b^)`.
    MeanDirection(Vec<f32>),
    Approximate(ApproxIndex),
    InvertedFile(InvertedFile),
}

/// Scales each `d`-row of `rows` to unit length in place; a zero row stays zero, so its
/// cosine with anything is 0 (the convention of PyTorch's `cosine_similarity`), never NaN.
fn normalise_rows(rows: &mut [f32], d: usize) {
    for row in rows.chunks_exact_mut(d) {
        let norm = row
            .iter()
            .map(|&v| f64::from(v).powi(2))
            .sum::<f64>()
            .sqrt();
        if norm > 0.0 {
            let inv = (1.0 / norm) as f32;
            row.iter_mut().for_each(|v| *v *= inv);
        }
    }
}

/// `|r|^2` of each `d`-row; an error where it overflows f32 (the Euclidean expansion
/// would turn it into NaN).
fn squared_norms(what: &'static str, rows: &[f32], d: usize) -> Result<Vec<f32>, NoveltyError> {
    rows.chunks_exact(d)
        .enumerate()
        .map(|(row, r)| {
            let n2 = r.iter().map(|&v| v * v).sum::<f32>();
            if n2.is_finite() {
                Ok(n2)
            } else {
                Err(NoveltyError::NonFinite { what, row })
            }
        })
        .collect()
}

impl NoveltyScorer {
    /// Prepares `bank` for `config`: normalises it (cosine names) or takes its squared
    /// norms (Euclidean), or builds the approximate index. Config errors name the key
    /// under `planner.score_fn`.
    ///
    /// The density mode's `k` is `min(knn_number, len - 1)` as in the T-RO code, but at
    /// least 1: a bank of one vector scores the value against that vector (the reference
    /// would average zero values into NaN).
    pub fn new(config: &ScoreFnConfig, bank: FeatureBank) -> Result<Self, NoveltyError> {
        config.validate().within("planner.score_fn")?;
        let (dim, len) = (bank.dim(), bank.len());
        if dim == 0 {
            return Err(NoveltyError::ZeroDimension);
        }
        let (k, largest_value) = match config.mode {
            ScoreMode::Density => (
                config.params.knn_number.min(len.saturating_sub(1)).max(1),
                !config.params.distance_based,
            ),
            ScoreMode::Maximum => (1, true),
            ScoreMode::Mean => (0, true),
        };
        // Values grow with q^.b^ for the similarity, with |b|^2 - 2 q.b for the Euclidean
        // distance, and shrink with q^.b^ for the cosine distance.
        let grows = config.name != ScoreName::CosineDistance;
        let sign = if grows == largest_value { 1.0 } else { -1.0 };
        let mut rows = bank.into_rows();
        let engine = if len == 0 {
            Engine::Empty
        } else if config.name == ScoreName::EuclideanDistance {
            let bias = squared_norms("bank rows (n x d)", &rows, dim)?
                .into_iter()
                .map(|n2| sign * n2)
                .collect();
            Engine::Exact { rows, bias }
        } else {
            normalise_rows(&mut rows, dim);
            match (&config.index, config.mode) {
                (_, ScoreMode::Mean) => {
                    let mut mean = vec![0.0_f64; dim];
                    for row in rows.chunks_exact(dim) {
                        mean.iter_mut()
                            .zip(row)
                            .for_each(|(m, &v)| *m += f64::from(v));
                    }
                    Engine::MeanDirection(mean.iter().map(|m| (m / len as f64) as f32).collect())
                }
                (IndexConfig::Approximate(a), _) => {
                    Engine::Approximate(ApproxIndex::build(a, &rows, dim, k)?)
                }
                (IndexConfig::InvertedFile(f), _) => {
                    Engine::InvertedFile(InvertedFile::build(f, rows, dim))
                }
                (IndexConfig::Exact, _) => Engine::Exact {
                    rows,
                    bias: Vec::new(),
                },
            }
        };
        Ok(Self {
            name: config.name,
            mode: config.mode,
            dim,
            len,
            k,
            sign,
            engine,
        })
    }

    /// Number of bank vectors.
    #[must_use]
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether the bank was empty: every score is then 0.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Dimension of the vectors.
    #[must_use]
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// Neighbours averaged per query in mode density (1 in mode maximum, 0 in mode mean).
    #[must_use]
    pub fn knn(&self) -> usize {
        self.k
    }

    /// Sets the approximate index's search breadth (`expansion_search`, at least k)
    /// without rebuilding it, to trade recall for time; the exact path ignores it.
    pub fn set_expansion_search(&self, expansion: usize) {
        if let Engine::Approximate(index) = &self.engine {
            index.set_expansion_search(expansion, self.k);
        }
    }

    /// Sets the inverted file's lists searched per query (at least 1, at most all lists)
    /// without rebuilding it; the other engines ignore it.
    pub fn set_probes(&self, probes: usize) {
        if let Engine::InvertedFile(index) = &self.engine {
            index.set_probes(probes);
        }
    }

    /// The inverted file's number of lists (None for the other engines).
    #[must_use]
    pub fn lists(&self) -> Option<usize> {
        match &self.engine {
            Engine::InvertedFile(index) => Some(index.lists()),
            _ => None,
        }
    }

    /// Bytes held: the prepared bank rows and norms, or the approximate index.
    #[must_use]
    pub fn memory_bytes(&self) -> usize {
        match &self.engine {
            Engine::Empty => 0,
            Engine::Exact { rows, bias } => (rows.len() + bias.len()) * size_of::<f32>(),
            Engine::MeanDirection(mean) => mean.len() * size_of::<f32>(),
            Engine::Approximate(index) => index.memory_bytes(),
            Engine::InvertedFile(index) => index.memory_bytes(),
        }
    }

    /// One score per query row (`n x d`); the higher, the larger the configured value
    /// (for the distances: the more novel). An empty bank scores 0.
    ///
    /// The exact path's peak extra memory is bounded whatever the bank size: the prepared
    /// queries (`n x d` f32), one top-k per query (`k` f32 + `k` indices), and per rayon
    /// thread one `256 x 1024` f32 product buffer (1 MiB) and gemm's packing buffers:
    /// about 6 MiB for the paper's 2,500 queries on 2 threads.
    pub fn score(&self, queries: ArrayView2<f32>) -> Result<Array1<f32>, NoveltyError> {
        let n = queries.nrows();
        let (q, q_n2) = self.prepare(queries)?;
        let scores: Vec<f32> = match &self.engine {
            Engine::Empty => vec![0.0; n],
            Engine::MeanDirection(m) => q
                .chunks_exact(self.dim)
                .map(|q| self.cosine_value(q.iter().zip(m).map(|(a, b)| a * b).sum()))
                .collect(),
            Engine::Exact { rows, bias } if self.mode == ScoreMode::Mean => {
                let mut sinks: Vec<SqrtSum> = q_n2
                    .iter()
                    .map(|&offset| SqrtSum { offset, sum: 0.0 })
                    .collect();
                stream(&q, rows, bias, self.dim, &mut sinks);
                sinks
                    .iter()
                    .map(|s| (s.sum / self.len as f64) as f32)
                    .collect()
            }
            _ => self
                .nearest(&q)?
                .iter()
                .enumerate()
                .map(|(i, found)| {
                    let n2 = q_n2.get(i).copied().unwrap_or(0.0);
                    mean(found.keys.iter().map(|&key| self.value(key, n2)))
                })
                .collect(),
        };
        Ok(Array1::from(scores))
    }

    /// The bank rows whose values the score of each query averages (mode density: its `k`
    /// nearest; mode maximum: the one of the largest value), best first: what the
    /// approximate index's recall is measured on. Empty lists for an empty bank; mode mean
    /// has no neighbours ([`NoveltyError::NoNeighbours`]).
    pub fn neighbours(&self, queries: ArrayView2<f32>) -> Result<Vec<Vec<usize>>, NoveltyError> {
        if self.mode == ScoreMode::Mean {
            return Err(NoveltyError::NoNeighbours);
        }
        let (q, _) = self.prepare(queries)?;
        if matches!(self.engine, Engine::Empty) {
            return Ok(vec![Vec::new(); queries.nrows()]);
        }
        Ok(self.nearest(&q)?.into_iter().map(|f| f.rows).collect())
    }

    /// The query rows (checked) as keys are taken of them, and for the Euclidean name their
    /// squared norms (else empty): cosine queries are unit rows times the sign, Euclidean
    /// ones `-2 sign q` (the bias carries `sign |b|^2`).
    fn prepare(&self, queries: ArrayView2<f32>) -> Result<(Vec<f32>, Vec<f32>), NoveltyError> {
        check_rows("queries (n x d)", queries, self.dim)?;
        let mut q: Vec<f32> = Vec::with_capacity(queries.len());
        for row in queries.axis_iter(Axis(0)) {
            q.extend(row.iter());
        }
        if self.name == ScoreName::EuclideanDistance {
            let q_n2 = squared_norms("queries (n x d)", &q, self.dim)?;
            q.iter_mut().for_each(|v| *v *= -2.0 * self.sign);
            Ok((q, q_n2))
        } else {
            normalise_rows(&mut q, self.dim);
            q.iter_mut().for_each(|v| *v *= self.sign);
            Ok((q, Vec::new()))
        }
    }

    /// The `k` largest keys of each prepared query row and their bank rows, best first.
    fn nearest(&self, q: &[f32]) -> Result<Vec<Found>, NoveltyError> {
        match &self.engine {
            Engine::Exact { rows, bias } => {
                let mut sinks = vec![TopK::new(self.k); q.len() / self.dim];
                stream(q, rows, bias, self.dim, &mut sinks);
                Ok(sinks.into_iter().map(|s| s.into_found(|row| row)).collect())
            }
            Engine::Approximate(index) => index.search(q, self.dim, self.k),
            Engine::InvertedFile(index) => Ok(index.search(q, self.k)),
            Engine::Empty | Engine::MeanDirection(_) => Err(NoveltyError::NoNeighbours),
        }
    }

    /// The configured value of a key (`n2`: the query's `|q|^2`, Euclidean only).
    fn value(&self, key: f32, n2: f32) -> f32 {
        match self.name {
            ScoreName::EuclideanDistance => (n2 + self.sign * key).max(0.0).sqrt(),
            _ => self.cosine_value(key),
        }
    }

    /// The configured cosine value of a key `sign * q^.b^` (the cosine clamped to [-1, 1]
    /// against rounding).
    fn cosine_value(&self, key: f32) -> f32 {
        let cos = (self.sign * key).clamp(-1.0, 1.0);
        match self.name {
            ScoreName::CosineDistance => 1.0 - cos,
            _ => cos,
        }
    }

    /// `C x h x w` features of one image -> `h x w` scores (cell order as the input's).
    pub fn score_image(&self, features: ArrayView3<f32>) -> Result<Array2<f32>, NoveltyError> {
        let (_, h, w) = features.dim();
        let scores = image_rows(features, self.dim, |rows| self.score(rows))?;
        Ok(scores
            .into_shape_with_order((h, w))
            .expect("h w scores reshape to h x w"))
    }
}

fn mean(values: impl ExactSizeIterator<Item = f32>) -> f32 {
    let n = values.len();
    (values.map(f64::from).sum::<f64>() / n as f64) as f32
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{ApproximateConfig, InvertedFileConfig, ScoreParams};
    use ndarray::{Array2, Array3, array};
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// b0 = (1, 0), b1 = (0, 1), b2 = (-1, 0), b3 = (1, 1).
    fn tiny_bank() -> FeatureBank {
        let mut bank = FeatureBank::new(2);
        bank.push_rows(array![[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [1.0, 1.0]].view())
            .unwrap();
        bank
    }

    fn config(
        name: ScoreName,
        mode: ScoreMode,
        knn_number: usize,
        distance_based: bool,
    ) -> ScoreFnConfig {
        ScoreFnConfig {
            name,
            mode,
            params: ScoreParams {
                knn_number,
                distance_based,
            },
            index: IndexConfig::Exact,
        }
    }

    fn scores(config: &ScoreFnConfig, bank: FeatureBank, queries: ArrayView2<f32>) -> Vec<f32> {
        NoveltyScorer::new(config, bank)
            .unwrap()
            .score(queries)
            .unwrap()
            .to_vec()
    }

    fn assert_close(got: &[f32], want: &[f32]) {
        assert_eq!(got.len(), want.len());
        for (g, w) in got.iter().zip(want) {
            assert!((g - w).abs() < 1e-5, "{got:?} vs {want:?}");
        }
    }

    const S: f32 = std::f32::consts::FRAC_1_SQRT_2;

    #[test]
    fn density_on_a_tiny_bank_for_each_name() {
        use ScoreName::*;
        // q0 = (1, 0): cosines 1, 0, -1, 1/sqrt 2; distances 0, sqrt 2, 2, 1.
        // q1 = (0, 2): cosines 0, 1, 0, 1/sqrt 2; distances sqrt 5, 1, sqrt 5, sqrt 2.
        let q = array![[1.0, 0.0], [0.0, 2.0]];
        let cases = [
            // k = 2 of 4: the two smallest values ...
            (
                CosineDistance,
                true,
                [(0.0 + (1.0 - S)) / 2.0, (0.0 + (1.0 - S)) / 2.0],
            ),
            (
                CosineSimilarity,
                true,
                [(-1.0 + 0.0) / 2.0, (0.0 + 0.0) / 2.0],
            ),
            (
                EuclideanDistance,
                true,
                [(0.0 + 1.0) / 2.0, (1.0 + 2f32.sqrt()) / 2.0],
            ),
            // ... or the two largest.
            (
                CosineDistance,
                false,
                [(2.0 + 1.0) / 2.0, (1.0 + 1.0) / 2.0],
            ),
            (CosineSimilarity, false, [(1.0 + S) / 2.0, (1.0 + S) / 2.0]),
            (
                EuclideanDistance,
                false,
                [(2.0 + 2f32.sqrt()) / 2.0, 5f32.sqrt()],
            ),
        ];
        for (name, distance_based, want) in cases {
            let c = config(name, ScoreMode::Density, 2, distance_based);
            assert_close(&scores(&c, tiny_bank(), q.view()), &want);
        }
        // knn_number 20 is capped at |B| - 1 = 3: distances 0, 1 - 1/sqrt 2, 1.
        let c = config(CosineDistance, ScoreMode::Density, 20, true);
        let s = NoveltyScorer::new(&c, tiny_bank()).unwrap();
        assert_eq!(s.knn(), 3);
        assert_close(
            &s.score(q.slice(ndarray::s![..1, ..])).unwrap().to_vec(),
            &[(2.0 - S) / 3.0],
        );
    }

    #[test]
    fn maximum_and_mean_modes_over_the_whole_bank() {
        use ScoreName::*;
        let q = array![[1.0, 0.0]];
        for (name, max, mean) in [
            (CosineDistance, 2.0, (0.0 + 1.0 + 2.0 + 1.0 - S) / 4.0),
            (CosineSimilarity, 1.0, (1.0 + 0.0 - 1.0 + S) / 4.0),
            (
                EuclideanDistance,
                2.0,
                (0.0 + 2f32.sqrt() + 2.0 + 1.0) / 4.0,
            ),
        ] {
            // distance_based acts only in mode density.
            for distance_based in [true, false] {
                let c = config(name, ScoreMode::Maximum, 2, distance_based);
                assert_close(&scores(&c, tiny_bank(), q.view()), &[max]);
                let c = config(name, ScoreMode::Mean, 2, distance_based);
                assert_close(&scores(&c, tiny_bank(), q.view()), &[mean]);
            }
        }
    }

    #[test]
    fn empty_bank_scores_zero_and_a_bank_of_one_scores_against_it() {
        let q = array![[0.0, 1.0], [3.0, 0.0]];
        for mode in [ScoreMode::Density, ScoreMode::Maximum, ScoreMode::Mean] {
            for name in [ScoreName::CosineDistance, ScoreName::EuclideanDistance] {
                let c = config(name, mode, 20, true);
                assert_eq!(scores(&c, FeatureBank::new(2), q.view()), vec![0.0, 0.0]);
            }
        }
        let mut one = FeatureBank::new(2);
        one.push_rows(array![[1.0, 0.0]].view()).unwrap();
        let c = config(ScoreName::CosineDistance, ScoreMode::Density, 20, true);
        let s = NoveltyScorer::new(&c, one.clone()).unwrap();
        assert_eq!(s.knn(), 1);
        assert_close(&s.score(q.view()).unwrap().to_vec(), &[1.0, 0.0]);
        let c = config(ScoreName::EuclideanDistance, ScoreMode::Density, 20, true);
        assert_close(&scores(&c, one, q.view()), &[2f32.sqrt(), 2.0]);
    }

    #[test]
    fn zero_vectors_have_cosine_zero_not_nan() {
        let mut bank = FeatureBank::new(2);
        bank.push_rows(array![[0.0, 0.0], [0.0, 0.0]].view())
            .unwrap();
        let q = array![[0.0, 0.0], [1.0, 1.0]];
        for mode in [ScoreMode::Density, ScoreMode::Maximum, ScoreMode::Mean] {
            let c = config(ScoreName::CosineDistance, mode, 1, true);
            assert_eq!(scores(&c, bank.clone(), q.view()), vec![1.0, 1.0]);
        }
    }

    #[test]
    fn wrong_query_shapes_and_values_are_errors() {
        let c = ScoreFnConfig::default();
        let s = NoveltyScorer::new(&c, tiny_bank()).unwrap();
        let e = s.score(Array2::zeros((4, 3)).view()).unwrap_err();
        assert_eq!(
            e.to_string(),
            "queries (n x d) of shape [4, 3] do not match the bank's 2-d vectors"
        );
        let e = s.score_image(Array3::zeros((3, 2, 2)).view()).unwrap_err();
        assert!(e.to_string().contains("shape [3, 2, 2]"), "{e}");
        assert!(matches!(
            s.score(array![[f32::INFINITY, 0.0]].view()),
            Err(NoveltyError::NonFinite { row: 0, .. })
        ));
        let mut c = ScoreFnConfig::default();
        c.params.knn_number = 0;
        match NoveltyScorer::new(&c, tiny_bank()) {
            Err(NoveltyError::Config(e)) => assert_eq!(e.key, "planner.score_fn.params.knn_number"),
            other => panic!("{other:?}"),
        }
        assert!(matches!(
            NoveltyScorer::new(&ScoreFnConfig::default(), FeatureBank::new(0)),
            Err(NoveltyError::ZeroDimension)
        ));
    }

    #[test]
    fn score_image_keeps_the_cell_order() {
        // Cell (y, x) of a 2 x 3 image holds (y, x + 1): its Euclidean distance to the bank
        // vector (0, 0) is |(y, x + 1)|.
        let mut bank = FeatureBank::new(2);
        bank.push_rows(array![[0.0, 0.0]].view()).unwrap();
        let f = Array3::from_shape_fn(
            (2, 2, 3),
            |(c, y, x)| if c == 0 { y as f32 } else { x as f32 + 1.0 },
        );
        let c = config(ScoreName::EuclideanDistance, ScoreMode::Density, 20, true);
        let s = NoveltyScorer::new(&c, bank)
            .unwrap()
            .score_image(f.view())
            .unwrap();
        let want =
            Array2::from_shape_fn((2, 3), |(y, x)| ((y * y + (x + 1) * (x + 1)) as f32).sqrt());
        assert_eq!(s.dim(), (2, 3));
        assert_close(s.as_slice().unwrap(), want.as_slice().unwrap());
    }

    fn random_rows(rng: &mut ChaCha8Rng, n: usize, d: usize) -> Array2<f32> {
        Array2::from_shape_fn((n, d), |_| rng.random_range(-1.0..1.0))
    }

    /// The reference's computation in f64: every value, sorted, the k best averaged.
    fn naive(
        name: ScoreName,
        distance_based: bool,
        k: usize,
        bank: &Array2<f32>,
        q: &Array2<f32>,
    ) -> Vec<f32> {
        q.rows()
            .into_iter()
            .map(|q| {
                let mut values: Vec<f64> = bank
                    .rows()
                    .into_iter()
                    .map(|b| {
                        let dot: f64 = q
                            .iter()
                            .zip(&b)
                            .map(|(&x, &y)| f64::from(x) * f64::from(y))
                            .sum();
                        let nq = q.iter().map(|&x| f64::from(x).powi(2)).sum::<f64>().sqrt();
                        let nb = b.iter().map(|&x| f64::from(x).powi(2)).sum::<f64>().sqrt();
                        match name {
                            ScoreName::CosineDistance => 1.0 - dot / (nq * nb),
                            ScoreName::CosineSimilarity => dot / (nq * nb),
                            ScoreName::EuclideanDistance => q
                                .iter()
                                .zip(&b)
                                .map(|(&x, &y)| (f64::from(x) - f64::from(y)).powi(2))
                                .sum::<f64>()
                                .sqrt(),
                        }
                    })
                    .collect();
                values.sort_by(f64::total_cmp);
                if !distance_based {
                    values.reverse();
                }
                (values[..k].iter().sum::<f64>() / k as f64) as f32
            })
            .collect()
    }

    #[test]
    fn chunked_scores_equal_a_naive_reference_over_several_chunks() {
        // 2,100 bank rows = 3 bank chunks, 300 queries = 3 query chunks (on any thread count).
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let (d, k) = (16, 5);
        let bank_rows = random_rows(&mut rng, 2100, d);
        let q = random_rows(&mut rng, 300, d);
        let mut bank = FeatureBank::new(d);
        bank.push_rows(bank_rows.view()).unwrap();
        for name in [
            ScoreName::CosineDistance,
            ScoreName::CosineSimilarity,
            ScoreName::EuclideanDistance,
        ] {
            for distance_based in [true, false] {
                let c = config(name, ScoreMode::Density, k, distance_based);
                let got = scores(&c, bank.clone(), q.view());
                let want = naive(name, distance_based, k, &bank_rows, &q);
                for (i, (g, w)) in got.iter().zip(&want).enumerate() {
                    assert!(
                        (g - w).abs() < 1e-4,
                        "{name:?} {distance_based} query {i}: {g} vs {w}"
                    );
                }
            }
        }
    }

    #[test]
    fn approximate_recall_on_a_small_random_bank_is_high() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let (d, k) = (16, 10);
        let mut bank = FeatureBank::new(d);
        bank.push_rows(random_rows(&mut rng, 3000, d).view())
            .unwrap();
        let q = random_rows(&mut rng, 100, d);
        let exact = config(ScoreName::CosineDistance, ScoreMode::Density, k, true);
        let exact_scorer = NoveltyScorer::new(&exact, bank.clone()).unwrap();
        let truth = exact_scorer.neighbours(q.view()).unwrap();
        let exact_scores = exact_scorer.score(q.view()).unwrap();
        // 55 lists of about 55 rows, 24 of them probed.
        let inverted_file = InvertedFileConfig {
            lists: 0,
            probes: 24,
        };
        for index in [
            IndexConfig::Approximate(ApproximateConfig::default()),
            IndexConfig::InvertedFile(inverted_file),
        ] {
            let approx = ScoreFnConfig {
                index: index.clone(),
                ..exact.clone()
            };
            let approx = NoveltyScorer::new(&approx, bank.clone()).unwrap();
            let found = approx.neighbours(q.view()).unwrap();
            let hits: usize = truth
                .iter()
                .zip(&found)
                .map(|(t, f)| f.iter().filter(|r| t.contains(r)).count())
                .sum();
            let recall = hits as f64 / (k * q.nrows()) as f64;
            assert!(recall >= 0.95, "{index:?}: recall {recall}");
            // Its scores follow: found neighbours can only be farther than the true ones.
            for (e, a) in exact_scores.iter().zip(&approx.score(q.view()).unwrap()) {
                assert!(
                    a + 1e-2 >= *e && a - e < 0.05,
                    "{index:?}: {a} vs exact {e}"
                );
            }
        }
    }

    #[test]
    fn an_inverted_file_probing_every_list_scores_exactly() {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let d = 8;
        let bank_rows = random_rows(&mut rng, 700, d);
        let q = random_rows(&mut rng, 60, d);
        let mut bank = FeatureBank::new(d);
        bank.push_rows(bank_rows.view()).unwrap();
        for name in [ScoreName::CosineDistance, ScoreName::CosineSimilarity] {
            // The k nearest and the k farthest: the probe follows the signed query.
            for distance_based in [true, false] {
                let c = ScoreFnConfig {
                    index: IndexConfig::InvertedFile(InvertedFileConfig {
                        lists: 10,
                        probes: 10,
                    }),
                    ..config(name, ScoreMode::Density, 4, distance_based)
                };
                let scorer = NoveltyScorer::new(&c, bank.clone()).unwrap();
                assert_eq!(scorer.lists(), Some(10));
                let got = scorer.score(q.view()).unwrap().to_vec();
                let want = naive(name, distance_based, 4, &bank_rows, &q);
                for (i, (g, w)) in got.iter().zip(&want).enumerate() {
                    assert!(
                        (g - w).abs() < 1e-4,
                        "{name:?} {distance_based} query {i}: {g} vs {w}"
                    );
                }
                // One probe finds fewer true neighbours, never more.
                scorer.set_probes(1);
                for (g, w) in scorer.score(q.view()).unwrap().iter().zip(&want) {
                    assert!(if distance_based {
                        g + 1e-4 >= *w
                    } else {
                        g <= &(w + 1e-4)
                    });
                }
            }
        }
    }
}
