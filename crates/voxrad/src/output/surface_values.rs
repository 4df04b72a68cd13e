//! A solution read on the scene's triangles, as the smooth render reconstructs it: the
//! voxels of the surface interpolated at a point, and the small emitters' direct light
//! recomputed there by shadow rays when the solve gathered it that way. Probes and
//! lightmap texels read the solution through this, so that the two agree.

use glam::DVec3;

use crate::geom::bvh::Bvh;
use crate::output::lookup::{SurfaceHit, direct_at, interpolated, reflected_only};
use crate::scene::Scene;
use crate::transport::direct_light::ExactDirect;
use crate::transport::solution::Solution;
use crate::voxels::model::VoxelScene;

/// What a solution reads on a surface point: radiosity B and irradiance H (W/m², RGB).
pub(crate) type SurfaceValue = ([f32; 3], [f32; 3]);

/// A solution ready to be read at points of the scene's triangles.
pub(crate) struct SurfaceValues<'a> {
    bvh: Bvh,
    voxels: &'a VoxelScene,
    /// The small emitters and the triangles' corner normals, when the direct light is
    /// recomputed at each point.
    exact: Option<(ExactDirect, Vec<[DVec3; 3]>)>,
    /// Radiosity and irradiance the voxels give: without the direct light when it is
    /// recomputed.
    shown_b: Solution,
    shown_h: Solution,
}

impl<'a> SurfaceValues<'a> {
    /// `solution` of `scene`, voxelised as `voxels`.
    pub(crate) fn new(scene: &Scene, voxels: &'a VoxelScene, solution: &Solution) -> Self {
        let bvh = Bvh::new(&scene.triangles);
        let exact = ExactDirect::new(voxels, solution).map(|lights| {
            let corners = bvh.corner_normals(&scene.triangles);
            (lights, corners)
        });
        // With the direct light recomputed at the point, the voxels give only the rest.
        let (b, e) = match &exact {
            Some(_) => (
                reflected_only(voxels, solution),
                (solution.irradiance.iter().zip(&solution.direct))
                    .map(|(h, d)| [0, 1, 2].map(|c| (h[c] - d[c]).max(0.0)))
                    .collect(),
            ),
            None => (solution.radiosity.clone(), solution.irradiance.clone()),
        };
        SurfaceValues {
            bvh,
            voxels,
            exact,
            shown_b: Solution {
                radiosity: b,
                ..Solution::default()
            },
            shown_h: Solution {
                radiosity: e,
                ..Solution::default()
            },
        }
    }

    /// The hierarchy over the scene's triangles (degenerate ones left out).
    pub(crate) fn bvh(&self) -> &Bvh {
        &self.bvh
    }

    /// The radiosity and irradiance at `hit`, the direct light (when it is recomputed)
    /// by `rays` shadow rays jittered by `key`; `None` where no voxel of the surface lies
    /// near.
    pub(crate) fn at(&self, hit: &SurfaceHit, (key, rays): (usize, u32)) -> Option<SurfaceValue> {
        let mut radiosity = interpolated(self.voxels, &self.shown_b, &self.bvh, hit)?;
        let mut irradiance = interpolated(self.voxels, &self.shown_h, &self.bvh, hit)?;
        if let Some((lights, corners)) = &self.exact {
            let (direct, rho) =
                direct_at(&self.bvh, self.voxels, (lights, corners), hit, (key, rays));
            for c in 0..3 {
                radiosity[c] += rho[c] * direct[c];
                irradiance[c] += direct[c];
            }
        }
        Some((radiosity, irradiance))
    }
}
