//! Prints the ray-effect table of docs/validation.md: the error of the built-in Cornell
//! box's radiosity against a converged solution, over the direction count, for the seed's
//! plain scheme and the direct scheme.
//!
//! `cargo run --release -p voxrad --example ray_effects [-- RESOLUTION]`
//!
//! The reference is the direct scheme with 16 000 directions and 1 024 shadow rays a side:
//! its direct light is nearly converged (the shadow rays' noise, 0.5 % RMS at 256 rays, is
//! about 0.25 % at 1 024) and the light it sends along the lines is smooth. The error is over every lit, non-emitting voxel side,
//! on luminance, area-weighted: the relative RMS (RMS difference over mean radiosity) and
//! the 99th percentile of the relative difference. A second table varies the shadow rays.

use std::time::Instant;

use voxrad::scene::Scene;
use voxrad::transport::options::{Scheme, SolveOptions};
use voxrad::transport::progress::NoProgress;
use voxrad::transport::solution::Solution;
use voxrad::transport::solve::solve;
use voxrad::voxels::model::VoxelScene;
use voxrad::voxels::voxelize::voxelize;

fn main() {
    let resolution = std::env::args()
        .nth(1)
        .map(|r| r.parse().expect("resolution: a whole number"))
        .unwrap_or(128);
    let scene = Scene::builtin("cornell").unwrap();
    let voxels = voxelize(&scene, resolution).unwrap();
    let bounces = scene.settings.bounces;
    let run = |scheme, directions, shadow_rays| {
        let options = SolveOptions {
            scheme,
            shadow_rays,
            ..SolveOptions::new(directions, bounces)
        };
        let t = Instant::now();
        let solution = solve(&voxels, &options, &NoProgress).unwrap();
        (solution, t.elapsed().as_secs_f64())
    };
    let (reference, seconds) = run(Scheme::Direct, 16_000, 1024);
    println!(
        "Built-in Cornell box, resolution {resolution} ({} voxels), {bounces} bounces; \
         reference: direct, {} directions, 1024 shadow rays ({seconds:.0} s).\n",
        voxels.voxels().len(),
        reference.directions()
    );
    println!("| directions | plain: rel. RMS | p99 | solve s | direct: rel. RMS | p99 | solve s |");
    println!("|---:|---:|---:|---:|---:|---:|---:|");
    for d in [500, 1000, 2000, 4000, 8000, 16000] {
        let (plain, tp) = run(Scheme::Plain, d, 64);
        let (direct, td) = run(
            Scheme::Direct,
            d,
            voxrad::transport::options::DEFAULT_SHADOW_RAYS,
        );
        let (rp, pp) = error(&voxels, &plain, &reference);
        let (rd, pd) = error(&voxels, &direct, &reference);
        println!(
            "| {} | {:.2} % | {:.1} % | {tp:.1} | {:.2} % | {:.1} % | {td:.1} |",
            plain.directions(),
            100.0 * rp,
            100.0 * pp,
            100.0 * rd,
            100.0 * pd
        );
    }
    println!("\nThe direct scheme's noise against its shadow rays, 4 000 directions:\n");
    println!("| shadow rays | rel. RMS | p99 | solve s |");
    println!("|---:|---:|---:|---:|");
    for rays in [16, 64, 256] {
        let (direct, t) = run(Scheme::Direct, 4000, rays);
        let (r, p) = error(&voxels, &direct, &reference);
        println!(
            "| {rays} | {:.2} % | {:.1} % | {t:.1} |",
            100.0 * r,
            100.0 * p
        );
    }
}

fn luminance(c: [f32; 3]) -> f64 {
    0.2126 * c[0] as f64 + 0.7152 * c[1] as f64 + 0.0722 * c[2] as f64
}

/// Relative RMS and 99th percentile of the relative difference of `b` against `reference`.
fn error(scene: &VoxelScene, b: &Solution, reference: &Solution) -> (f64, f64) {
    let mut sides = Vec::new();
    for (i, v) in scene.voxels().iter().enumerate() {
        for s in 0..2 {
            let Some(m) = scene.side_material(i, s) else {
                continue;
            };
            let k = 2 * i + s;
            let r = luminance(reference.radiosity()[k]);
            if v.area[s] <= 0.0 || m.emission.iter().any(|&e| e > 0.0) || r <= 0.0 {
                continue;
            }
            sides.push((v.area[s] as f64, luminance(b.radiosity()[k]), r));
        }
    }
    let area: f64 = sides.iter().map(|s| s.0).sum();
    let mean = sides.iter().map(|s| s.0 * s.2).sum::<f64>() / area;
    let rms = (sides.iter().map(|s| s.0 * (s.1 - s.2).powi(2)).sum::<f64>() / area).sqrt();
    let mut relative: Vec<f64> = sides.iter().map(|s| ((s.1 - s.2) / s.2).abs()).collect();
    relative.sort_by(f64::total_cmp);
    let p99 = relative[(relative.len() as f64 * 0.99) as usize];
    (rms / mean, p99)
}
