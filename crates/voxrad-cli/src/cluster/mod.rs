//! Cluster mode (`--features mpi`): one solve shared by the ranks of an MPI job.
//!
//! Every rank parses the same command, loads and voxelises the same scene and runs the
//! same solve; voxrad-mpi's [`MpiShare`] on MPI_COMM_WORLD gives each its share of every
//! pass and adds the ranks' sums. Only rank 0 shows progress, writes outputs, checkpoints and the summary,
//! and prints errors. A binary started without an MPI launcher never initialises MPI and
//! runs as the plain one.
//!
//! Errors: up to the solve's agreement (`MpiShare::agree`, which the pipeline calls after
//! voxelising) every rank takes part in one exchange of status codes, whether it got
//! there or failed on the way ([`MpiShare::withdraw`]), so that the job stops on every
//! rank with the error printed once. After it, an error on one rank (an unwritable checkpoint) cannot be
//! told to ranks waiting in a reduction: that rank prints it and aborts the job.

use std::sync::OnceLock;
use std::sync::atomic::{AtomicBool, Ordering};

use mpi::environment::Universe;
use voxrad_mpi::{Agreement, Comm, MpiShare};

/// This process's place in the job, once MPI is initialised.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Place {
    pub(crate) rank: usize,
    pub(crate) ranks: usize,
}

static PLACE: OnceLock<Place> = OnceLock::new();
/// Set once this rank has taken part in the agreement: from then on a failing rank can
/// only abort the job.
static AGREED: AtomicBool = AtomicBool::new(false);
/// Set when the agreement said another rank reports the error: this one exits quietly.
static QUIET_CODE: OnceLock<u8> = OnceLock::new();
/// Set when no rank waits for another any more: the agreement stopped the job (every
/// rank knows), or the solve's last collective is behind (only rank 0's writes follow).
static TOGETHER: AtomicBool = AtomicBool::new(false);

/// Environment variables the common launchers set for every process they start
/// (OpenMPI's mpirun, MPICH's and Intel's hydra, PMIx launchers such as Slurm's srun).
const LAUNCHED: [&str; 4] = ["OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "PMIX_RANK", "PMI_RANK"];

/// Initialise MPI when a launcher started this process; `None` (no MPI at all) when not,
/// so that the plain command behaves exactly as without the feature. The returned
/// universe finalises MPI when dropped.
pub(crate) fn start() -> Option<Universe> {
    if !LAUNCHED.iter().any(|v| std::env::var_os(v).is_some()) {
        return None;
    }
    // The solve calls MPI from a rayon pool's thread, one call at a time.
    let (universe, _) = mpi::initialize_with_threading(mpi::Threading::Serialized)?;
    let world = Comm::world();
    let place = Place {
        rank: world.rank(),
        ranks: world.size(),
    };
    PLACE.set(place).expect("started once");
    Some(universe)
}

/// This process's place in an MPI job; `None` outside one.
pub(crate) fn place() -> Option<Place> {
    PLACE.get().copied()
}

/// Whether this process writes outputs and talks to the user: rank 0, or a plain run.
pub(crate) fn leads() -> bool {
    place().is_none_or(|p| p.rank == 0)
}

/// The job's timings, gathered after the solve, for rank 0's `--stats`.
static STATS: OnceLock<voxrad::output::stats::ClusterStats> = OnceLock::new();

/// Keep the job's timings (see [`STATS`]).
pub(crate) fn set_stats(stats: voxrad::output::stats::ClusterStats) {
    let _ = STATS.set(stats);
    // Gathered after the solve's last reduction: a failing write need not abort.
    stop_together();
}

/// The job's timings, once the solve is done; `None` in a plain run.
pub(crate) fn stats() -> Option<voxrad::output::stats::ClusterStats> {
    STATS.get().cloned()
}

/// This rank's share of a solve on MPI_COMM_WORLD; `None` outside a job.
pub(crate) fn share() -> Option<MpiShare> {
    place().map(|_| MpiShare::new(Comm::world()))
}

/// Take note of where the solve's agreement left this rank, for [`on_error`]: past it a
/// failing rank can only abort; a job it stopped ends on every rank alike, silently but
/// on the rank that reports.
pub(crate) fn note(agreement: Agreement) {
    match agreement {
        Agreement::Pending => {}
        Agreement::Agreed => AGREED.store(true, Ordering::SeqCst),
        Agreement::Stopped { reporter, code } => {
            AGREED.store(true, Ordering::SeqCst);
            stop_together();
            if place().is_some_and(|p| p.rank != reporter) {
                quiet(code);
            }
        }
    }
}

/// End every rank of the job at once with `code`.
pub(crate) fn abort(code: i32) -> ! {
    Comm::world().abort(code)
}

/// Another rank reports the job's error; this one exits with `code`, silently.
fn quiet(code: u8) {
    let _ = QUIET_CODE.set(code);
}

/// No rank waits for another any more: each may end as a plain run does.
fn stop_together() {
    TOGETHER.store(true, Ordering::SeqCst);
}

/// How a rank ends after `err` with exit code `code`: `None` to print the error and exit
/// as a plain run does; `Some(code)` to exit silently with it (another rank has printed).
/// A rank that fails after the agreement, while others may wait for it in a reduction,
/// prints its error and aborts the job (with `code`), which does not return.
pub(crate) fn on_error(err: &anyhow::Error, code: u8) -> Option<u8> {
    let place = place()?;
    if let Some(&quiet) = QUIET_CODE.get() {
        return Some(quiet);
    }
    if !AGREED.load(Ordering::SeqCst) {
        // Failed before the agreement (bad flags, a missing file): the others learn of
        // it here, and the first failing rank, by rank, prints.
        AGREED.store(true, Ordering::SeqCst);
        return match MpiShare::new(Comm::world()).withdraw(code) {
            Agreement::Stopped { reporter, code } if reporter != place.rank => Some(code),
            _ => None,
        };
    }
    if place.ranks > 1 && !TOGETHER.load(Ordering::SeqCst) {
        report(err);
        // The others wait in a collective that will not come: stop the whole job now.
        abort(i32::from(code));
    }
    None
}

/// Print `err` as the one `error:` line, naming the rank when it is not rank 0.
pub(crate) fn report(err: &anyhow::Error) {
    let line = voxrad::base::one_line(&format!("{err:#}"));
    match place() {
        Some(p) if p.rank != 0 => eprintln!("error: rank {}: {line}", p.rank),
        _ => eprintln!("error: {line}"),
    }
}
