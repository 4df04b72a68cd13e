//! The solved voxels as a PLY point cloud: one vertex per lit voxel side.

use std::path::Path;

use crate::base::error::Result;
use crate::base::files::write_atomic;
use crate::output::display::Display;
use crate::transport::solution::Solution;
use crate::voxels::model::VoxelScene;

/// Bytes per vertex of a binary PLY from [`write_ply`]: 12 floats and 3 bytes.
pub const PLY_VERTEX_BYTES: usize = 12 * 4 + 3;

/// Write the solved voxels as a PLY point cloud: one vertex per lit side.
///
/// Each voxel gives a vertex for its front side and, when two-sided, one for its back side,
/// with properties (in order) `x y z` (voxel centre), `nx ny nz` (that side's normal),
/// `radiosity_{r,g,b}`, `irradiance_{r,g,b}` (floats) and `red green blue` (uchar: the
/// radiance `B / pi` through `display`, as in the PNG, so viewers show the lighting).
/// A solution with light groups adds, after the irradiance, each group's radiosity as
/// `radiosity_<group>_{r,g,b}` (floats; the groups add up to `radiosity_*`).
/// Binary little-endian unless `ascii`.
pub fn write_ply(
    path: &Path,
    scene: &VoxelScene,
    solution: &Solution,
    ascii: bool,
    display: &Display,
) -> Result<()> {
    crate::output::lookup::check_solution(path, scene, solution)?;
    // Backing voxels are blockers behind a surface, not part of it: not exported.
    let exported = |i: usize| crate::output::lookup::exported(scene, i);
    let count: usize = scene
        .voxels()
        .iter()
        .enumerate()
        .filter(|(i, _)| exported(*i))
        .map(|(_, v)| if v.two_sided() { 2 } else { 1 })
        .sum();
    write_atomic(path, |w| {
        write!(
            w,
            "ply\nformat {} 1.0\ncomment voxrad discrete radiosity: one vertex per lit voxel side\n\
             element vertex {count}\n",
            if ascii {
                "ascii"
            } else {
                "binary_little_endian"
            }
        )?;
        for name in ["x", "y", "z", "nx", "ny", "nz"] {
            writeln!(w, "property float {name}")?;
        }
        for quantity in ["radiosity", "irradiance"] {
            for c in ["r", "g", "b"] {
                writeln!(w, "property float {quantity}_{c}")?;
            }
        }
        let groups = solution.groups();
        for name in groups.iter().flat_map(|g| g.names()) {
            for c in ["r", "g", "b"] {
                writeln!(w, "property float radiosity_{name}_{c}")?;
            }
        }
        for name in ["red", "green", "blue"] {
            writeln!(w, "property uchar {name}")?;
        }
        writeln!(w, "end_header")?;

        for (i, voxel) in scene
            .voxels()
            .iter()
            .enumerate()
            .filter(|(i, _)| exported(*i))
        {
            let centre = scene.grid().center(voxel.pos).as_vec3().to_array();
            for s in 0..if voxel.two_sided() { 2 } else { 1 } {
                let normal = voxel.side_normal(s).to_array();
                let b = solution.radiosity[2 * i + s];
                let h = solution.irradiance[2 * i + s];
                let colour = display.srgb8(b.map(|c| c * std::f32::consts::FRAC_1_PI));
                let k = 2 * i + s;
                let per_group = match groups {
                    Some(g) => &g.radiosity()[k * g.len()..(k + 1) * g.len()],
                    None => &[],
                };
                let floats = centre
                    .iter()
                    .chain(&normal)
                    .chain(&b)
                    .chain(&h)
                    .chain(per_group.iter().flatten());
                if ascii {
                    // `+ 0.0` turns -0 into 0, which reads better.
                    let mut line = floats
                        .map(|f| (f + 0.0).to_string())
                        .collect::<Vec<_>>()
                        .join(" ");
                    for c in colour {
                        line.push(' ');
                        line.push_str(&c.to_string());
                    }
                    writeln!(w, "{line}")?;
                } else {
                    for f in floats {
                        w.write_all(&f.to_le_bytes())?;
                    }
                    w.write_all(&colour)?;
                }
            }
        }
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geom::grid::Grid;
    use crate::scene::Material;
    use crate::voxels::model::{SideMaterials, Voxel};
    use glam::{DVec3, Vec3};

    fn scene() -> (VoxelScene, Solution) {
        let voxel = |pos, two_sided: bool| Voxel {
            pos,
            normal: Vec3::Y,
            plane: 0,
            material: SideMaterials::new(0, two_sided.then_some(0)),
            area: [1.0, 0.0],
        };
        let grid = Grid {
            origin: DVec3::new(-1.0, 0.0, 0.0),
            voxel_size: 0.5,
            dims: [4, 4, 4],
        };
        let voxels = vec![
            voxel([0, 0, 0], false),
            voxel([1, 0, 0], true),
            voxel([2, 3, 1], false),
        ];
        let materials = vec![Material {
            name: "m".into(),
            reflectance: [0.5; 3],
            emission: [0.0; 3],
        }];
        let scene = VoxelScene::new(grid, voxels, materials);
        let solution = Solution {
            radiosity: (0..6)
                .map(|k| [k as f32, 0.0, std::f32::consts::PI])
                .collect(),
            irradiance: (0..6).map(|k| [0.0, k as f32, 0.0]).collect(),
            bounce_flux: vec![[1.0; 3]],
            directions: 10,
            bounces: 1,
            ..Solution::default()
        };
        (scene, solution)
    }

    /// The header text up to and including `end_header\n`, and the body.
    fn split_ply(bytes: &[u8]) -> (String, &[u8]) {
        let end = b"end_header\n";
        let at = bytes
            .windows(end.len())
            .position(|w| w == end)
            .expect("no end_header")
            + end.len();
        (
            String::from_utf8(bytes[..at].to_vec()).unwrap(),
            &bytes[at..],
        )
    }

    const PROPERTIES: &str = "property float x\nproperty float y\nproperty float z\n\
        property float nx\nproperty float ny\nproperty float nz\n\
        property float radiosity_r\nproperty float radiosity_g\nproperty float radiosity_b\n\
        property float irradiance_r\nproperty float irradiance_g\nproperty float irradiance_b\n\
        property uchar red\nproperty uchar green\nproperty uchar blue\nend_header\n";

    #[test]
    fn ply_binary() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("out.ply");
        let (scene, solution) = scene();
        write_ply(&path, &scene, &solution, false, &Display::default()).unwrap();
        let bytes = std::fs::read(&path).unwrap();
        let (header, body) = split_ply(&bytes);
        assert!(
            header.starts_with("ply\nformat binary_little_endian 1.0\n"),
            "{header}"
        );
        assert!(header.contains("element vertex 4\n"), "{header}");
        assert!(header.ends_with(PROPERTIES), "{header}");
        assert_eq!(body.len(), 4 * PLY_VERTEX_BYTES);
        let float = |v: usize, k: usize| {
            let at = v * PLY_VERTEX_BYTES + 4 * k;
            f32::from_le_bytes(body[at..at + 4].try_into().unwrap())
        };
        // Vertex 2 is the back side of voxel 1: centre (-0.25, 0.25, 0.25), normal -y, B = (3, 0, pi).
        assert_eq!(
            (0..3).map(|k| float(2, k)).collect::<Vec<_>>(),
            [-0.25, 0.25, 0.25]
        );
        assert_eq!(
            (3..6).map(|k| float(2, k)).collect::<Vec<_>>(),
            [0.0, -1.0, 0.0]
        );
        assert_eq!(float(2, 6), 3.0);
        assert_eq!(float(2, 10), 3.0);
        // Vertex 3 is voxel 2's front: solution index 4. Colour: radiance (4/pi, 0, 1).
        assert_eq!(float(3, 6), 4.0);
        assert_eq!(&body[3 * PLY_VERTEX_BYTES + 48..], &[255, 0, 255]);
    }

    #[test]
    fn ply_ascii() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("out.ply");
        let (scene, solution) = scene();
        write_ply(&path, &scene, &solution, true, &Display::clamp(-2.0)).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        let (header, body) = split_ply(text.as_bytes());
        assert!(header.starts_with("ply\nformat ascii 1.0\n"), "{header}");
        assert!(header.contains("element vertex 4\n"));
        assert!(header.ends_with(PROPERTIES));
        let lines = std::str::from_utf8(body)
            .unwrap()
            .lines()
            .collect::<Vec<_>>();
        assert_eq!(lines.len(), 4);
        assert!(lines.iter().all(|l| l.split(' ').count() == 15));
        assert!(
            lines[2].starts_with("-0.25 0.25 0.25 0 -1 0 3 0 "),
            "{}",
            lines[2]
        );
        // Blue radiance 1.0 at -2 EV: 0.25 -> sRGB 137.
        assert!(lines[0].ends_with(" 0 0 137"), "{}", lines[0]);
    }

    #[test]
    fn ply_rejects_mismatched_solution() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("out.ply");
        let (scene, _) = scene();
        assert!(
            write_ply(
                &path,
                &scene,
                &Solution::default(),
                false,
                &Display::default()
            )
            .is_err()
        );
        assert!(!path.exists());
    }
}
