//! Palette quantisation: many colours reduced to a palette of a few by median cut.

use std::collections::{BTreeMap, HashMap};

/// Channel weights for measuring a box's extent in sRGB-encoded space: the encoding is
/// roughly perceptually uniform in lightness, and the eye tells greens apart best.
const CHANNEL_WEIGHT: [f32; 3] = [1.0, 1.2, 0.8];

/// Reduce `colours` to a palette of at most `max` entries by median cut (deterministic:
/// the result depends only on the multiset of colours). Returns the palette and, for
/// each colour, its palette index. Fewer distinct colours than `max` are kept exactly.
pub fn median_cut(colours: &[[u8; 3]], max: usize) -> (Vec<[u8; 3]>, Vec<usize>) {
    let max = max.max(1);
    let mut histogram: BTreeMap<[u8; 3], u32> = BTreeMap::new();
    for c in colours {
        *histogram.entry(*c).or_default() += 1;
    }
    let mut unique: Vec<([u8; 3], u32)> = histogram.into_iter().collect();
    if unique.len() <= max {
        let palette: Vec<[u8; 3]> = unique.iter().map(|(c, _)| *c).collect();
        let index = colours
            .iter()
            .map(|c| palette.binary_search(c).expect("colour in palette"))
            .collect();
        return (palette, index);
    }

    // Boxes are ranges of `unique`, kept contiguous by sorting each box before splitting.
    let extent = |cells: &[([u8; 3], u32)]| -> (f32, usize) {
        (0..3)
            .map(|ch| {
                let lo = cells.iter().map(|(c, _)| c[ch]).min().unwrap_or(0);
                let hi = cells.iter().map(|(c, _)| c[ch]).max().unwrap_or(0);
                (f32::from(hi - lo) * CHANNEL_WEIGHT[ch], ch)
            })
            .fold((-1.0, 0), |best, e| if e.0 > best.0 { e } else { best })
    };
    let mut boxes: Vec<std::ops::Range<usize>> = std::iter::once(0..unique.len()).collect();
    while boxes.len() < max {
        // The widest box that still holds two colours; ties to the first.
        let Some((b, (_, channel))) = boxes
            .iter()
            .enumerate()
            .filter(|(_, r)| r.len() > 1)
            .map(|(b, r)| (b, extent(&unique[r.clone()])))
            .fold(None, |best: Option<(usize, (f32, usize))>, e| match best {
                Some(bb) if bb.1.0 >= e.1.0 => Some(bb),
                _ => Some(e),
            })
        else {
            break;
        };
        let range = boxes[b].clone();
        let cells = &mut unique[range.clone()];
        cells.sort_unstable_by_key(|(c, _)| (c[channel], *c));
        // Split at the count-weighted median, leaving at least one colour on each side.
        let total: u64 = cells.iter().map(|(_, n)| u64::from(*n)).sum();
        let mut acc = 0u64;
        let mut at = 1;
        for (k, (_, n)) in cells.iter().enumerate() {
            acc += u64::from(*n);
            if 2 * acc >= total {
                at = k + 1;
                break;
            }
        }
        let at = at.clamp(1, cells.len() - 1);
        boxes[b] = range.start..range.start + at;
        boxes.push(range.start + at..range.end);
    }

    let mut palette = Vec::with_capacity(boxes.len());
    let mut entry_of: HashMap<[u8; 3], usize> = HashMap::new();
    for (k, r) in boxes.iter().enumerate() {
        let cells = &unique[r.clone()];
        let total: f64 = cells.iter().map(|(_, n)| f64::from(*n)).sum();
        let mean = [0, 1, 2].map(|ch| {
            let s: f64 = cells
                .iter()
                .map(|(c, n)| f64::from(c[ch]) * f64::from(*n))
                .sum();
            (s / total).round() as u8
        });
        palette.push(mean);
        for (c, _) in cells {
            entry_of.insert(*c, k);
        }
    }
    let index = colours.iter().map(|c| entry_of[c]).collect();
    (palette, index)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn median_cut_keeps_few_colours_and_cuts_many() {
        let few = [[1, 2, 3], [9, 9, 9], [1, 2, 3]];
        let (palette, index) = median_cut(&few, 255);
        assert_eq!(palette.len(), 2);
        assert_eq!(index.iter().map(|&k| palette[k]).collect::<Vec<_>>(), few);

        let many: Vec<[u8; 3]> = (0..4096u32)
            .map(|k| {
                [
                    (k % 16 * 16) as u8,
                    (k / 16 % 16 * 16) as u8,
                    (k / 256 * 16) as u8,
                ]
            })
            .collect();
        let (palette, index) = median_cut(&many, 255);
        assert!(
            palette.len() <= 255 && palette.len() > 200,
            "{}",
            palette.len()
        );
        // Each colour maps to a close entry, and the result does not depend on order.
        for (c, &k) in many.iter().zip(&index) {
            let d = (0..3).map(|ch| (i32::from(c[ch]) - i32::from(palette[k][ch])).abs());
            assert!(d.max().unwrap() <= 48, "{c:?} -> {:?}", palette[k]);
        }
        let mut reversed = many.clone();
        reversed.reverse();
        let (again, _) = median_cut(&reversed, 255);
        assert_eq!(again, palette);
    }
}
