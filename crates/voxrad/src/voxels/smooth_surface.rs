//! Curved smooth surfaces: when two voxels lie on one, so that lines, shadow rays and
//! proxies pass between them as within a plane. A mesh's triangles are each a plane, and
//! without this a curved mesh would shadow itself a voxel deep.

use glam::Vec3;

use crate::voxels::model::NO_SURFACE;

/// Consecutive voxels of a line, each `(smooth surface, slice, normal)`, that lie on one
/// curved smooth surface: in neighbouring slices (no gap between them) with normals within
/// 30 degrees. The line passes through such a run as through a plane's voxels. A link is
/// between neighbours only, so a line that leaves the surface's shell and meets it again
/// (the far wall of a bowl) is stopped; a line that crosses into the body meets a backing
/// voxel or a normal turned away (the other face of a thin part), which stop it too.
#[inline]
pub fn smooth_link(a: (u32, u32, Vec3), b: (u32, u32, Vec3)) -> bool {
    a.1.abs_diff(b.1) == 1 && smooth_alike((a.0, a.2), (b.0, b.2))
}

/// Whether two voxels, each `(smooth surface, normal)`, lie on one curved smooth surface
/// with normals within 30 degrees: what makes neighbours linked, for the lines, the
/// shadow rays that walk the grid and the backings' proxies.
#[inline]
pub fn smooth_alike(a: (u32, Vec3), b: (u32, Vec3)) -> bool {
    a.0 == b.0 && a.0 != NO_SURFACE && a.1.dot(b.1) >= SMOOTH_LINK_COS
}

/// Cosine of the largest turn of the normal between linked neighbours (30 degrees).
const SMOOTH_LINK_COS: f32 = 0.866;
