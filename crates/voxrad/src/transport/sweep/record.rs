//! What a gather reads of each voxel, packed in one cache line.

use glam::Vec3;
use rayon::prelude::*;

use crate::transport::curved::{RunEnd, crossing_cover, in_slice};
use crate::transport::prepared::{NONE, Prepared};

pub(super) const TWO_SIDED: u16 = 1;
/// A backing voxel: it stands for (and shows) a surface voxel; it does not receive.
pub(super) const BACKING: u16 = 2;
/// Where surfaces meet: what it shows depends on the viewer, see [`Prepared::seen`].
pub(super) const EDGE: u16 = 4;
/// On a convex edge: runs join it to its faces' voxels ([`Prepared::edge_linked`]), and
/// lines may pass part of it and see what lies past ([`Shown::passing`]).
///
/// [`Shown::passing`]: crate::transport::shown::Shown::passing
pub(super) const CONVEX: u16 = 8;
/// On a surface's free rim: lines may pass beyond the rim and see what lies past
/// ([`Prepared::seen_from`]).
pub(super) const RIM: u16 = 16;
/// Voxels a line may pass in part: a run they start keeps its first voxel
/// ([`Entry::first`](super::entry::Entry)).
pub(super) const PASSABLE: u16 = CONVEX | RIM | CURVED;
/// On a curved mesh, a proud voxel that lines may pass in part: see
/// [`crate::transport::curved`].
pub(super) const CURVED: u16 = 32;
/// Voxels that take the sweep's slow tier, with its rules for edges, rims, curved meshes
/// and backings; the others are plain: one plane, fully covered where a line meets them.
pub(super) const SLOW: u16 = BACKING | EDGE | CONVEX | RIM | CURVED | PARTIAL;
/// On a curved smooth surface ([`Prepared::smooth`] is not `NONE`): runs may join it to
/// its surface's next voxel.
pub(super) const SMOOTH: u16 = 64;
/// Covering less than a line's cross-section ([`Prepared::coverage`] below 1): the
/// slow tier reads its coverage, so that plain voxels' records need not carry it.
pub(super) const PARTIAL: u16 = 128;

/// What a gather reads about a voxel, 48 bytes. The records are kept in the slice order of
/// the axis being swept (see [`arrange`]), so that a slice's receivers are read as a
/// stream; `voxel` says which of the scene's voxels a record is. What only the rare voxels
/// need stays in the scene's arrays: the coverage of a partly covered voxel ([`PARTIAL`],
/// slow tier), and the back's radiosity of a two-sided one (read from the pass's values
/// by [`PairSweep::back_sent`](super::pair::PairSweep)).
#[derive(Clone, Copy, Default)]
#[repr(C, align(16))]
pub(super) struct Record {
    pub(super) pos: [u16; 3],
    pub(super) flags: u16,
    pub(super) plane: u32,
    pub(super) normal: Vec3,
    /// The voxel's index in the scene: of its light, its weights and its other data.
    pub(super) voxel: u32,
    /// Signed distance from the centre to each side's plane (see `Prepared::side_height`).
    pub(super) height: [f32; 2],
    /// The radiosity its front shows, this pass.
    pub(super) front: [f32; 3],
}

const _: () = assert!(std::mem::size_of::<Record>() == 48);

/// Per voxel of the scene, its record's flags: what does not change between passes and
/// takes more than a read to find (a rim is a hash lookup).
pub(super) fn record_flags(prep: &Prepared) -> Vec<u16> {
    (0..prep.voxels.len())
        .into_par_iter()
        .map(|i| {
            let mut flags = 0;
            if prep.two_sided[i] {
                flags |= TWO_SIDED;
            }
            if prep.proxy[i] != NONE {
                flags |= BACKING;
            }
            if prep.edge[i] != NONE {
                flags |= EDGE;
            }
            if prep.silhouette(i).is_some() {
                flags |= CONVEX;
            }
            if prep.rims.contains_key(&(i as u32)) {
                flags |= RIM;
            }
            if prep.curved[i] {
                flags |= CURVED;
            }
            if prep.smooth[i] != NONE {
                flags |= SMOOTH;
            }
            if prep.coverage[i] < 1.0 {
                flags |= PARTIAL;
            }
            flags
        })
        .collect()
}

/// Fill `records` with the voxels that `order` lists (a slice order), in that order, each
/// showing `values` per side (a backing voxel its surface's), or nothing where the sweep
/// carries several light groups' colours beside the records.
pub(super) fn arrange(
    records: &mut [Record],
    prep: &Prepared,
    flags: &[u16],
    order: &[u32],
    values: Option<&[[f32; 3]]>,
) {
    records
        .par_iter_mut()
        .zip(order.par_iter())
        .for_each(|(record, &voxel)| {
            let i = voxel as usize;
            let owner = match prep.proxy[i] {
                NONE => i,
                p => p as usize,
            };
            *record = Record {
                // Grid sides are at most MAX_RESOLUTION plus margins: they fit 16 bits.
                pos: prep.pos(i).map(|c| c as u16),
                flags: flags[i],
                plane: prep.plane(i),
                normal: prep.normal(i),
                voxel,
                height: [prep.heights[0][i], prep.heights[1][i]],
                front: values.map_or([0.0; 3], |v| v[2 * owner]),
            };
        });
}

impl Record {
    /// This voxel as the last voxel of a run on curved smooth surface `smooth`.
    #[inline]
    pub(super) fn run_end(&self, smooth: u32) -> RunEnd {
        RunEnd {
            smooth,
            pos: self.pos.map(i64::from),
            normal: self.normal,
            height: self.height[0],
        }
    }
}

/// Where receiver side `(p, p_side)` stands (its centre moved onto its plane) relative to
/// voxel `q`'s centre, voxels: what decides the side of `q` it sees.
#[inline]
pub(super) fn surface_point(p: &Record, p_side: usize, q: &Record) -> Vec3 {
    let n_p = if p_side == 0 { p.normal } else { -p.normal };
    Vec3::new(
        p.pos[0] as f32 - q.pos[0] as f32,
        p.pos[1] as f32 - q.pos[1] as f32,
        p.pos[2] as f32 - q.pos[2] as f32,
    ) - n_p * p.height[p_side]
}

/// [`Prepared::seen`] for a voxel `q` on one plane, from its record: the side of `q` and
/// the radiosity it shows receiver side `(p, p_side)` (`back`: what its back shows);
/// `None` for a black back.
#[inline]
pub(super) fn seen_plain(
    p: &Record,
    p_side: usize,
    q: &Record,
    light: Vec3,
    back: impl FnOnce() -> [f32; 3],
) -> Option<(usize, [f32; 3])> {
    let two_sided = p.flags & TWO_SIDED != 0;
    if p_side == 1 && !two_sided && q.flags & BACKING != 0 {
        return None;
    }
    let side = if facing(q, surface_point(p, p_side, q), light) >= 0.0 {
        0
    } else if q.flags & TWO_SIDED != 0 {
        1
    } else {
        return None;
    };
    Some((side, if side == 0 { q.front } else { back() }))
}

/// How far a receiver whose surface point lies at `d` from voxel `q`'s centre stands in
/// front of `q`'s plane (negative: behind it), the way `light` goes when it stands on it.
#[inline]
pub(super) fn facing(q: &Record, d: Vec3, light: Vec3) -> f32 {
    let c = q.normal.dot(d) + q.height[0];
    if c == 0.0 { q.normal.dot(light) } else { c }
}

/// [`Prepared::seen`] for a proud voxel `q` of a curved mesh, from its record: the side of
/// `q` and the radiosity it shows receiver side `(p, p_side)`, the part of the line it
/// covers and the part passing it, and whether the receiver stands in front of its plane.
/// A black back shows nothing (covers none) but still lets the part pass.
#[inline]
pub(super) fn seen_curved(
    p: &Record,
    p_side: usize,
    q: &Record,
    light: Vec3,
    own: bool,
    back: impl FnOnce() -> [f32; 3],
) -> (usize, [f32; 3], f32, f32, bool) {
    let at = surface_point(p, p_side, q);
    // As `Prepared::seen_from`: the plane's height from the receiver's own real line.
    let height = q.height[0] + q.normal.dot(in_slice(at, light));
    let cover = crossing_cover(q.normal, height, light);
    let (side, v, front) = curved_side(q, at, light, own, back);
    let shown = if front || q.flags & TWO_SIDED != 0 {
        cover
    } else {
        0.0
    };
    (side, v, shown, 1.0 - cover, front)
}

/// The side of curved voxel `q` that a receiver whose surface point lies at `at` from its
/// centre sees, the radiosity it shows (none for a black back; `back`: what its back
/// shows), and whether the receiver meets it from the front of its plane (`own`: the
/// receiver lies on `q`'s smooth surface, see `Prepared::curved_front`).
#[inline]
pub(super) fn curved_side(
    q: &Record,
    at: Vec3,
    light: Vec3,
    own: bool,
    back: impl FnOnce() -> [f32; 3],
) -> (usize, [f32; 3], bool) {
    // As `Prepared::curved_front`: behind the plane of a voxel of its own surface, the
    // receiver's real line may still pass in front of it.
    if facing(q, at, light) >= 0.0 || (own && facing(q, in_slice(at, light), light) >= 0.0) {
        (0, q.front, true)
    } else if q.flags & TWO_SIDED != 0 {
        (1, back(), false)
    } else {
        (0, [0.0; 3], false)
    }
}
