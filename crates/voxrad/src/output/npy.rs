//! Per voxel side arrays as NumPy `.npy` files.

use std::path::Path;

use crate::base::error::{Error, Result};
use crate::base::files::write_atomic;
use crate::output::arrays::SideArrays;
use crate::output::lookup::check_solution;
use crate::transport::solution::Solution;
use crate::voxels::model::VoxelScene;

/// The files [`write_npy`] writes, in order.
pub const NPY_FILES: [&str; 7] = [
    "positions.npy",
    "normals.npy",
    "radiosity.npy",
    "irradiance.npy",
    "voxel_side.npy",
    "material.npy",
    "area.npy",
];

/// Write per voxel side arrays into directory `dir` (created if missing), one row per
/// lit side in the PLY's order: `positions` (N×3 `<f4`, voxel centres, scene units),
/// `normals` (N×3 `<f4`), `radiosity` and `irradiance` (N×3 `<f4`, W/m², linear RGB),
/// `voxel_side` (N×2 `<u4`: voxel index, side 0 front or 1 back), `material` (N `<u4`:
/// the side's material, an index into the scene's materials) and `area` (N `<f4`, the
/// side's surface area, scene units squared): the columns of
/// [`SideArrays`]. A solution with light groups adds `radiosity_<group>.npy` (N×3 `<f4`)
/// for each group, which add up to `radiosity`.
///
/// NPY v1.0 is written by hand: its header is one line of text, and no crate is needed
/// for that.
pub fn write_npy(dir: &Path, scene: &VoxelScene, solution: &Solution) -> Result<()> {
    check_npy_dir(dir)?;
    check_solution(dir, scene, solution)?;
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let rows = SideArrays::new(scene, solution);
    let n = rows.len();
    let bytes = |rows: &[[f32; 3]]| -> Vec<u8> {
        rows.iter()
            .flatten()
            .flat_map(|f| f.to_le_bytes())
            .collect()
    };
    let arrays: [(&str, &str, &[usize], Vec<u8>); 7] = [
        (NPY_FILES[0], "<f4", &[n, 3], bytes(&rows.positions)),
        (NPY_FILES[1], "<f4", &[n, 3], bytes(&rows.normals)),
        (NPY_FILES[2], "<f4", &[n, 3], bytes(&rows.radiosity)),
        (NPY_FILES[3], "<f4", &[n, 3], bytes(&rows.irradiance)),
        (
            NPY_FILES[4],
            "<u4",
            &[n, 2],
            rows.voxel_side
                .iter()
                .flatten()
                .flat_map(|i| i.to_le_bytes())
                .collect(),
        ),
        (
            NPY_FILES[5],
            "<u4",
            &[n],
            rows.material.iter().flat_map(|i| i.to_le_bytes()).collect(),
        ),
        (
            NPY_FILES[6],
            "<f4",
            &[n],
            rows.area.iter().flat_map(|a| a.to_le_bytes()).collect(),
        ),
    ];
    let groups = rows.group_names.iter().enumerate().map(|(g, name)| {
        let of_group: Vec<[f32; 3]> = rows
            .group_radiosity
            .iter()
            .skip(g)
            .step_by(rows.group_names.len())
            .copied()
            .collect();
        (
            format!("radiosity_{name}.npy"),
            "<f4",
            vec![n, 3],
            bytes(&of_group),
        )
    });
    let arrays = arrays
        .into_iter()
        .map(|(name, descr, shape, data)| (name.to_string(), descr, shape.to_vec(), data))
        .chain(groups);
    for (name, descr, shape, data) in arrays {
        let header = npy_header(descr, &shape);
        write_atomic(&dir.join(name), |w| {
            w.write_all(&header)?;
            w.write_all(&data)
        })?;
    }
    Ok(())
}

/// Check that [`write_npy`] can use `dir`: it is a directory or can be made one (its
/// parent exists). An input error otherwise, for the early checks of a long run.
pub fn check_npy_dir(dir: &Path) -> Result<()> {
    if dir.is_dir() {
        return Ok(());
    }
    if dir.exists() {
        return Err(Error::input(format!(
            "{}: exists and is not a directory",
            dir.display()
        )));
    }
    // Created by the run: its parent must exist, as for any output file.
    crate::base::files::check_output_path(dir).map(drop)
}

/// An NPY v1.0 header for a C-order array of `shape` and dtype `descr`, padded so the
/// data starts on a 64-byte boundary.
pub fn npy_header(descr: &str, shape: &[usize]) -> Vec<u8> {
    // A tuple as Python writes it: `(4,)` for one dimension, `(4, 3)` for two.
    let dims: Vec<String> = shape.iter().map(usize::to_string).collect();
    let tuple = match dims.as_slice() {
        [one] => format!("{one},"),
        _ => dims.join(", "),
    };
    let dict = format!("{{'descr': '{descr}', 'fortran_order': False, 'shape': ({tuple}), }}");
    // Magic (6) + version (2) + length (2) + dict + padding + newline.
    let unpadded = 10 + dict.len() + 1;
    let len = unpadded.next_multiple_of(64) - 10;
    let mut header = Vec::with_capacity(10 + len);
    header.extend_from_slice(b"\x93NUMPY\x01\x00");
    header.extend_from_slice(&(len as u16).to_le_bytes());
    header.extend_from_slice(dict.as_bytes());
    header.resize(10 + len - 1, b' ');
    header.push(b'\n');
    header
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::output::testing::scene_of;
    use crate::voxels::model::SideMaterials;

    /// Parse an NPY v1.0 file: (descr, shape, data).
    fn parse_npy(bytes: &[u8]) -> (String, Vec<usize>, &[u8]) {
        assert_eq!(&bytes[..8], b"\x93NUMPY\x01\x00");
        let len = u16::from_le_bytes([bytes[8], bytes[9]]) as usize;
        assert_eq!((10 + len) % 64, 0);
        let header = std::str::from_utf8(&bytes[10..10 + len]).unwrap();
        assert!(header.ends_with('\n'));
        assert!(header.contains("'fortran_order': False"));
        let descr = header.split("'descr': '").nth(1).unwrap();
        let descr = descr[..descr.find('\'').unwrap()].to_string();
        let shape = header.split("'shape': (").nth(1).unwrap();
        let shape = shape[..shape.find(')').unwrap()]
            .split(',')
            .filter(|s| !s.trim().is_empty())
            .map(|s| s.trim().parse().unwrap())
            .collect();
        (descr, shape, &bytes[10 + len..])
    }

    #[test]
    fn npy_arrays_read_back() {
        let (mut scene, solution) = scene_of([4, 4, 4], &[[0, 0, 0], [1, 0, 0], [3, 3, 3]]);
        scene.voxels_mut()[1].material = SideMaterials::two_sided(0, 0); // two-sided: two rows
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("arrays");
        write_npy(&out, &scene, &solution).unwrap();
        let read = |name: &str| std::fs::read(out.join(name)).unwrap();
        let floats = |data: &[u8]| -> Vec<f32> {
            data.chunks(4)
                .map(|c| f32::from_le_bytes(c.try_into().unwrap()))
                .collect()
        };
        let bytes = read("positions.npy");
        let (descr, shape, data) = parse_npy(&bytes);
        assert_eq!((descr.as_str(), shape), ("<f4", vec![4, 3]));
        // Voxel (1, 0, 0): centre (-1, 2, 0) + 1.5 * 0.5, 0.25, 0.25.
        assert_eq!(floats(data)[3..6], [-0.25, 2.25, 0.25]);
        let bytes = read("normals.npy");
        let (_, _, data) = parse_npy(&bytes);
        assert_eq!(floats(data)[6..9], [0.0, -1.0, 0.0]);
        let bytes = read("irradiance.npy");
        let (_, _, data) = parse_npy(&bytes);
        assert_eq!(floats(data)[6..9], [3.0, 0.0, 1.0]);
        let bytes = read("voxel_side.npy");
        let (descr, shape, data) = parse_npy(&bytes);
        assert_eq!((descr.as_str(), shape), ("<u4", vec![4, 2]));
        let ints: Vec<u32> = data
            .chunks(4)
            .map(|c| u32::from_le_bytes(c.try_into().unwrap()))
            .collect();
        assert_eq!(ints, [0, 0, 1, 0, 1, 1, 2, 0]);
        let bytes = read("material.npy");
        let (descr, shape, data) = parse_npy(&bytes);
        assert_eq!((descr.as_str(), shape), ("<u4", vec![4]));
        assert_eq!(data, [0u8; 16]);
        assert!(String::from_utf8_lossy(&bytes).contains("'shape': (4,)"));
        let bytes = read("area.npy");
        let (descr, shape, data) = parse_npy(&bytes);
        assert_eq!((descr.as_str(), shape), ("<f4", vec![4]));
        let areas = floats(data);
        let voxels = scene.voxels();
        assert_eq!(
            areas,
            [
                voxels[0].area[0],
                voxels[1].area[0],
                voxels[1].area[1],
                voxels[2].area[0]
            ]
        );
        assert_eq!(read("radiosity.npy").len(), 128 + 4 * 3 * 4);

        std::fs::write(dir.path().join("file"), b"x").unwrap();
        assert!(
            check_npy_dir(&dir.path().join("file"))
                .unwrap_err()
                .is_input()
        );
        assert!(
            check_npy_dir(&dir.path().join("no/such"))
                .unwrap_err()
                .is_input()
        );
    }
}
