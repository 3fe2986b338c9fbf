//! Zeroed memory with every page resident, for the map's tile records and dense tables.
//!
//! The first write to a fresh 4 KiB page faults, 1-2 us per page on the 2-core VM, and an
//! update over all-new ground needs about 2700 fresh pages: more time than its arithmetic.
//! So the map decides when pages are faulted in: spare chunks on the prefault thread (see
//! the `slab` module), the dense band tables at init. A chunk is its own anonymous mapping
//! created with `MAP_POPULATE` ([`Resident`], memmap2, no unsafe code): the kernel faults
//! its pages in one call, about 30 % cheaper per page than one write per page (C loop over
//! 12 MB mappings, six interleaved runs each: 0.62-0.92 against 1.08-1.50 us per page), and
//! its memory goes back to the OS when the map is dropped instead of staying in the heap.
//! Where `MAP_POPULATE` does not exist (not Linux), its pages fault on first write as usual.
//! The band tables are plain vectors written once per page ([`resident_vec`]), because
//! queries read them through plain slices faster.

use crate::MapError;
use bytemuck::Pod;
use memmap2::{MmapMut, MmapOptions};
use std::alloc::Layout;
use std::marker::PhantomData;
use std::ops::{Deref, DerefMut};

/// `len` zeroed values of `T`, every page resident from creation.
pub(crate) struct Resident<T> {
    map: MmapMut,
    elem: PhantomData<T>,
}

impl<T: Pod> Resident<T> {
    /// Maps and faults in `len` zeroed values; fails only when the OS refuses the memory.
    pub fn zeroed(len: usize) -> Result<Self, MapError> {
        let refused = |cause| MapError::OutOfMemory {
            values: len,
            value_bytes: size_of::<T>(),
            cause,
        };
        let bytes = Layout::array::<T>(len)
            .map_err(|_| refused(std::io::ErrorKind::OutOfMemory.into()))?
            .size();
        let map = MmapOptions::new()
            .len(bytes)
            .populate()
            .map_anon()
            .map_err(refused)?;
        Ok(Self {
            map,
            elem: PhantomData,
        })
    }
}

/// `len` zeroed values in a `Vec`, every page written once. For the band tables, read
/// about 50 times per footprint query: read through a [`Resident`] instead, a query took
/// 131-133 instead of 111-112 ns (`map_bench paper 85 30`, fast runs of five each).
pub(crate) fn resident_vec<T: Pod>(len: usize) -> Vec<T> {
    // `black_box`: stores of zero into calloc'd memory could be optimised away.
    let mut v = std::hint::black_box(vec![T::zeroed(); len]);
    let step = (4096 / size_of::<T>().max(1)).max(1);
    for i in (0..len).step_by(step) {
        v[i] = T::zeroed();
    }
    v
}

impl<T: Pod> Deref for Resident<T> {
    type Target = [T];

    #[inline]
    fn deref(&self) -> &[T] {
        // The mapping is page-aligned and exactly `len * size_of::<T>()` bytes long.
        bytemuck::cast_slice(&self.map)
    }
}

impl<T: Pod> DerefMut for Resident<T> {
    #[inline]
    fn deref_mut(&mut self) -> &mut [T] {
        bytemuck::cast_slice_mut(&mut self.map)
    }
}

impl<T: Pod> Clone for Resident<T> {
    /// Like `Vec::clone`, aborts when the memory cannot be had.
    fn clone(&self) -> Self {
        let mut copy = Self::zeroed(self.len())
            .unwrap_or_else(|_| std::alloc::handle_alloc_error(Layout::for_value::<[T]>(self)));
        copy.copy_from_slice(self);
        copy
    }
}

impl<T> std::fmt::Debug for Resident<T> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Resident")
            .field("bytes", &self.map.len())
            .finish()
    }
}

#[cfg(test)]
mod tests {
    use super::Resident;

    #[test]
    fn zeroed_writable_and_cloned_by_value() {
        for len in [0, 1, 3 * 4096 + 7] {
            let mut m = Resident::<f64>::zeroed(len).unwrap();
            assert_eq!(m.len(), len);
            assert!(m.iter().all(|&v| v == 0.0));
            m.iter_mut().enumerate().for_each(|(i, v)| *v = i as f64);
            let c = m.clone();
            m.iter_mut().for_each(|v| *v = -1.0);
            assert!(c.iter().enumerate().all(|(i, &v)| v == i as f64));
        }
        let u = Resident::<u16>::zeroed(5).unwrap();
        assert_eq!(&*u, &[0; 5]);
    }

    #[test]
    fn refused_memory_is_an_error() {
        let err = Resident::<u64>::zeroed(usize::MAX / 4).unwrap_err();
        assert!(err.to_string().contains("memory"), "{err}");
    }
}
