//! Exact direct light from small emitters, by shadow rays.
//!
//! A fixed direction set sees a small light through the few directions that happen to hit
//! it, and which ones changes abruptly from voxel to voxel: the light is streaked (ray
//! effects). When the emitting sides are few, their light is instead gathered straight
//! from them, as discrete-ordinates codes compute a first-collision source. Every side
//! sums the emitters' light with [`DEFAULT_SAMPLES`] shadow rays, stratified over the
//! emitters' power in space-filling (Morton) order and jittered per side, so what error
//! is left is fine noise rather than streaks. The lines then carry only reflected light,
//! `B - E` (see [`crate::solver::iterate`]).
//!
//! Each emitting side is a small patch of area `A` seen at distance `r`; its form factor
//! is the point-to-disc one, `A cos cos' / (pi r^2 + A)`, exact on axis and finite when
//! `r -> 0`.
//!
//! Visibility keeps the lines' rules: a ray passes through voxels of the receiver's and of
//! the emitter's own plane, and stops at any other voxel it enters. A ray visits every cell
//! it crosses (a 6-connected path), so a surface that stops 26-connected discrete lines
//! stops rays too: no leak.
//!
//! Cost: O(N x samples x ray length) once per solve, independent of the bounces; memory, one
//! bit per grid cell and the emitters.

use glam::Vec3;
use rayon::prelude::*;

use crate::solver::{NONE, Prepared};

/// Shadow rays per receiving side.
pub const DEFAULT_SAMPLES: u32 = 64;

/// The most shadow rays per side a solve accepts.
pub const MAX_SAMPLES: u32 = 65_536;

/// The emitters count as small, and are sampled, when at most this fraction of the voxels
/// has an emitting side. Larger emitters (a glowing wall, a furnace) are seen through
/// enough directions for the lines to carry them smoothly, and sampling them would only
/// add noise.
pub const MAX_EMITTING_FRACTION: f64 = 0.05;

/// Cost of one side's shadow rays, in the progress units of a solve (one direction pair
/// swept over every voxel): a ray walks some hundred cells where a pair spends a few steps
/// a voxel.
pub(crate) fn work_units(samples: u32) -> u64 {
    samples.max(1) as u64 * 8
}

struct Emitter {
    voxel: u32,
    /// The side's surface point, grid units (voxel `p` spans `[p, p + 1]`).
    point: Vec3,
    normal: Vec3,
    emission: [f32; 3],
    area: f32,
}

/// The emitting sides of `prep`, when they are few enough to sample (see
/// [`MAX_EMITTING_FRACTION`]); `None` otherwise or when nothing emits.
fn small_emitters(prep: &Prepared) -> Option<Vec<Emitter>> {
    let n = prep.pos.len();
    let mut emitters = Vec::new();
    let mut voxels = 0usize;
    for i in 0..n {
        let mut any = false;
        for s in 0..2 {
            let k = 2 * i + s;
            let e = prep.surfaces[prep.surface[k] as usize].0;
            if prep.area[k] > 0.0 && e.iter().any(|&c| c > 0.0) {
                any = true;
                let normal = side_normal(prep, k);
                emitters.push(Emitter {
                    voxel: i as u32,
                    point: surface_point(prep, k),
                    normal,
                    emission: e,
                    area: prep.area[k],
                });
            }
        }
        voxels += any as usize;
    }
    if emitters.is_empty() || voxels as f64 > MAX_EMITTING_FRACTION * n as f64 {
        return None;
    }
    emitters.sort_by_key(|e| morton(e.point));
    Some(emitters)
}

/// Whether [`direct_irradiance`] would gather `prep`'s emitters by shadow rays.
pub(crate) fn has_small_emitters(prep: &Prepared) -> bool {
    small_emitters(prep).is_some()
}

fn side_normal(prep: &Prepared, k: usize) -> Vec3 {
    if k.is_multiple_of(2) {
        prep.normal[k / 2]
    } else {
        -prep.normal[k / 2]
    }
}

/// The voxel centre moved onto the side's plane, grid units.
fn surface_point(prep: &Prepared, k: usize) -> Vec3 {
    let p = prep.pos[k / 2];
    Vec3::new(p[0] as f32, p[1] as f32, p[2] as f32) + 0.5
        - side_normal(prep, k) * prep.side_height[k]
}

/// Interleaved bits of the cell coordinates: emitters near in this order are near in space,
/// so each stratum of the power is a compact patch.
fn morton(p: Vec3) -> u64 {
    let spread = |v: u32| {
        let mut x = v as u64 & 0x1f_ffff;
        x = (x | x << 32) & 0x1f00000000ffff;
        x = (x | x << 16) & 0x1f0000ff0000ff;
        x = (x | x << 8) & 0x100f00f00f00f00f;
        x = (x | x << 4) & 0x10c30c30c30c30c3;
        (x | x << 2) & 0x1249249249249249
    };
    let c = p.floor().max(Vec3::ZERO).to_array().map(|c| c as u32);
    spread(c[0]) | spread(c[1]) << 1 | spread(c[2]) << 2
}

/// A uniform number in [0, 1) from `(side, sample)`: the same on every run and thread.
fn jitter(side: usize, sample: u32) -> f64 {
    let mut z = (side as u64)
        .wrapping_mul(0x9e37_79b9_7f4a_7c15)
        .wrapping_add(sample as u64)
        .wrapping_add(0x632b_e59b_d9b4_e019);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^= z >> 31;
    (z >> 11) as f64 / (1u64 << 53) as f64
}

/// Which grid cells hold a surface voxel: one bit a cell.
struct Occupancy {
    dims: [u32; 3],
    bits: Vec<u64>,
}

impl Occupancy {
    fn new(prep: &Prepared, dims: [u32; 3]) -> Occupancy {
        let cells = dims.iter().map(|&d| d as u64).product::<u64>();
        let mut o = Occupancy {
            dims,
            bits: vec![0; cells.div_ceil(64) as usize],
        };
        for p in &prep.pos {
            let c = o.index([p[0] as i64, p[1] as i64, p[2] as i64]);
            o.bits[c / 64] |= 1 << (c % 64);
        }
        o
    }

    /// The cell's index, x major like the voxels' order.
    fn index(&self, c: [i64; 3]) -> usize {
        ((c[0] as u64 * self.dims[1] as u64 + c[1] as u64) * self.dims[2] as u64 + c[2] as u64)
            as usize
    }

    fn inside(&self, c: [i64; 3]) -> bool {
        (0..3).all(|a| c[a] >= 0 && c[a] < self.dims[a] as i64)
    }

    fn occupied(&self, c: [i64; 3]) -> bool {
        let i = self.index(c);
        self.bits[i / 64] >> (i % 64) & 1 == 1
    }
}

/// Whether the segment from `a` (on receiver `from`) to `b` (on emitter voxel `to`) is
/// free, under the rules in the module documentation.
fn visible(
    prep: &Prepared,
    occ: &Occupancy,
    (a, from): (Vec3, usize),
    (b, to): (Vec3, usize),
) -> bool {
    let d = b - a;
    let mut cell = a.floor().to_array().map(|c| c as i64);
    let end = b.floor().to_array().map(|c| c as i64);
    let mut step = [0i64; 3];
    let mut t_max = [f32::INFINITY; 3];
    let mut t_delta = [f32::INFINITY; 3];
    for k in 0..3 {
        if d[k] > 0.0 {
            step[k] = 1;
            t_delta[k] = 1.0 / d[k];
            t_max[k] = (cell[k] as f32 + 1.0 - a[k]) / d[k];
        } else if d[k] < 0.0 {
            step[k] = -1;
            t_delta[k] = -1.0 / d[k];
            t_max[k] = (cell[k] as f32 - a[k]) / d[k];
        }
    }
    let (own, theirs) = (prep.plane[from], prep.plane[to]);
    // The start cell is the receiver's own (or its surface point's neighbour): skipped.
    loop {
        if cell == end {
            return true;
        }
        let k = if t_max[0] <= t_max[1] && t_max[0] <= t_max[2] {
            0
        } else if t_max[1] <= t_max[2] {
            1
        } else {
            2
        };
        if t_max[k] > 1.0 {
            return true; // past `b` (rounding kept it short of `end`'s cell)
        }
        cell[k] += step[k];
        t_max[k] += t_delta[k];
        if !occ.inside(cell) || !occ.occupied(cell) {
            continue;
        }
        let p = cell.map(|c| c as u32);
        let Ok(j) = prep.pos.binary_search(&p) else {
            continue;
        };
        if j == to {
            return true;
        }
        if j == from || prep.plane[j] == own || prep.plane[j] == theirs {
            continue;
        }
        return false;
    }
}

/// Per side, the irradiance from the scene's small emitters (see the module documentation),
/// grid of `dims` with voxels of `voxel_size`; `None` when the emitters are not small (or
/// there are none), and the lines are to carry all the light. `done(units)` reports progress
/// in the units of [`work_units`].
pub(crate) fn direct_irradiance(
    prep: &Prepared,
    dims: [u32; 3],
    voxel_size: f64,
    samples: u32,
    done: &(dyn Fn(u64) + Sync),
) -> Option<Vec<[f32; 3]>> {
    let emitters = small_emitters(prep)?;
    let occ = Occupancy::new(prep, dims);
    let weight = |e: &Emitter| e.area as f64 * e.emission.iter().map(|&c| c as f64).sum::<f64>();
    let mut cdf = Vec::with_capacity(emitters.len());
    let mut total = 0.0f64;
    for e in &emitters {
        total += weight(e);
        cdf.push(total);
    }
    let samples = samples.max(1);
    let h2 = (voxel_size * voxel_size) as f32;
    let n = prep.pos.len();
    let units = work_units(samples);
    let per_side: Vec<[[f32; 3]; 2]> = (0..n)
        .into_par_iter()
        .with_min_len(64)
        .map(|i| {
            let sides = [0, 1].map(|s| {
                let k = 2 * i + s;
                if prep.proxy[i] != NONE {
                    return [0.0; 3]; // a backing voxel takes its surface's light
                }
                let n_k = side_normal(prep, k);
                let a = surface_point(prep, k);
                let mut h = [0.0f64; 3];
                for j in 0..samples {
                    let u = (j as f64 + jitter(k, j)) / samples as f64 * total;
                    let e = &emitters[cdf.partition_point(|&c| c <= u).min(emitters.len() - 1)];
                    if e.voxel as usize == i {
                        continue;
                    }
                    let d = e.point - a;
                    let r2 = d.length_squared();
                    if r2 <= 0.0 {
                        continue;
                    }
                    let r = r2.sqrt();
                    let (cos_r, cos_e) = (n_k.dot(d) / r, -e.normal.dot(d) / r);
                    if cos_r <= 0.0 || cos_e <= 0.0 {
                        continue;
                    }
                    if !visible(prep, &occ, (a, i), (e.point, e.voxel as usize)) {
                        continue;
                    }
                    let form = e.area * cos_r * cos_e / (std::f32::consts::PI * r2 * h2 + e.area);
                    // One sample stands for total / weight(e) of this emitter's power.
                    let scale = form as f64 * total / (weight(e) * samples as f64);
                    for (h, e) in h.iter_mut().zip(e.emission) {
                        *h += e as f64 * scale;
                    }
                }
                h.map(|x| x as f32)
            });
            // This voxel's share of the work, rounded so that the shares add up exactly.
            let share = units * (i as u64 + 1) / n as u64 - units * i as u64 / n as u64;
            if share > 0 {
                done(share);
            }
            sides
        })
        .collect();
    Some(per_side.into_iter().flatten().collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn jitter_is_uniform_enough() {
        let n = 10_000;
        let mean = (0..n).map(|s| jitter(s, 3)).sum::<f64>() / n as f64;
        assert!((mean - 0.5).abs() < 0.01, "{mean}");
        assert!((0..n).all(|s| (0.0..1.0).contains(&jitter(s, 7))));
    }

    #[test]
    fn morton_keeps_neighbours_near() {
        let a = morton(Vec3::new(4.0, 4.0, 4.0));
        let b = morton(Vec3::new(5.0, 4.0, 4.0));
        let far = morton(Vec3::new(200.0, 4.0, 4.0));
        assert!(a.abs_diff(b) < a.abs_diff(far));
        assert_eq!(morton(Vec3::ZERO), 0);
        assert_eq!(morton(Vec3::new(1.0, 0.0, 0.0)), 1);
        assert_eq!(morton(Vec3::new(0.0, 1.0, 0.0)), 2);
        assert_eq!(morton(Vec3::new(0.0, 0.0, 1.0)), 4);
    }
}
