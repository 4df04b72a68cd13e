//! The sun: one extra partition into lines along its direction, swept once, gives every
//! side its irradiance with exact hard shadows.

use glam::Vec3;

use crate::base::error::Result;
use crate::geom::directions::DirectionSet;
use crate::transport::prepared::Prepared;
use crate::transport::progress::Ticker;
use crate::transport::sums::Mode;
use crate::transport::sweep::LineSweep;

/// Largest component of the line direction standing for the sun: the integer vector
/// nearest the sun's direction at this scale is within 0.2 degrees of it.
const SUN_STEPS: f64 = 256.0;

/// The sun's direction (unit, towards the sun) as a direction of lines: the nearest integer
/// vector with components up to [`SUN_STEPS`], in lowest terms, its factor pi so that a
/// gather's weight (factor / pi x cosine) is the cosine itself. It points towards the sun,
/// which need not be its pair's representative (the sweep walks representatives).
pub(crate) fn sun_line(towards_sun: glam::DVec3) -> crate::geom::directions::Direction {
    let scale = SUN_STEPS / towards_sun.abs().max_element();
    let mut v = (towards_sun * scale).round().to_array().map(|c| c as i32);
    let gcd = v.iter().fold(0, |g, &c| gcd(g, c.unsigned_abs()));
    if gcd > 1 {
        v = v.map(|c| c / gcd as i32);
    }
    let unit = glam::DVec3::new(v[0] as f64, v[1] as f64, v[2] as f64).normalize();
    crate::geom::directions::Direction {
        v,
        unit,
        factor: std::f64::consts::PI,
    }
}

fn gcd(a: u32, b: u32) -> u32 {
    if b == 0 { a } else { gcd(b, a % b) }
}

/// Per side, the sun's irradiance: one extra partition into lines along the sun's
/// direction, swept once; a side facing the sun is lit (irradiance x cosine) when nothing
/// lies between it and the outside along its line, which gives exact hard shadows.
pub(crate) fn sun_irradiance(
    prep: &Prepared,
    dims: [u32; 3],
    sun: &crate::scene::Sun,
) -> Result<Vec<[f32; 3]>> {
    let line = sun_line(sun.direction);
    let towards = line.unit.as_vec3();
    let pair = if crate::geom::directions::is_representative(line.v) {
        line
    } else {
        crate::geom::directions::Direction {
            v: line.v.map(|c| -c),
            unit: -line.unit,
            factor: line.factor,
        }
    };
    let dirs = DirectionSet {
        radius: 0,
        pairs: vec![pair],
    };
    let mut sweep = LineSweep::new(prep, dims, &dirs)?;
    // One colour a side and light group, as every gather takes.
    let zeros = vec![[0.0f32; 3]; prep.area.len() * prep.groups];
    let sums = sweep.pass(prep, 0..1, Mode::Gather(&zeros), &Ticker::silent())?;
    Ok(lit_sides(prep, towards, &sums.escape, sun))
}

/// The sun's irradiance per side from the cosine weights of the sides that see nothing
/// along the sun's line: only the sides facing the sun take it (the walk also looks the
/// other way).
pub(crate) fn lit_sides(
    prep: &Prepared,
    towards_sun: Vec3,
    open: &[f32],
    sun: &crate::scene::Sun,
) -> Vec<[f32; 3]> {
    open.iter()
        .enumerate()
        .map(|(k, &cos)| {
            let n = prep.normal(k / 2) * if k % 2 == 0 { 1.0 } else { -1.0 };
            if n.dot(towards_sun) > 0.0 {
                sun.irradiance.map(|e| e * cos)
            } else {
                [0.0; 3]
            }
        })
        .collect()
}
