//! Tile storage handed out in order of first observation from large zeroed chunks:
//! one allocation per `CHUNK` tiles instead of one per tile, and the records of
//! consecutively observed tiles sit side by side, so resident memory is dense.
//!
//! Fresh memory is the cost floor of an update over new ground: the first write to
//! each 4 KiB page faults, 1.0-2.3 us per page on the 2-core VM, and a 1:1 400 x 400
//! image over all-new ground needs about 2300 new pages (9.3 MB: the 70 m sweep of
//! `map_bench` peaks at 792 MiB after 85 images), 3-5 ms of faults, more than the
//! update's arithmetic. So the next [`SPARES`] chunks are allocated and their pages
//! touched on one background thread (shared by all maps of the process) while the
//! mission goes on (segmentation, planning, flight): an update that opens a chunk
//! takes a resident one. No unsafe code is needed (a calloc'd vector written once
//! per page). The spares cost their size in resident memory ahead of use (about
//! 10 MB at paper scale, all slabs together).

use std::collections::VecDeque;
use std::sync::OnceLock;
use std::sync::mpsc::{Receiver, sync_channel};

/// Tiles per chunk.
const CHUNK: usize = 32;
/// Chunks prepared ahead: a 1:1 400 x 400 image opens at most 8 x 8 = 64 new tiles.
const SPARES: usize = 2;
/// Bytes per page written to make a spare chunk resident.
const PAGE: usize = 4096;

/// The one thread that makes spare chunks resident, in order. One thread, not one
/// per chunk: an update over new ground asks for 12 chunks, and 12 thread spawns
/// cost about 0.2 ms; the faults are no faster on 12 threads of a 2-core machine.
/// `None` if the thread could not be started (spares are then simply not prepared).
fn prefault_pool() -> Option<&'static rayon::ThreadPool> {
    static POOL: OnceLock<Option<rayon::ThreadPool>> = OnceLock::new();
    POOL.get_or_init(|| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .thread_name(|_| "ipp-map-prefault".into())
            .build()
            .ok()
    })
    .as_ref()
}

/// Fixed-size zero-initialised records of `T`, addressed by slot number.
#[derive(Debug)]
pub(crate) struct Slab<T> {
    record: usize,
    len: usize,
    chunks: Vec<Box<[T]>>,
    /// Chunks being made resident on the prefault thread, oldest first.
    spares: VecDeque<Receiver<Box<[T]>>>,
}

impl<T: Clone> Clone for Slab<T> {
    /// Clones the records, not the spares: the clone prepares its own on its next
    /// [`Slab::replenish`].
    fn clone(&self) -> Self {
        Self {
            record: self.record,
            len: self.len,
            chunks: self.chunks.clone(),
            spares: VecDeque::new(),
        }
    }
}

impl<T: Copy + Default + Send + 'static> Slab<T> {
    pub fn new(record: usize) -> Self {
        Self {
            record,
            len: 0,
            chunks: Vec::new(),
            spares: VecDeque::new(),
        }
    }

    /// A zeroed chunk from `vec![0; n]` (calloc): pages become resident when written.
    fn fresh(n: usize) -> Box<[T]> {
        vec![T::default(); n].into_boxed_slice()
    }

    /// A zeroed chunk with every page resident. `black_box` hides that the memory is
    /// already zero, so the stores are not optimised away.
    fn resident(n: usize) -> Box<[T]> {
        let mut chunk = std::hint::black_box(Self::fresh(n));
        let step = (PAGE / size_of::<T>().max(1)).max(1);
        for i in (0..n).step_by(step) {
            chunk[i] = T::default();
        }
        chunk
    }

    /// A new all-zero record. Opening a chunk takes the oldest spare, waiting for it
    /// if the prefault thread is still writing it (faulting the pages in the update
    /// instead, beside that thread, made back-to-back updates over new ground slower:
    /// 9.5 instead of 6.2 ms), or a fresh chunk if none was prepared.
    pub fn push(&mut self) -> u32 {
        if self.len == self.chunks.len() * CHUNK {
            let chunk = self
                .spares
                .pop_front()
                .and_then(|spare| spare.recv().ok())
                .unwrap_or_else(|| Self::fresh(CHUNK * self.record));
            self.chunks.push(chunk);
        }
        self.len += 1;
        (self.len - 1) as u32
    }

    /// Starts preparing spare chunks until [`SPARES`] are on their way. Called after
    /// an update has done its work, so that the page faults run beside the rest of
    /// the mission step instead of competing with the update for the cores (during
    /// the update they made it 2-3 ms slower over new ground).
    pub fn replenish(&mut self) {
        if self.chunks.is_empty() {
            return; // a map that was never observed needs no spares
        }
        // Without the thread, chunks are simply made resident by the update.
        let Some(pool) = prefault_pool() else { return };
        let n = CHUNK * self.record;
        while self.spares.len() < SPARES {
            let (tx, rx) = sync_channel(1);
            // A dropped slab drops the receiver; the chunk is then freed.
            pool.spawn(move || drop(tx.send(Self::resident(n))));
            self.spares.push_back(rx);
        }
    }

    #[inline]
    pub fn get(&self, slot: u32) -> &[T] {
        let (c, i) = (slot as usize / CHUNK, slot as usize % CHUNK);
        &self.chunks[c][i * self.record..(i + 1) * self.record]
    }

    #[inline]
    pub fn get_mut(&mut self, slot: u32) -> &mut [T] {
        let (c, i) = (slot as usize / CHUNK, slot as usize % CHUNK);
        &mut self.chunks[c][i * self.record..(i + 1) * self.record]
    }

    /// Mutable records of distinct `slots`, in their order, so that disjoint tiles can be
    /// updated on several threads. Panics on a repeated or unassigned slot (a bug).
    pub fn records_mut(&mut self, slots: &[u32]) -> Vec<&mut [T]> {
        let mut order: Vec<usize> = (0..slots.len()).collect();
        order.sort_unstable_by_key(|&i| slots[i]);
        let mut out: Vec<Option<&mut [T]>> = slots.iter().map(|_| None).collect();
        let mut wanted = order.iter().peekable();
        for (c, chunk) in self.chunks.iter_mut().enumerate() {
            let first = (c * CHUNK) as u32;
            if wanted
                .peek()
                .is_none_or(|&&i| slots[i] >= first + CHUNK as u32)
            {
                continue;
            }
            for (i, record) in chunk.chunks_mut(self.record).enumerate() {
                if let Some(&&w) = wanted.peek()
                    && slots[w] == first + i as u32
                {
                    out[w] = Some(record);
                    wanted.next();
                }
            }
        }
        out.into_iter()
            .map(|r| r.expect("distinct slots handed out by push"))
            .collect()
    }

    pub fn len(&self) -> usize {
        self.len
    }

    /// Bytes of the records handed out.
    pub fn bytes(&self) -> usize {
        self.len * self.record * size_of::<T>()
    }
}

/// Marks a tile without a record.
pub(crate) const NO_SLOT: u32 = u32::MAX;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn records_are_zero_disjoint_and_span_chunks() {
        let mut s = Slab::<u32>::new(3);
        s.replenish();
        assert!(s.spares.is_empty(), "no spares before the first chunk");
        let mut slots: Vec<u32> = (0..CHUNK as u32).map(|_| s.push()).collect();
        s.replenish();
        assert_eq!(s.spares.len(), SPARES);
        slots.extend((0..5).map(|_| s.push()));
        assert_eq!(s.spares.len(), SPARES - 1, "the second chunk is a spare");
        for &i in &slots {
            assert_eq!(s.get(i), &[0, 0, 0]);
            s.get_mut(i).fill(i);
        }
        for &i in &slots {
            assert_eq!(s.get(i), &[i, i, i]);
        }
        assert_eq!(s.len(), CHUNK + 5);
        assert_eq!(s.bytes(), (CHUNK + 5) * 12);
        // The clone has no spares and keeps the data.
        let mut c = s.clone();
        assert_eq!(c.get(CHUNK as u32 + 1), &[CHUNK as u32 + 1; 3]);
        let slot = (0..2 * CHUNK).map(|_| c.push()).last().unwrap();
        assert_eq!(c.get(slot), &[0, 0, 0]);
    }

    #[test]
    fn records_mut_hands_out_the_asked_slots_in_order() {
        let mut s = Slab::<u32>::new(2);
        for i in 0..CHUNK as u32 * 2 + 3 {
            let slot = s.push();
            s.get_mut(slot).fill(i);
        }
        let asked = [CHUNK as u32 + 2, 1, 2 * CHUNK as u32 + 1, 0];
        let records = s.records_mut(&asked);
        for (r, &slot) in records.iter().zip(&asked) {
            assert_eq!(**r, [slot, slot]);
        }
        assert!(s.records_mut(&[]).is_empty());
    }

    #[test]
    fn resident_chunks_are_zero() {
        let chunk = Slab::<f64>::resident(3 * PAGE + 7);
        assert_eq!(chunk.len(), 3 * PAGE + 7);
        assert!(chunk.iter().all(|&v| v == 0.0));
    }
}
