//! What the operating system tells of memory: the process's peak, the machine's total.

/// Peak resident set size of this process in bytes (`VmHWM` in `/proc/self/status`), or 0
/// where that is unavailable (not Linux).
pub fn peak_rss_bytes() -> u64 {
    let Ok(status) = std::fs::read_to_string("/proc/self/status") else {
        return 0;
    };
    status
        .lines()
        .find_map(|line| line.strip_prefix("VmHWM:"))
        .and_then(|rest| rest.trim().strip_suffix("kB"))
        .and_then(|kb| kb.trim().parse::<u64>().ok())
        .map_or(0, |kb| kb * 1024)
}

/// The machine's physical memory in bytes (`MemTotal` in `/proc/meminfo`), or `None` where
/// that is unavailable (not Linux).
pub fn physical_memory() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let kb = text
        .lines()
        .find_map(|l| l.strip_prefix("MemTotal:"))?
        .trim()
        .strip_suffix("kB")?
        .trim()
        .parse::<u64>()
        .ok()?;
    kb.checked_mul(1024)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    #[cfg(target_os = "linux")]
    fn peak_rss_is_known_on_linux() {
        assert!(peak_rss_bytes() > 0);
    }

    #[test]
    #[cfg(target_os = "linux")]
    fn physical_memory_is_known_on_linux() {
        assert!(physical_memory().is_some_and(|m| m > peak_rss_bytes()));
    }
}
