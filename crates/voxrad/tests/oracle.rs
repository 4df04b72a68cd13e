//! The fast line-sweep solver against the brute-force reference solver, and against itself
//! on other thread counts.

mod common;

use glam::DVec3;
use proptest::prelude::*;
use voxrad::scene::{Scene, Sky, Sun};
use voxrad::transport::options::{Scheme, SolveOptions};
use voxrad::transport::progress::NoProgress;
use voxrad::transport::reference::solve_reference;
use voxrad::transport::solution::Solution;
use voxrad::transport::solve::solve;
use voxrad::voxels::model::VoxelScene;
use voxrad::voxels::voxelize::voxelize;

fn point() -> impl Strategy<Value = DVec3> {
    prop::array::uniform3(0.0f64..1.0).prop_map(DVec3::from)
}

fn colour() -> impl Strategy<Value = [f32; 3]> {
    prop::array::uniform3(0.0f32..0.95)
}

#[derive(Clone, Debug)]
enum Shape {
    Triangle([DVec3; 3], bool),
    Quad(DVec3, DVec3, DVec3, bool),
    Box(DVec3, DVec3),
    /// A curved closed mesh: lines pass through its linked voxels.
    Ball(DVec3, f64, bool),
}

fn shape() -> impl Strategy<Value = Shape> {
    prop_oneof![
        (prop::array::uniform3(point()), any::<bool>())
            .prop_map(|(v, two)| Shape::Triangle(v, two)),
        (point(), point(), point(), any::<bool>()).prop_map(|(o, a, b, two)| Shape::Quad(
            o,
            a - 0.5,
            b - 0.5,
            two
        )),
        (point(), point()).prop_map(|(a, b)| Shape::Box(a.min(b), a.max(b) + 0.05)),
        (point(), 0.1f64..0.45, any::<bool>()).prop_map(|(c, r, inward)| Shape::Ball(c, r, inward)),
    ]
}

fn scene() -> impl Strategy<Value = Scene> {
    let sky = prop::option::of((colour(), colour(), point()));
    let sun = prop::option::of((point(), 0.1f32..5.0));
    (
        prop::collection::vec((shape(), colour(), colour()), 2..6),
        sky,
        sun,
    )
        .prop_map(|(shapes, sky, sun)| {
            let mut s = Scene::new("random");
            // Light from outside, on some cases: the sky's gathers and the sun's line.
            s.sky = sky.map(|(zenith, horizon, up)| Sky {
                zenith,
                horizon,
                up: (up - 0.5).try_normalize().unwrap_or(DVec3::Y),
            });
            s.sun = sun.map(|(d, e)| Sun {
                direction: (d - 0.5).try_normalize().unwrap_or(DVec3::Z),
                irradiance: [e, 0.8 * e, 0.6 * e],
            });
            for (i, (shape, rho, e)) in shapes.into_iter().enumerate() {
                // Every other surface emits, so light has to travel.
                let e = if i % 2 == 0 {
                    e.map(|c| c * 4.0)
                } else {
                    [0.0; 3]
                };
                let m = s.add_material(&format!("m{i}"), rho, e);
                match shape {
                    Shape::Triangle(v, two) => s.add_triangle(v, m, two),
                    Shape::Quad(o, a, b, two) => s.add_quad([o, o + a, o + a + b, o + b], m, two),
                    Shape::Box(lo, hi) => s.add_box(lo, hi, m),
                    Shape::Ball(c, r, inward) => {
                        common::add_icosphere(&mut s, (c, r), 2, m, inward)
                    }
                }
            }
            s
        })
}

/// The three transports: plain gathers, plain with conserve (scatter passes), and the
/// direct scheme's shadow rays with gathers.
const MODES: [(bool, Scheme); 3] = [
    (false, Scheme::Plain),
    (true, Scheme::Plain),
    (false, Scheme::Direct),
];

fn assert_close(
    vs: &VoxelScene,
    a: &Solution,
    b: &Solution,
    tol: f32,
) -> Result<(), TestCaseError> {
    let scale = a
        .radiosity()
        .iter()
        .flatten()
        .fold(1e-6f32, |m, x| m.max(x.abs()));
    for (k, (x, y)) in a.radiosity().iter().zip(b.radiosity()).enumerate() {
        for c in 0..3 {
            prop_assert!(
                (x[c] - y[c]).abs() <= tol * scale,
                "side {k} of voxel {:?}: {} vs {}",
                vs.voxels()[k / 2].pos,
                x[c],
                y[c]
            );
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 32, ..ProptestConfig::default() })]

    #[test]
    fn fast_solver_equals_reference(s in scene(), res in 6u32..14, dirs in 20u32..300, bounces in 1u32..4, conserve in any::<bool>(), direct in any::<bool>()) {
        let mut s = s;
        if direct {
            // Small emitters, so that their light goes by shadow rays: a lamp of a voxel or
            // two, the rest only reflecting.
            for m in &mut s.materials {
                m.emission = [0.0; 3];
            }
            let lamp = s.add_material("lamp", [0.3; 3], [3.0, 2.0, 1.0]);
            let c = DVec3::new(0.5, 0.5, 0.9);
            let (u, v) = (DVec3::X * 0.08, DVec3::Y * 0.08);
            s.add_quad([c - u - v, c - u + v, c + u + v, c + u - v], lamp, true);
        }
        let Ok(vs) = voxelize(&s, res) else { return Ok(()) };
        let scheme = if direct { Scheme::Direct } else { Scheme::Plain };
        let opts = SolveOptions { conserve, scheme, ..SolveOptions::new(dirs, bounces) };
        let fast = solve(&vs, &opts, &NoProgress).unwrap();
        let slow = solve_reference(&vs, &opts).unwrap();
        // Float rounding: sums in another order, and in conserve mode seven balancing passes
        // whose divisions carry it further.
        let tol = if conserve { 3e-4 } else { 1e-5 };
        assert_close(&vs, &fast, &slow, tol)?;
        let scale = slow.irradiance().iter().flatten().fold(1e-6f32, |m, x| m.max(x.abs()));
        for (x, y) in fast.irradiance().iter().zip(slow.irradiance()) {
            for c in 0..3 {
                prop_assert!((x[c] - y[c]).abs() <= tol * scale, "irradiance {} vs {}", x[c], y[c]);
            }
        }
    }
}

/// Curved meshes large enough for their voxels to lie on smooth surfaces (random scenes
/// are mostly too coarse): the sweep's runs through linked voxels against the reference's
/// walk, plain and with conserve (a scatter), and with the direct scheme.
#[test]
fn curved_meshes_agree_with_reference() {
    let mut s = Scene::new("balls");
    let white = s.add_material("white", [0.7; 3], [0.0; 3]);
    let lamp = s.add_material("lamp", [0.5; 3], [20.0; 3]);
    common::add_closed_cube(&mut s, |_| white);
    let under_ceiling = common::square(DVec3::new(0.5, 0.9, 0.5), -DVec3::Y, 0.2);
    s.add_quad(under_ceiling, lamp, false);
    common::add_icosphere(&mut s, (DVec3::new(0.35, 0.4, 0.5), 0.22), 3, white, false);
    common::add_icosphere(&mut s, (DVec3::new(0.7, 0.6, 0.45), 0.2), 3, white, true);
    let vs = voxelize(&s, 28).unwrap();
    let smooth = (0..vs.voxels().len())
        .filter(|&i| vs.smooth_surface(i).is_some())
        .count();
    assert!(smooth > 1000, "{smooth} voxels on smooth surfaces");
    agrees_with_reference(&vs, 200);
}

/// Curved meshes outdoors: a ball on a ground and one floating just above it, under a
/// sky, a sun and a lantern, so that lines pass the balls' proud voxels to the sky, the sun and the
/// ground past them, or are covered by their runs where they would go on into a ball.
#[test]
fn curved_meshes_outdoors_agree_with_reference() {
    let mut s = Scene::new("balls outdoors");
    let ground = s.add_material("ground", [0.5; 3], [0.0; 3]);
    let white = s.add_material("white", [0.7; 3], [0.0; 3]);
    s.add_quad(
        common::square(DVec3::new(0.5, 0.05, 0.5), DVec3::Y, 0.9),
        ground,
        false,
    );
    common::add_icosphere(&mut s, (DVec3::new(0.3, 0.27, 0.45), 0.22), 3, white, false);
    common::add_icosphere(&mut s, (DVec3::new(0.72, 0.3, 0.55), 0.2), 3, white, false);
    // A lantern, for the direct scheme's shadow rays.
    let lamp = s.add_material("lamp", [0.5; 3], [20.0; 3]);
    s.add_quad(
        common::square(DVec3::new(0.5, 0.8, 0.2), -DVec3::Y, 0.1),
        lamp,
        false,
    );
    s.sky = Some(Sky {
        zenith: [0.3, 0.4, 0.6],
        horizon: [0.8; 3],
        up: DVec3::Y,
    });
    s.sun = Some(voxrad::scene::Sun {
        direction: DVec3::new(0.4, 0.6, -0.3).normalize(),
        irradiance: [2.0; 3],
    });
    let vs = voxelize(&s, 30).unwrap();
    let curved = (0..vs.voxels().len())
        .filter(|&i| vs.curved_mesh_surface(i).is_some())
        .count();
    assert!(curved > 1000, "{curved} voxels on curved meshes");
    agrees_with_reference(&vs, 200);
}

/// Boxes, upright and turned, in a lit room with a sun through an open side: their convex
/// edges split lines between faces and let the rest pass, and runs join them to their
/// faces. The sweep's deferred looks past an edge against the reference's walk.
#[test]
fn convex_edges_agree_with_reference() {
    let mut s = Scene::new("boxes");
    let white = s.add_material("white", [0.7; 3], [0.0; 3]);
    let red = s.add_material("red", [0.6, 0.1, 0.1], [0.0; 3]);
    let lamp = s.add_material("lamp", [0.5; 3], [20.0; 3]);
    common::add_closed_cube(&mut s, |n| if n.x > 0.5 { red } else { white });
    s.triangles
        .retain(|t| t.vertices.iter().any(|v| v.z < 0.999)); // open at z = 1
    let under_ceiling = common::square(DVec3::new(0.5, 0.9, 0.5), -DVec3::Y, 0.2);
    s.add_quad(under_ceiling, lamp, false);
    s.add_box(
        DVec3::new(0.17, 0.0, 0.21),
        DVec3::new(0.43, 0.33, 0.52),
        white,
    );
    let turn = glam::DQuat::from_rotation_y(0.4);
    let mut tall = Scene::new("tall");
    let m = tall.add_material("white", [0.7; 3], [0.0; 3]);
    tall.add_box(
        DVec3::new(-0.13, 0.0, -0.12),
        DVec3::new(0.13, 0.61, 0.12),
        m,
    );
    for t in &tall.triangles {
        let v = t.vertices.map(|v| turn * v + DVec3::new(0.68, 0.0, 0.62));
        s.add_triangle(v, red, false);
    }
    s.sun = Some(voxrad::scene::Sun {
        direction: DVec3::new(0.3, 0.5, 0.81).normalize(),
        irradiance: [0.5; 3],
    });
    let vs = voxelize(&s, 30).unwrap();
    let convex = (0..vs.voxels().len())
        .filter(|&i| {
            vs.edge_surfaces(i)
                .is_some_and(|e| e.iter().all(|s| s.leaves_along != glam::Vec3::ZERO))
        })
        .count();
    assert!(convex > 150, "{convex} convex edge voxels");
    agrees_with_reference(&vs, 300);
}

/// The fast solver against the reference on `vs`, in each of the [`MODES`], at
/// `directions` and two bounces (the direct scheme shooting shadow rays at the scene's
/// small lamp).
fn agrees_with_reference(vs: &VoxelScene, directions: u32) {
    for (conserve, scheme) in MODES {
        let opts = SolveOptions {
            conserve,
            scheme,
            ..SolveOptions::new(directions, 2)
        };
        let fast = solve(vs, &opts, &NoProgress).unwrap();
        let slow = solve_reference(vs, &opts).unwrap();
        assert_eq!(fast.shadow_rays() > 0, scheme == Scheme::Direct);
        let tol = if conserve { 3e-4 } else { 1e-5 };
        assert_close(vs, &fast, &slow, tol).unwrap();
    }
}

#[test]
fn thread_count_does_not_change_the_result() {
    let scene = Scene::builtin("cornell").expect("built-in cornell");
    let vs = voxelize(&scene, 40).unwrap();
    // Gathers split lines into blocks, scatters (conserve) split directions into chunks:
    // both must add every sum in an order independent of the threads.
    for (conserve, scheme) in MODES {
        let opts = SolveOptions {
            conserve,
            scheme,
            ..SolveOptions::new(500, 3)
        };
        let on = |threads| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| solve(&vs, &opts, &NoProgress).unwrap())
        };
        let one = on(1);
        for threads in [2, 3, 7] {
            let many = on(threads);
            assert_eq!(
                one.radiosity(),
                many.radiosity(),
                "{threads} threads, {opts:?}"
            );
            assert_eq!(
                one.irradiance(),
                many.irradiance(),
                "{threads} threads, {opts:?}"
            );
            assert_eq!(one.escape(), many.escape(), "{threads} threads, {opts:?}");
        }
    }
}
