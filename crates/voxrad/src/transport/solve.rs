//! The solve: prepare the voxels, gather the sun and the direct light, then iterate
//! the bounces with the line sweep.

use crate::base::error::{Error, Result};
use crate::geom::directions::DirectionSet;
use crate::transport::balance::BALANCE_PASSES;
use crate::transport::direct_light::{direct_light, uses_direct};
use crate::transport::hooks::SolveHooks;
use crate::transport::iterate::{LaterSet, Sphere, iterate, skips_first_gather};
use crate::transport::options::{SolveOptions, check_options};
use crate::transport::prepared::{Prepared, inverse_hemisphere_sums};
use crate::transport::progress::{Progress, Ticker};
use crate::transport::solution::Solution;
use crate::transport::sums::Mode;
use crate::transport::sun::sun_irradiance;
use crate::transport::sweep::LineSweep;
use crate::voxels::model::VoxelScene;

/// Solve with the fast line-sweep solver, on the current rayon thread pool.
///
/// The result does not depend on the number of threads: directions are split into a fixed
/// number of chunks whose sums are added in a fixed order.
///
/// ```
/// use voxrad::{NoProgress, Scene, SolveOptions};
///
/// // The furnace: a closed room whose walls emit 1 and reflect 0.5, so B = 2 once
/// // converged; after k bounces B = 2 - 0.5^k.
/// let voxels = voxrad::voxelize(&Scene::builtin("furnace").unwrap(), 12)?;
/// let solution = voxrad::solve(&voxels, &SolveOptions::new(500, 10), &NoProgress)?;
/// let expected = 2.0 - 0.5f32.powi(10);
/// for b in solution.radiosity().iter().step_by(2) {
///     assert!((b[0] - expected).abs() < 1e-3, "{b:?}");
/// }
/// # Ok::<(), voxrad::Error>(())
/// ```
pub fn solve(
    scene: &VoxelScene,
    options: &SolveOptions,
    progress: &dyn Progress,
) -> Result<Solution> {
    solve_with(scene, options, progress, SolveHooks::default())
}

/// [`solve`], continuing from a saved state, reporting the state after every bounce, and
/// stopping or sharing its work with other workers as `hooks` say.
///
/// Continuing a state from bounce `k` gives bit for bit the solution of an uninterrupted
/// run; `progress` then counts only the work left (this worker's share of it).
pub fn solve_with(
    scene: &VoxelScene,
    options: &SolveOptions,
    progress: &dyn Progress,
    hooks: SolveHooks,
) -> Result<Solution> {
    check_options(options)?;
    let SolveHooks {
        resume,
        on_state,
        cancel,
        mut share,
    } = hooks;
    let groups = match options.light_groups {
        true => Some(scene.light_groups().ok_or_else(|| {
            Error::input("--light-groups: the scene has no light (no emitter, sky or sun)")
        })?),
        false => None,
    };
    let group_count = groups.map_or(1, |g| g.len());
    if let Some(state) = &resume {
        state.check(2 * scene.voxels().len(), group_count, options)?;
    }
    let dirs = DirectionSet::with_at_least(options.directions);
    let later_dirs = options.later_set();
    let mut prep = Prepared::new(scene, &dirs);
    prep.ao_reach = options
        .ao_reach
        .map(|d| (d / scene.grid().voxel_size) as f32);
    if let Some(groups) = groups {
        prep = prep.with_groups(scene, groups);
    }
    let n = scene.voxels().len();
    let (pairs, voxels) = match &share {
        Some(share) => (share.pairs(dirs.pairs.len()), share.voxels(n)),
        None => (0..dirs.pairs.len(), 0..n),
    };
    let later_pairs = later_dirs.as_ref().map(|later| match &share {
        Some(share) => share.pairs(later.pairs.len()),
        None => 0..later.pairs.len(),
    });
    let done_bounces = resume.as_ref().map_or(0, |s| s.bounces);
    // Bounces left on the full set (with a later set, the first two) and on the later one.
    let left = options.bounces - done_bounces;
    let (full_bounces, later_bounces) = match later_pairs {
        Some(_) => {
            let full = options.bounces.min(2).saturating_sub(done_bounces);
            (full, left - full)
        }
        None => (left, 0),
    };
    let balance_passes = if options.conserve && options.bounces > 0 && resume.is_none() {
        BALANCE_PASSES
    } else {
        0
    };
    // Even when a resumed solve has no bounce left: the solution hands it on, and a
    // renderer recomputing the direct light at its pixels subtracts it.
    let direct = uses_direct(&prep, options);
    // A grouped state keeps its direct light: a relit or resumed solve needs no shadow ray.
    let stored = (prep.groups > 1)
        .then(|| resume.as_ref().map(|s| s.direct.clone()))
        .flatten()
        .filter(|d| !d.is_empty());
    let units = crate::transport::direct_light::work_units(options.shadow_rays);
    // The direct scheme's first gather, of nothing, is skipped (see `iterate::empty_gather`).
    let skipped = u32::from(skips_first_gather(
        direct && n > 0,
        options.conserve,
        prep.sky.is_some(),
        options.bounces,
        done_bounces,
    ));
    let total_work = ((full_bounces - skipped) as u64 + balance_passes) * pairs.len() as u64
        + later_bounces as u64 * later_pairs.as_ref().map_or(0, |p| p.len() as u64)
        + if direct && stored.is_none() && n > 0 {
            units * voxels.end as u64 / n as u64 - units * voxels.start as u64 / n as u64
        } else {
            0
        };
    let done = std::sync::atomic::AtomicU64::new(0);
    let report = |units| {
        let k = done.fetch_add(units, std::sync::atomic::Ordering::Relaxed) + units;
        progress.report(k, total_work);
    };
    let ticker = Ticker::new(&report, cancel);
    if let Some(sun) = &scene.sun() {
        // Before the bounces' sweep is allocated: the two never coexist.
        prep.sun = sun_irradiance(&prep, scene.grid().dims, sun)?;
    }
    if let (true, Some(stored)) = (direct, stored) {
        prep.direct = stored;
    } else if direct {
        let own = direct_light(&prep, scene, options, &ticker, voxels)?;
        prep.direct = match share.as_mut() {
            Some(share) => share.combine_direct(own)?,
            None => own,
        };
    }
    let solution = {
        // Each set's sweep is made when a pass first needs it, and the full set's is
        // dropped once the later set takes over: the two never coexist.
        let dims = scene.grid().dims;
        let mut full: Option<LineSweep> = None;
        let mut coarse: Option<LineSweep> = None;
        // The visits of the sweeps dropped so far (see `Solution::fast_tier_share`).
        let mut visits = [0u64; 2];
        let count = |visits: &mut [u64; 2], sweep: &Option<LineSweep>| {
            if let Some(sweep) = sweep {
                let [all, fast] = sweep.visits();
                *visits = [visits[0] + all, visits[1] + fast];
            }
        };
        let mut passes = |sphere: Sphere, mode: Mode| {
            let own = match (sphere, &later_dirs, &later_pairs) {
                (Sphere::Later, Some(later), Some(later_pairs)) => {
                    count(&mut visits, &full);
                    full = None;
                    if coarse.is_none() {
                        coarse = Some(LineSweep::new(&prep, dims, later)?);
                    }
                    let sweep = coarse.as_mut().expect("made above");
                    sweep.pass(&prep, later_pairs.clone(), mode, &ticker)?
                }
                _ => {
                    if full.is_none() {
                        full = Some(LineSweep::new(&prep, dims, &dirs)?);
                    }
                    let sweep = full.as_mut().expect("made above");
                    sweep.pass(&prep, pairs.clone(), mode, &ticker)?
                }
            };
            match share.as_mut() {
                Some(share) => share.combine(own),
                None => Ok(own),
            }
        };
        let hooks = SolveHooks {
            resume,
            on_state,
            cancel,
            share: None,
        };
        let later = later_dirs.as_ref().map(|l| LaterSet {
            directions: l.len(),
            inv_hemisphere: inverse_hemisphere_sums(prep.voxels, l),
        });
        let solution = iterate(&prep, options, dirs.len(), &mut passes, later, hooks)?;
        count(&mut visits, &full);
        count(&mut visits, &coarse);
        Solution {
            sweep_visits: visits,
            ..solution
        }
    };
    let solution = Solution {
        direct: std::mem::take(&mut prep.direct),
        sun: std::mem::take(&mut prep.sun),
        ..solution
    };
    Ok(match groups {
        Some(groups) => solution.with_groups(groups),
        None => solution,
    })
}
