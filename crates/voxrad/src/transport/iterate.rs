//! The Jacobi iterations: one pass over the directions a bounce, from B(0) = E or from a
//! saved state, until the bounce count or the tolerance stops them.

use crate::base::error::Result;
use crate::transport::balance::{Pass, balance};
use crate::transport::direct_light::uses_direct;
use crate::transport::groups::GroupSolution;
use crate::transport::hooks::SolveHooks;
use crate::transport::options::SolveOptions;
use crate::transport::prepared::{Prepared, flux, group_flux};
use crate::transport::solution::{Remainder, Solution};
use crate::transport::state::{Balance, SolverState};
use crate::transport::sums::Mode;

/// Balance, then run `bounces` Jacobi iterations with `pass`, from `hooks.resume` if given
/// (already checked against the scene's size), calling `hooks.on_state` after each step.
pub(crate) fn iterate(
    prep: &Prepared,
    options: &SolveOptions,
    directions: usize,
    pass: &mut Pass,
    hooks: SolveHooks,
) -> Result<Solution> {
    let mut on_state = hooks.on_state;
    let mut report = |state: &SolverState| match on_state.as_mut() {
        Some(f) => f(state),
        None => Ok(()),
    };
    let mut state = match hooks.resume {
        Some(state) => state,
        None => first_state(prep, options, pass, &mut report)?,
    };
    // Without balancing the scales cost no pass: recomputed, never saved.
    let plain = match state.balance {
        Some(_) => Balance {
            row: Vec::new(),
            col: Vec::new(),
        },
        None => {
            let scales = balance(prep, pass, false)?;
            Balance {
                row: scales.row,
                col: scales.col,
            }
        }
    };
    // The irradiance before the last bounce, kept only to extrapolate the remainder.
    let mut previous: Vec<[f32; 3]> = Vec::new();
    while state.bounces < options.bounces {
        let scales = state.balance.as_ref().unwrap_or(&plain);
        let sums = pass(Mode::Gather(&sent(prep, &state)))?;
        previous = if options.remainder {
            std::mem::take(&mut state.irradiance)
        } else {
            Vec::new()
        };
        state.irradiance = Vec::new();
        state.irradiance = prep.update(sums.acc, &sums.sky, &scales.row, &mut state.radiosity);
        state.sky = sums.sky;
        state.bounce_flux.push(flux(&prep.area, &state.radiosity));
        if prep.groups > 1 {
            let f = group_flux(&prep.area, &state.radiosity, prep.groups);
            state.group_flux.extend(f);
        }
        // Every gather measures the escape too; it is the same each bounce.
        state.escape_weight = sums.escape;
        state.bounces += 1;
        report(&state)?;
        if options
            .tolerance
            .is_some_and(|t| settled(&state.bounce_flux, t))
        {
            break;
        }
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
    let row = &state.balance.as_ref().unwrap_or(&plain).row;
    let escape = state
        .escape_weight
        .iter()
        .zip(row)
        .map(|(e, r)| e * r)
        .collect();
    let external = external(prep, &state.sky, row);
    Ok(Solution {
        radiosity: state.radiosity,
        irradiance: state.irradiance,
        external,
        escape,
        bounce_flux: state.bounce_flux,
        directions,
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
    })
}

/// The state before the first bounce: B(0) = E, with `conserve` balanced (seven passes,
/// worth a checkpoint: `report` is called).
fn first_state(
    prep: &Prepared,
    options: &SolveOptions,
    pass: &mut Pass,
    report: &mut dyn FnMut(&SolverState) -> Result<()>,
) -> Result<SolverState> {
    let mut state = SolverState::start(prep);
    if options.conserve && options.bounces > 0 {
        let scales = balance(prep, pass, true)?;
        state.escape_weight = scales.escape_weight.unwrap_or(state.escape_weight);
        state.balance = Some(Balance {
            row: scales.row,
            col: scales.col,
        });
        report(&state)?;
    }
    Ok(state)
}

/// What the senders send this bounce: B, less E when the direct light is computed
/// exactly (the lines then carry only reflected light), times the senders' scales when
/// balanced. B itself, with no copy, when neither applies.
fn sent<'a>(prep: &Prepared, state: &'a SolverState) -> std::borrow::Cow<'a, [[f32; 3]]> {
    if state.balance.is_none() && prep.direct.is_empty() {
        return std::borrow::Cow::Borrowed(&state.radiosity);
    }
    let exact = !prep.direct.is_empty();
    let g = prep.groups;
    std::borrow::Cow::Owned(
        state
            .radiosity
            .iter()
            .enumerate()
            .map(|(kg, b)| {
                let k = kg / g;
                let e = if exact {
                    prep.emission_of(k, kg % g)
                } else {
                    [0.0; 3]
                };
                let c = state.balance.as_ref().map_or(1.0, |s| s.col[k]);
                [0, 1, 2].map(|i| (b[i] - e[i]) * c)
            })
            .collect(),
    )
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
fn external(prep: &Prepared, sky: &[[f32; 3]], row: &[f32]) -> Vec<[f32; 3]> {
    if sky.is_empty() && prep.sun.is_empty() {
        return Vec::new();
    }
    let g = prep.groups;
    (0..prep.area.len() * g)
        .map(|kg| {
            let (k, group) = (kg / g, kg % g);
            let s = match sky.get(k) {
                Some(s) if group == prep.sky_group => s.map(|x| x * row[k]),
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
        let (k, r) = (kg, prep.surfaces[prep.surface[kg / g] as usize].1);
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
