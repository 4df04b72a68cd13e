//! Stopping and resuming a solve: the state after bounce k, continued, gives the
//! uninterrupted solution bit for bit, also through a checkpoint file.

mod common;

use std::sync::atomic::{AtomicU64, Ordering};

use common::{Count, solve_keeping};
use voxrad::scene::Scene;
use voxrad::transport::checkpoint;
use voxrad::transport::hooks::SolveHooks;
use voxrad::transport::options::{Scheme, SolveOptions};
use voxrad::transport::progress::{NoProgress, Progress};
use voxrad::transport::solution::Solution;
use voxrad::transport::solve::{solve, solve_with};
use voxrad::transport::state::SolverState;
use voxrad::voxels::model::VoxelScene;
use voxrad::voxels::voxelize::voxelize;

fn cornell() -> VoxelScene {
    voxelize(&Scene::builtin("cornell").unwrap(), 16).unwrap()
}

fn options(conserve: bool, bounces: u32) -> SolveOptions {
    SolveOptions {
        conserve,
        ..SolveOptions::new(200, bounces)
    }
}

/// The same with the direct scheme (shadow rays towards the Cornell lamp).
fn direct(conserve: bool, bounces: u32) -> SolveOptions {
    SolveOptions {
        scheme: Scheme::Direct,
        ..options(conserve, bounces)
    }
}

fn assert_same(a: &Solution, b: &Solution) {
    assert_eq!(a.radiosity(), b.radiosity());
    assert_eq!(a.irradiance(), b.irradiance());
    assert_eq!(a.escape(), b.escape());
    assert_eq!(a.bounce_flux(), b.bounce_flux());
    assert_eq!((a.directions(), a.bounces()), (b.directions(), b.bounces()));
    // Regression: a resume with no bounce left reported 0 shadow rays.
    assert_eq!(a.shadow_rays(), b.shadow_rays());
    // Regression: ... and handed on no direct light, so its render interpolated it.
    assert_eq!(a.direct(), b.direct());
}

#[test]
fn resumed_solve_is_bit_exact() {
    let vs = cornell();
    for (conserve, o) in [false, true]
        .into_iter()
        .flat_map(|c| [(c, options(c, 4)), (c, direct(c, 4))])
    {
        let full = solve(&vs, &o, &NoProgress).unwrap();
        let (watched, states) = solve_keeping(&vs, &o, None);
        assert_same(&full, &watched);
        let counts: Vec<u32> = states.iter().map(|s| s.bounces).collect();
        // With conserve, the balancing is saved too (bounce 0).
        let expect: Vec<u32> = if conserve {
            vec![0, 1, 2, 3, 4]
        } else {
            vec![1, 2, 3, 4]
        };
        assert_eq!(counts, expect, "conserve {conserve}");
        for state in states {
            let k = state.bounces;
            let (resumed, later) = solve_keeping(&vs, &o, Some(state));
            assert_same(&full, &resumed);
            assert_eq!(
                later.iter().map(|s| s.bounces).collect::<Vec<_>>(),
                (k + 1..=4).collect::<Vec<_>>()
            );
        }
    }
}

#[test]
fn progress_counts_only_the_work_left() {
    let vs = cornell();
    let o = options(true, 4);
    let (_, states) = solve_keeping(&vs, &o, None);
    let run = |resume| {
        let count = Count(AtomicU64::new(0), AtomicU64::new(0));
        let hooks = SolveHooks {
            resume,
            on_state: None,
            ..SolveHooks::default()
        };
        solve_with(&vs, &o, &count, hooks).unwrap();
        (count.0.into_inner(), count.1.into_inner())
    };
    let (done, total) = run(None);
    assert_eq!(done, total);
    // 4 bounces and 7 balancing passes from scratch; 1 bounce after bounce 3.
    let (done3, total3) = run(Some(states[3].clone()));
    assert_eq!(done3, total3);
    assert_eq!(total3 * 11, total);
    // Nothing left: no pass, no report.
    assert_eq!(run(Some(states[4].clone())), (0, 0));
}

/// Records every report.
struct Reports(std::sync::Mutex<Vec<(u64, u64)>>);
impl Progress for Reports {
    fn report(&self, done: u64, total: u64) {
        self.0.lock().unwrap().push((done, total));
    }
}

#[test]
fn progress_comes_often_enough_for_an_eta() {
    // An ETA needs many steps per bounce: a big scene's bounce can take minutes.
    let vs = cornell();
    let reports = Reports(std::sync::Mutex::new(Vec::new()));
    solve(&vs, &SolveOptions::new(1000, 2), &reports).unwrap();
    let mut reports = reports.0.into_inner().unwrap();
    assert!(reports.len() >= 2 * 32, "{} reports", reports.len());
    let total = reports[0].1;
    assert!(reports.iter().all(|r| r.1 == total));
    // Reports from several threads may arrive out of order, but none is lost.
    reports.sort();
    assert_eq!(reports.last().unwrap().0, total);
    assert!(reports.windows(2).all(|w| w[0].0 < w[1].0));
}

#[test]
fn checkpoint_file_resumes_bit_exactly() {
    let vs = cornell();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("ck.bin");
    for conserve in [false, true] {
        let o = options(conserve, 3);
        let fp = checkpoint::fingerprint(&vs, &o);
        let full = solve(&vs, &o, &NoProgress).unwrap();
        let mut save = |s: &SolverState| {
            if s.bounces == 1 {
                checkpoint::write(&path, &fp, s)?;
            }
            Ok(())
        };
        let hooks = SolveHooks {
            resume: None,
            on_state: Some(&mut save),
            ..SolveHooks::default()
        };
        solve_with(&vs, &options(conserve, 1), &NoProgress, hooks).unwrap();
        let state = checkpoint::read(&path, &fp, &o).unwrap();
        assert_eq!(state.bounces, 1);
        let hooks = SolveHooks {
            resume: Some(state),
            on_state: None,
            ..SolveHooks::default()
        };
        assert_same(&full, &solve_with(&vs, &o, &NoProgress, hooks).unwrap());
        // Another direction count or another scene is refused.
        let other = checkpoint::fingerprint(
            &vs,
            &SolveOptions {
                directions: 500,
                ..o
            },
        );
        let e = checkpoint::read(&path, &other, &o).unwrap_err();
        assert!(e.is_input() && e.to_string().contains("directions"), "{e}");
        let furnace = voxelize(&Scene::builtin("furnace").unwrap(), 16).unwrap();
        let other = checkpoint::fingerprint(&furnace, &o);
        assert!(checkpoint::read(&path, &other, &o).unwrap_err().is_input());
    }
}

#[test]
fn a_failing_hook_stops_the_solve() {
    let vs = cornell();
    let mut calls = 0;
    let mut fail = |_: &SolverState| {
        calls += 1;
        Err(voxrad::Error::Other("disk full".into()))
    };
    let hooks = SolveHooks {
        resume: None,
        on_state: Some(&mut fail),
        ..SolveHooks::default()
    };
    let e = solve_with(&vs, &options(false, 5), &NoProgress, hooks).unwrap_err();
    assert!(e.to_string().contains("disk full"));
    assert_eq!(calls, 1);
}

#[test]
fn a_state_of_the_wrong_size_is_refused() {
    let vs = cornell();
    let (_, states) = solve_keeping(&vs, &options(false, 2), None);
    let mut bad = states[0].clone();
    bad.radiosity.pop();
    let hooks = SolveHooks {
        resume: Some(bad),
        on_state: None,
        ..SolveHooks::default()
    };
    let e = solve_with(&vs, &options(false, 2), &NoProgress, hooks).unwrap_err();
    assert!(e.is_input() && e.to_string().contains("radiosity"), "{e}");
    // A state made without conserve cannot continue a conserving solve.
    let hooks = SolveHooks {
        resume: Some(states[0].clone()),
        on_state: None,
        ..SolveHooks::default()
    };
    assert!(solve_with(&vs, &options(true, 2), &NoProgress, hooks).is_err());
}

/// A progress report that sets the cancel flag once `after` units are done.
struct CancelAfter<'a> {
    after: u64,
    flag: &'a std::sync::atomic::AtomicBool,
    seen: AtomicU64,
}

impl Progress for CancelAfter<'_> {
    fn report(&self, done: u64, _total: u64) {
        self.seen.fetch_max(done, Ordering::Relaxed);
        if done >= self.after {
            self.flag.store(true, Ordering::Relaxed);
        }
    }
}

#[test]
fn a_cancelled_solve_stops_within_a_pass() {
    let vs = voxelize(&Scene::builtin("cornell").unwrap(), 24).unwrap();
    for options in [options(false, 50), options(true, 50), direct(false, 50)] {
        let flag = std::sync::atomic::AtomicBool::new(false);
        let pairs = voxrad::geom::directions::DirectionSet::with_at_least(200)
            .pairs
            .len() as u64;
        // Set after the first pass's last pair: the next bounce must not finish.
        let progress = CancelAfter {
            after: pairs,
            flag: &flag,
            seen: AtomicU64::new(0),
        };
        let hooks = SolveHooks {
            cancel: Some(&flag),
            ..SolveHooks::default()
        };
        let err = solve_with(&vs, &options, &progress, hooks).unwrap_err();
        assert!(matches!(err, voxrad::Error::Cancelled), "{err:?}");
        let seen = progress.seen.load(Ordering::Relaxed);
        assert!(
            seen < 3 * pairs,
            "{seen} units done after the flag, {pairs} a pass"
        );
    }
    // Set before the start: nothing is swept.
    let flag = std::sync::atomic::AtomicBool::new(true);
    let hooks = SolveHooks {
        cancel: Some(&flag),
        ..SolveHooks::default()
    };
    let err = solve_with(&vs, &options(false, 5), &NoProgress, hooks).unwrap_err();
    assert!(matches!(err, voxrad::Error::Cancelled));
}
