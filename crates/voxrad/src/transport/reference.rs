//! The reference solver: brute force over voxel x direction.
//!
//! For every voxel side and every direction of the discrete sphere it walks the discrete
//! line from the voxel, voxel by voxel, to the first voxel it meets (passing through the
//! receiver's own plane, as the fast solver does). It knows nothing of slice orders or
//! line tables, so agreeing with it proves the ordering trick. O(I x D x N x side): small
//! scenes only. It is the oracle for every optimisation of the line sweep ([`solve`](crate::transport::solve::solve)).

use rayon::prelude::*;

use crate::Result;
use crate::geom::directions::DirectionSet;
use crate::geom::lines::LineFrame;
use crate::transport::direct_light::{direct_light, uses_direct};
use crate::transport::hooks::SolveHooks;
use crate::transport::iterate::{LaterSet, Sphere, iterate};
use crate::transport::options::{SolveOptions, check_options};
use crate::transport::prepared::{Prepared, inverse_hemisphere_sums};
use crate::transport::progress::Ticker;
use crate::transport::shown::Shown;
use crate::transport::solution::Solution;
use crate::transport::sums::{Mode, PassSums};
use crate::transport::sun::{lit_sides, sun_line};
use crate::voxels::model::VoxelScene;

/// Solve by walking every line from every voxel.
pub fn solve_reference(scene: &VoxelScene, options: &SolveOptions) -> Result<Solution> {
    check_options(options)?;
    let dirs = DirectionSet::with_at_least(options.directions);
    let mut prep = Prepared::new(scene, &dirs);
    if let Some(sun) = &scene.sun() {
        // The sun's line from every voxel, walked to the end: lit when nothing is met,
        // and as far as it passes a convex edge's outline with nothing past it.
        let line = sun_line(sun.direction);
        let towards = line.unit.as_vec3();
        let open: Vec<f32> = (0..2 * scene.voxels().len())
            .map(|k| match prep.receiving(k / 2, towards) {
                Some((side, _))
                    if side == k % 2 && own_end(scene, &prep, k / 2, side, line.v).is_some() =>
                {
                    0.0
                }
                Some((side, cos)) if side == k % 2 => match seen_along(scene, &prep, k / 2, line.v)
                {
                    (None, _) => cos,
                    (Some(q), None) => seen_first(scene, &prep, q, line.v, -towards, k / 2, side)
                        .map_or(0.0, |shown| cos * shown.past),
                    _ => 0.0,
                },
                _ => 0.0,
            })
            .collect();
        prep.sun = lit_sides(&prep, towards, &open, sun);
    }
    if uses_direct(&prep, options) {
        prep.direct = direct_light(&prep, scene, options, &Ticker::silent(), 0..scene.len())?;
    }
    let full: Vec<_> = dirs.all().collect();
    let later_dirs = options.later_set();
    let later: Vec<_> = later_dirs.iter().flat_map(|l| l.all()).collect();
    let n = scene.voxels().len();

    // What each voxel sees in each direction does not change between passes, but the
    // oracle recomputes it anyway: it must stay the plainest possible statement.
    let mut pass = |sphere: Sphere, mode: Mode| {
        let all = match sphere {
            Sphere::Full => &full,
            Sphere::Later => &later,
        };
        let sums = (0..n)
            .into_par_iter()
            .fold(
                || PassSums::new(2 * n),
                |mut sums, i| {
                    for d in all {
                        let view = d.unit.as_vec3();
                        let Some((side, cos)) = prep.receiving(i, view) else {
                            continue;
                        };
                        let w = cos * (d.factor / std::f64::consts::PI) as f32;
                        if let Some(end) = own_end(scene, &prep, i, side, d.v) {
                            sums.add_near(2 * i + side, Some(prep.own_shown(end, side)), w, mode);
                            continue;
                        }
                        let (near, past) = seen_along(scene, &prep, i, d.v);
                        let sky = |sums: &mut PassSums, w: f32| {
                            if let Some(sky) = &prep.sky {
                                let l = sky.radiance(d.unit).map(|c| c * std::f32::consts::PI);
                                sums.add_sky(2 * i + side, 2 * n, l, w);
                            }
                        };
                        let seen = near.map(|q| seen_first(scene, &prep, q, d.v, -view, i, side));
                        if seen.is_none() {
                            sky(&mut sums, w);
                        }
                        let w_past = sums.add_near(2 * i + side, seen, w, mode);
                        if w_past > 0.0 {
                            // What the line sees past a voxel it meets only in part.
                            let beyond = past.map(|q| prep.seen_last(q, -view, i, side));
                            if beyond.is_none() {
                                sky(&mut sums, w_past);
                            }
                            sums.add(2 * i + side, beyond, w_past, mode);
                        }
                    }
                    sums
                },
            )
            .reduce(
                || PassSums::new(2 * n),
                |mut a, b| {
                    a.add_all(&b);
                    a
                },
            );
        Ok(sums)
    };
    let later = later_dirs.as_ref().map(|l| LaterSet {
        directions: l.len(),
        inv_hemisphere: inverse_hemisphere_sums(prep.voxels, l),
    });
    let solution = iterate(
        &prep,
        options,
        dirs.len(),
        &mut pass,
        later,
        SolveHooks::default(),
    )?;
    Ok(Solution {
        direct: std::mem::take(&mut prep.direct),
        ..solution
    })
}

/// The first voxel met from voxel `i` along the discrete line of direction `sigma`, not
/// counting the voxels of `i`'s run (each met voxel [`linked`](Prepared::linked) to the
/// one met before it, `i` first, is passed through), and the first met past that voxel's
/// own run: what the part of the line it leaves uncovered sees.
fn seen_along(
    scene: &VoxelScene,
    prep: &Prepared,
    i: usize,
    sigma: [i32; 3],
) -> (Option<usize>, Option<usize>) {
    let near = next_run(scene, prep, i, sigma);
    (near, near.and_then(|q| next_run(scene, prep, q, sigma)))
}

/// What voxel `q`, met first from receiver side `(i, side)` along `sigma`, shows: on a
/// curved mesh, the part of the line it passes is covered by its run unless the line
/// leaves that run on the receiver's side of it (see [`crate::transport::curved`]).
fn seen_first(
    scene: &VoxelScene,
    prep: &Prepared,
    q: usize,
    sigma: [i32; 3],
    light: glam::Vec3,
    i: usize,
    side: usize,
) -> Option<Shown> {
    let shown = prep.seen(q, light, i, side)?;
    if shown.past == 0.0 || !prep.curved[q] {
        return Some(shown);
    }
    let frame = LineFrame::new(sigma);
    let (far, _) = run_from(scene, prep, q, sigma);
    let exit = frame.next(prep.pos(far).map(i64::from), sigma[frame.d].signum() as i64);
    let front = prep.curved_front(
        q,
        light,
        prep.receiver_offset(q, i, side),
        prep.same_smooth(i, q),
    );
    Some(
        if prep.curved_closed(q, far, exit, scene.find(exit).is_none(), front) {
            prep.close_shown(shown, q, front)
        } else {
            shown
        },
    )
}

/// Where curved receiver side `(i, side)`'s line along `sigma` turns behind its surface
/// on leaving its own run: that run's far end (see [`crate::transport::curved`]).
fn own_end(
    scene: &VoxelScene,
    prep: &Prepared,
    i: usize,
    side: usize,
    sigma: [i32; 3],
) -> Option<usize> {
    if !prep.curved[i] {
        return None;
    }
    let frame = LineFrame::new(sigma);
    let (end, _) = run_from(scene, prep, i, sigma);
    let exit = frame.next(prep.pos(end).map(i64::from), sigma[frame.d].signum() as i64);
    prep.own_turns_back(i, side, end, exit, scene.find(exit).is_none())
        .then_some(end)
}

/// The first voxel from voxel `i` along `sigma` that does not continue the run of the
/// voxel met before it (`i` first).
fn next_run(scene: &VoxelScene, prep: &Prepared, i: usize, sigma: [i32; 3]) -> Option<usize> {
    run_from(scene, prep, i, sigma).1
}

/// The run that voxel `i` starts along `sigma` (each voxel met [`linked`](Prepared::linked)
/// to the one met before it, across empty cells): its last voxel, and the first voxel met
/// past it.
fn run_from(
    scene: &VoxelScene,
    prep: &Prepared,
    i: usize,
    sigma: [i32; 3],
) -> (usize, Option<usize>) {
    let frame = LineFrame::new(sigma);
    let p = prep.pos(i).map(|c| c as i64);
    let key = frame.key(p);
    let step = if sigma[frame.d] > 0 { 1 } else { -1 };
    let len = scene.grid().dims[frame.d] as i64;
    let mut t = p[frame.d] + step;
    let mut previous = i;
    while (0..len).contains(&t) {
        if let Some(q) = scene.find(frame.point(key, t)) {
            if !prep.linked(previous, q, frame.d) {
                return (previous, Some(q));
            }
            previous = q;
        }
        t += step;
    }
    (previous, None)
}
