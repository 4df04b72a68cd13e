//! Checked builders: scenes made by a program from arrays (a mesh's vertices and faces, a
//! label volume) rather than read from a file. Every value is checked as a scene file's
//! is, so that bad input is an input error here, never a panic or a silent wrong answer
//! later. The unchecked builders ([`Scene::add_quad`] and the like) stay for code whose
//! values are its own.

use glam::DVec3;

use crate::base::check::check_point;
use crate::base::error::{Error, Result};
use crate::base::limits::{MAX_CELLS, MAX_COORDINATE, MIN_VOXEL_SIZE};
use crate::geom::triangle::is_degenerate;
use crate::scene::material::Material;
use crate::scene::model::Scene;
use crate::scene::solid::Solid;

impl Scene {
    /// The index of the material named `name`.
    pub fn material_index(&self, name: &str) -> Option<u32> {
        let i = self.materials.iter().position(|m| m.name == name)?;
        u32::try_from(i).ok()
    }

    /// The index of `material` in the scene: an equal material of its name is reused, and
    /// one of a new name is added. A different material under a name already taken is an
    /// input error, as two `[[materials]]` of one name are in a scene file.
    pub fn intern_material(&mut self, material: &Material) -> Result<u32> {
        match self.material_index(&material.name) {
            Some(k) if self.materials[k as usize] == *material => Ok(k),
            Some(_) => Err(Error::input(format!(
                "material {:?}: the scene already has a different material of that name",
                material.name
            ))),
            None => Ok(self.add_material(&material.name, material.reflectance, material.emission)),
        }
    }

    /// Adds the triangles `faces` (each three indices into `vertices`, lit on the side
    /// from which its corners turn counter-clockwise, or on both with `two_sided`) of
    /// material `material`, and returns how many were added.
    ///
    /// Checked as a mesh file is: the material exists, every vertex is finite and within
    /// [`MAX_COORDINATE`], every index is in range. Faces of zero area, common in real
    /// meshes, carry no light and are dropped; a mesh with no face of any area is an
    /// error. Nothing is added when an error is returned.
    ///
    /// ```
    /// use glam::DVec3;
    /// use voxrad::Scene;
    ///
    /// let mut scene = Scene::new("mesh");
    /// let grey = scene.add_material("grey", [0.5; 3], [0.0; 3]);
    /// let v = [DVec3::ZERO, DVec3::X, DVec3::Y, DVec3::X];
    /// // The second face is a sliver of zero area: dropped.
    /// assert_eq!(scene.add_mesh(&v, &[[0, 1, 2], [0, 1, 3]], grey, false)?, 1);
    /// let err = scene.add_mesh(&v, &[[0, 1, 7]], grey, false).unwrap_err();
    /// assert_eq!(err.to_string(), "faces[0]: vertex index 7 is out of range (4 vertices)");
    /// # Ok::<(), voxrad::Error>(())
    /// ```
    pub fn add_mesh(
        &mut self,
        vertices: &[DVec3],
        faces: &[[usize; 3]],
        material: u32,
        two_sided: bool,
    ) -> Result<usize> {
        self.check_material(material)?;
        for (i, &v) in vertices.iter().enumerate() {
            check_point(v).map_err(|m| Error::input(format!("vertices[{i}]: {m}")))?;
        }
        let mut triangles = Vec::with_capacity(faces.len());
        for (i, face) in faces.iter().enumerate() {
            if let Some(&k) = face.iter().find(|&&k| k >= vertices.len()) {
                return Err(Error::input(format!(
                    "faces[{i}]: vertex index {k} is out of range ({} vertices)",
                    vertices.len()
                )));
            }
            let t = face.map(|k| vertices[k]);
            if !is_degenerate(&t) {
                triangles.push(t);
            }
        }
        if triangles.is_empty() {
            return Err(Error::input(format!(
                "the mesh has no faces with area ({} faces, {} vertices)",
                faces.len(),
                vertices.len()
            )));
        }
        let added = triangles.len();
        for t in triangles {
            self.add_triangle(t, material, two_sided);
        }
        Ok(added)
    }

    /// Adds a label volume as a voxel solid, named `name` in messages: `dims` cells of
    /// `voxel_size` from `origin`, `labels` one per cell with x fastest (cell `(i, j, k)`
    /// at `(k * dims[1] + j) * dims[0] + i`), label 0 empty, and label `l > 0` of scene
    /// material `material(l)`, or empty where that is `None`.
    ///
    /// Checked as a scene file's `volume` object is: the cell count matches `dims` and is
    /// at most [`MAX_CELLS`], the voxel size is positive and resolvable at `origin`
    /// ([`MIN_VOXEL_SIZE`]), both corners are finite and within [`MAX_COORDINATE`], every
    /// material exists, and some cell has a material. The solid's lattice becomes the
    /// scene's when the caller sets the resolution to [`Scene::native_resolution`].
    pub fn add_label_volume(
        &mut self,
        name: &str,
        labels: &[u16],
        dims: [u32; 3],
        voxel_size: f64,
        origin: DVec3,
        material: impl Fn(u16) -> Option<u32>,
    ) -> Result<()> {
        let cells = dims.iter().map(|&d| u64::from(d)).product::<u64>();
        if dims.contains(&0) {
            return Err(Error::input(format!(
                "{name}: dims {dims:?}: each must be at least 1"
            )));
        }
        if cells > MAX_CELLS {
            return Err(Error::input(format!(
                "{name}: {dims:?} is {cells} cells, more than {MAX_CELLS}"
            )));
        }
        if labels.len() as u64 != cells {
            return Err(Error::input(format!(
                "{name}: {} labels for dims {dims:?} ({cells} cells)",
                labels.len()
            )));
        }
        check_point(origin).map_err(|m| Error::input(format!("{name}: origin {m}")))?;
        let least = MIN_VOXEL_SIZE * origin.abs().max_element().max(1.0);
        if !(voxel_size.is_finite() && voxel_size >= least && voxel_size <= MAX_COORDINATE) {
            return Err(Error::input(format!(
                "{name}: voxel_size must be a finite number from {least:e} \
                 ({MIN_VOXEL_SIZE:e} times the largest of 1 and |origin|) to \
                 {MAX_COORDINATE:e}, got {voxel_size:e}"
            )));
        }
        // The first label whose material is missing, if any.
        let bad = std::cell::Cell::new(None);
        let solid = Solid::from_labels(origin, voxel_size, dims, labels, |l| {
            let m = material(l)?;
            if (m as usize) >= self.materials.len() && bad.get().is_none() {
                bad.set(Some((l, m)));
            }
            Some(m)
        });
        if let Some((l, m)) = bad.get() {
            return Err(Error::input(format!(
                "{name}: label {l}: material {m} does not exist ({} materials)",
                self.materials.len()
            )));
        }
        if solid.labels.iter().all(|&l| l == 0) {
            return Err(Error::input(format!(
                "{name}: no cell has a label with a material"
            )));
        }
        let (_, far) = solid.bounds();
        check_point(far).map_err(|m| Error::input(format!("{name}: far corner {m}")))?;
        self.solids.push(solid);
        self.solid_names.push(name.to_string());
        Ok(())
    }

    /// Checks what the unchecked builders leave unchecked, before a solve: the scene has
    /// a surface, and every triangle's and solid's material exists.
    pub fn check(&self) -> Result<()> {
        if self.triangles.is_empty() && self.solids.is_empty() {
            return Err(Error::input(format!(
                "{}: the scene has no surfaces",
                self.name
            )));
        }
        let count = self.materials.len();
        let missing = |m: u32| {
            Error::input(format!(
                "{}: material {m} does not exist ({count} materials)",
                self.name
            ))
        };
        if let Some(t) = self.triangles.iter().find(|t| t.material as usize >= count) {
            return Err(missing(t.material));
        }
        // Unused labels of a solid have no material (`u32::MAX`).
        let solid_materials = self.solids.iter().flat_map(|s| s.materials.iter().skip(1));
        match solid_materials
            .copied()
            .find(|&m| m != u32::MAX && m as usize >= count)
        {
            Some(m) => Err(missing(m)),
            None => Ok(()),
        }
    }

    fn check_material(&self, material: u32) -> Result<()> {
        if (material as usize) < self.materials.len() {
            return Ok(());
        }
        Err(Error::input(format!(
            "material {material} does not exist ({} materials)",
            self.materials.len()
        )))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scene() -> (Scene, u32) {
        let mut scene = Scene::new("s");
        let grey = scene.add_material("grey", [0.5; 3], [0.0; 3]);
        (scene, grey)
    }

    #[test]
    fn meshes_are_checked_and_nothing_is_added_on_an_error() {
        let (mut scene, grey) = scene();
        let v = [DVec3::ZERO, DVec3::X, DVec3::Y];
        assert_eq!(scene.add_mesh(&v, &[[0, 1, 2]], grey, true).unwrap(), 1);
        assert!(scene.triangles[0].two_sided);
        let nan = [DVec3::ZERO, DVec3::X, DVec3::new(0.0, f64::NAN, 0.0)];
        let err = scene.add_mesh(&nan, &[[0, 1, 2]], grey, false).unwrap_err();
        assert!(
            err.to_string().starts_with("vertices[2]: is not finite"),
            "{err}"
        );
        let err = scene
            .add_mesh(&v, &[[0, 1, 2], [2, 1, 3]], grey, false)
            .unwrap_err();
        assert_eq!(
            err.to_string(),
            "faces[1]: vertex index 3 is out of range (3 vertices)"
        );
        let err = scene.add_mesh(&v, &[[0, 1, 1]], grey, false).unwrap_err();
        assert!(err.to_string().contains("no faces with area"), "{err}");
        let err = scene.add_mesh(&v, &[[0, 1, 2]], 5, false).unwrap_err();
        assert_eq!(err.to_string(), "material 5 does not exist (1 materials)");
        assert_eq!(scene.triangles.len(), 1);
        assert!(scene.check().is_ok());
    }

    #[test]
    fn materials_are_interned_by_name() {
        let (mut scene, grey) = scene();
        let same = Material::new("grey", [0.5; 3], [0.0; 3]).unwrap();
        assert_eq!(scene.intern_material(&same).unwrap(), grey);
        let other = Material::new("grey", [0.25; 3], [0.0; 3]).unwrap();
        assert!(scene.intern_material(&other).unwrap_err().is_input());
        let lamp = Material::new("lamp", [0.0; 3], [1.0; 3]).unwrap();
        assert_eq!(scene.intern_material(&lamp).unwrap(), 1);
        assert_eq!(scene.material_index("lamp"), Some(1));
        assert_eq!(scene.material_index("none"), None);
    }

    #[test]
    fn label_volumes_are_checked() {
        let (mut scene, grey) = scene();
        let labels = [0u16, 1, 2, 0, 0, 0, 0, 1];
        let to = |l| (l == 1).then_some(grey);
        let add =
            |scene: &mut Scene, labels: &[u16], dims, h, material: &dyn Fn(u16) -> Option<u32>| {
                scene
                    .add_label_volume("ct", labels, dims, h, DVec3::ZERO, material)
                    .map_err(|e| e.to_string())
            };
        assert!(add(&mut scene, &labels, [2, 2, 2], 0.5, &to).is_ok());
        let solid = &scene.solids[0];
        assert_eq!(solid.labels, [0, 1, 0, 0, 0, 0, 0, 1]);
        assert_eq!(solid.bounds().1, DVec3::ONE);
        assert_eq!(scene.solid_names, ["ct"]);
        let err = add(&mut scene, &labels, [2, 2, 3], 1.0, &to).unwrap_err();
        assert_eq!(err, "ct: 8 labels for dims [2, 2, 3] (12 cells)");
        assert!(add(&mut scene, &labels, [0, 2, 4], 1.0, &to).is_err());
        let err = add(&mut scene, &labels, [2, 2, 2], f64::NAN, &to).unwrap_err();
        assert!(err.starts_with("ct: voxel_size"), "{err}");
        let err = add(&mut scene, &labels, [2, 2, 2], 1.0, &|_| Some(9)).unwrap_err();
        assert_eq!(err, "ct: label 1: material 9 does not exist (1 materials)");
        let err = add(&mut scene, &labels, [2, 2, 2], 1.0, &|_| None).unwrap_err();
        assert!(err.contains("no cell has a label"), "{err}");
        let err = add(&mut scene, &labels, [2, 2, 2], 1e12, &to).unwrap_err();
        assert!(err.starts_with("ct: far corner"), "{err}");
        assert_eq!(scene.solids.len(), 1);
        assert!(scene.check().is_ok());
    }

    #[test]
    fn a_scene_without_surfaces_or_with_a_missing_material_is_refused() {
        let (mut scene, _) = scene();
        assert_eq!(
            scene.check().unwrap_err().to_string(),
            "s: the scene has no surfaces"
        );
        scene.add_box(DVec3::ZERO, DVec3::ONE, 3);
        assert!(
            scene
                .check()
                .unwrap_err()
                .to_string()
                .contains("material 3")
        );
    }
}
