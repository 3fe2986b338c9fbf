//! Tile storage handed out in order of first observation from large zeroed chunks:
//! one allocation per `CHUNK` tiles instead of one per tile, and the records of
//! consecutively observed tiles sit side by side, so resident memory is dense.
//!
//! Fresh memory is the cost floor of an update over new ground: a 1:1 400 x 400 image
//! over all-new ground needs about 2700 new pages (11 MB of chunks), 3-5 ms of page
//! faults on the 2-core VM, more than the update's arithmetic. So the next [`SPARES`]
//! chunks are made resident (see the `memory` module) on one background thread, shared
//! by all maps of the process, while the mission goes on (segmentation, planning,
//! flight): an update that opens a chunk takes a resident one. The spares cost their
//! size in resident memory ahead of use (about 11 MB at paper scale, all slabs
//! together), and every page of a chunk is resident, also those of the parts of edge
//! tiles that no footprint covers.

use crate::MapError;
use crate::memory::Resident;
use bytemuck::Pod;
use std::collections::VecDeque;
use std::sync::OnceLock;
use std::sync::mpsc::{Receiver, sync_channel};

/// Tiles per chunk.
const CHUNK: usize = 32;
/// Chunks prepared ahead: a 1:1 400 x 400 image opens at most 8 x 8 = 64 new tiles.
const SPARES: usize = 2;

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
    chunks: Vec<Resident<T>>,
    /// Chunks being made resident on the prefault thread, oldest first.
    spares: VecDeque<Receiver<Resident<T>>>,
}

impl<T: Pod> Clone for Slab<T> {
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

impl<T: Pod + Send> Slab<T> {
    pub fn new(record: usize) -> Self {
        Self {
            record,
            len: 0,
            chunks: Vec::new(),
            spares: VecDeque::new(),
        }
    }

    /// Makes room for `additional` more records: opens chunks, each the oldest spare,
    /// waited for if the prefault thread is still mapping it (faulting fresh pages in
    /// the update instead, beside that thread, made back-to-back updates over new ground
    /// slower: 9.5 instead of 6.2 ms), or mapped here if none was prepared. Fails only
    /// when the OS refuses the memory; the records are then unchanged.
    pub fn reserve(&mut self, additional: usize) -> Result<(), MapError> {
        while self.chunks.len() * CHUNK < self.len + additional {
            let chunk = match self.spares.pop_front().and_then(|spare| spare.recv().ok()) {
                Some(chunk) => chunk,
                None => Resident::zeroed(CHUNK * self.record)?,
            };
            self.chunks.push(chunk);
        }
        Ok(())
    }

    /// A new all-zero record, in room made by [`Slab::reserve`] (panics without: a bug).
    pub fn push(&mut self) -> u32 {
        assert!(
            self.len < self.chunks.len() * CHUNK,
            "Slab::push without reserved room"
        );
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
            // A dropped slab drops the receiver; the chunk is then freed. A chunk the
            // OS refuses here is asked for again by `reserve`, which reports the error.
            pool.spawn(move || {
                if let Ok(chunk) = Resident::zeroed(n) {
                    drop(tx.send(chunk));
                }
            });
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

    /// Values per record.
    pub fn record(&self) -> usize {
        self.record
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
        s.reserve(CHUNK).unwrap();
        let mut slots: Vec<u32> = (0..CHUNK as u32).map(|_| s.push()).collect();
        s.replenish();
        assert_eq!(s.spares.len(), SPARES);
        s.reserve(5).unwrap();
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
        c.reserve(2 * CHUNK).unwrap();
        let slot = (0..2 * CHUNK).map(|_| c.push()).last().unwrap();
        assert_eq!(c.get(slot), &[0, 0, 0]);
    }

    #[test]
    fn records_mut_hands_out_the_asked_slots_in_order() {
        let mut s = Slab::<u32>::new(2);
        s.reserve(CHUNK * 2 + 3).unwrap();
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
}
