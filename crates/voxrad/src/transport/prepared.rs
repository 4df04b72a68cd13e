//! The per-voxel data both solvers read, laid out for the sweep, and the visibility
//! rules they share: which consecutive voxels of a line make one run, which side
//! receives, and what a receiver sees of the voxel it meets.

use std::collections::HashMap;

use glam::Vec3;
use rayon::prelude::*;

use crate::geom::directions::DirectionSet;
use crate::scene::LightGroups;
use crate::transport::curved::{RunEnd, crossing_cover, in_slice, run_covers, turns_back};
use crate::transport::rim::rim_cover;
use crate::transport::shown::Shown;
use crate::transport::silhouette::Silhouette;
use crate::voxels::model::VoxelScene;
use crate::voxels::smooth_surface::smooth_link;
use crate::voxels::{FreeRim, Voxel};

/// The receivers' scales of a bounce: per side when balanced, else 1 / S(n), the voxels'
/// hemisphere sums read as they are (a voxel's two sides share theirs), so that an
/// unbalanced solve keeps no per-side copy of them.
#[derive(Clone, Copy)]
pub(crate) enum Receivers<'a> {
    Sides(&'a [f32]),
    Voxels(&'a [f32]),
}

impl Receivers<'_> {
    /// Side `k`'s scale.
    #[inline]
    pub fn at(&self, k: usize) -> f32 {
        match *self {
            Receivers::Sides(row) => row[k],
            Receivers::Voxels(inv_hemisphere) => inv_hemisphere[k / 2],
        }
    }
}

/// Marks "no voxel" in line tables.
pub(crate) const NONE: u32 = u32::MAX;
// The scene's proxies and smooth surfaces are read as they are: their "none" is this.
const _: () =
    assert!(NONE == crate::voxels::model::NO_PROXY && NONE == crate::voxels::model::NO_SURFACE);

/// The per-voxel data both solvers read, laid out for the sweep. What the voxel scene
/// keeps as the solvers read it is borrowed, not copied: the scene lives through the
/// solve, and each copy would cost 4 to 8 bytes a voxel at the peak.
pub(crate) struct Prepared<'s> {
    /// The scene's voxels: position, normal and plane (see [`Prepared::pos`]).
    pub voxels: &'s [Voxel],
    /// Per voxel: its curved smooth surface ([`VoxelScene::smooth_surface`]) or `NONE`.
    pub smooth: &'s [u32],
    pub two_sided: Vec<bool>,
    /// Per material of the scene: index into `surfaces`; a side's is its material's (see
    /// [`Prepared::surface`]), with no array per side.
    pub material_surface: Vec<u32>,
    /// Distinct (emission, reflectance) pairs: a scene has few, and per side they would
    /// cost 24 bytes a side.
    pub surfaces: Vec<([f32; 3], [f32; 3])>,
    /// Per voxel: the surface voxel a backing voxel stands for (`NONE` otherwise).
    pub proxy: &'s [u32],
    /// Per voxel: fraction of a line's cross-section covered by surface.
    pub coverage: &'s [f32],
    /// Per side (front, back) and voxel: signed distance from the voxel centre to that
    /// side's plane, voxels (see [`Prepared::side_height`]).
    pub heights: [&'s [f32]; 2],
    /// Per voxel: 1 / S(n), the cosine-weighted hemisphere sum of the direction factors.
    pub inv_hemisphere: Vec<f32>,
    /// Per voxel: whether lines may pass part of it, on a curved mesh (see
    /// [`crate::transport::curved`]).
    pub curved: Vec<bool>,
    /// Per voxel: index into `edge_surfaces`, or `NONE` for a voxel on one plane.
    pub edge: Vec<u32>,
    pub edge_surfaces: Vec<Vec<crate::voxels::model::EdgeSurface>>,
    /// Per edge index: the convex edge's outline, for lines that pass it.
    pub silhouettes: Vec<Option<Silhouette>>,
    /// Partly covered voxels on a free rim: where it runs, for lines that pass it.
    pub rims: &'s HashMap<u32, FreeRim>,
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
    /// With light groups, `groups` colours a side, as every per-side value of a pass.
    pub direct: Vec<[f32; 3]>,
    /// With a distance-limited ambient occlusion: the reach, voxels; what the first gather
    /// meets farther along a line counts as open (see `SolveOptions::ao_reach`).
    pub ao_reach: Option<f32>,
    /// The light groups solved apart, at least 1: every per-side value a pass carries
    /// (B, H, the gathered light, the direct light) is this many colours a side,
    /// consecutive (`k * groups + g`).
    pub groups: usize,
    /// With several groups: per side, the group of its emission (0 when it emits none).
    pub emission_group: Vec<u16>,
    /// With several groups: the groups the sky's and the sun's light belong to.
    pub sky_group: usize,
    pub sun_group: usize,
    /// The light groups, with several.
    pub light_groups: Option<LightGroups>,
}

impl<'s> Prepared<'s> {
    pub fn new(scene: &'s VoxelScene, dirs: &DirectionSet) -> Prepared<'s> {
        let n = scene.voxels().len();
        let mut surfaces = vec![([0.0; 3], [0.0; 3])];
        let mut index = std::collections::HashMap::new();
        let material_surface = scene
            .materials()
            .iter()
            .map(|m| {
                let key = [m.emission, m.reflectance].map(|c| c.map(f32::to_bits));
                *index.entry(key).or_insert_with(|| {
                    surfaces.push((m.emission, m.reflectance));
                    surfaces.len() as u32 - 1
                })
            })
            .collect();
        let inv_hemisphere = inverse_hemisphere_sums(scene.voxels(), dirs);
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
            voxels: scene.voxels(),
            inv_hemisphere,
            smooth: scene.smooth_surfaces(),
            two_sided: scene.voxels().iter().map(|v| v.two_sided()).collect(),
            material_surface,
            surfaces,
            proxy: scene.proxies(),
            coverage: scene.coverages(),
            heights: scene.heights(),
            curved: crate::transport::curved::passing_voxels(scene),
            edge,
            edge_surfaces,
            silhouettes,
            rims: scene.free_rims(),
            area: Vec::new(),
            sky: scene.sky().copied(),
            sun: Vec::new(),
            direct: Vec::new(),
            ao_reach: None,
            groups: 1,
            emission_group: Vec::new(),
            sky_group: 0,
            sun_group: 0,
            light_groups: None,
        }
        .with_areas(scene)
    }

    /// These voxels with their light kept apart in `groups`.
    pub fn with_groups(mut self, scene: &VoxelScene, groups: &LightGroups) -> Prepared<'s> {
        self.groups = groups.len();
        self.sky_group = groups.sky().unwrap_or(0);
        self.sun_group = groups.sun().unwrap_or(0);
        self.emission_group = (0..2 * scene.len())
            .map(|k| {
                let m = scene.voxels()[k / 2].material.side(k % 2);
                m.and_then(|m| groups.of_material(m)).unwrap_or(0) as u16
            })
            .collect();
        self.light_groups = Some(groups.clone());
        self
    }

    /// Voxel `i`'s grid position.
    #[inline]
    pub fn pos(&self, i: usize) -> [u32; 3] {
        self.voxels[i].pos
    }

    /// Voxel `i`'s unit normal (of its front side).
    #[inline]
    pub fn normal(&self, i: usize) -> Vec3 {
        self.voxels[i].normal
    }

    /// Voxel `i`'s plane id (coplanar surfaces share it; an edge voxel has its own).
    #[inline]
    pub fn plane(&self, i: usize) -> u32 {
        self.voxels[i].plane
    }

    /// Side `k`'s (`2 * voxel + side`) signed distance from the voxel centre to the side's
    /// plane, voxels.
    #[inline]
    pub fn side_height(&self, k: usize) -> f32 {
        self.heights[k % 2][k / 2]
    }

    /// Side `k`'s index into `surfaces`: its material's, 0 (black) for an absent side.
    #[inline]
    pub fn surface(&self, k: usize) -> u32 {
        match self.voxels[k / 2].material.side(k % 2) {
            Some(m) => self.material_surface[m as usize],
            None => 0,
        }
    }

    /// Side `k`'s emission in group `g` (all of it with one group).
    #[inline]
    pub fn emission_of(&self, k: usize, g: usize) -> [f32; 3] {
        let e = self.surfaces[self.surface(k) as usize].0;
        if self.groups == 1 || self.emission_group[k] as usize == g {
            e
        } else {
            [0.0; 3]
        }
    }

    /// Per side (and group): E.
    pub fn emission(&self) -> Vec<[f32; 3]> {
        let g = self.groups;
        (0..2 * self.voxels.len() * g)
            .map(|kg| self.emission_of(kg / g, kg % g))
            .collect()
    }

    fn with_areas(mut self, scene: &VoxelScene) -> Prepared<'s> {
        self.area = effective_areas(scene);
        self
    }

    /// Whether voxels `a` and `b`, consecutive on a line whose slices lie along `axis`,
    /// belong to one run that the line passes through: of one plane, [`smooth_link`]ed,
    /// or [`edge_linked`](Self::edge_linked).
    #[inline]
    pub fn linked(&self, a: usize, b: usize, axis: usize) -> bool {
        self.plane(a) == self.plane(b)
            || smooth_link(
                (self.smooth[a], self.pos(a)[axis], self.normal(a)),
                (self.smooth[b], self.pos(b)[axis], self.normal(b)),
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
        if self.pos(a)[axis].abs_diff(self.pos(b)[axis]) != 1 {
            return false;
        }
        let backing = |i: usize| self.proxy[i] != NONE && self.edge[i] == NONE;
        if backing(a) || backing(b) {
            return false;
        }
        let planes = |i: usize| self.silhouette(i).map_or([self.plane(i); 2], |s| s.planes);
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
        let c = self.normal(i).dot(view);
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
        let d = self.receiver_offset(q, p, p_side);
        let own = self.same_smooth(p, q);
        self.seen_from(q, light, d, p_side == 1 && !self.two_sided[p], own)
    }

    /// Where receiver side `(p, p_side)`'s surface point lies from voxel `q`'s centre.
    #[inline]
    pub fn receiver_offset(&self, q: usize, p: usize, p_side: usize) -> Vec3 {
        let (a, b) = (self.pos(p), self.pos(q));
        let n_p = if p_side == 0 {
            self.normal(p)
        } else {
            -self.normal(p)
        };
        Vec3::new(
            a[0] as f32 - b[0] as f32,
            a[1] as f32 - b[1] as f32,
            a[2] as f32 - b[2] as f32,
        ) - n_p * self.side_height(2 * p + p_side)
    }

    /// [`seen`](Self::seen) for a receiver whose surface point lies `d` (voxels) from
    /// voxel `q`'s centre, `black_back` when it receives on the black back of a one-sided
    /// voxel, `own` when it lies on `q`'s curved smooth surface (see
    /// [`curved_front`](Self::curved_front)): what the sweep asks with the receiver's own
    /// record at hand.
    #[inline]
    pub fn seen_from(
        &self,
        q: usize,
        light: Vec3,
        d: Vec3,
        black_back: bool,
        own: bool,
    ) -> Option<Shown> {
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
                let src = outline.proxies.map(|p| 2 * p as usize);
                return outline.shown(outline.offset, src, light, facing);
            }
            // With no voxel of a facing surface to show (the rim of a slab thinner than a
            // voxel, lit on the other side), the edge is black: never a path for light.
            return surfaces
                .iter()
                .filter_map(|s| Some((facing(s.normal, s.height), s.proxy? as usize)))
                .max_by(|x, y| x.0.total_cmp(&y.0))
                .filter(|b| b.0 >= 0.0)
                .map(|(_, proxy)| Shown::one(2 * proxy, self.coverage[q]));
        }
        let side = if facing(self.normal(q), self.side_height(2 * q)) >= 0.0 {
            Some(0)
        } else if self.two_sided[q] {
            Some(1)
        } else {
            None
        };
        // Only partly covered voxels can be on a rim: the common case pays one compare.
        if self.coverage[q] < 1.0 {
            if let Some(rim) = self.rims.get(&(q as u32)) {
                return Some(self.seen_on_rim(q, rim, light, d, side));
            }
        }
        if self.curved[q] {
            // The real lines the receiver's line stands for are centred on its own, from
            // its surface point: their plane's height is taken from there.
            let centre = in_slice(d, light);
            let height = self.side_height(2 * q) + self.normal(q).dot(centre);
            let cover = crossing_cover(self.normal(q), height, light);
            let side = if self.curved_front(q, light, d, own) {
                Some(0)
            } else {
                side
            };
            return Some(match side {
                Some(side) => Shown::passing(2 * q + side, cover),
                None => Shown {
                    cover: 0.0,
                    ..Shown::passing(2 * q, cover)
                },
            });
        }
        let side = side?;
        let owner = if self.proxy[q] == NONE {
            q
        } else {
            self.proxy[q] as usize
        };
        Some(Shown::one(2 * owner + side, self.coverage[q]))
    }

    /// Whether voxels `p` and `q` lie on one curved smooth surface.
    #[inline]
    pub fn same_smooth(&self, p: usize, q: usize) -> bool {
        self.smooth[p] != NONE && self.smooth[p] == self.smooth[q]
    }

    /// Whether a receiver whose surface point lies `d` from curved voxel `q`'s centre
    /// meets `q` from the front of its plane: where it stands, or, standing behind it on
    /// `q`'s own surface (`own`), where its real line crosses `q`'s slice. A receiver on a
    /// convex surface stands behind the plane of every voxel of that surface its line
    /// meets, yet its line passes above them: judged where it stands, a lone convex mesh
    /// hid 1 to 2 % of its own sky. Off `q`'s surface, a receiver behind its plane is
    /// inside the body (the inner wall of a hollow shell), and one in front whose line
    /// passes behind has crossed the surface: both keep where they stand, and no light
    /// passes a closed surface.
    #[inline]
    pub fn curved_front(&self, q: usize, light: Vec3, d: Vec3, own: bool) -> bool {
        let (n, h) = (self.normal(q), self.side_height(2 * q));
        let facing = |at: Vec3| {
            let c = n.dot(at) + h;
            (if c == 0.0 { n.dot(light) } else { c }) >= 0.0
        };
        facing(d) || (own && facing(in_slice(d, light)))
    }

    /// Whether the part of a line that passes curved voxel `q`, met first by a viewer in
    /// front of its plane (`front`) or behind it, is covered by the run `q` starts
    /// instead: unless the line leaves the run's last voxel `far` into cell `exit`, empty
    /// (`exit_empty`) and on the viewer's side of `far`'s plane (see
    /// [`crate::transport::curved`]).
    #[inline]
    pub fn curved_closed(
        &self,
        q: usize,
        far: usize,
        exit: [i64; 3],
        exit_empty: bool,
        front: bool,
    ) -> bool {
        self.curved[q] && run_covers(self.smooth[q], self.run_end(far), exit, exit_empty, front)
    }

    /// Voxel `v` as the last voxel of a curved run.
    #[inline]
    fn run_end(&self, v: usize) -> RunEnd {
        RunEnd {
            smooth: self.smooth[v],
            pos: self.pos(v).map(i64::from),
            normal: self.normal(v),
            height: self.side_height(2 * v),
        }
    }

    /// [`seen`](Self::seen) of a voxel met past a run and looked past no further: a curved
    /// voxel covers all of the line there (what it passes would meet the surface again).
    #[inline]
    pub fn seen_last(&self, q: usize, light: Vec3, p: usize, p_side: usize) -> Option<Shown> {
        let shown = self.seen(q, light, p, p_side)?;
        if !self.curved[q] {
            return Some(shown);
        }
        let own = self.same_smooth(p, q);
        let front = self.curved_front(q, light, self.receiver_offset(q, p, p_side), own);
        Some(self.close_shown(shown, q, front))
    }

    /// Whether curved receiver side `(i, side)`'s line turns behind its surface where it
    /// leaves its own run, whose far end is `end`, into cell `exit`, empty or not (see
    /// [`crate::transport::curved`], Own run).
    #[inline]
    pub fn own_turns_back(
        &self,
        i: usize,
        side: usize,
        end: usize,
        exit: [i64; 3],
        exit_empty: bool,
    ) -> bool {
        self.curved[i]
            && self.curved[end]
            && self.smooth[end] == self.smooth[i]
            && turns_back(self.run_end(end), exit, exit_empty, side)
    }

    /// What a receiver on side `side` sees of `end`, its own run's far end, where its line
    /// turns behind the surface: that side of `end` (a black back: nothing).
    #[inline]
    pub fn own_shown(&self, end: usize, side: usize) -> Option<Shown> {
        (side == 0 || self.two_sided[end]).then(|| Shown::one(2 * end + side, 1.0))
    }

    /// What curved voxel `q` shows when its run covers the part `shown` passed: its side
    /// over the whole line, or, to a viewer behind a one-sided surface, only dark.
    #[inline]
    pub fn close_shown(&self, shown: Shown, q: usize, front: bool) -> Shown {
        let cover = if front || self.two_sided[q] {
            shown.cover + shown.past
        } else {
            shown.cover
        };
        Shown {
            cover,
            past: 0.0,
            ..shown
        }
    }

    /// What a free rim's voxel `q` shows: its side `side` (`None`: its black back) over
    /// the part of the line that crosses its plane on the surface; the rest sees past it.
    #[inline]
    fn seen_on_rim(
        &self,
        q: usize,
        rim: &FreeRim,
        light: Vec3,
        d: Vec3,
        side: Option<usize>,
    ) -> Shown {
        // As for a curved voxel, about the real line from the receiver's surface point.
        let from_receiver = FreeRim {
            offset: rim.offset + in_slice(d, light),
            ..*rim
        };
        let cover = rim_cover(&from_receiver, self.coverage[q], light);
        match side {
            Some(side) => Shown::passing(2 * q + side, cover),
            None => Shown {
                cover: 0.0,
                ..Shown::passing(2 * q, cover)
            },
        }
    }

    /// The next Jacobi iterate from gathered light `acc`, the sky's light `sky` (empty for
    /// none) and the receivers' scales `row`, the sun's and the direct light added: writes B into `b`
    /// and returns H (made in place from `acc`: a bounce allocates nothing per voxel beyond
    /// its pass).
    pub fn update(
        &self,
        acc: Vec<[f32; 3]>,
        sky: &[[f32; 3]],
        row: Receivers,
        b: &mut [[f32; 3]],
    ) -> Vec<[f32; 3]> {
        let g = self.groups;
        let mut h = self.scaled(acc, row);
        // The sky's and the sun's light go to their groups (all of it with one group).
        if !sky.is_empty() {
            for (k, s) in sky.iter().enumerate() {
                let r = row.at(k);
                let a = &mut h[k * g + self.sky_group];
                for c in 0..3 {
                    a[c] += s[c] * r;
                }
            }
        }
        for (k, s) in self.sun.iter().enumerate() {
            let a = &mut h[k * g + self.sun_group];
            for c in 0..3 {
                a[c] += s[c];
            }
        }
        for (a, s) in h.iter_mut().zip(&self.direct) {
            for c in 0..3 {
                a[c] += s[c];
            }
        }
        self.copy_to_backings(&mut h);
        self.radiosity_from(&h, b);
        h
    }

    /// A bounce that carries only the last one's change: `dh` = the gathered light `acc`
    /// times the receivers' scales `row` (made in place), added to H in `h`, with B
    /// written into `b` from it. The sky, the sun and the direct light are in `h` already.
    /// Returns `dh`.
    pub fn step(
        &self,
        acc: Vec<[f32; 3]>,
        row: Receivers,
        h: &mut [[f32; 3]],
        b: &mut [[f32; 3]],
    ) -> Vec<[f32; 3]> {
        let mut dh = self.scaled(acc, row);
        self.copy_to_backings(&mut dh);
        for (h, d) in h.iter_mut().zip(&dh) {
            for c in 0..3 {
                h[c] += d[c];
            }
        }
        self.radiosity_from(h, b);
        dh
    }

    /// Gathered light `acc` times each receiver's scale in `row` (one a side), in place.
    fn scaled(&self, acc: Vec<[f32; 3]>, row: Receivers) -> Vec<[f32; 3]> {
        let g = self.groups;
        let mut h = acc;
        for (kg, a) in h.iter_mut().enumerate() {
            let r = row.at(kg / g);
            *a = a.map(|x| x * r);
        }
        h
    }

    /// A backing voxel's sides take their surface voxel's values in `h` (per side and
    /// group): it stands for that voxel and receives nothing itself.
    fn copy_to_backings(&self, h: &mut [[f32; 3]]) {
        let g = self.groups;
        for i in 0..self.proxy.len() {
            if self.proxy[i] != NONE {
                let p = self.proxy[i] as usize;
                for s in 0..2 * g {
                    h[2 * i * g + s] = h[2 * p * g + s];
                }
            }
        }
    }

    /// B = E + rho H per side and group, written into `b`.
    fn radiosity_from(&self, h: &[[f32; 3]], b: &mut [[f32; 3]]) {
        let g = self.groups;
        for (kg, (b, h)) in b.iter_mut().zip(h).enumerate() {
            let r = self.surfaces[self.surface(kg / g) as usize].1;
            let e = self.emission_of(kg / g, kg % g);
            *b = [e[0] + r[0] * h[0], e[1] + r[1] * h[1], e[2] + r[2] * h[2]];
        }
    }

    /// What a change `dh` of the irradiance makes the sides send: their reflectance times
    /// it (the emission and the direct light do not change between bounces).
    pub fn reflected(&self, dh: &[[f32; 3]]) -> Vec<[f32; 3]> {
        let g = self.groups;
        dh.iter()
            .enumerate()
            .map(|(kg, d)| {
                let r = self.surfaces[self.surface(kg / g) as usize].1;
                [r[0] * d[0], r[1] * d[1], r[2] * d[2]]
            })
            .collect()
    }
}

/// `1 / S(n)` per voxel normal, each distinct normal computed once (a plane's voxels share
/// one; a mesh has one per triangle).
pub(crate) fn inverse_hemisphere_sums(voxels: &[Voxel], dirs: &DirectionSet) -> Vec<f32> {
    let key = |v: &Voxel| v.normal.to_array().map(f32::to_bits);
    let mut distinct: Vec<[u32; 3]> = voxels.iter().map(key).collect();
    distinct.sort_unstable();
    distinct.dedup();
    let sums: Vec<f32> = distinct
        .par_iter()
        .map(|b| {
            (1.0 / dirs.hemisphere_sum(Vec3::from_array(b.map(f32::from_bits)).as_dvec3())) as f32
        })
        .collect();
    voxels
        .iter()
        .map(|v| sums[distinct.binary_search(&key(v)).unwrap_or(0)])
        .collect()
}

/// Per side, the surface area whose light it carries. A backing voxel carries none; an
/// edge voxel's area goes, surface by surface, to the voxels whose radiosity it shows, so
/// that each material keeps exactly its own area (an emitting wall keeps its emission up
/// to its edges). A black back receives on its front's area.
pub(crate) fn effective_areas(scene: &VoxelScene) -> Vec<f32> {
    let n = scene.voxels().len();
    let mut area = vec![0.0f32; 2 * n];
    for (i, v) in scene.voxels().iter().enumerate() {
        let owner = scene.proxy(i).unwrap_or(i);
        let back = if v.two_sided() { v.area[1] } else { v.area[0] };
        match scene.edge_surfaces(i) {
            Some(surfaces) => {
                for s in surfaces {
                    let to = s.proxy.map_or(owner, |p| p as usize);
                    area[2 * to] += s.area;
                    if !scene.voxels()[to].two_sided() {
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

/// Total power leaving the surfaces for radiosity `b`, of `b.len() / areas.len()` light
/// groups a side (their sum).
pub(crate) fn flux(areas: &[f32], b: &[[f32; 3]]) -> [f64; 3] {
    let g = (b.len() / areas.len().max(1)).max(1);
    let mut f = [0.0; 3];
    for (a, b) in areas.iter().zip(b.chunks(g)) {
        for b in b {
            for c in 0..3 {
                f[c] += *a as f64 * b[c] as f64;
            }
        }
    }
    f
}

/// Per light group, the power leaving the surfaces for radiosity `b` of `groups` colours
/// a side.
pub(crate) fn group_flux(areas: &[f32], b: &[[f32; 3]], groups: usize) -> Vec<[f64; 3]> {
    let mut f = vec![[0.0; 3]; groups];
    for (a, b) in areas.iter().zip(b.chunks(groups)) {
        for (f, b) in f.iter_mut().zip(b) {
            for c in 0..3 {
                f[c] += *a as f64 * b[c] as f64;
            }
        }
    }
    f
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::DVec3;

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
        for a in (0..vs.voxels().len()).filter(|&a| prep.silhouette(a).is_some()) {
            for b in 0..vs.voxels().len() {
                let planes = prep.silhouette(a).unwrap().planes;
                if a == b || prep.edge[b] != NONE || !planes.contains(&prep.plane(b)) {
                    continue;
                }
                let (pa, pb) = (prep.pos(a), prep.pos(b));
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
}
