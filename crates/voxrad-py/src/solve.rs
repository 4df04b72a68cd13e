//! The solve from Python: the library's pipeline on its own thread with the GIL
//! released, while the calling thread wakes every few milliseconds, takes the GIL for a
//! moment to check for Ctrl-C and to report progress, and lets it go again.
//!
//! Stopping (Ctrl-C, a `CancelToken`, an exception from the progress callback) sets the
//! library's cancel flag; the solve then returns within a fraction of one pass, and what
//! it wrote (checkpoints, each written whole and renamed into place) is complete.
//!
//! With `comm=` (feature `mpi`, see `cluster`) the solve is shared by the ranks of an
//! mpi4py communicator; only rank 0 writes the checkpoint.

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU32, AtomicU64, Ordering};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;

use voxrad::base::limits::{MAX_BOUNCES, MAX_DIRECTIONS, MAX_RESOLUTION, MAX_SHADOW_RAYS};
use voxrad::pipeline::{Hooks, Request, Solved};
use voxrad::{Progress, Scheme};

use crate::cluster::Share;
use crate::convert::count;
use crate::scene::{Scene, warn};
use crate::solution::Solution;
use crate::{Cancelled, check_output, guard, panic_error, to_py};

/// How often the waiting thread checks for Ctrl-C and reports progress.
const POLL: Duration = Duration::from_millis(20);

/// A flag that stops the solves it is given to, from any thread: `token.cancel()` makes
/// them raise `voxrad.Cancelled` within a fraction of one pass. It stays set.
#[pyclass(frozen, module = "voxrad")]
pub(crate) struct CancelToken(Arc<AtomicBool>);

#[pymethods]
impl CancelToken {
    #[new]
    fn new() -> Self {
        CancelToken(Arc::new(AtomicBool::new(false)))
    }

    /// Stop every solve given this token (now, or as soon as it starts).
    fn cancel(&self) {
        self.0.store(true, Ordering::Relaxed);
    }

    /// Whether `cancel` was called.
    #[getter]
    fn cancelled(&self) -> bool {
        self.0.load(Ordering::Relaxed)
    }
}

/// `Scene.solve`'s arguments, as Python gave them.
pub(crate) struct SolveArgs<'py, 'a> {
    pub resolution: Option<i64>,
    pub directions: Option<i64>,
    pub bounces: Option<i64>,
    pub tolerance: Option<f64>,
    pub conserve: Option<bool>,
    pub remainder: bool,
    pub scheme: &'a str,
    pub shadow_rays: i64,
    pub threads: Option<i64>,
    pub progress: Option<Bound<'py, PyAny>>,
    pub checkpoint: Option<PathBuf>,
    pub resume: Option<PathBuf>,
    pub cancel: Option<Bound<'py, CancelToken>>,
    pub max_memory: Option<Bound<'py, PyAny>>,
    pub max_voxels: Option<i64>,
    pub light_groups: bool,
    pub ambient_occlusion: bool,
    pub ao_distance: Option<f64>,
    pub comm: Option<Bound<'py, PyAny>>,
    pub later_directions: Option<i64>,
}

/// The solve's progress, as the library reports it from its worker threads.
#[derive(Default)]
struct Counter {
    done: AtomicU64,
    total: AtomicU64,
    bounces: AtomicU32,
}

impl Progress for Counter {
    fn report(&self, done: u64, total: u64) {
        // Workers report out of order: keep the furthest.
        self.done.fetch_max(done, Ordering::Relaxed);
        self.total.store(total, Ordering::Relaxed);
    }
}

impl Counter {
    /// (bounces done, fraction of the planned work done).
    fn now(&self) -> (u32, f64) {
        let (done, total) = (
            self.done.load(Ordering::Relaxed),
            self.total.load(Ordering::Relaxed),
        );
        let fraction = if total == 0 {
            0.0
        } else {
            (done as f64 / total as f64).min(1.0)
        };
        (self.bounces.load(Ordering::Relaxed), fraction)
    }
}

/// Why the waiting thread stopped the solve.
enum Stop {
    /// Ctrl-C, or an exception raised by the progress callback: raised as it is.
    Python(PyErr),
}

fn request(args: &SolveArgs<'_, '_>) -> PyResult<Request> {
    let scheme = match args.scheme {
        "direct" => Scheme::Direct,
        "plain" => Scheme::Plain,
        other => {
            return Err(PyValueError::new_err(format!(
                "--directions-scheme: unknown scheme {other:?}: use direct or plain"
            )));
        }
    };
    let max_memory = match &args.max_memory {
        None => None,
        Some(m) => Some(match m.extract::<i64>() {
            Ok(bytes) => u64::try_from(bytes)
                .ok()
                .filter(|&b| b > 0)
                .ok_or_else(|| PyValueError::new_err("--max-memory: must be at least 1 byte"))?,
            Err(_) => {
                let text: String = m.extract().map_err(|_| {
                    PyTypeError::new_err(
                        "max_memory: expected bytes (int) or a size such as \"8G\"",
                    )
                })?;
                voxrad::pipeline::parse_size(&text)
                    .map_err(|e| PyValueError::new_err(format!("--max-memory: {e}")))?
            }
        }),
    };
    let max_voxels = match args.max_voxels {
        None => None,
        Some(v) => Some(
            u64::try_from(v)
                .ok()
                .filter(|&v| v > 0)
                .ok_or_else(|| PyValueError::new_err("--max-voxels: must be at least 1"))?,
        ),
    };
    if let Some(t) = args.tolerance {
        if !(t.is_finite() && t > 0.0 && t < 1.0) {
            return Err(PyValueError::new_err(format!(
                "--tolerance: must be a number in (0, 1), got {t}"
            )));
        }
    }
    if let Some(path) = &args.resume {
        if !path.is_file() {
            return Err(pyo3::exceptions::PyOSError::new_err((
                2,
                format!("--resume: {}: no such checkpoint file", path.display()),
            )));
        }
    }
    if let Some(path) = &args.checkpoint {
        check_output(path)?;
    }
    Ok(Request {
        resolution: count(args.resolution, "resolution", 1, MAX_RESOLUTION)?,
        directions: count(args.directions, "directions", 1, MAX_DIRECTIONS)?,
        later_directions: count(args.later_directions, "later-directions", 1, MAX_DIRECTIONS)?,
        bounces: count(args.bounces, "bounces", 0, MAX_BOUNCES)?,
        conserve: false,
        tolerance: args.tolerance,
        remainder: args.remainder,
        scheme,
        shadow_rays: count(Some(args.shadow_rays), "shadow-rays", 1, MAX_SHADOW_RAYS)?.unwrap_or(1),
        max_memory,
        max_voxels,
        checkpoint: args.checkpoint.clone(),
        resume: args.resume.clone(),
        light_groups: args.light_groups,
        ambient_occlusion: args.ambient_occlusion,
        ao_distance: args.ao_distance,
    })
}

/// What the solve's thread is given, once every argument is checked.
struct Ready {
    request: Request,
    threads: Option<usize>,
    scene: voxrad::Scene,
    flag: Arc<AtomicBool>,
    callback: Option<Py<PyAny>>,
}

/// Check `args` and make the scene to solve; `rank`: this rank's in a shared solve.
fn ready(scene: Scene, args: SolveArgs<'_, '_>, rank: Option<usize>) -> PyResult<Ready> {
    let mut request = request(&args)?;
    if rank.is_some_and(|r| r != 0) {
        // Every rank holds the same state: one writer, as the CLI's cluster mode.
        request.checkpoint = None;
    }
    let threads = match args.threads {
        None => None,
        Some(n) => Some(usize::try_from(n).ok().filter(|&n| n > 0).ok_or_else(|| {
            PyValueError::new_err(format!("--threads: must be at least 1, got {n}"))
        })?),
    };
    let mut scene = guard(|| Ok(scene.resolved()))?;
    if let Some(c) = args.conserve {
        scene.settings.conserve = c;
    }
    request.apply(&mut scene).map_err(to_py)?;
    let flag = match &args.cancel {
        Some(token) => token.get().0.clone(),
        None => Arc::new(AtomicBool::new(false)),
    };
    if args.progress.as_ref().is_some_and(|cb| !cb.is_callable()) {
        return Err(PyTypeError::new_err(
            "progress: expected a callable taking (bounce, fraction)",
        ));
    }
    Ok(Ready {
        request,
        threads,
        scene,
        flag,
        // Held across the detached wait, and bound again when the GIL is taken.
        callback: args.progress.map(Bound::unbind),
    })
}

/// Solve `scene` as `args` ask, with the GIL released (see the module documentation).
pub(crate) fn solve(py: Python<'_>, scene: Scene, args: SolveArgs<'_, '_>) -> PyResult<Solution> {
    let start = Instant::now();
    // First, so that every rank takes part in what follows: a rank whose arguments fail
    // tells the others (`Share::failed`) instead of leaving them waiting.
    let mut share = crate::cluster::join(py, args.comm.as_ref())?;
    let ready = match ready(scene, args, share.as_ref().map(Share::rank)) {
        Ok(ready) => ready,
        Err(e) => {
            if let Some(share) = &mut share {
                share.failed(py, &e, false);
            }
            return Err(e);
        }
    };
    let Ready {
        request,
        threads,
        scene,
        flag,
        callback,
    } = ready;
    let counter = Counter::default();
    let on_bounce = |b: u32| counter.bounces.store(b, Ordering::Relaxed);

    let (result, stop) = py.detach(|| {
        let (sender, receiver) = mpsc::channel();
        std::thread::scope(|s| {
            let (request, counter, flag, on_bounce) = (&request, &counter, &*flag, &on_bounce);
            let share = share.as_mut();
            s.spawn(move || {
                let solved = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                    voxrad::pipeline::with_threads(threads, || {
                        let hooks = Hooks {
                            progress: counter,
                            cancel: Some(flag),
                            on_bounce: Some(on_bounce),
                            share: share.map(Share::work),
                            ..Hooks::default()
                        };
                        voxrad::pipeline::solve(scene, request, hooks)
                    })
                }));
                // The receiver waits for this; it is only gone if that thread panicked.
                let _ = sender.send(solved);
            });
            let mut stop = None;
            let mut reported = None;
            loop {
                match receiver.recv_timeout(POLL) {
                    Ok(result) => break (result, stop),
                    Err(mpsc::RecvTimeoutError::Timeout) if stop.is_none() => {
                        // A moment with the GIL: Ctrl-C, then the progress callback.
                        let now = counter.now();
                        let failed = Python::attach(|py| -> PyResult<()> {
                            py.check_signals()?;
                            if let Some(cb) = &callback {
                                if reported != Some(now) {
                                    reported = Some(now);
                                    cb.bind(py).call1(now)?;
                                }
                            }
                            Ok(())
                        });
                        if let Err(e) = failed {
                            stop = Some(Stop::Python(e));
                            flag.store(true, Ordering::Relaxed);
                        }
                    }
                    Err(mpsc::RecvTimeoutError::Timeout) => {}
                    Err(mpsc::RecvTimeoutError::Disconnected) => {
                        break (
                            Err(Box::new("the solve thread ended without a result") as _),
                            stop,
                        );
                    }
                }
            }
        })
    });
    // Every collective of a shared solve is behind once it has returned its solution.
    let finished = matches!(result, Ok(Ok(_)));
    let solved: PyResult<Solved> = match (result, stop) {
        (_, Some(Stop::Python(e))) => Err(e),
        (Ok(Ok(solved)), None) => Ok(solved),
        (Ok(Err(voxrad::Error::Cancelled)), None) => Err(Cancelled::new_err(
            "the solve was cancelled by its CancelToken",
        )),
        (Ok(Err(e)), None) => Err(to_py(e)),
        (Err(panic), None) => Err(panic_error(&*panic)),
    };
    let solved = match (solved, &mut share) {
        (Err(e), Some(share)) => {
            share.failed(py, &e, finished);
            return Err(e);
        }
        (solved, _) => solved?,
    };
    if let Some(cb) = &callback {
        cb.call1(py, (solved.solution().bounces(), 1.0))?;
    }
    warn(py, solved.warnings())?;
    Solution::new(solved, start)
}
