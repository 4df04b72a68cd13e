//! Materials: what a surface reflects and emits.

use crate::base::check::to_rgb;
use crate::base::error::{Error, Result};

/// A diffuse material. `emission` is emitted radiosity (exitance, W/m^2), i.e. pi x radiance.
#[derive(Clone, Debug, PartialEq)]
pub struct Material {
    /// The name scene files and meshes refer to it by.
    pub name: String,
    /// Linear RGB diffuse reflectance, each channel in [0, 1).
    pub reflectance: [f32; 3],
    /// Emitted radiosity (exitance), linear RGB.
    pub emission: [f32; 3],
}

impl Material {
    /// A material checked as a scene file's are: a name that is not empty, a reflectance
    /// in `[0, 1)` and an emission `>= 0` per channel, each finite as an `f32`. The
    /// message names the field (`reflectance: each channel must be in [0, 1), ...`).
    pub fn new(name: &str, reflectance: [f64; 3], emission: [f64; 3]) -> Result<Material> {
        if name.is_empty() {
            return Err(Error::input("material name: must not be empty"));
        }
        let field =
            |f: &'static str| move |m: String| Error::input(format!("material {name:?}: {f}: {m}"));
        Ok(Material {
            name: name.to_string(),
            reflectance: to_rgb(reflectance, false).map_err(field("reflectance"))?,
            emission: to_rgb(emission, true).map_err(field("emission"))?,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn materials_are_checked_as_scene_files_check_them() {
        let m = Material::new("lamp", [0.0; 3], [10.0, 5.0, 1.0]).unwrap();
        assert_eq!((m.reflectance, m.emission), ([0.0; 3], [10.0, 5.0, 1.0]));
        let err = |r, e| Material::new("m", r, e).unwrap_err().to_string();
        assert!(err([1.0; 3], [0.0; 3]).contains("reflectance: each channel must be in [0, 1)"));
        assert!(err([0.5; 3], [-1.0, 0.0, 0.0]).contains("emission"));
        assert!(err([f64::NAN, 0.0, 0.0], [0.0; 3]).contains("reflectance"));
        assert!(err([0.5; 3], [1e39, 0.0, 0.0]).contains("emission"));
        assert!(
            Material::new("", [0.5; 3], [0.0; 3])
                .unwrap_err()
                .is_input()
        );
    }
}
