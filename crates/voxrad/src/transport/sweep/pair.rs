//! One direction pair's gather, split into blocks of lines that run in parallel.

use glam::Vec3;

use super::entry::Entry;
use super::memory::{PREFETCH, Shared, prefetch};
use super::record::{
    BACKING, CONVEX, CURVED, EDGE, RIM, Record, SLOW, SMOOTH, TWO_SIDED, curved_side, seen_curved,
    seen_plain, surface_point,
};
use super::visits::Visits;
use crate::geom::lines::LineFrame;
use crate::transport::curved::{run_covers, turns_back};
use crate::transport::prepared::{NONE, Prepared};
use crate::transport::shown::Shown;

/// One direction pair's gather, split into blocks of lines.
///
/// A block owns the lines whose first key lies in its range: their line table, its own,
/// and the sums of the voxels on them (a receiver gathers only into its own sums),
/// so blocks never write the same element and run in parallel.
///
/// Voxels are named by their place in the slice order of the pair's axis, which is the
/// records' order (and the links'); a record's `voxel` is its index in the scene, of
/// everything else (the light, the weights, what [`Prepared`] holds).
pub(super) struct PairSweep<'a> {
    /// Per slice: the shear plus the key range's origin, per key component.
    pub(super) offsets: &'a [(i64, i64)],
    pub(super) prep: &'a Prepared<'a>,
    pub(super) values: &'a [[f32; 3]],
    /// In the slice order of the pair's axis.
    pub(super) records: &'a [Record],
    /// Slices of the pair's axis.
    pub(super) slices: usize,
    pub(super) rows: &'a [u32],
    pub(super) dims_e: i64,
    pub(super) frame: LineFrame,
    pub(super) width: usize,
    pub(super) unit: Vec3,
    pub(super) weight: f32,
    /// Whether plain voxels may take the fast tier.
    pub(super) fast_tier: bool,
    /// Where the blocks count their receiver visits.
    pub(super) visits: &'a Visits,
    /// Per voxel side (`2 * voxel + side`, the scene's index): the light it gathers this
    /// pass.
    pub(super) light: Shared<[f32; 3]>,
    /// Per record: the previous voxel of its run of one plane on its line, this direction;
    /// written only where it continues a run (a run's walk back stops at its first).
    pub(super) links: Shared<u32>,
    /// Per voxel, both sides: where the first gather measures the weight of the
    /// directions in which a black back or an uncovered part of a line is seen (`dark`),
    /// and of those through which nothing is seen (`escape`); unallocated in later
    /// gathers.
    pub(super) dark: Shared<[f32; 2]>,
    pub(super) escape: Shared<[f32; 2]>,
    /// What a gather along `+sigma` (`-sigma`) sees of the sky when nothing is in the way.
    pub(super) sky_ahead: [f32; 3],
    pub(super) sky_back: [f32; 3],
    /// Per voxel side, where the first gather measures the sky's light; null when it does
    /// not.
    pub(super) sky: Shared<[f32; 3]>,
    /// With several light groups, what each side shows and gathers, a colour a group.
    pub(super) groups: Option<Groups<'a>>,
}

/// Several light groups' colours, carried by each look: a side's colours are consecutive.
pub(super) struct Groups<'a> {
    /// Groups, at least 2.
    pub(super) count: usize,
    /// Per voxel side: what it shows this pass (a backing voxel its surface's).
    pub(super) sent: &'a [[f32; 3]],
    /// The pass's values per side (`Mode::Gather`'s), which edge voxels show.
    pub(super) values: &'a [[f32; 3]],
    /// Per voxel side: what it gathers.
    pub(super) light: Shared<[f32; 3]>,
}

/// Where the radiosity a receiver is shown comes from.
#[derive(Clone, Copy)]
enum Source {
    /// Side `k` (`2 * voxel + side`) of the voxel seen, as it shows itself.
    Side(usize),
    /// What an edge voxel shows, from the pass's values.
    Shown(Shown),
}

impl Groups<'_> {
    /// Receiver side `k` gathers every group's colour of `source` with weight `w`.
    #[inline]
    fn add(&self, k: usize, source: Source, w: f32) {
        let n = self.count;
        for g in 0..n {
            let v = match source {
                Source::Side(s) => self.sent[s * n + g],
                Source::Shown(shown) => shown.radiosity_of(self.values, n, g),
            };
            // SAFETY: receiver `k` lies on a line of this block, which writes only its own.
            let a = unsafe { self.light.at(k * n + g) };
            a[0] += v[0] * w;
            a[1] += v[1] * w;
            a[2] += v[2] * w;
        }
    }
}

impl PairSweep<'_> {
    /// Sweep the lines whose first key lies in `lines`, slices ascending: every voxel looks
    /// back (along `-sigma`) at the last voxel before its run (of one plane, or
    /// [linked](Prepared::linked) through a curved surface or a convex edge), and the
    /// voxels of the run it ends look ahead (along `+sigma`) at it. Where the voxel seen
    /// leaves part of the line passing a convex edge's outline, that part looks on: back
    /// at the voxel before the seen one's run, ahead (deferred until the next run comes)
    /// at the next run. One walk serves both members of the pair, as in the seed:
    /// consecutive voxels of a line exchange light.
    ///
    /// `table` holds at least the block's rows of lines; its entries whose stamp is not
    /// `stamp` count as empty, so one table serves a worker's successive blocks.
    pub(super) fn block<const MEASURE: bool>(
        &self,
        lines: (i64, i64),
        stamp: u32,
        table: &mut [Entry],
    ) {
        // Lines whose run, started by a curved voxel (the table index and that voxel),
        // may be their last: that run's cover of what the run before passes gathers at
        // the line's end in every pass (see `Prepared::curved_closed`).
        let mut curved_runs: Vec<(usize, u32)> = Vec::new();
        let slices = self.slices;
        let stride = self.dims_e as usize + 1;
        let back = -self.unit;
        // The fast tier needs a single light group, and no reach to test while measuring.
        let fast =
            self.fast_tier && self.groups.is_none() && !(MEASURE && self.prep.ao_reach.is_some());
        // Receivers the block meets, and those the fast tier serves whole.
        let (mut all, mut served) = (0u64, 0u64);
        for t in 0..slices {
            let (shift, shift_f) = self.offsets[t];
            let lo = (lines.0 + shift).clamp(0, self.dims_e) as usize;
            let hi = (lines.1 + shift).clamp(0, self.dims_e) as usize;
            let row = &self.rows[t * stride..];
            for j in row[lo] as usize..row[hi] as usize {
                // The receivers' light is scattered in memory for two of the three axes:
                // ask for it early, and for the records that say where it is earlier still
                // (a block's receivers in a slice are too few for the hardware's prefetch).
                prefetch(self.records.as_ptr().wrapping_add(j + 2 * PREFETCH));
                if let Some(next) = self.records.get(j + PREFETCH) {
                    prefetch(self.light.0.wrapping_add(2 * next.voxel as usize));
                }
                all += 1;
                let (i, r) = (j as u32, &self.records[j]);
                // Line `(ke, kf)` belongs to this block: its row `ke` is in `lines`.
                let ke = (r.pos[self.frame.e] as i64 - shift - lines.0) as usize;
                let kf = (r.pos[self.frame.f] as i64 - shift_f) as usize;
                let entry = &mut table[ke * self.width + kf];
                // The fast tier: a plain receiver meeting a plain voxel.
                let plain = fast && r.flags & SLOW == 0;
                if entry.stamp != stamp {
                    *entry = entry.after(stamp, r.plane, i, r.flags);
                    if plain && !MEASURE {
                        // It sees nothing back: escaping light, which only measuring counts.
                        served += 1;
                    } else if self.turns_back(i, back, i, NONE) {
                        self.own_look::<MEASURE>(i, back, i);
                    } else {
                        self.look::<MEASURE>(i, back, NONE, 1.0, false);
                    }
                } else if entry.plane == r.plane
                    || (r.flags & SMOOTH != 0 && self.smooth_linked(entry.last, r))
                    || ((r.flags & CONVEX != 0 || entry.last_convex)
                        && self.prep.edge_linked(
                            self.voxel(entry.last),
                            r.voxel as usize,
                            self.frame.d,
                        ))
                {
                    // A grazing line crossing its own plane again, its own curved
                    // surface's next voxel, or a convex edge and its faces' voxels:
                    // passed through.
                    // SAFETY: voxel `i` lies on this block's line.
                    unsafe { *self.links.at(i as usize) = entry.last };
                    entry.last = i;
                    entry.last_convex = r.flags & CONVEX != 0;
                    entry.run_plain &= r.flags & SLOW == 0;
                    entry.plane = r.plane;
                    if plain && entry.before == NONE && !MEASURE {
                        // As above: nothing seen.
                        served += 1;
                    } else if plain
                        && entry.before != NONE
                        && self.records[entry.before as usize].flags & SLOW == 0
                    {
                        let seen = &self.records[entry.before as usize];
                        self.plain_look::<MEASURE>(r, seen, back);
                        served += 1;
                    } else if self.turns_back(i, back, entry.first, entry.before) {
                        self.own_look::<MEASURE>(i, back, entry.first);
                    } else {
                        self.look_through::<MEASURE>(
                            i,
                            back,
                            entry.before,
                            entry.past,
                            entry.before_first,
                        );
                    }
                } else if plain && entry.run_plain {
                    // A plain run ends: its voxels look ahead at `i`, and `i` back at its
                    // last. As the rule below, whose other looks see nothing here: plain
                    // voxels leave no part of the line uncovered, and the run before saw
                    // none past this run's first.
                    let mut k = entry.last;
                    loop {
                        let seen = &self.records[k as usize];
                        self.plain_look::<MEASURE>(seen, r, self.unit);
                        if k == entry.start {
                            break;
                        }
                        // SAFETY: `k` lies on this block's line and continues a run.
                        k = unsafe { *self.links.at(k as usize) };
                    }
                    self.plain_look::<MEASURE>(r, &self.records[entry.last as usize], back);
                    *entry = entry.after(stamp, r.plane, i, r.flags);
                    served += 1;
                } else {
                    // The run met last looks ahead at `i`; what it leaves uncovered of
                    // the line is seen past it when the next run comes.
                    self.run_looks::<MEASURE>((entry.start, entry.last), i, 1.0, None);
                    // The run before it saw this run's first voxel: where that voxel
                    // leaves the line uncovered, it sees `i`.
                    self.run_looks::<MEASURE>(
                        (entry.before_start, entry.before),
                        i,
                        0.0,
                        Some((entry.first, entry.last)),
                    );
                    if self.turns_back(i, back, i, entry.last) {
                        self.own_look::<MEASURE>(i, back, i);
                    } else {
                        self.look_through::<MEASURE>(
                            i,
                            back,
                            entry.last,
                            entry.before,
                            entry.first,
                        );
                    }
                    *entry = entry.after(stamp, r.plane, i, r.flags);
                }
                if !MEASURE && r.flags & CURVED != 0 {
                    curved_runs.push((ke * self.width + kf, i));
                }
            }
        }
        self.visits.add(all, served);
        if !MEASURE {
            for (k, i) in curved_runs {
                let entry = &table[k];
                if entry.first == i {
                    // Still the line's last run: what it covers of the line the run
                    // before passes is seen; the rest escapes, which only measuring counts.
                    let before = (entry.before_start, entry.before);
                    self.run_looks::<MEASURE>(before, NONE, 0.0, Some((i, entry.last)));
                }
                if entry.last == i {
                    // The line's last voxel: its run's voxels whose line turns behind
                    // their surface there see it (nothing else ahead counts unmeasured).
                    self.run_looks::<MEASURE>((entry.start, i), NONE, 1.0, None);
                }
            }
            return;
        }
        // The last run of each line looks ahead at nothing, and so does what the run
        // before it sees past it.
        for ke in 0..(lines.1 - lines.0) as usize {
            for kf in 0..self.width {
                let entry = &table[ke * self.width + kf];
                if entry.stamp != stamp {
                    continue;
                }
                self.run_looks::<MEASURE>((entry.start, entry.last), NONE, 1.0, None);
                let before = (entry.before_start, entry.before);
                self.run_looks::<MEASURE>(before, NONE, 0.0, Some((entry.first, entry.last)));
            }
        }
    }

    /// Every voxel of the run from `start` to `last` (none for `NONE`) looks ahead at `seen`:
    /// with weight `through` when `through_voxel` is `None` (the look's uncovered part
    /// waits for the next run), else with the part of its line that voxel, the next run's
    /// first, left uncovered (and what `seen` leaves uncovered is dark); `Some(NONE)`
    /// when that first voxel covers every line through it, and nothing is looked at.
    #[inline(always)]
    fn run_looks<const MEASURE: bool>(
        &self,
        (start, last): (u32, u32),
        seen: u32,
        through: f32,
        through_voxel: Option<(u32, u32)>,
    ) {
        if through_voxel.is_some_and(|(q, _)| q == NONE) {
            return; // the first voxel covers every line through it
        }
        let ahead = self.unit;
        let mut k = last;
        while k != NONE {
            match through_voxel {
                None if self.turns_back(k, ahead, last, seen) => {
                    self.own_look::<MEASURE>(k, ahead, last);
                }
                None => {
                    self.look::<MEASURE>(k, ahead, seen, through, true);
                }
                // Its look ahead saw its own surface: nothing passed.
                Some((q, _)) if self.turns_back(k, ahead, last, q) => {}
                Some((q, far)) => {
                    let t = self.uncovered::<MEASURE>(k, ahead, q);
                    if t > 0.0 {
                        if self.closed(k, ahead, q, far, seen) {
                            self.close::<MEASURE>(k, ahead, q, t);
                        } else {
                            self.look_last::<MEASURE>(k, ahead, seen, t);
                        }
                    }
                }
            }
            if k == start {
                break;
            }
            // SAFETY: `k` lies on this block's line, and continues a run: its link is set.
            k = unsafe { *self.links.at(k as usize) };
        }
    }

    /// Voxel `i` looks along `view` at `seen` and, through the part of the line `seen`
    /// leaves uncovered, at `past`.
    #[inline(always)]
    fn look_through<const MEASURE: bool>(
        &self,
        i: u32,
        view: Vec3,
        seen: u32,
        past: u32,
        far: u32,
    ) {
        let t = self.look::<MEASURE>(i, view, seen, 1.0, true);
        if t > 0.0 {
            if self.closed(i, view, seen, far, past) {
                self.close::<MEASURE>(i, view, seen, t);
            } else {
                self.look_last::<MEASURE>(i, view, past, t);
            }
        }
    }

    /// Whether the part of receiver `i`'s line along `view` that passes curved voxel `q`
    /// is covered by `q`'s run instead (see [`Prepared::curved_closed`]): the run's far
    /// end is `far` (`NONE` when the table did not keep it: covered), and `beyond` the
    /// next voxel met on the line (`NONE`: none).
    #[inline]
    fn closed(&self, i: u32, view: Vec3, q: u32, far: u32, beyond: u32) -> bool {
        if q == NONE || self.records[q as usize].flags & CURVED == 0 {
            return false;
        }
        if far == NONE {
            return true;
        }
        let (r, rq, rf) = (
            &self.records[i as usize],
            &self.records[q as usize],
            &self.records[far as usize],
        );
        let d = self.frame.d;
        let step = (rf.pos[d] as i64 - r.pos[d] as i64).signum();
        let exit = self.frame.next(rf.pos.map(i64::from), step);
        let exit_empty = beyond == NONE || self.records[beyond as usize].pos.map(i64::from) != exit;
        let side = usize::from(r.normal.dot(view) < 0.0);
        let own = self.same_smooth(r, rq);
        let (_, _, front) = curved_side(rq, surface_point(r, side, rq), -view, own, || [0.0; 3]);
        let run_end = rf.run_end(self.smooth(rf));
        run_covers(self.smooth(rq), run_end, exit, exit_empty, front)
    }

    /// Whether curved receiver `i`'s line along `view` turns behind its surface where it
    /// leaves its own run, whose far end that way is `end` (`NONE`: not kept), the next
    /// voxel met being `next` (see [`crate::transport::curved`], Own run).
    #[inline(always)]
    fn turns_back(&self, i: u32, view: Vec3, end: u32, next: u32) -> bool {
        let r = &self.records[i as usize];
        r.flags & CURVED != 0 && end != NONE && self.curved_turns_back(r, view, end, next)
    }

    /// [`Self::turns_back`] for curved receiver `r`, out of line: the rare case.
    #[inline(never)]
    fn curved_turns_back(&self, r: &Record, view: Vec3, end: u32, next: u32) -> bool {
        let re = &self.records[end as usize];
        if re.flags & CURVED == 0 || self.smooth(re) != self.smooth(r) {
            return false;
        }
        // Representatives run up their dominant axis: ahead is up the slices.
        let step = if view.dot(self.unit) > 0.0 { 1 } else { -1 };
        let exit = self.frame.next(re.pos.map(i64::from), step);
        let exit_empty = next == NONE || self.records[next as usize].pos.map(i64::from) != exit;
        let side = usize::from(r.normal.dot(view) < 0.0);
        let run_end = re.run_end(self.smooth(re));
        turns_back(run_end, exit, exit_empty, side)
    }

    /// Receiver `i` gathers its line along `view` from the side facing it of `end`, its
    /// own run's far end, where the line turns behind the surface (a black back: dark).
    #[inline]
    fn own_look<const MEASURE: bool>(&self, i: u32, view: Vec3, end: u32) {
        let r = &self.records[i as usize];
        let c = r.normal.dot(view);
        if r.flags & BACKING != 0 || c == 0.0 {
            return;
        }
        let side = usize::from(c < 0.0);
        let w = c.abs() * self.weight;
        let re = &self.records[end as usize];
        let shows = side == 0 || re.flags & TWO_SIDED != 0;
        let seen = shows.then(|| {
            let v = if side == 0 {
                re.front
            } else {
                self.back_sent(re)
            };
            (v, 2 * re.voxel as usize + side)
        });
        self.gather_whole::<MEASURE>(i, side, seen, w);
    }

    /// What the back of two-sided voxel `q` shows this pass (a backing voxel its
    /// surface's), from the pass's values: the records carry only the front's, the side
    /// nearly every look sees. Unused with several light groups, whose colours travel
    /// beside the records.
    #[inline(never)]
    fn back_sent(&self, q: &Record) -> [f32; 3] {
        if self.groups.is_some() {
            return [0.0; 3];
        }
        let owner = match self.prep.proxy[q.voxel as usize] {
            NONE => q.voxel as usize,
            p => p as usize,
        };
        self.values[2 * owner + 1]
    }

    /// Receiver side `(i, side)` gathers `w` of radiosity `v` from side `k` of the voxel it
    /// sees, over the whole of that part of its line (`None`: a black back, dark).
    #[inline]
    fn gather_whole<const MEASURE: bool>(
        &self,
        i: u32,
        side: usize,
        seen: Option<([f32; 3], usize)>,
        w: f32,
    ) {
        match seen {
            Some((v, k)) => match &self.groups {
                None => {
                    let a = self.light_of(i, side);
                    a[0] += v[0] * w;
                    a[1] += v[1] * w;
                    a[2] += v[2] * w;
                }
                Some(groups) => groups.add(2 * self.voxel(i) + side, Source::Side(k), w),
            },
            None => {
                if MEASURE {
                    // SAFETY: voxel `i` lies on a line of this block; allocated while
                    // measuring.
                    unsafe { self.dark.at(self.voxel(i))[side] += w };
                }
            }
        }
    }

    /// Receiver `i` gathers `through` of its line along `view` from `seen`, met past a run
    /// and looked past no further: a curved voxel there covers all of that part (what it
    /// passes would meet the surface again), anything else as a look.
    #[inline(always)]
    fn look_last<const MEASURE: bool>(&self, i: u32, view: Vec3, seen: u32, through: f32) {
        if seen != NONE && self.records[seen as usize].flags & CURVED != 0 {
            self.close::<MEASURE>(i, view, seen, through);
        } else {
            self.look::<MEASURE>(i, view, seen, through, false);
        }
    }

    /// Receiver `i` gathers `through` of its line along `view` from curved voxel `q`,
    /// whose run covers that part (dark when it sees `q`'s black back).
    #[inline]
    fn close<const MEASURE: bool>(&self, i: u32, view: Vec3, q: u32, through: f32) {
        let r = &self.records[i as usize];
        let c = r.normal.dot(view);
        if r.flags & BACKING != 0 || c == 0.0 {
            return;
        }
        let side = usize::from(c < 0.0);
        let w = c.abs() * self.weight * through;
        let rq = &self.records[q as usize];
        let own = self.same_smooth(r, rq);
        let back = || self.back_sent(rq);
        let (q_side, v, front) = curved_side(rq, surface_point(r, side, rq), -view, own, back);
        let shows = front || rq.flags & TWO_SIDED != 0;
        let seen = shows.then(|| (v, 2 * rq.voxel as usize + q_side));
        self.gather_whole::<MEASURE>(i, side, seen, w);
    }

    /// The fast tier's look: plain receiver `rp` (a record) looks along `view` at plain
    /// voxel `rq`, which covers all of the line (a plain voxel is not
    /// [`PARTIAL`](super::record::PARTIAL)). The same sums as [`Self::look`] there, with
    /// no branch on the rare cases.
    #[inline(always)]
    fn plain_look<const MEASURE: bool>(&self, rp: &Record, rq: &Record, view: Vec3) {
        let c = rp.normal.dot(view);
        if c == 0.0 {
            return;
        }
        let side = usize::from(c < 0.0);
        let w = c.abs() * self.weight;
        match seen_plain(rp, side, rq, -view, || self.back_sent(rq)) {
            Some((_, v)) => {
                // As `look` with a plain voxel's coverage, 1: the same sums (a product by 1
                // is exact), and nothing dark to add (adding 0 leaves a weight as it is).
                // SAFETY: the receiver lies on a line of this block, which alone writes its
                // sides; the gather allocates them with a single group.
                let a = unsafe { self.light.at(2 * rp.voxel as usize + side) };
                a[0] += v[0] * w;
                a[1] += v[1] * w;
                a[2] += v[2] * w;
            }
            None => {
                if MEASURE {
                    // SAFETY: as in `look`.
                    unsafe { self.dark.at(rp.voxel as usize)[side] += w };
                }
            }
        }
    }

    /// What receiver side `(i, side)` gathers this pass, with a single light group.
    #[inline(always)]
    #[allow(clippy::mut_from_ref)]
    fn light_of(&self, i: u32, side: usize) -> &mut [f32; 3] {
        // SAFETY: voxel `i` lies on a line of this block, which alone writes its sides;
        // the gather allocates them with a single group.
        unsafe { self.light.at(2 * self.voxel(i) + side) }
    }

    /// The scene's index of the voxel whose record is `records[j]`.
    #[inline(always)]
    fn voxel(&self, j: u32) -> usize {
        self.records[j as usize].voxel as usize
    }

    /// Whether the voxels of records `a` and `b` lie on one curved smooth surface.
    #[inline]
    fn same_smooth(&self, a: &Record, b: &Record) -> bool {
        self.prep.same_smooth(a.voxel as usize, b.voxel as usize)
    }

    /// The curved smooth surface of the voxel of record `r` (`NONE`: none).
    #[inline]
    fn smooth(&self, r: &Record) -> u32 {
        self.prep.smooth[r.voxel as usize]
    }

    /// Whether record `r`, met next on a line, continues the run of the line's last voxel
    /// `last` on one curved smooth surface (see [`crate::voxels::smooth_surface::smooth_link`]).
    #[inline]
    fn smooth_linked(&self, last: u32, r: &Record) -> bool {
        let q = &self.records[last as usize];
        let d = self.frame.d;
        crate::voxels::smooth_surface::smooth_link(
            (self.smooth(q), q.pos[d] as u32, q.normal),
            (self.smooth(r), r.pos[d] as u32, r.normal),
        )
    }

    /// What receiver `i` sees of voxel `seen` (not `NONE`) along `view`: its receiving
    /// side and cosine, and the radiosity, coverage and part seeing past that `seen`
    /// shows it (`None`: black). `None` when `i` does not receive (a backing voxel, or
    /// `view` in its plane).
    #[inline(always)]
    #[allow(clippy::type_complexity)]
    fn sight(
        &self,
        i: u32,
        view: Vec3,
        seen: u32,
    ) -> Option<(usize, f32, Option<([f32; 3], f32, f32, Source)>)> {
        let r = &self.records[i as usize];
        if r.flags & BACKING != 0 {
            return None; // a backing voxel takes its surface's light
        }
        let c = r.normal.dot(view);
        let (side, cos) = if c > 0.0 {
            (0, c)
        } else if c < 0.0 {
            (1, -c)
        } else {
            return None;
        };
        if seen == NONE {
            return Some((side, cos, None));
        }
        let q = &self.records[seen as usize];
        let light = -view;
        let shown = if q.flags & CURVED != 0 {
            let own = self.same_smooth(r, q);
            let back = || self.back_sent(q);
            let (q_side, v, cover, past, _) = seen_curved(r, side, q, light, own, back);
            Some((v, cover, past, Source::Side(2 * q.voxel as usize + q_side)))
        } else if q.flags & (EDGE | RIM) != 0 {
            let black_back = side == 1 && r.flags & TWO_SIDED == 0;
            self.prep
                .seen_from(
                    q.voxel as usize,
                    light,
                    surface_point(r, side, q),
                    black_back,
                    false, // an edge or a rim, never curved
                )
                .map(|shown| {
                    let v = match self.groups {
                        None => shown.radiosity(self.values),
                        Some(_) => [0.0; 3], // each group's, as it is added
                    };
                    (v, shown.cover, shown.past, Source::Shown(shown))
                })
        } else {
            let cover = self.prep.coverage[q.voxel as usize];
            seen_plain(r, side, q, light, || self.back_sent(q))
                .map(|(q_side, v)| (v, cover, 0.0, Source::Side(2 * q.voxel as usize + q_side)))
        };
        Some((side, cos, shown))
    }

    /// How far along `view` receiver side `(i, side)` meets voxel `q`'s plane, voxels
    /// (infinite for a plane along the line).
    #[inline]
    fn distance(&self, i: u32, side: usize, q: u32, view: Vec3) -> f32 {
        let (r, q) = (&self.records[i as usize], &self.records[q as usize]);
        let height = q.normal.dot(surface_point(r, side, q)) + q.height[0];
        let along = q.normal.dot(view).abs();
        if along < 1e-6 {
            f32::INFINITY
        } else {
            (height / along).abs()
        }
    }

    /// The part of receiver `i`'s line along `view` that voxel `q` leaves uncovered: none
    /// when `q` lies beyond a distance-limited occlusion's reach, whose look counted the
    /// whole line open already.
    #[inline]
    fn uncovered<const MEASURE: bool>(&self, i: u32, view: Vec3, q: u32) -> f32 {
        match self.sight(i, view, q) {
            Some((side, _, Some((_, _, past, _)))) => {
                let far = MEASURE
                    && self
                        .prep
                        .ao_reach
                        .is_some_and(|reach| self.distance(i, side, q, view) > reach);
                if far { 0.0 } else { past }
            }
            _ => 0.0,
        }
    }

    /// Voxel `i`, on one of this block's lines, gathers along `view` from voxel `seen`
    /// (`NONE`: nothing is seen, the light escapes), with `through` of the line's weight.
    /// Returns the weight of the part of the line that `seen` leaves uncovered when
    /// `passes` (the caller looks past it), else counts that part dark and returns 0.
    #[inline(always)]
    fn look<const MEASURE: bool>(
        &self,
        i: u32,
        view: Vec3,
        seen: u32,
        through: f32,
        passes: bool,
    ) -> f32 {
        let Some((side, cos, shown)) = self.sight(i, view, seen) else {
            return 0.0;
        };
        let w = cos * self.weight * through;
        // A distance-limited occlusion counts what lies beyond its reach as open; only
        // the measuring gather (the occlusion's one pass) pays for the test.
        let far = MEASURE
            && seen != NONE
            && self
                .prep
                .ao_reach
                .is_some_and(|reach| self.distance(i, side, seen, view) > reach);
        // SAFETY: voxel `i` lies on a line of this block; only dereferenced while
        // measuring, when it is allocated.
        let dark = || unsafe { self.dark.at(self.voxel(i)) };
        if seen == NONE || far {
            if MEASURE {
                // SAFETY: as `dark`.
                unsafe { self.escape.at(self.voxel(i))[side] += w };
                if !self.sky.0.is_null() {
                    let sky = if view.dot(self.unit) > 0.0 {
                        self.sky_ahead
                    } else {
                        self.sky_back
                    };
                    // SAFETY: as `dark`; non-null only while measuring with a sky.
                    let a = unsafe { self.sky.at(2 * self.voxel(i) + side) };
                    for c in 0..3 {
                        a[c] += sky[c] * w;
                    }
                }
            }
            return 0.0;
        }
        match shown {
            None => {
                if MEASURE {
                    dark()[side] += w;
                }
                0.0
            }
            Some((v, cover, past, source)) => {
                // As in `PassSums::add_near`: of the uncovered part, `past` sees past
                // `seen` and the rest is dark.
                match &self.groups {
                    None => {
                        let a = self.light_of(i, side);
                        a[0] += v[0] * w * cover;
                        a[1] += v[1] * w * cover;
                        a[2] += v[2] * w * cover;
                    }
                    Some(groups) => groups.add(2 * self.voxel(i) + side, source, w * cover),
                }
                let passed = if passes { past } else { 0.0 };
                if MEASURE {
                    dark()[side] += w * (1.0 - cover - passed).max(0.0);
                }
                through * passed
            }
        }
    }
}
