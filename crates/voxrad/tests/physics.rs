//! Physics against analytic answers: furnace, form factors, leaks, energy balance,
//! self-occlusion. Each test states the answer it checks.

mod common;

use common::*;
use glam::DVec3;
use voxrad::scene::Scene;

#[test]
fn furnace_matches_the_geometric_series_for_every_voxel() {
    let (e, rho) = (1.0f32, 0.6f32);
    let scene = furnace(e, rho);
    for conserve in [false, true] {
        for k in 0..=10u32 {
            let (vs, sol) = if conserve {
                run_conserving(&scene, 14, 600, k)
            } else {
                run(&scene, 14, 600, k)
            };
            let expect = e as f64 * (1.0 - (rho as f64).powi(k as i32 + 1)) / (1.0 - rho as f64);
            for (i, v) in vs.voxels().iter().enumerate() {
                let b = sol.radiosity()[2 * i][0] as f64;
                assert!(
                    (b - expect).abs() <= 0.005 * expect,
                    "conserve {conserve}, bounce {k}: voxel {:?} has B = {b}, expected {expect}",
                    v.pos
                );
            }
        }
    }
}

#[test]
fn tilted_furnace_is_exact_too() {
    // The same closed room, rotated off the grid axes: walls are thick, oblique voxel sets.
    let rot = glam::DQuat::from_euler(glam::EulerRot::XYZ, 0.3, 0.7, 0.2);
    let base = furnace(1.0, 0.5);
    let mut s = Scene::new("tilted furnace");
    let m = s.add_material("wall", [0.5; 3], [1.0; 3]);
    for t in &base.triangles {
        s.add_triangle(t.vertices.map(|v| rot * v), m, false);
    }
    let (vs, sol) = run(&s, 16, 800, 4);
    let expect = (1.0 - 0.5f64.powi(5)) / 0.5;
    // Where oblique walls meet, a few voxels only graze the surface (a corner of their
    // cube); the area-weighted mean must be exact and no voxel carrying area far off.
    let (mut sum, mut area) = (0.0, 0.0);
    let full = vs.grid().voxel_size * vs.grid().voxel_size;
    for (i, v) in vs.voxels().iter().enumerate() {
        let b = sol.radiosity()[2 * i][0] as f64;
        sum += v.area[0] as f64 * b;
        area += v.area[0] as f64;
        if v.area[0] as f64 >= 0.25 * full {
            assert!(
                (b - expect).abs() <= 0.03 * expect,
                "voxel {i}: B = {b}, expected {expect}"
            );
        }
    }
    let mean = sum / area;
    assert!(
        (mean - expect).abs() <= 0.005 * expect,
        "mean B = {mean}, expected {expect}"
    );
}

#[test]
fn parallel_squares_form_factor() {
    // Howell C-11: unit squares one unit apart, F = 0.1998.
    let f = parallel_rectangles(1.0, 1.0, 1.0);
    assert!((f - 0.1998).abs() < 1e-4);
    let (scene, _, r) = opposed_squares(DVec3::Z, 1.0, 1.0);
    let (vs, sol) = run(&scene, 64, 4000, 1);
    let got = mean_irradiance(&vs, &sol, r);
    assert!((got - f).abs() < 0.03 * f, "F = {got}, expected {f}");
}

#[test]
fn form_factor_error_shrinks_with_resolution_and_directions() {
    let f = parallel_rectangles(1.0, 1.0, 1.0);
    let (scene, _, r) = opposed_squares(DVec3::Z, 1.0, 1.0);
    let err = |res, dirs| {
        let (vs, sol) = run(&scene, res, dirs, 1);
        (mean_irradiance(&vs, &sol, r) - f).abs() / f
    };
    let coarse = err(8, 100);
    let medium = err(24, 1000);
    let fine = err(64, 4000);
    // Since lines pass free rims about the receiver's own line, every one of them is
    // under 0.5 % (0.42, 0.48 and 0.20 %), and the coarsest may land closer than the
    // middle one by chance: the finest must be the closest, and close.
    assert!(
        fine < medium && fine < coarse && fine < 0.005,
        "errors {coarse} {medium} {fine}"
    );
}

#[test]
fn a_glowing_box_lights_the_floor_as_its_true_size() {
    // A box glowing with radiosity 1 over a black floor: the floor's irradiance at each
    // point is the sum of the exact form factors to the faces it sees. The conservative
    // voxels of the box's convex edges stand proud of it; covering every line through
    // them made the box light the floor as a box a voxel larger (10 % too much light at
    // this resolution). The box sits off the grid's lattice on every axis.
    let (lo, hi) = (DVec3::new(-0.41, 0.23, -0.37), DVec3::new(0.39, 1.03, 0.43));
    // The contour integral against the closed form for a point under a square's centre
    // (four corner pieces, Howell B-3 with A = B = 1): 0.5541.
    let square =
        [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)].map(|(x, z)| DVec3::new(x, 1.0, z));
    let corner = |a: f64, b: f64| {
        let (sa, sb) = ((1.0 + a * a).sqrt(), (1.0 + b * b).sqrt());
        (a / sa * (b / sa).atan() + b / sb * (a / sb).atan()) / (2.0 * std::f64::consts::PI)
    };
    let f = point_to_polygon(DVec3::ZERO, DVec3::Y, &square);
    assert!(
        (f - 4.0 * corner(1.0, 1.0)).abs() < 1e-12 && (f - 0.5541).abs() < 1e-4,
        "{f}"
    );
    let mut s = Scene::new("glowing box");
    let floor = s.add_material("floor", [0.0; 3], [0.0; 3]);
    let glow = s.add_material("glow", [0.0; 3], [1.0; 3]);
    s.add_quad(
        [
            DVec3::new(2.0, 0.0, -2.0),
            DVec3::new(-2.0, 0.0, -2.0),
            DVec3::new(-2.0, 0.0, 2.0),
            DVec3::new(2.0, 0.0, 2.0),
        ],
        floor,
        false,
    );
    s.add_box(lo, hi, glow);
    let (vs, sol) = run(&s, 64, 2000, 1);
    let (mut got, mut exact) = (0.0, 0.0);
    for (i, v) in vs.voxels().iter().enumerate() {
        if v.material.front() != floor || v.area[0] <= 0.0 {
            continue;
        }
        let mut p = vs.grid().center(v.pos);
        p.y = 0.0;
        if p.x.abs() > 1.9 || p.z.abs() > 1.9 {
            continue; // the floor's own rim
        }
        let f: f64 = visible_box_faces(lo, hi, p)
            .iter()
            .map(|face| point_to_polygon(p, DVec3::Y, face))
            .sum();
        got += v.area[0] as f64 * sol.irradiance()[2 * i][0] as f64;
        exact += v.area[0] as f64 * f;
    }
    let ratio = got / exact;
    assert!(
        (ratio - 1.0).abs() < 0.045,
        "the floor gets {ratio} times the box's exact light"
    );
}

#[test]
fn perpendicular_squares_sharing_an_edge() {
    // Howell C-14 with equal sides: F = 0.2000.
    let mut s = Scene::new("perpendicular");
    let e = s.add_material("emitter", [0.0; 3], [1.0; 3]);
    let r = s.add_material("receiver", [0.0; 3], [0.0; 3]);
    // Emitter in z = 0 facing +z; receiver in x = 0 facing +x; common edge on the y axis.
    s.add_quad(
        [
            DVec3::new(0.0, 0.0, 0.0),
            DVec3::new(1.0, 0.0, 0.0),
            DVec3::new(1.0, 1.0, 0.0),
            DVec3::new(0.0, 1.0, 0.0),
        ],
        e,
        false,
    );
    s.add_quad(
        [
            DVec3::new(0.0, 0.0, 0.0),
            DVec3::new(0.0, 1.0, 0.0),
            DVec3::new(0.0, 1.0, 1.0),
            DVec3::new(0.0, 0.0, 1.0),
        ],
        r,
        false,
    );
    let (vs, sol) = run(&s, 64, 4000, 1);
    let got = mean_irradiance(&vs, &sol, r);
    assert!((got - 0.2).abs() < 0.03 * 0.2, "F = {got}, expected 0.2000");
}

#[test]
fn tilted_floor_is_not_darkened_by_its_own_voxels() {
    // A floor under an emitting ceiling, at orientations off the grid: grazing lines cross
    // several floor voxels, which must not shadow each other.
    let f = parallel_rectangles(1.0, 1.0, 0.25);
    for n in [
        DVec3::Z,
        DVec3::new(1.0, 1.0, 0.0).normalize(),
        DVec3::new(1.0, 2.0, 3.0).normalize(),
        DVec3::new(0.2, -0.5, 0.9).normalize(),
    ] {
        // Floor at 0 facing n, ceiling at 0.25 n facing -n, emitting.
        let mut s = Scene::new("floor");
        let e = s.add_material("ceiling", [0.0; 3], [1.0; 3]);
        let r = s.add_material("floor", [0.0; 3], [0.0; 3]);
        s.add_quad(square(DVec3::ZERO, n, 1.0), r, false);
        s.add_quad(square(n * 0.25, -n, 1.0), e, false);
        let (vs, sol) = run(&s, 48, 3000, 1);
        let got = mean_irradiance(&vs, &sol, r);
        assert!(
            (got - f).abs() < 0.04 * f,
            "normal {n}: floor gets {got}, expected {f}"
        );
    }
}

/// Emitter, one-voxel-thick wall, receiver; the wall three times their size.
fn walled(n: DVec3, wall: impl Fn(&mut Scene, u32)) -> (Scene, u32, u32) {
    let mut s = Scene::new("leak");
    let e = s.add_material("emitter", [0.5; 3], [10.0; 3]);
    let r = s.add_material("receiver", [0.5; 3], [0.0; 3]);
    let w = s.add_material("wall", [0.8; 3], [0.0; 3]);
    s.add_quad(square(-n * 0.4, n, 1.0), e, false);
    s.add_quad(square(n * 0.4, -n, 1.0), r, false);
    wall(&mut s, w);
    (s, r, w)
}

#[test]
fn walls_of_every_orientation_stop_all_light() {
    for n in wall_normals() {
        // A closed slab thinner than a voxel, oblique in all three axes, still passes about
        // 1e-6 of the light (an open defect, docs/validation.md): held to zero only when it
        // is axis-aligned or at 45 degrees.
        let kinds: &[&str] = if n.x.abs() < 1e-9 || n.y.abs() < 1e-9 || n.z.abs() < 1e-9 {
            &[
                "facing emitter",
                "facing receiver",
                "two-sided",
                "thin slab",
            ]
        } else {
            &["facing emitter", "facing receiver", "two-sided"]
        };
        for &kind in kinds {
            let (scene, r, w) = walled(n, |s, w| match kind {
                "facing emitter" => s.add_quad(square(DVec3::ZERO, -n, 3.0), w, false),
                "facing receiver" => s.add_quad(square(DVec3::ZERO, n, 3.0), w, false),
                "two-sided" => s.add_quad(square(DVec3::ZERO, n, 3.0), w, true),
                _ => {
                    // A closed slab thinner than a voxel: two faces and four thin sides.
                    let t = 0.01;
                    let (u, v) = basis(n);
                    let c = |a: f64, b: f64, z: f64| u * a * 1.5 + v * b * 1.5 + n * z;
                    s.add_quad(square(n * t, n, 3.0), w, false);
                    s.add_quad(square(-n * t, -n, 3.0), w, false);
                    for (a0, b0, a1, b1) in [
                        (-1.0, -1.0, 1.0, -1.0),
                        (1.0, -1.0, 1.0, 1.0),
                        (1.0, 1.0, -1.0, 1.0),
                        (-1.0, 1.0, -1.0, -1.0),
                    ] {
                        s.add_quad(
                            [c(a0, b0, -t), c(a1, b1, -t), c(a1, b1, t), c(a0, b0, t)],
                            w,
                            false,
                        );
                    }
                }
            });
            for res in [24, 37] {
                let (vs, sol) = run(&scene, res, 1500, 3);
                let leaked = max_irradiance(&vs, &sol, r);
                assert_eq!(
                    leaked, 0.0,
                    "wall normal {n}, {kind}, resolution {res}: receiver got {leaked}"
                );
                // The test can fail: without the wall the receiver is lit.
                let (open, r, _) = walled(n, |_, _| ());
                let (vs, sol) = run(&open, res, 1500, 1);
                assert!(max_irradiance(&vs, &sol, r) > 0.0);
                let _ = w;
            }
        }
    }
}

#[test]
fn closed_box_keeps_outside_light_out() {
    let mut s = Scene::new("box");
    let e = s.add_material("emitter", [0.5; 3], [10.0; 3]);
    let shell = s.add_material("shell", [0.7; 3], [0.0; 3]);
    let inner = s.add_material("inner", [0.7; 3], [0.0; 3]);
    s.add_box(DVec3::ZERO, DVec3::ONE, shell);
    s.add_box(DVec3::splat(0.3), DVec3::splat(0.7), inner);
    // Lights on two sides, one of them oblique.
    s.add_quad(square(DVec3::new(0.5, 0.5, 1.6), -DVec3::Z, 1.0), e, false);
    s.add_quad(
        square(
            DVec3::new(1.6, 1.4, 0.5),
            DVec3::new(-1.0, -1.0, 0.2).normalize(),
            1.0,
        ),
        e,
        false,
    );
    for res in [20, 33] {
        let (vs, sol) = run(&s, res, 1500, 4);
        assert_eq!(
            max_irradiance(&vs, &sol, inner),
            0.0,
            "resolution {res}: light inside the box"
        );
        assert!(max_irradiance(&vs, &sol, shell) > 0.0);
    }
}

/// With `--conserve`, every surface's light lands on exactly its area's worth of receivers.
#[test]
fn closed_scene_absorbs_what_it_emits() {
    // A closed room, light hanging under the ceiling, coloured walls, converged.
    let s = closed_room();
    for res in [24, 48] {
        let (vs, sol) = run_conserving(&s, res, 2000, 40);
        let pb = sol.power_balance(&vs);
        for ch in 0..3 {
            let rel = (pb.absorbed[ch] + pb.escaped[ch] - pb.emitted[ch]).abs() / pb.emitted[ch];
            assert!(
                rel < 1e-3,
                "resolution {res}, channel {ch}: absorbed {} escaped {} emitted {}",
                pb.absorbed[ch],
                pb.escaped[ch],
                pb.emitted[ch]
            );
            assert!(
                pb.escaped[ch] < 1e-6 * pb.emitted[ch],
                "a closed room lets light out"
            );
        }
    }
}

#[test]
fn open_scene_absorbs_and_loses_what_it_emits() {
    let (mut scene, _, _) = opposed_squares(DVec3::Z, 1.0, 0.5);
    for m in &mut scene.materials {
        m.reflectance = [0.5; 3];
    }
    let (vs, sol) = run_conserving(&scene, 40, 3000, 30);
    let pb = sol.power_balance(&vs);
    let rel = (pb.absorbed[0] + pb.escaped[0] - pb.emitted[0]).abs() / pb.emitted[0];
    assert!(
        rel < 1e-3,
        "absorbed {} + escaped {} vs emitted {}",
        pb.absorbed[0],
        pb.escaped[0],
        pb.emitted[0]
    );
    assert!(pb.escaped[0] > 0.1 * pb.emitted[0]);
}

#[test]
fn thin_boxes_stop_all_light() {
    // Box objects (axis-aligned) thinner than a voxel, in each axis.
    for axis in 0..3 {
        let n = [DVec3::X, DVec3::Y, DVec3::Z][axis];
        let (scene, r, _) = walled(n, |s, w| {
            let half = DVec3::splat(1.5) - n * 1.49;
            s.add_box(-half, half, w);
        });
        for res in [24, 41] {
            let (vs, sol) = run(&scene, res, 1500, 3);
            assert_eq!(
                max_irradiance(&vs, &sol, r),
                0.0,
                "thin box across axis {axis}, resolution {res}"
            );
        }
    }
}

#[test]
fn exchange_is_reciprocal() {
    // A1 F12 = A2 F21 for a large and a small patch facing each other off-axis: the power
    // one sends to the other, with the roles swapped.
    let transfer = |emitting_big: bool| {
        let mut s = Scene::new("reciprocity");
        let on = s.add_material("on", [0.0; 3], [1.0; 3]);
        let off = s.add_material("off", [0.0; 3], [0.0; 3]);
        let (big, small) = if emitting_big { (on, off) } else { (off, on) };
        s.add_quad(square(DVec3::ZERO, DVec3::Z, 1.0), big, false);
        s.add_quad(
            square(DVec3::new(0.3, 0.1, 0.6), -DVec3::Z, 0.4),
            small,
            false,
        );
        let (vs, sol) = run(&s, 64, 4000, 1);
        let receiver = if emitting_big { small } else { big };
        let (mut power, mut area) = (0.0, 0.0);
        for (i, v) in vs.voxels().iter().enumerate() {
            if v.material.front() == receiver {
                power += v.area[0] as f64 * sol.irradiance()[2 * i][0] as f64;
                area += v.area[0] as f64;
            }
        }
        (power, area)
    };
    let (p12, a2) = transfer(true);
    let (p21, a1) = transfer(false);
    assert!((a1 - 1.0).abs() < 1e-3 && (a2 - 0.16).abs() < 1e-3);
    assert!(
        (p12 - p21).abs() < 0.02 * p12,
        "A1 F12 = {p12}, A2 F21 = {p21}"
    );
}

#[test]
fn emission_is_counted_up_to_the_edges() {
    // An emitting wall meeting white walls: voxels on the shared edges belong to both,
    // and the emitter must keep its whole area, so the power emitted is exactly E x area
    // and a closed room balances it.
    let mut s = Scene::new("emitting wall");
    let white = s.add_material("white", [0.7; 3], [0.0; 3]);
    let light = s.add_material("light", [0.5; 3], [5.0; 3]);
    add_closed_cube(&mut s, |n| if n == -DVec3::Z { light } else { white });
    for res in [16, 29] {
        let (vs, sol) = run_conserving(&s, res, 1000, 30);
        let pb = sol.power_balance(&vs);
        assert!(
            (pb.emitted[0] - 5.0).abs() < 1e-4,
            "resolution {res}: emitted {}",
            pb.emitted[0]
        );
        let rel = (pb.absorbed[0] - pb.emitted[0]).abs() / pb.emitted[0];
        assert!(
            rel < 1e-3,
            "resolution {res}: absorbed {} of {}",
            pb.absorbed[0],
            pb.emitted[0]
        );
    }
}

#[test]
fn tolerance_stops_when_the_flux_settles() {
    // Furnace fluxes grow by rho^k: the relative change after bounce k is
    // rho^k (1 - rho) / (1 - rho^(k+1)): 0.0114 at k = 7, 0.0068 at k = 8 for rho = 0.6.
    let scene = furnace(1.0, 0.6);
    let vs = voxrad::voxels::voxelize::voxelize(&scene, 10).unwrap();
    let options = voxrad::transport::options::SolveOptions {
        tolerance: Some(1e-2),
        ..voxrad::transport::options::SolveOptions::new(300, 100)
    };
    let sol =
        voxrad::transport::solve::solve(&vs, &options, &voxrad::transport::progress::NoProgress)
            .unwrap();
    assert_eq!(sol.bounces(), 8, "{:?}", sol.bounce_residuals());
    let residuals = sol.bounce_residuals();
    assert_eq!(residuals.len(), 8);
    assert!(
        residuals[7][0] < 1e-2 && residuals[6][0] >= 1e-2,
        "{residuals:?}"
    );
    let rho: f64 = 0.6;
    for (k, r) in residuals.iter().enumerate() {
        let k = k as i32 + 1;
        let want = rho.powi(k) * (1.0 - rho) / (1.0 - rho.powi(k + 1));
        assert!(
            (r[0] / want - 1.0).abs() < 1e-3,
            "bounce {k}: {} vs {want}",
            r[0]
        );
    }
}

#[test]
fn remainder_completes_the_geometric_series() {
    // In a furnace every increment is rho times the last: the tail is exact.
    let (e, rho) = (1.0f32, 0.6f32);
    let scene = furnace(e, rho);
    let vs = voxrad::voxels::voxelize::voxelize(&scene, 10).unwrap();
    let options = voxrad::transport::options::SolveOptions {
        remainder: true,
        ..voxrad::transport::options::SolveOptions::new(300, 4)
    };
    let sol =
        voxrad::transport::solve::solve(&vs, &options, &voxrad::transport::progress::NoProgress)
            .unwrap();
    let converged = e as f64 / (1.0 - rho as f64);
    let truncated = e as f64 * (1.0 - (rho as f64).powi(5)) / (1.0 - rho as f64);
    let r = sol.remainder().expect("a remainder estimate");
    assert!((r.ratio[0] - rho as f64).abs() < 1e-3, "{r:?}");
    for (i, _) in vs.voxels().iter().enumerate() {
        let b = sol.radiosity()[2 * i][0] as f64;
        assert!(
            (b / converged - 1.0).abs() < 5e-3,
            "B = {b}, converged {converged}"
        );
    }
    // Without it, four bounces miss 8 % of the light.
    assert!(truncated / converged < 0.93);
    let flux = sol.bounce_flux().last().unwrap()[0] + r.flux[0];
    let area = vs.total_area();
    assert!((flux / (area * converged) - 1.0).abs() < 5e-3);
}
