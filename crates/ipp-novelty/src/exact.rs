//! The exact path: every query against every bank vector, as a chunked matrix product
//! fused with a per-query reduction, so the `n_queries x n_bank` product never exists whole.
//!
//! Each rayon task owns a contiguous block of query rows and walks the whole bank in
//! chunks of [`BANK_CHUNK`] rows; per chunk it multiplies [`QUERY_CHUNK`] queries at a time
//! into one buffer that stays in the core's L2 cache, bank-major (the keys of one bank row
//! against the chunk's queries are contiguous: gemm's faster output layout here), and folds
//! it into the queries' sinks. The top-k test compares each such row with the queries'
//! thresholds 16 lanes at a time, so almost every key costs one vector comparison. The bank
//! is read from memory once per task, the product buffer never leaves the cache.
//!
//! Peak extra memory of one call: per rayon thread one product buffer of
//! `QUERY_CHUNK x BANK_CHUNK` f32 (1 MiB) plus gemm's packing buffers (under 1 MiB), and
//! per query its sink (`k` f32 and `k` indices) and its prepared row (`d` f32).

use crate::found::Found;
use multiversion::multiversion;
use rayon::prelude::*;

/// Query rows per matrix product.
pub(crate) const QUERY_CHUNK: usize = 256;
/// Bank rows per matrix product (and per pass over one task's queries).
pub(crate) const BANK_CHUNK: usize = 1024;

/// One query's running reduction over the bank.
pub(crate) trait Sink: Send + Sized {
    /// Folds in the keys of bank rows `first ..`: `product[j * n + i] + bias[j]` is query
    /// `i`'s key against bank row `first + j` (`n = sinks.len()`; `bias` empty: none).
    fn consume(sinks: &mut [Self], product: &[f32], bias: &[f32], first: usize);
}

/// The `k` largest keys seen so far and their bank rows, sorted ascending: `best[0]` is
/// the threshold a new key must beat.
#[derive(Debug, Clone)]
pub(crate) struct TopK {
    pub(crate) best: Vec<f32>,
    pub(crate) rows: Vec<usize>,
}

impl TopK {
    pub(crate) fn new(k: usize) -> Self {
        Self {
            best: vec![f32::NEG_INFINITY; k],
            rows: vec![usize::MAX; k],
        }
    }

    /// A placeholder that holds nothing, for a sink moved out of its slot for a while.
    pub(crate) fn taken() -> Self {
        Self {
            best: Vec::new(),
            rows: Vec::new(),
        }
    }

    /// The keys found (not the unfilled slots) and their rows, largest first; `row_id` maps
    /// a recorded row to the one reported.
    pub(crate) fn into_found(self, row_id: impl Fn(usize) -> usize) -> Found {
        let (keys, rows) = self
            .best
            .into_iter()
            .zip(self.rows)
            .rev()
            .filter(|&(_, row)| row != usize::MAX)
            .map(|(key, row)| (key, row_id(row)))
            .unzip();
        Found { keys, rows }
    }

    pub(crate) fn insert(&mut self, key: f32, row: usize) {
        if key <= self.best[0] {
            return;
        }
        // The first slot whose key is not below the new one; the smallest drops out.
        let pos = self.best.partition_point(|&b| b < key);
        self.best.copy_within(1..pos, 0);
        self.rows.copy_within(1..pos, 0);
        self.best[pos - 1] = key;
        self.rows[pos - 1] = row;
    }
}

/// Queries per threshold test (four AVX-512 registers: one branch per 64 keys).
const LANES: usize = 64;

/// Whether any `keys[i] + bias > thresholds[i]`.
#[inline(always)]
fn any_above(keys: &[f32], bias: f32, thresholds: &[f32]) -> bool {
    keys.iter()
        .zip(thresholds)
        .fold(false, |hit, (&k, &t)| hit | (k + bias > t))
}

#[multiversion(targets("x86_64+avx512f+avx512vl", "x86_64+avx2+fma"))]
fn top_k_consume(sinks: &mut [TopK], product: &[f32], bias: &[f32], first: usize) {
    let mut thresholds: Vec<f32> = sinks.iter().map(|s| s.best[0]).collect();
    for (j, keys) in product.chunks_exact(sinks.len()).enumerate() {
        let b = bias.get(j).copied().unwrap_or(0.0);
        for (l, (keys, thr)) in keys
            .chunks(LANES)
            .zip(thresholds.chunks_mut(LANES))
            .enumerate()
        {
            if !any_above(keys, b, thr) {
                continue;
            }
            for (i, (&k, t)) in keys.iter().zip(thr.iter_mut()).enumerate() {
                if k + b > *t {
                    let sink = &mut sinks[l * LANES + i];
                    sink.insert(k + b, first + j);
                    *t = sink.best[0];
                }
            }
        }
    }
}

impl Sink for TopK {
    fn consume(sinks: &mut [Self], product: &[f32], bias: &[f32], first: usize) {
        top_k_consume(sinks, product, bias, first);
    }
}

/// The sum of `sqrt(max(0, offset + key + bias))` over the bank: the mean Euclidean
/// distance, with `offset = |q|^2` and `key + bias = |b|^2 - 2 q.b`.
#[derive(Debug, Clone)]
pub(crate) struct SqrtSum {
    pub(crate) offset: f32,
    pub(crate) sum: f64,
}

#[multiversion(targets("x86_64+avx512f+avx512vl", "x86_64+avx2+fma"))]
fn sqrt_sum_consume(sinks: &mut [SqrtSum], product: &[f32], bias: &[f32]) {
    // f32 sums over one chunk's rows, added into the f64 totals once per chunk.
    let offsets: Vec<f32> = sinks.iter().map(|s| s.offset).collect();
    let mut sums = vec![0.0_f32; sinks.len()];
    for (keys, &b) in product.chunks_exact(sinks.len()).zip(bias) {
        for ((s, &k), &o) in sums.iter_mut().zip(keys).zip(&offsets) {
            *s += (o + k + b).max(0.0).sqrt();
        }
    }
    for (sink, s) in sinks.iter_mut().zip(sums) {
        sink.sum += f64::from(s);
    }
}

impl Sink for SqrtSum {
    fn consume(sinks: &mut [Self], product: &[f32], bias: &[f32], _first: usize) {
        sqrt_sum_consume(sinks, product, bias);
    }
}

/// The product `queries (n x d) . bank^T (d x m)` folded into `sinks` (one per query):
/// `bias` (empty, or one value per bank row) is added to each bank row's keys.
///
/// Panics if the slices' lengths disagree with `d` (internal invariant).
pub(crate) fn stream<S: Sink>(
    queries: &[f32],
    bank: &[f32],
    bias: &[f32],
    d: usize,
    sinks: &mut [S],
) {
    let n = sinks.len();
    assert!(d > 0 && queries.len() == n * d && bank.len().is_multiple_of(d));
    assert!(bias.is_empty() || bias.len() == bank.len() / d);
    if n == 0 || bank.is_empty() {
        return;
    }
    // One contiguous block of queries per thread: each task reads the bank once.
    let tasks = rayon::current_num_threads().max(1);
    let per_task = n.div_ceil(tasks);
    queries
        .par_chunks(per_task * d)
        .zip(sinks.par_chunks_mut(per_task))
        .for_each(|(q, s)| stream_serial(q, bank, bias, d, s, 0, &mut Vec::new()));
}

/// [`stream`] on the calling thread, over a bank that is rows `first ..` of a larger one
/// (the rows the sinks record), with `product` as the scratch buffer (grown as needed, so
/// many small calls allocate it once).
pub(crate) fn stream_serial<S: Sink>(
    queries: &[f32],
    bank: &[f32],
    bias: &[f32],
    d: usize,
    sinks: &mut [S],
    first: usize,
    product: &mut Vec<f32>,
) {
    let needed = sinks.len().min(QUERY_CHUNK) * (bank.len() / d).min(BANK_CHUNK);
    if product.len() < needed {
        product.resize(needed, 0.0);
    }
    for (c, chunk) in bank.chunks(BANK_CHUNK * d).enumerate() {
        let m = chunk.len() / d;
        let bias = if bias.is_empty() {
            bias
        } else {
            &bias[c * BANK_CHUNK..c * BANK_CHUNK + m]
        };
        for (q, s) in queries
            .chunks(QUERY_CHUNK * d)
            .zip(sinks.chunks_mut(QUERY_CHUNK))
        {
            let rows = q.len() / d;
            // SAFETY: the three matrices are in bounds and do not alias: q is rows x d
            // row-major (row stride d), chunk is m x d row-major read as its transpose
            // d x m (row stride 1, column stride d), and the product rows x m is stored
            // bank-major (row stride 1, column stride rows) in rows * m <= product.len()
            // elements (rows <= min(n, QUERY_CHUNK), m <= min(bank rows, BANK_CHUNK)).
            // The kernel is called as `gemm::gemm` calls it for these strides: all positive,
            // the destination column-major, so that facade neither flips nor transposes.
            unsafe {
                gemm_f32::gemm::f32::get_gemm_fn()(
                    rows,
                    m,
                    d,
                    product.as_mut_ptr(),
                    rows as isize,
                    1,
                    false,
                    q.as_ptr(),
                    1,
                    d as isize,
                    chunk.as_ptr(),
                    d as isize,
                    1,
                    0.0,
                    1.0,
                    false,
                    false,
                    false,
                    gemm_common::Parallelism::None,
                );
            }
            S::consume(s, &product[..rows * m], bias, first + c * BANK_CHUNK);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn top_k_keeps_the_largest_sorted() {
        // One query: the product is one key per bank row.
        let mut t = [TopK::new(3)];
        TopK::consume(&mut t, &[0.5, -1.0, 2.0, 0.7, 0.1, 3.0], &[], 10);
        assert_eq!(t[0].best, vec![0.7, 2.0, 3.0]);
        assert_eq!(t[0].rows, vec![13, 12, 15]);
        // Two queries, three bank rows (bank-major): query 0 sees 1, 1, 0 and query 1
        // sees 0, 2, 1, plus the bias 0, 0.5, 4.
        let mut t = [TopK::new(2), TopK::new(2)];
        TopK::consume(&mut t, &[1.0, 0.0, 1.0, 2.0, 0.0, 1.0], &[0.0, 0.5, 4.0], 0);
        assert_eq!(
            (t[0].best.clone(), t[0].rows.clone()),
            (vec![1.5, 4.0], vec![1, 2])
        );
        assert_eq!(
            (t[1].best.clone(), t[1].rows.clone()),
            (vec![2.5, 5.0], vec![1, 2])
        );
    }

    #[test]
    fn stream_equals_a_naive_product_over_many_chunks() {
        // 3 query chunks and 3 bank chunks (the last ones partial), bias on.
        let d = 5;
        let (n, m) = (2 * QUERY_CHUNK + 7, 2 * BANK_CHUNK + 33);
        let q: Vec<f32> = (0..n * d)
            .map(|i| ((i * 37 % 101) as f32 - 50.0) / 50.0)
            .collect();
        let b: Vec<f32> = (0..m * d)
            .map(|i| ((i * 53 % 97) as f32 - 48.0) / 48.0)
            .collect();
        let bias: Vec<f32> = (0..m).map(|j| (j % 7) as f32 * 0.01).collect();
        let mut sinks = vec![TopK::new(4); n];
        stream(&q, &b, &bias, d, &mut sinks);
        for (i, sink) in sinks.iter().enumerate() {
            let all: Vec<f32> = (0..m)
                .map(|j| (0..d).map(|p| q[i * d + p] * b[j * d + p]).sum::<f32>() + bias[j])
                .collect();
            let mut order: Vec<usize> = (0..m).collect();
            order.sort_by(|&a, &b| all[a].total_cmp(&all[b]));
            for ((got, row), want) in sink.best.iter().zip(&sink.rows).zip(&order[m - 4..]) {
                assert!(
                    (got - all[*want]).abs() < 1e-5,
                    "row {i}: {got} vs {}",
                    all[*want]
                );
                assert!(
                    (all[*row] - all[*want]).abs() < 1e-5,
                    "row {i}: bank row {row}"
                );
            }
        }
    }
}
