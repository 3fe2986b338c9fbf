//! Measurement helpers shared by the benchmarks and tests: the median of a series of
//! timings and this process's resident memory as Linux reports it.

/// Median of `samples`: the middle value, or the mean of the two middle values for an
/// even count; `None` when empty. NaNs sort after every number (`f64::total_cmp`).
#[must_use]
pub fn median(samples: &[f64]) -> Option<f64> {
    let mut sorted = samples.to_vec();
    sorted.sort_by(f64::total_cmp);
    let n = sorted.len();
    match n {
        0 => None,
        _ if n % 2 == 1 => Some(sorted[n / 2]),
        _ => Some(0.5 * (sorted[n / 2 - 1] + sorted[n / 2])),
    }
}

/// Current resident set size of this process (`VmRSS`), where the OS reports it.
#[must_use]
pub fn rss_bytes() -> Option<u64> {
    status_bytes("VmRSS:")
}

/// Peak resident set size of this process (`VmHWM`), where the OS reports it.
#[must_use]
pub fn peak_rss_bytes() -> Option<u64> {
    status_bytes("VmHWM:")
}

/// Resets the peak ([`peak_rss_bytes`]) to the current RSS by writing `5` to
/// `/proc/self/clear_refs` (Linux >= 4.0), so that a later peak is that of the work in
/// between; false where the OS refuses (the peak then stays the process's so far).
pub fn reset_peak_rss() -> bool {
    std::fs::write("/proc/self/clear_refs", "5").is_ok()
}

/// A `kB` field of `/proc/self/status`, in bytes.
fn status_bytes(field: &str) -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with(field))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib * 1024)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn median_of_odd_even_and_empty_series() {
        assert_eq!(median(&[]), None);
        assert_eq!(median(&[4.0]), Some(4.0));
        assert_eq!(median(&[9.0, 1.0, 5.0]), Some(5.0));
        assert_eq!(median(&[9.0, 1.0, 5.0, 2.0]), Some(3.5));
        assert_eq!(median(&[2.0, f64::NAN, 1.0]), Some(2.0));
    }

    #[test]
    #[cfg(target_os = "linux")]
    fn rss_grows_with_touched_memory_and_peak_resets() {
        let before = rss_bytes().expect("Linux reports VmRSS");
        let block = vec![1u8; 64 << 20];
        let during = rss_bytes().unwrap();
        assert!(during >= before + (60 << 20), "{before} -> {during}");
        assert!(peak_rss_bytes().unwrap() >= during);
        drop(std::hint::black_box(block));
        if reset_peak_rss() {
            assert!(peak_rss_bytes().unwrap() < during);
        }
    }
}
