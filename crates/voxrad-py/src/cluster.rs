//! `Scene.solve(comm=...)`: one solve shared by the ranks of an mpi4py communicator,
//! through voxrad-mpi's `MpiShare` on a duplicate of it (feature `mpi`).
//!
//! mpi4py initialises and finalises MPI; this module does neither. Every rank runs the
//! same solve and gets the same solution. A rank that fails before the solve's first pass
//! (a bad argument, a scene that does not load) takes part in the agreement with its
//! failure, so that every rank raises: the failing rank its own exception, the others one
//! naming it. A rank that fails during the shared solve (Ctrl-C, a `CancelToken`, an
//! exception from `progress`) while the others may wait for it in a reduction prints its
//! error and aborts the job, as the CLI's cluster mode does.
//!
//! Without the feature, [`Share`] has no values and `comm=` is refused.

use pyo3::prelude::*;
use voxrad::transport::hooks::WorkShare;

/// This rank's part in a shared solve.
#[cfg(feature = "mpi")]
pub(crate) struct Share(voxrad_mpi::MpiShare);

/// No shared solve without the `mpi` feature.
#[cfg(not(feature = "mpi"))]
pub(crate) enum Share {}

/// The share of a solve on `comm` (`None`: a plain solve). Collective: every rank of
/// `comm` must call it.
#[cfg(feature = "mpi")]
pub(crate) fn join(py: Python<'_>, comm: Option<&Bound<'_, PyAny>>) -> PyResult<Option<Share>> {
    use pyo3::exceptions::PyTypeError;
    let Some(comm) = comm else {
        return Ok(None);
    };
    // A communicator means mpi4py.MPI is imported: looked up, not imported, so that a
    // wrong argument does not initialise MPI as a side effect.
    let mpi = match py.import("sys")?.getattr("modules")?.get_item("mpi4py.MPI") {
        Ok(mpi) => mpi,
        Err(_) => {
            return Err(PyTypeError::new_err(format!(
                "comm: expected an mpi4py communicator (mpi4py.MPI.Intracomm, such as \
                 MPI.COMM_WORLD), got {}",
                comm.get_type().name()?
            )));
        }
    };
    if !comm.is_instance(&mpi.getattr("Intracomm")?)? {
        return Err(PyTypeError::new_err(format!(
            "comm: expected an mpi4py intra-communicator (mpi4py.MPI.Intracomm, such as \
             MPI.COMM_WORLD), got {}",
            comm.get_type().name()?
        )));
    }
    let address: usize = mpi.getattr("_addressof")?.call1((comm,))?.extract()?;
    // SAFETY: mpi4py's `_addressof` is the address of the MPI_Comm handle inside `comm`,
    // alive while `comm` is (borrowed here); the handle is one of the MPI library mpi4py
    // loaded, which `duplicate` checks is initialised in voxrad's (the same library, or
    // refused).
    let comm = unsafe {
        let raw = std::ptr::read(address as *const voxrad_mpi::MPI_Comm);
        voxrad_mpi::Comm::duplicate(raw)
    }
    .map_err(crate::to_py)?;
    Ok(Some(Share(voxrad_mpi::MpiShare::new(comm))))
}

/// Without the feature: `comm=` is refused.
#[cfg(not(feature = "mpi"))]
pub(crate) fn join(_py: Python<'_>, comm: Option<&Bound<'_, PyAny>>) -> PyResult<Option<Share>> {
    match comm {
        None => Ok(None),
        Some(_) => Err(pyo3::exceptions::PyRuntimeError::new_err(
            "comm: this voxrad was built without MPI; build it with the mpi feature: \
             pip install ./crates/voxrad-py --config-settings=build-args=\"--features mpi\" \
             (docs/cluster.md)",
        )),
    }
}

#[cfg(feature = "mpi")]
impl Share {
    /// This rank in the communicator.
    pub(crate) fn rank(&self) -> usize {
        self.0.rank()
    }

    /// The share as the pipeline takes it.
    pub(crate) fn work(&mut self) -> &mut dyn WorkShare {
        &mut self.0
    }

    /// This rank's solve ends in `err`; `finished`: the shared solve itself completed
    /// (every collective behind). Before the agreement the others learn of it; during
    /// the shared solve, with other ranks waiting, the job is aborted. Otherwise every
    /// rank knows already, or no rank waits.
    pub(crate) fn failed(&mut self, py: Python<'_>, err: &PyErr, finished: bool) {
        use voxrad_mpi::Agreement;
        // As the CLI's exit codes: 2 for bad input, 1 for anything else.
        let code = match err.is_instance_of::<pyo3::exceptions::PyValueError>(py) {
            true => 2,
            false => 1,
        };
        match self.0.agreement() {
            Agreement::Pending => {
                self.0.withdraw(code);
            }
            Agreement::Agreed if !finished && self.0.ranks() > 1 => {
                let line = voxrad::base::one_line(&err.to_string());
                eprintln!("error: rank {}: {line}", self.0.rank());
                // The others wait in a collective that will not come: only ending the
                // job frees them.
                self.0.comm().abort(i32::from(code))
            }
            Agreement::Agreed | Agreement::Stopped { .. } => {}
        }
    }
}

#[cfg(not(feature = "mpi"))]
impl Share {
    pub(crate) fn rank(&self) -> usize {
        match *self {}
    }

    pub(crate) fn work(&mut self) -> &mut dyn WorkShare {
        match *self {}
    }

    pub(crate) fn failed(&mut self, _py: Python<'_>, _err: &PyErr, _finished: bool) {
        match *self {}
    }
}
