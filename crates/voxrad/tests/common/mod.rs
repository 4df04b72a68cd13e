//! Scene builders and measurements shared by the physics tests.
#![allow(dead_code)]

use std::sync::atomic::{AtomicU64, Ordering};

use glam::DVec3;
use voxrad::scene::Scene;
use voxrad::transport::hooks::SolveHooks;
use voxrad::transport::options::SolveOptions;
use voxrad::transport::progress::{NoProgress, Progress};
use voxrad::transport::solution::Solution;
use voxrad::transport::solve::{solve, solve_with};
use voxrad::transport::state::SolverState;
use voxrad::voxels::model::VoxelScene;
use voxrad::voxels::voxelize::voxelize;

/// Solve (from `resume`, if given), keeping every state reported.
pub fn solve_keeping(
    vs: &VoxelScene,
    options: &SolveOptions,
    resume: Option<SolverState>,
) -> (Solution, Vec<SolverState>) {
    let mut states = Vec::new();
    let mut keep = |s: &SolverState| {
        states.push(s.clone());
        Ok(())
    };
    let hooks = SolveHooks {
        resume,
        on_state: Some(&mut keep),
        ..SolveHooks::default()
    };
    let sol = solve_with(vs, options, &NoProgress, hooks).unwrap();
    (sol, states)
}

/// The last progress report: the work done and the work planned.
pub struct Count(pub AtomicU64, pub AtomicU64);

impl Count {
    pub fn new() -> Count {
        Count(AtomicU64::new(0), AtomicU64::new(0))
    }
}

impl Progress for Count {
    fn report(&self, done: u64, total: u64) {
        self.0.store(done, Ordering::Relaxed);
        self.1.store(total, Ordering::Relaxed);
    }
}

pub fn run(
    scene: &Scene,
    resolution: u32,
    directions: u32,
    bounces: u32,
) -> (VoxelScene, Solution) {
    run_with(scene, resolution, SolveOptions::new(directions, bounces))
}

/// The same, conserving energy exactly (`--conserve`).
pub fn run_conserving(
    scene: &Scene,
    resolution: u32,
    directions: u32,
    bounces: u32,
) -> (VoxelScene, Solution) {
    let options = SolveOptions {
        conserve: true,
        ..SolveOptions::new(directions, bounces)
    };
    run_with(scene, resolution, options)
}

pub fn run_with(scene: &Scene, resolution: u32, options: SolveOptions) -> (VoxelScene, Solution) {
    let vs = voxelize(scene, resolution).expect("voxelise");
    let sol = solve(&vs, &options, &NoProgress).expect("solve");
    (vs, sol)
}

/// Area-weighted mean irradiance (channel 0) over the sides whose material is `material`.
pub fn mean_irradiance(vs: &VoxelScene, sol: &Solution, material: u32) -> f64 {
    let (mut sum, mut area) = (0.0, 0.0);
    for (i, v) in vs.voxels().iter().enumerate() {
        for s in 0..2 {
            if v.material.side(s) == Some(material) && v.area[s] > 0.0 {
                sum += v.area[s] as f64 * sol.irradiance()[2 * i + s][0] as f64;
                area += v.area[s] as f64;
            }
        }
    }
    sum / area
}

/// Largest irradiance (any channel) over every side of `material`, backing voxels included.
pub fn max_irradiance(vs: &VoxelScene, sol: &Solution, material: u32) -> f32 {
    let mut m = 0.0f32;
    for (i, v) in vs.voxels().iter().enumerate() {
        for s in 0..2 {
            if v.material.side(s) == Some(material) {
                m = m.max(sol.irradiance()[2 * i + s].into_iter().fold(0.0, f32::max));
            }
        }
    }
    m
}

/// Wall normals of the leak tests: along an axis, at 45 degrees, and oblique in all three
/// axes (two ways).
pub fn wall_normals() -> [DVec3; 4] {
    [
        DVec3::X,
        DVec3::new(1.0, 1.0, 0.0).normalize(),
        DVec3::new(1.0, 2.0, 3.0).normalize(),
        DVec3::new(-3.0, 1.0, 7.0).normalize(),
    ]
}

/// An orthonormal basis (u, v) of the plane with unit normal n.
pub fn basis(n: DVec3) -> (DVec3, DVec3) {
    let helper = if n.x.abs() < 0.9 { DVec3::X } else { DVec3::Y };
    let u = n.cross(helper).normalize();
    (u, n.cross(u))
}

/// The square of side `side` centred at `c` in the plane of unit normal `n`, wound so that
/// its lit side faces `n`.
pub fn square(c: DVec3, n: DVec3, side: f64) -> [DVec3; 4] {
    let (u, v) = basis(n);
    let h = 0.5 * side;
    [
        c - u * h - v * h,
        c + u * h - v * h,
        c + u * h + v * h,
        c - u * h + v * h,
    ]
}

/// Howell's catalogue, C-11: parallel, directly opposed rectangles a x b at distance c.
pub fn parallel_rectangles(a: f64, b: f64, c: f64) -> f64 {
    let (x, y) = (a / c, b / c);
    let (x1, y1) = ((1.0 + x * x).sqrt(), (1.0 + y * y).sqrt());
    2.0 / (std::f64::consts::PI * x * y)
        * ((x1 * x1 * y1 * y1 / (1.0 + x * x + y * y)).sqrt().ln()
            + x * y1 * (x / y1).atan()
            + y * x1 * (y / x1).atan()
            - x * x.atan()
            - y * y.atan())
}

/// Two opposed unit-area squares (edge `side`) at distance `gap`, their common normal `n`:
/// returns the scene and the (emitter, receiver) materials. Reflectance 0: the receiver's
/// irradiance is the form factor times the emitter's exitance (1).
pub fn opposed_squares(n: DVec3, side: f64, gap: f64) -> (Scene, u32, u32) {
    let mut s = Scene::new("opposed squares");
    let e = s.add_material("emitter", [0.0; 3], [1.0; 3]);
    let r = s.add_material("receiver", [0.0; 3], [0.0; 3]);
    s.add_quad(square(DVec3::ZERO, n, side), e, false);
    s.add_quad(square(n * gap, -n, side), r, false);
    (s, e, r)
}

/// The six inward-facing walls of the unit cube, wall of inward normal `n` in
/// material `material(n)`.
pub fn add_closed_cube(scene: &mut Scene, material: impl Fn(DVec3) -> u32) {
    let c = DVec3::splat(0.5);
    for n in [
        DVec3::X,
        DVec3::Y,
        DVec3::Z,
        -DVec3::X,
        -DVec3::Y,
        -DVec3::Z,
    ] {
        scene.add_quad(square(c - n * 0.5, n, 1.0), material(n), false);
    }
}

/// A furnace: the closed unit cube, every wall emitting `e` and reflecting `rho`.
pub fn furnace(e: f32, rho: f32) -> Scene {
    let mut s = Scene::new("furnace");
    let m = s.add_material("wall", [rho; 3], [e; 3]);
    add_closed_cube(&mut s, |_| m);
    s
}

/// A closed room: the unit cube with a red wall at x = 0 and a 0.3 x 0.3 light hanging
/// 0.15 under the ceiling, facing down.
pub fn closed_room() -> Scene {
    let mut s = Scene::new("closed room");
    let white = s.add_material("white", [0.7; 3], [0.0; 3]);
    let red = s.add_material("red", [0.6, 0.1, 0.1], [0.0; 3]);
    let light = s.add_material("light", [0.5; 3], [5.0; 3]);
    add_closed_cube(&mut s, |n| if n == DVec3::X { red } else { white });
    s.add_quad(
        square(DVec3::new(0.5, 0.5, 0.85), -DVec3::Z, 0.3),
        light,
        false,
    );
    s
}

/// Area-weighted mean irradiance of channel `c` over the sides of `material`.
pub fn mean_irradiance_channel(vs: &VoxelScene, sol: &Solution, material: u32, c: usize) -> f64 {
    let (mut sum, mut area) = (0.0, 0.0);
    for (i, v) in vs.voxels().iter().enumerate() {
        for s in 0..2 {
            if v.material.side(s) == Some(material) && v.area[s] > 0.0 {
                sum += v.area[s] as f64 * sol.irradiance()[2 * i + s][c] as f64;
                area += v.area[s] as f64;
            }
        }
    }
    sum / area
}

/// A sphere of centre `c` and radius `r`: the icosahedron subdivided `levels` times
/// (20 x 4^levels triangles, vertices shared exactly), lit outside, or inside when
/// `inward`. A closed curved mesh, every triangle its own plane.
pub fn add_icosphere(
    scene: &mut Scene,
    (c, r): (DVec3, f64),
    levels: u32,
    material: u32,
    inward: bool,
) {
    let t = (1.0 + 5f64.sqrt()) / 2.0;
    let mut v: Vec<DVec3> = [
        [-1.0, t, 0.0],
        [1.0, t, 0.0],
        [-1.0, -t, 0.0],
        [1.0, -t, 0.0],
        [0.0, -1.0, t],
        [0.0, 1.0, t],
        [0.0, -1.0, -t],
        [0.0, 1.0, -t],
        [t, 0.0, -1.0],
        [t, 0.0, 1.0],
        [-t, 0.0, -1.0],
        [-t, 0.0, 1.0],
    ]
    .iter()
    .map(|p| DVec3::from(*p).normalize())
    .collect();
    let mut faces: Vec<[usize; 3]> = vec![
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ];
    for _ in 0..levels {
        let mut middle = std::collections::HashMap::new();
        let mut mid = |a: usize, b: usize, v: &mut Vec<DVec3>| {
            *middle.entry((a.min(b), a.max(b))).or_insert_with(|| {
                v.push((v[a] + v[b]).normalize());
                v.len() - 1
            })
        };
        faces = faces
            .iter()
            .flat_map(|&[a, b, c]| {
                let (ab, bc, ca) = (mid(a, b, &mut v), mid(b, c, &mut v), mid(c, a, &mut v));
                [[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]
            })
            .collect();
    }
    for [a, b, d] in faces {
        let [a, b, d] = [a, b, d].map(|k| c + v[k] * r);
        let tri = if inward { [a, d, b] } else { [a, b, d] };
        scene.add_triangle(tri, material, false);
    }
}

/// Form factor from a differential area at `p` with unit normal `n` to the planar polygon
/// `verts`, wholly in front of it (Lambert's contour integral, exact): the irradiance
/// there from the polygon glowing with radiosity 1.
pub fn point_to_polygon(p: DVec3, n: DVec3, verts: &[DVec3]) -> f64 {
    let mut sum = 0.0;
    for k in 0..verts.len() {
        let a = (verts[k] - p).normalize();
        let b = (verts[(k + 1) % verts.len()] - p).normalize();
        let c = a.cross(b);
        let len = c.length();
        if len > 1e-15 {
            sum += len.atan2(a.dot(b)) * n.dot(c / len);
        }
    }
    sum.abs() / (2.0 * std::f64::consts::PI)
}

/// The faces of the box `[lo, hi]` that a point `p` outside it sees (those whose plane it
/// stands in front of), each as its four corners.
pub fn visible_box_faces(lo: DVec3, hi: DVec3, p: DVec3) -> Vec<[DVec3; 4]> {
    let mut faces = Vec::new();
    for axis in 0..3 {
        let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
        for (at, seen) in [
            (lo[axis], p[axis] < lo[axis]),
            (hi[axis], p[axis] > hi[axis]),
        ] {
            if !seen {
                continue;
            }
            let corner = |a: f64, b: f64| {
                let mut c = DVec3::ZERO;
                c[axis] = at;
                c[u] = a;
                c[v] = b;
                c
            };
            faces.push([
                corner(lo[u], lo[v]),
                corner(hi[u], lo[v]),
                corner(hi[u], hi[v]),
                corner(lo[u], hi[v]),
            ]);
        }
    }
    faces
}
