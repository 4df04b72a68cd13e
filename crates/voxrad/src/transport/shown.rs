//! What a receiver sees of the voxel it meets on its line.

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

    /// The radiosity of light group `group` of `groups` shown, from per-side `values`
    /// holding `groups` colours a side.
    #[inline]
    pub fn radiosity_of(&self, values: &[[f32; 3]], groups: usize, group: usize) -> [f32; 3] {
        let v = values[self.src * groups + group];
        match self.blend {
            None => v,
            Some((other, t)) => {
                let o = values[other * groups + group];
                [0, 1, 2].map(|c| v[c] * (1.0 - t) + o[c] * t)
            }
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
