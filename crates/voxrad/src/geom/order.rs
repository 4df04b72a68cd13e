//! Traversal orders that list every line's voxels in order, with no sort per direction.
//!
//! A naive line meets each slice `x_d = t` of its dominant axis once, and its voxels' `x_d`
//! strictly increase along the direction's representative. So walking the voxels slice by
//! slice along `d` (ascending for `+sigma`, descending for `-sigma`) visits every line's voxels
//! in line order, whatever the order inside a slice. Three slice orders, one per axis, serve
//! every direction; each is built once by a counting sort, O(N + side).

/// Voxel indices grouped by slice along one axis.
#[derive(Clone, Debug)]
pub struct SliceOrder {
    /// Voxel indices, slice by slice.
    pub voxels: Vec<u32>,
    /// `voxels[starts[t]..starts[t + 1]]` are the voxels of slice `t`.
    pub starts: Vec<u32>,
}

impl SliceOrder {
    /// Group voxels by their coordinate on `axis` (stable: keeps the input order in a slice).
    pub fn new(positions: &[[u32; 3]], axis: usize, len: u32) -> SliceOrder {
        SliceOrder::by_slice(positions.len(), len, |i| positions[i][axis])
    }

    /// Group voxels `0..n` by their slice `slice(i)`, below `len` (stable). A counting
    /// sort: O(n + len), with no copy of the positions.
    pub fn by_slice(n: usize, len: u32, slice: impl Fn(usize) -> u32) -> SliceOrder {
        let mut starts = vec![0u32; len as usize + 1];
        for i in 0..n {
            starts[slice(i) as usize + 1] += 1;
        }
        for t in 0..len as usize {
            starts[t + 1] += starts[t];
        }
        let mut fill = starts.clone();
        let mut voxels = vec![0u32; n];
        for i in 0..n {
            let slot = &mut fill[slice(i) as usize];
            voxels[*slot as usize] = i as u32;
            *slot += 1;
        }
        SliceOrder { voxels, starts }
    }

    /// Number of slices.
    pub fn slices(&self) -> usize {
        self.starts.len() - 1
    }

    /// Voxel indices of slice `t`.
    #[inline]
    pub fn slice(&self, t: usize) -> &[u32] {
        &self.voxels[self.starts[t] as usize..self.starts[t + 1] as usize]
    }
}

/// The three slice orders of a voxel set.
#[derive(Clone, Debug)]
pub struct Orders {
    /// One slice order per dominant axis: `by_axis[d]` for directions dominant along `d`.
    pub by_axis: [SliceOrder; 3],
}

impl Orders {
    /// The slice orders of voxels at `positions` (sorted lexicographically) on a grid of `dims`.
    pub fn new(positions: &[[u32; 3]], dims: [u32; 3]) -> Orders {
        Orders {
            by_axis: [0, 1, 2].map(|a| SliceOrder::new(positions, a, dims[a])),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geom::lines::LineFrame;
    use proptest::prelude::*;
    use std::collections::HashMap;

    proptest! {
        /// Walking the slice order of the dominant axis lists each line's voxels in the order
        /// of the direction, and every voxel exactly once.
        #[test]
        fn traversal_lists_each_line_in_order(
            sigma in prop::array::uniform3(-20i32..=20).prop_filter("non-zero", |v| *v != [0, 0, 0]),
            set in prop::collection::hash_set(prop::array::uniform3(0u32..12), 1..300),
        ) {
            let positions: Vec<[u32; 3]> = set.into_iter().collect();
            let orders = Orders::new(&positions, [12, 12, 12]);
            let frame = LineFrame::new(sigma);
            let order = &orders.by_axis[frame.d];
            let mut lines: HashMap<(i64, i64), Vec<i64>> = HashMap::new();
            let mut visited = vec![0u32; positions.len()];
            for t in 0..order.slices() {
                for &i in order.slice(t) {
                    let p = positions[i as usize].map(|c| c as i64);
                    lines.entry(frame.key(p)).or_default().push(p[frame.d]);
                    visited[i as usize] += 1;
                }
            }
            prop_assert!(visited.iter().all(|&v| v == 1));
            for (key, ts) in &lines {
                prop_assert!(ts.windows(2).all(|w| w[0] < w[1]), "line {:?} out of order", key);
                // And each listed voxel really is on that line, in that slice.
                for &t in ts {
                    let p = frame.point(*key, t);
                    prop_assert!(positions.contains(&p.map(|c| c as u32)));
                }
            }
        }
    }
}
