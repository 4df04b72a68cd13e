//! Python values in: numbers, vectors and colours, and NumPy arrays of any array-like,
//! each checked for its dtype and shape with a message naming the argument.
//!
//! Wrong types are `TypeError`s (a float array of face indices, a string for a vector), as
//! NumPy and Python raise them; wrong shapes and values are `ValueError`s.

use glam::DVec3;
use numpy::{Element, PyArrayDyn, PyArrayMethods};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// Three numbers, as a tuple, list or array of three.
pub(crate) fn triple(value: &Bound<'_, PyAny>, name: &str) -> PyResult<[f64; 3]> {
    let rows = float_rows::<3>(value, name, Some(&[3]))?;
    Ok(rows[0])
}

/// A point or vector: three numbers.
pub(crate) fn vec3(value: &Bound<'_, PyAny>, name: &str) -> PyResult<DVec3> {
    triple(value, name).map(DVec3::from_array)
}

/// A colour: one number (grey) or three.
pub(crate) fn rgb(value: &Bound<'_, PyAny>, name: &str) -> PyResult<[f64; 3]> {
    if let Ok(x) = value.extract::<f64>() {
        return Ok([x; 3]);
    }
    triple(value, name)
}

/// A count in `lo..=hi`, with the CLI's message (`--resolution: must be between 1 and
/// 4096, got 0`): Python integers may be negative or huge, which `u32` arguments would
/// turn into an `OverflowError`.
pub(crate) fn count(value: Option<i64>, flag: &str, lo: u32, hi: u32) -> PyResult<Option<u32>> {
    match value {
        None => Ok(None),
        Some(v) if (i64::from(lo)..=i64::from(hi)).contains(&v) => Ok(Some(v as u32)),
        Some(v) => Err(PyValueError::new_err(format!(
            "--{flag}: must be between {lo} and {hi}, got {v}"
        ))),
    }
}

/// `value` as a NumPy array (any array-like), with its dtype's kind (`f`, `i`, `u`, `b`,
/// ...), its dtype's name and its shape.
fn array<'py>(
    value: &Bound<'py, PyAny>,
    name: &str,
) -> PyResult<(Bound<'py, PyAny>, char, String, Vec<usize>)> {
    let numpy = value.py().import("numpy")?;
    let array = numpy
        .call_method1("asarray", (value,))
        .map_err(|e| PyValueError::new_err(format!("{name}: cannot be read as an array: {e}")))?;
    let dtype = array.getattr("dtype")?;
    let kind: String = dtype.getattr("kind")?.extract()?;
    let dtype_name = dtype.str()?.to_string();
    let shape: Vec<usize> = array.getattr("shape")?.extract()?;
    Ok((array, kind.chars().next().unwrap_or('?'), dtype_name, shape))
}

/// `array` as contiguous elements of type `T` (named `dtype` for NumPy), in C order.
fn elements<T: Element + Copy>(array: &Bound<'_, PyAny>, dtype: &str) -> PyResult<Vec<T>> {
    let numpy = array.py().import("numpy")?;
    let kwargs = PyDict::new(array.py());
    kwargs.set_item("dtype", dtype)?;
    let contiguous = numpy.call_method("ascontiguousarray", (array,), Some(&kwargs))?;
    let typed = contiguous.cast_into::<PyArrayDyn<T>>()?;
    let values = typed.readonly().as_slice()?.to_vec();
    Ok(values)
}

/// The shape check shared by the readers: `expected` with `None` for any length.
fn check_shape(name: &str, shape: &[usize], expected: &[Option<usize>]) -> PyResult<()> {
    let fits = shape.len() == expected.len()
        && shape
            .iter()
            .zip(expected)
            .all(|(&d, e)| e.is_none_or(|e| e == d));
    if fits {
        return Ok(());
    }
    let want: Vec<String> = expected
        .iter()
        .map(|e| e.map_or("n".to_string(), |d| d.to_string()))
        .collect();
    Err(PyValueError::new_err(format!(
        "{name}: must have shape ({}), got {shape:?}",
        want.join(", ")
    )))
}

/// Rows of `N` real numbers: an (n, N) array of floats or integers (or exactly `shape`
/// when given, for one vector), finite.
pub(crate) fn float_rows<const N: usize>(
    value: &Bound<'_, PyAny>,
    name: &str,
    shape: Option<&[usize]>,
) -> PyResult<Vec<[f64; N]>> {
    let (array, kind, dtype, got) = array(value, name)?;
    if !matches!(kind, 'f' | 'i' | 'u') {
        return Err(PyTypeError::new_err(format!(
            "{name}: must be real numbers, got an array of {dtype}"
        )));
    }
    match shape {
        Some(s) if got != s => {
            return Err(PyValueError::new_err(format!(
                "{name}: must have shape {s:?}, got {got:?}"
            )));
        }
        Some(_) => {}
        None => check_shape(name, &got, &[None, Some(N)])?,
    }
    let values: Vec<f64> = elements(&array, "float64")?;
    let rows: Vec<[f64; N]> = values
        .chunks_exact(N)
        .map(|c| std::array::from_fn(|k| c[k]))
        .collect();
    if let Some(i) = rows.iter().position(|r| r.iter().any(|x| !x.is_finite())) {
        return Err(PyValueError::new_err(format!(
            "{name}[{i}]: is not finite: {:?}",
            rows[i]
        )));
    }
    Ok(rows)
}

/// Rows of three indices: an (m, 3) array of integers, none negative.
pub(crate) fn index_rows(value: &Bound<'_, PyAny>, name: &str) -> PyResult<Vec<[usize; 3]>> {
    let (array, kind, dtype, shape) = array(value, name)?;
    if !matches!(kind, 'i' | 'u') {
        return Err(PyTypeError::new_err(format!(
            "{name}: must be an integer array, got {dtype}"
        )));
    }
    check_shape(name, &shape, &[None, Some(3)])?;
    // int64 holds every index a real mesh has; uint64 beyond it is out of range anyway.
    let values: Vec<i64> = if kind == 'u' && dtype == "uint64" {
        elements::<u64>(&array, "uint64")?
            .into_iter()
            .map(|v| i64::try_from(v).unwrap_or(i64::MAX))
            .collect()
    } else {
        elements(&array, "int64")?
    };
    values
        .chunks_exact(3)
        .enumerate()
        .map(|(i, c)| {
            let mut face = [0usize; 3];
            for (k, &v) in c.iter().enumerate() {
                face[k] = usize::try_from(v).map_err(|_| {
                    PyValueError::new_err(format!("{name}[{i}]: negative vertex index {v}"))
                })?;
            }
            Ok(face)
        })
        .collect()
}

/// A label volume: an (nx, ny, nz) array of unsigned 8- or 16-bit labels (or another
/// integer type whose values fit in 0..=65535), as labels with x fastest and the dims.
pub(crate) fn label_volume(value: &Bound<'_, PyAny>, name: &str) -> PyResult<(Vec<u16>, [u32; 3])> {
    let (array, kind, dtype, shape) = array(value, name)?;
    if !matches!(kind, 'i' | 'u') {
        return Err(PyTypeError::new_err(format!(
            "{name}: must be an integer array of labels (uint8 or uint16), got {dtype}"
        )));
    }
    check_shape(name, &shape, &[None, None, None])?;
    let dims = shape
        .iter()
        .map(|&d| u32::try_from(d))
        .collect::<Result<Vec<_>, _>>();
    let dims: [u32; 3] = match dims.ok().and_then(|d| d.try_into().ok()) {
        Some(d) => d,
        None => {
            return Err(PyValueError::new_err(format!(
                "{name}: shape {shape:?} is too large"
            )));
        }
    };
    let cells = shape.iter().product::<usize>();
    if cells as u64 > voxrad::base::limits::MAX_CELLS {
        return Err(PyValueError::new_err(format!(
            "{name}: {cells} cells, more than {}",
            voxrad::base::limits::MAX_CELLS
        )));
    }
    // C order: z fastest. The library's grids are x fastest.
    let c_order: Vec<u16> = match dtype.as_str() {
        "uint8" => elements::<u8>(&array, "uint8")?
            .into_iter()
            .map(u16::from)
            .collect(),
        "uint16" => elements(&array, "uint16")?,
        _ => {
            let wide: Vec<i64> = elements(&array, "int64")?;
            wide.iter()
                .map(|&l| {
                    u16::try_from(l).map_err(|_| {
                        PyValueError::new_err(format!("{name}: label {l} is outside 0..=65535"))
                    })
                })
                .collect::<PyResult<_>>()?
        }
    };
    let [nx, ny, nz] = dims.map(|d| d as usize);
    let mut labels = vec![0u16; cells];
    for i in 0..nx {
        for j in 0..ny {
            let row = (i * ny + j) * nz;
            for k in 0..nz {
                labels[(k * ny + j) * nx + i] = c_order[row + k];
            }
        }
    }
    Ok((labels, dims))
}
