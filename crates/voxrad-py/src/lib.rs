//! voxrad for Python: the native module `voxrad._voxrad`, which `python/voxrad` wraps.
//!
//! It binds the library's public API only: scenes (`voxrad::Scene` and its checked
//! builders), the pipeline (`voxrad::pipeline::solve`, run with the GIL released) and a
//! solved scene's outputs (`voxrad::Solved`). Errors cross the boundary as Python
//! exceptions with the CLI's one-line messages, and a Rust panic as a `RuntimeError`.

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::Path;

use pyo3::create_exception;
use pyo3::exceptions::{PyException, PyOSError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;

mod cluster;
mod convert;
mod scene;
mod solution;
mod solve;
mod values;

create_exception!(
    voxrad,
    Cancelled,
    PyException,
    "A solve stopped by its CancelToken."
);

/// A library error as the Python exception a user expects: bad input is a `ValueError`,
/// a failed file operation an `OSError` (of the subclass its errno names), anything else a
/// `RuntimeError`. The message is the one the CLI prints.
pub(crate) fn to_py(e: voxrad::Error) -> PyErr {
    match e {
        voxrad::Error::Input(message) => PyValueError::new_err(message),
        voxrad::Error::Io { ref cause, .. } => {
            let message = e.to_string();
            match cause.0.raw_os_error() {
                // OSError(errno, message) makes FileNotFoundError and the like.
                Some(errno) => PyOSError::new_err((errno, message)),
                None => PyOSError::new_err(message),
            }
        }
        voxrad::Error::Cancelled => Cancelled::new_err("the solve was cancelled"),
        voxrad::Error::Other(message) => PyRuntimeError::new_err(message),
    }
}

/// `work`, with a panic (a bug) turned into a `RuntimeError` instead of pyo3's
/// `PanicException`, which derives from `BaseException` and escapes `except Exception`.
pub(crate) fn guard<T>(work: impl FnOnce() -> PyResult<T>) -> PyResult<T> {
    catch_unwind(AssertUnwindSafe(work)).unwrap_or_else(|payload| Err(panic_error(&*payload)))
}

/// The `RuntimeError` for a panic's payload.
pub(crate) fn panic_error(payload: &(dyn std::any::Any + Send)) -> PyErr {
    let what = payload
        .downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| payload.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "unknown panic".into());
    PyRuntimeError::new_err(format!(
        "internal error in voxrad (please report it): {what}"
    ))
}

/// An `OSError` for an output path whose folder is missing or that is a folder itself,
/// before any work: the library calls these input errors (exit code 2), Python file
/// errors.
pub(crate) fn check_output(path: &Path) -> PyResult<()> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    if !dir.is_dir() {
        return Err(PyOSError::new_err((
            2, // ENOENT: FileNotFoundError
            format!(
                "{}: directory {} does not exist",
                path.display(),
                dir.display()
            ),
        )));
    }
    if path.is_dir() {
        return Err(PyOSError::new_err((
            21, // EISDIR: IsADirectoryError
            format!("{}: is a directory", path.display()),
        )));
    }
    voxrad::base::files::check_writable(path).map_err(|e| PyOSError::new_err(e.to_string()))
}

/// Raise a Rust panic, so that tests can check it arrives as a `RuntimeError`.
#[pyfunction]
fn _panic(message: &str) -> PyResult<()> {
    guard(|| panic!("{message}"))
}

/// The native half of the voxrad package.
#[pymodule]
fn _voxrad(m: &Bound<'_, PyModule>) -> PyResult<()> {
    // Big arrays freed by a solve go back to the system (see the function).
    voxrad::base::memory::return_large_blocks();
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("Cancelled", m.py().get_type::<Cancelled>())?;
    m.add_class::<values::Material>()?;
    m.add_class::<values::Sky>()?;
    m.add_class::<values::Sun>()?;
    m.add_class::<values::Camera>()?;
    m.add_class::<scene::Scene>()?;
    m.add_class::<solve::CancelToken>()?;
    m.add_class::<solution::Solution>()?;
    m.add_function(wrap_pyfunction!(scene::load, m)?)?;
    m.add_function(wrap_pyfunction!(scene::builtin_scenes, m)?)?;
    m.add_function(wrap_pyfunction!(solution::to_srgb8, m)?)?;
    m.add_function(wrap_pyfunction!(_panic, m)?)?;
    Ok(())
}
