//! Checks of single values that the scene parser, the mesh readers and the library's
//! builders share: each returns the reason a value is refused, for the caller to name
//! the file, line or field.

use glam::DVec3;

use crate::base::limits::MAX_COORDINATE;

/// A point or vector whose every component is finite and within [`MAX_COORDINATE`].
pub fn check_point(p: DVec3) -> Result<(), String> {
    if !p.is_finite() {
        return Err(format!("is not finite: {p}"));
    }
    if p.abs().max_element() > MAX_COORDINATE {
        return Err(format!("has a component beyond +-{MAX_COORDINATE:e}: {p}"));
    }
    Ok(())
}

/// A unit vector from `v`, which must be finite, within [`MAX_COORDINATE`] and nonzero.
pub fn check_direction(v: DVec3) -> Result<DVec3, String> {
    check_point(v)?;
    let unit = v.normalize_or_zero();
    if unit == DVec3::ZERO || !unit.is_finite() {
        return Err("must be a nonzero vector".into());
    }
    Ok(unit)
}

/// A colour as the solver holds it (`f32`): a reflectance in `[0, 1)`, or with
/// `emission` an exitance `>= 0`, each channel finite.
pub fn to_rgb(c: [f64; 3], emission: bool) -> Result<[f32; 3], String> {
    // Checked after rounding to f32, which is what the solver sees.
    let out = c.map(|x| x as f32);
    let ok = out.iter().all(|&x| {
        x.is_finite() && x >= 0.0 && (emission || x < 1.0) && (!emission || x < f32::MAX)
    });
    if ok {
        Ok(out)
    } else if emission {
        Err(format!(
            "each channel must be a finite number >= 0, got {c:?}"
        ))
    } else {
        Err(format!("each channel must be in [0, 1), got {c:?}"))
    }
}

/// `text` on one line, as every error voxrad reports must be: line breaks become one
/// space (with the spaces around them), and other control characters are escaped, so
/// that a message quoting a hostile file cannot put terminal escapes on the screen.
pub fn one_line(text: &str) -> String {
    let mut line = String::with_capacity(text.len());
    for (k, part) in text.split(['\n', '\r']).enumerate() {
        let part = if k == 0 { part.trim_end() } else { part.trim() };
        if part.is_empty() {
            continue;
        }
        if !line.is_empty() {
            line.push(' ');
        }
        for c in part.chars() {
            if c.is_control() {
                line.extend(c.escape_default());
            } else {
                line.push(c);
            }
        }
    }
    line
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn messages_become_one_line_without_control_characters() {
        assert_eq!(one_line("a\n\n  b\n"), "a b");
        assert_eq!(one_line("  keep leading: x\r\ny"), "  keep leading: x y");
        let hostile = one_line("bad line \u{0}\u{1b}[31mred\nnext");
        assert!(!hostile.chars().any(char::is_control), "{hostile:?}");
        assert!(hostile.contains("\\u{1b}[31mred next"), "{hostile}");
    }

    #[test]
    fn points_and_colours() {
        assert!(check_point(DVec3::new(1.0, -2.0, 3.0)).is_ok());
        assert!(check_point(DVec3::new(f64::NAN, 0.0, 0.0)).is_err());
        assert!(check_point(DVec3::splat(2.0 * MAX_COORDINATE)).is_err());
        assert_eq!(to_rgb([0.5, 0.0, 0.25], false), Ok([0.5, 0.0, 0.25]));
        assert!(to_rgb([1.0, 0.0, 0.0], false).is_err());
        assert!(to_rgb([5.0, 0.0, 0.0], true).is_ok());
        assert!(to_rgb([-1.0, 0.0, 0.0], true).is_err());
        assert_eq!(check_direction(DVec3::new(0.0, 2.0, 0.0)), Ok(DVec3::Y));
        assert!(check_direction(DVec3::ZERO).is_err());
        assert!(check_direction(DVec3::new(f64::NAN, 1.0, 0.0)).is_err());
    }
}
