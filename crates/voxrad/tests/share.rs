//! A solve shared by several workers (WorkShare), as a cluster driver runs one: three
//! threads standing for three ranks, each sweeping its share of every pass, give every
//! worker the same solution, and the one-process solution to float rounding.

use std::ops::Range;
use std::sync::{Barrier, Mutex};

use voxrad::Result;
use voxrad::scene::Scene;
use voxrad::transport::hooks::{SolveHooks, WorkShare};
use voxrad::transport::options::{Scheme, SolveOptions};
use voxrad::transport::progress::NoProgress;
use voxrad::transport::solution::Solution;
use voxrad::transport::solve::{solve, solve_with};
use voxrad::transport::sums::PassSums;
use voxrad::voxels::model::VoxelScene;
use voxrad::voxels::voxelize::voxelize;

/// What the workers put down for each other: one slot a worker, read in rank order.
struct Hub {
    sums: Mutex<Vec<Option<PassSums>>>,
    direct: Mutex<Vec<Option<Vec<[f32; 3]>>>>,
    barrier: Barrier,
}

struct Worker<'a> {
    rank: usize,
    ranks: usize,
    hub: &'a Hub,
}

/// `rank`'s contiguous part of `n` items.
fn part(rank: usize, ranks: usize, n: usize) -> Range<usize> {
    n * rank / ranks..n * (rank + 1) / ranks
}

impl Worker<'_> {
    /// Every worker's `own` in rank order, once all have put theirs down.
    fn exchange<T: Clone>(&self, slots: &Mutex<Vec<Option<T>>>, own: T) -> Vec<T> {
        slots.lock().unwrap()[self.rank] = Some(own);
        self.hub.barrier.wait();
        let all: Vec<T> = slots
            .lock()
            .unwrap()
            .iter()
            .map(|s| s.clone().unwrap())
            .collect();
        // Nobody refills a slot before everybody has read.
        self.hub.barrier.wait();
        all
    }
}

impl WorkShare for Worker<'_> {
    fn pairs(&self, pairs: usize) -> Range<usize> {
        part(self.rank, self.ranks, pairs)
    }

    fn voxels(&self, voxels: usize) -> Range<usize> {
        part(self.rank, self.ranks, voxels)
    }

    fn combine(&mut self, own: PassSums) -> Result<PassSums> {
        let all = self.exchange(&self.hub.sums, own);
        let mut total = all[0].clone();
        for other in &all[1..] {
            total.add_all(other);
        }
        Ok(total)
    }

    fn combine_direct(&mut self, own: Vec<[f32; 3]>) -> Result<Vec<[f32; 3]>> {
        let all = self.exchange(&self.hub.direct, own);
        let mut total = all[0].clone();
        for other in &all[1..] {
            for (t, o) in total.iter_mut().zip(other) {
                for c in 0..3 {
                    t[c] += o[c];
                }
            }
        }
        Ok(total)
    }
}

fn shared(vs: &VoxelScene, options: &SolveOptions, ranks: usize) -> Vec<Solution> {
    let hub = Hub {
        sums: Mutex::new(vec![None; ranks]),
        direct: Mutex::new(vec![None; ranks]),
        barrier: Barrier::new(ranks),
    };
    std::thread::scope(|s| {
        let handles: Vec<_> = (0..ranks)
            .map(|rank| {
                let hub = &hub;
                s.spawn(move || {
                    let mut worker = Worker { rank, ranks, hub };
                    let hooks = SolveHooks {
                        share: Some(&mut worker),
                        ..SolveHooks::default()
                    };
                    solve_with(vs, options, &NoProgress, hooks).unwrap()
                })
            })
            .collect();
        handles.into_iter().map(|h| h.join().unwrap()).collect()
    })
}

fn close(a: &[[f32; 3]], b: &[[f32; 3]]) {
    assert_eq!(a.len(), b.len());
    let scale = a
        .iter()
        .flatten()
        .fold(0f32, |m, x| m.max(x.abs()))
        .max(1e-12);
    for (x, y) in a.iter().flatten().zip(b.iter().flatten()) {
        assert!((x - y).abs() <= 1e-5 * scale, "{x} vs {y} (scale {scale})");
    }
}

#[test]
fn three_workers_give_the_one_process_solution_to_rounding() {
    let mut outdoor = Scene::builtin("cornell").unwrap();
    outdoor.sky = Some(voxrad::scene::Sky {
        zenith: [0.3, 0.4, 0.6],
        horizon: [0.5, 0.5, 0.5],
        up: glam::DVec3::Y,
    });
    let cornell = voxelize(&Scene::builtin("cornell").unwrap(), 20).unwrap();
    let sky = voxelize(&outdoor, 20).unwrap();
    let plain = SolveOptions::new(300, 3);
    let direct = SolveOptions {
        scheme: Scheme::Direct,
        shadow_rays: 8,
        ..plain
    };
    let conserve = SolveOptions {
        conserve: true,
        ..plain
    };
    // Light groups: each pass's sums hold a colour per group and side, shared alike.
    let groups = SolveOptions {
        light_groups: true,
        ..direct
    };
    for (vs, options) in [
        (&cornell, plain),
        (&cornell, direct),
        (&cornell, conserve),
        (&sky, plain),
        (&sky, groups),
    ] {
        let one = solve(vs, &options, &NoProgress).unwrap();
        let many = shared(vs, &options, 3);
        for s in &many[1..] {
            // Every worker computes the same sums, so the same solution, bit for bit.
            assert_eq!(s.radiosity(), many[0].radiosity());
            assert_eq!(s.irradiance(), many[0].irradiance());
        }
        close(many[0].radiosity(), one.radiosity());
        close(many[0].irradiance(), one.irradiance());
        assert_eq!(many[0].bounces(), one.bounces());
        assert_eq!(many[0].direct().len(), one.direct().len());
        assert_eq!(many[0].groups().is_some(), options.light_groups);
    }
}
