//! The discrete-radiosity solver: Jacobi iterations by sweeping 3D discrete lines.
//!
//! One bounce gathers, for every voxel side, the light arriving along every direction of
//! the discrete sphere:
//!
//! ```text
//!   H(x) = sum_sigma B(V(x, sigma)) cos(theta_x) A(sigma) / pi / S(n_x),    B' = E + rho H
//! ```
//!
//! where `V(x, sigma)` is the first voxel met from `x` along the discrete line of direction
//! `sigma` and `S(n)` the cosine-weighted hemisphere sum of the direction factors (1 up to
//! the sphere's discretisation; dividing by it makes a closed white room conserve energy
//! exactly).
//!
//! One pass gathers over every direction; the fast pass (the `sweep` module) walks every
//! direction pair's lines slice by slice with a last-voxel-on-line table: nothing stored
//! or sorted per direction, memory O(N) plus one slice-sized table.
//!
//! Visibility rules (shared with the [`reference`](crate::transport::reference) solver):
//! * a voxel never occludes itself: a line passes through the run of voxels it lies in,
//!   consecutive voxels of the line that are [`linked`](Prepared::linked): of one plane
//!   (a grazing line over a flat floor crosses several floor voxels), or neighbours on
//!   one curved smooth surface whose normals agree (a mesh's triangles are each a plane);
//! * the seen voxel passes on the radiosity of the side facing the receiver; a one-sided
//!   voxel seen from behind is black but still blocks;
//! * a side receives only from its own half-space.

use glam::Vec3;
use rayon::prelude::*;

use crate::base::limits::{MAX_BOUNCES, MAX_DIRECTIONS, MAX_SHADOW_RAYS};
use crate::geom::directions::DirectionSet;
use crate::transport::sweep::LineSweep;
use crate::voxels::model::VoxelScene;
use crate::voxels::smooth_surface::smooth_link;
use crate::{Error, Result};

/// Solver parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SolveOptions {
    /// At least this many directions of the discrete sphere.
    pub directions: u32,
    /// Jacobi iterations; B(0) = E.
    pub bounces: u32,
    /// Balance senders against receivers (see [`Scales`]) so that power is conserved
    /// exactly; otherwise only receivers are normalised, which keeps a furnace exact.
    pub conserve: bool,
    /// Stop before `bounces` once a bounce changes the total flux (summed over channels)
    /// by less than this fraction of it.
    pub tolerance: Option<f64>,
    /// Add to the last bounce an estimate of the bounces not computed (see
    /// [`Solution::remainder`]).
    pub remainder: bool,
    /// How the directions carry the light (`--directions-scheme`).
    pub scheme: Scheme,
    /// With [`Scheme::Direct`]: shadow rays per receiving side (`--shadow-rays`).
    pub shadow_rays: u32,
}

/// How light is carried between surfaces.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Scheme {
    /// The seed's method: the one direction set carries all light, emitted and reflected.
    /// A small light is then seen through few directions and streaks (ray effects).
    Plain,
    /// Light from small emitters is gathered exactly, by shadow rays towards them (see
    /// [`crate::transport::direct_light`]); the direction set carries only reflected light, which is smooth.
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
            shadow_rays: crate::transport::direct_light::DEFAULT_SHADOW_RAYS,
        }
    }
}

/// Per-side results. Side `s` of voxel `i` is at index `2 * i + s`; absent back sides hold zero.
#[derive(Clone, Debug, Default)]
pub struct Solution {
    /// Radiosity B (exitance), linear RGB.
    pub radiosity: Vec<[f32; 3]>,
    /// Irradiance H (incident), so that B = E + rho H. For a one-sided voxel, index
    /// `2 * i + 1` holds what its black back face receives.
    pub irradiance: Vec<[f32; 3]>,
    /// The part of the irradiance arriving from outside the scene (sky and sun), per side;
    /// empty when the scene has neither (or no bounce was computed).
    pub external: Vec<[f32; 3]>,
    /// Cosine-weighted fraction of each side's hemisphere through which nothing is seen.
    pub escape: Vec<f32>,
    /// Total power leaving all surfaces, after each bounce (index 0 is B(0) = E).
    pub bounce_flux: Vec<[f64; 3]>,
    /// Number of sphere directions used (sigma and -sigma both counted).
    pub directions: usize,
    /// Bounces computed (fewer than asked when the tolerance stopped the iteration).
    pub bounces: u32,
    /// With [`SolveOptions::remainder`]: per channel, the ratio `q` of the last two
    /// bounces' flux increments and the flux added for the bounces not computed. The
    /// increments of a Jacobi iteration from B(0) = E shrink geometrically by about the
    /// scene's mean reflectance per bounce, so the rest of the series is the last
    /// increment times q / (1 - q); each side's irradiance gets its own last increment
    /// times that factor. `radiosity` and `irradiance` include it; `bounce_flux` does not.
    pub remainder: Option<Remainder>,
    /// Shadow rays per side that gathered the small emitters' light ([`Scheme::Direct`]);
    /// 0 when the lines carried all of it.
    pub shadow_rays: u32,
    /// Per side, the part of `irradiance` those shadow rays gathered straight from the
    /// small emitters (a renderer can recompute it exactly where its rays land); empty
    /// when the lines carried all the light.
    pub direct: Vec<[f32; 3]>,
}

/// The estimate of the bounces not computed; see [`Solution::remainder`].
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Remainder {
    pub ratio: [f64; 3],
    pub flux: [f64; 3],
}

impl Solution {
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
        for (i, v) in scene.voxels.iter().enumerate() {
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

/// Progress reports: `done` of `total` units of work.
pub trait Progress: Sync {
    fn report(&self, done: u64, total: u64);
}

/// No progress reporting.
pub struct NoProgress;
impl Progress for NoProgress {
    fn report(&self, _: u64, _: u64) {}
}

/// Marks "no voxel" in line tables.
pub(crate) const NONE: u32 = u32::MAX;

/// The per-voxel data both solvers read, laid out for the sweep.
pub(crate) struct Prepared {
    pub pos: Vec<[u32; 3]>,
    pub normal: Vec<Vec3>,
    pub plane: Vec<u32>,
    /// Per voxel: its curved smooth surface ([`VoxelScene::smooth_surface`]) or `NONE`.
    pub smooth: Vec<u32>,
    pub two_sided: Vec<bool>,
    /// Per side: index into `surfaces` (0, black, for absent sides).
    pub surface: Vec<u32>,
    /// Distinct (emission, reflectance) pairs: a scene has few, and per side they would
    /// cost 24 bytes a side.
    pub surfaces: Vec<([f32; 3], [f32; 3])>,
    /// Per voxel: the surface voxel a backing voxel stands for (`NONE` otherwise).
    pub proxy: Vec<u32>,
    /// Per voxel: fraction of a line's cross-section covered by surface.
    pub coverage: Vec<f32>,
    /// Per side: signed distance from the voxel centre to that side's plane, voxels.
    pub side_height: Vec<f32>,
    /// Per voxel: 1 / S(n), the cosine-weighted hemisphere sum of the direction factors.
    pub inv_hemisphere: Vec<f32>,
    /// Per voxel: index into `edge_surfaces`, or `NONE` for a voxel on one plane.
    pub edge: Vec<u32>,
    pub edge_surfaces: Vec<Vec<crate::voxels::model::EdgeSurface>>,
    /// Per edge index: the convex edge's outline, for lines that pass it.
    pub silhouettes: Vec<Option<Silhouette>>,
    /// Per side: the area it receives on (a black back receives on the front's area), with
    /// the areas of the voxels that show it (edge voxels) added to it as a sender.
    pub area: Vec<f32>,
    /// The scene's sky: the gathers measure its light once, with the geometry.
    pub sky: Option<crate::scene::Sky>,
    /// Per side: the sun's irradiance (exact hard shadows, see [`sun_irradiance`]); empty
    /// without a sun.
    pub sun: Vec<[f32; 3]>,
    /// Per side: the irradiance straight from small emitters ([`crate::transport::direct_light`]); empty
    /// when the lines carry the emitters' light too. When set, the lines carry `B - E`.
    pub direct: Vec<[f32; 3]>,
}

impl Prepared {
    pub fn new(scene: &VoxelScene, dirs: &DirectionSet) -> Prepared {
        let n = scene.voxels.len();
        let mut surfaces = vec![([0.0; 3], [0.0; 3])];
        let mut index = std::collections::HashMap::new();
        let mut surface = vec![0u32; 2 * n];
        for i in 0..n {
            for s in 0..2 {
                if let Some(m) = scene.side_material(i, s) {
                    let key = [m.emission, m.reflectance].map(|c| c.map(f32::to_bits));
                    surface[2 * i + s] = *index.entry(key).or_insert_with(|| {
                        surfaces.push((m.emission, m.reflectance));
                        surfaces.len() as u32 - 1
                    });
                }
            }
        }
        let normal: Vec<Vec3> = scene.voxels.iter().map(|v| v.normal).collect();
        let inv_hemisphere = inverse_hemisphere_sums(&normal, dirs);
        let mut edge = vec![NONE; n];
        let mut edge_surfaces = Vec::new();
        let mut silhouettes = Vec::new();
        for (i, e) in edge.iter_mut().enumerate() {
            if let Some(surfaces) = scene.edge_surfaces(i) {
                *e = edge_surfaces.len() as u32;
                edge_surfaces.push(surfaces.to_vec());
                silhouettes.push(Silhouette::new(surfaces));
            }
        }
        Prepared {
            pos: scene.voxels.iter().map(|v| v.pos).collect(),
            normal,
            inv_hemisphere,
            plane: scene.voxels.iter().map(|v| v.plane).collect(),
            smooth: (0..n)
                .map(|i| scene.smooth_surface(i).unwrap_or(NONE))
                .collect(),
            two_sided: scene.voxels.iter().map(|v| v.two_sided()).collect(),
            surface,
            surfaces,
            proxy: (0..n)
                .map(|i| scene.proxy(i).map_or(NONE, |p| p as u32))
                .collect(),
            coverage: (0..n).map(|i| scene.coverage(i)).collect(),
            side_height: (0..2 * n)
                .map(|k| scene.side_height(k / 2, k % 2))
                .collect(),
            edge,
            edge_surfaces,
            silhouettes,
            area: Vec::new(),
            sky: scene.sky,
            sun: Vec::new(),
            direct: Vec::new(),
        }
        .with_areas(scene)
    }

    /// Per side: E.
    pub fn emission(&self) -> Vec<[f32; 3]> {
        self.surface
            .iter()
            .map(|&m| self.surfaces[m as usize].0)
            .collect()
    }

    fn with_areas(mut self, scene: &VoxelScene) -> Prepared {
        self.area = effective_areas(scene);
        self
    }

    /// Whether voxels `a` and `b`, consecutive on a line whose slices lie along `axis`,
    /// belong to one run that the line passes through: of one plane, [`smooth_link`]ed,
    /// or [`edge_linked`](Self::edge_linked).
    #[inline]
    pub fn linked(&self, a: usize, b: usize, axis: usize) -> bool {
        self.plane[a] == self.plane[b]
            || smooth_link(
                (self.smooth[a], self.pos[a][axis], self.normal[a]),
                (self.smooth[b], self.pos[b][axis], self.normal[b]),
            )
            || self.edge_linked(a, b, axis)
    }

    /// The convex edge's outline through voxel `i`, if it is on one.
    #[inline]
    pub fn silhouette(&self, i: usize) -> Option<&Silhouette> {
        match self.edge[i] {
            NONE => None,
            e => self.silhouettes[e as usize].as_ref(),
        }
    }

    /// Whether voxels `a` and `b`, consecutive on a line whose slices lie along `axis`,
    /// make one run because one is on a convex edge and the other, in the next slice, is a
    /// surface voxel of one of its two faces' planes (or another convex edge sharing one).
    /// A line that passes the edge's outline runs on along the face turned away from it,
    /// inside that face's conservative voxels though outside the body: it must see past
    /// them as past the edge, not the face's black back. Lines along a face pass the edge
    /// voxel the same way, as they pass the face's own voxels. Only neighbours link: a
    /// line that crosses empty cells (to a coplanar face of another body) meets what is
    /// there; and never a backing voxel, which lies inside the body. Concave edges are
    /// not linked: a line into one meets a face there.
    #[inline]
    pub fn edge_linked(&self, a: usize, b: usize, axis: usize) -> bool {
        if self.silhouette(a).is_none() && self.silhouette(b).is_none() {
            return false;
        }
        if self.pos[a][axis].abs_diff(self.pos[b][axis]) != 1 {
            return false;
        }
        let backing = |i: usize| self.proxy[i] != NONE && self.edge[i] == NONE;
        if backing(a) || backing(b) {
            return false;
        }
        let planes = |i: usize| self.silhouette(i).map_or([self.plane[i]; 2], |s| s.planes);
        let (pa, pb) = (planes(a), planes(b));
        pa.iter().any(|p| pb.contains(p))
    }

    /// The side of voxel `i` that receives light from view direction `view` (pointing from
    /// the voxel towards the source), and the cosine.
    #[inline]
    pub fn receiving(&self, i: usize, view: Vec3) -> Option<(usize, f32)> {
        if self.proxy[i] != NONE {
            return None; // a backing voxel takes its surface's light (see `update`)
        }
        let c = self.normal[i].dot(view);
        // The back of a one-sided voxel is black: it gathers only so the light it absorbs
        // is accounted for (its reflectance and emission are zero).
        if c > 0.0 {
            Some((0, c))
        } else if c < 0.0 {
            Some((1, -c))
        } else {
            None
        }
    }

    /// What receiver side `(p, p_side)` sees on voxel `q`, light travelling along `light`
    /// ([`Shown`]). `None` when `p` sees the back of a one-sided voxel (black).
    ///
    /// The side is the one of `q`'s plane that the receiving side's surface point (its
    /// voxel centre moved onto its plane) stands on; only when that point is exactly on the
    /// plane does the direction of travel decide. Where surfaces meet in `q`, the receiver
    /// sees the surface it stands most in front of; on a convex edge it sees each face it
    /// stands in front of as far as the line falls on that face's side of the edge.
    #[inline]
    pub fn seen(&self, q: usize, light: Vec3, p: usize, p_side: usize) -> Option<Shown> {
        let (a, b) = (self.pos[p], self.pos[q]);
        let n_p = if p_side == 0 {
            self.normal[p]
        } else {
            -self.normal[p]
        };
        let d = Vec3::new(
            a[0] as f32 - b[0] as f32,
            a[1] as f32 - b[1] as f32,
            a[2] as f32 - b[2] as f32,
        ) - n_p * self.side_height[2 * p + p_side];
        self.seen_from(q, light, d, p_side == 1 && !self.two_sided[p])
    }

    /// [`seen`](Self::seen) for a receiver whose surface point lies `d` (voxels) from
    /// voxel `q`'s centre, `black_back` when it receives on the black back of a one-sided
    /// voxel: what the sweep asks with the receiver's own record at hand.
    #[inline]
    pub fn seen_from(&self, q: usize, light: Vec3, d: Vec3, black_back: bool) -> Option<Shown> {
        let facing = |n: Vec3, h: f32| {
            let c = n.dot(d) + h;
            if c == 0.0 { n.dot(light) } else { c }
        };
        // A black back gathers only to account for what it absorbs. Backing and edge
        // voxels stand for the front of their surfaces and are never lit from behind, so
        // to a black back (looking out of a closed room) they are dark.
        if black_back && (self.proxy[q] != NONE || self.edge[q] != NONE) {
            return None;
        }
        if self.edge[q] != NONE {
            let surfaces = &self.edge_surfaces[self.edge[q] as usize];
            if let Some(outline) = &self.silhouettes[self.edge[q] as usize] {
                let src = [0, 1].map(|k| 2 * surfaces[k].proxy as usize);
                return outline.shown(outline.offset, src, light, facing);
            }
            // With no voxel of a facing surface to show (the rim of a slab thinner than a
            // voxel, lit on the other side), the edge is black: never a path for light.
            return surfaces
                .iter()
                .filter(|s| s.proxy != NONE)
                .map(|s| (facing(s.normal, s.height), s.proxy as usize))
                .max_by(|x, y| x.0.total_cmp(&y.0))
                .filter(|b| b.0 >= 0.0)
                .map(|(_, proxy)| Shown::one(2 * proxy, self.coverage[q]));
        }
        let side = if facing(self.normal[q], self.side_height[2 * q]) >= 0.0 {
            0
        } else if self.two_sided[q] {
            1
        } else {
            return None;
        };
        let owner = if self.proxy[q] == NONE {
            q
        } else {
            self.proxy[q] as usize
        };
        Some(Shown::one(2 * owner + side, self.coverage[q]))
    }

    /// The next Jacobi iterate from gathered light `acc`, the sky's light `sky` (empty for
    /// none) and the receivers' scales `row`, the sun's and the direct light added: writes B into `b`
    /// and returns H (made in place from `acc`: a bounce allocates nothing per voxel beyond
    /// its pass).
    pub fn update(
        &self,
        acc: Vec<[f32; 3]>,
        sky: &[[f32; 3]],
        row: &[f32],
        b: &mut [[f32; 3]],
    ) -> Vec<[f32; 3]> {
        let mut h = acc;
        for (a, r) in h.iter_mut().zip(row) {
            *a = a.map(|x| x * r);
        }
        if !sky.is_empty() {
            for ((a, s), r) in h.iter_mut().zip(sky).zip(row) {
                for c in 0..3 {
                    a[c] += s[c] * r;
                }
            }
        }
        for exact in [&self.sun, &self.direct] {
            for (a, s) in h.iter_mut().zip(exact) {
                for c in 0..3 {
                    a[c] += s[c];
                }
            }
        }
        for i in 0..self.proxy.len() {
            if self.proxy[i] != NONE {
                let p = self.proxy[i] as usize;
                h[2 * i] = h[2 * p];
                h[2 * i + 1] = h[2 * p + 1];
            }
        }
        for (k, (b, h)) in b.iter_mut().zip(&h).enumerate() {
            let (e, r) = self.surfaces[self.surface[k] as usize];
            *b = [e[0] + r[0] * h[0], e[1] + r[1] * h[1], e[2] + r[2] * h[2]];
        }
        h
    }
}

/// What a receiver sees of a voxel on its line: the sender side whose radiosity reaches
/// it (an index into per-side arrays; for a backing or edge voxel, a side of the surface
/// voxel it shows), blended with a second side `(side, its share)` where the line falls on
/// both faces of a convex edge; the fraction of the line the voxel covers, and of the
/// rest, what sees past it (a convex edge's outline) rather than counting as dark.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Shown {
    pub src: usize,
    pub cover: f32,
    pub past: f32,
    pub blend: Option<(usize, f32)>,
}

impl Shown {
    /// A voxel covering `cover` of the line, the rest dark. The uncovered part of a free
    /// rim or of a plane's slanted layer is not known to be open: a diagonal wall's
    /// voxels each cover part of a line, and together all of it, so a line must not see
    /// past the first.
    #[inline]
    pub fn one(src: usize, cover: f32) -> Shown {
        Shown {
            src,
            cover,
            past: 0.0,
            blend: None,
        }
    }

    /// A convex edge voxel covering `cover` of the line: the rest lies outside the body's
    /// outline and sees past it.
    #[inline]
    pub fn passing(src: usize, cover: f32) -> Shown {
        Shown {
            past: 1.0 - cover,
            ..Shown::one(src, cover)
        }
    }

    /// The radiosity shown, from per-side `values`.
    #[inline]
    pub fn radiosity(&self, values: &[[f32; 3]]) -> [f32; 3] {
        let v = values[self.src];
        match self.blend {
            None => v,
            Some((other, t)) => {
                let o = values[other];
                [0, 1, 2].map(|c| v[c] * (1.0 - t) + o[c] * t)
            }
        }
    }
}

/// A convex edge of a body as a voxel on it sees it: the edge's direction, the direction
/// in which each face leaves it, the faces' planes, and the voxel centre's offset from
/// the edge line (voxels, square to it).
///
/// The conservative voxels of a convex edge stand up to a voxel proud of the body, and
/// each showed one face. Covering every line through them, they made a box look about a
/// voxel larger each way: the Cornell box's ceiling saw the blocks' bright tops 3 % too
/// large, and a floor under a glowing box got 10 % too much of its light at resolution
/// 64 (6 % at 128). Seen along a
/// line, the edge splits the line's cross-section: each face covers the part on its side
/// of the projected edge, and where a face is turned away (the edge is the body's
/// outline), that part of the line passes the body.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Silhouette {
    /// The two faces' planes: a line passes from the edge voxel into their voxels as
    /// into its own run (see [`Prepared::linked`]).
    pub planes: [u32; 2],
    normals: [Vec3; 2],
    axis: Vec3,
    leaves: [Vec3; 2],
    offset: Vec3,
}

impl Silhouette {
    /// What a receiver sees of a voxel `offset` from the edge line, of which face `k`
    /// shows side `src[k]`: each face it stands in front of (`facing(normal, height)` not
    /// negative) covers the line's part on its side of the projected edge; where it
    /// stands in front of one face only, the edge is the body's outline and the rest of
    /// the line passes.
    #[inline]
    fn shown(
        &self,
        offset: Vec3,
        src: [usize; 2],
        light: Vec3,
        facing: impl Fn(Vec3, f32) -> f32,
    ) -> Option<Shown> {
        let f = [0, 1].map(|k| facing(self.normals[k], self.normals[k].dot(offset)));
        let nearest = usize::from(f[1] > f[0]);
        let Some((lies, share)) = self.split_at(offset, light) else {
            // Along the edge: the face the receiver stands most in front of.
            return (f[nearest] >= 0.0).then(|| Shown::passing(src[nearest], 1.0));
        };
        // Seen as the body's outline (both faces on one side of the projected edge, or
        // one edge-on), the body covers that side's part.
        let outline_cover = share[0].max(share[1]);
        match [f[0] >= 0.0, f[1] >= 0.0] {
            // Both faces towards the receiver, on either side of the edge: each covers
            // the line's part on its side.
            [true, true] if lies[0] * lies[1] < 0.0 => Some(Shown {
                blend: Some((src[1], share[1])),
                ..Shown::passing(src[0], 1.0)
            }),
            // Both towards it but one seen edge-on: the other covers its side.
            [true, true] if lies[0] * lies[1] == 0.0 => {
                let k = usize::from(share[1] > share[0]);
                Some(Shown::passing(src[k], share[k]))
            }
            [true, true] => Some(Shown::passing(src[nearest], outline_cover)),
            [true, false] => Some(Shown::passing(src[0], outline_cover)),
            [false, true] => Some(Shown::passing(src[1], outline_cover)),
            [false, false] => None,
        }
    }

    /// The outline of an edge voxel's two surfaces, when the voxeliser found them convex
    /// and each has a voxel to show.
    fn new(surfaces: &[crate::voxels::model::EdgeSurface]) -> Option<Silhouette> {
        let [a, b] = surfaces else {
            return None;
        };
        if a.leaves_along == Vec3::ZERO || b.leaves_along == Vec3::ZERO {
            return None;
        }
        if a.proxy == NONE || b.proxy == NONE {
            return None;
        }
        // The centre's offset from the edge: the vector across it whose components along
        // the two normals are the centre's heights over the two planes.
        let k = a.normal.dot(b.normal);
        let det = 1.0 - k * k;
        let alpha = (a.height - k * b.height) / det;
        let beta = (b.height - k * a.height) / det;
        Some(Silhouette {
            planes: [a.plane, b.plane],
            normals: [a.normal, b.normal],
            axis: a.normal.cross(b.normal).normalize(),
            leaves: [a.leaves_along, b.leaves_along],
            offset: alpha * a.normal + beta * b.normal,
        })
    }

    /// How the edge splits the line of direction `d` through the voxel: per face, the
    /// side of the projected edge it lies on (+1 or -1; 0 seen edge-on) and the part of
    /// the line's cross-section on that side (0 edge-on). `None` along the edge.
    ///
    /// The discrete line through the voxel stands for the real lines that cross the
    /// voxel's square in its slice (square to `d`'s dominant axis): their cross-section is
    /// that square's shadow, centred on the centre's projection. A side's part is taken
    /// to rise linearly across the shadow's width along the projected edge's normal:
    /// exact when the edge's normal in the view runs along one side of the square, as
    /// for a box's edges seen square to one axis; otherwise the shadow is a trapezoid and
    /// the linear share is off by up to 1/8 of the line, as much too high as too low. A
    /// line straight down past a box's top edge at `x = a` of a voxel `[0, 1]` wide falls
    /// on the top `a`, the part of the voxel over the box.
    #[cfg(test)]
    fn split(&self, d: Vec3) -> Option<([f32; 2], [f32; 2])> {
        self.split_at(self.offset, d)
    }

    /// [`split`](Self::split) for the line through a voxel whose centre lies `offset`
    /// from the edge line (square to it).
    #[inline]
    pub fn split_at(&self, offset: Vec3, d: Vec3) -> Option<([f32; 2], [f32; 2])> {
        let across = self.axis.cross(d);
        let len = across.length();
        if len < 1e-6 {
            return None;
        }
        let across = across / len;
        let dominant = crate::geom::directions::dominant_axis_f32(d);
        let width = (0..3)
            .filter(|&k| k != dominant)
            .map(|k| across[k].abs())
            .sum::<f32>();
        if width < 1e-6 {
            return None;
        }
        let side = offset.dot(across) / width;
        let lies = self.leaves.map(|u| {
            let c = u.dot(across);
            if c.abs() < 1e-6 { 0.0 } else { c.signum() }
        });
        let share = lies.map(|l| {
            if l == 0.0 {
                0.0
            } else {
                (0.5 + l * side).clamp(0.0, 1.0)
            }
        });
        Some((lies, share))
    }
}

/// `1 / S(n)` per voxel normal, each distinct normal computed once (a plane's voxels share
/// one; a mesh has one per triangle).
fn inverse_hemisphere_sums(normals: &[Vec3], dirs: &DirectionSet) -> Vec<f32> {
    let key = |n: &Vec3| n.to_array().map(f32::to_bits);
    let mut distinct: Vec<[u32; 3]> = normals.iter().map(key).collect();
    distinct.sort_unstable();
    distinct.dedup();
    let sums: Vec<f32> = distinct
        .par_iter()
        .map(|b| {
            (1.0 / dirs.hemisphere_sum(Vec3::from_array(b.map(f32::from_bits)).as_dvec3())) as f32
        })
        .collect();
    normals
        .iter()
        .map(|n| sums[distinct.binary_search(&key(n)).unwrap_or(0)])
        .collect()
}

/// Per side, the surface area whose light it carries. A backing voxel carries none; an
/// edge voxel's area goes, surface by surface, to the voxels whose radiosity it shows, so
/// that each material keeps exactly its own area (an emitting wall keeps its emission up
/// to its edges). A black back receives on its front's area.
pub(crate) fn effective_areas(scene: &VoxelScene) -> Vec<f32> {
    let n = scene.voxels.len();
    let mut area = vec![0.0f32; 2 * n];
    for (i, v) in scene.voxels.iter().enumerate() {
        let owner = scene.proxy(i).unwrap_or(i);
        let back = if v.two_sided() { v.area[1] } else { v.area[0] };
        match scene.edge_surfaces(i) {
            Some(surfaces) => {
                for s in surfaces {
                    let to = if s.proxy == NONE {
                        owner
                    } else {
                        s.proxy as usize
                    };
                    area[2 * to] += s.area;
                    if !scene.voxels[to].two_sided() {
                        area[2 * to + 1] += s.area;
                    }
                }
            }
            None => {
                area[2 * owner] += v.area[0];
                area[2 * owner + 1] += back;
            }
        }
    }
    area
}

/// Total power leaving the surfaces for radiosity `b`.
pub(crate) fn flux(areas: &[f32], b: &[[f32; 3]]) -> [f64; 3] {
    let mut f = [0.0; 3];
    for (a, b) in areas.iter().zip(b) {
        for c in 0..3 {
            f[c] += *a as f64 * b[c] as f64;
        }
    }
    f
}

/// Validate direction, bounce and shadow-ray counts.
pub(crate) fn check_options(options: &SolveOptions) -> Result<()> {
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
    if options.bounces > MAX_BOUNCES {
        return Err(Error::input(format!(
            "bounces: must be at most {}, got {}",
            MAX_BOUNCES, options.bounces
        )));
    }
    Ok(())
}

/// Solve with the fast line-sweep solver, on the current rayon thread pool.
///
/// The result does not depend on the number of threads: directions are split into a fixed
/// number of chunks whose sums are added in a fixed order.
pub fn solve(
    scene: &VoxelScene,
    options: &SolveOptions,
    progress: &dyn Progress,
) -> Result<Solution> {
    solve_with(scene, options, progress, SolveHooks::default())
}

/// Everything the bounces need to go on from where they stopped, bit-exactly: what a
/// checkpoint ([`crate::transport::checkpoint`]) saves and [`solve_with`] continues from.
#[derive(Clone, Debug, PartialEq)]
pub struct SolverState {
    /// Bounces done: `radiosity` is B(bounces).
    pub bounces: u32,
    /// Per side, as in [`Solution::radiosity`].
    pub radiosity: Vec<[f32; 3]>,
    /// Per side, as in [`Solution::irradiance`] (zero before the first bounce).
    pub irradiance: Vec<[f32; 3]>,
    /// `bounces + 1` entries, as in [`Solution::bounce_flux`].
    pub bounce_flux: Vec<[f64; 3]>,
    /// Per side, the weight of the directions through which nothing is seen, before the
    /// receivers' scales (zero until a pass has measured it).
    pub escape_weight: Vec<f32>,
    /// The balancing scales with `conserve` (computed by seven passes before the first
    /// bounce, so a resumed run must not redo them); `None` without `conserve`.
    pub balance: Option<Balance>,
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
    fn start(prep: &Prepared) -> SolverState {
        let sides = prep.area.len();
        SolverState {
            bounces: 0,
            radiosity: prep.emission(),
            irradiance: vec![[0.0; 3]; sides],
            bounce_flux: vec![flux(&prep.area, &prep.emission())],
            escape_weight: vec![0.0; sides],
            balance: None,
        }
    }

    /// Check that this state can continue a solve of `sides` voxel sides with `options`
    /// (input errors: a state comes from a user's file).
    pub fn check(&self, sides: usize, options: &SolveOptions) -> Result<()> {
        let lengths = [
            ("radiosity", self.radiosity.len()),
            ("irradiance", self.irradiance.len()),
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

/// What [`SolveHooks::on_state`] calls.
pub type OnState<'a> = dyn FnMut(&SolverState) -> Result<()> + 'a;

/// Hooks into a long solve (see [`solve_with`]). The default continues nothing and
/// watches nothing.
#[derive(Default)]
pub struct SolveHooks<'a> {
    /// Continue from this state instead of B(0) = E. It must come from a solve of the
    /// same scene with the same directions and `conserve` ([`crate::transport::checkpoint`] checks
    /// that for a saved one); only its sizes and counts are checked here.
    pub resume: Option<SolverState>,
    /// Called with the state after the balancing passes (with `conserve`) and after every
    /// bounce, e.g. to save a checkpoint. An error stops the solve and is returned.
    pub on_state: Option<&'a mut OnState<'a>>,
}

/// [`solve`], continuing from a saved state and reporting the state after every bounce.
///
/// Continuing a state from bounce `k` gives bit for bit the solution of an uninterrupted
/// run; `progress` then counts only the work left.
pub fn solve_with(
    scene: &VoxelScene,
    options: &SolveOptions,
    progress: &dyn Progress,
    hooks: SolveHooks,
) -> Result<Solution> {
    check_options(options)?;
    if let Some(state) = &hooks.resume {
        state.check(2 * scene.voxels.len(), options)?;
    }
    let dirs = DirectionSet::with_at_least(options.directions);
    let mut prep = Prepared::new(scene, &dirs);
    let done_bounces = hooks.resume.as_ref().map_or(0, |s| s.bounces);
    let balance_passes = if options.conserve && options.bounces > 0 && hooks.resume.is_none() {
        BALANCE_PASSES
    } else {
        0
    };
    // Even when a resumed solve has no bounce left: the solution hands it on, and a
    // renderer recomputing the direct light at its pixels subtracts it.
    let direct = uses_direct(&prep, options);
    let total_work = ((options.bounces - done_bounces) as u64 + balance_passes)
        * dirs.pairs.len() as u64
        + if direct {
            crate::transport::direct_light::work_units(options.shadow_rays)
        } else {
            0
        };
    let done = std::sync::atomic::AtomicU64::new(0);
    let report = |units| {
        let k = done.fetch_add(units, std::sync::atomic::Ordering::Relaxed) + units;
        progress.report(k, total_work);
    };
    if let Some(sun) = &scene.sun {
        // Before the bounces' sweep is allocated: the two never coexist.
        prep.sun = sun_irradiance(&prep, scene.grid.dims, sun)?;
    }
    if direct {
        prep.direct = direct_light(&prep, scene, options, &report);
    }
    let solution = {
        let mut sweep = LineSweep::new(&prep, scene.grid.dims, &dirs)?;
        let mut pass = |mode: Mode| sweep.pass(&prep, mode, &report);
        iterate(&prep, options, dirs.len(), &mut pass, hooks)?
    };
    Ok(Solution {
        direct: std::mem::take(&mut prep.direct),
        ..solution
    })
}

/// Whether a solve with `options` gathers `prep`'s emitters by shadow rays.
pub(crate) fn uses_direct(prep: &Prepared, options: &SolveOptions) -> bool {
    options.bounces > 0
        && options.scheme == Scheme::Direct
        && crate::transport::direct_light::has_small_emitters(prep)
}

/// The direct light of [`crate::transport::direct_light`], for both solvers.
pub(crate) fn direct_light(
    prep: &Prepared,
    scene: &VoxelScene,
    options: &SolveOptions,
    done: &(dyn Fn(u64) + Sync),
) -> Vec<[f32; 3]> {
    crate::transport::direct_light::direct_irradiance(prep, scene, options.shadow_rays, done)
        .unwrap_or_default()
}

/// Largest component of the line direction standing for the sun: the integer vector
/// nearest the sun's direction at this scale is within 0.2 degrees of it.
const SUN_STEPS: f64 = 256.0;

/// The sun's direction (unit, towards the sun) as a direction of lines: the nearest integer
/// vector with components up to [`SUN_STEPS`], in lowest terms, its factor pi so that a
/// gather's weight (factor / pi x cosine) is the cosine itself. It points towards the sun,
/// which need not be its pair's representative (the sweep walks representatives).
pub(crate) fn sun_line(towards_sun: glam::DVec3) -> crate::geom::directions::Direction {
    let scale = SUN_STEPS / towards_sun.abs().max_element();
    let mut v = (towards_sun * scale).round().to_array().map(|c| c as i32);
    let gcd = v.iter().fold(0, |g, &c| gcd(g, c.unsigned_abs()));
    if gcd > 1 {
        v = v.map(|c| c / gcd as i32);
    }
    let unit = glam::DVec3::new(v[0] as f64, v[1] as f64, v[2] as f64).normalize();
    crate::geom::directions::Direction {
        v,
        unit,
        factor: std::f64::consts::PI,
    }
}

fn gcd(a: u32, b: u32) -> u32 {
    if b == 0 { a } else { gcd(b, a % b) }
}

/// Per side, the sun's irradiance: one extra partition into lines along the sun's
/// direction, swept once; a side facing the sun is lit (irradiance x cosine) when nothing
/// lies between it and the outside along its line, which gives exact hard shadows.
fn sun_irradiance(
    prep: &Prepared,
    dims: [u32; 3],
    sun: &crate::scene::Sun,
) -> Result<Vec<[f32; 3]>> {
    let line = sun_line(sun.direction);
    let towards = line.unit.as_vec3();
    let pair = if crate::geom::directions::is_representative(line.v) {
        line
    } else {
        crate::geom::directions::Direction {
            v: line.v.map(|c| -c),
            unit: -line.unit,
            factor: line.factor,
        }
    };
    let dirs = DirectionSet {
        radius: 0,
        pairs: vec![pair],
    };
    let mut sweep = LineSweep::new(prep, dims, &dirs)?;
    let zeros = vec![[0.0f32; 3]; prep.area.len()];
    let sums = sweep.pass(prep, Mode::Gather(&zeros), &|_| {});
    Ok(lit_sides(prep, towards, &sums.escape, sun))
}

/// The sun's irradiance per side from the cosine weights of the sides that see nothing
/// along the sun's line: only the sides facing the sun take it (the walk also looks the
/// other way).
pub(crate) fn lit_sides(
    prep: &Prepared,
    towards_sun: Vec3,
    open: &[f32],
    sun: &crate::scene::Sun,
) -> Vec<[f32; 3]> {
    open.iter()
        .enumerate()
        .map(|(k, &cos)| {
            let n = prep.normal[k / 2] * if k % 2 == 0 { 1.0 } else { -1.0 };
            if n.dot(towards_sun) > 0.0 {
                sun.irradiance.map(|e| e * cos)
            } else {
                [0.0; 3]
            }
        })
        .collect()
}

/// An estimate of the peak memory, in bytes, of solving a scene of `voxels` voxels on a
/// grid of `dims` with at least `directions` directions on `threads` worker threads, the
/// voxel scene itself included: what a run needs beyond the program's own few megabytes.
///
/// Per voxel (two sides): the voxel scene (about 60 bytes), the solver's per-voxel data
/// (93, the direct scheme's irradiance included), the sweep's records, sums and geometry (112) and slice orders (12), and for a
/// bounce B, H, the escape weights, the scales, the pass's sums and, with `--conserve`,
/// a scaled copy of B (136). One line table
/// of 28 bytes a line for the direction with the most lines (at most
/// `(n_e + n_d)(n_f + n_d)` for dominant axis `d`). With `--conserve`, each worker thread
/// also holds its share of a scatter pass's sums (48 per voxel) and its own line table;
/// they are counted whatever the options, so this is an upper bound for plain solves. The
/// direct scheme adds one bit per grid cell while it shoots its shadow rays, and for scenes
/// of triangles [`crate::transport::direct_light::BYTES_PER_TRIANGLE`] a triangle, which the caller adds
/// (this knows no triangle count). The
/// voxeliser's own peak is below the solver's. Keep this in step with the solver's data
/// structures (the `voxrad-cli` tests hold it to a factor 2 of the measured peak).
pub fn estimated_solve_bytes(voxels: u64, dims: [u32; 3], directions: u32, threads: usize) -> u64 {
    let scene = std::mem::size_of::<crate::voxels::model::Voxel>() as u64 + 16;
    // pos, normal, plane, smooth, two_sided, surface, proxy, coverage, side_height,
    // inv_hemisphere, edge, area, and the direct scheme's irradiance.
    let prepared = 12 + 12 + 4 + 4 + 1 + 8 + 4 + 4 + 8 + 4 + 4 + 8 + 24;
    let sweep = crate::transport::sweep::BYTES_PER_VOXEL as u64;
    let orders = 12;
    // B, H, escape weights, row and col, a gather's sums (acc, escape, dark), and with
    // `conserve` the scaled copy of B the gather reads.
    let bounce = 24 + 24 + 8 + 16 + (24 + 8 + 8) + 24;
    let per_voxel = scene + prepared + sweep + orders + bounce;
    let scatter_sums = 2 * (12 + 4 + 4 + 4);
    let pairs =
        crate::geom::directions::sphere_count(crate::geom::directions::radius_for(directions)) / 2;
    let workers = (threads.max(1) as u64).min(pairs.max(1));
    let [x, y, z] = dims.map(u64::from);
    let lines = [(y, z, x), (x, z, y), (x, y, z)]
        .iter()
        .map(|&(e, f, d)| (e + d) * (f + d))
        .max()
        .unwrap_or(0);
    let direction_bytes = pairs * std::mem::size_of::<crate::geom::directions::Direction>() as u64;
    // The direct scheme's occupancy bits, one a cell, while the shadow rays are shot.
    let occupancy = x * y * z / 8;
    voxels
        .saturating_mul(per_voxel + workers * scatter_sums)
        .saturating_add(
            (workers + 1).saturating_mul(lines * crate::transport::sweep::BYTES_PER_LINE as u64),
        )
        .saturating_add(direction_bytes)
        .saturating_add(occupancy)
}

/// Sweeps of one pass over every direction, as the solvers provide them.
pub(crate) type Pass<'a> = dyn FnMut(Mode) -> PassSums + 'a;

/// Passes over the directions that the balancing of [`balance`] takes with `conserve`:
/// sender scales four times, receiver scales three times in between.
const BALANCE_PASSES: u64 = 7;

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
    /// Per side, the weight of the directions through which nothing is seen, when a
    /// balancing pass measured it (the bounces measure it otherwise).
    pub escape_weight: Option<Vec<f32>>,
}

pub(crate) fn balance(prep: &Prepared, pass: &mut Pass, conserve: bool) -> Scales {
    let sides = prep.area.len();
    let mut row: Vec<f32> = (0..sides).map(|k| prep.inv_hemisphere[k / 2]).collect();
    let mut col = vec![1.0f32; sides];
    if !conserve {
        return Scales {
            row,
            col,
            escape_weight: None,
        };
    }
    let mut escape_weight = vec![0.0f32; sides];
    // Alternate sender and receiver scales, ending on the senders: conservation is then
    // exact and receivers' completeness off by a second-order amount.
    let rounds = BALANCE_PASSES.div_ceil(2);
    for round in 0..rounds {
        let weights: Vec<f32> = (0..sides).map(|k| prep.area[k] * row[k]).collect();
        let sums = pass(Mode::Scatter(&weights));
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
        let values: Vec<[f32; 3]> = col.iter().map(|&c| [c; 3]).collect();
        let sums = pass(Mode::Gather(&values));
        for k in 0..sides {
            let total = sums.acc[k][0] + sums.dark[k] + escape_weight[k];
            row[k] = if total > 0.0 { 1.0 / total } else { 0.0 };
        }
    }
    Scales {
        row,
        col,
        escape_weight: Some(escape_weight),
    }
}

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
        None => {
            let mut state = SolverState::start(prep);
            if options.conserve && options.bounces > 0 {
                let scales = balance(prep, pass, true);
                state.escape_weight = scales.escape_weight.unwrap_or(state.escape_weight);
                state.balance = Some(Balance {
                    row: scales.row,
                    col: scales.col,
                });
                // Seven passes are worth keeping.
                report(&state)?;
            }
            state
        }
    };
    // Without balancing the scales cost no pass: recomputed, never saved.
    let plain = match state.balance {
        Some(_) => Balance {
            row: Vec::new(),
            col: Vec::new(),
        },
        None => {
            let scales = balance(prep, pass, false);
            Balance {
                row: scales.row,
                col: scales.col,
            }
        }
    };
    // The sky's light, as the last gather measured it.
    let mut sky: Vec<[f32; 3]> = Vec::new();
    // The irradiance before the last bounce, kept only to extrapolate the remainder.
    let mut previous: Vec<[f32; 3]> = Vec::new();
    while state.bounces < options.bounces {
        let scales = state.balance.as_ref().unwrap_or(&plain);
        let sums = if state.balance.is_some() || !prep.direct.is_empty() {
            // With the direct light computed exactly, the lines carry only reflected light.
            let exact = !prep.direct.is_empty();
            let sent: Vec<[f32; 3]> = state
                .radiosity
                .iter()
                .enumerate()
                .map(|(k, b)| {
                    let e = if exact {
                        prep.surfaces[prep.surface[k] as usize].0
                    } else {
                        [0.0; 3]
                    };
                    let c = state.balance.as_ref().map_or(1.0, |s| s.col[k]);
                    [0, 1, 2].map(|i| (b[i] - e[i]) * c)
                })
                .collect();
            pass(Mode::Gather(&sent))
        } else {
            // Senders unscaled: B itself, no copy.
            pass(Mode::Gather(&state.radiosity))
        };
        previous = if options.remainder {
            std::mem::take(&mut state.irradiance)
        } else {
            Vec::new()
        };
        state.irradiance = Vec::new();
        state.irradiance = prep.update(sums.acc, &sums.sky, &scales.row, &mut state.radiosity);
        sky = sums.sky;
        state.bounce_flux.push(flux(&prep.area, &state.radiosity));
        // Every gather measures the escape too; it is the same each bounce.
        state.escape_weight = sums.escape;
        state.bounces += 1;
        report(&state)?;
        if let Some(tolerance) = options.tolerance {
            let f = &state.bounce_flux;
            let (now, before) = (f[f.len() - 1], f[f.len() - 2]);
            let total: f64 = now.iter().sum();
            let change: f64 = (0..3).map(|c| (now[c] - before[c]).abs()).sum();
            if total <= 0.0 || change <= tolerance * total {
                break;
            }
        }
    }
    let remainder = if options.remainder && state.bounces >= 2 && previous.len() == prep.area.len()
    {
        Some(extrapolate(prep, &previous, &mut state))
    } else {
        None
    };
    let row = &state.balance.as_ref().unwrap_or(&plain).row;
    let escape = state
        .escape_weight
        .iter()
        .zip(row)
        .map(|(e, r)| e * r)
        .collect();
    let external = if sky.is_empty() && prep.sun.is_empty() {
        Vec::new()
    } else {
        (0..prep.area.len())
            .map(|k| {
                let s = sky.get(k).map_or([0.0; 3], |s| s.map(|x| x * row[k]));
                let sun = prep.sun.get(k).copied().unwrap_or([0.0; 3]);
                [0, 1, 2].map(|c| s[c] + sun[c])
            })
            .collect()
    };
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
    })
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
    for (k, (h, p)) in state.irradiance.iter_mut().zip(previous).enumerate() {
        let (e, r) = prep.surfaces[prep.surface[k] as usize];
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

/// What a pass accumulates.
#[derive(Clone, Copy)]
pub(crate) enum Mode<'a> {
    /// Each receiving side gathers `values[sender] x coverage x weight`.
    Gather(&'a [[f32; 3]]),
    /// Each sender collects `weights[receiver] x coverage x weight`.
    Scatter(&'a [f32]),
}

/// The sums of one pass, per side.
pub(crate) struct PassSums {
    /// Gathered values (Gather).
    pub acc: Vec<[f32; 3]>,
    /// Collected weights (Scatter).
    pub col: Vec<f32>,
    /// Weight of the directions through which nothing is seen.
    pub escape: Vec<f32>,
    /// Weight of the directions in which a black back face is seen.
    pub dark: Vec<f32>,
    /// The sky's light through the directions in which nothing is seen, weighted as
    /// `acc` (before the receivers' scales); empty without a sky.
    pub sky: Vec<[f32; 3]>,
}

impl PassSums {
    pub fn new(sides: usize) -> PassSums {
        PassSums {
            acc: vec![[0.0; 3]; sides],
            col: vec![0.0; sides],
            escape: vec![0.0; sides],
            dark: vec![0.0; sides],
            sky: Vec::new(),
        }
    }

    pub(crate) fn clear(&mut self) {
        self.acc.iter_mut().for_each(|a| *a = [0.0; 3]);
        self.col.iter_mut().for_each(|a| *a = 0.0);
        self.escape.iter_mut().for_each(|a| *a = 0.0);
        self.dark.iter_mut().for_each(|a| *a = 0.0);
    }

    pub fn add_all(&mut self, other: &PassSums) {
        add_into(&mut self.acc, &other.acc);
        if !other.sky.is_empty() {
            self.sky.resize(other.sky.len(), [0.0; 3]);
            add_into(&mut self.sky, &other.sky);
        }
        for (a, b) in [
            (&mut self.col, &other.col),
            (&mut self.escape, &other.escape),
            (&mut self.dark, &other.dark),
        ] {
            for (x, y) in a.iter_mut().zip(b) {
                *x += y;
            }
        }
    }

    /// Receiver side `k` of `sides` sees the sky, of radiosity `seen` (pi x radiance), with
    /// weight `w`.
    pub fn add_sky(&mut self, k: usize, sides: usize, seen: [f32; 3], w: f32) {
        self.sky.resize(sides, [0.0; 3]);
        for (a, s) in self.sky[k].iter_mut().zip(seen) {
            *a += s * w;
        }
    }

    /// Account for receiver side `k` looking along a line with weight `w`: it meets
    /// nothing (`None`), a black back (`Some(None)`), or sender side `src` covering `cover`.
    /// The uncovered part of the line is dark here: this is what is seen past a voxel
    /// that does not cover the line ([`add_near`](Self::add_near)), and no further look
    /// is taken.
    #[inline]
    pub fn add(&mut self, k: usize, seen: Option<Option<Shown>>, w: f32, mode: Mode) {
        let past = self.add_near(k, seen, w, mode);
        self.dark[k] += past;
    }

    /// As [`add`](Self::add), for the first voxel met on the line: returns the weight of
    /// the part of the line the sender leaves uncovered, which sees past it (the caller
    /// adds what it meets there, or counts it as escaping).
    #[inline]
    pub fn add_near(&mut self, k: usize, seen: Option<Option<Shown>>, w: f32, mode: Mode) -> f32 {
        match seen {
            None => {
                self.escape[k] += w;
                0.0
            }
            Some(None) => {
                self.dark[k] += w;
                0.0
            }
            Some(Some(shown)) => {
                let past = w * shown.past;
                self.dark[k] += w * (1.0 - shown.cover - shown.past).max(0.0);
                let w = w * shown.cover;
                match mode {
                    Mode::Gather(values) => {
                        let v = shown.radiosity(values);
                        let a = &mut self.acc[k];
                        a[0] += v[0] * w;
                        a[1] += v[1] * w;
                        a[2] += v[2] * w;
                    }
                    Mode::Scatter(weights) => match shown.blend {
                        None => self.col[shown.src] += weights[k] * w,
                        Some((other, t)) => {
                            self.col[shown.src] += weights[k] * w * (1.0 - t);
                            self.col[other] += weights[k] * w * t;
                        }
                    },
                }
                past
            }
        }
    }
}

fn add_into(acc: &mut [[f32; 3]], x: &[[f32; 3]]) {
    acc.par_iter_mut().zip(x.par_iter()).for_each(|(a, x)| {
        a[0] += x[0];
        a[1] += x[1];
        a[2] += x[2];
    });
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::voxels::model::EdgeSurface;
    use glam::DVec3;

    /// The top edge of a box in a voxel `[0, 1]^2` (z along the edge): the body is
    /// `x < 0.3, y < 0.8`; the voxel centre is at (0.5, 0.5).
    fn box_top_edge() -> Silhouette {
        let face = |normal: Vec3, height: f32, leaves_along: Vec3, plane: u32| EdgeSurface {
            normal,
            height,
            area: 1.0,
            proxy: 0,
            leaves_along,
            plane,
        };
        Silhouette::new(&[
            face(Vec3::Y, 0.5 - 0.8, -Vec3::X, 1),
            face(Vec3::X, 0.5 - 0.3, -Vec3::Y, 2),
        ])
        .expect("convex")
    }

    #[test]
    fn convex_edges_join_runs_with_their_neighbours_only() {
        // Two boxes with coplanar tops, four voxels apart: one plane id for both tops. An
        // edge voxel of one joins the next slice's voxels of its faces, never the other
        // box's top across the gap, nor a backing voxel inside its own box.
        let mut scene = crate::scene::Scene::new("two boxes");
        let m = scene.add_material("white", [0.5; 3], [0.0; 3]);
        scene.add_box(DVec3::new(0.1, 0.1, 0.1), DVec3::new(0.4, 0.5, 0.9), m);
        scene.add_box(DVec3::new(0.55, 0.1, 0.1), DVec3::new(0.9, 0.5, 0.9), m);
        let vs = crate::voxels::voxelize::voxelize(&scene, 24).unwrap();
        let dirs = DirectionSet::with_at_least(50);
        let prep = Prepared::new(&vs, &dirs);
        let (mut near, mut far) = (0, 0);
        for a in (0..vs.voxels.len()).filter(|&a| prep.silhouette(a).is_some()) {
            for b in 0..vs.voxels.len() {
                let planes = prep.silhouette(a).unwrap().planes;
                if a == b || prep.edge[b] != NONE || !planes.contains(&prep.plane[b]) {
                    continue;
                }
                let (pa, pb) = (prep.pos[a], prep.pos[b]);
                for axis in 0..3 {
                    let gap = pa[axis].abs_diff(pb[axis]);
                    let linked = prep.edge_linked(a, b, axis);
                    assert_eq!(linked, linked && gap == 1, "{pa:?} {pb:?} along {axis}");
                    if gap > 2 && pa[0].abs_diff(pb[0]) > 2 {
                        far += 1;
                        assert!(!linked);
                    } else if gap == 1 && prep.proxy[b] == NONE {
                        near += 1;
                        assert!(linked, "{pa:?} {pb:?} along {axis}");
                    } else if prep.proxy[b] != NONE {
                        assert!(!linked, "a backing voxel joined: {pb:?}");
                    }
                }
            }
        }
        assert!(near > 100 && far > 100, "{near} near, {far} far pairs");
    }

    #[test]
    fn a_convex_edge_splits_each_line_as_the_real_lines_through_the_voxel() {
        let edge = box_top_edge();
        let close =
            |a: [f32; 2], b: [f32; 2]| (a[0] - b[0]).abs() < 1e-5 && (a[1] - b[1]).abs() < 1e-5;
        // Straight down: the part of the voxel over the box, 0.3; the side is seen edge-on.
        let (lies, share) = edge.split(-Vec3::Y).unwrap();
        assert_eq!(lies, [1.0, 0.0]);
        assert!(close(share, [0.3, 0.0]), "{share:?}");
        // Down and away from the side: the outline. The real lines crossing the voxel's
        // slice (x = 0.5, y in [0, 1]) have x + y in [0.5, 1.5]; the body has x + y <= 1.1.
        let (lies, share) = edge.split(Vec3::new(1.0, -1.0, 0.0).normalize()).unwrap();
        assert_eq!(lies, [1.0, 1.0]);
        assert!(close(share, [0.6, 0.6]), "{share:?}");
        // Down and towards the side: both faces seen, on either side of the edge. Those
        // lines have x - y in [-0.5, 0.5], all on the side's part (x - y > -0.5).
        let (lies, share) = edge.split(Vec3::new(-1.0, -1.0, 0.0).normalize()).unwrap();
        assert_eq!(lies[0] * lies[1], -1.0);
        assert!(close(share, [0.0, 1.0]), "{share:?}");
        // Level: the top is seen edge-on and covers nothing; the side covers y < 0.8.
        let (lies, share) = edge.split(Vec3::X).unwrap();
        assert_eq!(lies, [0.0, 1.0]);
        assert!(close(share, [0.0, 0.8]), "{share:?}");
        // Along the edge: no split.
        assert!(edge.split(Vec3::Z).is_none());
        // Either way along a line splits it the same.
        let d = Vec3::new(0.3, -1.0, 0.2).normalize();
        assert!(close(edge.split(d).unwrap().1, edge.split(-d).unwrap().1));
    }
}
