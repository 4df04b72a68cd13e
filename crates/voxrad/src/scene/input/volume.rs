//! Labelled volumes: dense grids of `u8` or `u16` labels, from NumPy `.npy` files or raw
//! files whose dimensions and element type the scene gives.
//!
//! * `.npy` (format versions 1 to 3): `descr` `|u1`, `<u1`, `>u1`, `<u2` or `>u2`,
//!   `fortran_order` either way, a 3-D `shape`. The array is indexed `[x, y, z]`: in C
//!   order z varies fastest in the file, in Fortran order x does.
//! * raw: `dims = [nx, ny, nz]` and `dtype` `u8`, `u16le` or `u16be`; x fastest, then y,
//!   then z (the usual order of medical and simulation dumps), no header.
//!
//! Label 0 is empty. The element count must match the bytes exactly, and the dimensions
//! are checked against [`MAX_CELLS`] before anything is allocated, so a lying header
//! costs nothing.

use crate::base::limits::MAX_CELLS;
use crate::{Error, Result};

/// Element type of a volume's labels.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Dtype {
    /// One byte a label.
    U8,
    /// Two bytes a label, little-endian.
    U16Le,
    /// Two bytes a label, big-endian.
    U16Be,
}

impl Dtype {
    /// The scene-file name (`u8`, `u16le`, `u16be`).
    pub fn from_name(name: &str) -> Option<Dtype> {
        match name {
            "u8" => Some(Dtype::U8),
            "u16le" => Some(Dtype::U16Le),
            "u16be" => Some(Dtype::U16Be),
            _ => None,
        }
    }

    fn size(self) -> usize {
        if self == Dtype::U8 { 1 } else { 2 }
    }
}

/// A label grid: `labels[(z * ny + y) * nx + x]`, 0 empty.
#[derive(Clone, Debug, PartialEq)]
pub struct Volume {
    /// Cells along x, y and z.
    pub dims: [u32; 3],
    /// The labels, x fastest, then y, then z; 0 is empty.
    pub labels: Vec<u16>,
}

fn bad(name: &str, msg: impl std::fmt::Display) -> Error {
    Error::input(format!("{name}: {msg}"))
}

/// Checks `dims` (each at least 1, product at most [`MAX_CELLS`]) and returns the cell count.
fn cells(dims: [u64; 3], name: &str) -> Result<usize> {
    if dims.contains(&0) {
        return Err(bad(name, format!("volume dimensions {dims:?} have a zero")));
    }
    let n = dims
        .iter()
        .try_fold(1u64, |acc, &d| acc.checked_mul(d))
        .filter(|&n| n <= MAX_CELLS)
        .ok_or_else(|| {
            bad(
                name,
                format!("volume dimensions {dims:?} exceed {MAX_CELLS} cells"),
            )
        })?;
    if dims.iter().any(|&d| d > u64::from(u32::MAX)) {
        return Err(bad(name, format!("volume dimensions {dims:?} too large")));
    }
    Ok(n as usize)
}

/// Reads a raw volume: `dims` cells of `dtype`, x fastest. `name` names it in messages.
pub fn parse_raw(bytes: &[u8], dims: [u64; 3], dtype: Dtype, name: &str) -> Result<Volume> {
    let n = cells(dims, name)?;
    decode(bytes, dims, n, dtype, false, name)
}

/// Decodes `n` elements; `c_order` means z fastest (an `[x, y, z]` array in C order).
fn decode(
    data: &[u8],
    dims: [u64; 3],
    n: usize,
    dtype: Dtype,
    c_order: bool,
    name: &str,
) -> Result<Volume> {
    let expected = n as u64 * dtype.size() as u64;
    if data.len() as u64 != expected {
        return Err(bad(
            name,
            format!(
                "{} data bytes, but dimensions {dims:?} of {} need {expected}",
                data.len(),
                match dtype {
                    Dtype::U8 => "u8",
                    Dtype::U16Le => "u16le",
                    Dtype::U16Be => "u16be",
                }
            ),
        ));
    }
    let value = |k: usize| -> u16 {
        match dtype {
            Dtype::U8 => u16::from(data[k]),
            Dtype::U16Le => u16::from_le_bytes([data[2 * k], data[2 * k + 1]]),
            Dtype::U16Be => u16::from_be_bytes([data[2 * k], data[2 * k + 1]]),
        }
    };
    let [nx, ny, nz] = dims.map(|d| d as usize);
    let labels = if c_order {
        let mut labels = vec![0u16; n];
        for x in 0..nx {
            for y in 0..ny {
                for z in 0..nz {
                    labels[(z * ny + y) * nx + x] = value((x * ny + y) * nz + z);
                }
            }
        }
        labels
    } else {
        (0..n).map(value).collect()
    };
    Ok(Volume {
        dims: dims.map(|d| d as u32),
        labels,
    })
}

/// Reads a `.npy` volume (see the module docs). `name` names it in messages.
pub fn parse_npy(bytes: &[u8], name: &str) -> Result<Volume> {
    if bytes.len() < 10 || &bytes[..6] != b"\x93NUMPY" {
        return Err(bad(name, "not a .npy file (no \\x93NUMPY magic)"));
    }
    let (len, start) = match bytes[6] {
        1 => (u16::from_le_bytes([bytes[8], bytes[9]]) as usize, 10usize),
        2 | 3 if bytes.len() >= 12 => (
            u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]) as usize,
            12,
        ),
        v => return Err(bad(name, format!("unsupported .npy format version {v}"))),
    };
    let header = bytes
        .get(start..start.saturating_add(len))
        .ok_or_else(|| bad(name, format!("truncated .npy header ({len} bytes claimed)")))?;
    let header = std::str::from_utf8(header)
        .map_err(|_| bad(name, ".npy header is not text"))?
        .trim();
    let descr = dict_value(header, "descr").ok_or_else(|| bad(name, ".npy header has no descr"))?;
    let dtype = match descr.trim_matches(|c| c == '\'' || c == '"') {
        "|u1" | "<u1" | ">u1" | "u1" => Dtype::U8,
        "<u2" => Dtype::U16Le,
        ">u2" => Dtype::U16Be,
        other => {
            return Err(bad(
                name,
                format!("unsupported .npy dtype {other:?} (expected uint8 or uint16 labels)"),
            ));
        }
    };
    let fortran = match dict_value(header, "fortran_order") {
        Some("True") => true,
        Some("False") => false,
        _ => return Err(bad(name, ".npy header has no fortran_order True/False")),
    };
    let shape = dict_value(header, "shape").ok_or_else(|| bad(name, ".npy header has no shape"))?;
    let inner = shape
        .strip_prefix('(')
        .and_then(|s| s.strip_suffix(')'))
        .ok_or_else(|| bad(name, format!(".npy shape {shape:?} is not a tuple")))?;
    let dims: Vec<u64> = inner
        .split(',')
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .map(|s| s.trim_end_matches('L').parse::<u64>())
        .collect::<std::result::Result<_, _>>()
        .map_err(|_| {
            bad(
                name,
                format!(".npy shape {shape:?} is not a tuple of sizes"),
            )
        })?;
    let dims: [u64; 3] = dims
        .try_into()
        .map_err(|d: Vec<u64>| bad(name, format!(".npy shape has {} axes, need 3", d.len())))?;
    let n = cells(dims, name)?;
    decode(&bytes[start + len..], dims, n, dtype, !fortran, name)
}

/// The text of `key`'s value in a Python dict literal `{'key': value, ...}`: a quoted
/// string, a tuple or a bare word.
fn dict_value<'a>(dict: &'a str, key: &str) -> Option<&'a str> {
    let at = dict
        .find(&format!("'{key}'"))
        .or_else(|| dict.find(&format!("\"{key}\"")))?;
    let rest = dict[at + key.len() + 2..]
        .trim_start()
        .strip_prefix(':')?
        .trim_start();
    let end = match rest.chars().next()? {
        '(' => rest.find(')')? + 1,
        q @ ('\'' | '"') => rest[1..].find(q)? + 2,
        _ => rest.find([',', '}']).unwrap_or(rest.len()),
    };
    Some(rest[..end].trim())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn npy(descr: &str, fortran: bool, shape: &str, data: &[u8]) -> Vec<u8> {
        let mut h = format!(
            "{{'descr': '{descr}', 'fortran_order': {}, 'shape': {shape}, }}",
            if fortran { "True" } else { "False" }
        );
        while (10 + h.len() + 1) % 64 != 0 {
            h.push(' ');
        }
        h.push('\n');
        let mut out = b"\x93NUMPY\x01\x00".to_vec();
        out.extend((h.len() as u16).to_le_bytes());
        out.extend(h.as_bytes());
        out.extend(data);
        out
    }

    #[test]
    fn npy_orders_and_endianness_agree() {
        // A 2 x 3 x 4 array with value x + 10 y + 100 z at [x, y, z].
        let v = |x: u16, y: u16, z: u16| x + 10 * y + 100 * z;
        let (mut c, mut f, mut be) = (Vec::new(), Vec::new(), Vec::new());
        for x in 0..2 {
            for y in 0..3 {
                for z in 0..4 {
                    c.extend(v(x, y, z).to_le_bytes());
                    be.extend(v(x, y, z).to_be_bytes());
                }
            }
        }
        for z in 0..4 {
            for y in 0..3 {
                for x in 0..2 {
                    f.extend(v(x, y, z).to_le_bytes());
                }
            }
        }
        let a = parse_npy(&npy("<u2", false, "(2, 3, 4)", &c), "c.npy").unwrap();
        let b = parse_npy(&npy("<u2", true, "(2, 3, 4)", &f), "f.npy").unwrap();
        let e = parse_npy(&npy(">u2", false, "(2, 3, 4)", &be), "be.npy").unwrap();
        assert_eq!(a, b);
        assert_eq!(a, e);
        assert_eq!(a.dims, [2, 3, 4]);
        assert_eq!(a.labels[(3 * 3 + 2) * 2 + 1], v(1, 2, 3));
        let raw = parse_raw(&f, [2, 3, 4], Dtype::U16Le, "f.raw").unwrap();
        assert_eq!(raw, a);
    }

    #[test]
    fn lying_sizes_are_refused_without_allocating() {
        // A shape of 2^60 cells with 8 bytes of data: refused on the count.
        let e = parse_npy(
            &npy("|u1", false, "(1073741824, 1073741824, 1)", &[0; 8]),
            "big.npy",
        )
        .unwrap_err();
        assert!(e.is_input() && e.to_string().contains("big.npy"), "{e}");
        let e = parse_npy(&npy("|u1", false, "(2, 2, 3)", &[0; 8]), "short.npy").unwrap_err();
        let msg = e.to_string();
        assert!(
            msg.contains("short.npy") && msg.contains('8') && msg.contains("12"),
            "{msg}"
        );
        let e = parse_raw(&[0; 10], [2, 2, 2], Dtype::U8, "vol.raw").unwrap_err();
        let msg = e.to_string();
        assert!(
            msg.contains("vol.raw: 10 data bytes") && msg.contains("need 8"),
            "{msg}"
        );
        let e = parse_raw(&[0; 4], [u64::MAX, 2, 2], Dtype::U16Be, "x.raw").unwrap_err();
        assert!(e.to_string().contains("exceed"), "{e}");
        for garbage in [
            &b""[..],
            b"\x93NUMPY",
            b"\x93NUMPY\x01\x00\xff\xff{",
            b"PK\x03\x04zip",
        ] {
            let e = parse_npy(garbage, "g.npy").unwrap_err();
            assert!(e.is_input() && e.to_string().starts_with("g.npy: "), "{e}");
        }
        let e = parse_npy(&npy("<f4", false, "(1, 1, 1)", &[0; 4]), "f.npy").unwrap_err();
        assert!(e.to_string().contains("dtype"), "{e}");
        let e = parse_npy(&npy("|u1", false, "(4, 2)", &[0; 8]), "2d.npy").unwrap_err();
        assert!(e.to_string().contains("2 axes"), "{e}");
    }
}
