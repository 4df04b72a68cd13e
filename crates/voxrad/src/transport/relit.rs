//! Relighting a solution: its light groups' shares scaled and added up again. Radiosity
//! is linear in the emission for a fixed geometry and reflectance, so a relit solution is
//! the solution of the scene whose lights were scaled, without a sweep.

use crate::base::error::{Error, Result};
use crate::scene::LightGroups;
use crate::transport::groups::GroupSolution;
use crate::transport::solution::{Remainder, Solution};

/// Per side, the sum over the `groups` consecutive colours of each side, each scaled by
/// its group's factor.
fn summed(values: &[[f32; 3]], factors: &[[f32; 3]]) -> Vec<[f32; 3]> {
    values
        .chunks(factors.len().max(1))
        .map(|c| {
            c.iter().zip(factors).fold([0.0; 3], |mut a, (v, f)| {
                for k in 0..3 {
                    a[k] += v[k] * f[k];
                }
                a
            })
        })
        .collect()
}

/// Per entry of `groups` consecutive fluxes, their sum, each scaled by its factor.
fn summed_flux(values: &[[f64; 3]], factors: &[[f32; 3]]) -> Vec<[f64; 3]> {
    values
        .chunks(factors.len().max(1))
        .map(|c| {
            c.iter().zip(factors).fold([0.0; 3], |mut a, (v, f)| {
                for k in 0..3 {
                    a[k] += v[k] * f[k] as f64;
                }
                a
            })
        })
        .collect()
}

/// Each array of `group`, each group scaled by its factor.
fn scaled(values: &[[f32; 3]], factors: &[[f32; 3]]) -> Vec<[f32; 3]> {
    let g = factors.len().max(1);
    values
        .iter()
        .enumerate()
        .map(|(kg, v)| {
            let f = factors[kg % g];
            [v[0] * f[0], v[1] * f[1], v[2] * f[2]]
        })
        .collect()
}

impl Solution {
    /// This solution, solved with `groups` kept apart (every per-side array holds a colour
    /// a group, and `self.groups` the group fluxes), as the sums over the groups, with
    /// each group's share kept.
    pub(crate) fn with_groups(mut self, groups: &LightGroups) -> Solution {
        let partial = self.groups.take().unwrap_or_default();
        let group = GroupSolution {
            names: groups.names().to_vec(),
            radiosity: std::mem::take(&mut self.radiosity),
            irradiance: std::mem::take(&mut self.irradiance),
            direct: std::mem::take(&mut self.direct),
            external: std::mem::take(&mut self.external),
            flux: partial.flux,
            remainder_flux: partial.remainder_flux,
        };
        let ones = vec![[1.0; 3]; groups.len()];
        self.combined(group, &ones)
    }

    /// The solution whose groups are `group`, each scaled by its factor, and their sums.
    fn combined(self, group: GroupSolution, factors: &[[f32; 3]]) -> Solution {
        let remainder = self.remainder.map(|r| Remainder {
            flux: summed_flux(&group.remainder_flux, factors)
                .first()
                .copied()
                .unwrap_or(r.flux),
            ..r
        });
        Solution {
            radiosity: summed(&group.radiosity, factors),
            irradiance: summed(&group.irradiance, factors),
            direct: summed(&group.direct, factors),
            external: summed(&group.external, factors),
            bounce_flux: match group.flux.is_empty() {
                true => self.bounce_flux,
                false => summed_flux(&group.flux, factors),
            },
            remainder,
            groups: Some(group),
            ..self
        }
    }

    /// This solution with each light group's light scaled per channel by `factors` (one
    /// a group, in the order of [`GroupSolution::names`]): the solution of the same scene
    /// with those groups' emission, sky or sun so scaled, to float rounding. The relit
    /// solution keeps the scaled groups, so it can be relit again.
    ///
    /// An error when the solve kept no groups, or `factors` does not have one a group.
    pub fn relit(&self, factors: &[[f32; 3]]) -> Result<Solution> {
        let Some(group) = &self.groups else {
            return Err(Error::input(
                "relight: the solution kept no light groups (solve with --light-groups)",
            ));
        };
        if factors.len() != group.len() {
            return Err(Error::input(format!(
                "relight: {} factors for {} light groups",
                factors.len(),
                group.len()
            )));
        }
        if let Some(f) = factors
            .iter()
            .flatten()
            .find(|f| !f.is_finite() || **f < 0.0)
        {
            return Err(Error::input(format!(
                "relight: a factor of {f}; factors are finite and at least 0"
            )));
        }
        let ones = vec![[1.0; 3]; group.len()];
        let g = group.len();
        // The sun's share at voxel resolution, which renderers replace by the exact one.
        let sun_factor = group
            .names
            .iter()
            .position(|n| n == crate::scene::groups::SUN_GROUP)
            .map_or([1.0; 3], |k| factors[k]);
        let sun = self
            .sun
            .iter()
            .map(|s| [0, 1, 2].map(|c| s[c] * sun_factor[c]))
            .collect();
        let group = GroupSolution {
            names: group.names.clone(),
            radiosity: scaled(&group.radiosity, factors),
            irradiance: scaled(&group.irradiance, factors),
            direct: scaled(&group.direct, factors),
            external: scaled(&group.external, factors),
            flux: group
                .flux
                .iter()
                .enumerate()
                .map(|(i, f)| {
                    let s = factors[i % g];
                    [0, 1, 2].map(|c| f[c] * s[c] as f64)
                })
                .collect(),
            remainder_flux: group
                .remainder_flux
                .iter()
                .zip(factors)
                .map(|(f, s)| [0, 1, 2].map(|c| f[c] * s[c] as f64))
                .collect(),
        };
        Ok(Solution {
            sun,
            ..self.clone()
        }
        .combined(group, &ones))
    }
}
