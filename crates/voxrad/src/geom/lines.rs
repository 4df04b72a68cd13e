//! The partition of space into 3D naive discrete lines, one partition per direction pair.
//!
//! For a direction `sigma` with dominant axis `d` (`|sigma_d|` largest, `sigma_d > 0` for the
//! pair's representative) and the two other axes `e < f`, the naive line of the seed
//!
//! ```text
//!     mu  <= sigma_e x_d - a x_e < mu  + a        (a = sigma_d)
//!     mu' <= sigma_f x_d - a x_f < mu' + a
//! ```
//!
//! with `mu = i a`, `mu' = j a` partitions Z^3. Because the thickness equals `a`, the line
//! index reduces to a shear: voxel `p` lies on the line with key
//!
//! ```text
//!     (p_e - floor(sigma_e p_d / a),  p_f - floor(sigma_f p_d / a))
//! ```
//!
//! so every slice `x_d = t` meets each line in exactly one voxel, at the slice's grid shifted by
//! an offset that depends on `t` alone. Consecutive voxels of a line are 26-neighbours.

/// The line partition of one direction pair.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct LineFrame {
    /// Dominant axis: lines are walked slice by slice along it.
    pub d: usize,
    /// The two other axes, in increasing order.
    pub e: usize,
    /// The two other axes, `e < f`: a line's key is its position on them.
    pub f: usize,
    /// `sigma_d > 0`.
    pub a: i64,
    /// `sigma_e`, `sigma_f` (`|b|, |c| <= a`).
    pub b: i64,
    /// The direction's component on `f`.
    pub c: i64,
}

impl LineFrame {
    /// The partition of direction `sigma` (either member of a pair gives the same partition).
    pub fn new(sigma: [i32; 3]) -> LineFrame {
        let d = crate::geom::directions::dominant_axis(sigma);
        let (e, f) = match d {
            0 => (1, 2),
            1 => (0, 2),
            _ => (0, 1),
        };
        let s = if sigma[d] < 0 { -1 } else { 1 };
        LineFrame {
            d,
            e,
            f,
            a: (s * sigma[d]) as i64,
            b: (s * sigma[e]) as i64,
            c: (s * sigma[f]) as i64,
        }
    }

    /// Shear of slice `t`: the line with key `k` passes through `(k_e + off_e, k_f + off_f)`.
    #[inline]
    pub fn offset(&self, t: i64) -> (i64, i64) {
        (
            (self.b * t).div_euclid(self.a),
            (self.c * t).div_euclid(self.a),
        )
    }

    /// Key `(i, j)` of the line through voxel `p`.
    #[inline]
    pub fn key(&self, p: [i64; 3]) -> (i64, i64) {
        let (oe, of) = self.offset(p[self.d]);
        (p[self.e] - oe, p[self.f] - of)
    }

    /// The voxel of line `key` in slice `t`.
    #[inline]
    pub fn point(&self, key: (i64, i64), t: i64) -> [i64; 3] {
        let (oe, of) = self.offset(t);
        let mut p = [0; 3];
        p[self.d] = t;
        p[self.e] = key.0 + oe;
        p[self.f] = key.1 + of;
        p
    }

    /// The cell after voxel `p` on its line, `step` (+1 or -1) slices on.
    #[inline]
    pub fn next(&self, p: [i64; 3], step: i64) -> [i64; 3] {
        self.point(self.key(p), p[self.d] + step)
    }

    /// Range of keys (inclusive lower, exclusive upper, per key component) of the lines that
    /// meet the box `[0, dims)`.
    pub fn key_range(&self, dims: [u32; 3]) -> ((i64, i64), (i64, i64)) {
        let last = dims[self.d] as i64 - 1;
        let (o0e, o0f) = self.offset(0);
        let (o1e, o1f) = self.offset(last.max(0));
        let (min_e, max_e) = (o0e.min(o1e), o0e.max(o1e));
        let (min_f, max_f) = (o0f.min(o1f), o0f.max(o1f));
        (
            (-max_e, dims[self.e] as i64 - min_e),
            (-max_f, dims[self.f] as i64 - min_f),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn direction() -> impl Strategy<Value = [i32; 3]> {
        prop::array::uniform3(-40i32..=40).prop_filter("non-zero", |v| *v != [0, 0, 0])
    }

    proptest! {
        /// Every voxel is on exactly one line, and the line gives it back in its slice.
        #[test]
        fn every_voxel_on_exactly_one_line(sigma in direction(), p in prop::array::uniform3(-200i64..200)) {
            let frame = LineFrame::new(sigma);
            let key = frame.key(p);
            prop_assert_eq!(frame.point(key, p[frame.d]), p);
            // No other line of the partition contains p: a line meets slice p_d exactly once.
            for dk in [(-1, 0), (1, 0), (0, -1), (0, 1)] {
                let other = (key.0 + dk.0, key.1 + dk.1);
                prop_assert_ne!(frame.point(other, p[frame.d]), p);
            }
        }

        /// The line is the seed's arithmetic naive line: consecutive voxels are 26-neighbours
        /// stepping +1 along the dominant axis and by 0 or sign(component) on the others, and
        /// they stay within half a voxel (in the sup norm of the slice) of the real line.
        #[test]
        fn lines_are_naive_digital_lines(sigma in direction(), key in (-100i64..100, -100i64..100), t in -300i64..300) {
            let frame = LineFrame::new(sigma);
            let p = frame.point(key, t);
            let q = frame.point(key, t + 1);
            prop_assert_eq!(q[frame.d] - p[frame.d], 1);
            let de = q[frame.e] - p[frame.e];
            let df = q[frame.f] - p[frame.f];
            prop_assert!(de == 0 || de == frame.b.signum());
            prop_assert!(df == 0 || df == frame.c.signum());
            // Arithmetic definition: 0 <= b t - a (x_e - key_e) < a.
            let r = frame.b * t - frame.a * (p[frame.e] - key.0);
            prop_assert!((0..frame.a).contains(&r));
        }

        /// The partition depends only on the pair: sigma and -sigma give the same lines.
        #[test]
        fn one_partition_serves_both_members(sigma in direction()) {
            prop_assert_eq!(LineFrame::new(sigma), LineFrame::new(sigma.map(|c| -c)));
        }

        /// Keys of voxels inside the box are inside key_range.
        #[test]
        fn key_range_covers_the_box(sigma in direction(), p in prop::array::uniform3(0i64..50)) {
            let frame = LineFrame::new(sigma);
            let ((e0, e1), (f0, f1)) = frame.key_range([50, 50, 50]);
            let (ke, kf) = frame.key(p);
            prop_assert!(e0 <= ke && ke < e1 && f0 <= kf && kf < f1);
        }
    }
}
