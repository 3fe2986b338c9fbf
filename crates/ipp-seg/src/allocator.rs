//! glibc's allocator as libtorch's allocation pattern wants it. A training step allocates
//! and frees the same few hundred activation and gradient buffers every time, many above
//! glibc's default mmap threshold, so each step maps them afresh and the kernel zero-fills
//! their pages again: page faults were 12-14 % of a demo training step's `perf` samples on an
//! AMD EPYC (Zen 5). Fixed thresholds keep the buffers in the heap (0.7 % after;
//! docs/PERFORMANCE.md). The `ipp` binary calls [`keep_freed_memory`] first thing;
//! libtorch's `malloc` calls reach glibc's heap, so no allocator needs to be linked in.
#![allow(
    unsafe_code,
    reason = "mallopt is a plain C call with integer arguments"
)]

/// Serve allocations below 32 MiB (the most glibc takes) from the heap and return freed
/// memory to the OS only above 1 GiB of free heap top, so a step's buffers are reused
/// instead of mapped again. Where the C library is not glibc nothing changes (false).
pub fn keep_freed_memory() -> bool {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    {
        const MMAP_THRESHOLD: libc::c_int = 32 << 20;
        const TRIM_THRESHOLD: libc::c_int = 1 << 30;
        // SAFETY: mallopt takes two integers and changes only allocator parameters, under
        // glibc's own lock.
        unsafe {
            libc::mallopt(libc::M_MMAP_THRESHOLD, MMAP_THRESHOLD) == 1
                && libc::mallopt(libc::M_TRIM_THRESHOLD, TRIM_THRESHOLD) == 1
        }
    }
    #[cfg(not(all(target_os = "linux", target_env = "gnu")))]
    {
        false
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn glibc_accepts_the_thresholds() {
        let applied = super::keep_freed_memory();
        assert_eq!(applied, cfg!(all(target_os = "linux", target_env = "gnu")));
    }
}
