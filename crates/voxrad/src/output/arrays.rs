//! A solution as contiguous arrays, one row per lit voxel side: what NumPy, plotting and
//! volume tools take, and what `--npy` writes.

use crate::base::error::{Error, Result};
use crate::base::limits::MAX_CELLS;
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
    /// The surface area the side carries, scene units squared: the weight of its row in
    /// a sum of power or an average over a surface (0 where a voxel only touches it).
    pub area: Vec<f32>,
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
                a.area.push(v.area[s]);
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

/// What a [`DenseGrid`] holds per voxel.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SideField {
    /// Radiosity B (exitance), W/m², linear RGB.
    Radiosity,
    /// Irradiance H, W/m², linear RGB.
    Irradiance,
    /// The side's unit normal.
    Normals,
}

impl SideField {
    /// The field of that name (`radiosity`, `irradiance`, `normals`), as the Python
    /// package names them; an input error naming the accepted ones otherwise.
    pub fn from_name(name: &str) -> Result<SideField> {
        match name {
            "radiosity" => Ok(SideField::Radiosity),
            "irradiance" => Ok(SideField::Irradiance),
            "normals" => Ok(SideField::Normals),
            _ => Err(Error::input(format!(
                "unknown field {name:?}: use radiosity, irradiance or normals"
            ))),
        }
    }
}

/// One side's values of a solution on the whole voxel grid, for volume tools: `dims`
/// cells, `values[(i * dims[1] + j) * dims[2] + k]` for voxel `(i, j, k)` (the C order of
/// an `(nx, ny, nz, 3)` array), NaN where no exported voxel has that side.
#[derive(Clone, Debug, PartialEq)]
pub struct DenseGrid {
    /// Voxels along x, y and z (the voxel scene's grid).
    pub dims: [u32; 3],
    /// One value per cell, z fastest.
    pub values: Vec<[f32; 3]>,
}

impl DenseGrid {
    /// `field` of side `side` (0 front, 1 back) of every exported voxel of `scene`
    /// (backing voxels are left out, as in [`SideArrays`]); NaN elsewhere. A grid of more
    /// than [`MAX_CELLS`] cells, or a side other than 0 or 1, is an input error.
    pub fn new(
        scene: &VoxelScene,
        solution: &Solution,
        field: SideField,
        side: usize,
    ) -> Result<DenseGrid> {
        if side > 1 {
            return Err(Error::input(format!(
                "side {side}: must be 0 (front) or 1 (back)"
            )));
        }
        let dims = scene.grid().dims;
        let [nx, ny, nz] = dims.map(u64::from);
        let cells = nx * ny * nz;
        if cells > MAX_CELLS {
            return Err(Error::input(format!(
                "a dense grid of {dims:?} voxels is {cells} cells, more than {MAX_CELLS}; \
                 use the per-side arrays or a lower resolution"
            )));
        }
        let mut values = vec![[f32::NAN; 3]; cells as usize];
        let values_of = match field {
            SideField::Radiosity => Some(solution.radiosity()),
            SideField::Irradiance => Some(solution.irradiance()),
            SideField::Normals => None,
        };
        for (i, v) in scene.voxels().iter().enumerate() {
            if !exported(scene, i) || (side == 1 && !v.two_sided()) {
                continue;
            }
            let value = match values_of {
                Some(values) => values.get(2 * i + side).copied(),
                None => Some(v.side_normal(side).to_array()),
            };
            let [x, y, z] = v.pos.map(u64::from);
            if let Some(value) = value.filter(|_| x < nx && y < ny && z < nz) {
                values[((x * ny + y) * nz + z) as usize] = value;
            }
        }
        Ok(DenseGrid { dims, values })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::output::testing::scene_of;
    use crate::voxels::model::SideMaterials;

    #[test]
    fn dense_grids_hold_each_side_at_its_voxel_and_nan_elsewhere() {
        let (mut scene, solution) = scene_of([4, 4, 4], &[[0, 0, 0], [1, 0, 0], [3, 3, 3]]);
        scene.voxels_mut()[1].material = SideMaterials::two_sided(0, 0);
        let rows = SideArrays::new(&scene, &solution);
        let at = |p: [usize; 3]| (p[0] * 4 + p[1]) * 4 + p[2];
        for field in [
            SideField::Radiosity,
            SideField::Irradiance,
            SideField::Normals,
        ] {
            let front = DenseGrid::new(&scene, &solution, field, 0).unwrap();
            let back = DenseGrid::new(&scene, &solution, field, 1).unwrap();
            assert_eq!(front.dims, [4, 4, 4]);
            let column = |r: &SideArrays, k: usize| match field {
                SideField::Radiosity => r.radiosity[k],
                SideField::Irradiance => r.irradiance[k],
                SideField::Normals => r.normals[k],
            };
            // Rows: voxel 0 front, voxel 1 front and back, voxel 2 front.
            assert_eq!(front.values[at([0, 0, 0])], column(&rows, 0));
            assert_eq!(front.values[at([1, 0, 0])], column(&rows, 1));
            assert_eq!(back.values[at([1, 0, 0])], column(&rows, 2));
            assert_eq!(front.values[at([3, 3, 3])], column(&rows, 3));
            assert!(back.values[at([0, 0, 0])][0].is_nan());
            let filled = |g: &DenseGrid| g.values.iter().filter(|v| !v[0].is_nan()).count();
            assert_eq!((filled(&front), filled(&back)), (3, 1));
        }
        assert_eq!(
            SideField::from_name("irradiance").unwrap(),
            SideField::Irradiance
        );
        assert!(SideField::from_name("flux").unwrap_err().is_input());
        let err = DenseGrid::new(&scene, &solution, SideField::Radiosity, 2).unwrap_err();
        assert!(err.is_input());
    }
}
