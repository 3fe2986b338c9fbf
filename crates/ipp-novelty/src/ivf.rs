//! The inverted-file option: the unit bank rows grouped into lists by their nearest of
//! a set of spherical k-means centroids; a query is compared only with the rows of its
//! `probes` nearest lists. The queries of one image that probe a list are multiplied
//! with that list's rows as one block, through the exact path's GEMM and streaming top-k
//! ([`stream_serial`]), so the index runs at matrix-product speed instead of one graph
//! walk per query.
//!
//! Why it is written here and not taken from a crate: the HNSW graph (usearch, the
//! `approximate` option) searches query by query; at paper scale (625,000 vectors, the
//! 2,500 queries of one image, 2 cores) it reached recall@20 0.87 in 975 ms per image
//! and 0.73 in 556 ms (docs/PERFORMANCE.md), against the target of 0.95 in 100 ms. No
//! well-kept pure-Rust crate offers an inverted file with batched exact scoring of the
//! probed lists.

use crate::config::InvertedFileConfig;
use crate::exact::{TopK, stream, stream_serial};
use crate::found::Found;
use rayon::prelude::*;
use std::sync::atomic::{AtomicUsize, Ordering};

/// k-means passes over the training rows.
const KMEANS_ITERATIONS: usize = 10;
/// Training rows per list (evenly strided over the bank): faiss's range is 39-256.
const TRAINING_ROWS_PER_LIST: usize = 64;

/// The bank rows ordered list by list, with each list's centroid.
#[derive(Debug)]
pub(crate) struct InvertedFile {
    d: usize,
    /// Unit centroids of the non-empty lists, `lists x d`.
    centroids: Vec<f32>,
    /// The bank rows, list 0's first: `n x d`.
    rows: Vec<f32>,
    /// The bank row number of each ordered row.
    ids: Vec<usize>,
    /// List `l` holds ordered rows `offsets[l] .. offsets[l + 1]`.
    offsets: Vec<usize>,
    probes: AtomicUsize,
}

/// The nearest centroid (largest inner product) of each `d`-row.
fn nearest_centroid(rows: &[f32], centroids: &[f32], d: usize) -> Vec<usize> {
    let mut sinks = vec![TopK::new(1); rows.len() / d];
    stream(rows, centroids, &[], d, &mut sinks);
    // A finite row always beats the initial -inf key, so every sink holds a centroid.
    sinks.into_iter().map(|s| s.rows[0]).collect()
}

impl InvertedFile {
    /// Groups `rows` (`n x d`, unit or zero rows, `n > 0`) into lists: k-means on
    /// evenly strided training rows, started from evenly strided rows (deterministic),
    /// then every row assigned to its nearest centroid. Lists left empty are dropped.
    pub(crate) fn build(config: &InvertedFileConfig, rows: Vec<f32>, d: usize) -> Self {
        let n = rows.len() / d;
        let lists = config.lists_for(n);
        let strided = |count: usize| -> Vec<f32> {
            (0..count)
                .flat_map(|i| &rows[i * n / count * d..][..d])
                .copied()
                .collect()
        };
        let mut centroids = strided(lists);
        let training = strided((TRAINING_ROWS_PER_LIST * lists).min(n));
        for _ in 0..KMEANS_ITERATIONS {
            let assigned = nearest_centroid(&training, &centroids, d);
            let mut sums = vec![0.0_f64; lists * d];
            for (row, &l) in training.chunks_exact(d).zip(&assigned) {
                for (s, &v) in sums[l * d..][..d].iter_mut().zip(row) {
                    *s += f64::from(v);
                }
            }
            for (centroid, sum) in centroids.chunks_exact_mut(d).zip(sums.chunks_exact(d)) {
                let norm = sum.iter().map(|v| v * v).sum::<f64>().sqrt();
                // An empty (or cancelling) cluster keeps its centroid.
                if norm > 0.0 {
                    for (c, s) in centroid.iter_mut().zip(sum) {
                        *c = (s / norm) as f32;
                    }
                }
            }
        }
        let assigned = nearest_centroid(&rows, &centroids, d);
        let mut counts = vec![0_usize; lists];
        assigned.iter().for_each(|&l| counts[l] += 1);
        // Renumber the non-empty lists 0.. in order; a counting sort by list.
        let kept: Vec<usize> = (0..lists).filter(|&l| counts[l] > 0).collect();
        let mut number = vec![usize::MAX; lists];
        let mut offsets = vec![0_usize; kept.len() + 1];
        for (new, &old) in kept.iter().enumerate() {
            number[old] = new;
            offsets[new + 1] = offsets[new] + counts[old];
        }
        let mut next = offsets.clone();
        let mut ids = vec![0_usize; n];
        for (row, &l) in assigned.iter().enumerate() {
            let slot = &mut next[number[l]];
            ids[*slot] = row;
            *slot += 1;
        }
        let ordered: Vec<f32> = ids
            .iter()
            .flat_map(|&row| &rows[row * d..][..d])
            .copied()
            .collect();
        let centroids = kept
            .iter()
            .flat_map(|&l| &centroids[l * d..][..d])
            .copied()
            .collect();
        Self {
            d,
            centroids,
            rows: ordered,
            ids,
            offsets,
            probes: AtomicUsize::new(config.probes),
        }
    }

    /// Number of (non-empty) lists.
    pub(crate) fn lists(&self) -> usize {
        self.offsets.len() - 1
    }

    /// Lists searched per query from now on (at least 1, at most all).
    pub(crate) fn set_probes(&self, probes: usize) {
        self.probes.store(probes, Ordering::Relaxed);
    }

    fn probes(&self) -> usize {
        self.probes.load(Ordering::Relaxed).clamp(1, self.lists())
    }

    pub(crate) fn memory_bytes(&self) -> usize {
        (self.centroids.len() + self.rows.len()) * size_of::<f32>()
            + (self.ids.len() + self.offsets.len()) * size_of::<usize>()
    }

    /// The (up to) `k` largest inner products of each prepared query row (`n x d`) with
    /// the rows of its probed lists, largest first, as bank row numbers.
    ///
    /// Each thread takes a share of the lists (balanced by their work, rows times probing
    /// queries) and keeps a top-k per query; the shares' top-k are merged at the end. A
    /// list is thus read from memory once per search. The queries of an image probe
    /// nearly every list, so with each thread walking all lists for its own block of
    /// queries instead, the bank was streamed once per thread: at paper scale (2
    /// threads, 16 probes) 115-129 ms per image against 92 ms this way.
    pub(crate) fn search(&self, queries: &[f32], k: usize) -> Vec<Found> {
        let d = self.d;
        let n = queries.len() / d;
        let mut probed = vec![TopK::new(self.probes()); n];
        stream(queries, &self.centroids, &[], d, &mut probed);
        let mut members: Vec<Vec<usize>> = vec![Vec::new(); self.lists()];
        for (i, p) in probed.iter().enumerate() {
            for &l in p.rows.iter().filter(|&&l| l != usize::MAX) {
                members[l].push(i);
            }
        }
        let shares = self.shares(&members, rayon::current_num_threads().max(1));
        let mut found: Vec<Vec<TopK>> = shares
            .into_par_iter()
            .map(|lists| self.search_lists(queries, k, lists, &members))
            .collect();
        let mut sinks = found.pop().unwrap_or_else(|| vec![TopK::new(k); n]);
        for share in found {
            for (sink, other) in sinks.iter_mut().zip(share) {
                for (&key, &row) in other.best.iter().zip(&other.rows) {
                    if row != usize::MAX {
                        sink.insert(key, row);
                    }
                }
            }
        }
        sinks
            .into_iter()
            .map(|s| s.into_found(|row| self.ids[row]))
            .collect()
    }

    /// `tasks` contiguous ranges of lists of about equal work (rows x probing queries).
    fn shares(&self, members: &[Vec<usize>], tasks: usize) -> Vec<std::ops::Range<usize>> {
        let work = |l: usize| (self.offsets[l + 1] - self.offsets[l]) * members[l].len();
        let total: usize = (0..members.len()).map(work).sum();
        let mut shares = Vec::with_capacity(tasks);
        let (mut start, mut done) = (0, 0);
        for l in 0..members.len() {
            done += work(l);
            if done * tasks >= total * (shares.len() + 1) && shares.len() + 1 < tasks {
                shares.push(start..l + 1);
                start = l + 1;
            }
        }
        shares.push(start..members.len());
        shares
    }

    /// The top-k of every query over the lists `lists` (queries probing none of them keep
    /// an empty top-k): the queries probing a list are gathered and multiplied with its
    /// rows at once.
    fn search_lists(
        &self,
        queries: &[f32],
        k: usize,
        lists: std::ops::Range<usize>,
        members: &[Vec<usize>],
    ) -> Vec<TopK> {
        let d = self.d;
        let mut sinks = vec![TopK::new(k); queries.len() / d];
        let (mut block, mut local, mut product) = (Vec::new(), Vec::new(), Vec::new());
        for l in lists {
            let members = &members[l];
            if members.is_empty() {
                continue;
            }
            block.clear();
            local.clear();
            for &i in members {
                block.extend_from_slice(&queries[i * d..][..d]);
                local.push(std::mem::replace(&mut sinks[i], TopK::taken()));
            }
            let (start, end) = (self.offsets[l], self.offsets[l + 1]);
            stream_serial(
                &block,
                &self.rows[start * d..end * d],
                &[],
                d,
                &mut local,
                start,
                &mut product,
            );
            for (&i, sink) in members.iter().zip(local.drain(..)) {
                sinks[i] = sink;
            }
        }
        sinks
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Unit rows around `centres` well-separated directions (axis pairs), 3 per centre.
    fn clustered(centres: usize, d: usize) -> Vec<f32> {
        let mut rows = Vec::new();
        for c in 0..centres {
            for j in 0..3 {
                let mut row = vec![0.0_f32; d];
                row[c] = 1.0;
                row[(c + 1 + j) % d] = 0.1 * (j + 1) as f32;
                let norm = row.iter().map(|v| v * v).sum::<f32>().sqrt();
                rows.extend(row.iter().map(|v| v / norm));
            }
        }
        rows
    }

    /// The index of `clustered(4, 8)` in 4 lists, one probed.
    fn four_lists() -> InvertedFile {
        let config = InvertedFileConfig {
            lists: 4,
            probes: 1,
        };
        InvertedFile::build(&config, clustered(4, 8), 8)
    }

    #[test]
    fn lists_partition_the_bank_and_a_full_probe_is_exact() {
        let d = 8;
        let rows = clustered(4, d);
        let n = rows.len() / d;
        let index = four_lists();
        // Every bank row is in exactly one list, stored as it was.
        let mut ids = index.ids.clone();
        ids.sort_unstable();
        assert_eq!(ids, (0..n).collect::<Vec<_>>());
        for (pos, &row) in index.ids.iter().enumerate() {
            assert_eq!(index.rows[pos * d..][..d], rows[row * d..][..d]);
        }
        assert_eq!(*index.offsets.last().unwrap(), n);
        // The four separated groups become the four lists: one probe finds a query's
        // whole group, its two nearest being the other rows of its group.
        assert_eq!(index.lists(), 4);
        let query = &rows[3 * d..4 * d]; // group 1's first row
        let found = index.search(query, 3);
        let mut got = found[0].rows.clone();
        got.sort_unstable();
        assert_eq!(got, vec![3, 4, 5]);
        assert!((found[0].keys[0] - 1.0).abs() < 1e-5, "{:?}", found[0].keys);
        // Probing every list is the exact search: the k largest over the whole bank.
        index.set_probes(usize::MAX);
        let queries = clustered(4, d);
        for (i, f) in index.search(&queries, 5).iter().enumerate() {
            let q = &queries[i * d..][..d];
            let mut keys: Vec<f32> = rows
                .chunks_exact(d)
                .map(|b| b.iter().zip(q).map(|(a, b)| a * b).sum())
                .collect();
            keys.sort_by(|a, b| b.total_cmp(a));
            for (got, want) in f.keys.iter().zip(&keys[..5]) {
                assert!((got - want).abs() < 1e-5, "query {i}: {got} vs {want}");
            }
            assert_eq!(f.rows.len(), 5);
        }
    }

    #[test]
    fn the_threads_shares_cover_every_list_once() {
        let index = four_lists();
        // Lists 0 and 3 probed by no query: no work, still covered.
        let members = vec![vec![], vec![0, 1, 2], vec![3], vec![]];
        for tasks in 1..=6 {
            let shares = index.shares(&members, tasks);
            assert!(shares.len() <= tasks, "{tasks}: {shares:?}");
            let covered: Vec<usize> = shares.into_iter().flatten().collect();
            assert_eq!(covered, vec![0, 1, 2, 3], "{tasks} tasks");
        }
    }

    #[test]
    fn fewer_rows_than_k_in_the_probed_lists_return_what_there_is() {
        let index = four_lists();
        let found = index.search(&clustered(1, 8)[..8], 10);
        assert_eq!(found[0].rows.len(), 3, "one list of 3 rows probed");
        assert!(found[0].keys.windows(2).all(|w| w[0] >= w[1]));
    }
}
