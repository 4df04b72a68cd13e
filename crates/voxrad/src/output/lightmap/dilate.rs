//! Dilation: texels just off a lightmap's islands take their neighbours' light, so that
//! an engine's bilinear filter and mipmaps, which read across an island's edge, find the
//! surface's own light there rather than black.

/// What a texel holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Texel {
    /// Nothing: off every island and beyond the dilation.
    Empty,
    /// Light read on a triangle.
    Island,
    /// Light copied from the island next to it, `ring` texels away (1 is next to it).
    Dilated(u8),
}

/// Grow the islands of a `width`-wide map by `rings` texels: each round, every empty
/// texel next to a filled one (of the 8 around it) takes the mean of those.
pub(crate) fn dilate(texels: &mut [[f32; 3]], kinds: &mut [Texel], width: usize, rings: u8) {
    let height = texels.len() / width.max(1);
    for ring in 1..=rings {
        let mut grown = Vec::new();
        for y in 0..height {
            for x in 0..width {
                if kinds[y * width + x] != Texel::Empty {
                    continue;
                }
                let mut sum = [0.0f32; 3];
                let mut n = 0;
                for (dx, dy) in NEIGHBOURS {
                    let (nx, ny) = (x as i64 + dx, y as i64 + dy);
                    if nx < 0 || ny < 0 || nx >= width as i64 || ny >= height as i64 {
                        continue;
                    }
                    let k = ny as usize * width + nx as usize;
                    // Only texels filled before this round: a ring grows from the last.
                    if matches!(kinds[k], Texel::Island)
                        || matches!(kinds[k], Texel::Dilated(r) if r < ring)
                    {
                        for c in 0..3 {
                            sum[c] += texels[k][c];
                        }
                        n += 1;
                    }
                }
                if n > 0 {
                    grown.push((y * width + x, sum.map(|s| s / n as f32)));
                }
            }
        }
        for (k, value) in grown {
            texels[k] = value;
            kinds[k] = Texel::Dilated(ring);
        }
    }
}

const NEIGHBOURS: [(i64, i64); 8] = [
    (-1, -1),
    (0, -1),
    (1, -1),
    (-1, 0),
    (1, 0),
    (-1, 1),
    (0, 1),
    (1, 1),
];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn islands_grow_by_their_rings() {
        // One lit texel in the middle of a 7 x 7 map, grown by 2 rings.
        let (w, centre) = (7, 3 * 7 + 3);
        let mut texels = vec![[0.0; 3]; w * w];
        let mut kinds = vec![Texel::Empty; w * w];
        texels[centre] = [2.0, 4.0, 6.0];
        kinds[centre] = Texel::Island;
        dilate(&mut texels, &mut kinds, w, 2);
        for y in 0..w {
            for x in 0..w {
                let ring = (x as i64 - 3).abs().max((y as i64 - 3).abs());
                let k = y * w + x;
                match ring {
                    0 => assert_eq!(kinds[k], Texel::Island),
                    1 | 2 => {
                        assert_eq!(kinds[k], Texel::Dilated(ring as u8), "{x} {y}");
                        assert_eq!(texels[k], [2.0, 4.0, 6.0]);
                    }
                    _ => assert_eq!(kinds[k], Texel::Empty),
                }
            }
        }
    }
}
