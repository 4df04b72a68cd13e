//! Surfaces of solids: the voxels of a label grid that lines can reach, with normals,
//! heights, planes and areas estimated on the digital surface. No triangles are made.
//!
//! **Leaks.** The solver's lines are naive (26-connected). A solid voxel with an empty
//! 26-neighbour (cells outside the grid are empty) is a surface voxel; one whose 26
//! neighbours are all solid is skipped. Any 26-path from empty space to a skipped voxel
//! steps on a surface voxel first, so no line enters a solid without meeting its surface.
//!
//! **Normals.** An integral invariant: `n ~ -sum_q w(|q - p|) (q - p)` over the solid
//! cells `q` of a ball of radius [`RADIUS`] around `p` (Gaussian weights), i.e. away from
//! the local solid centroid. Where that sum vanishes the exposed 6-faces decide. Inside a
//! flat axis-aligned patch the face normal is kept exactly (see `flat_face`). A voxel
//! exposed on two opposite faces (a wall one voxel thin) has no preferred side: it becomes
//! two-sided, normal along that axis, with the same material both sides.
//!
//! **Heights.** The surface of a solid lies outside its boundary voxels' centres: on an
//! axis-aligned face, half a voxel out. A voxel with exposed faces in front of its normal
//! takes the mean of their centres projected on the normal (weighted by `|n . f|`); one
//! with no exposed face (the inner row of a staircase) takes the depth at which a plane
//! would leave its ball's solid fraction: `depth = (solid fraction - 1/2) / slope`.
//!
//! **Planes.** Voxels with the same quantised normal and plane offset `n . c - height`
//! (rounded to half a voxel) share a plane id, so a flat face's voxels pass through each
//! other as a mesh plane's do; parallel sheets are at least a voxel apart, so they never
//! share one.
//!
//! **Areas.** `h^2 sum_f |n . f|` over the exposed 6-faces `f`: each axis-aligned face
//! of a staircase stands for `|n . f|` of the surface it approximates.

use std::collections::HashMap;

use glam::{DVec3, Vec3};
use rayon::prelude::*;

use crate::scene::solid::Solid;
use crate::voxels::model::{SideMaterials, SurfaceVoxel, Voxel};

/// Radius, in voxels, of the ball the normal and the height are estimated over: large
/// enough to average a staircase out, small against the features of real models.
pub const RADIUS: i64 = 4;
/// Standard deviation of the Gaussian weights, voxels.
const SIGMA: f64 = 2.0;
/// Octahedral normal quantisation: `QUANT x QUANT` codes, about 0.7 degrees apart (odd,
/// so that the axes are codes: flat axis-aligned faces keep exact normals).
/// `inverse_hemisphere_sums` costs O(distinct normals x directions): a curved solid's
/// per-voxel normals would each cost a hemisphere sum, the codes bound the count.
const QUANT: u32 = 255;

const FACES: [[i64; 3]; 6] = [
    [1, 0, 0],
    [-1, 0, 0],
    [0, 1, 0],
    [0, -1, 0],
    [0, 0, 1],
    [0, 0, -1],
];

/// Whether solid cell `p` of `s` has an empty 26-neighbour (the grid's outside is empty).
pub fn is_boundary(s: &Solid, p: [i64; 3]) -> bool {
    for dx in -1..=1 {
        for dy in -1..=1 {
            for dz in -1..=1 {
                if s.label([p[0] + dx, p[1] + dy, p[2] + dz]) == 0 {
                    return true;
                }
            }
        }
    }
    false
}

/// Number of surface voxels of `s` (its solid cells on the 26-boundary).
pub fn count_boundary(s: &Solid) -> u64 {
    let [nx, ny, nz] = s.dims.map(i64::from);
    (0..nz)
        .into_par_iter()
        .map(|z| {
            let mut n = 0u64;
            for y in 0..ny {
                for x in 0..nx {
                    let p = [x, y, z];
                    if s.label(p) != 0 && is_boundary(s, p) {
                        n += 1;
                    }
                }
            }
            n
        })
        .sum()
}

/// Quantise a unit normal to its octahedral code and the unit vector the code stands for.
pub fn quantised_normal(n: DVec3) -> (u32, Vec3) {
    let l1 = n.x.abs() + n.y.abs() + n.z.abs();
    let sign = |x: f64| if x >= 0.0 { 1.0 } else { -1.0 };
    let (mut u, mut v) = (n.x / l1, n.y / l1);
    if n.z < 0.0 {
        (u, v) = ((1.0 - v.abs()) * sign(u), (1.0 - u.abs()) * sign(v));
    }
    let q = |x: f64| (((x * 0.5 + 0.5) * (QUANT - 1) as f64).round() as u32).min(QUANT - 1);
    let (qu, qv) = (q(u), q(v));
    let d = |c: u32| c as f64 / (QUANT - 1) as f64 * 2.0 - 1.0;
    let (mut u, mut v) = (d(qu), d(qv));
    let z = 1.0 - u.abs() - v.abs();
    if z < 0.0 {
        (u, v) = ((1.0 - v.abs()) * sign(u), (1.0 - u.abs()) * sign(v));
    }
    let decoded = DVec3::new(u, v, z).normalize();
    (qu * QUANT + qv, decoded.as_vec3())
}

struct Ball {
    cells: Vec<([i64; 3], f64)>,
    /// Fraction of the ball's cells per unit depth of a plane through it (the share of
    /// one axis-aligned layer): the slope of solid fraction against depth.
    slope: f64,
}

fn ball() -> Ball {
    let mut cells = Vec::new();
    let mut layer = 0usize;
    for dx in -RADIUS..=RADIUS {
        for dy in -RADIUS..=RADIUS {
            for dz in -RADIUS..=RADIUS {
                let d2 = dx * dx + dy * dy + dz * dz;
                if d2 <= RADIUS * RADIUS {
                    cells.push(([dx, dy, dz], (-(d2 as f64) / (2.0 * SIGMA * SIGMA)).exp()));
                    layer += usize::from(dz == 0);
                }
            }
        }
    }
    let slope = layer as f64 / cells.len() as f64;
    Ball { cells, slope }
}

/// One surface voxel before its plane id is known: plane key (normal code, two-sided,
/// offset in half voxels).
pub(crate) struct Estimated {
    pub voxel: SurfaceVoxel,
    pub plane_key: (u32, bool, i64),
}

/// The surface voxels of `s`, placed at grid position `offset + cell`. `voxel_size` is the
/// grid's (scene units), for the areas. Plane ids are left 0: see [`assign_planes`].
pub(crate) fn extract(s: &Solid, offset: [i64; 3], voxel_size: f64) -> Vec<Estimated> {
    let ball = ball();
    let [nx, ny, nz] = s.dims.map(i64::from);
    let h2 = (voxel_size * voxel_size) as f32;
    // Parallel over x slabs; each slab's voxels come out in (x, y, z) order.
    (0..nx)
        .into_par_iter()
        .flat_map_iter(|x| {
            let mut out = Vec::new();
            for y in 0..ny {
                for z in 0..nz {
                    let p = [x, y, z];
                    let label = s.label(p);
                    if label == 0 || !is_boundary(s, p) {
                        continue;
                    }
                    let material = s.materials[label as usize];
                    let pos = [0, 1, 2].map(|a| (p[a] + offset[a]) as u32);
                    out.push(estimate(s, p, pos, material, &ball, h2));
                }
            }
            out
        })
        .collect()
}

fn estimate(
    s: &Solid,
    p: [i64; 3],
    pos: [u32; 3],
    material: u32,
    ball: &Ball,
    h2: f32,
) -> Estimated {
    let at = |d: [i64; 3]| s.label([p[0] + d[0], p[1] + d[1], p[2] + d[2]]) != 0;
    let vec = |d: [i64; 3]| DVec3::new(d[0] as f64, d[1] as f64, d[2] as f64);
    let exposed: Vec<DVec3> = FACES.iter().filter(|f| !at(**f)).map(|f| vec(*f)).collect();
    let thin_axis = (0..3).find(|&a| !at(FACES[2 * a]) && !at(FACES[2 * a + 1]));
    let centre = vec(pos.map(i64::from)) + 0.5;

    if let Some(a) = thin_axis {
        // No preferred side: both faces of a one-voxel wall, each half a voxel out.
        let n = vec(FACES[2 * a]);
        let (code, normal) = quantised_normal(n);
        let side = |sign: f64| {
            exposed
                .iter()
                .map(|f| (sign * n.dot(*f)).max(0.0) as f32)
                .sum::<f32>()
                * h2
        };
        let offset = n.dot(centre);
        return Estimated {
            voxel: SurfaceVoxel {
                voxel: Voxel {
                    pos,
                    normal,
                    plane: 0,
                    material: SideMaterials::two_sided(material, material),
                    area: [side(1.0), side(-1.0)],
                },
                height: -0.5,
                back_height: -0.5,
                smooth: crate::voxels::model::NO_SURFACE,
            },
            plane_key: (code, true, (offset * 2.0).round() as i64),
        };
    }

    let mut moment = DVec3::ZERO;
    let (mut solid, mut wsum) = (0usize, 0.0);
    for &(d, w) in &ball.cells {
        wsum += w;
        if at(d) {
            moment += w * vec(d);
            solid += 1;
        }
    }
    let mut empty_dirs = Vec::new();
    for dx in -1..=1 {
        for dy in -1..=1 {
            for dz in -1..=1 {
                if !at([dx, dy, dz]) {
                    empty_dirs.push(vec([dx, dy, dz]));
                }
            }
        }
    }
    let empty26: DVec3 = empty_dirs.iter().sum();
    let faces: DVec3 = exposed.iter().sum();
    let integral = -moment;
    let n = if let Some(f) = flat_face(&at, &exposed) {
        f
    } else if integral.length() > 1e-6 * wsum && agrees(integral, &exposed, empty26) {
        integral
    } else if faces.length() > 0.0 {
        faces
    } else if empty26.length() > 0.0 {
        empty26
    } else {
        DVec3::Z
    }
    .normalize();
    let (code, normal) = quantised_normal(n);
    let n = normal.as_dvec3();

    let front: f64 = exposed.iter().map(|f| n.dot(*f).max(0.0)).sum();
    let height = if front > 1e-9 {
        // The exposed faces' centres `c + f/2`, projected on the normal.
        -exposed
            .iter()
            .map(|f| {
                let c = n.dot(*f).max(0.0);
                c * 0.5 * c
            })
            .sum::<f64>()
            / front
    } else {
        let fraction = solid as f64 / ball.cells.len() as f64;
        let depth = ((fraction - 0.5) / ball.slope).clamp(0.1, 1.8);
        // At least out to the edge or corner the empty neighbours touch: at a concave
        // crease (a voxel seen only across its edge) the surface point is then on both
        // faces' planes, and what it sees along them is their front, not their back.
        let corner = empty_dirs
            .iter()
            .map(|e| 0.5 * n.dot(*e))
            .fold(0.0f64, f64::max);
        -depth.max(corner)
    };
    let area = exposed.iter().map(|f| n.dot(*f).abs()).sum::<f64>() as f32 * h2;
    let offset = n.dot(centre) - height;
    Estimated {
        voxel: SurfaceVoxel {
            voxel: Voxel {
                pos,
                normal,
                plane: 0,
                material: SideMaterials::one_sided(material),
                area: [area, 0.0],
            },
            height: height as f32,
            back_height: -height as f32,
            smooth: crate::voxels::model::NO_SURFACE,
        },
        plane_key: (code, false, (offset * 2.0).round() as i64),
    }
}

/// Whether the integral normal `n` may stand for a voxel with exposed faces `exposed`
/// (and the sum `empty26` of the directions to its empty 26-neighbours): it must face
/// out of every exposed face (`n . f > 0`). The ball sees both sides of a
/// thin wall and round a concave edge; there the moment can point along the surface or
/// into the solid (a voxel open only on +x came out (-0.19, 0.98, 0)), and the voxel's
/// hemisphere would then look into its own solid.
fn agrees(n: DVec3, exposed: &[DVec3], empty26: DVec3) -> bool {
    let n = n.normalize();
    if exposed.is_empty() {
        return n.dot(empty26) > 0.0;
    }
    exposed.iter().all(|f| n.dot(*f) > 0.0)
}

/// The face normal of a voxel in the middle of a flat axis-aligned patch: its only
/// exposed face is `f`, and so is that of each of its 8 neighbours in the face's plane.
/// Such a voxel is on a flat face, whatever the ball sees beyond it: voxel models are
/// mostly flat faces with sharp edges, which the ball alone would round over its
/// radius (a 16-voxel cube's top came out tilted up to 27 degrees two voxels in).
fn flat_face(at: &impl Fn([i64; 3]) -> bool, exposed: &[DVec3]) -> Option<DVec3> {
    let [f] = exposed else { return None };
    let a = (0..3).find(|&a| f[a] != 0.0)?;
    let (u, v) = ((a + 1) % 3, (a + 2) % 3);
    let up = f[a] as i64;
    for du in -1..=1i64 {
        for dv in -1..=1i64 {
            let mut d = [0i64; 3];
            d[u] = du;
            d[v] = dv;
            let mut above = d;
            above[a] += up;
            let mut higher = above;
            higher[a] += up;
            // A neighbour with solid above it continues the face only where a wall
            // rises there (a concave crease: both faces stay flat up to it).
            if !at(d) || at(above) && !at(higher) {
                return None;
            }
        }
    }
    Some(*f)
}

/// Give every estimated voxel its plane id (one per distinct plane key, in first-seen
/// order, so ids are deterministic) and return the voxels.
pub(crate) fn assign_planes(voxels: Vec<Estimated>) -> Vec<SurfaceVoxel> {
    let mut ids: HashMap<(u32, bool, i64), u32> = HashMap::new();
    voxels
        .into_iter()
        .map(|e| {
            let next = ids.len() as u32;
            let mut v = e.voxel;
            v.voxel.plane = *ids.entry(e.plane_key).or_insert(next);
            v
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A solid ball of `radius` voxels centred at `c` (grid units) in a grid of `n`.
    pub(crate) fn ball_solid(n: u32, c: f64, radius: f64) -> Solid {
        let mut labels = Vec::new();
        for z in 0..n {
            for y in 0..n {
                for x in 0..n {
                    let p = DVec3::new(x as f64, y as f64, z as f64) + 0.5 - c;
                    labels.push(u16::from(p.length() <= radius));
                }
            }
        }
        Solid {
            origin: DVec3::ZERO,
            voxel_size: 1.0,
            dims: [n; 3],
            labels,
            materials: vec![u32::MAX, 0],
        }
    }

    #[test]
    fn sphere_normals_are_accurate() {
        let (n, c, r) = (72, 36.0, 32.0);
        let s = ball_solid(n, c, r);
        let voxels = extract(&s, [0; 3], 1.0);
        let mut angles: Vec<f64> = voxels
            .iter()
            .map(|e| {
                let p = DVec3::from_array(e.voxel.voxel.pos.map(f64::from)) + 0.5 - c;
                let cos = p
                    .normalize()
                    .dot(e.voxel.voxel.normal.as_dvec3())
                    .clamp(-1.0, 1.0);
                cos.acos().to_degrees()
            })
            .collect();
        angles.sort_by(f64::total_cmp);
        let mean = angles.iter().sum::<f64>() / angles.len() as f64;
        let p95 = angles[angles.len() * 95 / 100];
        let max = angles[angles.len() - 1];
        println!(
            "sphere r = {r}: {} surface voxels, normal error mean {mean:.2} deg, p95 {p95:.2} deg, \
             max {max:.2} deg",
            angles.len()
        );
        assert!(mean <= 5.0 && p95 <= 10.0, "mean {mean}, p95 {p95}");
        // Every surface voxel has an empty 26-neighbour and faces it; no interior voxel.
        assert!(
            voxels
                .iter()
                .all(|e| e.voxel.voxel.material.back().is_none())
        );
        // The area estimator against 4 pi r^2 (the voxelised ball's radius is r to
        // within half a voxel).
        let area: f64 = voxels.iter().map(|e| e.voxel.voxel.area[0] as f64).sum();
        let expect = 4.0 * std::f64::consts::PI * r * r;
        println!("sphere area {area:.0} vs 4 pi r^2 = {expect:.0}");
        assert!(
            (area / expect - 1.0).abs() < 0.03,
            "area {area} vs {expect}"
        );
        // Heights: the surface lies about r - |centre| in front of each centre.
        let mut worst = 0.0f64;
        for e in &voxels {
            let p = DVec3::from_array(e.voxel.voxel.pos.map(f64::from)) + 0.5 - c;
            let truth = -(r - p.length());
            worst = worst.max((e.voxel.height as f64 - truth).abs());
        }
        println!("sphere height error max {worst:.2} voxels");
        assert!(worst < 0.8, "height error {worst}");
    }

    #[test]
    fn thin_walls_are_two_sided_and_flat_faces_share_a_plane() {
        // A 1-voxel wall (x = 5, z > 8) in a 12^3 grid, and a thick slab (z <= 3) further
        // below it than the estimator's ball reaches.
        let n = 12u32;
        let mut labels = vec![0u16; (n * n * n) as usize];
        for z in 0..n {
            for y in 0..n {
                for x in 0..n {
                    if x == 5 && z > 8 || z <= 3 {
                        labels[((z * n + y) * n + x) as usize] = 1;
                    }
                }
            }
        }
        let s = Solid {
            origin: DVec3::ZERO,
            voxel_size: 0.5,
            dims: [n; 3],
            labels,
            materials: vec![u32::MAX, 7],
        };
        let v = assign_planes(extract(&s, [2; 3], 0.5));
        let wall: Vec<_> = v
            .iter()
            .filter(|e| e.voxel.pos[0] == 7 && e.voxel.pos[2] >= 11)
            .collect();
        assert!(!wall.is_empty());
        for e in &wall {
            assert_eq!(
                e.voxel.material,
                SideMaterials::two_sided(7, 7),
                "{:?}",
                e.voxel.pos
            );
            assert_eq!(e.voxel.normal.x.abs(), 1.0);
            assert_eq!(e.voxel.area, [0.25, 0.25]);
        }
        let top: Vec<_> = v
            .iter()
            .filter(|e| e.voxel.pos[2] == 5)
            .filter(|e| (6..=9).contains(&e.voxel.pos[0]) && (6..=9).contains(&e.voxel.pos[1]))
            .collect();
        assert_eq!(top.len(), 16);
        assert!(top.iter().all(|e| e.voxel.plane == top[0].voxel.plane));
        assert!(
            top.iter()
                .all(|e| e.height == -0.5 && e.voxel.normal.z == 1.0)
        );
        assert_ne!(top[0].voxel.plane, wall[0].voxel.plane);

        // As a voxel scene: heights and sides as estimated, and nothing proxied.
        let grid = crate::geom::grid::Grid {
            origin: DVec3::splat(-1.0),
            voxel_size: 0.5,
            dims: [16; 3],
        };
        let vs = crate::voxels::model::VoxelScene::from_surface(grid, v.clone(), Vec::new());
        assert_eq!(vs.voxels.len(), v.len());
        for (i, x) in vs.voxels.iter().enumerate() {
            let e = v.iter().find(|e| e.voxel.pos == x.pos).unwrap();
            assert_eq!(vs.side_height(i, 0), e.height);
            assert_eq!(vs.side_height(i, 1), e.back_height);
            assert_eq!((vs.proxy(i), vs.coverage(i)), (None, 1.0));
        }
    }
}
