//! A solution's light groups: each group's share of the per-side arrays (see
//! [`crate::transport::relit`] for how they add up and are relit).

/// A solution's light groups: per side, one colour a group of each per-side array
/// (`k * groups + g`), in the order of [`names`](Self::names).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct GroupSolution {
    pub(crate) names: Vec<String>,
    pub(crate) radiosity: Vec<[f32; 3]>,
    pub(crate) irradiance: Vec<[f32; 3]>,
    pub(crate) direct: Vec<[f32; 3]>,
    pub(crate) external: Vec<[f32; 3]>,
    /// Per bounce (from B(0) = E) and group, the flux leaving the surfaces.
    pub(crate) flux: Vec<[f64; 3]>,
    /// With a remainder: per group, the flux it added.
    pub(crate) remainder_flux: Vec<[f64; 3]>,
}

impl GroupSolution {
    /// The groups' names.
    pub fn names(&self) -> &[String] {
        &self.names
    }

    /// The number of groups.
    pub fn len(&self) -> usize {
        self.names.len()
    }

    /// Whether there are none (never, for a solve's groups).
    pub fn is_empty(&self) -> bool {
        self.names.is_empty()
    }

    /// Per side and group, the radiosity.
    pub fn radiosity(&self) -> &[[f32; 3]] {
        &self.radiosity
    }

    /// Per side and group, the irradiance.
    pub fn irradiance(&self) -> &[[f32; 3]] {
        &self.irradiance
    }

    /// Per side and group, the direct light of small emitters (empty when the directions
    /// carried all the light).
    pub fn direct(&self) -> &[[f32; 3]] {
        &self.direct
    }

    /// Group `g`'s radiosity, one value a side.
    pub fn radiosity_of(&self, g: usize) -> Vec<[f32; 3]> {
        of_group(&self.radiosity, g, self.len())
    }

    /// Group `g`'s irradiance, one value a side.
    pub fn irradiance_of(&self, g: usize) -> Vec<[f32; 3]> {
        of_group(&self.irradiance, g, self.len())
    }

    /// Group `g`'s flux after each bounce (index 0 is its emission).
    pub fn bounce_flux_of(&self, g: usize) -> Vec<[f64; 3]> {
        self.flux
            .iter()
            .skip(g)
            .step_by(self.len().max(1))
            .copied()
            .collect()
    }
}

/// Every `groups`-th value of `values` from `g`.
fn of_group(values: &[[f32; 3]], g: usize, groups: usize) -> Vec<[f32; 3]> {
    values
        .iter()
        .skip(g)
        .step_by(groups.max(1))
        .copied()
        .collect()
}
