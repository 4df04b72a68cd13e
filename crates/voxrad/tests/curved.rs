//! Curved meshes: every triangle is its own plane, yet a smooth surface must not shadow
//! itself, and passing lines through it must not let light through a closed wall.

mod common;

use common::{add_closed_cube, add_icosphere};
use glam::DVec3;
use voxrad::scene::{Scene, Sky};
use voxrad::transport::options::{Scheme, SolveOptions};
use voxrad::transport::solution::Solution;
use voxrad::voxels::model::VoxelScene;

const RESOLUTION: u32 = 64;
const CENTRE: DVec3 = DVec3::splat(0.5);

/// Irradiance (channel 0) of every side of `material` that carries area: the surface
/// voxels, not the backings that only block.
fn irradiances(vs: &VoxelScene, sol: &Solution, material: u32) -> Vec<f32> {
    let mut out = Vec::new();
    for (i, v) in vs.voxels().iter().enumerate() {
        for s in 0..2 {
            if v.material.side(s) == Some(material) && v.area[s] > 0.0 {
                out.push(sol.irradiance()[2 * i + s][0]);
            }
        }
    }
    out
}

#[test]
fn convex_mesh_in_a_furnace_sees_only_the_room() {
    // Black walls emitting 1 all round: every direction from a convex body meets a wall,
    // so its irradiance is exactly 1 everywhere. Before the lines passed through a curved
    // surface's own voxels, the sphere's sides gathered 0.5 on average, some nothing.
    let mut s = Scene::new("sphere in a furnace");
    let wall = s.add_material("wall", [0.0; 3], [1.0; 3]);
    let grey = s.add_material("grey", [0.5; 3], [0.0; 3]);
    add_closed_cube(&mut s, |_| wall);
    add_icosphere(&mut s, (CENTRE, 0.25), 4, grey, false);
    let (vs, sol) = common::run(&s, RESOLUTION, 2000, 1);
    let h = irradiances(&vs, &sol, grey);
    assert!(h.len() > 4000, "{} sides", h.len());
    let mean = h.iter().map(|&x| x as f64).sum::<f64>() / h.len() as f64;
    let min = h.iter().copied().fold(f32::INFINITY, f32::min);
    // What is left is discretisation: a receiver's line starts at its voxel's centre,
    // up to a voxel under the surface, and may graze the body for a few voxels.
    assert!((mean - 1.0).abs() < 0.015, "mean irradiance {mean}");
    assert!(min > 0.85, "least irradiance {min}");
}

#[test]
fn convex_mesh_under_a_uniform_sky_sees_all_of_it() {
    // A lone black sphere under a uniform sky: nothing hides any of its hemispheres, so
    // every side's irradiance is pi L exactly. A receiver on a convex surface stands
    // behind the plane of every voxel of that surface its line meets, yet its line passes
    // above them (`Prepared::curved_front`): judged where the receiver stands, grazing
    // lines stopped on those voxels and the sphere saw 0.985 to 0.99 of its sky at
    // resolutions 64 to 256.
    let mut s = Scene::new("sphere under the sky");
    let black = s.add_material("black", [0.0; 3], [0.0; 3]);
    add_icosphere(&mut s, (CENTRE, 0.25), 5, black, false);
    s.sky = Some(Sky {
        zenith: [1.0; 3],
        horizon: [1.0; 3],
        up: DVec3::Y,
    });
    let (vs, sol) = common::run(&s, 128, 2000, 1);
    let seen = common::mean_irradiance(&vs, &sol, black) / std::f64::consts::PI;
    assert!(seen > 0.995, "the sphere sees {seen} of its sky");
}

#[test]
fn solid_sphere_in_a_furnace_sees_only_the_room() {
    // The same with voxel data (a labelled volume, as CT scans come): a ball of radius 16
    // cells in a hollow cube whose walls, two cells thick, are black and emit 1. Its
    // surface voxels' normals are estimated, so their planes are as many as a mesh's
    // triangles; before they lay on one smooth surface the ball's sides gathered 0.82 of
    // the light on average, 0.47 at worst (and its zero-area inner row next to nothing).
    let mut s = Scene::new("solid sphere in a furnace");
    let wall = s.add_material("wall", [0.0; 3], [1.0; 3]);
    let grey = s.add_material("grey", [0.5; 3], [0.0; 3]);
    let n = 64u32;
    let c = (n as f64 - 1.0) / 2.0;
    let mut labels = Vec::new();
    for z in 0..n {
        for y in 0..n {
            for x in 0..n {
                let p = DVec3::new(x as f64, y as f64, z as f64) - c;
                let border = [x, y, z].iter().any(|&k| k < 2 || k >= n - 2);
                labels.push(if border {
                    2
                } else {
                    u16::from(p.length() <= 16.0)
                });
            }
        }
    }
    s.solids.push(voxrad::scene::solid::Solid {
        origin: DVec3::ZERO,
        voxel_size: 1.0,
        dims: [n; 3],
        labels,
        materials: vec![u32::MAX, grey, wall],
    });
    let (vs, sol) = common::run(&s, n, 2000, 1);
    let h = irradiances(&vs, &sol, grey);
    assert!(h.len() > 2000, "{} sides", h.len());
    let mean = h.iter().map(|&x| x as f64).sum::<f64>() / h.len() as f64;
    let min = h.iter().copied().fold(f32::INFINITY, f32::min);
    assert!((mean - 1.0).abs() < 0.02, "mean irradiance {mean}");
    assert!(min > 0.85, "least irradiance {min}");
}

#[test]
fn solid_sphere_under_a_small_lamp_is_lit_up_to_its_terminator() {
    // A labelled ball of radius 16 cells under a 4 x 4 lamp, nothing else: its direct
    // light is E F, F the point-to-disc form factor towards the lamp, up to where the
    // lamp sets below the tangent plane. The shadow rays walk the voxels; before they
    // passed through the ball's own smooth surface, the band whose normal is 60 to 78
    // degrees from the lamp got 0.61 of its light (now 0.73). The side facing the lamp
    // gets about 10 % too much, before and after: the voxel emitters (not explained).
    let mut s = Scene::new("ball under a lamp");
    let grey = s.add_material("grey", [0.5; 3], [0.0; 3]);
    let lamp = s.add_material("lamp", [0.0; 3], [100.0; 3]);
    let (n, c) = (48u32, 23.5);
    let labels = (0..n * n * n)
        .map(|i| {
            let p = DVec3::new((i % n) as f64, (i / n % n) as f64, (i / n / n) as f64);
            u16::from((p - c).length() <= 16.0)
        })
        .collect();
    s.solids.push(voxrad::scene::solid::Solid {
        origin: DVec3::ZERO,
        voxel_size: 1.0,
        dims: [n; 3],
        labels,
        materials: vec![u32::MAX, grey],
    });
    let light = DVec3::new(24.0, 60.0, 24.0);
    s.add_quad(common::square(light, -DVec3::Y, 4.0), lamp, false);
    let options = SolveOptions {
        scheme: Scheme::Direct,
        ..SolveOptions::new(500, 1)
    };
    let (vs, sol) = common::run_with(&s, n, options);
    assert!(sol.shadow_rays() > 0);
    // Per band of the true normal's cosine towards the lamp: (gathered, expected).
    let mut bands = [(0.0, 0.0); 3];
    let mut underside = 0.0f32;
    for (i, v) in vs.voxels().iter().enumerate() {
        if v.material.front() != grey || v.area[0] <= 0.0 {
            continue;
        }
        let p = vs.grid().origin + (DVec3::from(v.pos.map(f64::from)) + 0.5) * vs.grid().voxel_size;
        // The ball's surface near the voxel: the cells' outer faces, half a cell past
        // the radius their centres are within.
        let normal = (p - c).normalize();
        let d = light - (DVec3::splat(c) + normal * 16.5);
        let cos = normal.dot(d.normalize());
        let form = 16.0 * cos.max(0.0) * (d.y / d.length())
            / (std::f64::consts::PI * d.length_squared() + 16.0);
        let h = sol.irradiance()[2 * i][0] as f64;
        let band = if cos > 0.5 {
            0
        } else if cos > 0.2 {
            1
        } else if cos > 0.05 {
            2
        } else {
            if cos < -0.2 {
                underside = underside.max(h as f32);
            }
            continue;
        };
        bands[band].0 += h;
        bands[band].1 += 100.0 * form;
    }
    let ratio = bands.map(|(h, e)| h / e);
    assert!((ratio[0] - 1.0).abs() < 0.15, "facing the lamp: {ratio:?}");
    assert!(ratio[1] > 0.7, "60 to 78 degrees: {ratio:?}");
    assert!(ratio[2] > 0.3, "near the terminator: {ratio:?}");
    assert_eq!(underside, 0.0, "the underside sees no lamp");
}

/// A sphere whose wall is two voxels thick (an outer surface lit outside, an inner one lit
/// inside), with the room's light outside it.
fn hollow_sphere(scheme: Scheme) -> (Scene, u32, SolveOptions) {
    let mut s = Scene::new("hollow sphere");
    let white = s.add_material("white", [0.7; 3], [0.0; 3]);
    let inside = s.add_material("inside", [0.7; 3], [0.0; 3]);
    let r = 0.25;
    add_icosphere(&mut s, (CENTRE, r), 4, white, false);
    add_icosphere(
        &mut s,
        (CENTRE, r - 2.0 / RESOLUTION as f64),
        4,
        inside,
        true,
    );
    match scheme {
        Scheme::Plain => {
            // Every wall emits: the lines carry all the light.
            let wall = s.add_material("wall", [0.5; 3], [1.0; 3]);
            add_closed_cube(&mut s, |_| wall);
        }
        Scheme::Direct => {
            // A small lamp under the ceiling: its light goes by shadow rays, the
            // reflected light by the lines.
            let lamp = s.add_material("lamp", [0.5; 3], [20.0; 3]);
            add_closed_cube(&mut s, |_| white);
            s.add_quad(
                common::square(DVec3::new(0.5, 0.95, 0.5), -DVec3::Y, 0.2),
                lamp,
                false,
            );
        }
    }
    let options = SolveOptions {
        scheme,
        ..SolveOptions::new(1000, 4)
    };
    (s, inside, options)
}

#[test]
fn hollow_curved_wall_keeps_its_inside_dark() {
    for scheme in [Scheme::Plain, Scheme::Direct] {
        let (s, inside, options) = hollow_sphere(scheme);
        let (vs, sol) = common::run_with(&s, RESOLUTION, options);
        assert_eq!(sol.bounces(), 4, "{scheme:?}");
        assert_eq!(
            sol.shadow_rays() > 0,
            scheme == Scheme::Direct,
            "{scheme:?}"
        );
        let h = irradiances(&vs, &sol, inside);
        assert!(h.len() > 2000, "{scheme:?}: {} sides", h.len());
        let max = h.iter().copied().fold(0.0f32, f32::max);
        assert!(
            max == 0.0,
            "{scheme:?}: light inside the closed sphere: {max}"
        );
        // And the outside is lit: the wall is seen, not merely everything dark.
        let outside = irradiances(&vs, &sol, 0);
        let lit = outside.iter().filter(|&&x| x > 0.0).count();
        assert!(
            lit > outside.len() / 2,
            "{scheme:?}: {lit} of {}",
            outside.len()
        );
    }
}

#[test]
fn open_bowl_sees_nothing_below_its_rim() {
    // A one-sided hemispherical bowl, lit inside, over an emitting floor, the other
    // walls black: from inside the bowl only what lies above the rim's plane is seen,
    // and that is black. Lines through the bowl's own curved voxels must not reach the
    // floor. What little arrives comes through the free rim, whose voxels are partly
    // transparent (their coverage) so that a surface's edge does not dilate it.
    let mut s = Scene::new("bowl");
    let black = s.add_material("black", [0.0; 3], [0.0; 3]);
    let floor = s.add_material("floor", [0.0; 3], [1.0; 3]);
    let bowl = s.add_material("bowl", [0.5; 3], [0.0; 3]);
    add_closed_cube(&mut s, |n| if n == DVec3::Y { floor } else { black });
    let mut sphere = Scene::new("sphere");
    add_icosphere(&mut sphere, (CENTRE, 0.25), 4, bowl, true);
    for t in &sphere.triangles {
        if t.vertices.iter().all(|v| v.y <= 0.5 + 1e-9) {
            s.add_triangle(t.vertices, bowl, false);
        }
    }
    let (vs, sol) = common::run(&s, RESOLUTION, 2000, 1);
    let h = irradiances(&vs, &sol, bowl);
    assert!(h.len() > 1500, "{} sides", h.len());
    let max = h.iter().copied().fold(0.0f32, f32::max);
    let mean = h.iter().map(|&x| x as f64).sum::<f64>() / h.len() as f64;
    assert!(
        max < 0.01,
        "the floor's light reached the bowl's inside: {max}"
    );
    assert!(mean < 1e-4, "mean irradiance inside the bowl {mean}");
}

/// A closed inward-facing icosphere of material `m`, its cap above `y0` (if any) mirrored
/// down into it: a dent, which seen from inside is a bump whose front is convex, where
/// lines pass the proud voxels of the shell.
fn inward_shell(s: &mut Scene, m: u32, dent: Option<f64>) {
    let mut sphere = Scene::new("sphere");
    add_icosphere(&mut sphere, (CENTRE, 0.25), 4, m, true);
    for t in &sphere.triangles {
        let v = t.vertices.map(|p| match dent {
            Some(y0) if p.y > y0 => DVec3::new(p.x, 2.0 * y0 - p.y, p.z),
            _ => p,
        });
        s.add_triangle(v, m, false);
    }
}

/// A black two-sided plate inside the shell, below its centre: every line from it meets
/// the shell's inside first, so whatever it gathers came through the shell.
fn probe_plate(s: &mut Scene) -> u32 {
    let m = s.add_material("probe", [0.0; 3], [0.0; 3]);
    s.add_quad(
        common::square(CENTRE - DVec3::Y * 0.05, DVec3::Y, 0.1),
        m,
        true,
    );
    m
}

/// The largest irradiance of any side of material `m`.
fn max_irradiance(vs: &VoxelScene, sol: &Solution, m: u32) -> f32 {
    irradiances(vs, sol, m).into_iter().fold(0.0, f32::max)
}

#[test]
fn closed_inward_shell_lets_no_sky_through() {
    for dent in [None, Some(CENTRE.y + 0.15)] {
        for res in [32, 48, 64] {
            let mut s = Scene::new("dome");
            let inside = s.add_material("inside", [0.0; 3], [0.0; 3]);
            inward_shell(&mut s, inside, dent);
            let plate = probe_plate(&mut s);
            s.sky = Some(voxrad::scene::Sky {
                zenith: [1.0; 3],
                horizon: [1.0; 3],
                up: DVec3::Y,
            });
            let (vs, sol) = common::run_with(&s, res, SolveOptions::new(2000, 2));
            assert!(!irradiances(&vs, &sol, plate).is_empty());
            let max = max_irradiance(&vs, &sol, plate);
            assert_eq!(
                max, 0.0,
                "dent {dent:?}, resolution {res}: sky inside {max}"
            );
        }
    }
}

#[test]
fn closed_inward_shell_lets_no_lamp_light_through() {
    for dent in [None, Some(CENTRE.y + 0.15)] {
        for res in [32, 64] {
            let mut s = Scene::new("dome and lamp");
            let inside = s.add_material("inside", [0.0; 3], [0.0; 3]);
            let plate = probe_plate(&mut s);
            let white = s.add_material("white", [0.8; 3], [0.0; 3]);
            let lamp = s.add_material("lamp", [0.0; 3], [20.0; 3]);
            inward_shell(&mut s, inside, dent);
            add_closed_cube(&mut s, |_| white);
            s.add_quad(
                common::square(DVec3::new(0.5, 0.95, 0.5), -DVec3::Y, 0.2),
                lamp,
                false,
            );
            let (vs, sol) = common::run_with(&s, res, SolveOptions::new(1000, 4));
            let max = max_irradiance(&vs, &sol, plate);
            assert_eq!(
                max, 0.0,
                "dent {dent:?}, resolution {res}: lamp light inside {max}"
            );
            let room = irradiances(&vs, &sol, white);
            let lit = room.iter().filter(|&&h| h > 0.0).count();
            assert!(
                lit > room.len() / 2,
                "the room is lit: {lit} of {}",
                room.len()
            );
        }
    }
}

#[test]
fn a_scanned_mesh_is_one_surface_not_a_web_of_edges() {
    // The Stanford bunny: 69 451 triangles, most smaller than a voxel at 128, and a
    // scan's triangles turn from their neighbours by more than the crease angle at random.
    // Triangles of one smooth surface meeting in a voxel make no edge there. When they
    // did, 2.3 % of the bunny's surface voxels were edges here (84 of 56 276 now), and
    // 5.7 % of them at 256 in `scripts/scenes/bunny-yard.toml`, whose edges and their
    // backings hid 6 % of the hemisphere from the surface around them.
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/meshes");
    if !path.is_dir() {
        println!("skipped: {} is absent", path.display());
        return;
    }
    let text = r#"
        [[materials]]
        name = "grey"
        reflectance = [0.5, 0.5, 0.5]
        [[objects]]
        type = "mesh"
        path = "stanford-bunny.obj"
        material = "grey"
    "#;
    let s = Scene::from_toml_str(text, &path.join("bunny.toml")).expect("the bunny loads");
    let vs = voxrad::voxels::voxelize::voxelize(&s, 128).expect("voxelise");
    let surface = (0..vs.voxels().len())
        .filter(|&i| vs.voxels()[i].area[0] > 0.0)
        .count();
    let edges = (0..vs.voxels().len())
        .filter(|&i| vs.edge_surfaces(i).is_some())
        .count();
    assert!(surface > 5000, "{surface} surface voxels");
    assert!(
        (edges as f64) < 0.005 * surface as f64,
        "{edges} of {surface} surface voxels are edges"
    );
}
