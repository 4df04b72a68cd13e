//! Micro-benchmarks of the sweep kernel: one gather pass (a bounce) of the fast solver on
//! the built-in Cornell box, on one thread and on all of them, against the brute-force
//! reference on a scene small enough for it.
//!
//! `cargo bench -p voxrad --bench sweep`. A solve with one bounce is the setup (orders,
//! records, tables; measured alone as `setup`) plus one gather pass: the difference of the
//! two is the kernel.

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use voxrad::geom::directions::DirectionSet;
use voxrad::scene::Scene;
use voxrad::transport::options::SolveOptions;
use voxrad::transport::progress::NoProgress;
use voxrad::transport::solve::solve;
use voxrad::voxels::model::VoxelScene;
use voxrad::voxels::voxelize::voxelize;

fn cornell(resolution: u32) -> VoxelScene {
    let scene = Scene::builtin("cornell").expect("built-in cornell");
    voxelize(&scene, resolution).expect("voxelise cornell")
}

fn pool(threads: usize) -> rayon::ThreadPool {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("thread pool")
}

fn gather_pass(c: &mut Criterion) {
    let mut group = c.benchmark_group("gather_pass");
    group.sample_size(10);
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    for resolution in [48, 96] {
        let voxels = cornell(resolution);
        for bounces in [0, 1] {
            let options = SolveOptions::new(1000, bounces);
            let name = if bounces == 0 { "setup" } else { "setup+pass" };
            for t in [1, threads] {
                // Voxel-visits of a pass: every voxel, every direction pair.
                let pairs = DirectionSet::with_at_least(1000).pairs.len();
                group.throughput(Throughput::Elements(
                    ((voxels.voxels().len() * pairs) as u64 * bounces as u64).max(1),
                ));
                let pool = pool(t);
                group.bench_with_input(
                    BenchmarkId::new(format!("{name}/threads={t}"), resolution),
                    &voxels,
                    |b, v| b.iter(|| pool.install(|| solve(v, &options, &NoProgress))),
                );
            }
        }
    }
    group.finish();
}

fn reference_pass(c: &mut Criterion) {
    let mut group = c.benchmark_group("reference_pass");
    group.sample_size(10);
    let voxels = cornell(24);
    let options = SolveOptions::new(200, 1);
    let pool = pool(1);
    group.bench_function("cornell/24", |b| {
        b.iter(|| pool.install(|| voxrad::transport::reference::solve_reference(&voxels, &options)))
    });
    group.bench_function("fast/cornell/24", |b| {
        b.iter(|| pool.install(|| solve(&voxels, &options, &NoProgress)))
    });
    group.finish();
}

criterion_group!(benches, gather_pass, reference_pass);
criterion_main!(benches);
