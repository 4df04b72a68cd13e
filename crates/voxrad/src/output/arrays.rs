//! A solution as contiguous arrays, one row per lit voxel side: what NumPy, plotting and
//! volume tools take, and what `--npy` writes.

use crate::transport::solution::Solution;
use crate::voxels::model::VoxelScene;

use crate::output::lookup::exported;

/// One row per lit side of the exported voxels (backing voxels are left out, as in the
/// PLY), in the PLY's order: each voxel's front, then its back when two-sided.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SideArrays {
    /// The voxel centre, scene units.
    pub positions: Vec<[f32; 3]>,
    /// The side's unit normal.
    pub normals: Vec<[f32; 3]>,
    /// Radiosity B (exitance), W/m², linear RGB.
    pub radiosity: Vec<[f32; 3]>,
    /// Irradiance H, W/m², linear RGB.
    pub irradiance: Vec<[f32; 3]>,
    /// The voxel's index in the voxel scene and the side (0 front, 1 back).
    pub voxel_side: Vec<[u32; 2]>,
    /// The side's material: an index into the scene's materials.
    pub material: Vec<u32>,
    /// With light groups: their names, in the solution's order (empty without).
    pub group_names: Vec<String>,
    /// With light groups: each row's radiosity per group, `row * groups + group`.
    pub group_radiosity: Vec<[f32; 3]>,
}

impl SideArrays {
    /// The arrays of `solution` on `scene`. A solution that does not match the scene
    /// gives zeros where it has no value.
    pub fn new(scene: &VoxelScene, solution: &Solution) -> SideArrays {
        let mut a = SideArrays::default();
        let groups = solution.groups();
        if let Some(g) = groups {
            a.group_names = g.names().to_vec();
        }
        let at = |values: &[[f32; 3]], k: usize| values.get(k).copied().unwrap_or([0.0; 3]);
        for (i, v) in scene.voxels().iter().enumerate() {
            if !exported(scene, i) {
                continue;
            }
            let centre = scene.grid().center(v.pos).as_vec3().to_array();
            for s in 0..if v.two_sided() { 2 } else { 1 } {
                let k = 2 * i + s;
                a.positions.push(centre);
                a.normals.push(v.side_normal(s).to_array());
                a.radiosity.push(at(solution.radiosity(), k));
                a.irradiance.push(at(solution.irradiance(), k));
                a.voxel_side.push([i as u32, s as u32]);
                a.material
                    .push(v.material.side(s).unwrap_or(v.material.front()));
                if let Some(g) = groups {
                    for group in 0..g.len() {
                        a.group_radiosity
                            .push(at(g.radiosity(), k * g.len() + group));
                    }
                }
            }
        }
        a
    }

    /// The number of rows.
    pub fn len(&self) -> usize {
        self.positions.len()
    }

    /// Whether there are no rows.
    pub fn is_empty(&self) -> bool {
        self.positions.is_empty()
    }
}
