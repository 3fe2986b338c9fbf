//! How much memory a decode or a dataset may take: checked before the work, so that
//! a too-large input fails with a sentence naming it instead of an allocator abort.

/// Bytes the OS says a new allocation can get without swapping (`MemAvailable` of
/// Linux's `/proc/meminfo`); `None` where the OS does not say.
#[must_use]
pub fn available_memory() -> Option<u64> {
    std::fs::read_to_string("/proc/meminfo")
        .ok()
        .and_then(|text| mem_available(&text))
}

fn mem_available(meminfo: &str) -> Option<u64> {
    meminfo.lines().find_map(|line| {
        let kib = line
            .strip_prefix("MemAvailable:")?
            .trim()
            .strip_suffix("kB")?;
        kib.trim().parse::<u64>().ok().map(|k| k * 1024)
    })
}

/// `bytes` as GiB with one decimal, for messages.
#[must_use]
pub fn gib(bytes: u64) -> String {
    format!("{:.1} GiB", bytes as f64 / f64::from(1u32 << 30))
}

/// Refuses to allocate `bytes` for `what` when they exceed the memory available now;
/// the error is the sentence to report.
pub fn check_fits_in_memory(what: &str, bytes: u64) -> Result<(), String> {
    match available_memory() {
        Some(free) if bytes > free => Err(format!(
            "{what} needs {} but this machine has {} of memory available",
            gib(bytes),
            gib(free)
        )),
        _ => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_mem_available() {
        let text = "MemTotal:       24576000 kB\nMemFree:  100 kB\nMemAvailable:   20480000 kB\n";
        assert_eq!(mem_available(text), Some(20_480_000 * 1024));
        assert_eq!(mem_available("MemTotal: 1 kB\n"), None);
        assert!(
            available_memory().is_some_and(|b| b > 0),
            "Linux reports it"
        );
        assert_eq!(gib(3 << 29), "1.5 GiB");
        let err = check_fits_in_memory("the test set", u64::MAX).unwrap_err();
        assert!(
            err.starts_with("the test set needs") && err.contains("available"),
            "{err}"
        );
        assert!(check_fits_in_memory("one byte", 1).is_ok());
    }
}
