//! The exact path: every query against every bank vector, as a chunked matrix product
//! fused with a per-row reduction, so the `n_queries x n_bank` product never exists whole.
//!
//! Each rayon task owns a contiguous block of query rows and walks the whole bank in
//! chunks of [`BANK_CHUNK`] rows; per chunk it multiplies [`QUERY_CHUNK`] queries at a time
//! into one small buffer that stays in the core's L2 cache, and folds every row of it into
//! that query's sink (a streaming top-k, or a sum). The bank is thus read from memory once
//! per task, the product buffer never leaves the cache.
//!
//! Peak extra memory of one call: per rayon thread one product buffer of
//! `QUERY_CHUNK x BANK_CHUNK` f32 (512 KiB) plus gemm's packing buffers (under 1 MiB),
//! and per query its sink (`k` f32) and its prepared row (`d` f32): for the paper's 2,500 x
//! 128 queries and k = 20, about 1.5 MiB + 2 x 1.5 MiB on 2 threads, independent of the
//! bank size.

use multiversion::multiversion;
use rayon::prelude::*;

/// Query rows per matrix product.
pub(crate) const QUERY_CHUNK: usize = 128;
/// Bank rows per matrix product (and per pass over one task's queries).
pub(crate) const BANK_CHUNK: usize = 1024;

/// Folds one row of keys (one query against one bank chunk) into a query's state.
pub(crate) trait Sink: Send {
    /// `keys[j] + bias[j]` for every `j` (`bias` is empty when there is none), bank row
    /// `first + j`.
    fn consume(&mut self, keys: &[f32], bias: &[f32], first: usize);
}

/// The `k` largest keys seen so far and their bank rows, sorted ascending: `best[0]` is
/// the threshold a new key must beat, so almost every key costs one comparison.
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

    fn insert(&mut self, key: f32, row: usize) {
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

/// Lanes of one threshold test: a block of keys is looked at one by one only when its
/// largest key beats the threshold.
const LANES: usize = 16;

/// The largest `keys[j] + bias[j]` of a block of [`LANES`] (`bias` empty: none).
#[multiversion(targets("x86_64+avx512f+avx512vl", "x86_64+avx2+fma"))]
fn block_max(keys: &[f32], bias: &[f32]) -> f32 {
    let mut m = [f32::NEG_INFINITY; LANES];
    if bias.is_empty() {
        for block in keys.chunks_exact(LANES) {
            for (m, &k) in m.iter_mut().zip(block) {
                *m = if k > *m { k } else { *m };
            }
        }
    } else {
        for (block, bias) in keys.chunks_exact(LANES).zip(bias.chunks_exact(LANES)) {
            for ((m, &k), &b) in m.iter_mut().zip(block).zip(bias) {
                let v = k + b;
                *m = if v > *m { v } else { *m };
            }
        }
    }
    m.into_iter().fold(f32::NEG_INFINITY, f32::max)
}

impl Sink for TopK {
    fn consume(&mut self, keys: &[f32], bias: &[f32], first: usize) {
        // Blocks of 4 x LANES: one reduction per 64 keys keeps the test cheap.
        const BLOCK: usize = 4 * LANES;
        for (i, block) in keys.chunks(BLOCK).enumerate() {
            let bias = if bias.is_empty() {
                bias
            } else {
                &bias[i * BLOCK..i * BLOCK + block.len()]
            };
            let full = block.len() - block.len() % LANES;
            let max = block_max(
                &block[..full],
                if bias.is_empty() { bias } else { &bias[..full] },
            );
            let start = if max > self.best[0] { 0 } else { full };
            for (j, &k) in block.iter().enumerate().skip(start) {
                self.insert(
                    k + bias.get(j).copied().unwrap_or(0.0),
                    first + i * BLOCK + j,
                );
            }
        }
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
fn sqrt_sum(offset: f32, keys: &[f32], bias: &[f32]) -> f64 {
    // f32 lanes per chunk, accumulated in f64 across chunks: 625,000 terms stay exact enough.
    keys.iter()
        .zip(bias)
        .map(|(&k, &b)| (offset + k + b).max(0.0).sqrt())
        .sum::<f32>() as f64
}

impl Sink for SqrtSum {
    fn consume(&mut self, keys: &[f32], bias: &[f32], _first: usize) {
        self.sum += sqrt_sum(self.offset, keys, bias);
    }
}

/// The product `queries (n x d) . bank^T (d x m)` folded row by row into `sinks` (one per
/// query): `bias` (empty, or one value per bank row) is added to each product column.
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
    assert!(d > 0 && queries.len() == n * d && bank.len() % d == 0);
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
        .for_each(|(q, s)| stream_serial(q, bank, bias, d, s));
}

fn stream_serial<S: Sink>(queries: &[f32], bank: &[f32], bias: &[f32], d: usize, sinks: &mut [S]) {
    let mut product = vec![0.0_f32; QUERY_CHUNK * BANK_CHUNK];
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
            // SAFETY: the three matrices are in bounds: q is rows x d row-major (row stride
            // d), chunk is m x d row-major and read as its transpose d x m (row stride 1,
            // column stride d), product holds rows x m row-major (row stride m) within its
            // QUERY_CHUNK x BANK_CHUNK elements; nothing aliases.
            unsafe {
                gemm::gemm(
                    rows,
                    m,
                    d,
                    product.as_mut_ptr(),
                    1,
                    m as isize,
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
                    gemm::Parallelism::None,
                );
            }
            for (row, sink) in product.chunks_exact(m).zip(s.iter_mut()) {
                sink.consume(row, bias, c * BANK_CHUNK);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn top_k_keeps_the_largest_sorted() {
        let mut t = TopK::new(3);
        t.consume(&[0.5, -1.0, 2.0, 0.7, 0.1, 3.0], &[], 10);
        assert_eq!((t.best, t.rows), (vec![0.7, 2.0, 3.0], vec![13, 12, 15]));
        let mut t = TopK::new(2);
        t.consume(&[1.0, 1.0, 0.0], &[0.0, 0.5, 4.0], 0);
        assert_eq!((t.best, t.rows), (vec![1.5, 4.0], vec![1, 2]));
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
