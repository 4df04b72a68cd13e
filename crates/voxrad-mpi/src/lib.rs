//! voxrad's [`WorkShare`](voxrad::transport::hooks::WorkShare) over MPI: one solve shared
//! by the ranks of a communicator (docs/cluster.md).
//!
//! Every rank loads and voxelises the same scene and runs the same
//! [`pipeline::solve`](voxrad::pipeline::solve) with an [`MpiShare`]; each sweeps its own
//! share of every pass, and the ranks' sums are added by MPI so that every rank goes on
//! with the same bits.
//!
//! This crate never initialises or finalises MPI: the program that uses it does (the
//! CLI through rsmpi's `Universe`, Python through mpi4py). [`Comm`] is the communicator a
//! share runs on: MPI_COMM_WORLD, or a duplicate of one the caller owns.
//!
//! Errors: before any work every rank takes part in one exchange of status records, the
//! [`Agreement`], whether it got there or failed on the way ([`MpiShare::withdraw`]), so
//! that every rank learns that the job stops. After it, a rank that fails cannot tell
//! ranks waiting in a reduction: the caller aborts the job ([`Comm::abort`]).
//!
//! Everything is behind the crate's `mpi` feature: without it the crate is empty, so
//! that a workspace build needs no MPI.
#![warn(missing_docs)]

#[cfg(feature = "mpi")]
mod agreement;
#[cfg(feature = "mpi")]
mod comm;
#[cfg(feature = "mpi")]
mod share;
#[cfg(feature = "mpi")]
mod timings;

#[cfg(feature = "mpi")]
pub use agreement::Agreement;
#[cfg(feature = "mpi")]
pub use comm::Comm;
#[cfg(feature = "mpi")]
pub use share::{MpiShare, part};
#[cfg(feature = "mpi")]
pub use timings::Timings;

/// The MPI library's communicator handle (a pointer in OpenMPI, an int in MPICH), as a
/// caller holding a foreign communicator reads it for [`Comm::duplicate`].
#[cfg(feature = "mpi")]
pub use mpi::ffi::MPI_Comm;
