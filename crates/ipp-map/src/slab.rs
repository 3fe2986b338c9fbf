//! Tile storage handed out in order of first observation from large zeroed chunks:
//! one allocation per `CHUNK` tiles instead of one per tile, and the records of
//! consecutively observed tiles sit side by side, so resident memory is dense.

/// Tiles per chunk.
const CHUNK: usize = 32;

/// Fixed-size zero-initialised records of `T`, addressed by slot number.
#[derive(Debug, Clone)]
pub(crate) struct Slab<T> {
    record: usize,
    len: usize,
    chunks: Vec<Box<[T]>>,
}

impl<T: Copy + Default> Slab<T> {
    pub fn new(record: usize) -> Self {
        Self {
            record,
            len: 0,
            chunks: Vec::new(),
        }
    }

    /// A new all-zero record. Chunks come from `vec![0; n]` (calloc): their pages are
    /// only made resident when written.
    pub fn push(&mut self) -> u32 {
        if self.len == self.chunks.len() * CHUNK {
            self.chunks
                .push(vec![T::default(); CHUNK * self.record].into_boxed_slice());
        }
        self.len += 1;
        (self.len - 1) as u32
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
        let slots: Vec<u32> = (0..CHUNK as u32 + 5).map(|_| s.push()).collect();
        for &i in &slots {
            assert_eq!(s.get(i), &[0, 0, 0]);
            s.get_mut(i).fill(i);
        }
        for &i in &slots {
            assert_eq!(s.get(i), &[i, i, i]);
        }
        assert_eq!(s.len(), CHUNK + 5);
        assert_eq!(s.bytes(), (CHUNK + 5) * 12);
    }
}
