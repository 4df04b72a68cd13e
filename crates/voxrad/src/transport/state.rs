//! The solver's state between bounces: what a checkpoint saves and a resumed solve
//! continues from, bit for bit.

use crate::base::error::{Error, Result};
use crate::transport::options::SolveOptions;
use crate::transport::prepared::{Prepared, flux, group_flux};

/// Everything the bounces need to go on from where they stopped, bit-exactly: what a
/// checkpoint ([`crate::transport::checkpoint`]) saves and [`solve_with`](crate::transport::solve::solve_with) continues from.
#[derive(Clone, Debug, PartialEq)]
pub struct SolverState {
    /// Bounces done: `radiosity` is B(bounces).
    pub bounces: u32,
    /// Per side, as in [`Solution::radiosity`](crate::transport::solution::Solution::radiosity);
    /// with light groups, one colour a group a side, consecutive (`k * groups + g`).
    pub radiosity: Vec<[f32; 3]>,
    /// Per side, as in [`Solution::irradiance`](crate::transport::solution::Solution::irradiance)
    /// (zero before the first bounce); with light groups as `radiosity`.
    pub irradiance: Vec<[f32; 3]>,
    /// `bounces + 1` entries, as in [`Solution::bounce_flux`](crate::transport::solution::Solution::bounce_flux).
    pub bounce_flux: Vec<[f64; 3]>,
    /// Per side, the weight of the directions through which nothing is seen, before the
    /// receivers' scales (zero until a pass has measured it).
    pub escape_weight: Vec<f32>,
    /// The balancing scales with `conserve` (computed by seven passes before the first
    /// bounce, so a resumed run must not redo them); `None` without `conserve`.
    pub balance: Option<Balance>,
    /// With light groups: per side and group, the direct light of small emitters, kept
    /// so that a relit solution has it without the shadow rays; empty otherwise.
    pub direct: Vec<[f32; 3]>,
    /// Per side, the sky's light as the last bounce gathered it (before the receivers'
    /// scales), so that a solve resumed with no bounce left still knows it; empty before
    /// the first bounce or without a sky.
    pub sky: Vec<[f32; 3]>,
    /// With light groups: `bounces + 1` entries of one flux a group, consecutive, whose
    /// sums are `bounce_flux`; empty otherwise.
    pub group_flux: Vec<[f64; 3]>,
    /// With a later direction set, from the second bounce on: per side (and group, as
    /// `irradiance`), the last bounce's change of the irradiance, which the next bounce
    /// carries; empty otherwise.
    pub step: Vec<[f32; 3]>,
}

/// The scales of a balanced (`conserve`) transport, per side.
#[derive(Clone, Debug, PartialEq)]
pub struct Balance {
    /// Receivers' scales.
    pub row: Vec<f32>,
    /// Senders' scales.
    pub col: Vec<f32>,
}

impl SolverState {
    /// The state before any bounce: B(0) = E, nothing measured.
    pub(crate) fn start(prep: &Prepared) -> SolverState {
        let sides = prep.area.len();
        SolverState {
            bounces: 0,
            radiosity: prep.emission(),
            irradiance: vec![[0.0; 3]; sides * prep.groups],
            bounce_flux: vec![flux(&prep.area, &prep.emission())],
            escape_weight: vec![0.0; sides],
            balance: None,
            direct: if prep.groups > 1 {
                prep.direct.clone()
            } else {
                Vec::new()
            },
            sky: Vec::new(),
            group_flux: if prep.groups > 1 {
                group_flux(&prep.area, &prep.emission(), prep.groups)
            } else {
                Vec::new()
            },
            step: Vec::new(),
        }
    }

    /// Check that this state can continue a solve of `sides` voxel sides of `groups`
    /// light groups with `options` (input errors: a state comes from a user's file).
    pub fn check(&self, sides: usize, groups: usize, options: &SolveOptions) -> Result<()> {
        let per_group = |len: usize| {
            if len == sides * groups {
                sides
            } else {
                len / groups.max(1)
            }
        };
        if self.radiosity.len() != sides * groups || self.irradiance.len() != sides * groups {
            return Err(Error::input(format!(
                "solver state: {} radiosity and {} irradiance values for {sides} voxel sides \
                 of {groups} light group{}",
                self.radiosity.len(),
                self.irradiance.len(),
                if groups == 1 { "" } else { "s" }
            )));
        }
        let lengths = [
            ("radiosity", per_group(self.radiosity.len())),
            ("irradiance", per_group(self.irradiance.len())),
            ("escape weights", self.escape_weight.len()),
        ]
        .into_iter()
        .chain(
            self.balance
                .iter()
                .flat_map(|b| [("row scales", b.row.len()), ("column scales", b.col.len())]),
        );
        for (what, len) in lengths {
            if len != sides {
                return Err(Error::input(format!(
                    "solver state: {len} {what} for {sides} voxel sides"
                )));
            }
        }
        if self.bounce_flux.len() as u64 != self.bounces as u64 + 1 {
            return Err(Error::input(format!(
                "solver state: {} flux entries for {} bounces",
                self.bounce_flux.len(),
                self.bounces
            )));
        }
        let fluxes = (self.bounces as usize + 1) * groups;
        if groups > 1 && self.group_flux.len() != fluxes {
            return Err(Error::input(format!(
                "solver state: {} group flux entries for {} bounces of {groups} light groups",
                self.group_flux.len(),
                self.bounces
            )));
        }
        if !self.sky.is_empty() && self.sky.len() != sides {
            return Err(Error::input(format!(
                "solver state: {} sky values for {sides} voxel sides",
                self.sky.len()
            )));
        }
        if !self.step.is_empty() && self.step.len() != sides * groups {
            return Err(Error::input(format!(
                "solver state: {} irradiance changes for {sides} voxel sides of {groups} light groups",
                self.step.len()
            )));
        }
        if groups > 1 && !self.direct.is_empty() && self.direct.len() != sides * groups {
            return Err(Error::input(format!(
                "solver state: {} direct-light values for {sides} voxel sides of {groups} light groups",
                self.direct.len()
            )));
        }
        if self.bounces > options.bounces {
            return Err(Error::input(format!(
                "solver state: holds {} bounces, more than the {} asked for",
                self.bounces, options.bounces
            )));
        }
        if self.balance.is_some() != options.conserve {
            return Err(Error::input(format!(
                "solver state: made {} conserve, resumed {} it",
                if self.balance.is_some() {
                    "with"
                } else {
                    "without"
                },
                if options.conserve { "with" } else { "without" },
            )));
        }
        Ok(())
    }
}
