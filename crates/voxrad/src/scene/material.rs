//! Materials: what a surface reflects and emits.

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
