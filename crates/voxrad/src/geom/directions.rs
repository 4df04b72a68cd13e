//! The discrete sphere of directions and its direction factors.
//!
//! The directions are the integer vectors of the arithmetic sphere of radius `R`,
//! `{ v in Z^3 : R - 1/2 <= |v| < R + 1/2 }`, i.e. `R^2 - R + 1 <= |v|^2 <= R^2 + R` in
//! integers. No two of them are parallel (for `R >= 2`), and the set is symmetric under the
//! 48 axis permutations and sign flips, so it splits into pairs `{sigma, -sigma}`, and one
//! line partition serves each pair.
//!
//! The direction factor `A(sigma)` is the solid angle of the spherical Voronoi cell of
//! `sigma`: the part of the unit sphere closer to `sigma` than to any other direction. It is
//! measured by integrating over a fine cube map whose texel solid angles are exact, so the
//! factors sum to `4 pi` up to float rounding.

use glam::DVec3;

use crate::base::limits::MAX_DIRECTIONS;
use rayon::prelude::*;

/// One direction of the discrete sphere.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Direction {
    /// The integer vector (a voxel of the discrete sphere).
    pub v: [i32; 3],
    /// `v / |v|`.
    pub unit: DVec3,
    /// Direction factor: the solid angle this direction carries (steradians).
    pub factor: f64,
}

/// The directions of the discrete sphere, as pairs `{sigma, -sigma}`.
///
/// Each pair is stored once, by its representative: the vector whose dominant component
/// (largest magnitude, lowest axis on ties) is positive. `A(-sigma) = A(sigma)` by symmetry.
#[derive(Clone, Debug)]
pub struct DirectionSet {
    /// Radius `R` of the arithmetic sphere (0 for a set made by hand, as the sun's line).
    pub radius: u32,
    /// One direction per pair `{sigma, -sigma}`.
    pub pairs: Vec<Direction>,
}

/// Whether `v` lies on the arithmetic sphere of radius `r`.
fn on_sphere(v: [i64; 3], r: i64) -> bool {
    let n2 = v[0] * v[0] + v[1] * v[1] + v[2] * v[2];
    n2 > r * r - r && n2 <= r * r + r
}

/// Number of integer points with `|v|^2 <= m`.
fn ball_count(m: i64) -> u64 {
    if m < 0 {
        return 0;
    }
    let r = (m as f64).sqrt() as i64 + 1;
    let mut count = 0u64;
    for x in -r..=r {
        for y in -r..=r {
            let rest = m - x * x - y * y;
            if rest < 0 {
                continue;
            }
            let mut z = (rest as f64).sqrt() as i64;
            while z * z > rest {
                z -= 1;
            }
            while (z + 1) * (z + 1) <= rest {
                z += 1;
            }
            count += (2 * z + 1) as u64;
        }
    }
    count
}

/// Number of directions on the discrete sphere of radius `r` (sigma and -sigma both counted).
pub fn sphere_count(r: u32) -> u64 {
    let r = r as i64;
    ball_count(r * r + r) - ball_count(r * r - r)
}

/// Smallest radius whose sphere has at least `n` directions.
pub fn radius_for(n: u32) -> u32 {
    let n = n.clamp(1, MAX_DIRECTIONS) as u64;
    // About 4 pi R^2 directions: start just below the estimate and walk up.
    let mut r = ((n as f64 / (4.0 * std::f64::consts::PI)).sqrt() as u32)
        .saturating_sub(2)
        .max(2);
    while sphere_count(r) < n {
        r += 1;
    }
    while r > 2 && sphere_count(r - 1) >= n {
        r -= 1;
    }
    r
}

/// Whether `v` is the representative of its pair: dominant component positive.
pub fn is_representative(v: [i32; 3]) -> bool {
    let d = dominant_axis(v);
    v[d] > 0
}

/// Axis of the largest |component|, lowest index on ties.
pub fn dominant_axis(v: [i32; 3]) -> usize {
    largest(v.map(|c| c.unsigned_abs()))
}

/// [`dominant_axis`] of a real direction in double precision (ties broken the same way).
pub fn dominant_axis_f64(v: glam::DVec3) -> usize {
    largest(v.abs().to_array())
}

/// [`dominant_axis`] of a real direction (ties broken the same way).
pub fn dominant_axis_f32(v: glam::Vec3) -> usize {
    largest(v.abs().to_array())
}

/// Index of the largest of `a`, the lowest on ties.
fn largest<T: PartialOrd>(a: [T; 3]) -> usize {
    if a[0] >= a[1] && a[0] >= a[2] {
        0
    } else if a[1] >= a[2] {
        1
    } else {
        2
    }
}

impl DirectionSet {
    /// The discrete sphere with the smallest radius giving at least `n` directions.
    pub fn with_at_least(n: u32) -> DirectionSet {
        Self::with_radius(radius_for(n))
    }

    /// The discrete sphere of radius `r` (at least 2).
    pub fn with_radius(r: u32) -> DirectionSet {
        let r = r.max(2);
        let ri = r as i64;
        let mut all = Vec::new();
        for x in -ri..=ri {
            for y in -ri..=ri {
                for z in -ri..=ri {
                    if on_sphere([x, y, z], ri) {
                        all.push([x as i32, y as i32, z as i32]);
                    }
                }
            }
        }
        let factors = voronoi_factors(&all, r);
        let pairs = all
            .iter()
            .zip(&factors)
            .filter(|(v, _)| is_representative(**v))
            .map(|(&v, &factor)| Direction {
                v,
                unit: DVec3::new(v[0] as f64, v[1] as f64, v[2] as f64).normalize(),
                // The Voronoi cells of sigma and -sigma are mirror images: average the two
                // measurements so the pair is exactly symmetric.
                factor: 0.5 * (factor + factors[index_of(&all, [-v[0], -v[1], -v[2]])]),
            })
            .collect();
        DirectionSet { radius: r, pairs }
    }

    /// Number of sphere directions, sigma and -sigma both counted.
    pub fn len(&self) -> usize {
        2 * self.pairs.len()
    }

    /// Whether the set has no directions.
    pub fn is_empty(&self) -> bool {
        self.pairs.is_empty()
    }

    /// Every direction, both members of each pair.
    pub fn all(&self) -> impl Iterator<Item = Direction> + '_ {
        self.pairs.iter().flat_map(|d| {
            [
                *d,
                Direction {
                    v: d.v.map(|c| -c),
                    unit: -d.unit,
                    factor: d.factor,
                },
            ]
        })
    }

    /// The cosine-weighted hemisphere sum `sum_{sigma . n > 0} (n . sigma) A(sigma) / pi`,
    /// which is 1 for the continuous sphere. The solver divides by it per voxel.
    pub fn hemisphere_sum(&self, n: DVec3) -> f64 {
        self.pairs
            .iter()
            .map(|d| d.unit.dot(n).abs() * d.factor)
            .sum::<f64>()
            / std::f64::consts::PI
    }
}

fn index_of(all: &[[i32; 3]], v: [i32; 3]) -> usize {
    // `all` is in lexicographic order by construction.
    all.binary_search(&v)
        .expect("the discrete sphere is symmetric")
}

/// Solid angle of the cube-map region `[0, u] x [0, v]` on the face at distance 1.
fn corner_solid_angle(u: f64, v: f64) -> f64 {
    (u * v).atan2((u * u + v * v + 1.0).sqrt())
}

/// Voronoi-cell solid angles of the sphere directions `all` (lexicographic order).
fn voronoi_factors(all: &[[i32; 3]], r: u32) -> Vec<f64> {
    // About 256 texels per cell keeps the per-cell error near 1% and the hemisphere sums,
    // which average hundreds of cells, well inside 1e-3.
    let per_face = ((256.0 * all.len() as f64 / 6.0).sqrt().ceil() as usize).max(16);
    let ri = r as i64;
    let faces: Vec<(usize, f64)> = (0..3).flat_map(|a| [(a, 1.0), (a, -1.0)]).collect();
    let partial: Vec<Vec<f64>> = faces
        .par_iter()
        .flat_map_iter(|&(axis, sign)| (0..per_face).map(move |row| (axis, sign, row)))
        .fold(
            || vec![0.0f64; all.len()],
            |mut acc, (axis, sign, row)| {
                let step = 2.0 / per_face as f64;
                let v0 = -1.0 + row as f64 * step;
                let v1 = v0 + step;
                let vc = 0.5 * (v0 + v1);
                for col in 0..per_face {
                    let u0 = -1.0 + col as f64 * step;
                    let u1 = u0 + step;
                    let uc = 0.5 * (u0 + u1);
                    let omega = corner_solid_angle(u1, v1)
                        - corner_solid_angle(u0, v1)
                        - corner_solid_angle(u1, v0)
                        + corner_solid_angle(u0, v0);
                    let mut d = [0.0; 3];
                    d[axis] = sign;
                    d[(axis + 1) % 3] = uc;
                    d[(axis + 2) % 3] = vc;
                    let d = DVec3::from(d).normalize();
                    acc[nearest(all, d, ri)] += omega;
                }
                acc
            },
        )
        .collect();
    let mut total = vec![0.0; all.len()];
    for p in partial {
        for (t, x) in total.iter_mut().zip(p) {
            *t += x;
        }
    }
    total
}

/// Index in `all` of the sphere direction angularly nearest to unit vector `d`.
fn nearest(all: &[[i32; 3]], d: DVec3, r: i64) -> usize {
    // The nearest sphere voxel lies within a couple of units of the point r * d.
    let c = (d * r as f64).round();
    let c = [c.x as i64, c.y as i64, c.z as i64];
    let mut best = (f64::NEG_INFINITY, [0i64; 3]);
    for dx in -2..=2 {
        for dy in -2..=2 {
            for dz in -2..=2 {
                let v = [c[0] + dx, c[1] + dy, c[2] + dz];
                if !on_sphere(v, r) {
                    continue;
                }
                let vf = DVec3::new(v[0] as f64, v[1] as f64, v[2] as f64);
                let cos = vf.dot(d) / vf.length();
                if cos > best.0 {
                    best = (cos, v);
                }
            }
        }
    }
    index_of(all, best.1.map(|c| c as i32))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn random_unit(seed: &mut u64) -> DVec3 {
        loop {
            let mut next = || {
                *seed ^= *seed << 13;
                *seed ^= *seed >> 7;
                *seed ^= *seed << 17;
                (*seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
            };
            let v = DVec3::new(next(), next(), next());
            if v.length_squared() > 1e-6 && v.length_squared() <= 1.0 {
                return v.normalize();
            }
        }
    }

    #[test]
    fn counts_match_enumeration() {
        for r in 2..12 {
            let set = DirectionSet::with_radius(r);
            assert_eq!(set.len() as u64, sphere_count(r), "radius {r}");
        }
    }

    #[test]
    fn smallest_radius_reaching_the_request() {
        for n in [10, 100, 1000, 4000, 15000] {
            let r = radius_for(n);
            assert!(sphere_count(r) >= n as u64);
            assert!(r == 2 || sphere_count(r - 1) < n as u64);
        }
    }

    #[test]
    fn no_two_directions_are_parallel() {
        let set = DirectionSet::with_radius(9);
        let mut seen = std::collections::HashSet::new();
        for d in set.all() {
            let g = gcd(
                gcd(d.v[0].unsigned_abs(), d.v[1].unsigned_abs()),
                d.v[2].unsigned_abs(),
            );
            assert!(
                seen.insert(d.v.map(|c| c / g as i32)),
                "{:?} repeats a ray",
                d.v
            );
        }
    }

    fn gcd(a: u32, b: u32) -> u32 {
        if b == 0 { a } else { gcd(b, a % b) }
    }

    #[test]
    fn factors_sum_to_the_whole_sphere() {
        let set = DirectionSet::with_at_least(2000);
        let total: f64 = set.all().map(|d| d.factor).sum();
        assert!((total - 4.0 * std::f64::consts::PI).abs() < 1e-9, "{total}");
        assert!(set.pairs.iter().all(|d| d.factor > 0.0));
    }

    #[test]
    fn cosine_weighted_hemisphere_is_one_for_every_normal() {
        let set = DirectionSet::with_at_least(4000);
        let mut seed = 0x9e3779b97f4a7c15u64;
        let mut worst = 0.0f64;
        let mut normals: Vec<DVec3> = (0..3000).map(|_| random_unit(&mut seed)).collect();
        normals.extend([DVec3::X, DVec3::Y, DVec3::Z, DVec3::ONE.normalize()]);
        for n in normals {
            worst = worst.max((set.hemisphere_sum(n) - 1.0).abs());
        }
        assert!(worst < 1e-3, "worst hemisphere error {worst}");
    }

    #[test]
    fn representatives_have_positive_dominant_component() {
        let set = DirectionSet::with_radius(6);
        for d in &set.pairs {
            assert!(d.v[dominant_axis(d.v)] > 0);
        }
        assert_eq!(set.pairs.len() * 2, set.len());
    }
}
