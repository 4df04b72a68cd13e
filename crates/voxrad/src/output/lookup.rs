//! Reading a solution back at a voxel or a surface point: which voxels are exported,
//! the radiosity a voxel shows, and the radiosity of a surface through a point,
//! interpolated from the voxels of that surface around it.

use std::path::Path;

use glam::{DVec3, Vec3};

use crate::base::error::{Error, Result};
use crate::geom::bvh::Bvh;
use crate::transport::solution::Solution;
use crate::voxels::model::VoxelScene;

/// Whether voxel `i` is part of a surface, and so exported: backing voxels are blockers
/// behind a surface (zero area) and are left out, as in the PLY.
pub fn exported(scene: &VoxelScene, i: usize) -> bool {
    scene.proxy(i).is_none() || scene.edge_surfaces(i).is_some()
}

/// That `solution` has a value for every side of `scene` (a mismatch is a bug, not input).
pub(crate) fn check_solution(path: &Path, scene: &VoxelScene, solution: &Solution) -> Result<()> {
    let sides = 2 * scene.voxels().len();
    if solution.radiosity.len() < sides || solution.irradiance.len() < sides {
        return Err(Error::Other(format!(
            "{}: solution has {} radiosity and {} irradiance values for {} voxels",
            path.display(),
            solution.radiosity.len(),
            solution.irradiance.len(),
            scene.voxels().len()
        )));
    }
    Ok(())
}

const AXES: [Vec3; 6] = [
    Vec3::X,
    Vec3::NEG_X,
    Vec3::Y,
    Vec3::NEG_Y,
    Vec3::Z,
    Vec3::NEG_Z,
];

/// The radiosity a single-coloured voxel shows: the mean of the distinct sides it shows
/// from the six axis directions (both sides of a two-sided plate, each surface of an edge).
pub fn voxel_radiosity(scene: &VoxelScene, solution: &Solution, i: usize) -> [f32; 3] {
    let v = &scene.voxels()[i];
    let mut shown: Vec<(usize, usize)> = AXES
        .iter()
        .copied()
        .chain([v.side_normal(0), v.side_normal(1)])
        .filter_map(|d| scene.shown_side(i, d))
        .collect();
    shown.sort_unstable();
    shown.dedup();
    if shown.is_empty() {
        shown.push((i, 0));
    }
    let mut sum = [0.0f32; 3];
    for (j, s) in &shown {
        let b = solution.radiosity[2 * j + s];
        for c in 0..3 {
            sum[c] += b[c];
        }
    }
    sum.map(|c| c / shown.len() as f32)
}

/// How far (voxels) a voxel centre may be from a triangle's plane and still be taken for
/// its surface: a conservative voxel's centre is within `sqrt(3) / 2` of it.
const BAKE_PLANE_DISTANCE: f64 = 0.9;

/// Lowest cosine between a voxel side's normal and a triangle's for the side to count.
const BAKE_MIN_COS: f32 = 0.5;

/// The radiosity of the surface through world point `p` facing `normal`, interpolated
/// from the exported voxel sides of that surface: those within `radius` voxels whose
/// normal agrees with `normal` (cosine above 0.5) and whose centre lies on the tangent
/// plane (within 0.9 voxels), weighted by the tent `1 - d / support` of their distance
/// `d`; failing that, the nearest side within 8 voxels that faces the same way (cosine
/// above 0). `None` when there is none. Shared by the baked mesh and the smooth render
/// ([`crate::output::smooth`]), which takes `support == radius` so weights fade to zero at the
/// edge and colours vary continuously along a surface. With `material`, only sides of
/// that material count (then, failing them, any): a lamp set into a ceiling, in the same
/// plane, must not bleed into it.
pub(crate) fn surface_radiosity(
    scene: &VoxelScene,
    solution: &Solution,
    p: DVec3,
    normal: Vec3,
    material: Option<u32>,
    radius: f64,
    support: f64,
) -> Option<[f32; 3]> {
    let g = scene.grid().to_grid(p);
    let n = normal.as_dvec3();
    // Calls `found(distance, radiosity)` for each matching side within `radius` voxels.
    // No list is collected: the render calls this for every sample of every pixel.
    let around =
        |radius: f64, min_cos: f32, material: Option<u32>, found: &mut dyn FnMut(f64, [f32; 3])| {
            let lo = (g - radius).floor();
            let hi = (g + radius).floor();
            for x in lo.x as i64..=hi.x as i64 {
                for y in lo.y as i64..=hi.y as i64 {
                    for z in lo.z as i64..=hi.z as i64 {
                        let centre = DVec3::new(x as f64, y as f64, z as f64) + 0.5;
                        let d = centre.distance(g);
                        if d > radius || (centre - g).dot(n).abs() > BAKE_PLANE_DISTANCE {
                            continue;
                        }
                        let Some(i) = scene.find([x, y, z]).filter(|&i| exported(scene, i)) else {
                            continue;
                        };
                        let Some(k) = facing_side(scene, i, normal, min_cos) else {
                            continue;
                        };
                        if material
                            .is_none_or(|m| scene.voxels()[k / 2].material.side(k % 2) == Some(m))
                        {
                            found(d, solution.radiosity[k]);
                        }
                    }
                }
            }
        };
    // The material's own sides first; any side when it has none near (a sliver of a
    // triangle whose voxels another surface owns).
    let filters = if material.is_some() {
        vec![material, None]
    } else {
        vec![None]
    };
    for &only in &filters {
        let mut sum = [0.0f64; 3];
        let mut total = 0.0;
        around(radius, BAKE_MIN_COS, only, &mut |d, b| {
            // A tent: the nearest voxels count most.
            let w = (1.0 - d / support).max(0.0);
            for c in 0..3 {
                sum[c] += w * f64::from(b[c]);
            }
            total += w;
        });
        if total > 0.0 {
            return Some(sum.map(|s| (s / total) as f32));
        }
    }
    for &only in &filters {
        let mut nearest: Option<(f64, [f32; 3])> = None;
        around(8.0, 0.0, only, &mut |d, b| {
            if nearest.is_none_or(|(best, _)| d < best) {
                nearest = Some((d, b));
            }
        });
        if let Some((_, b)) = nearest {
            return Some(b);
        }
    }
    None
}

/// The solution index (`2 * voxel + side`) of the side of voxel `i` that faces along
/// `normal` with a cosine above `min_cos`, if any: an edge voxel's best surface (through
/// its proxy), else the voxel's own side facing that way.
fn facing_side(scene: &VoxelScene, i: usize, normal: Vec3, min_cos: f32) -> Option<usize> {
    if let Some(surfaces) = scene.edge_surfaces(i) {
        let best = surfaces
            .iter()
            .filter(|s| s.proxy.is_some() && s.normal.dot(normal) > min_cos)
            .max_by(|a, b| a.normal.dot(normal).total_cmp(&b.normal.dot(normal)));
        // On a curved, finely cut mesh most surfaces through an edge voxel have no voxel
        // of their own: the voxel's own sides stand for them.
        if let Some(s) = best {
            return s.proxy.map(|p| 2 * p as usize);
        }
    }
    let v = &scene.voxels()[i];
    let sides = if v.two_sided() { 2 } else { 1 };
    (0..sides)
        .find(|&s| v.side_normal(s).dot(normal) > min_cos)
        .map(|s| 2 * scene.proxy(i).unwrap_or(i) + s)
}

/// Interpolation radius (voxels) of the smooth look: wide enough that a point between
/// voxel centres always has several neighbours on its surface, narrow enough that light
/// does not bleed far past shadow edges.
pub(crate) const SMOOTH_RADIUS: f64 = 2.0;

/// Per side, the radiosity less what its reflectance makes of the direct light the shadow
/// rays gathered: emission plus reflected indirect light.
pub(crate) fn reflected_only(
    voxels: &VoxelScene,
    radiosity: &[[f32; 3]],
    direct: &[[f32; 3]],
) -> Vec<[f32; 3]> {
    radiosity
        .iter()
        .zip(direct)
        .enumerate()
        .map(|(k, (b, h))| {
            let rho = voxels
                .side_material(k / 2, k % 2)
                .map_or([0.0; 3], |m| m.reflectance);
            [0, 1, 2].map(|c| (b[c] - rho[c] * h[c]).max(0.0))
        })
        .collect()
}

/// Where a ray meets the scene's triangles: the triangle, the point, and the normal of the
/// side the ray sees.
pub(crate) struct SurfaceHit {
    pub triangle: usize,
    pub t: f64,
    pub point: DVec3,
    pub facing: DVec3,
}

/// The nearest triangle along `origin + t dir` and the side it shows; `None` for a miss
/// or the black back of a one-sided triangle.
pub(crate) fn surface_hit(bvh: &Bvh, origin: DVec3, dir: DVec3) -> Option<SurfaceHit> {
    seen(bvh, origin, dir).flatten()
}

/// What a ray along `origin + t dir` meets: `None` when it escapes the scene,
/// `Some(None)` for the black back of a one-sided triangle, else the side it sees.
pub(crate) fn seen(bvh: &Bvh, origin: DVec3, dir: DVec3) -> Option<Option<SurfaceHit>> {
    let hit = bvh.nearest_hit(origin, dir)?;
    let triangle = &bvh.triangles[hit.triangle];
    let facing = if triangle.normal.dot(dir) < 0.0 {
        triangle.normal
    } else if triangle.two_sided {
        -triangle.normal
    } else {
        return Some(None);
    };
    Some(Some(SurfaceHit {
        triangle: hit.triangle,
        t: hit.t,
        point: origin + dir * hit.t,
        facing,
    }))
}

/// The shading normal at `hit` (interpolated from the triangle's corners, on the side
/// the ray sees) and the hit triangle's reflectance.
pub(crate) fn shading(
    bvh: &Bvh,
    voxels: &VoxelScene,
    corners: &[[DVec3; 3]],
    hit: &SurfaceHit,
) -> (DVec3, [f32; 3]) {
    let triangle = &bvh.triangles[hit.triangle];
    let rho = voxels
        .materials()
        .get(triangle.material as usize)
        .map_or([0.0; 3], |m| m.reflectance);
    let shading = bvh.shading_normal(corners, hit.triangle, hit.point);
    let shading = if hit.facing == triangle.normal {
        shading
    } else {
        -shading
    };
    (shading, rho)
}

/// The radiosity (or, given irradiances, the irradiance) of `solution`'s voxels
/// interpolated at `hit`, on the hit triangle's surface.
pub(crate) fn interpolated(
    voxels: &VoxelScene,
    solution: &Solution,
    bvh: &Bvh,
    hit: &SurfaceHit,
) -> Option<[f32; 3]> {
    surface_radiosity(
        voxels,
        solution,
        hit.point,
        hit.facing.as_vec3(),
        Some(bvh.triangles[hit.triangle].material),
        SMOOTH_RADIUS,
        SMOOTH_RADIUS,
    )
}
