//! Which texels of a lightmap each triangle covers, and where on the triangle each
//! texel's value is read: a conservative rasteriser in texture space.
//!
//! Every texel whose square touches a triangle belongs to it, not only those whose centre
//! lies inside: an engine's bilinear filter reads the texels around an island's edge, and
//! a texel half outside its triangle must still hold that surface's light. Such a texel
//! is read at the point of the triangle nearest its centre.

use glam::DVec2;

/// Where a texel is read: a triangle of the part (its index in the part) and the
/// barycentric weights of its corners.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct TexelPoint {
    pub triangle: u32,
    pub weights: [f64; 3],
}

/// The texels of one lightmap that lie on its triangles.
pub(crate) struct Coverage {
    pub width: u32,
    pub height: u32,
    /// Per texel, row-major from the top, where it is read; `None` off every island.
    pub texels: Vec<Option<TexelPoint>>,
    /// Texels whose centre lies well inside two triangles: overlapping texture
    /// coordinates, which cannot hold two surfaces' light.
    pub overlapped: usize,
}

impl Coverage {
    /// Texels on an island.
    pub(crate) fn covered(&self) -> usize {
        self.texels.iter().filter(|t| t.is_some()).count()
    }
}

/// A centre this far inside two triangles (in barycentric weight) counts as an overlap:
/// triangles sharing an edge both claim the centres on it.
const OVERLAP_MARGIN: f64 = 1e-3;

/// Rasterise triangles given by their corners' texture coordinates (`[0, 1]`, origin at
/// the top left) into a `width` x `height` lightmap.
pub(crate) fn rasterise(uvs: &[[[f32; 2]; 3]], width: u32, height: u32) -> Coverage {
    let (w, h) = (width as usize, height as usize);
    let mut texels: Vec<Option<TexelPoint>> = vec![None; w * h];
    // Per texel, the distance (texels) from its centre to the triangle it is read on;
    // the nearest triangle wins, one containing the centre at 0.
    let mut distance = vec![f64::INFINITY; w * h];
    let mut inside = vec![false; w * h];
    let mut overlapped = 0;
    for (t, uv) in uvs.iter().enumerate() {
        let corners = uv.map(|[u, v]| DVec2::new(f64::from(u) * w as f64, f64::from(v) * h as f64));
        let [a, b, c] = corners;
        let area = (b - a).perp_dot(c - a);
        if !area.is_finite() || area.abs() <= 1e-12 {
            continue;
        }
        let lo = a.min(b).min(c).floor().max(DVec2::ZERO);
        let hi = a.max(b).max(c).ceil().min(DVec2::new(w as f64, h as f64));
        for y in lo.y as usize..hi.y as usize {
            for x in lo.x as usize..hi.x as usize {
                let centre = DVec2::new(x as f64 + 0.5, y as f64 + 0.5);
                let weights = barycentric(centre, corners, area);
                let k = y * w + x;
                let point = if weights.iter().all(|&l| l >= 0.0) {
                    if inside[k] && weights.iter().all(|&l| l > OVERLAP_MARGIN) {
                        overlapped += 1;
                    }
                    inside[k] |= weights.iter().all(|&l| l > OVERLAP_MARGIN);
                    Some((0.0, weights))
                } else if square_touches(centre, corners) {
                    let nearest = nearest_on_triangle(centre, corners);
                    Some((
                        nearest.distance(centre),
                        barycentric(nearest, corners, area).map(|l| l.clamp(0.0, 1.0)),
                    ))
                } else {
                    None
                };
                if let Some((d, weights)) = point {
                    if d < distance[k] {
                        distance[k] = d;
                        texels[k] = Some(TexelPoint {
                            triangle: t as u32,
                            weights,
                        });
                    }
                }
            }
        }
    }
    Coverage {
        width,
        height,
        texels,
        overlapped,
    }
}

/// The barycentric weights of `p` in the triangle `corners` of signed double area `area`.
fn barycentric(p: DVec2, [a, b, c]: [DVec2; 3], area: f64) -> [f64; 3] {
    let wa = (b - p).perp_dot(c - p) / area;
    let wb = (c - p).perp_dot(a - p) / area;
    [wa, wb, 1.0 - wa - wb]
}

/// Whether the texel square centred at `centre` (side 1) and the triangle overlap, by
/// the separating axes of both (the square's two, the triangle's three edge normals).
fn square_touches(centre: DVec2, corners: [DVec2; 3]) -> bool {
    let mut axes = vec![DVec2::X, DVec2::Y];
    for k in 0..3 {
        axes.push((corners[(k + 1) % 3] - corners[k]).perp());
    }
    axes.iter().all(|&axis| {
        let r = 0.5 * (axis.x.abs() + axis.y.abs());
        let s = corners.map(|p| axis.dot(p - centre));
        let (lo, hi) = (s[0].min(s[1]).min(s[2]), s[0].max(s[1]).max(s[2]));
        lo <= r && hi >= -r
    })
}

/// The point of the triangle nearest `p` (which lies outside it): the nearest of its
/// three edges' nearest points.
fn nearest_on_triangle(p: DVec2, corners: [DVec2; 3]) -> DVec2 {
    (0..3)
        .map(|k| {
            let (a, b) = (corners[k], corners[(k + 1) % 3]);
            let e = b - a;
            let t = ((p - a).dot(e) / e.length_squared()).clamp(0.0, 1.0);
            a + e * t
        })
        .min_by(|x, y| x.distance_squared(p).total_cmp(&y.distance_squared(p)))
        .unwrap_or(p)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_half_square_covers_its_texels_and_the_diagonal() {
        // The lower-left half of a 4 x 4 map: corners (0, 0), (0, 1), (1, 1) in uv.
        let coverage = rasterise(&[[[0.0, 0.0], [0.0, 1.0], [1.0, 1.0]]], 4, 4);
        for y in 0..4 {
            for x in 0..4 {
                let covered = coverage.texels[y * 4 + x].is_some();
                // Texels touching the diagonal u = v count (a corner on it too), those
                // wholly beyond it do not.
                assert_eq!(covered, x <= y + 1, "{x} {y}");
            }
        }
        // A texel straddling the diagonal is read on the triangle: weights in [0, 1].
        let t = coverage.texels[1].unwrap();
        assert!(t.weights.iter().all(|w| (0.0..=1.0).contains(w)));
        assert!((t.weights.iter().sum::<f64>() - 1.0).abs() < 1e-9);
        assert_eq!(coverage.overlapped, 0);
    }

    #[test]
    fn overlapping_triangles_are_counted() {
        let tri = [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]];
        let coverage = rasterise(&[tri, tri], 8, 8);
        assert!(coverage.overlapped > 10, "{}", coverage.overlapped);
        // Two triangles sharing an edge do not overlap.
        let other = [[1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];
        assert_eq!(rasterise(&[tri, other], 8, 8).overlapped, 0);
    }
}
