//! Prints the validation tables of docs/validation.md: voxrad against analytic answers.
//!
//! `cargo run --release -p voxrad --example validation`

#[path = "../tests/common/mod.rs"]
mod common;

use common::*;
use glam::DVec3;
use voxrad::geom::directions::DirectionSet;
use voxrad::scene::Scene;
use voxrad::transport::options::SolveOptions;
use voxrad::transport::progress::NoProgress;
use voxrad::transport::reference::solve_reference;
use voxrad::transport::solve::solve;
use voxrad::voxels::voxelize::voxelize;

fn main() {
    directions();
    furnace_errors();
    form_factors();
    leaks();
    energy();
    oracle();
}

fn directions() {
    println!("## Direction factors\n");
    println!("| requested | directions | radius | worst abs(hemisphere sum - 1), 10 000 normals |");
    println!("|---:|---:|---:|---:|");
    let mut seed = 0x2545f4914f6cdd1du64;
    let mut next = move || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    };
    let normals: Vec<DVec3> = (0..10_000)
        .map(|_| {
            loop {
                let v = DVec3::new(next(), next(), next());
                if v.length_squared() > 1e-6 && v.length_squared() <= 1.0 {
                    break v.normalize();
                }
            }
        })
        .collect();
    for n in [1000, 4000, 15000] {
        let set = DirectionSet::with_at_least(n);
        let worst = normals
            .iter()
            .map(|&v| (set.hemisphere_sum(v) - 1.0).abs())
            .fold(0.0, f64::max);
        println!("| {n} | {} | {} | {worst:.2e} |", set.len(), set.radius);
    }
    println!();
}

fn furnace_errors() {
    println!("## Furnace (closed unit cube, E = 1, rho = 0.6)\n");
    println!(
        "Largest relative error over all voxels of B after k bounces against E (1 - rho^(k+1)) / (1 - rho).\n"
    );
    println!("| mode | resolution | directions | k = 0 | 1 | 2 | 5 | 10 |");
    println!("|---|---:|---:|---:|---:|---:|---:|---:|");
    let s = furnace(1.0, 0.6);
    for (res, dirs, conserve) in [
        (14, 600, false),
        (32, 2000, false),
        (14, 600, true),
        (32, 2000, true),
    ] {
        let mode = if conserve { "--conserve" } else { "plain" };
        let mut row = format!("| {mode} | {res} | {dirs} |");
        for k in [0u32, 1, 2, 5, 10] {
            let (vs, sol) = if conserve {
                run_conserving(&s, res, dirs, k)
            } else {
                run(&s, res, dirs, k)
            };
            let expect = (1.0 - 0.6f64.powi(k as i32 + 1)) / 0.4;
            let worst = (0..vs.voxels().len())
                .map(|i| (sol.radiosity()[2 * i][0] as f64 - expect).abs() / expect)
                .fold(0.0, f64::max);
            row += &format!(" {worst:.1e} |");
        }
        println!("{row}");
    }
    println!();
}

fn form_factors() {
    println!("## Form factors\n");
    let f = parallel_rectangles(1.0, 1.0, 1.0);
    println!(
        "Parallel opposed unit squares one unit apart (Howell C-11, F = {f:.4}): F measured as the receiver's mean irradiance, relative error in brackets.\n"
    );
    let dirs = [1000, 4000, 16000];
    println!(
        "| resolution | {} |",
        dirs.map(|d| format!("{d} directions")).join(" | ")
    );
    println!("|---:|{}", "---:|".repeat(dirs.len()));
    let (scene, _, r) = opposed_squares(DVec3::Z, 1.0, 1.0);
    for res in [16, 32, 64, 128] {
        let mut row = format!("| {res} |");
        for d in dirs {
            let (vs, sol) = run(&scene, res, d, 1);
            let got = mean_irradiance(&vs, &sol, r);
            row += &format!(" {got:.4} ({:+.1} %) |", 100.0 * (got - f) / f);
        }
        println!("{row}");
    }
    println!("\nPerpendicular unit squares sharing an edge (Howell C-14, F = 0.2000):\n");
    println!("| resolution | directions | F | error |");
    println!("|---:|---:|---:|---:|");
    let mut s = Scene::new("perpendicular");
    let e = s.add_material("emitter", [0.0; 3], [1.0; 3]);
    let r = s.add_material("receiver", [0.0; 3], [0.0; 3]);
    let p = |x: f64, y: f64, z: f64| DVec3::new(x, y, z);
    s.add_quad(
        [p(0., 0., 0.), p(1., 0., 0.), p(1., 1., 0.), p(0., 1., 0.)],
        e,
        false,
    );
    s.add_quad(
        [p(0., 0., 0.), p(0., 1., 0.), p(0., 1., 1.), p(0., 0., 1.)],
        r,
        false,
    );
    for (res, d) in [(32, 4000), (64, 4000), (128, 16000)] {
        let (vs, sol) = run(&s, res, d, 1);
        let got = mean_irradiance(&vs, &sol, r);
        println!(
            "| {res} | {d} | {got:.4} | {:+.1} % |",
            100.0 * (got - 0.2) / 0.2
        );
    }
    println!();
}

fn leaks() {
    println!("## Leaks\n");
    println!(
        "Largest irradiance on a receiver behind a one-voxel-thick wall (emitter exitance 10, 3 bounces, 1 500 directions).\n"
    );
    println!("| wall normal | wall | resolution 24 | resolution 37 |");
    println!("|---|---|---:|---:|");
    for n in [
        DVec3::X,
        DVec3::new(1.0, 1.0, 0.0).normalize(),
        DVec3::new(1.0, 2.0, 3.0).normalize(),
    ] {
        for (kind, two_sided, flip) in [
            ("one-sided, facing the emitter", false, true),
            ("one-sided, facing the receiver", false, false),
            ("two-sided", true, false),
        ] {
            let mut row = format!("| ({:.2}, {:.2}, {:.2}) | {kind} |", n.x, n.y, n.z);
            for res in [24, 37] {
                let mut s = Scene::new("leak");
                let e = s.add_material("emitter", [0.5; 3], [10.0; 3]);
                let r = s.add_material("receiver", [0.5; 3], [0.0; 3]);
                let w = s.add_material("wall", [0.8; 3], [0.0; 3]);
                s.add_quad(square(-n * 0.4, n, 1.0), e, false);
                s.add_quad(square(n * 0.4, -n, 1.0), r, false);
                s.add_quad(
                    square(DVec3::ZERO, if flip { -n } else { n }, 3.0),
                    w,
                    two_sided,
                );
                let (vs, sol) = run(&s, res, 1500, 3);
                row += &format!(" {} |", max_irradiance(&vs, &sol, r));
            }
            println!("{row}");
        }
    }
    println!();
}

fn energy() {
    println!("## Energy balance\n");
    println!(
        "Closed room (unit cube, coloured walls, a 0.3 x 0.3 light hanging under the ceiling) and two opposed squares in the open (rho = 0.5), 40 bounces, 2 000 directions: (absorbed + escaped - emitted) / emitted, red channel.\n"
    );
    println!("| scene | mode | resolution | emitted | absorbed | escaped | balance |");
    println!("|---|---|---:|---:|---:|---:|---:|");
    let room = closed_room();
    let (mut open, _, _) = opposed_squares(DVec3::Z, 1.0, 0.5);
    for m in &mut open.materials {
        m.reflectance = [0.5; 3];
    }
    for (name, scene) in [("closed room", &room), ("open squares", &open)] {
        for (mode, res) in [
            ("plain", 24),
            ("plain", 48),
            ("plain", 96),
            ("--conserve", 24),
            ("--conserve", 48),
            ("--conserve", 96),
        ] {
            let (vs, sol) = if mode == "plain" {
                run(scene, res, 2000, 40)
            } else {
                run_conserving(scene, res, 2000, 40)
            };
            let pb = sol.power_balance(&vs);
            let bal = (pb.absorbed[0] + pb.escaped[0] - pb.emitted[0]) / pb.emitted[0];
            println!(
                "| {name} | {mode} | {res} | {:.4} | {:.4} | {:.4} | {:+.2e} |",
                pb.emitted[0], pb.absorbed[0], pb.escaped[0], bal
            );
        }
    }
    println!();
}

fn oracle() {
    println!("## Oracle and threads\n");
    let scene = Scene::builtin("cornell").expect("cornell");
    let vs = voxelize(&scene, 24).expect("voxelize");
    let opts = SolveOptions::new(300, 3);
    let fast = solve(&vs, &opts, &NoProgress).expect("solve");
    let slow = solve_reference(&vs, &opts).expect("reference");
    let scale = slow
        .radiosity()
        .iter()
        .flatten()
        .fold(0.0f32, |m, x| m.max(*x));
    let diff = fast
        .radiosity()
        .iter()
        .flatten()
        .zip(slow.radiosity().iter().flatten())
        .map(|(a, b)| (a - b).abs() / scale)
        .fold(0.0f32, f32::max);
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("pool")
        .install(|| solve(&vs, &opts, &NoProgress).expect("solve"));
    let same = one.radiosity() == fast.radiosity();
    println!(
        "Cornell box, resolution 24 ({} voxels), {} directions, 3 bounces: largest |fast - reference| / max B = {diff:.1e}; 1 thread and {} threads bit-identical: {same}.",
        vs.voxels().len(),
        fast.directions(),
        rayon::current_num_threads()
    );
}
