//! [`Comm`]: the communicator a shared solve runs on, checked to be usable from the
//! solve's worker thread.

use std::mem::ManuallyDrop;

use mpi::Threading;
use mpi::ffi::MPI_Comm;
use mpi::topology::SimpleCommunicator;
use mpi::traits::*;
use voxrad::{Error, Result};

/// The communicator of a shared solve: MPI_COMM_WORLD, or this crate's own duplicate of a
/// caller's communicator (freed when dropped, unless MPI is finalised by then).
pub struct Comm {
    inner: ManuallyDrop<SimpleCommunicator>,
    /// Whether `inner` is a duplicate this value owns (MPI_COMM_WORLD is never freed).
    owned: bool,
}

// SAFETY: an MPI handle names an object of the MPI library, not of the thread that made
// it. Any thread may use it when MPI was initialised with MPI_THREAD_SERIALIZED or more
// and calls are not concurrent: [`Comm::duplicate`] checks the level, the CLI asks for
// it, and a `Comm` is used through `&mut MpiShare` (or before and after the solve's
// thread has run), by one thread at a time.
unsafe impl Send for Comm {}

impl Comm {
    /// MPI_COMM_WORLD, for a program that initialised MPI itself with
    /// MPI_THREAD_SERIALIZED or more (as the CLI does, under a launcher).
    pub fn world() -> Comm {
        Comm {
            inner: ManuallyDrop::new(SimpleCommunicator::world()),
            owned: false,
        }
    }

    /// A duplicate (`MPI_Comm_dup`, collective: every rank of `raw` calls it) of the
    /// caller's intra-communicator `raw`, which stays the caller's. The duplicate keeps
    /// the solve's messages apart from the caller's own.
    ///
    /// Refused with an error, before any MPI call that needs them: MPI not initialised in
    /// this process's MPI library (or already finalised), a thread level below
    /// MPI_THREAD_SERIALIZED (the solve calls MPI from a worker thread), a null or an
    /// inter-communicator.
    ///
    /// # Safety
    ///
    /// `raw` must be a handle of this process's MPI library (MPI_COMM_NULL allowed),
    /// alive for the duration of this call.
    pub unsafe fn duplicate(raw: MPI_Comm) -> Result<Comm> {
        usable()?;
        // SAFETY: `raw` is a live handle of this MPI library or MPI_COMM_NULL (the
        // caller's promise); the predefined handles are compared, not used.
        unsafe {
            if raw == mpi::ffi::RSMPI_COMM_NULL {
                return Err(Error::input(
                    "comm: the null communicator cannot share a solve",
                ));
            }
            let mut inter = 0;
            mpi::ffi::MPI_Comm_test_inter(raw, &mut inter);
            if inter != 0 {
                return Err(Error::input(
                    "comm: an inter-communicator cannot share a solve: pass an \
                     intra-communicator",
                ));
            }
            // Wrapped without ownership (never dropped): the handle stays the caller's.
            // rsmpi keeps the predefined communicators apart from user ones.
            let theirs = ManuallyDrop::new(if raw == mpi::ffi::RSMPI_COMM_WORLD {
                SimpleCommunicator::world()
            } else if raw == mpi::ffi::RSMPI_COMM_SELF {
                SimpleCommunicator::self_comm()
            } else {
                SimpleCommunicator::from_raw(raw)
            });
            Ok(Comm {
                inner: ManuallyDrop::new(theirs.duplicate()),
                owned: true,
            })
        }
    }

    /// This process's rank in the communicator.
    pub fn rank(&self) -> usize {
        usize::try_from(self.inner.rank()).expect("a rank is not negative")
    }

    /// How many ranks the communicator has.
    pub fn size(&self) -> usize {
        usize::try_from(self.inner.size()).expect("a size is positive")
    }

    /// End every rank of the job at once with exit code `code` (`MPI_Abort`): for a rank
    /// that fails while others may wait for it in a reduction.
    pub fn abort(&self, code: i32) -> ! {
        self.inner.abort(code)
    }

    pub(crate) fn get(&self) -> &SimpleCommunicator {
        &self.inner
    }
}

impl Drop for Comm {
    fn drop(&mut self) {
        // A duplicate freed after MPI_Finalize would be an MPI error: leaked instead.
        if self.owned && !mpi::environment::is_finalized() {
            // SAFETY: dropped once, here; `inner` is not used again.
            unsafe { ManuallyDrop::drop(&mut self.inner) }
        }
    }
}

/// Whether this process's MPI library can run a shared solve now.
fn usable() -> Result<()> {
    if !mpi::environment::is_initialized() || mpi::environment::is_finalized() {
        return Err(Error::Other(
            "comm: MPI is not initialised in the MPI library voxrad was built with (is \
             mpi4py using another MPI library, or was MPI finalised?)"
                .into(),
        ));
    }
    let level = mpi::environment::threading_support();
    if level < Threading::Serialized {
        return Err(Error::Other(format!(
            "comm: MPI was initialised with the thread level {level:?}; the solve calls MPI \
             from a worker thread and needs MPI_THREAD_SERIALIZED or MPI_THREAD_MULTIPLE \
             (mpi4py's default, set with mpi4py.rc.thread_level before importing MPI)"
        )));
    }
    Ok(())
}
