//! What a solve is asked to do: directions, bounces, how light travels, when to stop.

use crate::base::error::{Error, Result};
use crate::base::limits::{MAX_BOUNCES, MAX_DIRECTIONS, MAX_SHADOW_RAYS};
use crate::geom::directions::DirectionSet;
use crate::scene::Settings;

/// Shadow rays per receiving side when none are asked for (`--shadow-rays`).
pub const DEFAULT_SHADOW_RAYS: u32 = 64;

/// Solver parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SolveOptions {
    /// At least this many directions of the discrete sphere.
    pub directions: u32,
    /// Jacobi iterations; B(0) = E.
    pub bounces: u32,
    /// Balance senders against receivers (seven passes of Sinkhorn balancing) so that power is conserved
    /// exactly; otherwise only receivers are normalised, which keeps a furnace exact.
    pub conserve: bool,
    /// Stop before `bounces` once a bounce changes the total flux (summed over channels)
    /// by less than this fraction of it.
    pub tolerance: Option<f64>,
    /// Add to the last bounce an estimate of the bounces not computed (see
    /// [`Solution::remainder`](crate::transport::solution::Solution::remainder)).
    pub remainder: bool,
    /// How the directions carry the light (`--directions-scheme`).
    pub scheme: Scheme,
    /// With [`Scheme::Direct`]: shadow rays per receiving side (`--shadow-rays`).
    pub shadow_rays: u32,
    /// Keep the light of each of the scene's light groups apart (`--light-groups`, see
    /// [`LightGroups`](crate::scene::LightGroups)): every visit carries a colour a group,
    /// and the solution holds each group's radiosity, to be scaled without a new solve.
    pub light_groups: bool,
    /// For ambient occlusion (`--ao-distance`): surfaces farther than this along a line
    /// (scene units) count as open, in the first gather only (the one that measures what
    /// each side sees). `None`: every surface occludes.
    pub ao_reach: Option<f64>,
    /// The light reflected twice or more goes along a coarser sphere of at least this
    /// many directions (`--later-directions`): it is smooth, so a few hundred directions
    /// carry it about as well as thousands, at a fraction of the visits. The first two
    /// bounces (the emitted and the once reflected light) keep the full sphere, whose
    /// passes also measure the sky and the escape; each bounce after them carries only the
    /// change the last one made (B(k) - B(k-1), light reflected at least twice) along
    /// the coarse one, added to the irradiance. `None`: every bounce uses `directions`.
    /// Fewer than `directions`, and not with `conserve`, whose balancing scales belong to
    /// one set.
    pub later_directions: Option<u32>,
}

/// How light is carried between surfaces.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Scheme {
    /// The seed's method: the one direction set carries all light, emitted and reflected.
    /// A small light is then seen through few directions and streaks (ray effects).
    Plain,
    /// Light from small emitters is gathered exactly, by shadow rays towards them (a first-collision source, as
    /// discrete-ordinates codes compute it); the direction set carries only reflected light, which is smooth.
    /// Scenes whose emitters are large (a furnace) are solved as with `Plain`.
    #[default]
    Direct,
}

impl SolveOptions {
    /// The seed's plain method: `directions`, `bounces`, receivers normalised, all light
    /// through the lines ([`Scheme::Plain`]).
    pub fn new(directions: u32, bounces: u32) -> SolveOptions {
        SolveOptions {
            directions,
            bounces,
            conserve: false,
            tolerance: None,
            remainder: false,
            scheme: Scheme::Plain,
            shadow_rays: DEFAULT_SHADOW_RAYS,
            light_groups: false,
            ao_reach: None,
            later_directions: None,
        }
    }

    /// The coarser direction set of the light reflected twice or more, when
    /// [`later_directions`](Self::later_directions) asks for a smaller sphere than
    /// `directions` gives (`None` when it gives the same one).
    pub(crate) fn later_set(&self) -> Option<DirectionSet> {
        let later = DirectionSet::with_at_least(self.later_directions?);
        (later.len() < DirectionSet::with_at_least(self.directions).len()).then_some(later)
    }
}

impl From<&Settings> for SolveOptions {
    /// A scene's `[solver]` settings (directions, bounces, `conserve`), solved as
    /// `voxrad solve` does by default: [`Scheme::Direct`] with [`DEFAULT_SHADOW_RAYS`],
    /// no tolerance, no remainder.
    fn from(settings: &Settings) -> SolveOptions {
        SolveOptions {
            directions: settings.directions,
            bounces: settings.bounces,
            conserve: settings.conserve,
            tolerance: None,
            remainder: false,
            scheme: Scheme::Direct,
            shadow_rays: DEFAULT_SHADOW_RAYS,
            light_groups: false,
            ao_reach: None,
            later_directions: settings.later_directions,
        }
    }
}

/// Validate direction, bounce and shadow-ray counts.
pub(crate) fn check_options(options: &SolveOptions) -> Result<()> {
    if options
        .ao_reach
        .is_some_and(|d| !(d.is_finite() && d > 0.0))
    {
        return Err(Error::input(format!(
            "--ao-distance: must be a positive distance, got {}",
            options.ao_reach.unwrap_or_default()
        )));
    }
    if options.scheme == Scheme::Direct
        && (options.shadow_rays == 0 || options.shadow_rays > MAX_SHADOW_RAYS)
    {
        return Err(Error::input(format!(
            "shadow rays: must be in 1..={}, got {}",
            MAX_SHADOW_RAYS, options.shadow_rays
        )));
    }
    if options.directions == 0 || options.directions > MAX_DIRECTIONS {
        return Err(Error::input(format!(
            "directions: must be in 1..={MAX_DIRECTIONS}, got {}",
            options.directions
        )));
    }
    if let Some(later) = options.later_directions {
        if later == 0 || later >= options.directions {
            return Err(Error::input(format!(
                "later directions: must be fewer than the directions ({}), got {later}",
                options.directions
            )));
        }
        if options.conserve {
            return Err(Error::input(
                "later directions: do not combine with conserve, whose balancing scales \
                 belong to one direction set",
            ));
        }
    }
    if options.bounces > MAX_BOUNCES {
        return Err(Error::input(format!(
            "bounces: must be at most {}, got {}",
            MAX_BOUNCES, options.bounces
        )));
    }
    Ok(())
}
