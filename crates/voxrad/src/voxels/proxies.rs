//! Proxies: the surface voxel whose radiosity a backing or edge voxel shows, and where a
//! partly covered voxel is no free edge.

use glam::Vec3;

use crate::voxels::model::VoxelScene;
use crate::voxels::smooth_surface::smooth_alike;

/// Whether a voxel of another plane lies within two voxels of voxel `i`.
pub(crate) fn near_other_surface(vs: &VoxelScene, i: usize, planes: &[u32]) -> bool {
    let p = vs.voxels[i].pos.map(|c| c as i64);
    (-2..=2).any(|dx| {
        (-2..=2).any(|dy| {
            (-2..=2).any(|dz| {
                vs.find([p[0] + dx, p[1] + dy, p[2] + dz])
                    .is_some_and(|j| planes[j] != planes[i])
            })
        })
    })
}

/// The surface voxel of `plane`, front along `normal`, that a proxied voxel `i` shows: among the nearest voxels of it that
/// need no proxy themselves, one well inside the surface (at least a quarter of a voxel
/// face of area), the nearest such; a voxel that merely grazes the surface would not do.
/// On a curved smooth surface (`smooth`, not `NO_SURFACE`), whose triangles are each a
/// plane, a voxel of the same smooth surface with a normal within 30 degrees will do too:
/// the triangle's own plane may have no voxel within reach.
pub(crate) fn nearest_surface_voxel(
    vs: &VoxelScene,
    i: usize,
    (plane, smooth, normal): (u32, u32, Vec3),
    needs_proxy: &[bool],
    (planes, smooths): (&[u32], &[u32]),
) -> Option<usize> {
    let p = vs.voxels[i].pos.map(|c| c as i64);
    let full = (vs.grid().voxel_size * vs.grid().voxel_size) as f32;
    let mut fallback: Option<(i64, usize)> = None;
    for reach in [1i64, 2, 3, 4] {
        let mut best: Option<(i64, usize)> = None;
        for dx in -reach..=reach {
            for dy in -reach..=reach {
                for dz in -reach..=reach {
                    let Some(j) = vs.find([p[0] + dx, p[1] + dy, p[2] + dz]) else {
                        continue;
                    };
                    // Same plane and same orientation: the two faces of a slab thinner
                    // than a voxel share a plane but not a front.
                    let same = (planes[j] == plane && vs.voxels[j].normal.dot(normal) > 0.0)
                        || smooth_alike((smooth, normal), (smooths[j], vs.voxels[j].normal));
                    if needs_proxy[j] || !same {
                        continue;
                    }
                    let d2 = dx * dx + dy * dy + dz * dz;
                    let area = vs.voxels[j].area[0];
                    if area >= 0.25 * full && best.is_none_or(|b| (d2, j) < b) {
                        best = Some((d2, j));
                    }
                    if fallback.is_none_or(|b| (d2, j) < b) {
                        fallback = Some((d2, j));
                    }
                }
            }
        }
        if let Some(b) = best {
            return Some(b.1);
        }
    }
    fallback.map(|b| b.1)
}
