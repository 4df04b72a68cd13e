//! Receiver and sender scales: every receiver's hemisphere complete, and with
//! `conserve` every sender's light landing on exactly its area's worth of receivers.

use crate::base::error::Result;
use crate::transport::prepared::Prepared;
use crate::transport::sums::{Mode, PassSums};

/// Sweeps of one pass over every direction, as the solvers provide them.
pub(crate) type Pass<'a> = dyn FnMut(Mode) -> Result<PassSums> + 'a;

/// Passes over the directions that the balancing of [`balance`] takes with `conserve`:
/// sender scales four times, receiver scales three times in between.
pub(crate) const BALANCE_PASSES: u64 = 7;

/// Receiver and sender scales of the transport.
///
/// Every receiver's weights are normalised to sum to one over its hemisphere (`row`,
/// `1 / S(n)`: the furnace is exact). But what a surface sends is not what the others
/// gather from it: the discrete transport is not reciprocal voxel by voxel, and a closed
/// room with a small light absorbs a few percent more than it emits. With `conserve`,
/// senders are scaled too (`col`), alternating with the receivers as in Sinkhorn's
/// balancing and ending on the senders: each sender's light then lands, in total, on
/// exactly its area's worth of receivers or escapes, so power is conserved exactly, and
/// receivers' hemispheres stay complete to about 1e-3 (a furnace stays within 0.07 %).
pub(crate) struct Scales {
    pub row: Vec<f32>,
    pub col: Vec<f32>,
    /// Per side, the weight of the directions through which nothing is seen, as the
    /// first scatter pass measured it.
    pub escape_weight: Vec<f32>,
    /// What the first balancing gather measured that the bounces' gathers would measure
    /// again, but a sweep measures once (see [`PassSums`]).
    pub gathered: Gathered,
}

/// What a sweep's first gather measures, per side: the weight of the directions through
/// which nothing is seen, and the sky's light (empty without a sky).
#[derive(Default)]
pub(crate) struct Gathered {
    pub escape: Vec<f32>,
    pub sky: Vec<[f32; 3]>,
}

/// The balanced scales of the transport (`conserve`): receivers normalised, senders
/// balanced against them by [`BALANCE_PASSES`] passes of `pass`. Unbalanced solves need
/// none: their receivers' scales are the hemisphere sums ([`Receivers::Voxels`]).
///
/// [`Receivers::Voxels`]: crate::transport::prepared::Receivers
pub(crate) fn balance(prep: &Prepared, pass: &mut Pass) -> Result<Scales> {
    let sides = prep.area.len();
    let mut row: Vec<f32> = (0..sides).map(|k| prep.inv_hemisphere[k / 2]).collect();
    let mut col = vec![1.0f32; sides];
    let mut escape_weight = vec![0.0f32; sides];
    // Measured by the first gather, and kept: later gathers of a sweep hand over none.
    let (mut dark, mut gathered) = (Vec::new(), Gathered::default());
    // Alternate sender and receiver scales, ending on the senders: conservation is then
    // exact and receivers' completeness off by a second-order amount.
    let rounds = BALANCE_PASSES.div_ceil(2);
    for round in 0..rounds {
        let weights: Vec<f32> = (0..sides).map(|k| prep.area[k] * row[k]).collect();
        let sums = pass(Mode::Scatter(&weights))?;
        if round == 0 {
            escape_weight = sums.escape;
        }
        for k in 0..sides {
            let sent = prep.area[k] * (1.0 - row[k] * escape_weight[k]);
            col[k] = if sums.col[k] > 0.0 {
                sent / sums.col[k]
            } else {
                1.0
            };
        }
        if round + 1 == rounds {
            break;
        }
        // A gather carries a colour a light group: the scales ride in the first.
        let g = prep.groups;
        let values: Vec<[f32; 3]> = (0..sides * g)
            .map(|kg| {
                if kg % g == 0 {
                    [col[kg / g]; 3]
                } else {
                    [0.0; 3]
                }
            })
            .collect();
        let sums = pass(Mode::Gather(&values))?;
        if !sums.dark.is_empty() {
            dark = sums.dark;
            gathered = Gathered {
                escape: sums.escape,
                sky: sums.sky,
            };
        }
        for k in 0..sides {
            let total = sums.acc[k * g][0] + dark[k] + escape_weight[k];
            row[k] = if total > 0.0 { 1.0 / total } else { 0.0 };
        }
    }
    Ok(Scales {
        row,
        col,
        escape_weight,
        gathered,
    })
}
