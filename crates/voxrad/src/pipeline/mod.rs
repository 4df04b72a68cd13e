//! The pipeline: scene → voxels → solution → outputs, as the one entry point that the
//! command line, the Python package and the cluster driver share.
//!
//! [`Request`] holds what a run asks beyond the scene file (overrides of its settings,
//! the transport scheme, memory limits, checkpoints); [`solve`] loads nothing itself: it
//! takes a [`Scene`] with the request applied, checks the memory the run needs before
//! voxelising and again exactly before solving, voxelises, solves (resuming from a
//! checkpoint and saving one after every bounce when asked), and returns a [`Solved`],
//! whose methods write every output.
//!
//! ```
//! use voxrad::pipeline::{Hooks, Request};
//!
//! let request = Request {
//!     resolution: Some(24),
//!     directions: Some(200),
//!     bounces: Some(2),
//!     ..Request::default()
//! };
//! let scene = request.load("furnace")?;
//! let solved = voxrad::pipeline::solve(scene, &request, Hooks::default())?;
//! // A closed room whose walls emit 1 and reflect 0.5: B = 1 + 0.5 + 0.25 after 2 bounces.
//! let b = solved.solution().radiosity()[0];
//! assert!((b[0] - 1.75).abs() < 0.02, "{b:?}");
//! # Ok::<(), voxrad::Error>(())
//! ```

mod budget;
mod occlusion;
mod outputs;
mod relight;

use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::time::Instant;

pub use crate::output::stats::Seconds;
pub use budget::{MemoryLimit, format_bytes, parse_size};
pub use relight::Relight;

use crate::base::error::{Error, Result};
use crate::scene::Scene;
use crate::transport::checkpoint::{self, Fingerprint};
use crate::transport::hooks::{SolveHooks, WorkShare};
use crate::transport::memory::{
    SolveFootprint, estimated_solve_bytes, later_directions_bytes, light_group_bytes,
};
use crate::transport::options::{DEFAULT_SHADOW_RAYS, Scheme, SolveOptions};
use crate::transport::progress::{NoProgress, Progress};
use crate::transport::solution::Solution;
use crate::transport::solve::solve_with;
use crate::transport::state::SolverState;
use crate::voxels::estimate::estimate_voxels;
use crate::voxels::grid::scene_grid;
use crate::voxels::model::VoxelScene;
use crate::voxels::voxelize::voxelize;

/// The bounce limit with a tolerance and no bounce count.
pub const TOLERANCE_BOUNCES: u32 = 1000;

/// What a run asks beyond its scene: overrides of the scene's settings, how light is
/// carried, the limits it must stay within, and its checkpoints.
#[derive(Clone, Debug, PartialEq)]
pub struct Request {
    /// Voxels along the longest side [default: the scene's].
    pub resolution: Option<u32>,
    /// At least this many sphere directions [default: the scene's].
    pub directions: Option<u32>,
    /// Bounces [default: the scene's, or [`TOLERANCE_BOUNCES`] with a tolerance].
    pub bounces: Option<u32>,
    /// Conserve energy exactly (on when the scene's settings ask for it, too).
    pub conserve: bool,
    /// At least this many directions for the light reflected twice or more [default: the
    /// scene's, else all bounces use `directions`].
    pub later_directions: Option<u32>,
    /// Stop once a bounce changes the total flux by less than this fraction of it.
    pub tolerance: Option<f64>,
    /// Add an estimate of the bounces not computed.
    pub remainder: bool,
    /// How light travels (see [`Scheme`]).
    pub scheme: Scheme,
    /// Shadow rays per side towards small emitters, with [`Scheme::Direct`].
    pub shadow_rays: u32,
    /// Refuse a run needing more memory than this [default: 80 % of the physical memory].
    pub max_memory: Option<u64>,
    /// Refuse a voxelisation of more surface voxels than this.
    pub max_voxels: Option<u64>,
    /// Save the solver state here after every bounce.
    pub checkpoint: Option<PathBuf>,
    /// Go on from the solver state saved here.
    pub resume: Option<PathBuf>,
    /// Keep the scene's light groups apart, to relight the solution later (see
    /// [`relight`]).
    pub light_groups: bool,
    /// Compute the ambient occlusion instead of the lighting: per side, the
    /// cosine-weighted fraction of its hemisphere through which nothing is seen, in
    /// place of the radiosity and the irradiance (one pass, no bounce; the scene's
    /// materials, lights and bounce count are not used).
    pub ambient_occlusion: bool,
    /// With `ambient_occlusion`: surfaces farther than this along a line (scene units)
    /// count as open; `None`: any surface occludes.
    pub ao_distance: Option<f64>,
}

impl Default for Request {
    fn default() -> Self {
        Request {
            resolution: None,
            directions: None,
            bounces: None,
            conserve: false,
            later_directions: None,
            tolerance: None,
            remainder: false,
            scheme: Scheme::Direct,
            shadow_rays: DEFAULT_SHADOW_RAYS,
            max_memory: None,
            max_voxels: None,
            checkpoint: None,
            resume: None,
            light_groups: false,
            ambient_occlusion: false,
            ao_distance: None,
        }
    }
}

impl Request {
    /// The built-in scene of that name, or the scene file at path `spec`, with this
    /// request's overrides applied ([`Request::apply`]).
    pub fn load(&self, spec: &str) -> Result<Scene> {
        let mut scene = Scene::load(spec)?;
        self.apply(&mut scene)?;
        Ok(scene)
    }

    /// Apply the overrides to `scene`'s settings, checked against the same limits as a
    /// scene file's, so that an override cannot ask for more than a file can. The error
    /// names the setting as a flag (`--resolution: ...`).
    pub fn apply(&self, scene: &mut Scene) -> Result<()> {
        let settings = &mut scene.settings;
        settings.resolution = self.resolution.unwrap_or(settings.resolution);
        settings.directions = self.directions.unwrap_or(settings.directions);
        settings.bounces = match (self.bounces, self.tolerance) {
            (Some(k), _) => k,
            // The tolerance decides when to stop; the bounce count is only a safety net.
            (None, Some(_)) => TOLERANCE_BOUNCES,
            (None, None) => settings.bounces,
        };
        settings.conserve |= self.conserve;
        settings.later_directions = self.later_directions.or(settings.later_directions);
        settings.check().map_err(|e| Error::input(format!("--{e}")))
    }

    /// The solver's options for a scene whose settings this request was applied to.
    pub fn options(&self, scene: &Scene) -> SolveOptions {
        let options = SolveOptions {
            tolerance: self.tolerance,
            remainder: self.remainder,
            scheme: self.scheme,
            shadow_rays: self.shadow_rays,
            light_groups: self.light_groups,
            ..SolveOptions::from(&scene.settings)
        };
        match self.ambient_occlusion {
            true => occlusion::occlusion_options(options, self.ao_distance),
            false => options,
        }
    }
}

/// What a run reports to, and what it is told by, besides its request.
pub struct Hooks<'a> {
    /// Progress of the solve, in units of work.
    pub progress: &'a dyn Progress,
    /// Set from any thread to stop the solve with [`Error::Cancelled`].
    pub cancel: Option<&'a AtomicBool>,
    /// Bytes the caller needs beyond the solve (an image, an export's buffers), counted
    /// in the memory budget.
    pub extra_bytes: u64,
    /// This run's part in a solve shared by several workers (see [`WorkShare`]).
    pub share: Option<&'a mut dyn WorkShare>,
    /// Called with the number of bounces done after each bounce (after its checkpoint is
    /// saved), and with 0 after the balancing passes of a conserving solve.
    pub on_bounce: Option<&'a (dyn Fn(u32) + Sync)>,
}

impl Default for Hooks<'_> {
    fn default() -> Self {
        Hooks {
            progress: &NoProgress,
            cancel: None,
            extra_bytes: 0,
            share: None,
            on_bounce: None,
        }
    }
}

/// A voxelised and solved scene, with what it took: what every output is made from.
pub struct Solved {
    scene: Scene,
    voxels: VoxelScene,
    solution: Solution,
    seconds: Seconds,
    estimated_bytes: u64,
    resumed_at: Option<u32>,
    warnings: Vec<String>,
}

impl Solved {
    /// The scene, with the request applied.
    pub fn scene(&self) -> &Scene {
        &self.scene
    }

    /// Its voxels.
    pub fn voxels(&self) -> &VoxelScene {
        &self.voxels
    }

    /// The solution on those voxels.
    pub fn solution(&self) -> &Solution {
        &self.solution
    }

    /// The seconds spent voxelising and solving (`total` is 0: the caller's to measure).
    pub fn seconds(&self) -> Seconds {
        self.seconds
    }

    /// The memory the run was estimated to need.
    pub fn estimated_bytes(&self) -> u64 {
        self.estimated_bytes
    }

    /// The bounce a resumed run went on from.
    pub fn resumed_at(&self) -> Option<u32> {
        self.resumed_at
    }

    /// What the run fell back on, for the caller to show (not an error).
    pub fn warnings(&self) -> &[String] {
        &self.warnings
    }

    /// The scene, its voxels and the solution.
    pub fn into_parts(self) -> (Scene, VoxelScene, Solution) {
        (self.scene, self.voxels, self.solution)
    }
}

/// Voxelise and solve `scene` (with `request` applied, see [`Request::load`]), on the
/// current rayon thread pool.
///
/// The memory the run needs is checked against the limit before voxelising (from an
/// estimate of the voxel count) and again before solving (from the exact count), and so
/// is `request.max_voxels`: a run too big fails at once with an input error naming what
/// to lower.
pub fn solve(scene: Scene, request: &Request, mut hooks: Hooks) -> Result<Solved> {
    // Scenes built in code are checked here; a scene file's were when it was parsed.
    scene.check()?;
    if request.ao_distance.is_some() && !request.ambient_occlusion {
        return Err(Error::input(
            "--ao-distance: only with --ao (the ambient occlusion)",
        ));
    }
    if request.ambient_occlusion && request.light_groups {
        return Err(Error::input(
            "--ao: ambient occlusion has no lights to keep apart (not with --light-groups)",
        ));
    }
    let scene = match request.ambient_occlusion {
        true => occlusion::occlusion_scene(scene),
        false => scene,
    };
    let sharing = hooks.share.is_some();
    let ready = prepare(&scene, request, hooks.extra_bytes, sharing);
    // Before any work: every worker of a shared solve learns whether all of them are
    // ready, on the same voxel scene, so that none waits for one that has stopped.
    let agreed = match hooks.share.as_deref_mut() {
        Some(share) => share.agree(match &ready {
            Ok(ready) => Ok(ready.fingerprint.as_ref().expect("computed when sharing")),
            Err(err) => Err(err),
        }),
        None => Ok(()),
    };
    // A worker's own error first; then another's.
    let ready = ready?;
    agreed?;
    let Ready {
        voxels,
        voxelize_seconds,
        estimated_bytes,
        fingerprint,
        resume,
    } = ready;

    let t = Instant::now();
    let options = request.options(&scene);
    let resumed_at = resume.as_ref().map(|s| s.bounces);
    let solution = solve_checkpointed(&voxels, &options, request, fingerprint, resume, hooks)?;
    let mut warnings = Vec::new();
    if request.remainder && solution.remainder().is_none() {
        warnings.push(format!(
            "--remainder: the decay is measured from the last two bounces of this run, \
             which computed {}; nothing was added",
            solution.bounces() - resumed_at.unwrap_or(0)
        ));
    }
    Ok(Solved {
        seconds: Seconds {
            voxelize: voxelize_seconds,
            solve: t.elapsed().as_secs_f64(),
            total: 0.0,
        },
        scene,
        voxels,
        solution,
        estimated_bytes,
        resumed_at,
        warnings,
    })
}

/// What [`solve`] has checked and made before its first pass.
struct Ready {
    voxels: VoxelScene,
    voxelize_seconds: f64,
    estimated_bytes: u64,
    /// With a checkpoint, a resume or a shared solve.
    fingerprint: Option<Fingerprint>,
    resume: Option<SolverState>,
}

/// Everything of [`solve`] before the solver's work: the limits, the voxels, the state
/// to resume from. What fails here fails before any pass, on every worker alike.
fn prepare(scene: &Scene, request: &Request, extra_bytes: u64, sharing: bool) -> Result<Ready> {
    let settings = scene.settings;
    // Before voxelising: the voxeliser's and the solver's allocations follow the count.
    let limit = MemoryLimit::new(request.max_memory);
    let threads = rayon::current_num_threads();
    let guess = estimate_voxels(scene, settings.resolution)?;
    // The voxeliser's own grid: a solid's lattice when the scene has solids.
    let grid = scene_grid(scene, settings.resolution)?;
    let groups = match request.light_groups {
        true => scene.light_groups()?.len(),
        false => 1,
    };
    let footprint = SolveFootprint {
        directions: settings.directions,
        threads,
        conserve: settings.conserve,
        // Shadow rays only towards emitters (at most: small ones).
        direct: request.scheme == Scheme::Direct
            && scene
                .materials
                .iter()
                .any(|m| m.emission.iter().any(|&e| e > 0.0)),
        triangles: scene.triangles.len() as u64,
        solid_cells: scene.solids.iter().map(|s| s.labels.len() as u64).sum(),
        sky: scene.sky.is_some(),
        sun: scene.sun.is_some(),
        remainder: request.remainder,
    };
    let needed = |voxels: u64, dims| {
        estimated_solve_bytes(voxels, dims, &footprint)
            .saturating_add(light_group_bytes(voxels, groups))
            .saturating_add(match settings.later_directions {
                Some(_) => later_directions_bytes(voxels, groups),
                None => 0,
            })
            .saturating_add(extra_bytes)
    };
    let what = |voxels: String| {
        format!(
            "{voxels}, at least {} directions, {threads} threads",
            settings.directions
        )
    };
    let too_many = |voxels: u64, how: &str| match request.max_voxels {
        Some(max) if voxels > max => Err(Error::input(format!(
            "{}: {how} {voxels} voxels at resolution {}, more than --max-voxels {max} \
             (lower --resolution)",
            scene.name, settings.resolution
        ))),
        _ => Ok(()),
    };
    too_many(guess, "about")?;
    MemoryLimit::check(
        limit,
        &scene.name,
        needed(guess, grid.dims),
        &what(format!("about {guess} voxels expected")),
    )?;

    let t = Instant::now();
    let voxels = voxelize(scene, settings.resolution)?;
    let voxelize_seconds = t.elapsed().as_secs_f64();
    let count = voxels.len() as u64;
    too_many(count, "voxelised to")?;
    let estimated_bytes = needed(count, voxels.grid().dims);
    MemoryLimit::check(
        limit,
        &scene.name,
        estimated_bytes,
        &what(format!("{count} voxels")),
    )?;
    let options = request.options(scene);
    let fingerprint = (request.checkpoint.is_some() || request.resume.is_some() || sharing)
        .then(|| checkpoint::fingerprint(&voxels, &options));
    let resume = match (&request.resume, &fingerprint) {
        (Some(path), Some(fp)) => Some(checkpoint::read(path, fp, &options)?),
        _ => None,
    };
    Ok(Ready {
        voxels,
        voxelize_seconds,
        estimated_bytes,
        fingerprint,
        resume,
    })
}

/// Solve, from `resume` when given and saving to `request.checkpoint` after every
/// bounce when asked.
fn solve_checkpointed(
    voxels: &VoxelScene,
    options: &SolveOptions,
    request: &Request,
    fingerprint: Option<Fingerprint>,
    resume: Option<SolverState>,
    hooks: Hooks,
) -> Result<Solution> {
    let mut save = |state: &SolverState| {
        if let (Some(path), Some(fp)) = (&request.checkpoint, &fingerprint) {
            checkpoint::write(path, fp, state)?;
        }
        if let Some(on_bounce) = hooks.on_bounce {
            on_bounce(state.bounces);
        }
        Ok(())
    };
    let solve_hooks = SolveHooks {
        resume,
        on_state: Some(&mut save),
        cancel: hooks.cancel,
        // Reborrowed for this solve's shorter lifetime.
        share: hooks.share.map(|s| s as &mut dyn WorkShare),
    };
    solve_with(voxels, options, hooks.progress, solve_hooks)
}

/// The solution of `scene` (with `request` applied, as when it was solved) kept with its
/// light groups in `checkpoint` (`--light-groups --checkpoint`), relit by `relight`: no
/// bounce swept again and no shadow ray (only the sun's one line partition, when there is
/// a sun, for each side's sun light). The checkpoint must match the scene and the request's options
/// (resolution, directions, conserve, scheme); the bounces are the checkpoint's. The
/// returned [`Solved`] holds the relit scene, so that every output (images included) shows
/// the changed lights.
pub fn relight(
    scene: Scene,
    request: &Request,
    checkpoint_path: &Path,
    changes: &Relight,
    hooks: Hooks,
) -> Result<Solved> {
    let groups = scene.light_groups()?;
    let factors = changes.factors(&groups)?;
    let t = std::time::Instant::now();
    let voxels = voxelize(&scene, scene.settings.resolution)?;
    let voxelize_seconds = t.elapsed().as_secs_f64();
    let t = std::time::Instant::now();
    let mut options = request.options(&scene);
    options.light_groups = true;
    // The checkpoint says how many bounces were done; none is added.
    options.bounces = u32::MAX;
    let fingerprint = checkpoint::fingerprint(&voxels, &options);
    let state = checkpoint::read(checkpoint_path, &fingerprint, &options)?;
    options.bounces = state.bounces;
    options.tolerance = None;
    options.remainder = false;
    let solve_hooks = SolveHooks {
        resume: Some(state),
        cancel: hooks.cancel,
        ..SolveHooks::default()
    };
    let solution = solve_with(&voxels, &options, hooks.progress, solve_hooks)?.relit(&factors)?;
    let scene = relight::relit_scene(scene, &groups, &factors);
    let voxels = voxels
        .with_emission(&scene.materials)
        .with_light(scene.sky, scene.sun);
    Ok(Solved {
        seconds: Seconds {
            voxelize: voxelize_seconds,
            solve: t.elapsed().as_secs_f64(),
            total: 0.0,
        },
        scene,
        voxels,
        solution,
        estimated_bytes: 0,
        resumed_at: Some(options.bounces),
        warnings: Vec::new(),
    })
}

impl Solved {
    /// This solve relit by `changes`, in memory: the same as [`relight`] from its
    /// checkpoint, for a solve made with [`Request::light_groups`]. No sweep, no shadow
    /// ray; the relit scene's emitters, sky and sun are scaled too.
    pub fn relit(&self, changes: &Relight) -> Result<Solved> {
        let Some(groups) = self.solution.groups().and(self.voxels.light_groups()) else {
            return Err(Error::input(format!(
                "{}: relight: the solve kept no light groups (solve with --light-groups)",
                self.scene.name
            )));
        };
        let t = Instant::now();
        let factors = changes.factors(groups)?;
        let solution = self.solution.relit(&factors)?;
        let scene = relight::relit_scene(self.scene.clone(), groups, &factors);
        let voxels = self
            .voxels
            .clone()
            .with_emission(&scene.materials)
            .with_light(scene.sky, scene.sun);
        Ok(Solved {
            seconds: Seconds {
                voxelize: 0.0,
                solve: t.elapsed().as_secs_f64(),
                total: 0.0,
            },
            scene,
            voxels,
            solution,
            estimated_bytes: self.estimated_bytes,
            resumed_at: self.resumed_at,
            warnings: Vec::new(),
        })
    }
}

/// Run `work` on a rayon pool of `threads` threads (all cores when `None`), so that the
/// library's parallel loops use that many.
pub fn with_threads<T: Send>(
    threads: Option<usize>,
    work: impl FnOnce() -> Result<T> + Send,
) -> Result<T> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads.unwrap_or(0))
        .build()
        .map_err(|e| Error::Other(format!("cannot start the worker threads: {e}")))?;
    pool.install(work)
}
