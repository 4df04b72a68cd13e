//! What one pass accumulates per voxel side, and how passes are added.

use rayon::prelude::*;

use crate::transport::shown::Shown;

/// What a pass accumulates.
#[derive(Clone, Copy)]
pub(crate) enum Mode<'a> {
    /// Each receiving side gathers `values[sender] x coverage x weight`.
    Gather(&'a [[f32; 3]]),
    /// Each sender collects `weights[receiver] x coverage x weight`.
    Scatter(&'a [f32]),
}

/// The sums of one pass over the directions, per voxel side: what a worker of a shared
/// solve sends to be combined (see [`WorkShare`](crate::transport::hooks::WorkShare)).
#[derive(Clone, Debug, PartialEq)]
pub struct PassSums {
    /// Gathered values (Gather).
    pub(crate) acc: Vec<[f32; 3]>,
    /// Collected weights (Scatter).
    pub(crate) col: Vec<f32>,
    /// Weight of the directions through which nothing is seen.
    ///
    /// This, `dark` and `sky` do not change between passes over one direction set: the
    /// line sweep measures them in its first pass only and leaves them empty in the
    /// passes after it, whose callers keep the first's. Every worker of a shared solve
    /// leaves the same ones empty.
    pub(crate) escape: Vec<f32>,
    /// Weight of the directions in which a black back face is seen.
    pub(crate) dark: Vec<f32>,
    /// The sky's light through the directions in which nothing is seen, weighted as
    /// `acc` (before the receivers' scales); empty without a sky.
    pub(crate) sky: Vec<[f32; 3]>,
}

impl PassSums {
    /// Zero sums for `sides` voxel sides.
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

    /// Every number of these sums as flat arrays, in a fixed order (gathered light,
    /// collected weights, escape, dark, sky): what a combiner sends and adds. Some may be
    /// empty (a gather collects no weights, a scene without a sky has no sky sums), the
    /// same ones on every worker of one solve.
    pub fn arrays(&self) -> [&[f32]; 5] {
        [
            self.acc.as_flattened(),
            &self.col,
            &self.escape,
            &self.dark,
            self.sky.as_flattened(),
        ]
    }

    /// [`arrays`](Self::arrays), to write into (a combiner's received sums).
    pub fn arrays_mut(&mut self) -> [&mut [f32]; 5] {
        [
            self.acc.as_flattened_mut(),
            &mut self.col,
            &mut self.escape,
            &mut self.dark,
            self.sky.as_flattened_mut(),
        ]
    }

    /// Add `other`'s sums to these, number by number: combining workers' sums in one
    /// fixed order gives every worker the same result.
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
    pub(crate) fn add_sky(&mut self, k: usize, sides: usize, seen: [f32; 3], w: f32) {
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
    pub(crate) fn add(&mut self, k: usize, seen: Option<Option<Shown>>, w: f32, mode: Mode) {
        let past = self.add_near(k, seen, w, mode);
        self.dark[k] += past;
    }

    /// As [`add`](Self::add), for the first voxel met on the line: returns the weight of
    /// the part of the line the sender leaves uncovered, which sees past it (the caller
    /// adds what it meets there, or counts it as escaping).
    #[inline]
    pub(crate) fn add_near(
        &mut self,
        k: usize,
        seen: Option<Option<Shown>>,
        w: f32,
        mode: Mode,
    ) -> f32 {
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
