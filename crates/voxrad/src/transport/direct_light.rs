//! Exact direct light from small emitters, by shadow rays.
//!
//! A fixed direction set sees a small light through the few directions that happen to hit
//! it, and which ones changes abruptly from voxel to voxel: the light is streaked (ray
//! effects). When the emitting sides are few, their light is instead gathered straight
//! from them, as discrete-ordinates codes compute a first-collision source. Every side
//! sums the emitters' light with [`DEFAULT_SAMPLES`] shadow rays, stratified over the
//! emitters' power in space-filling (Morton) order and jittered per side, so what error
//! is left is fine noise rather than streaks. The lines then carry only reflected light,
//! `B - E` (see [`crate::transport::iterate::iterate`]).
//!
//! Each emitting side is a small patch of area `A` seen at distance `r`; its form factor
//! is the point-to-disc one, `A cos cos' / (pi r^2 + A)`, exact on axis and finite when
//! `r -> 0`.
//!
//! Visibility is exact where the scene is made of triangles: a ray is tested against them
//! (a [`Bvh`]), so shadows have their true extent rather than that of the conservative
//! voxels, which stand up to a voxel proud of every surface and widen every shadow. Where
//! the scene has voxel solids, the voxels are the geometry and the ray walks the grid with
//! the lines' rules: it passes through voxels of the receiver's and of the emitter's own
//! plane, and through the receiver's smooth surface while each voxel it meets neighbours
//! the last one passed with a normal turned by under 30 degrees, and stops at any other
//! voxel it enters. It visits every cell it crosses (a
//! 6-connected path), so a surface that stops 26-connected discrete lines stops rays too:
//! no leak.
//!
//! Cost: O(N x samples x ray length) once per solve, independent of the bounces; memory, one
//! bit per grid cell and the emitters.

use glam::Vec3;
use rayon::prelude::*;

use std::ops::Range;

use crate::base::error::Result;
use crate::geom::bvh::Bvh;
use crate::scene::LightGroups;
use crate::transport::options::{Scheme, SolveOptions};
use crate::transport::prepared::{NONE, Prepared};
use crate::transport::progress::Ticker;
use crate::voxels::model::VoxelScene;

/// Whether a solve with `options` gathers `prep`'s emitters by shadow rays.
pub(crate) fn uses_direct(prep: &Prepared, options: &SolveOptions) -> bool {
    options.bounces > 0 && options.scheme == Scheme::Direct && has_small_emitters(prep)
}

/// The most pieces emitting triangles are cut into, per emitting voxel side (and a few
/// thousand more): past it, rays aim at the voxels instead.
const PIECES_PER_SIDE: usize = 16;
const EXTRA_PIECES: usize = 4096;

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

/// An emitting patch: a voxel side, or a piece of an emitting triangle.
struct Emitter {
    /// The voxel, for a voxel side; `NONE` for a piece of triangle.
    voxel: u32,
    /// The side's surface point, or the piece's centroid, grid units (voxel `p` spans
    /// `[p, p + 1]`).
    point: Vec3,
    normal: Vec3,
    emission: [f32; 3],
    /// Scene units squared.
    area: f32,
    /// A piece of triangle, in grid units: rays aim at a random point of it.
    triangle: Option<[Vec3; 3]>,
    /// A piece of a two-sided triangle emits on both sides.
    two_sided: bool,
    /// The light group of its emission (0 with one group).
    group: u16,
}

/// The emitting sides of `prep`, when they are few enough to sample (see
/// [`MAX_EMITTING_FRACTION`]); `None` otherwise or when nothing emits.
fn small_emitters(prep: &Prepared) -> Option<Vec<Emitter>> {
    let n = prep.voxels.len();
    let mut emitters = Vec::new();
    let mut voxels = 0usize;
    for i in 0..n {
        let mut any = false;
        for s in 0..2 {
            let k = 2 * i + s;
            let e = prep.surfaces[prep.surface(k) as usize].0;
            if prep.area[k] > 0.0 && e.iter().any(|&c| c > 0.0) {
                any = true;
                let normal = side_normal(prep, k);
                emitters.push(Emitter {
                    voxel: i as u32,
                    point: surface_point(prep, k),
                    normal,
                    emission: e,
                    area: prep.area[k],
                    triangle: None,
                    two_sided: false,
                    group: prep.emission_group.get(k).copied().unwrap_or(0),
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

/// The scene's emitting triangles cut into pieces of at most half a voxel of area and four
/// voxels of length, in grid units, in Morton order: where the scene is made of
/// triangles, rays aim at the lamp itself rather than at its voxels, whose centres stand
/// up to half a voxel outside its outline (a deep penumbra sees only a sliver of the
/// lamp, and that half voxel was a quarter of its light at resolution 128). Cutting by
/// area and length keeps a long sliver to a number of pieces linear in its length. `None`
/// past `max_pieces` (many overlapping emitting triangles): the voxels then stand for them.
fn triangle_emitters(
    scene: &VoxelScene,
    max_pieces: usize,
    groups: Option<&LightGroups>,
) -> Option<Vec<Emitter>> {
    let grid = &scene.grid();
    let h2 = (grid.voxel_size * grid.voxel_size) as f32;
    let mut emitters = Vec::new();
    let mut pending = Vec::new();
    for t in scene.occluders() {
        let Some(m) = scene.materials().get(t.material as usize) else {
            continue;
        };
        if !m.emission.iter().any(|&c| c > 0.0) {
            continue;
        }
        let Some(normal) = t.cross().try_normalize() else {
            continue;
        };
        let group = groups.and_then(|g| g.of_material(t.material)).unwrap_or(0) as u16;
        pending.push((t.vertices.map(|v| grid.to_grid(v).as_vec3()), 0u32));
        while let Some((v, depth)) = pending.pop() {
            let edges = [(0, 1), (1, 2), (2, 0)].map(|(a, b)| (v[a] - v[b]).length_squared());
            let (longest, &l2) = edges
                .iter()
                .enumerate()
                .max_by(|a, b| a.1.total_cmp(b.1))
                .expect("three edges");
            let area = 0.5 * (v[1] - v[0]).cross(v[2] - v[0]).length();
            // Depth 40 halves a triangle 2^40 times: a guard against NaN, never reached.
            if (area > 0.5 || l2 > 16.0) && depth < 40 {
                let (a, b) = [(0, 1), (1, 2), (2, 0)][longest];
                let mid = (v[a] + v[b]) * 0.5;
                let mut first = v;
                first[b] = mid;
                let mut second = v;
                second[a] = mid;
                pending.push((first, depth + 1));
                pending.push((second, depth + 1));
                continue;
            }
            let area = area * h2;
            if area > 0.0 {
                if emitters.len() == max_pieces {
                    return None;
                }
                emitters.push(Emitter {
                    voxel: NONE,
                    point: (v[0] + v[1] + v[2]) / 3.0,
                    normal: normal.as_vec3(),
                    emission: m.emission,
                    area,
                    triangle: Some(v),
                    two_sided: t.two_sided,
                    group,
                });
            }
        }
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
        prep.normal(k / 2)
    } else {
        -prep.normal(k / 2)
    }
}

/// The voxel centre moved onto the side's plane, grid units.
fn surface_point(prep: &Prepared, k: usize) -> Vec3 {
    let p = prep.pos(k / 2);
    Vec3::new(p[0] as f32, p[1] as f32, p[2] as f32) + 0.5
        - side_normal(prep, k) * prep.side_height(k)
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
        for p in prep.voxels.iter().map(|v| v.pos) {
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
    let (own, theirs) = (prep.plane(from), prep.plane(to));
    // The last voxel passed: the ray goes on through the receiver's smooth surface while
    // each voxel it meets neighbours the one before and turns its normal by little, as a
    // line does (see `crate::voxels::smooth_surface::smooth_link`).
    let mut previous = from;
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
        let Ok(j) = prep.voxels.binary_search_by_key(&p, |v| v.pos) else {
            continue;
        };
        if j == to {
            return true;
        }
        if j == from || prep.plane(j) == own || prep.plane(j) == theirs {
            previous = j;
            continue;
        }
        let (a, b) = (prep.pos(previous), prep.pos(j));
        let neighbours = (0..3).all(|k| a[k].abs_diff(b[k]) <= 1);
        let alike = crate::voxels::smooth_surface::smooth_alike(
            (prep.smooth[previous], prep.normal(previous)),
            (prep.smooth[j], prep.normal(j)),
        );
        if neighbours && alike {
            previous = j;
            continue;
        }
        return false;
    }
}

/// What stops a shadow ray.
enum Blockers {
    /// The scene's triangles, in grid units.
    Triangles(Bvh),
    /// The voxels.
    Voxels(Occupancy),
}

impl Blockers {
    fn new(prep: &Prepared, scene: &VoxelScene) -> Blockers {
        if scene.occluders().is_empty() {
            return Blockers::Voxels(Occupancy::new(prep, scene.grid().dims));
        }
        Blockers::Triangles(Blockers::triangles(scene))
    }

    /// The hierarchy over the scene's triangles, in grid units.
    fn triangles(scene: &VoxelScene) -> Bvh {
        let grid = &scene.grid();
        let in_grid: Vec<_> = scene
            .occluders()
            .iter()
            .map(|t| crate::geom::triangle::Triangle {
                vertices: t.vertices.map(|v| grid.to_grid(v)),
                ..*t
            })
            .collect();
        Bvh::new(&in_grid)
    }

    /// Whether the segment from `a` on side `from` (of voxel `from / 2`, normal `n`) to
    /// `b` on emitter voxel `to` is free.
    fn free(
        &self,
        prep: &Prepared,
        (a, n, from): (Vec3, Vec3, usize),
        (b, to): (Vec3, usize),
    ) -> bool {
        match self {
            Blockers::Voxels(occ) => visible(prep, occ, (a, from / 2), (b, to)),
            Blockers::Triangles(bvh) => clear_of_triangles(bvh, (a, n), b),
        }
    }
}

/// Emitting patches and their power's running sum: what the shadow rays aim at.
struct Lights {
    emitters: Vec<Emitter>,
    cdf: Vec<f64>,
    total: f64,
    /// Whether samples are spread by area rather than by power.
    by_area: bool,
    /// Scene units squared per grid unit squared.
    h2: f32,
}

impl Lights {
    fn new(emitters: Vec<Emitter>, voxel_size: f64, by_area: bool) -> Lights {
        let mut cdf = Vec::with_capacity(emitters.len());
        let mut total = 0.0f64;
        for e in &emitters {
            total += Lights::weight(e, by_area);
            cdf.push(total);
        }
        Lights {
            emitters,
            cdf,
            total,
            by_area,
            h2: (voxel_size * voxel_size) as f32,
        }
    }

    /// How many of the samples emitter `e` draws, relatively: its power, or with
    /// `by_area` its area.
    fn weight(e: &Emitter, by_area: bool) -> f64 {
        if by_area {
            e.area as f64
        } else {
            e.area as f64 * e.emission.iter().map(|&c| c as f64).sum::<f64>()
        }
    }

    /// The irradiance at `a` (grid units) on a surface of normal `n`, from `samples` rays
    /// stratified over the power and jittered by `key`. Rays at the receiver's own voxel
    /// `own` are skipped; `free(point, emitter voxel)` tells whether the way from `a` to
    /// `point` is clear. Each sample's light is added to `h[group]` of its emitter's
    /// group (`h` holds one colour a group; one with a single group).
    fn gather(
        &self,
        (a, n): (Vec3, Vec3),
        (key, samples): (usize, u32),
        own: Option<u32>,
        h: &mut [[f64; 3]],
        free: impl Fn(Vec3, u32) -> bool,
    ) {
        let emitters = &self.emitters;
        for j in 0..samples {
            let u = (j as f64 + jitter(key, j)) / samples as f64 * self.total;
            let e = &emitters[self
                .cdf
                .partition_point(|&c| c <= u)
                .min(emitters.len() - 1)];
            if Some(e.voxel) == own {
                continue;
            }
            let point = match e.triangle {
                // A uniform point of the piece, folded into it from the square.
                Some([p0, p1, p2]) => {
                    let (mut u, mut v) = (
                        jitter(key, j ^ 0x4000_0000) as f32,
                        jitter(key, j ^ 0x8000_0000) as f32,
                    );
                    if u + v > 1.0 {
                        (u, v) = (1.0 - u, 1.0 - v);
                    }
                    p0 + (p1 - p0) * u + (p2 - p0) * v
                }
                None => e.point,
            };
            let d = point - a;
            let r2 = d.length_squared();
            if r2 <= 0.0 {
                continue;
            }
            let r = r2.sqrt();
            let mut cos_e = -e.normal.dot(d) / r;
            if e.two_sided {
                cos_e = cos_e.abs();
            }
            let cos_r = n.dot(d) / r;
            if cos_r <= 0.0 || cos_e <= 0.0 || !free(point, e.voxel) {
                continue;
            }
            let form = e.area * cos_r * cos_e / (std::f32::consts::PI * r2 * self.h2 + e.area);
            // One sample stands for total / weight(e) of this emitter's power.
            let scale =
                form as f64 * self.total / (Lights::weight(e, self.by_area) * samples as f64);
            let h = &mut h[if h.len() == 1 { 0 } else { e.group as usize }];
            for (h, e) in h.iter_mut().zip(e.emission) {
                *h += e as f64 * scale;
            }
        }
    }
}

/// Whether the segment from `a` (on a surface of normal `n`) to `b` misses the triangles.
fn clear_of_triangles(bvh: &Bvh, (a, n): (Vec3, Vec3), b: Vec3) -> bool {
    // The receiving point is its voxel's centre moved onto the plane of the triangle that
    // owns the voxel; on a curved mesh that plane can dip under the neighbouring
    // triangles by a few hundredths of a voxel. A twentieth of a voxel out along the
    // normal the ray starts in front of them (half a voxel visibly lifted deep penumbras:
    // the eye rises over the occluder); it stops a hundredth of a voxel short of the
    // emitter's surface.
    let start = (a + n * 0.05).as_dvec3();
    let d = b.as_dvec3() - start;
    let margin = 0.01 / d.length();
    !bvh.occluded(start, d, 0.0, 1.0 - margin)
}

/// Exact direct light at any point of a scene made of triangles, for the renderer: the
/// same lights and estimator as the solve's shadow rays, at the point a camera ray hits
/// rather than at a voxel's surface point.
pub(crate) struct ExactDirect {
    lights: Lights,
    /// The scene's triangles in grid units.
    bvh: Bvh,
    grid: crate::geom::grid::Grid,
}

impl ExactDirect {
    /// For `scene` when its small emitters' light went by shadow rays against its
    /// triangles (`solution.direct` holds each side's share); `None` otherwise.
    pub(crate) fn new(
        scene: &VoxelScene,
        solution: &crate::transport::solution::Solution,
    ) -> Option<Self> {
        if scene.occluders().is_empty()
            || solution.direct.is_empty()
            || solution.direct.len() != solution.radiosity.len()
        {
            return None;
        }
        let emitting_sides = (0..scene.voxels().len())
            .flat_map(|i| [(i, 0), (i, 1)])
            .filter(|&(i, s)| {
                scene.voxels()[i].area[s] > 0.0
                    && scene
                        .side_material(i, s)
                        .is_some_and(|m| m.emission.iter().any(|&c| c > 0.0))
            })
            .count();
        let max_pieces = PIECES_PER_SIDE * emitting_sides + EXTRA_PIECES;
        let pieces = triangle_emitters(scene, max_pieces, None).filter(|p| !p.is_empty())?;
        Some(ExactDirect {
            lights: Lights::new(pieces, scene.grid().voxel_size, false),
            bvh: Blockers::triangles(scene),
            grid: *scene.grid(),
        })
    }

    /// The irradiance at `point` (scene units) of a surface facing `normal`, from
    /// `samples` rays jittered by `key`.
    pub(crate) fn irradiance(
        &self,
        (point, normal): (glam::DVec3, glam::DVec3),
        key: usize,
        samples: u32,
    ) -> [f32; 3] {
        let a = self.grid.to_grid(point).as_vec3();
        let n = normal.as_vec3();
        let mut h = [[0.0f64; 3]];
        self.lights
            .gather((a, n), (key, samples.max(1)), None, &mut h, |b, _| {
                clear_of_triangles(&self.bvh, (a, n), b)
            });
        h[0].map(|x| x as f32)
    }
}

/// Per side, the irradiance from the scene's small emitters (see the module documentation);
/// `None` when the emitters are not small (or there are none), and the lines are to carry
/// all the light. `done(units)` reports progress in the units of [`work_units`].
pub(crate) fn direct_irradiance(
    prep: &Prepared,
    scene: &VoxelScene,
    samples: u32,
    ticker: &Ticker,
    voxels: Range<usize>,
) -> Result<Option<Vec<[f32; 3]>>> {
    let Some(mut emitters) = small_emitters(prep) else {
        return Ok(None);
    };
    let blockers = Blockers::new(prep, scene);
    if matches!(blockers, Blockers::Triangles(_)) {
        let max_pieces = PIECES_PER_SIDE * emitters.len() + EXTRA_PIECES;
        let groups = prep.light_groups.as_ref();
        if let Some(pieces) = triangle_emitters(scene, max_pieces, groups).filter(|p| !p.is_empty())
        {
            emitters = pieces;
        }
    }
    // With several groups each sample's light goes to its emitter's group, so the
    // sampling must not depend on the emission: the groups then add up to the whole, and
    // each scales exactly.
    let by_area = prep.groups > 1;
    let lights = Lights::new(emitters, scene.grid().voxel_size, by_area);
    let samples = samples.max(1);
    let n = prep.voxels.len();
    let units = work_units(samples);
    if prep.groups > 1 {
        return grouped_irradiance(prep, &blockers, &lights, (samples, units), ticker, voxels)
            .map(Some);
    }
    let per_side: Vec<[[f32; 3]; 2]> = (0..n)
        .into_par_iter()
        .with_min_len(64)
        .map(|i| {
            if !voxels.contains(&i) {
                return Ok([[0.0; 3]; 2]); // another worker's
            }
            let sides = [0, 1].map(|s| {
                let k = 2 * i + s;
                if prep.proxy[i] != NONE {
                    return [0.0; 3]; // a backing voxel takes its surface's light
                }
                let n_k = side_normal(prep, k);
                let a = surface_point(prep, k);
                let free = |b: Vec3, to: u32| blockers.free(prep, (a, n_k, k), (b, to as usize));
                let mut h = [[0.0f64; 3]];
                lights.gather((a, n_k), (k, samples), Some(i as u32), &mut h, free);
                h[0].map(|x| x as f32)
            });
            // This voxel's share of the work, rounded so that the shares add up exactly.
            let share = units * (i as u64 + 1) / n as u64 - units * i as u64 / n as u64;
            ticker.tick(share)?;
            Ok(sides)
        })
        .collect::<Result<_>>()?;
    Ok(Some(per_side.into_iter().flatten().collect()))
}

/// [`direct_irradiance`] with several light groups: per side, one colour a group.
fn grouped_irradiance(
    prep: &Prepared,
    blockers: &Blockers,
    lights: &Lights,
    (samples, units): (u32, u64),
    ticker: &Ticker,
    voxels: Range<usize>,
) -> Result<Vec<[f32; 3]>> {
    let (n, g) = (prep.voxels.len(), prep.groups);
    let per_voxel: Vec<Vec<[f32; 3]>> = (0..n)
        .into_par_iter()
        .with_min_len(64)
        .map(|i| {
            let mut out = vec![[0.0f32; 3]; 2 * g];
            if !voxels.contains(&i) || prep.proxy[i] != NONE {
                return Ok(out); // another worker's, or a backing voxel's
            }
            let mut h = vec![[0.0f64; 3]; g];
            for s in 0..2 {
                let k = 2 * i + s;
                let n_k = side_normal(prep, k);
                let a = surface_point(prep, k);
                let free = |b: Vec3, to: u32| blockers.free(prep, (a, n_k, k), (b, to as usize));
                h.iter_mut().for_each(|x| *x = [0.0; 3]);
                lights.gather((a, n_k), (k, samples), Some(i as u32), &mut h, free);
                for (o, x) in out[s * g..(s + 1) * g].iter_mut().zip(&h) {
                    *o = x.map(|c| c as f32);
                }
            }
            let share = units * (i as u64 + 1) / n as u64 - units * i as u64 / n as u64;
            ticker.tick(share)?;
            Ok(out)
        })
        .collect::<Result<_>>()?;
    Ok(per_voxel.into_iter().flatten().collect())
}

/// The direct light of [`direct_irradiance`] for a solve with `options` (none when the
/// lines are to carry all the light), of the sides of `voxels` (zero elsewhere).
pub(crate) fn direct_light(
    prep: &Prepared,
    scene: &VoxelScene,
    options: &SolveOptions,
    ticker: &Ticker,
    voxels: Range<usize>,
) -> Result<Vec<[f32; 3]>> {
    let light = direct_irradiance(prep, scene, options.shadow_rays, ticker, voxels)?;
    Ok(light.unwrap_or_default())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Regression (review): cutting until every edge was under a voxel made a long sliver
    /// into a number of pieces growing faster than its length, and overlapping copies of a
    /// lamp grew it without bound. The pieces are capped; past the cap the voxels stand in.
    #[test]
    fn emitting_triangles_are_cut_into_boundedly_many_pieces() {
        let mut scene = crate::scene::Scene::new("sliver");
        let lamp = scene.add_material("lamp", [0.0; 3], [1.0; 3]);
        let floor = scene.add_material("floor", [0.5; 3], [0.0; 3]);
        let v = |x: f64, y: f64, z: f64| glam::DVec3::new(x, y, z);
        scene.add_quad(
            [
                v(0.0, 0.0, 0.0),
                v(1.0, 0.0, 0.0),
                v(1.0, 1.0, 0.0),
                v(0.0, 1.0, 0.0),
            ],
            floor,
            false,
        );
        // A sliver across the whole scene, 1e-4 wide.
        scene.add_triangle(
            [v(0.0, 0.5, 0.5), v(1.0, 0.5, 0.5), v(1.0, 0.5001, 0.5)],
            lamp,
            false,
        );
        for resolution in [64, 256, 1024] {
            let voxels = crate::voxels::voxelize::voxelize(&scene, resolution).unwrap();
            let prep = Prepared::new(
                &voxels,
                &crate::geom::directions::DirectionSet::with_radius(2),
            );
            let sides = small_emitters(&prep)
                .expect("a sliver is a small emitter")
                .len();
            let cap = PIECES_PER_SIDE * sides + EXTRA_PIECES;
            if let Some(pieces) = triangle_emitters(&voxels, cap, None) {
                assert!(pieces.len() <= cap);
                let area: f32 = pieces.iter().map(|p| p.area).sum();
                assert!(
                    (area - 0.5e-4).abs() < 1e-7,
                    "resolution {resolution}: {area}"
                );
            }
            // A thousand copies of it exceed the cap: the voxels stand in.
            let mut copies = voxels.clone();
            let sliver = *copies.occluders().last().unwrap();
            copies
                .occluders_mut()
                .extend(std::iter::repeat_n(sliver, 1000));
            assert!(
                triangle_emitters(&copies, cap, None).is_none(),
                "resolution {resolution}"
            );
        }
    }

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
