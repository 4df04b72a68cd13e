//! Sky visibility near objects against exact view factors: points on black surfaces under
//! a uniform sky of radiance L see H = pi L (1 - F), F the view factor of what hides the
//! sky, read by probes at the points. Every surface is black, so only visibility counts.
//! Each case runs at several resolutions: the error must stay small and fall.

mod common;

use glam::DVec3;
use voxrad::Probe;
use voxrad::pipeline::{Hooks, Request, solve};
use voxrad::scene::{Scene, Sky};

const L: f64 = 1.0;
const DIRECTIONS: u32 = 4000;
const PI: f64 = std::f64::consts::PI;

/// View factor from a point at `p` with unit normal `n` to the planar polygon `poly`
/// (Lambert's contour formula: the sum over edges of the angle each subtends times the
/// normal's component along its plane's normal), exact for a polygon wholly in front of
/// the point's plane.
fn polygon_view_factor(p: DVec3, n: DVec3, poly: &[DVec3]) -> f64 {
    let sum: f64 = (0..poly.len())
        .map(|i| {
            let (a, b) = (poly[i] - p, poly[(i + 1) % poly.len()] - p);
            let cross = a.cross(b);
            let gamma = a.angle_between(b);
            gamma * n.dot(cross.normalize())
        })
        .sum();
    (sum / (2.0 * PI)).abs()
}

/// The ground: the one-sided square `[0, size]^2` at `y = 0`, lit side up.
fn ground(s: &mut Scene, m: u32, size: f64) {
    s.add_quad(
        [
            DVec3::new(0.0, 0.0, 0.0),
            DVec3::new(0.0, 0.0, size),
            DVec3::new(size, 0.0, size),
            DVec3::new(size, 0.0, 0.0),
        ],
        m,
        false,
    );
}

/// A black scene under the uniform sky, the probes' irradiance at `points` (normal up),
/// at `resolution`.
fn sky_irradiance(mut s: Scene, resolution: u32, points: &[DVec3]) -> Vec<f64> {
    s.sky = Some(Sky {
        zenith: [L as f32; 3],
        horizon: [L as f32; 3],
        up: DVec3::Y,
    });
    let request = Request {
        resolution: Some(resolution),
        directions: Some(DIRECTIONS),
        bounces: Some(1),
        ..Request::default()
    };
    request.apply(&mut s).expect("settings");
    let solved = solve(s, &request, Hooks::default()).expect("solve");
    let probes: Vec<Probe> = points
        .iter()
        .map(|&point| Probe {
            name: format!("{point}"),
            point,
            normal: DVec3::Y,
        })
        .collect();
    solved
        .probes(&probes)
        .into_iter()
        .map(|v| v.expect("a probe on a surface").irradiance[0] as f64)
        .collect()
}

/// Relative errors at each resolution of `resolutions` against the expected `want`, with
/// `scene` building the scene; checks that the worst error at the finest resolution is
/// within `worst` and that the mean error falls from the coarsest to the finest.
fn check(
    name: &str,
    scene: impl Fn() -> Scene,
    points: &[DVec3],
    want: &[f64],
    resolutions: &[u32],
    worst: f64,
) {
    let mut means = Vec::new();
    for &resolution in resolutions {
        let got = sky_irradiance(scene(), resolution, points);
        let errors: Vec<f64> = got.iter().zip(want).map(|(g, w)| g / w - 1.0).collect();
        let mean = errors.iter().map(|e| e.abs()).sum::<f64>() / errors.len() as f64;
        let max = errors.iter().fold(0.0f64, |m, e| m.max(e.abs()));
        eprintln!(
            "{name} at {resolution}: mean {:.2} %, worst {:.2} %, errors {:?}",
            100.0 * mean,
            100.0 * max,
            errors
                .iter()
                .map(|e| (e * 1e4).round() / 1e2)
                .collect::<Vec<_>>()
        );
        means.push((mean, max));
    }
    let (first, last) = (means[0], means[means.len() - 1]);
    assert!(
        last.1 < worst,
        "{name}: worst error {:.2} %",
        100.0 * last.1
    );
    assert!(
        last.0 < first.0,
        "{name}: the mean error does not fall with resolution: {means:?}"
    );
}

#[test]
fn the_exact_view_factors_hold() {
    // A small square seen from far along its normal: F = area cos^2 / (pi d^2).
    let sq = common::square(DVec3::new(0.0, 10.0, 0.0), -DVec3::Y, 0.01);
    let f = polygon_view_factor(DVec3::ZERO, DVec3::Y, &sq);
    assert!((f / (1e-4 / (PI * 100.0)) - 1.0).abs() < 1e-4, "{f}");
    // A parallel square centred over the point, against Howell's corner formula.
    let corner = |a: f64, b: f64| {
        let (sa, sb) = ((1.0 + a * a).sqrt(), (1.0 + b * b).sqrt());
        (a / sa * (b / sa).atan() + b / sb * (a / sb).atan()) / (2.0 * PI)
    };
    let sq = common::square(DVec3::new(0.0, 1.0, 0.0), -DVec3::Y, 2.0);
    let f = polygon_view_factor(DVec3::ZERO, DVec3::Y, &sq);
    assert!((f - 4.0 * corner(1.0, 1.0)).abs() < 1e-12, "{f}");
    // A long wall of height h at distance d: the 2D crossed-strings result,
    // (1 - d / sqrt(d^2 + h^2)) / 2.
    let (d, h, long) = (0.3, 0.5, 1e5);
    let wall = wall_polygon(d, h, (-long, long));
    let f = polygon_view_factor(DVec3::ZERO, DVec3::Y, &wall);
    let strings = (1.0 - d / (d * d + h * h).sqrt()) / 2.0;
    assert!((f - strings).abs() < 1e-5, "{f} vs {strings}");
}

/// The wall `x = d`, `0 <= y <= h`, `z0 <= z <= z1`, as seen from the origin.
fn wall_polygon(d: f64, h: f64, (z0, z1): (f64, f64)) -> [DVec3; 4] {
    [
        DVec3::new(d, 0.0, z0),
        DVec3::new(d, h, z0),
        DVec3::new(d, h, z1),
        DVec3::new(d, 0.0, z1),
    ]
}

/// Points on the ground under and beside a floating plate: the plate's rim is free, and
/// its conservative voxels made it look half a voxel larger all round (1 to 5.6 % too little
/// sky at resolution 64 under and beside it, before lines passed beyond free rims).
#[test]
fn ground_under_a_floating_plate_sees_the_sky_minus_the_plate() {
    let (x, z, c) = ((0.3, 0.7), (0.3, 0.7), 0.2);
    let plate = [
        DVec3::new(x.0, c, z.0),
        DVec3::new(x.1, c, z.0),
        DVec3::new(x.1, c, z.1),
        DVec3::new(x.0, c, z.1),
    ];
    let scene = || {
        let mut s = Scene::new("plate");
        let black = s.add_material("black", [0.0; 3], [0.0; 3]);
        ground(&mut s, black, 1.0);
        s.add_quad(plate, black, true);
        s
    };
    let points: Vec<DVec3> = [(0.5, 0.5), (0.4, 0.45), (0.3, 0.5), (0.2, 0.5), (0.1, 0.3)]
        .iter()
        .map(|&(x, z)| DVec3::new(x, 0.0, z))
        .collect();
    let want: Vec<f64> = points
        .iter()
        .map(|&p| PI * L * (1.0 - polygon_view_factor(p, DVec3::Y, &plate)))
        .collect();
    check("plate", scene, &points, &want, &[32, 64, 128], 0.01);
}

/// Points on the ground at several distances from the foot of a long wall, a two-sided
/// plate standing on the ground whose top rim is free.
#[test]
fn ground_beside_a_wall_sees_the_sky_minus_the_wall() {
    let (foot, h, z) = (0.5, 0.25, (0.0, 1.0));
    let scene = || {
        let mut s = Scene::new("wall");
        let black = s.add_material("black", [0.0; 3], [0.0; 3]);
        ground(&mut s, black, 1.0);
        s.add_quad(wall_polygon(foot, h, z), black, true);
        s
    };
    let points: Vec<DVec3> = [0.05, 0.1, 0.2, 0.35]
        .iter()
        .map(|&d| DVec3::new(foot - d, 0.0, 0.5))
        .collect();
    let want: Vec<f64> = points
        .iter()
        .map(|&p| PI * L * (1.0 - polygon_view_factor(p, DVec3::Y, &wall_polygon(foot, h, z))))
        .collect();
    check("wall", scene, &points, &want, &[32, 64, 128], 0.012);
}

/// Points on the floor of a box open at the top see the sky through the opening only.
#[test]
fn the_floor_of_a_half_open_box_sees_the_sky_through_its_opening() {
    let (w, h) = (1.0, 0.6);
    let scene = || {
        let mut s = Scene::new("half-open box");
        let black = s.add_material("black", [0.0; 3], [0.0; 3]);
        ground(&mut s, black, w);
        let c = DVec3::new(w / 2.0, h / 2.0, w / 2.0);
        for n in [DVec3::X, -DVec3::X, DVec3::Z, -DVec3::Z] {
            // Inward-facing walls, one-sided.
            let centre = c - n * (w / 2.0);
            let (u, v) = (DVec3::Y * (h / 2.0), n.cross(DVec3::Y) * (w / 2.0));
            let quad = [
                centre - u - v,
                centre - u + v,
                centre + u + v,
                centre + u - v,
            ];
            let facing = (quad[1] - quad[0]).cross(quad[2] - quad[0]).dot(n) > 0.0;
            if facing {
                s.add_quad(quad, black, false);
            } else {
                s.add_quad([quad[0], quad[3], quad[2], quad[1]], black, false);
            }
        }
        s
    };
    let opening = [
        DVec3::new(0.0, h, 0.0),
        DVec3::new(w, h, 0.0),
        DVec3::new(w, h, w),
        DVec3::new(0.0, h, w),
    ];
    let points: Vec<DVec3> = [(0.5, 0.5), (0.25, 0.5), (0.15, 0.15)]
        .iter()
        .map(|&(x, z)| DVec3::new(x, 0.0, z))
        .collect();
    let want: Vec<f64> = points
        .iter()
        .map(|&p| PI * L * polygon_view_factor(p, DVec3::Y, &opening))
        .collect();
    check("half-open box", scene, &points, &want, &[32, 64, 128], 0.02);
}

/// Points on the ground near a sphere resting on it. A sphere wholly in front of a point's
/// plane has view factor (R / D)^2 cos(phi), D the distance to its centre and phi the
/// angle off the normal: here R^3 / D^3.
///
/// A closed curved mesh's conservative voxels stand up to a voxel proud of it: while
/// every line through them was blocked, the sky under the sphere's overhang came out 33,
/// 18 and 9 % low at resolutions 32, 64 and 128. Lines now pass them where they cross no
/// surface (`transport::curved`): 9.7, 0.7 and 0.9 % worst.
#[test]
fn ground_near_a_sphere_sees_the_sky_minus_the_sphere() {
    let (centre, r) = (DVec3::new(0.5, 0.2, 0.5), 0.2);
    let scene = || {
        let mut s = Scene::new("sphere");
        let black = s.add_material("black", [0.0; 3], [0.0; 3]);
        ground(&mut s, black, 1.0);
        common::add_icosphere(&mut s, (centre, r), 4, black, false);
        s
    };
    let points: Vec<DVec3> = [0.15, 0.2, 0.3, 0.4]
        .iter()
        .map(|&d| DVec3::new(centre.x - d, 0.0, centre.z))
        .collect();
    let want: Vec<f64> = points
        .iter()
        .map(|&p| {
            let dist = p.distance(centre);
            PI * L * (1.0 - (r / dist).powi(3))
        })
        .collect();
    check("sphere", scene, &points, &want, &[32, 64, 128], 0.015);
}
