//! The Jacobi iterations: one pass over the directions a bounce, from B(0) = E or from a
//! saved state, until the bounce count or the tolerance stops them.

use crate::base::error::Result;
use crate::transport::balance::{Gathered, Pass, balance};
use crate::transport::direct_light::uses_direct;
use crate::transport::groups::GroupSolution;
use crate::transport::hooks::SolveHooks;
use crate::transport::options::SolveOptions;
use crate::transport::prepared::{Prepared, Receivers, flux, group_flux};
use crate::transport::solution::{Remainder, Solution};
use crate::transport::state::{Balance, SolverState};
use crate::transport::sums::{Mode, PassSums};

/// Which direction set a pass sweeps: the full one, or the coarser one of the light
/// reflected twice or more ([`SolveOptions::later_directions`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Sphere {
    Full,
    Later,
}

/// A pass over every direction of one set, as the solvers provide them.
pub(crate) type Passes<'a> = dyn FnMut(Sphere, Mode) -> Result<PassSums> + 'a;

/// The coarser set of the later bounces: how many directions it has, and `1 / S(n)` per
/// voxel over it (the receivers' scales, as [`Prepared::inv_hemisphere`] is for the full
/// set).
///
/// Jacobi's B(k) = E + rho G(B(k-1)) gathers all of B again each bounce, the emitted and
/// once reflected light too, whose shadows are sharp: a coarse G there would lose them.
/// So the later bounces take the increments instead, H(k) = H(k-1) + G'(B(k-1) - B(k-2))
/// with G' the coarse gather, from the third bounce on: the same series, with only light
/// reflected at least twice on the coarse sphere.
pub(crate) struct LaterSet {
    pub directions: usize,
    pub inv_hemisphere: Vec<f32>,
}

/// Balance, then run `bounces` Jacobi iterations with `passes`, from `hooks.resume` if
/// given (already checked against the scene's size), calling `hooks.on_state` after each
/// step. With `later`, the bounces after the second sweep its coarser set (see
/// [`LaterSet`]); the sky and escape weights, measured with the full set, stay.
pub(crate) fn iterate(
    prep: &Prepared,
    options: &SolveOptions,
    directions: usize,
    passes: &mut Passes,
    later: Option<LaterSet>,
    hooks: SolveHooks,
) -> Result<Solution> {
    let mut on_state = hooks.on_state;
    let mut report = |state: &SolverState| match on_state.as_mut() {
        Some(f) => f(state),
        None => Ok(()),
    };
    let resumed = hooks.resume.is_some();
    // What the balancing's first gather measured, which the first bounce's gather then
    // hands over no more (see `PassSums`).
    let (mut state, mut balanced) = match hooks.resume {
        Some(state) => (state, Gathered::default()),
        None => first_state(
            prep,
            options,
            &mut |mode| passes(Sphere::Full, mode),
            &mut report,
        )?,
    };
    // The later set's receivers' scales (the later set is never balanced).
    let later_row = Receivers::Voxels(later.as_ref().map_or(&[][..], |l| &l.inv_hemisphere));
    // The irradiance before the last bounce, kept only to extrapolate the remainder.
    let mut previous: Vec<[f32; 3]> = Vec::new();
    while state.bounces < options.bounces {
        let row = receivers(prep, state.balance.as_ref());
        // With a later set, the first two gathers (of the emitted and of the once
        // reflected light) sweep the full one; each bounce after them carries only the
        // change the last one made, light reflected twice or more (see `LaterSet`).
        let coarse = later.is_some() && state.bounces >= 2;
        let empty = empty_gather(prep, options, &state);
        // The irradiance before this bounce, kept to extrapolate the remainder and for
        // the change a later set carries; else freed before the pass, whose gathered
        // light becomes the new one.
        let last = if options.remainder || later.is_some() {
            std::mem::take(&mut state.irradiance)
        } else {
            state.irradiance = Vec::new();
            Vec::new()
        };
        // The H of two bounces ago, which this bounce's end replaces: not held through
        // its pass.
        drop(std::mem::take(&mut previous));
        let sums = if empty {
            // It would gather B(0) - E = 0 and measure only the escape weights, which the
            // next bounce's pass measures as well: no pass, sums of zeros.
            PassSums {
                acc: vec![[0.0; 3]; prep.area.len() * prep.groups],
                col: Vec::new(),
                escape: std::mem::take(&mut state.escape_weight),
                dark: Vec::new(),
                sky: Vec::new(),
            }
        } else if coarse {
            if state.step.is_empty() {
                return Err(crate::Error::input(format!(
                    "solver state: after bounce {} of a solve with later directions, \
                     the last bounce's change is missing",
                    state.bounces
                )));
            }
            passes(Sphere::Later, Mode::Gather(&prep.reflected(&state.step)))?
        } else {
            // B becomes what the senders send; the update below makes B anew from H.
            to_sent(prep, state.balance.as_ref(), &mut state.radiosity);
            passes(Sphere::Full, Mode::Gather(&state.radiosity))?
        };
        if coarse {
            let (mut h, kept) = if options.remainder {
                (last.clone(), last)
            } else {
                (last, Vec::new())
            };
            state.step = prep.step(sums.acc, later_row, &mut h, &mut state.radiosity);
            state.irradiance = h;
            previous = kept;
        } else {
            // A sweep's first gather measures the sky and the escape, which do not change
            // between bounces; its later gathers hand over none (see `PassSums`).
            let measured = match sums.escape.is_empty() {
                true => std::mem::take(&mut balanced),
                false => Gathered {
                    escape: sums.escape,
                    sky: sums.sky,
                },
            };
            if !measured.sky.is_empty() {
                state.sky = measured.sky;
            }
            if !measured.escape.is_empty() {
                state.escape_weight = measured.escape;
            }
            state.irradiance = prep.update(sums.acc, &state.sky, row, &mut state.radiosity);
            if later.is_some() && state.bounces == 1 {
                // The second bounce's change, which the first on the later set carries.
                state.step = state
                    .irradiance
                    .iter()
                    .zip(&last)
                    .map(|(h, l)| [h[0] - l[0], h[1] - l[1], h[2] - l[2]])
                    .collect();
            }
            previous = if options.remainder { last } else { Vec::new() };
        }
        state.bounce_flux.push(flux(&prep.area, &state.radiosity));
        if prep.groups > 1 {
            let f = group_flux(&prep.area, &state.radiosity, prep.groups);
            state.group_flux.extend(f);
        }
        state.bounces += 1;
        report(&state)?;
        // Not on a bounce that measured nothing: the next one's pass measures the escape.
        if !empty
            && options
                .tolerance
                .is_some_and(|t| settled(&state.bounce_flux, t))
        {
            break;
        }
    }
    if resumed && state.bounces == 1 && options.bounces == 1 && unmeasured(prep, &state) {
        // A state saved after a skipped first gather, with no bounce left to measure the
        // escape weights: one pass measures them (its gather is not used, nor B changed).
        let sums = passes(Sphere::Full, Mode::Gather(&state.radiosity))?;
        state.escape_weight = sums.escape;
    }
    let remainder = if options.remainder
        && state.bounces >= 2
        && previous.len() == prep.area.len() * prep.groups
    {
        Some(extrapolate(prep, &previous, &mut state))
    } else {
        None
    };
    // With light groups, what `Solution::with_groups` needs beside the arrays.
    let groups = (prep.groups > 1).then(|| GroupSolution {
        remainder_flux: match &remainder {
            Some(r) => group_remainder(&state.group_flux, prep.groups, r),
            None => Vec::new(),
        },
        flux: std::mem::take(&mut state.group_flux),
        ..GroupSolution::default()
    });
    let row = receivers(prep, state.balance.as_ref());
    let escape = (state.escape_weight.iter().enumerate())
        .map(|(k, e)| e * row.at(k))
        .collect();
    let external = external(prep, &state.sky, row);
    Ok(Solution {
        radiosity: state.radiosity,
        irradiance: state.irradiance,
        external,
        escape,
        bounce_flux: state.bounce_flux,
        directions,
        later_directions: later.as_ref().map_or(0, |l| l.directions),
        bounces: state.bounces,
        remainder,
        // Not `prep.direct`: a resumed solve with no bounce left does not compute it.
        shadow_rays: if uses_direct(prep, options) {
            options.shadow_rays
        } else {
            0
        },
        // The solver hands it over: `iterate` only borrows it.
        direct: Vec::new(),
        sun: Vec::new(),
        groups,
        // The solver counts them: `iterate` does not see its sweeps.
        sweep_visits: [0; 2],
    })
}

/// The state before the first bounce: B(0) = E, with `conserve` balanced (seven passes,
/// worth a checkpoint: `report` is called), and what the balancing's first gather
/// measured.
fn first_state(
    prep: &Prepared,
    options: &SolveOptions,
    pass: &mut Pass,
    report: &mut dyn FnMut(&SolverState) -> Result<()>,
) -> Result<(SolverState, Gathered)> {
    let mut state = SolverState::start(prep);
    let mut gathered = Gathered::default();
    if options.conserve && options.bounces > 0 {
        let scales = balance(prep, pass)?;
        gathered = scales.gathered;
        state.escape_weight = scales.escape_weight;
        state.balance = Some(Balance {
            row: scales.row,
            col: scales.col,
        });
        report(&state)?;
    }
    Ok((state, gathered))
}

/// The receivers' scales: `balance`d, or the hemisphere sums (unbalanced solves keep no
/// copy of them, and save none in their state).
fn receivers<'a>(prep: &'a Prepared, balance: Option<&'a Balance>) -> Receivers<'a> {
    match balance {
        Some(b) => Receivers::Sides(&b.row),
        None => Receivers::Voxels(&prep.inv_hemisphere),
    }
}

/// Whether this bounce's gather would carry nothing: the first bounce of the direct scheme
/// (the lines carry B - E, and B(0) = E), unbalanced, with no sky to measure, and with
/// another bounce to come, whose pass measures the escape weights.
pub(crate) fn empty_gather(prep: &Prepared, options: &SolveOptions, state: &SolverState) -> bool {
    skips_first_gather(
        !prep.direct.is_empty(),
        state.balance.is_some(),
        prep.sky.is_some(),
        options.bounces,
        state.bounces,
    )
}

/// [`empty_gather`] from what a solve knows before it starts: whether the lines carry
/// B - E (`direct`), the transport is `balanced`, there is a `sky`, how many `bounces`
/// are asked and how many are `done`. The solve counts its work with it.
pub(crate) fn skips_first_gather(
    direct: bool,
    balanced: bool,
    sky: bool,
    bounces: u32,
    done: u32,
) -> bool {
    done == 0 && bounces >= 2 && direct && !balanced && !sky
}

/// Whether `state`'s escape weights may be unmeasured: all zero after the direct scheme's
/// skipped first gather ([`empty_gather`]).
fn unmeasured(prep: &Prepared, state: &SolverState) -> bool {
    !prep.direct.is_empty()
        && state.balance.is_none()
        && prep.sky.is_none()
        && state.escape_weight.iter().all(|&e| e == 0.0)
}

/// Turn B in `radiosity` into what the senders send this bounce: B, less E when the
/// direct light is computed exactly (the lines then carry only reflected light), times
/// the senders' scales when `balance`d. In place, with no copy of B: the bounce's update
/// makes B anew from H (an interrupted bounce's state is not kept).
fn to_sent(prep: &Prepared, balance: Option<&Balance>, radiosity: &mut [[f32; 3]]) {
    if balance.is_none() && prep.direct.is_empty() {
        return;
    }
    let exact = !prep.direct.is_empty();
    let g = prep.groups;
    for (kg, b) in radiosity.iter_mut().enumerate() {
        let k = kg / g;
        let e = if exact {
            prep.emission_of(k, kg % g)
        } else {
            [0.0; 3]
        };
        let c = balance.map_or(1.0, |s| s.col[k]);
        *b = [0, 1, 2].map(|i| (b[i] - e[i]) * c);
    }
}

/// Whether the last bounce changed the total flux (summed over channels) by at most
/// `tolerance` of it.
fn settled(flux: &[[f64; 3]], tolerance: f64) -> bool {
    let (now, before) = (flux[flux.len() - 1], flux[flux.len() - 2]);
    let total: f64 = now.iter().sum();
    let change: f64 = (0..3).map(|c| (now[c] - before[c]).abs()).sum();
    total <= 0.0 || change <= tolerance * total
}

/// Per side, the irradiance from outside the scene: the sky's, scaled as the receivers
/// are (`row`), and the sun's. Empty without either.
fn external(prep: &Prepared, sky: &[[f32; 3]], row: Receivers) -> Vec<[f32; 3]> {
    if sky.is_empty() && prep.sun.is_empty() {
        return Vec::new();
    }
    let g = prep.groups;
    (0..prep.area.len() * g)
        .map(|kg| {
            let (k, group) = (kg / g, kg % g);
            let s = match sky.get(k) {
                Some(s) if group == prep.sky_group => s.map(|x| x * row.at(k)),
                _ => [0.0; 3],
            };
            let sun = match prep.sun.get(k) {
                Some(s) if group == prep.sun_group => *s,
                _ => [0.0; 3],
            };
            [0, 1, 2].map(|c| s[c] + sun[c])
        })
        .collect()
}

/// Per light group, the flux the remainder `r` added: each group's last increment of
/// `group_flux` (`groups` a bounce) times the factor of `r`'s ratio.
fn group_remainder(group_flux: &[[f64; 3]], groups: usize, r: &Remainder) -> Vec<[f64; 3]> {
    let n = group_flux.len() / groups;
    let factor = r.ratio.map(|q| q / (1.0 - q));
    (0..groups)
        .map(|g| {
            let (last, before) = (
                group_flux[(n - 1) * groups + g],
                group_flux[(n - 2) * groups + g],
            );
            [0, 1, 2].map(|c| (last[c] - before[c]) * factor[c])
        })
        .collect()
}

/// Adds the geometric tail of the series to `state` (see [`Solution::remainder`]).
fn extrapolate(prep: &Prepared, previous: &[[f32; 3]], state: &mut SolverState) -> Remainder {
    let flux = &state.bounce_flux;
    let n = flux.len();
    let (last, before) = (
        [0, 1, 2].map(|c| flux[n - 1][c] - flux[n - 2][c]),
        [0, 1, 2].map(|c| flux[n - 2][c] - flux[n - 3][c]),
    );
    // A ratio outside [0, 1) means no geometric decay to extrapolate; 0.99 caps the tail at
    // 99 more increments.
    let ratio = [0, 1, 2].map(|c| {
        if before[c] > 0.0 && last[c] >= 0.0 {
            (last[c] / before[c]).clamp(0.0, 0.99)
        } else {
            0.0
        }
    });
    let factor = ratio.map(|q| q / (1.0 - q));
    let g = prep.groups;
    for (kg, (h, p)) in state.irradiance.iter_mut().zip(previous).enumerate() {
        let (k, r) = (kg, prep.surfaces[prep.surface(kg / g) as usize].1);
        let e = prep.emission_of(kg / g, kg % g);
        for c in 0..3 {
            h[c] += ((h[c] - p[c]) as f64 * factor[c]) as f32;
            state.radiosity[k][c] = e[c] + r[c] * h[c];
        }
    }
    Remainder {
        ratio,
        flux: [0, 1, 2].map(|c| last[c] * factor[c]),
    }
}
