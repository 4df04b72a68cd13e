//! The solve: prepare the voxels, gather the sun and the direct light, then iterate
//! the bounces with the line sweep.

use crate::base::error::Result;
use crate::geom::directions::DirectionSet;
use crate::transport::balance::BALANCE_PASSES;
use crate::transport::direct_light::{direct_light, uses_direct};
use crate::transport::hooks::SolveHooks;
use crate::transport::iterate::iterate;
use crate::transport::options::{SolveOptions, check_options};
use crate::transport::prepared::Prepared;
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
pub fn solve(
    scene: &VoxelScene,
    options: &SolveOptions,
    progress: &dyn Progress,
) -> Result<Solution> {
    solve_with(scene, options, progress, SolveHooks::default())
}

/// [`solve`], continuing from a saved state and reporting the state after every bounce.
///
/// Continuing a state from bounce `k` gives bit for bit the solution of an uninterrupted
/// run; `progress` then counts only the work left.
pub fn solve_with(
    scene: &VoxelScene,
    options: &SolveOptions,
    progress: &dyn Progress,
    hooks: SolveHooks,
) -> Result<Solution> {
    check_options(options)?;
    if let Some(state) = &hooks.resume {
        state.check(2 * scene.voxels().len(), options)?;
    }
    let dirs = DirectionSet::with_at_least(options.directions);
    let mut prep = Prepared::new(scene, &dirs);
    let done_bounces = hooks.resume.as_ref().map_or(0, |s| s.bounces);
    let balance_passes = if options.conserve && options.bounces > 0 && hooks.resume.is_none() {
        BALANCE_PASSES
    } else {
        0
    };
    // Even when a resumed solve has no bounce left: the solution hands it on, and a
    // renderer recomputing the direct light at its pixels subtracts it.
    let direct = uses_direct(&prep, options);
    let total_work = ((options.bounces - done_bounces) as u64 + balance_passes)
        * dirs.pairs.len() as u64
        + if direct {
            crate::transport::direct_light::work_units(options.shadow_rays)
        } else {
            0
        };
    let done = std::sync::atomic::AtomicU64::new(0);
    let report = |units| {
        let k = done.fetch_add(units, std::sync::atomic::Ordering::Relaxed) + units;
        progress.report(k, total_work);
    };
    let ticker = Ticker::new(&report, hooks.cancel);
    if let Some(sun) = &scene.sun() {
        // Before the bounces' sweep is allocated: the two never coexist.
        prep.sun = sun_irradiance(&prep, scene.grid().dims, sun)?;
    }
    if direct {
        prep.direct = direct_light(&prep, scene, options, &ticker)?;
    }
    let solution = {
        let mut sweep = LineSweep::new(&prep, scene.grid().dims, &dirs)?;
        let mut pass = |mode: Mode| sweep.pass(&prep, mode, &ticker);
        iterate(&prep, options, dirs.len(), &mut pass, hooks)?
    };
    Ok(Solution {
        direct: std::mem::take(&mut prep.direct),
        ..solution
    })
}
