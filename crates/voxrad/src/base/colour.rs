//! The sRGB transfer function both ways (IEC 61966-2-1): readers decode 8-bit sRGB
//! colours to linear reflectances, outputs encode linear radiance for display.

/// The sRGB transfer function, undone: an 8-bit sRGB value to linear `[0, 1]`.
pub fn srgb_to_linear(v: u8) -> f32 {
    let c = f32::from(v) / 255.0;
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

/// [`srgb_to_linear`] of every byte value, for readers that decode many texels.
pub fn srgb_to_linear_table() -> [f32; 256] {
    std::array::from_fn(|i| srgb_to_linear(i as u8))
}

/// The sRGB transfer function of a linear value, clamped to `[0, 1]`.
///
/// Radiance is linear; displays and PNG viewers expect sRGB-encoded values.
pub fn srgb_encode(linear: f32) -> f32 {
    let l = if linear > 0.0 { linear.min(1.0) } else { 0.0 }; // NaN -> 0
    if l <= 0.003_130_8 {
        12.92 * l
    } else {
        1.055 * l.powf(1.0 / 2.4) - 0.055
    }
}

/// A linear colour rounded to 8 bits a channel (after clamping to `[0, 1]`; NaN is 0).
pub fn to_8bit(c: [f32; 3]) -> [u8; 3] {
    c.map(|x| {
        let x = if x.is_nan() { 0.0 } else { x.clamp(0.0, 1.0) };
        (x * 255.0).round() as u8
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn encoding_undoes_decoding() {
        for v in 0..=255u8 {
            let back = (srgb_encode(srgb_to_linear(v)) * 255.0).round() as u8;
            assert_eq!(back, v);
        }
        assert_eq!(srgb_to_linear_table()[128], srgb_to_linear(128));
        assert_eq!(to_8bit([f32::NAN, 2.0, 0.5]), [0, 255, 128]);
    }
}
