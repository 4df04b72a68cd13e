//! The false-colour irradiance view: what each visible voxel receives, in W/m², through a
//! perceptually ordered colour map, with a colour bar drawn into the image.
//!
//! For engineers reading values off a picture rather than judging its look, so unlike
//! [`crate::output::display`] nothing here depends on exposure or a tone curve. The value shown is
//! the channel mean of the irradiance `H` (radiometric: the solver's RGB bands are power
//! bands, not photometric ones, so no luminance weighting). The colour map is viridis
//! (van der Walt & Smith, matplotlib 2015, CC0), sampled from its published 256-entry table
//! and interpolated linearly between the samples.

use crate::output::image::Image;

/// How irradiance values are scaled onto the colour map.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FalseColourOptions {
    /// The value at the top of the map, W/m². `None`: the 99th percentile of the visible
    /// irradiance (over pixels), so one hot spot does not push everything to the bottom.
    pub scale_max: Option<f32>,
    /// Log scale over [`LOG_DECADES`] decades below the maximum, instead of linear from 0.
    pub log: bool,
}

/// Decades a log scale spans: `[max / 1000, max]`. Lower values get the bottom colour.
pub const LOG_DECADES: f32 = 3.0;

/// Pixels that see no lit surface (a miss, an unlit back), distinct from the map's dark
/// purple bottom.
pub const BACKGROUND: [u8; 3] = [0, 0, 0];

/// An 8-bit sRGB false-colour image with the scale it used.
#[derive(Clone, Debug, PartialEq)]
pub struct FalseColourImage {
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
    /// `RGBRGB...` row-major from the top.
    pub rgb: Vec<u8>,
    /// The bottom and top of the scale, W/m² (`min` is 0 on a linear scale).
    pub scale_min: f32,
    /// Irradiance at the top of the colour map, W/m².
    pub scale_max: f32,
    /// Whether the scale is logarithmic (three decades below `scale_max`).
    pub log: bool,
}

/// The scalar irradiance drawn: the mean of the RGB channels, W/m².
pub fn irradiance_value(h: [f32; 3]) -> f32 {
    (h[0] + h[1] + h[2]) / 3.0
}

/// viridis, entries 0, 16, ..., 240 and 255 of matplotlib's 256-entry table (sRGB in
/// `[0, 1]`); linear interpolation between them stays within 5/255 of the full table.
const VIRIDIS: [(u8, [f32; 3]); 17] = [
    (0, [0.267004, 0.004874, 0.329415]),
    (16, [0.282327, 0.094955, 0.417331]),
    (32, [0.278826, 0.175490, 0.483397]),
    (48, [0.258965, 0.251537, 0.524736]),
    (64, [0.229739, 0.322361, 0.545706]),
    (80, [0.199430, 0.387607, 0.554642]),
    (96, [0.172719, 0.448791, 0.557885]),
    (112, [0.149039, 0.508051, 0.557250]),
    (128, [0.127568, 0.566949, 0.550556]),
    (144, [0.120638, 0.625828, 0.533488]),
    (160, [0.157851, 0.683765, 0.501686]),
    (176, [0.246070, 0.738910, 0.452024]),
    (192, [0.369214, 0.788888, 0.382914]),
    (208, [0.515992, 0.831158, 0.294279]),
    (224, [0.678489, 0.863742, 0.189503]),
    (240, [0.845561, 0.887322, 0.099702]),
    (255, [0.993248, 0.906157, 0.143936]),
];

/// The colour map at `t` in `[0, 1]` (clamped; NaN is 0), 8-bit sRGB.
pub fn viridis(t: f32) -> [u8; 3] {
    let t = if t > 0.0 { t.min(1.0) } else { 0.0 } * 255.0;
    let k = VIRIDIS
        .windows(2)
        .position(|w| t <= f32::from(w[1].0))
        .unwrap_or(VIRIDIS.len() - 2);
    let ((a, ca), (b, cb)) = (VIRIDIS[k], VIRIDIS[k + 1]);
    let f = (t - f32::from(a)) / f32::from(b - a);
    std::array::from_fn(|c| ((ca[c] + f * (cb[c] - ca[c])) * 255.0).round() as u8)
}

/// The `p`-th percentile (`p` in `[0, 1]`, nearest rank) of the finite values; `None` when
/// there are none.
pub fn percentile(values: &[f32], p: f32) -> Option<f32> {
    let mut v: Vec<f32> = values.iter().copied().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return None;
    }
    let rank = ((p.clamp(0.0, 1.0) * v.len() as f32).ceil() as usize).clamp(1, v.len()) - 1;
    let (_, x, _) = v.select_nth_unstable_by(rank, f32::total_cmp);
    Some(*x)
}

/// Draw `irradiance` (from [`render_irradiance`](crate::output::voxel_look::render_irradiance), with
/// its hit mask) in false colour, with a colour bar at the right edge.
pub fn false_colour(
    irradiance: &Image,
    hit: &[bool],
    options: &FalseColourOptions,
) -> FalseColourImage {
    let values: Vec<f32> = irradiance
        .pixels
        .iter()
        .zip(hit)
        .filter(|(_, h)| **h)
        .map(|(p, _)| irradiance_value(*p))
        .collect();
    let positive = |x: &f32| x.is_finite() && *x > 0.0;
    let scale_max = options
        .scale_max
        .filter(positive)
        .or_else(|| percentile(&values, 0.99).filter(positive))
        .or_else(|| values.iter().copied().filter(positive).reduce(f32::max))
        .unwrap_or(1.0);
    let scale_min = if options.log {
        scale_max / 10f32.powf(LOG_DECADES)
    } else {
        0.0
    };
    let scale = Scale {
        min: scale_min,
        max: scale_max,
        log: options.log,
    };
    let mut rgb = Vec::with_capacity(irradiance.pixels.len() * 3);
    for (p, h) in irradiance.pixels.iter().zip(hit) {
        let colour = if *h {
            viridis(scale.t(irradiance_value(*p)))
        } else {
            BACKGROUND
        };
        rgb.extend_from_slice(&colour);
    }
    let mut image = FalseColourImage {
        width: irradiance.width,
        height: irradiance.height,
        rgb,
        scale_min,
        scale_max,
        log: options.log,
    };
    draw_bar(&mut image, &scale);
    image
}

struct Scale {
    min: f32,
    max: f32,
    log: bool,
}

impl Scale {
    /// Where `value` falls on the map, in `[0, 1]`.
    fn t(&self, value: f32) -> f32 {
        if self.log {
            if value > 0.0 {
                (value / self.min).log10() / LOG_DECADES
            } else {
                0.0
            }
        } else {
            value / self.max
        }
    }

    /// Values with a tick and a label: quarters on a linear scale, decades on a log one.
    fn ticks(&self) -> Vec<f32> {
        if self.log {
            (0..=LOG_DECADES as i32)
                .map(|d| self.min * 10f32.powi(d))
                .collect()
        } else {
            (0..=4).map(|q| self.max * q as f32 / 4.0).collect()
        }
    }
}

const PANEL: [u8; 3] = [24, 24, 24];
const INK: [u8; 3] = [235, 235, 235];

/// The colour bar: a strip of the map at the right edge (bottom: the scale's minimum, top:
/// its maximum) on a dark panel, with ticks, value labels and the unit above it. Labels
/// are left out where the image is too small for them; the strip is drawn from 8x8 up.
fn draw_bar(image: &mut FalseColourImage, scale: &Scale) {
    let (w, h) = (image.width as i64, image.height as i64);
    if w < 8 || h < 8 {
        return;
    }
    // Glyph scale: 3x5 pixels per glyph on small images, larger on big ones.
    let s = (h / 200).clamp(1, 4);
    let bar_w = (w / 32).clamp(3, 12 * s);
    let margin = 2 * s;
    let ticks = scale.ticks();
    let labels: Vec<String> = ticks.iter().map(|&v| format_value(v)).collect();
    let unit = "W/m2";
    let text_w = |t: &str| t.chars().count() as i64 * 4 * s - s;
    let label_w = labels.iter().map(|l| text_w(l)).max().unwrap_or(0);
    let tick_len = 2 * s;
    let panel_w = margin + label_w.max(text_w(unit) - bar_w - tick_len) + s + tick_len + bar_w;
    let with_labels = panel_w <= w / 2 && h >= 2 * margin + 9 * s + 6 * s * ticks.len() as i64;
    let (top, bottom) = if with_labels {
        // Room for the unit above and half a label below the lowest tick.
        (margin + 9 * s, h - 1 - margin - 3 * s)
    } else {
        (margin, h - 1 - margin)
    };
    let x_bar = w - bar_w;
    if with_labels {
        fill(image, w - panel_w, 0, w, h, PANEL);
    }
    let span = (bottom - top).max(1) as f32;
    for y in top..=bottom {
        let colour = viridis((bottom - y) as f32 / span);
        fill(image, x_bar, y, w, y + 1, colour);
    }
    if !with_labels {
        return;
    }
    draw_text(image, unit, w - text_w(unit), margin, s);
    for (value, label) in ticks.iter().zip(&labels) {
        let t = scale.t(*value).clamp(0.0, 1.0);
        let y = bottom - (t * span).round() as i64;
        fill(image, x_bar - tick_len, y, x_bar, y + s, INK);
        let x = x_bar - tick_len - s - text_w(label);
        draw_text(image, label, x, y - 2 * s, s);
    }
}

/// A tick label: at most three significant digits, exponent form outside [0.01, 10^4).
fn format_value(v: f32) -> String {
    if v == 0.0 {
        return "0".into();
    }
    if !(0.01..1e4).contains(&v) {
        return format!("{v:.1e}");
    }
    let decimals = (2 - v.log10().floor() as i32).clamp(0, 3) as usize;
    let text = format!("{v:.decimals$}");
    if text.contains('.') {
        text.trim_end_matches('0').trim_end_matches('.').into()
    } else {
        text
    }
}

fn fill(image: &mut FalseColourImage, x0: i64, y0: i64, x1: i64, y1: i64, colour: [u8; 3]) {
    let (w, h) = (image.width as i64, image.height as i64);
    for y in y0.max(0)..y1.min(h) {
        for x in x0.max(0)..x1.min(w) {
            let i = 3 * (y * w + x) as usize;
            image.rgb[i..i + 3].copy_from_slice(&colour);
        }
    }
}

/// `text` in the 3x5 font, each font pixel `s` x `s`, top-left at `(x, y)`.
fn draw_text(image: &mut FalseColourImage, text: &str, x: i64, y: i64, s: i64) {
    for (k, c) in text.chars().enumerate() {
        let x0 = x + k as i64 * 4 * s;
        for (row, bits) in glyph(c).iter().enumerate() {
            for col in 0..3 {
                if bits & (0b100 >> col) != 0 {
                    let (px, py) = (x0 + col * s, y + row as i64 * s);
                    fill(image, px, py, px + s, py + s, INK);
                }
            }
        }
    }
}

/// A hand-drawn 3x5 glyph, rows from the top, bit 2 the left column. Only what labels
/// use: digits, `.`, `-`, `e` (drawn as `E`), and `W/m`.
fn glyph(c: char) -> [u8; 5] {
    match c {
        '0' => [0b111, 0b101, 0b101, 0b101, 0b111],
        '1' => [0b010, 0b110, 0b010, 0b010, 0b111],
        '2' => [0b111, 0b001, 0b111, 0b100, 0b111],
        '3' => [0b111, 0b001, 0b111, 0b001, 0b111],
        '4' => [0b101, 0b101, 0b111, 0b001, 0b001],
        '5' => [0b111, 0b100, 0b111, 0b001, 0b111],
        '6' => [0b111, 0b100, 0b111, 0b101, 0b111],
        '7' => [0b111, 0b001, 0b001, 0b010, 0b010],
        '8' => [0b111, 0b101, 0b111, 0b101, 0b111],
        '9' => [0b111, 0b101, 0b111, 0b001, 0b111],
        '.' => [0b000, 0b000, 0b000, 0b000, 0b010],
        '-' => [0b000, 0b000, 0b111, 0b000, 0b000],
        'e' | 'E' => [0b111, 0b100, 0b111, 0b100, 0b111],
        'W' => [0b101, 0b101, 0b101, 0b111, 0b101],
        '/' => [0b001, 0b001, 0b010, 0b100, 0b100],
        'm' => [0b000, 0b000, 0b110, 0b111, 0b101],
        _ => [0; 5],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn image(values: &[f32], width: u32) -> (Image, Vec<bool>) {
        let pixels = values.iter().map(|&v| [v; 3]).collect::<Vec<_>>();
        let hit = values.iter().map(|v| !v.is_nan()).collect();
        let pixels = pixels
            .into_iter()
            .map(|p| if p[0].is_nan() { [0.0; 3] } else { p })
            .collect::<Vec<_>>();
        let height = values.len() as u32 / width;
        (
            Image {
                width,
                height,
                pixels,
                alpha: None,
            },
            hit,
        )
    }

    fn pixel(img: &FalseColourImage, x: u32, y: u32) -> [u8; 3] {
        let i = 3 * (y * img.width + x) as usize;
        [img.rgb[i], img.rgb[i + 1], img.rgb[i + 2]]
    }

    #[test]
    fn map_ends_are_the_published_ends() {
        // matplotlib's viridis: #440154 at 0, #fde725 at 1.
        assert_eq!(viridis(0.0), [0x44, 0x01, 0x54]);
        assert_eq!(viridis(1.0), [0xfd, 0xe7, 0x25]);
        assert_eq!(viridis(-1.0), viridis(0.0));
        assert_eq!(viridis(f32::NAN), viridis(0.0));
        assert_eq!(viridis(2.0), viridis(1.0));
        // The middle entry (128 of 255) is #21918c.
        assert_eq!(viridis(128.0 / 255.0), [0x21, 0x91, 0x8c]);
        // Lightness rises along the map: the green channel is monotone.
        let mut last = 0;
        for k in 0..=100 {
            let g = viridis(k as f32 / 100.0)[1];
            assert!(g >= last);
            last = g;
        }
    }

    #[test]
    fn pixels_take_the_map_ends_and_misses_are_background() {
        // 2x1 without a bar (too small): 0 and the given max.
        let (img, hit) = image(&[0.0, 50.0, f32::NAN, 100.0], 4);
        let opts = FalseColourOptions {
            scale_max: Some(50.0),
            log: false,
        };
        let fc = false_colour(&img, &hit, &opts);
        assert_eq!((fc.scale_min, fc.scale_max), (0.0, 50.0));
        assert_eq!(pixel(&fc, 0, 0), viridis(0.0));
        assert_eq!(pixel(&fc, 1, 0), viridis(1.0));
        assert_eq!(pixel(&fc, 2, 0), BACKGROUND);
        assert_eq!(pixel(&fc, 3, 0), viridis(1.0), "above the max clamps");
    }

    #[test]
    fn default_max_is_the_99th_percentile() {
        // 1000 pixels at 1..=1000 W/m², one hot spot of 1e6: the max is not washed out.
        let mut values: Vec<f32> = (1..=1000).map(|v| v as f32).collect();
        values.push(1e6);
        let (img, hit) = image(&values, values.len() as u32);
        let fc = false_colour(&img, &hit, &FalseColourOptions::default());
        assert!((989.0..=992.0).contains(&fc.scale_max), "{}", fc.scale_max);
        // Everything dark: still a usable scale.
        let (img, hit) = image(&[0.0; 4], 4);
        assert_eq!(
            false_colour(&img, &hit, &FalseColourOptions::default()).scale_max,
            1.0
        );
        assert_eq!(percentile(&[3.0, 1.0, 2.0], 0.5), Some(2.0));
        assert_eq!(percentile(&[], 0.5), None);
    }

    #[test]
    fn log_scale_spans_three_decades() {
        let (img, hit) = image(&[0.1, 1.0, 10.0, 100.0], 4);
        let opts = FalseColourOptions {
            scale_max: Some(100.0),
            log: true,
        };
        let fc = false_colour(&img, &hit, &opts);
        assert!((fc.scale_min - 0.1).abs() < 1e-6);
        assert_eq!(pixel(&fc, 0, 0), viridis(0.0));
        assert_eq!(pixel(&fc, 1, 0), viridis(1.0 / 3.0));
        assert_eq!(pixel(&fc, 3, 0), viridis(1.0));
    }

    #[test]
    fn bar_at_the_right_edge_rises_with_labels() {
        let (w, h) = (200u32, 150u32);
        let (img, hit) = image(&vec![5.0; (w * h) as usize], w);
        let opts = FalseColourOptions {
            scale_max: Some(1234.0),
            log: false,
        };
        let fc = false_colour(&img, &hit, &opts);
        // The rightmost column: viridis from bottom to top, green rising monotonically.
        let column: Vec<[u8; 3]> = (0..h).map(|y| pixel(&fc, w - 1, y)).collect();
        let bar: Vec<&[u8; 3]> = column
            .iter()
            .filter(|c| **c != PANEL && **c != INK)
            .collect();
        assert!(bar.len() > h as usize / 2, "{}", bar.len());
        assert_eq!(*bar[0], viridis(1.0));
        assert_eq!(**bar.last().unwrap(), viridis(0.0));
        assert!(bar.windows(2).all(|p| p[0][1] >= p[1][1]));
        // Labels: some ink on the panel left of the bar.
        let ink = (0..h)
            .flat_map(|y| (w - 40..w - 8).map(move |x| (x, y)))
            .filter(|&(x, y)| pixel(&fc, x, y) == INK)
            .count();
        assert!(ink > 20, "{ink}");
        // The scene on the left is untouched.
        assert_eq!(pixel(&fc, 0, h / 2), viridis(5.0 / 1234.0));
    }

    #[test]
    fn labels_are_short() {
        assert_eq!(format_value(0.0), "0");
        assert_eq!(format_value(1234.0), "1234");
        assert_eq!(format_value(308.6), "309");
        assert_eq!(format_value(12.5), "12.5");
        assert_eq!(format_value(0.25), "0.25");
        assert_eq!(format_value(25000.0), "2.5e4");
        assert_eq!(format_value(0.001), "1.0e-3");
        for c in "0123456789.-eW/m".chars() {
            assert_ne!(glyph(c), [0; 5], "{c}");
        }
    }
}
