//! A solution read on the scene's triangles, as the smooth render reconstructs it: the
//! voxels of the surface interpolated at a point, the small emitters' direct light
//! recomputed there by shadow rays when the solve gathered it that way, and the sun's
//! direct light recomputed there by one shadow ray towards it (crisp shadows, where the
//! sun's line partition casts them at voxel resolution). Probes and lightmap texels read
//! the solution through this, so that the two agree.

use glam::DVec3;

use crate::geom::bvh::Bvh;
use crate::output::lookup::{SurfaceHit, interpolated, reflected_only, shading};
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
    /// The small emitters, when their direct light is recomputed at each point.
    exact: Option<ExactDirect>,
    /// The sun (unit vector towards it, irradiance), when the scene has one.
    sun: Option<(DVec3, [f32; 3])>,
    /// The triangles' corner normals, when anything is recomputed at the points.
    corners: Vec<[DVec3; 3]>,
    /// How far out along the normal a shadow ray towards the sun starts (a hundredth of
    /// a voxel: clear of the hit triangle's own plane).
    lift: f64,
    /// Radiosity and irradiance the voxels give: without the direct light when it is
    /// recomputed.
    shown_b: Solution,
    shown_h: Solution,
}

impl<'a> SurfaceValues<'a> {
    /// `solution` of `scene`, voxelised as `voxels`.
    pub(crate) fn new(scene: &Scene, voxels: &'a VoxelScene, solution: &Solution) -> Self {
        let bvh = Bvh::new(&scene.triangles);
        let exact = ExactDirect::new(voxels, solution);
        let sun = match (voxels.sun(), solution.sun.is_empty()) {
            (Some(sun), false) => Some((sun.direction.normalize(), sun.irradiance)),
            _ => None,
        };
        let corners = match exact.is_some() || sun.is_some() {
            true => bvh.corner_normals(&scene.triangles),
            false => Vec::new(),
        };
        // What is recomputed at the points, the voxels do not give too: per side, the
        // irradiance to take out of H (and, times the reflectance, out of B).
        let mut recomputed = vec![[0.0f32; 3]; solution.irradiance.len()];
        let parts = [
            (exact.is_some(), &solution.direct),
            (sun.is_some(), &solution.sun),
        ];
        for (on, part) in parts {
            if on {
                for (r, p) in recomputed.iter_mut().zip(part) {
                    for c in 0..3 {
                        r[c] += p[c];
                    }
                }
            }
        }
        let (b, e) = match exact.is_some() || sun.is_some() {
            true => (
                reflected_only(voxels, &solution.radiosity, &recomputed),
                (solution.irradiance.iter().zip(&recomputed))
                    .map(|(h, d)| [0, 1, 2].map(|c| (h[c] - d[c]).max(0.0)))
                    .collect(),
            ),
            false => (solution.radiosity.clone(), solution.irradiance.clone()),
        };
        SurfaceValues {
            bvh,
            voxels,
            exact,
            sun,
            corners,
            lift: 0.01 * voxels.grid().voxel_size,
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
        let (added, rho) = self.recomputed_at(hit, (key, rays));
        for c in 0..3 {
            radiosity[c] += rho[c] * added[c];
            irradiance[c] += added[c];
        }
        Some((radiosity, irradiance))
    }

    /// The radiosity alone at `hit`, as [`at`](Self::at) gives it (what an image shows).
    pub(crate) fn radiosity_at(
        &self,
        hit: &SurfaceHit,
        (key, rays): (usize, u32),
    ) -> Option<[f32; 3]> {
        let mut radiosity = interpolated(self.voxels, &self.shown_b, &self.bvh, hit)?;
        let (added, rho) = self.recomputed_at(hit, (key, rays));
        for c in 0..3 {
            radiosity[c] += rho[c] * added[c];
        }
        Some(radiosity)
    }

    /// The direct irradiance recomputed at `hit` (the small emitters' and the sun's, each
    /// when it is), and the reflectance there.
    fn recomputed_at(&self, hit: &SurfaceHit, (key, rays): (usize, u32)) -> ([f32; 3], [f32; 3]) {
        let mut added = [0.0f32; 3];
        if self.exact.is_none() && self.sun.is_none() {
            return (added, [0.0; 3]);
        }
        let (normal, rho) = shading(&self.bvh, self.voxels, &self.corners, hit);
        if let Some(lights) = &self.exact {
            let direct = lights.irradiance((hit.point, normal), key, rays);
            for c in 0..3 {
                added[c] += direct[c];
            }
        }
        if let Some((towards, sun)) = self.sun {
            let cos = normal.dot(towards);
            // The geometric side must face the sun too: a shading normal can lean past it.
            let open = cos > 0.0
                && hit.facing.dot(towards) > 0.0
                && !self.bvh.occluded(
                    hit.point + hit.facing * self.lift,
                    towards,
                    0.0,
                    f64::INFINITY,
                );
            if open {
                for c in 0..3 {
                    added[c] += sun[c] * cos as f32;
                }
            }
        }
        (added, rho)
    }
}
