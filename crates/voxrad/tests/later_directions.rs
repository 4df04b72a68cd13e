//! A coarser sphere for the light reflected twice or more (`SolveOptions::later_directions`):
//! each set's receivers normalised (the furnace stays exact), the same answer from both
//! solvers, the first two bounces untouched, the sky kept, and resumes bit for bit across
//! the switch of sets.

mod common;

use std::sync::atomic::AtomicU64;

use common::*;
use glam::DVec3;
use voxrad::geom::directions::DirectionSet;
use voxrad::scene::{Scene, Sky};
use voxrad::transport::checkpoint;
use voxrad::transport::hooks::SolveHooks;
use voxrad::transport::options::{Scheme, SolveOptions};
use voxrad::transport::progress::NoProgress;
use voxrad::transport::reference::solve_reference;
use voxrad::transport::solution::Solution;
use voxrad::transport::solve::{solve, solve_with};
use voxrad::transport::state::SolverState;
use voxrad::voxels::voxelize::voxelize;

fn later(directions: u32, later: u32, bounces: u32) -> SolveOptions {
    SolveOptions {
        later_directions: Some(later),
        ..SolveOptions::new(directions, bounces)
    }
}

fn largest(s: &Solution) -> f32 {
    s.radiosity()
        .iter()
        .flatten()
        .fold(1e-6f32, |m, x| m.max(x.abs()))
}

#[test]
fn the_furnace_stays_exact_with_a_coarse_later_sphere() {
    let (e, rho) = (1.0f32, 0.6f32);
    let scene = furnace(e, rho);
    for k in 0..=6u32 {
        let (vs, sol) = run_with(&scene, 14, later(600, 40, k));
        let expect = e as f64 * (1.0 - (rho as f64).powi(k as i32 + 1)) / (1.0 - rho as f64);
        for (i, v) in vs.voxels().iter().enumerate() {
            let b = sol.radiosity()[2 * i][0] as f64;
            assert!(
                (b - expect).abs() <= 0.005 * expect,
                "bounce {k}: voxel {:?} has B = {b}, expected {expect}",
                v.pos
            );
        }
    }
}

#[test]
fn both_solvers_agree_and_the_first_two_bounces_are_untouched() {
    let vs = voxelize(&Scene::builtin("cornell").unwrap(), 16).unwrap();
    for scheme in [Scheme::Plain, Scheme::Direct] {
        let coarse = SolveOptions {
            scheme,
            ..later(300, 40, 3)
        };
        let fast = solve(&vs, &coarse, &NoProgress).unwrap();
        let slow = solve_reference(&vs, &coarse).unwrap();
        let scale = largest(&slow);
        for (x, y) in fast.radiosity().iter().zip(slow.radiosity()) {
            for c in 0..3 {
                assert!((x[c] - y[c]).abs() <= 1e-5 * scale, "{x:?} vs {y:?}");
            }
        }
        let sphere = DirectionSet::with_at_least(40).len();
        assert_eq!(fast.later_directions(), Some(sphere));
        assert_eq!(slow.later_directions(), Some(sphere));
        // The later bounces did use another sphere: the answer moved, a little.
        let full = solve(
            &vs,
            &SolveOptions {
                later_directions: None,
                ..coarse
            },
            &NoProgress,
        )
        .unwrap();
        assert_eq!(full.later_directions(), None);
        let moved = fast
            .radiosity()
            .iter()
            .zip(full.radiosity())
            .map(|(a, b)| (0..3).map(|c| (a[c] - b[c]).abs()).fold(0.0, f32::max))
            .fold(0.0, f32::max);
        assert!(
            moved > 1e-4 * scale && moved < 0.2 * scale,
            "{scheme:?}: moved {moved} of {scale}"
        );
        // Two bounces never reach the later set: bit for bit the full solve.
        let two =
            |o: SolveOptions| solve(&vs, &SolveOptions { bounces: 2, ..o }, &NoProgress).unwrap();
        let (a, b) = (
            two(coarse),
            two(SolveOptions {
                later_directions: None,
                ..coarse
            }),
        );
        assert_eq!(a.radiosity(), b.radiosity());
        assert_eq!(a.irradiance(), b.irradiance());
        assert_eq!(a.escape(), b.escape());
    }
}

#[test]
fn the_sky_stays_as_the_full_sphere_measured_it() {
    // A floor alone under a uniform sky sees only the sky, in every bounce: H = pi L.
    let mut s = Scene::new("floor under the sky");
    let grey = s.add_material("grey", [0.5; 3], [0.0; 3]);
    s.add_quad(
        [
            DVec3::new(0.0, 0.0, 0.0),
            DVec3::new(1.0, 0.0, 0.0),
            DVec3::new(1.0, 1.0, 0.0),
            DVec3::new(0.0, 1.0, 0.0),
        ],
        grey,
        false,
    );
    s.sky = Some(Sky::new([0.8; 3], [0.8; 3], DVec3::Z).unwrap());
    let vs = voxelize(&s, 16).unwrap();
    let full = solve(&vs, &SolveOptions::new(400, 3), &NoProgress).unwrap();
    let coarse = solve(&vs, &later(400, 30, 3), &NoProgress).unwrap();
    assert_eq!(
        coarse.later_directions(),
        Some(DirectionSet::with_at_least(30).len())
    );
    let expect = std::f32::consts::PI * 0.8;
    for (i, v) in vs.voxels().iter().enumerate() {
        let k = 2 * i + usize::from(v.normal.z < 0.0);
        let (a, b) = (full.irradiance()[k][0], coarse.irradiance()[k][0]);
        assert!((a - expect).abs() < 1e-3 * expect, "full: {a} vs {expect}");
        assert_eq!(a, b, "voxel {:?}", v.pos);
    }
}

#[test]
fn options_that_cannot_be_honoured_are_refused() {
    let vs = voxelize(&Scene::builtin("cornell").unwrap(), 12).unwrap();
    for (options, what) in [
        (
            later(200, 200, 2),
            "fewer than the directions (200), got 200",
        ),
        (later(200, 0, 2), "fewer than the directions (200), got 0"),
        (
            SolveOptions {
                conserve: true,
                ..later(200, 50, 2)
            },
            "conserve",
        ),
    ] {
        let e = solve(&vs, &options, &NoProgress).unwrap_err();
        assert!(e.is_input() && e.to_string().contains(what), "{e}");
        let e = solve_reference(&vs, &options).unwrap_err();
        assert!(e.is_input(), "{e}");
    }
    // Asking for fewer directions that round up to the same sphere: one set.
    let full = DirectionSet::with_at_least(200).len() as u32;
    let same = solve(&vs, &later(full, full - 1, 2), &NoProgress).unwrap();
    if DirectionSet::with_at_least(full - 1).len() as u32 == full {
        assert_eq!(same.later_directions(), None);
    }
}

#[test]
fn resumes_bit_for_bit_across_the_switch_of_spheres() {
    let vs = voxelize(&Scene::builtin("cornell").unwrap(), 16).unwrap();
    let o = later(300, 40, 4);
    let whole = solve(&vs, &o, &NoProgress).unwrap();
    let (_, states) = solve_keeping(&vs, &o, None);
    assert_eq!(states.len(), 4);
    let pairs = |n: u32| DirectionSet::with_at_least(n).pairs.len() as u64;
    for state in states {
        let k = state.bounces;
        let count = Count(AtomicU64::new(0), AtomicU64::new(0));
        let hooks = SolveHooks {
            resume: Some(state),
            ..SolveHooks::default()
        };
        let resumed = solve_with(&vs, &o, &count, hooks).unwrap();
        assert_eq!(resumed.radiosity(), whole.radiosity(), "from bounce {k}");
        assert_eq!(resumed.irradiance(), whole.irradiance(), "from bounce {k}");
        assert_eq!(resumed.escape(), whole.escape(), "from bounce {k}");
        assert_eq!(
            resumed.bounce_flux(),
            whole.bounce_flux(),
            "from bounce {k}"
        );
        // The work left: the full sphere's pairs for bounce 2, the later one's after it.
        let (done, total) = (count.0.into_inner(), count.1.into_inner());
        let left = u64::from(k < 2) * pairs(300) + (4 - u64::from(k.max(2))) * pairs(40);
        assert_eq!((done, total), (left, left), "from bounce {k}");
    }
    let count = Count(AtomicU64::new(0), AtomicU64::new(0));
    solve(&vs, &o, &count).unwrap();
    assert_eq!(count.1.into_inner(), 2 * pairs(300) + 2 * pairs(40));
    // A checkpoint of a run with the later sphere does not resume one without it.
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("ck.bin");
    let fp = checkpoint::fingerprint(&vs, &o);
    let state = whole_state(&vs, &o);
    checkpoint::write(&path, &fp, &state).unwrap();
    let plain = SolveOptions {
        later_directions: None,
        ..o
    };
    let other = checkpoint::fingerprint(&vs, &plain);
    assert_ne!(fp.hash, other.hash);
    assert!(
        checkpoint::read(&path, &other, &plain)
            .unwrap_err()
            .is_input()
    );
    let read = checkpoint::read(&path, &fp, &o).unwrap();
    assert_eq!(read, state);
    assert!(!read.step.is_empty());
    // Resumed from the file, bit for bit.
    let hooks = SolveHooks {
        resume: Some(read),
        ..SolveHooks::default()
    };
    let resumed = solve_with(&vs, &o, &NoProgress, hooks).unwrap();
    assert_eq!(resumed.radiosity(), whole.radiosity());
}

/// The state after three bounces of `o` (the later set's change kept in it).
fn whole_state(vs: &voxrad::voxels::model::VoxelScene, o: &SolveOptions) -> SolverState {
    let mut first = None;
    let mut keep = |s: &SolverState| {
        if s.bounces == 3 {
            first = Some(s.clone());
        }
        Ok(())
    };
    let hooks = SolveHooks {
        on_state: Some(&mut keep),
        ..SolveHooks::default()
    };
    solve_with(vs, &SolveOptions { bounces: 3, ..*o }, &NoProgress, hooks).unwrap();
    first.unwrap()
}
