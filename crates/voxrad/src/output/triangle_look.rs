//! The smooth look: images drawn on the scene's own triangles.
//!
//! The voxel look ([`crate::output::voxel_look`]) shows the first voxel a ray meets, so
//! every voxel is a flat square on screen. Here rays are traced against the original
//! triangles (through a bounding volume hierarchy, [`Bvh`]) and the radiosity at the hit
//! point is interpolated from the voxels of the same surface around it, by the same
//! neighbour rule as the baked mesh ([`crate::output::baked_mesh::bake_mesh`]) with a tent
//! that fades to zero at its radius, so shading varies continuously across a wall instead
//! of in voxel-sized steps.
//!
//! Where the solve gathered small emitters' light by shadow rays, the direct light is
//! recomputed where each camera ray lands, and so is the sun's (one shadow ray towards
//! it): the voxels then give only the rest, `B - rho H_direct`, which varies slowly, and
//! shadows and the shading of curved surfaces come out as sharp as the triangles. The
//! reading is [`SurfaceValues`]', shared with probes and lightmaps.

use glam::DVec3;

use crate::output::lookup::seen;
use crate::output::surface_values::SurfaceValues;
use crate::scene::Scene;
use crate::transport::solution::Solution;
use crate::voxels::model::VoxelScene;

/// A pixel of the smooth look recomputes the direct light with this many times the solve's
/// shadow rays per side, shared among its samples: a voxel side's estimate is averaged
/// with its neighbours' by the interpolation, a pixel's is not. Four times as many cut the
/// Cornell box's image error without the lamp from 2.5 % to 2.0 % (the noise's share);
/// sixteen times gained 0.05 % more for several seconds more.
pub(crate) const PIXEL_RAYS: u32 = 4;

/// What the smooth look traces and shades with: the solution read on the triangles as
/// probes and lightmaps read it.
pub(crate) struct TriangleLook<'a> {
    values: SurfaceValues<'a>,
}

impl<'a> TriangleLook<'a> {
    pub(crate) fn new(scene: &Scene, voxels: &'a VoxelScene, solution: &'a Solution) -> Self {
        TriangleLook {
            values: SurfaceValues::new(scene, voxels, solution),
        }
    }

    /// Radiance seen along `origin + t dir` on the triangles, interpolated from the voxels,
    /// with the direct light recomputed at the hit point (when it is) by `rays` shadow rays
    /// jittered by `key`, on the triangle's shading normal; `None` when the ray escapes.
    pub(crate) fn shade(
        &self,
        origin: DVec3,
        dir: DVec3,
        key: usize,
        rays: u32,
    ) -> Option<[f32; 3]> {
        let Some(hit) = seen(self.values.bvh(), origin, dir)? else {
            return Some([0.0; 3]);
        };
        let b = self
            .values
            .radiosity_at(&hit, (key, rays))
            .unwrap_or([0.0; 3]);
        Some(b.map(|c| c * std::f32::consts::FRAC_1_PI))
    }
}
