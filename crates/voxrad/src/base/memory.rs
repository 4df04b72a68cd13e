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

/// Have the C allocator map each block of 1 MiB or more on its own, and give it back to
/// the system when it is freed. glibc's malloc otherwise raises that threshold to the
/// largest block freed so far (up to 32 MiB), so arrays of a few to 32 MiB, which every
/// bounce makes and frees, are carved from its heap, where the holes they leave stay
/// resident and count in the peak: 354 against 318 bytes a voxel at 10^6 voxels
/// (docs/performance.md, Memory). Front ends (the CLI, the Python module) call it once at
/// start-up; a no-op where the C library is not glibc.
pub fn return_large_blocks() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: sets one of malloc's tunables; no memory is touched.
    unsafe {
        libc::mallopt(libc::M_MMAP_THRESHOLD, 1 << 20);
    }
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
