//! The scene's own triangles with the radiosity baked per vertex: finely subdivided, each
//! vertex's value taken from the voxels of its surface around it.

use std::collections::HashMap;
use std::path::Path;

use glam::{DVec3, Vec3};

use crate::base::error::Result;
use crate::base::files::write_atomic;
use crate::output::display::{Display, display_colour};
use crate::output::formats::MeshFormat;
use crate::output::gltf::{GltfKind, write_mesh_gltf};
use crate::output::lookup::surface_radiosity;
use crate::output::mesh::Mesh;
use crate::scene::Scene;
use crate::transport::solution::Solution;
use crate::voxels::model::VoxelScene;

/// Radius, in voxels, around a vertex within which voxels of its surface are averaged.
const BAKE_RADIUS: f64 = 1.5;

/// Triangles meeting at a vertex share it (and a smoothed normal) when their normals are
/// within about 37° (cosine 0.8): curved meshes blend, creases and box corners stay sharp.
const CREASE_COS: f64 = 0.8;

/// The scene's triangles with per-vertex radiosity from the voxel solution.
///
/// A vertex gets the distance-weighted mean radiosity of the exported voxel sides within
/// 1.5 voxels whose normal agrees with the vertex normal (cosine above 0.5) and whose
/// centre lies on the tangent plane (within 0.9 voxels); failing that, the nearest side
/// within 8 voxels that faces the same way (cosine above 0). Triangles are subdivided so
/// no edge is longer than about `spacing` voxels (a big quad with only its corners
/// coloured would show no lighting). Where triangles meet, those whose normals agree
/// within a crease angle share one vertex with their area-weighted mean normal, so
/// colours blend across a surface. A two-sided triangle is written once, with the
/// radiosity of its front.
pub fn bake_mesh(scene: &Scene, voxels: &VoxelScene, solution: &Solution, spacing: f64) -> Mesh {
    let step = spacing.max(0.1) * voxels.grid().voxel_size;
    // Pass 1: every triangle's lattice points, welded by position into groups.
    let mut group_of: HashMap<[u64; 3], u32> = HashMap::new();
    let mut points: Vec<DVec3> = Vec::new();
    let mut incident: Vec<Vec<u32>> = Vec::new();
    let mut crosses: Vec<DVec3> = Vec::new();
    // Sub-triangles: their corner groups and the scene triangle they come from.
    let mut subs: Vec<([u32; 3], u32)> = Vec::new();
    let mut lattice: Vec<u32> = Vec::new();
    for t in &scene.triangles {
        let cross = t.cross();
        let len = cross.length();
        if !(len > 0.0 && len.is_finite()) {
            continue;
        }
        let tri = crosses.len() as u32;
        crosses.push(cross);
        let [a, b, c] = t.vertices;
        let longest = (b - a).length().max((c - a).length()).max((c - b).length());
        // Capped: a sliver far longer than the grid is finely cut along all edges anyway.
        let n = ((longest / step).ceil() as usize).clamp(1, 2048);
        // Vertex (i, j) = a + i/n (b - a) + j/n (c - a), for i + j <= n, row by row; the
        // same formula on a shared edge gives the same point, so neighbours weld.
        lattice.clear();
        for i in 0..=n {
            for j in 0..=n - i {
                let p = a + (b - a) * (i as f64 / n as f64) + (c - a) * (j as f64 / n as f64);
                let key = p.to_array().map(|f| (f + 0.0).to_bits());
                let g = *group_of.entry(key).or_insert_with(|| {
                    points.push(p);
                    incident.push(Vec::new());
                    (points.len() - 1) as u32
                });
                if incident[g as usize].last() != Some(&tri) {
                    incident[g as usize].push(tri);
                }
                lattice.push(g);
            }
        }
        // Row i starts at sum_{k<i} (n + 1 - k).
        let at = |i: usize, j: usize| lattice[i * (n + 1) - i * i.saturating_sub(1) / 2 + j];
        for i in 0..n {
            for j in 0..n - i {
                subs.push(([at(i, j), at(i + 1, j), at(i, j + 1)], tri));
                if i + j + 1 < n {
                    subs.push(([at(i + 1, j), at(i + 1, j + 1), at(i, j + 1)], tri));
                }
            }
        }
    }
    drop(group_of);

    // Pass 2: at each point, cluster the triangles by normal; one vertex per cluster.
    let mut mesh = Mesh::default();
    let mut vertex_of: Vec<Vec<u32>> = Vec::with_capacity(points.len());
    for (g, tris) in incident.iter().enumerate() {
        // (first unit normal, area-weighted normal sum) of each cluster.
        let mut clusters: Vec<(DVec3, DVec3)> = Vec::new();
        let mut member = Vec::with_capacity(tris.len());
        for &t in tris {
            let cross = crosses[t as usize];
            let unit = cross.normalize();
            let k = match clusters.iter().position(|c| c.0.dot(unit) > CREASE_COS) {
                Some(k) => k,
                None => {
                    clusters.push((unit, DVec3::ZERO));
                    clusters.len() - 1
                }
            };
            clusters[k].1 += cross;
            member.push(k);
        }
        let base = mesh.positions.len() as u32;
        for (first, sum) in &clusters {
            let normal = sum.try_normalize().unwrap_or(*first).as_vec3();
            let value = sample(voxels, solution, points[g], normal);
            mesh.unmatched += usize::from(value.is_none());
            mesh.positions.push(points[g].as_vec3().to_array());
            mesh.normals.push(normal.to_array());
            mesh.radiosity.push(value.unwrap_or([0.0; 3]));
        }
        vertex_of.push(member.iter().map(|&k| base + k as u32).collect());
    }

    // Pass 3: the sub-triangles, each corner the vertex of its triangle's cluster there.
    mesh.indices.reserve(3 * subs.len());
    for (corners, tri) in subs {
        for g in corners {
            let g = g as usize;
            let k = incident[g]
                .iter()
                .position(|&t| t == tri)
                .expect("triangle listed at its corner");
            mesh.indices.push(vertex_of[g][k]);
        }
    }
    mesh
}

/// The radiosity of the surface through world point `p` facing `normal`, from the
/// voxels around it, with the baking kernel (see [`bake_mesh`]).
fn sample(scene: &VoxelScene, solution: &Solution, p: DVec3, normal: Vec3) -> Option<[f32; 3]> {
    surface_radiosity(
        scene,
        solution,
        p,
        normal,
        None,
        BAKE_RADIUS,
        BAKE_RADIUS + 0.5,
    )
}

/// Write a baked mesh ([`bake_mesh`]) as PLY or glTF, chosen by `path`'s extension.
///
/// The PLY is binary little-endian: per vertex `x y z nx ny nz radiosity_{r,g,b}`
/// (float) and `red green blue` (uchar, [`display_colour`]), then faces as
/// `list uchar uint vertex_indices`.
pub fn write_baked_mesh(path: &Path, mesh: &Mesh, display: &Display) -> Result<()> {
    match MeshFormat::from_path(path)? {
        MeshFormat::Glb => write_mesh_gltf(path, mesh, GltfKind::Glb, display, true),
        MeshFormat::Gltf => write_mesh_gltf(path, mesh, GltfKind::Json, display, true),
        MeshFormat::Ply => write_atomic(path, |w| {
            write!(
                w,
                "ply\nformat binary_little_endian 1.0\n\
                 comment voxrad: scene triangles with radiosity baked per vertex\n\
                 element vertex {}\n",
                mesh.positions.len()
            )?;
            for name in ["x", "y", "z", "nx", "ny", "nz"] {
                writeln!(w, "property float {name}")?;
            }
            for c in ["r", "g", "b"] {
                writeln!(w, "property float radiosity_{c}")?;
            }
            for name in ["red", "green", "blue"] {
                writeln!(w, "property uchar {name}")?;
            }
            writeln!(
                w,
                "element face {}\nproperty list uchar uint vertex_indices\nend_header",
                mesh.indices.len() / 3
            )?;
            for k in 0..mesh.positions.len() {
                let b = mesh.radiosity[k];
                for f in mesh.positions[k].iter().chain(&mesh.normals[k]).chain(&b) {
                    w.write_all(&f.to_le_bytes())?;
                }
                w.write_all(&display_colour(b, display))?;
            }
            for tri in mesh.indices.chunks_exact(3) {
                w.write_all(&[3])?;
                for i in tri {
                    w.write_all(&i.to_le_bytes())?;
                }
            }
            Ok(())
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::transport::options::SolveOptions;
    use crate::transport::progress::NoProgress;
    use crate::transport::solve::solve;

    #[test]
    fn baked_cornell_floor_is_brighter_under_the_light() {
        let mut scene = Scene::builtin("cornell").unwrap();
        scene.settings.resolution = 24;
        let voxels = crate::voxels::voxelize::voxelize(&scene, 24).unwrap();
        let solution = solve(&voxels, &SolveOptions::new(200, 2), &NoProgress).unwrap();
        let mesh = bake_mesh(&scene, &voxels, &solution, 1.0);
        assert_eq!(mesh.unmatched, 0);
        assert!(mesh.indices.len() > 3 * scene.triangles.len());
        assert!(
            mesh.indices
                .iter()
                .all(|&i| (i as usize) < mesh.positions.len())
        );
        assert!(
            mesh.radiosity
                .iter()
                .flatten()
                .all(|c| c.is_finite() && *c >= 0.0)
        );
        // Floor vertices: y = 0, facing up, not under the blocks (which stand on it and
        // leave it dark). The light is over (278, 280).
        let footprints = [
            [[130.0, 65.0], [82.0, 225.0], [240.0, 272.0], [290.0, 114.0]],
            [
                [423.0, 247.0],
                [265.0, 296.0],
                [314.0, 456.0],
                [472.0, 406.0],
            ],
        ];
        let voxel = voxels.grid().voxel_size as f32;
        let under_block = |x: f32, z: f32| {
            footprints.iter().any(|quad: &[[f32; 2]; 4]| {
                (0..4).all(|e| {
                    let ([ax, az], [bx, bz]) = (quad[e], quad[(e + 1) % 4]);
                    let (ex, ez) = (bx - ax, bz - az);
                    // Both quads turn clockwise in (x, z): inside is where this is positive.
                    let cross = (ex * (az - z) - ez * (ax - x)) / (ex * ex + ez * ez).sqrt();
                    cross > -1.5 * voxel
                })
            })
        };
        assert!(under_block(200.0, 150.0) && under_block(370.0, 350.0));
        assert!(!under_block(500.0, 100.0) && !under_block(50.0, 500.0));
        let floor: Vec<usize> = (0..mesh.positions.len())
            .filter(|&k| {
                let p = mesh.positions[k];
                p[1] == 0.0 && mesh.normals[k][1] > 0.99 && !under_block(p[0], p[2])
            })
            .collect();
        assert!(floor.len() > 100, "{}", floor.len());
        let mean = |keep: &dyn Fn(f32) -> bool| {
            let sel: Vec<f32> = floor
                .iter()
                .filter(|&&k| {
                    let p = mesh.positions[k];
                    keep(((p[0] - 278.0).powi(2) + (p[2] - 280.0).powi(2)).sqrt())
                })
                .map(|&k| mesh.radiosity[k].iter().sum::<f32>())
                .collect();
            assert!(!sel.is_empty());
            sel.iter().sum::<f32>() / sel.len() as f32
        };
        let near = mean(&|d| d < 120.0);
        let far = mean(&|d| d > 300.0);
        assert!(near > 1.3 * far, "near {near}, far {far}");
        let dark: Vec<_> = floor
            .iter()
            .filter(|&&k| mesh.radiosity[k].iter().sum::<f32>() <= 0.0)
            .map(|&k| mesh.positions[k])
            .collect();
        assert!(dark.is_empty(), "unlit floor vertices: {dark:?}");

        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("m.ply");
        write_baked_mesh(&path, &mesh, &Display::default()).unwrap();
        let bytes = std::fs::read(&path).unwrap();
        let text = String::from_utf8_lossy(&bytes);
        assert!(text.contains(&format!("element vertex {}\n", mesh.positions.len())));
        assert!(text.contains(&format!("element face {}\n", mesh.indices.len() / 3)));
        let body = bytes.len() - (text.find("end_header\n").unwrap() + 11);
        assert_eq!(
            body,
            mesh.positions.len() * 39 + mesh.indices.len() / 3 * 13
        );
    }
}
