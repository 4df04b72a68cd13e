//! The result of a solve: radiosity and irradiance per voxel side, and what the bounces
//! did (flux per bounce, remainder, power balance).

use crate::transport::groups::GroupSolution;
use crate::transport::prepared::effective_areas;
use crate::voxels::model::VoxelScene;

/// Per-side results. Side `s` of voxel `i` is at index `2 * i + s`; absent back sides hold zero.
#[derive(Clone, Debug, Default)]
pub struct Solution {
    /// Radiosity B (exitance), linear RGB.
    pub(crate) radiosity: Vec<[f32; 3]>,
    /// Irradiance H (incident), so that B = E + rho H. For a one-sided voxel, index
    /// `2 * i + 1` holds what its black back face receives.
    pub(crate) irradiance: Vec<[f32; 3]>,
    /// The part of the irradiance arriving from outside the scene (sky and sun), per side;
    /// empty when the scene has neither (or no bounce was computed).
    pub(crate) external: Vec<[f32; 3]>,
    /// Cosine-weighted fraction of each side's hemisphere through which nothing is seen.
    pub(crate) escape: Vec<f32>,
    /// Total power leaving all surfaces, after each bounce (index 0 is B(0) = E).
    pub(crate) bounce_flux: Vec<[f64; 3]>,
    /// Number of sphere directions used (sigma and -sigma both counted).
    pub(crate) directions: usize,
    /// Directions of the coarser set the bounces after the second used; 0 when every
    /// bounce used the full set.
    pub(crate) later_directions: usize,
    /// Bounces computed (fewer than asked when the tolerance stopped the iteration).
    pub(crate) bounces: u32,
    /// With [`SolveOptions::remainder`]: per channel, the ratio `q` of the last two
    /// bounces' flux increments and the flux added for the bounces not computed. The
    /// increments of a Jacobi iteration from B(0) = E shrink geometrically by about the
    /// scene's mean reflectance per bounce, so the rest of the series is the last
    /// increment times q / (1 - q); each side's irradiance gets its own last increment
    /// times that factor. `radiosity` and `irradiance` include it; `bounce_flux` does not.
    pub(crate) remainder: Option<Remainder>,
    /// Shadow rays per side that gathered the small emitters' light ([`Scheme::Direct`]);
    /// 0 when the lines carried all of it.
    pub(crate) shadow_rays: u32,
    /// Per side, the part of `irradiance` those shadow rays gathered straight from the
    /// small emitters (a renderer can recompute it exactly where its rays land); empty
    /// when the lines carried all the light.
    pub(crate) direct: Vec<[f32; 3]>,
    /// Per side, the sun's irradiance as its line partition gave it (a part of
    /// `external`), so that a renderer can replace it by the sun's exact light at its
    /// points; empty without a sun.
    pub(crate) sun: Vec<[f32; 3]>,
    /// With light groups: each group's share of the radiosity, irradiance and direct
    /// light; the fields above hold their sums.
    pub(crate) groups: Option<GroupSolution>,
    /// The line sweep's receiver visits in this run's gathers, and those its fast tier
    /// served whole.
    pub(crate) sweep_visits: [u64; 2],
}

/// The estimate of the bounces not computed; see [`Solution::remainder`].
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Remainder {
    /// Per channel, the ratio `q` of the last two bounces' flux increments.
    pub ratio: [f64; 3],
    /// Per channel, the flux added for the bounces not computed.
    pub flux: [f64; 3],
}

impl Solution {
    /// Each light group's share, when the solve kept them apart.
    pub fn groups(&self) -> Option<&GroupSolution> {
        self.groups.as_ref()
    }

    /// Per side, the radiosity B (exitance, W/m², linear RGB): side `s` of voxel `i` at
    /// `2 * i + s`, zero for absent back sides.
    pub fn radiosity(&self) -> &[[f32; 3]] {
        &self.radiosity
    }

    /// Per side, the irradiance H (W/m², linear RGB), so that B = E + rho H. For a
    /// one-sided voxel, index `2 * i + 1` holds what its black back face receives.
    pub fn irradiance(&self) -> &[[f32; 3]] {
        &self.irradiance
    }

    /// Per side, the part of the irradiance arriving from outside the scene (sky and
    /// sun); empty when the scene has neither, or no bounce was computed.
    pub fn external(&self) -> &[[f32; 3]] {
        &self.external
    }

    /// Per side, the cosine-weighted fraction of its hemisphere through which nothing is
    /// seen.
    pub fn escape(&self) -> &[f32] {
        &self.escape
    }

    /// Total power leaving all surfaces after each bounce (index 0 is B(0) = E), per
    /// channel, without the [`remainder`](Self::remainder).
    pub fn bounce_flux(&self) -> &[[f64; 3]] {
        &self.bounce_flux
    }

    /// Sphere directions used, sigma and -sigma both counted.
    pub fn directions(&self) -> usize {
        self.directions
    }

    /// Directions of the coarser sphere the bounces after the second used
    /// ([`SolveOptions::later_directions`](crate::transport::options::SolveOptions::later_directions)),
    /// sigma and -sigma both counted; `None` when every bounce used the full one.
    pub fn later_directions(&self) -> Option<usize> {
        (self.later_directions > 0).then_some(self.later_directions)
    }

    /// Bounces computed: fewer than asked when the tolerance stopped the iteration.
    pub fn bounces(&self) -> u32 {
        self.bounces
    }

    /// With [`SolveOptions::remainder`](crate::transport::options::SolveOptions::remainder):
    /// the estimate of the bounces not computed, already added to the radiosity and
    /// irradiance.
    pub fn remainder(&self) -> Option<Remainder> {
        self.remainder
    }

    /// The share of the line sweep's receiver visits in this run that its fast tier served
    /// whole (plain voxels seeing plain voxels; method.md, The sweep's two tiers); `None`
    /// when no gather ran here (the reference solver, a resumed solve with no bounce left).
    pub fn fast_tier_share(&self) -> Option<f64> {
        let [all, fast] = self.sweep_visits;
        (all > 0).then(|| fast as f64 / all as f64)
    }

    /// Shadow rays per side that gathered the small emitters' light; 0 when the
    /// directions carried all of it.
    pub fn shadow_rays(&self) -> u32 {
        self.shadow_rays
    }

    /// Per side, the part of the irradiance that shadow rays gathered straight from the
    /// small emitters (a renderer can recompute it exactly where its rays land); empty
    /// when the directions carried all the light.
    pub fn direct(&self) -> &[[f32; 3]] {
        &self.direct
    }

    /// Per side, the sun's direct irradiance as the sun's line partition gave it (part of
    /// [`external`](Self::external), at voxel resolution); empty without a sun.
    pub fn sun(&self) -> &[[f32; 3]] {
        &self.sun
    }

    /// Per bounce `k >= 1`, the change of each channel's total flux relative to it:
    /// `(F_k - F_(k-1)) / F_k`. B grows monotonically from B(0) = E (every term of the
    /// iteration is non-negative), so this is also the area-weighted L1 residual
    /// `|B_k - B_(k-1)| / |B_k|`.
    pub fn bounce_residuals(&self) -> Vec<[f64; 3]> {
        relative_changes(&self.bounce_flux)
    }
}

fn relative_changes(flux: &[[f64; 3]]) -> Vec<[f64; 3]> {
    flux.windows(2)
        .map(|w| {
            [0, 1, 2].map(|c| {
                if w[1][c] > 0.0 {
                    (w[1][c] - w[0][c]) / w[1][c]
                } else {
                    0.0
                }
            })
        })
        .collect()
}

/// Where the power of a solution goes, per channel.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct PowerBalance {
    /// Sum of area x E.
    pub emitted: [f64; 3],
    /// Sum of area x the irradiance from the sky and sun: power entering from outside.
    pub received: [f64; 3],
    /// Sum of area x (1 - rho) x H, black backs of one-sided surfaces included.
    pub absorbed: [f64; 3],
    /// Sum of area x B x escape fraction: power leaving the scene.
    pub escaped: [f64; 3],
}

impl Solution {
    /// The power balance of this solution on `scene`.
    pub fn power_balance(&self, scene: &VoxelScene) -> PowerBalance {
        let mut pb = PowerBalance {
            emitted: [0.0; 3],
            received: [0.0; 3],
            absorbed: [0.0; 3],
            escaped: [0.0; 3],
        };
        let areas = effective_areas(scene);
        for (i, v) in scene.voxels().iter().enumerate() {
            for s in 0..2 {
                let k = 2 * i + s;
                let a = areas[k] as f64;
                if let Some(h) = self.external.get(k) {
                    for (r, h) in pb.received.iter_mut().zip(h) {
                        *r += a * *h as f64;
                    }
                }
                let Some(m) = scene
                    .side_material(i, s)
                    .filter(|_| s == 0 || v.two_sided())
                else {
                    // A black back face absorbs everything it receives.
                    for c in 0..3 {
                        pb.absorbed[c] += a * self.irradiance[k][c] as f64;
                    }
                    continue;
                };
                for c in 0..3 {
                    pb.emitted[c] += a * m.emission[c] as f64;
                    pb.absorbed[c] +=
                        a * (1.0 - m.reflectance[c] as f64) * self.irradiance[k][c] as f64;
                    pb.escaped[c] += a * self.radiosity[k][c] as f64 * self.escape[k] as f64;
                }
            }
        }
        pb
    }
}
