//! Small voxel scenes and solutions for the output layer's unit tests.

use glam::{DVec3, Vec3};

use crate::geom::grid::Grid;
use crate::scene::Material;
use crate::transport::solution::Solution;
use crate::voxels::model::{SideMaterials, Voxel, VoxelScene};

/// One-sided +y voxels at `positions`; voxel `k` has radiosity `(k, k, k)` on both sides.
pub(crate) fn scene_of(dims: [u32; 3], positions: &[[u32; 3]]) -> (VoxelScene, Solution) {
    let voxels = positions
        .iter()
        .map(|&pos| Voxel {
            pos,
            normal: Vec3::Y,
            plane: 0,
            material: SideMaterials::one_sided(0),
            area: [1.0, 0.0],
        })
        .collect();
    let grid = Grid {
        origin: DVec3::new(-1.0, 2.0, 0.0),
        voxel_size: 0.5,
        dims,
    };
    let materials = vec![Material {
        name: "m".into(),
        reflectance: [0.5; 3],
        emission: [0.0; 3],
    }];
    let scene = VoxelScene::new(grid, voxels, materials);
    let n = scene.voxels().len();
    let solution = Solution {
        radiosity: (0..2 * n).map(|k| [(k / 2) as f32; 3]).collect(),
        irradiance: (0..2 * n).map(|k| [k as f32, 0.0, 1.0]).collect(),
        ..Solution::default()
    };
    (scene, solution)
}
