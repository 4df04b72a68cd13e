//! The direct scheme: small emitters' light by shadow rays, against analytic answers,
//! against the plain scheme, and for leaks.

mod common;

use common::*;
use glam::DVec3;
use voxrad::scene::Scene;
use voxrad::transport::options::{Scheme, SolveOptions};
use voxrad::transport::progress::NoProgress;
use voxrad::transport::solution::Solution;
use voxrad::transport::solve::solve;
use voxrad::voxels::model::VoxelScene;
use voxrad::voxels::voxelize::voxelize;

fn direct(directions: u32, bounces: u32) -> SolveOptions {
    SolveOptions {
        scheme: Scheme::Direct,
        ..SolveOptions::new(directions, bounces)
    }
}

/// Shadow rays test the scene's triangles, or, for scenes of voxel solids (which have
/// none), walk the voxels: `walk` forces the second on a scene of triangles.
fn run_rays(
    scene: &Scene,
    resolution: u32,
    options: SolveOptions,
    walk: bool,
) -> (VoxelScene, Solution) {
    let mut vs = voxelize(scene, resolution).expect("voxelise");
    if walk {
        vs = vs.without_occluders();
    }
    let sol = solve(&vs, &options, &NoProgress).expect("solve");
    (vs, sol)
}

/// Form factor from a point to the rectangle `[x0, x1] x [y0, y1]` of a parallel plane at
/// height `c`, the point below the origin (Howell's catalogue B-3, by inclusion-exclusion
/// of the corner formula).
fn point_to_rectangle(x0: f64, x1: f64, y0: f64, y1: f64, c: f64) -> f64 {
    let corner = |x: f64, y: f64| {
        let (a, b) = (x.abs() / c, y.abs() / c);
        let (sa, sb) = ((1.0 + a * a).sqrt(), (1.0 + b * b).sqrt());
        let f =
            (a / sa * (b / sa).atan() + b / sb * (a / sb).atan()) / (2.0 * std::f64::consts::PI);
        f * x.signum() * y.signum()
    };
    corner(x1, y1) - corner(x0, y1) - corner(x1, y0) + corner(x0, y0)
}

/// A black 4 x 4 floor under a 0.4 x 0.4 lamp of exitance 1 at height 1, facing down.
fn lamp_over_floor() -> (Scene, u32) {
    let mut s = Scene::new("lamp over floor");
    let floor = s.add_material("floor", [0.0; 3], [0.0; 3]);
    let lamp = s.add_material("lamp", [0.0; 3], [1.0; 3]);
    s.add_quad(square(DVec3::ZERO, DVec3::Z, 4.0), floor, false);
    s.add_quad(square(DVec3::Z, -DVec3::Z, 0.4), lamp, false);
    (s, floor)
}

/// Largest and mean relative error of the floor's irradiance against the analytic one,
/// over the floor voxels within 1.5 of the lamp's axis.
fn floor_errors(options: SolveOptions, walk: bool) -> (f64, f64) {
    let (scene, floor) = lamp_over_floor();
    let (vs, sol) = run_rays(&scene, 64, options, walk);
    let (mut worst, mut sum, mut count) = (0.0f64, 0.0, 0);
    for (i, v) in vs.voxels().iter().enumerate() {
        if v.material.front() != floor || v.area[0] <= 0.0 {
            continue;
        }
        let p = vs.grid().center(v.pos);
        if p.x.abs() > 1.5 || p.y.abs() > 1.5 {
            continue;
        }
        let exact = point_to_rectangle(-0.2 - p.x, 0.2 - p.x, -0.2 - p.y, 0.2 - p.y, 1.0);
        let got = sol.irradiance()[2 * i][0] as f64;
        worst = worst.max((got - exact).abs() / exact);
        sum += (got - exact) / exact;
        count += 1;
    }
    (worst, sum / count as f64)
}

#[test]
fn direct_light_matches_the_point_to_rectangle_form_factor() {
    // Rays aimed at the lamp's triangles: unbiased, only the shadow rays' noise is left.
    let (worst, bias) = floor_errors(direct(600, 1), false);
    assert!(
        worst < 0.03,
        "direct scheme on triangles: worst error {worst}"
    );
    assert!(
        bias.abs() < 0.002,
        "direct scheme on triangles: mean error {bias}"
    );
    // Aimed at its voxels, whose centres blur its outline by half a voxel.
    let (voxels, _) = floor_errors(direct(600, 1), true);
    assert!(
        voxels < 0.03,
        "direct scheme on voxels: worst error {voxels}"
    );
    // The plain scheme sees the lamp through few of its 600 directions: the test can fail.
    let (plain, _) = floor_errors(SolveOptions::new(600, 1), false);
    assert!(
        plain > 4.0 * voxels.max(worst),
        "plain {plain} vs direct {voxels}"
    );
}

#[test]
fn the_scheme_is_used_only_for_small_emitters() {
    let (scene, _) = lamp_over_floor();
    let (_, sol) = run_with(&scene, 32, direct(200, 1));
    assert_eq!(
        sol.shadow_rays(),
        voxrad::transport::options::DEFAULT_SHADOW_RAYS
    );
    // Every wall of a furnace emits: the lines carry it, and it stays exact.
    let (vs, sol) = run_with(&furnace(1.0, 0.5), 12, direct(300, 3));
    assert_eq!(sol.shadow_rays(), 0);
    let expected = 1.0 + 0.5 + 0.25 + 0.125;
    for (i, v) in vs.voxels().iter().enumerate() {
        if v.area[0] > 0.0 {
            let b = sol.radiosity()[2 * i][0];
            assert!((b - expected).abs() < 1e-4, "furnace voxel {i}: {b}");
        }
    }
    // The plain scheme never shoots them.
    let (_, sol) = run_with(&scene, 32, SolveOptions::new(200, 1));
    assert_eq!(sol.shadow_rays(), 0);
}

#[test]
fn shadow_rays_do_not_pass_walls() {
    // A small lamp, a wall of each orientation, a receiver behind it.
    for n in wall_normals() {
        let lamp_and_receiver = |s: &mut Scene| {
            let e = s.add_material("lamp", [0.5; 3], [10.0; 3]);
            let r = s.add_material("receiver", [0.5; 3], [0.0; 3]);
            s.add_quad(square(-n * 0.4, n, 0.15), e, false);
            s.add_quad(square(n * 0.4, -n, 1.0), r, false);
            r
        };
        // Without a wall, the receiver is lit.
        let mut open = Scene::new("open");
        let r = lamp_and_receiver(&mut open);
        let (vs, sol) = run_with(&open, 24, direct(300, 1));
        assert!(max_irradiance(&vs, &sol, r) > 0.0);
        for two_sided in [false, true] {
            for facing in [n, -n] {
                let mut s = Scene::new("leak");
                let r = lamp_and_receiver(&mut s);
                let w = s.add_material("wall", [0.8; 3], [0.0; 3]);
                s.add_quad(square(DVec3::ZERO, facing, 3.0), w, two_sided);
                for (res, walk) in [(24, false), (37, false), (24, true), (37, true)] {
                    let (vs, sol) = run_rays(&s, res, direct(300, 3), walk);
                    assert!(sol.shadow_rays() > 0, "the lamp is small");
                    let leaked = max_irradiance(&vs, &sol, r);
                    assert_eq!(leaked, 0.0, "normal {n}, facing {facing}, res {res}");
                    // The test can fail: the wall's side towards the lamp is lit.
                    if two_sided || facing == -n {
                        assert!(max_irradiance(&vs, &sol, w) > 0.0, "normal {n}: wall dark");
                    }
                }
            }
        }
    }
}

#[test]
fn closed_box_keeps_a_small_lamp_out() {
    let mut s = Scene::new("box");
    let e = s.add_material("lamp", [0.5; 3], [10.0; 3]);
    let shell = s.add_material("shell", [0.7; 3], [0.0; 3]);
    let inner = s.add_material("inner", [0.7; 3], [0.0; 3]);
    s.add_box(DVec3::ZERO, DVec3::ONE, shell);
    s.add_box(DVec3::splat(0.3), DVec3::splat(0.7), inner);
    s.add_quad(
        square(
            DVec3::new(1.5, 1.4, 0.5),
            DVec3::new(-1.0, -1.0, 0.2).normalize(),
            0.2,
        ),
        e,
        false,
    );
    for (res, walk) in [(20, false), (33, false), (20, true), (33, true)] {
        let (vs, sol) = run_rays(&s, res, direct(600, 3), walk);
        assert!(sol.shadow_rays() > 0);
        assert_eq!(max_irradiance(&vs, &sol, inner), 0.0, "resolution {res}");
        assert!(max_irradiance(&vs, &sol, shell) > 0.0);
    }
}

#[test]
fn direct_light_lands_exactly_where_the_lamp_sends_it() {
    // A closed room, every surface black: after one bounce it has absorbed all the lamp
    // emitted, and only the shadow rays brought it.
    let mut room = closed_room();
    for m in &mut room.materials {
        m.reflectance = [0.0; 3];
    }
    for (res, walk) in [(24, false), (40, false), (24, true), (40, true)] {
        let (vs, sol) = run_rays(&room, res, direct(300, 1), walk);
        assert!(sol.shadow_rays() > 0, "the lamp is 1.5 % of the walls");
        let pb = sol.power_balance(&vs);
        let rel = (pb.absorbed[0] - pb.emitted[0]).abs() / pb.emitted[0];
        assert!(
            rel < 0.01,
            "resolution {res}: absorbed {} of {}",
            pb.absorbed[0],
            pb.emitted[0]
        );
    }
}

#[test]
fn direct_light_agrees_with_the_conserving_plain_scheme() {
    // The closed room's first bounce: the lines conserve energy only when balanced
    // (`--conserve`), and many of them are needed to see a small lamp smoothly; the
    // shadow rays get the same mean with few directions. The unbalanced plain scheme is
    // about 3 % high here, which the direct scheme does not inherit. Since lines pass
    // beyond the lamp's free rim, the balanced walls come out 1.2 % above the direct
    // light (0.04 % before): balancing pushes into the receivers what rims withhold
    // (docs/validation.md), while the plain scheme's walls moved from 7 to 10 % under the
    // exact form factor of such a lamp to 0 to 3 %.
    let room = closed_room();
    let (vs, conserving) = run_conserving(&room, 32, 12000, 1);
    let (_, exact) = run_with(&room, 32, direct(1000, 1));
    for m in 0..2 {
        for c in 0..3 {
            let a = mean_irradiance_channel(&vs, &conserving, m, c);
            let b = mean_irradiance_channel(&vs, &exact, m, c);
            assert!(
                (a - b).abs() < 0.015 * a,
                "material {m}, channel {c}: conserving plain {a}, direct {b}"
            );
        }
    }
}

#[test]
fn direct_light_does_not_depend_on_the_thread_count() {
    let (scene, _) = lamp_over_floor();
    let vs = voxrad::voxels::voxelize::voxelize(&scene, 40).unwrap();
    let on = |threads| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| {
                voxrad::transport::solve::solve(
                    &vs,
                    &direct(200, 2),
                    &voxrad::transport::progress::NoProgress,
                )
                .unwrap()
            })
    };
    let one = on(1);
    assert_eq!(one.irradiance(), on(3).irradiance());
}

/// The first gather of the direct scheme carries B(0) - E = 0: with no sky to measure and
/// another bounce to come, it is skipped, and nothing changes but the time.
#[test]
fn the_first_gather_of_nothing_is_skipped() {
    let vs = voxelize(&Scene::builtin("cornell").unwrap(), 16).unwrap();
    let total = |bounces: u32| {
        let t = Count::new();
        let sol = solve(&vs, &direct(200, bounces), &t).unwrap();
        assert!(sol.shadow_rays() > 0);
        (t.1.into_inner(), sol)
    };
    let pairs = voxrad::geom::directions::DirectionSet::with_at_least(200)
        .pairs
        .len() as u64;
    let ((one, first), (two, _), (three, _)) = (total(1), total(2), total(3));
    // One bounce sweeps once (to measure the escape); two sweep once too; three twice.
    assert_eq!(one, two);
    assert_eq!(three - two, pairs);
    // The two-bounce solve's first state is the one-bounce solution, bit for bit, and its
    // escape weights, measured by the second bounce's pass, are the first's.
    let (second, states) = solve_keeping(&vs, &direct(200, 2), None);
    assert_eq!(states[0].radiosity, first.radiosity());
    assert_eq!(states[0].irradiance, first.irradiance());
    assert_eq!(second.escape(), first.escape());
    assert!(
        first.escape().iter().any(|&e| e > 0.0),
        "the open front escapes"
    );
    // That first state, saved before any pass measured the escape, resumed with no
    // bounce left: the escape is measured all the same.
    assert!(states[0].escape_weight.iter().all(|&e| e == 0.0));
    let (finished, _) = solve_keeping(&vs, &direct(200, 1), Some(states[0].clone()));
    assert_eq!(finished.radiosity(), first.radiosity());
    assert_eq!(finished.escape(), first.escape());
    // A tolerance never stops on the bounce that measured nothing.
    let tolerant = SolveOptions {
        tolerance: Some(0.99),
        ..direct(200, 5)
    };
    let stopped = solve(&vs, &tolerant, &NoProgress).unwrap();
    assert!(stopped.bounces() >= 2, "{}", stopped.bounces());
    assert_eq!(stopped.escape(), first.escape());
}
