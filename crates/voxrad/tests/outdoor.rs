//! Light from outside the scene against analytic answers: a sky over a floor and a sun
//! casting a box's shadow.

mod common;

use glam::DVec3;
use voxrad::scene::{Scene, Sky, Sun};
use voxrad::voxels::model::VoxelScene;

const RHO: f32 = 0.5;

/// A one-sided floor (lit side +y) of side 1, and its material.
fn floor() -> (Scene, u32) {
    let mut s = Scene::new("floor");
    let m = s.add_material("floor", [RHO; 3], [0.0; 3]);
    s.add_quad(
        [
            DVec3::new(0.0, 0.0, 0.0),
            DVec3::new(0.0, 0.0, 1.0),
            DVec3::new(1.0, 0.0, 1.0),
            DVec3::new(1.0, 0.0, 0.0),
        ],
        m,
        false,
    );
    (s, m)
}

/// Irradiance (channel `c`) of the up-facing side of the voxel nearest `p`.
fn irradiance_at(
    vs: &VoxelScene,
    sol: &voxrad::transport::solution::Solution,
    p: DVec3,
    c: usize,
) -> f32 {
    let (i, _) = vs
        .voxels()
        .iter()
        .enumerate()
        .filter(|(_, v)| v.normal.y > 0.9 && v.area[0] > 0.0)
        .map(|(i, v)| (i, vs.grid().center(v.pos).distance(p)))
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .expect("a floor voxel");
    sol.irradiance()[2 * i][c]
}

#[test]
fn uniform_sky_lights_an_open_floor_with_pi_times_its_radiance() {
    let (mut s, m) = floor();
    let l = [0.2f32, 0.5, 1.0];
    s.sky = Some(Sky {
        zenith: l,
        horizon: l,
        up: DVec3::Y,
    });
    let (vs, sol) = common::run(&s, 24, 500, 1);
    for (c, l) in l.into_iter().enumerate() {
        // Nothing hides any of the floor's hemisphere: H = pi L, exactly up to rounding
        // (receivers' hemispheres are normalised).
        let h = common::mean_irradiance_channel(&vs, &sol, m, c);
        let want = std::f64::consts::PI * l as f64;
        assert!((h / want - 1.0).abs() < 1e-4, "channel {c}: {h} vs {want}");
    }
    // Power in from the sky is what the floor absorbs plus what it sends back out.
    let pb = sol.power_balance(&vs);
    for c in 0..3 {
        let out = pb.absorbed[c] + pb.escaped[c];
        assert!((out / pb.received[c] - 1.0).abs() < 1e-4, "{pb:?}");
        assert_eq!(pb.emitted[c], 0.0);
    }
}

#[test]
fn gradient_sky_matches_the_cosine_weighted_integral() {
    let (mut s, m) = floor();
    let (zenith, horizon) = (1.0f32, 0.25f32);
    s.sky = Some(Sky {
        zenith: [zenith; 3],
        horizon: [horizon; 3],
        up: DVec3::Y,
    });
    let (vs, sol) = common::run(&s, 24, 2000, 1);
    // L = horizon + (zenith - horizon) cos(theta): H = pi horizon + 2 pi / 3 (zenith - horizon).
    let pi = std::f64::consts::PI;
    let want = pi * horizon as f64 + 2.0 * pi / 3.0 * (zenith - horizon) as f64;
    let h = common::mean_irradiance_channel(&vs, &sol, m, 0);
    assert!((h / want - 1.0).abs() < 0.01, "{h} vs {want}");
    // A floor facing down sees only the horizon's radiance.
    let mut down = s.clone();
    down.sky.as_mut().unwrap().up = -DVec3::Y;
    let (vs, sol) = common::run(&down, 24, 2000, 1);
    let h = common::mean_irradiance_channel(&vs, &sol, m, 0);
    let want = pi * horizon as f64;
    assert!((h / want - 1.0).abs() < 1e-3, "{h} vs {want}");
}

#[test]
fn sun_casts_the_hard_shadow_of_a_box() {
    // From +x, and from -x: regression, a sun direction that is not its line pair's
    // representative (dominant component negative) once lit the wrong sides.
    for from in [1.0, -1.0] {
        sun_shadow(from);
    }
}

fn sun_shadow(from: f64) {
    let (mut s, m) = floor();
    let wall = s.add_material("box", [0.5; 3], [0.0; 3]);
    // A box 0.2 wide and 0.3 tall in the middle; the sun 45 degrees up, from +x.
    s.add_box(DVec3::new(0.4, 0.0, 0.4), DVec3::new(0.6, 0.3, 0.6), wall);
    let e = 1000.0f32;
    let elevation = 45f64.to_radians();
    s.sun = Some(Sun {
        direction: DVec3::new(from * elevation.cos(), elevation.sin(), 0.0),
        irradiance: [e; 3],
    });
    let (vs, sol) = common::run(&s, 64, 100, 1);
    // The box's shadow runs 0.3 / tan(45 deg) = 0.3 towards -x from its foot at x = 0.4.
    let x = |x: f64| 0.5 + from * (x - 0.5);
    let shadowed = irradiance_at(&vs, &sol, DVec3::new(x(0.25), 0.0, 0.5), 0);
    let lit = irradiance_at(&vs, &sol, DVec3::new(x(0.8), 0.0, 0.5), 0);
    let beside = irradiance_at(&vs, &sol, DVec3::new(x(0.25), 0.0, 0.15), 0);
    let direct = e * elevation.sin() as f32;
    assert_eq!(shadowed, 0.0, "no sky and no bounce: a shadow is black");
    assert!((lit / direct - 1.0).abs() < 0.005, "{lit} vs {direct}");
    assert!(
        (beside / direct - 1.0).abs() < 0.005,
        "{beside} vs {direct}"
    );
    // The lit area is the floor minus the box's foot and shadow: count lit floor voxels.
    let floor_voxels: Vec<usize> = (0..vs.voxels().len())
        .filter(|&i| vs.voxels()[i].material.front() == m && vs.voxels()[i].area[0] > 0.0)
        .collect();
    let dark = floor_voxels
        .iter()
        .filter(|&&i| sol.irradiance()[2 * i][0] < 0.5 * direct)
        .count() as f64;
    // Foot 0.2 x 0.2 plus shadow 0.3 x 0.2 = 0.1 of the unit floor, up to a voxel's rim.
    let fraction = dark / floor_voxels.len() as f64;
    assert!((fraction - 0.1).abs() < 0.02, "{fraction}");
}

/// Regression: scenes of solids (.vox, volumes) lost their sky and sun on the way to the
/// solver, and outdoor MagicaVoxel models rendered black.
#[test]
fn solids_are_lit_by_sky_and_sun() {
    let mut s = Scene::new("slab");
    let m = s.add_material("stone", [RHO; 3], [0.0; 3]);
    let dims = [12, 12, 3];
    s.solids.push(voxrad::scene::solid::Solid {
        origin: DVec3::ZERO,
        voxel_size: 1.0,
        dims,
        labels: vec![1; 12 * 12 * 3],
        materials: vec![0, m],
    });
    s.settings.resolution = 12;
    let l = 0.5f32;
    s.sky = Some(Sky {
        zenith: [l; 3],
        horizon: [l; 3],
        up: DVec3::Z,
    });
    s.sun = Some(Sun {
        direction: DVec3::Z,
        irradiance: [2.0; 3],
    });
    let (vs, sol) = common::run(&s, 12, 500, 1);
    let pb = sol.power_balance(&vs);
    assert!(pb.received[0] > 0.0, "{pb:?}");
    // The middle of the top face sees the whole sky and the sun overhead.
    let centre = vs.grid().to_grid(DVec3::new(6.5, 6.5, 2.5)).floor();
    let top = vs
        .find(centre.to_array().map(|c| c as i64))
        .expect("a voxel on the top face");
    let h = sol.irradiance()[2 * top][0];
    let want = std::f32::consts::PI * l + 2.0;
    assert!((h / want - 1.0).abs() < 0.01, "{h} vs {want}");
}

#[test]
fn sun_behind_a_surface_does_not_light_it() {
    let (mut s, m) = floor();
    s.sun = Some(Sun {
        direction: DVec3::new(0.3, -1.0, 0.2).normalize(),
        irradiance: [500.0; 3],
    });
    let (vs, sol) = common::run(&s, 16, 100, 1);
    assert_eq!(common::max_irradiance(&vs, &sol, m), 0.0);
}

/// Probes, lightmaps and the smooth render take the sun's light at the point (one
/// shadow ray towards it), so a shadow edge is as sharp as the geometry: a twentieth of
/// a voxel either side of the box's exact shadow line reads dark and fully lit, where
/// the voxels alone blur the edge over a voxel or two. The same reading away from the
/// edge is what the voxels give.
#[test]
fn probes_see_the_sun_shadow_edge_at_the_point() {
    use voxrad::pipeline::{Hooks, Request, solve};
    use voxrad::{Probe, ProbeValue};
    let (mut s, _) = floor();
    let black = s.add_material("box", [0.0; 3], [0.0; 3]);
    s.add_box(DVec3::new(0.4, 0.0, 0.4), DVec3::new(0.6, 0.3, 0.6), black);
    let e = 1000.0f32;
    let elevation = 45f64.to_radians();
    s.sun = Some(Sun {
        direction: DVec3::new(elevation.cos(), elevation.sin(), 0.0),
        irradiance: [e; 3],
    });
    let resolution = 32;
    let request = Request {
        resolution: Some(resolution),
        directions: Some(200),
        bounces: Some(1),
        ..Request::default()
    };
    request.apply(&mut s).unwrap();
    let solved = solve(s, &request, Hooks::default()).unwrap();
    let voxel = 1.0 / resolution as f64;
    // The shadow ends at x = 0.4 - 0.3 / tan(45 deg) = 0.1.
    let edge = 0.1;
    let probe = |x: f64, z: f64| Probe {
        name: format!("{x} {z}"),
        point: DVec3::new(x, 0.0, z),
        normal: DVec3::Y,
    };
    let read = |p: Probe| -> f32 {
        let v: Option<ProbeValue> = solved.probes(&[p])[0];
        v.expect("a probe on the floor").irradiance[0]
    };
    let direct = e * elevation.sin() as f32;
    for dz in [0.45, 0.5, 0.55] {
        let inside = read(probe(edge + 0.05 * voxel, dz));
        let outside = read(probe(edge - 0.05 * voxel, dz));
        assert!(
            inside < 1e-3 * direct,
            "in the shadow at z = {dz}: {inside}"
        );
        assert!(
            (outside / direct - 1.0).abs() < 1e-3,
            "lit at z = {dz}: {outside} vs {direct}"
        );
        // Along the shadow's side edge (z = 0.4) too.
        let beside = read(probe(0.3, 0.4 - 0.05 * voxel));
        let under = read(probe(0.3, 0.4 + 0.05 * voxel));
        assert!((beside / direct - 1.0).abs() < 1e-3, "{beside}");
        assert!(under < 1e-3 * direct, "{under}");
    }
    // Far from any edge the probe reads what the voxels hold.
    let far = read(probe(0.85, 0.15));
    assert!((far / direct - 1.0).abs() < 1e-3, "{far}");
}
