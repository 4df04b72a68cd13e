//! Triangle meshes with radiosity per vertex, as the mesh exports write them, and the
//! voxel faces as one.

use glam::{DVec3, Vec3};

use crate::output::lookup::exported;
use crate::transport::solution::Solution;
use crate::voxels::model::VoxelScene;

/// A triangle mesh with radiosity per vertex, world coordinates.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Mesh {
    /// Vertex positions, world coordinates.
    pub positions: Vec<[f32; 3]>,
    /// Vertex normals, unit.
    pub normals: Vec<[f32; 3]>,
    /// Radiosity (W/m², linear RGB) of each vertex.
    pub radiosity: Vec<[f32; 3]>,
    /// Three per triangle, counter-clockwise seen from the normal's side.
    pub indices: Vec<u32>,
    /// Vertices for which no voxel of their surface was found (left at zero).
    pub unmatched: usize,
}

/// The visible faces of the exported voxels' cubes: a face is kept where the 6-neighbour
/// across it is not an exported voxel. Each face is a quad of its own (4 vertices, so it
/// keeps its own colour): the radiosity of the side the voxel shows towards the face's
/// normal, and zero where it shows none (the unlit back of a one-sided surface).
pub fn voxel_surface(scene: &VoxelScene, solution: &Solution) -> Mesh {
    let grid = &scene.grid();
    let mut mesh = Mesh::default();
    for i in (0..scene.voxels().len()).filter(|&i| exported(scene, i)) {
        let p = scene.voxels()[i].pos;
        for axis in 0..3 {
            for positive in [false, true] {
                let mut q = p.map(i64::from);
                q[axis] += if positive { 1 } else { -1 };
                if scene.find(q).is_some_and(|j| exported(scene, j)) {
                    continue;
                }
                let mut normal = Vec3::ZERO;
                normal[axis] = if positive { 1.0 } else { -1.0 };
                let b = scene
                    .shown_side(i, normal)
                    .map_or([0.0; 3], |(j, s)| solution.radiosity[2 * j + s]);
                // (axis, u, v) cyclic, so e_u x e_v = +e_axis: counter-clockwise from +axis.
                let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
                let corner = |cu: u32, cv: u32| {
                    let mut c = p;
                    c[axis] += u32::from(positive);
                    c[u] += cu;
                    c[v] += cv;
                    let w = grid.origin
                        + DVec3::new(c[0] as f64, c[1] as f64, c[2] as f64) * grid.voxel_size;
                    w.as_vec3().to_array()
                };
                let quad = if positive {
                    [corner(0, 0), corner(1, 0), corner(1, 1), corner(0, 1)]
                } else {
                    [corner(0, 0), corner(0, 1), corner(1, 1), corner(1, 0)]
                };
                let base = mesh.positions.len() as u32;
                mesh.positions.extend(quad);
                mesh.normals.extend([normal.to_array(); 4]);
                mesh.radiosity.extend([b; 4]);
                mesh.indices
                    .extend([base, base + 1, base + 2, base, base + 2, base + 3]);
            }
        }
    }
    mesh
}
