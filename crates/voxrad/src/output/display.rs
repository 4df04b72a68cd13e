//! How linear radiance becomes a display colour: exposure, a tone curve, sRGB encoding.
//!
//! Every 8-bit output (the PNG, PLY display colours, the `.vox` palette, baked-mesh PLY
//! colours) goes through [`Display::srgb8`], and the linear glTF vertex colours through
//! [`Display::linear`], so one `--exposure` / `--tone-map` pair looks the same in all of
//! them. The false-colour irradiance view is elsewhere ([`crate::output::falsecolour`]): it maps a
//! physical quantity to a colour scale, not radiance to a picture.

use crate::base::colour::srgb_encode;
use std::fmt;
use std::str::FromStr;

/// The curve that brings an exposed linear value `x >= 0` into `[0, 1]`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum ToneCurve {
    /// `min(x, 1)`: physically proportional up to white, then clipped. The default, since
    /// it keeps a pixel proportional to the solved radiance (what a validation wants).
    #[default]
    Clamp,
    /// Reinhard et al. 2002 ("Photographic Tone Reproduction for Digital
    /// Images"), `x / (1 + x)`, per channel: never reaches 1, so
    /// nothing clips; bright colours drift towards white, as film does. Per channel rather
    /// than on luminance because a luminance-scaled colour can still leave `[0, 1]` and
    /// would need a clamp again.
    Reinhard,
    /// The ACES filmic curve as fitted by K. Narkowicz, "ACES Filmic Tone Mapping Curve"
    /// (blog post, 2016): `x (2.51 x + 0.03) / (x (2.43 x + 0.59) + 0.14)`, per channel,
    /// clamped to `[0, 1]` (it reaches 1 near `x = 7.2`). Contrastier mid-tones and a soft
    /// shoulder.
    Aces,
}

impl ToneCurve {
    /// Every curve, in the order the command line lists them.
    pub const ALL: [ToneCurve; 3] = [ToneCurve::Clamp, ToneCurve::Reinhard, ToneCurve::Aces];

    /// The curve at `x`; negative values and NaN give 0, `+inf` gives 1.
    pub fn apply(self, x: f32) -> f32 {
        // Not `max(0.0)`: NaN must become 0, not propagate.
        let x = if x > 0.0 { x } else { return 0.0 };
        match self {
            ToneCurve::Clamp => x.min(1.0),
            ToneCurve::Reinhard => {
                if x.is_infinite() {
                    1.0
                } else {
                    x / (1.0 + x)
                }
            }
            ToneCurve::Aces => {
                // Beyond ~7.24 the rational exceeds 1 (its limit is 2.51 / 2.43); large
                // values would overflow to inf / inf.
                if x >= 8.0 {
                    return 1.0;
                }
                let (a, b, c, d, e) = (2.51, 0.03, 2.43, 0.59, 0.14);
                (x * (a * x + b) / (x * (c * x + d) + e)).min(1.0)
            }
        }
    }

    /// The name the CLI and the docs use.
    pub fn name(self) -> &'static str {
        match self {
            ToneCurve::Clamp => "clamp",
            ToneCurve::Reinhard => "reinhard",
            ToneCurve::Aces => "aces",
        }
    }
}

impl fmt::Display for ToneCurve {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for ToneCurve {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        ToneCurve::ALL
            .into_iter()
            .find(|c| c.name().eq_ignore_ascii_case(s))
            .ok_or_else(|| format!("unknown tone curve {s:?}: use clamp, reinhard or aces"))
    }
}

/// How radiance is shown: an exposure in stops, then a tone curve.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Display {
    /// The radiance is multiplied by `2^exposure_ev` before the curve.
    pub exposure_ev: f32,
    /// The tone curve from exposed radiance to `[0, 1]`.
    pub curve: ToneCurve,
}

impl Display {
    /// Radiance scaled by `2^exposure_ev`, then through `curve`.
    pub fn new(exposure_ev: f32, curve: ToneCurve) -> Display {
        Display { exposure_ev, curve }
    }

    /// Today's behaviour with `exposure_ev`: scale, clamp.
    pub fn clamp(exposure_ev: f32) -> Display {
        Display::new(exposure_ev, ToneCurve::Clamp)
    }

    /// The linear display value of `radiance`, in `[0, 1]`: what a glTF viewer then
    /// sRGB-encodes itself.
    pub fn linear(&self, radiance: [f32; 3]) -> [f32; 3] {
        let scale = self.exposure_ev.exp2();
        radiance.map(|c| self.curve.apply(c * scale))
    }

    /// The 8-bit sRGB colour of `radiance`.
    pub fn srgb8(&self, radiance: [f32; 3]) -> [u8; 3] {
        self.linear(radiance)
            .map(|l| (srgb_encode(l) * 255.0).round() as u8)
    }
}

/// The 8-bit sRGB display colour of radiosity `b`, as in the PNG and the PLY.
pub fn display_colour(b: [f32; 3], display: &Display) -> [u8; 3] {
    display.srgb8(b.map(|c| c * std::f32::consts::FRAC_1_PI))
}

/// The linear display colour of radiosity `b` in `[0, 1]`, tone-mapped as the PNG is: the
/// value a glTF viewer sRGB-encodes itself.
pub fn linear_colour(b: [f32; 3], display: &Display) -> [f32; 3] {
    display.linear(b.map(|c| c * std::f32::consts::FRAC_1_PI))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn curves_start_at_zero_rise_and_end_at_one() {
        for curve in ToneCurve::ALL {
            assert_eq!(curve.apply(0.0), 0.0, "{curve}");
            assert_eq!(curve.apply(-1.0), 0.0, "{curve}");
            assert_eq!(curve.apply(f32::NAN), 0.0, "{curve}");
            assert_eq!(curve.apply(f32::INFINITY), 1.0, "{curve}");
            // Monotone over a wide log-spaced range, never above 1.
            let mut last = 0.0;
            for k in -400..=400 {
                let x = 10f32.powf(k as f32 / 100.0);
                let y = curve.apply(x);
                assert!(y >= last && y <= 1.0, "{curve} at {x}: {y} after {last}");
                last = y;
            }
            // Approaches 1: within 1e-3 at 1e4.
            assert!(curve.apply(1e4) > 0.999, "{curve}");
            // Strictly rising where the curve has not yet saturated.
            assert!(curve.apply(0.2) < curve.apply(0.4), "{curve}");
        }
        assert_eq!(ToneCurve::Clamp.apply(0.25), 0.25);
        assert_eq!(ToneCurve::Clamp.apply(1.5), 1.0);
        assert_eq!(ToneCurve::Reinhard.apply(1.0), 0.5);
        assert!(ToneCurve::Reinhard.apply(1e6) < 1.0);
        assert_eq!(ToneCurve::Aces.apply(7.5), 1.0);
        // Continuous where the ACES fit saturates.
        assert!(ToneCurve::Aces.apply(7.2) > 0.999);
    }

    #[test]
    fn exposure_doubles_per_stop() {
        for curve in ToneCurve::ALL {
            let up = Display::new(1.0, curve);
            let base = Display::new(0.0, curve);
            for x in [0.0, 0.01, 0.1, 0.3, 0.5, 2.0] {
                let a = up.linear([x; 3]);
                let b = base.linear([2.0 * x; 3]);
                assert!((a[0] - b[0]).abs() < 1e-6, "{curve} at {x}");
            }
        }
    }

    #[test]
    fn names_parse_back() {
        for curve in ToneCurve::ALL {
            assert_eq!(curve.name().parse::<ToneCurve>(), Ok(curve));
        }
        assert_eq!("ACES".parse::<ToneCurve>(), Ok(ToneCurve::Aces));
        assert!("filmic".parse::<ToneCurve>().is_err());
        assert_eq!(Display::default(), Display::clamp(0.0));
    }

    #[test]
    fn srgb_curve() {
        assert_eq!(srgb_encode(0.0), 0.0);
        assert!((srgb_encode(1.0) - 1.0).abs() < 1e-6);
        assert_eq!(srgb_encode(2.0), srgb_encode(1.0));
        assert_eq!(srgb_encode(-1.0), 0.0);
        assert_eq!(srgb_encode(f32::NAN), 0.0);
        assert!((srgb_encode(0.18) - 0.4614).abs() < 1e-3);
        // Continuous at the linear/power junction.
        assert!((srgb_encode(0.003_130_8) - srgb_encode(0.003_130_9)).abs() < 1e-5);
    }

    #[test]
    fn clamp_keeps_the_old_colours() {
        let d = Display::clamp(0.0);
        assert_eq!(d.srgb8([0.0, 0.5, 1.0]), [0, 188, 255]);
        assert_eq!(d.srgb8([0.25, 4.0, f32::INFINITY]), [137, 255, 255]);
        assert_eq!(Display::clamp(-1.0).srgb8([0.5; 3]), [137; 3]);
        // The curves differ in the mid-tones.
        let mid = [0.5; 3];
        let aces = Display::new(0.0, ToneCurve::Aces).srgb8(mid);
        let reinhard = Display::new(0.0, ToneCurve::Reinhard).srgb8(mid);
        assert!(aces != d.srgb8(mid) && reinhard != d.srgb8(mid) && aces != reinhard);
    }

    #[test]
    fn baked_colours_follow_the_tone_curve() {
        use crate::output::display::ToneCurve;
        let pi = std::f32::consts::PI;
        // Radiance 0.5 and 4 (over white): clamp clips the second, the curves do not.
        let (mid, hot) = ([0.5 * pi; 3], [4.0 * pi; 3]);
        let clamp = Display::default();
        let aces = Display::new(0.0, ToneCurve::Aces);
        let reinhard = Display::new(0.0, ToneCurve::Reinhard);
        assert_eq!(display_colour(hot, &clamp), [255; 3]);
        assert!(display_colour(hot, &reinhard)[0] < 255);
        assert_ne!(display_colour(mid, &aces), display_colour(mid, &clamp));
        // glTF colours: linear, tone-mapped into [0, 1], the 8-bit ones their encoding.
        for d in [clamp, aces, reinhard] {
            let l = linear_colour(hot, &d);
            assert!(l.iter().all(|c| (0.0..=1.0).contains(c)));
            let encoded = (crate::base::colour::srgb_encode(l[0]) * 255.0).round() as u8;
            assert_eq!(encoded, display_colour(hot, &d)[0]);
        }
        assert_eq!(linear_colour([f32::NAN; 3], &aces), [0.0; 3]);
    }
}
