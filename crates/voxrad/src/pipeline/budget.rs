//! The memory budget: a run too big for the machine is refused before it allocates, with
//! how much it needs and what to lower.

use crate::base::error::{Error, Result};
use crate::base::memory::physical_memory;

/// A memory limit and where it comes from, for the message.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct MemoryLimit {
    /// The most bytes a run may need.
    pub bytes: u64,
    /// The physical memory it is 80 % of, when it was not given.
    pub physical: Option<u64>,
}

impl MemoryLimit {
    /// `given` bytes, else 80 % of the physical memory; none where that is unknown (not
    /// Linux): refusing a run on a guessed size would be worse than not checking.
    pub fn new(given: Option<u64>) -> Option<MemoryLimit> {
        if let Some(bytes) = given {
            return Some(MemoryLimit {
                bytes,
                physical: None,
            });
        }
        let total = physical_memory()?;
        Some(MemoryLimit {
            bytes: total / 5 * 4,
            physical: Some(total),
        })
    }

    /// Refuse, as an input error (the user asked for too much), a run of `name` that
    /// needs `needed` bytes for `what` when that is over this limit.
    pub fn check(limit: Option<MemoryLimit>, name: &str, needed: u64, what: &str) -> Result<()> {
        let Some(limit) = limit.filter(|l| needed > l.bytes) else {
            return Ok(());
        };
        let of = match limit.physical {
            Some(total) => format!("80 % of the {} of physical memory", format_bytes(total)),
            None => "--max-memory".into(),
        };
        // Rounded up, so the suggested value is enough.
        let suggest = if needed > 16 << 30 {
            format!("{}G", needed.div_ceil(1 << 30))
        } else {
            format!("{}M", needed.div_ceil(1 << 20))
        };
        Err(Error::input(format!(
            "{name}: needs about {} of memory ({what}), more than the limit of {} ({of}); \
             lower --resolution, --directions or --threads, or raise the limit with --max-memory {suggest}",
            format_bytes(needed),
            format_bytes(limit.bytes),
        )))
    }
}

/// `1.5 GiB`, `12.0 MiB`, `512 B`.
pub fn format_bytes(bytes: u64) -> String {
    const UNITS: [&str; 4] = ["KiB", "MiB", "GiB", "TiB"];
    if bytes < 1024 {
        return format!("{bytes} B");
    }
    let mut value = bytes as f64 / 1024.0;
    let mut unit = 0;
    while value >= 1024.0 && unit + 1 < UNITS.len() {
        value /= 1024.0;
        unit += 1;
    }
    format!("{value:.1} {}", UNITS[unit])
}

/// Parse a size: bytes, or a number (decimals allowed) with K, M, G or T, each a power of
/// 1024, optionally followed by `B` or `iB` (`512M`, `8G`, `1.5GiB`, `4096`).
pub fn parse_size(text: &str) -> std::result::Result<u64, String> {
    let bad = || {
        format!(
            "cannot read {text:?} as a size: give bytes, or a number with K, M, G or T (e.g. 512M, 8G)"
        )
    };
    let t = text.trim();
    let lower = t.to_ascii_lowercase();
    let t = lower
        .strip_suffix("ib")
        .or_else(|| lower.strip_suffix('b'))
        .unwrap_or(&lower);
    let (number, shift) = match t.chars().last() {
        Some('k') => (&t[..t.len() - 1], 10),
        Some('m') => (&t[..t.len() - 1], 20),
        Some('g') => (&t[..t.len() - 1], 30),
        Some('t') => (&t[..t.len() - 1], 40),
        _ => (t, 0),
    };
    let number = number.trim();
    if number.is_empty() || !number.chars().all(|c| c.is_ascii_digit() || c == '.') {
        return Err(bad());
    }
    let value: f64 = number.parse().map_err(|_| bad())?;
    let bytes = value * (1u64 << shift) as f64;
    if !(bytes >= 1.0 && bytes < u64::MAX as f64) {
        return Err(format!(
            "{text:?}: must be at least 1 byte and below 16 EiB"
        ));
    }
    Ok(bytes as u64)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes() {
        assert_eq!(parse_size("4096"), Ok(4096));
        assert_eq!(parse_size("512M"), Ok(512 << 20));
        assert_eq!(parse_size("8G"), Ok(8 << 30));
        assert_eq!(parse_size("8g"), Ok(8 << 30));
        assert_eq!(parse_size("1.5GiB"), Ok(3 << 29));
        assert_eq!(parse_size("64kB"), Ok(64 << 10));
        assert_eq!(parse_size("2T"), Ok(2 << 40));
        for bad in [
            "",
            "M",
            "abc",
            "-1G",
            "1e3",
            "0",
            "0.5",
            "12Q",
            "1..5G",
            "99999999999T",
        ] {
            assert!(parse_size(bad).is_err(), "{bad:?} accepted");
        }
        assert_eq!(format_bytes(512), "512 B");
        assert_eq!(format_bytes(3 << 29), "1.5 GiB");
    }

    #[test]
    fn memory_refusal_says_what_and_how() {
        let limit = MemoryLimit {
            bytes: 1 << 20,
            physical: None,
        };
        assert!(MemoryLimit::check(Some(limit), "s", 1 << 20, "x").is_ok());
        assert!(MemoryLimit::check(None, "s", u64::MAX, "x").is_ok());
        let err = MemoryLimit::check(Some(limit), "s", 3 << 20, "10 voxels").unwrap_err();
        let text = err.to_string();
        for part in ["3.0 MiB", "10 voxels", "1.0 MiB", "--max-memory 3M"] {
            assert!(text.contains(part), "{part:?} not in {text}");
        }
        assert!(err.is_input());
    }
}
