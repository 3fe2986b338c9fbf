//! Software prefetch for the update kernel.
//!
//! After the rest of a mission step (segmentation, planning) the map's records are
//! no longer in any cache, and an update reads them tile row by tile row: short
//! runs (64 to 256 bytes per class plane) spread over many 4 KiB pages, which the
//! hardware prefetcher does not follow across page boundaries. Asking for the runs of
//! a row two rows ahead took the update with a 20 ms pause between images from
//! 3.6-3.8 to 2.5-2.7 ms (`map_bench paper 85 1 20`, three runs each, interleaved;
//! four and eight rows ahead were no better).
#![allow(
    unsafe_code,
    reason = "a prefetch hint is an intrinsic; it never reads or writes memory"
)]

/// Hints the CPU to start loading `data[start..start + len]` (clamped to `data`)
/// into the caches. Never changes results.
#[inline(always)]
pub(crate) fn prefetch<T>(data: &[T], start: usize, len: usize) {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::{_MM_HINT_T0, _mm_prefetch};
        let end = (start + len).min(data.len());
        if start >= end {
            return;
        }
        let line = (64 / size_of::<T>().max(1)).max(1);
        let fetch = |i: usize| {
            // SAFETY: `i < data.len()`, so the pointer is inside `data`; a prefetch
            // only hints the cache and never faults, reads into or writes memory.
            unsafe { _mm_prefetch::<_MM_HINT_T0>(data.as_ptr().add(i).cast()) }
        };
        (start..end).step_by(line).for_each(fetch);
        fetch(end - 1); // the last line when `start` is not line-aligned
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = (data, start, len);
}
