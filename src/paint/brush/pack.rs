//! Brushes packed for the compositor: 8-bit bilinear taps sampled `LANES` pixels at a time, at
//! successive halvings of the brush's resolution.

use super::Brush;
use crate::paint::lanes::{LANES, Lanes};

/// A brush laid out for sampling many pixels at once: texel `i` packs the four bilinear taps of
/// the square whose top-left is `i` (`i`, `i + 1`, `i + w`, `i + w + 1`) as 8-bit values in one
/// `u32`, opacity in `taps[i][0]` and height in `taps[i][1]`, so a sample of both is one 8-byte
/// load instead of eight, and the whole 64 × 160 profile is 80 KiB instead of 320 KiB (eight f32
/// taps). 8 bits lose nothing for the generated profiles, which are 8-bit images. Always at least
/// 2 × 2 (a 1-pixel-wide or -high brush is repeated to 2).
pub(crate) struct PackedBrush {
    width: u32,
    height: u32,
    taps: Vec<[u32; 2]>,
}

impl PackedBrush {
    pub(crate) fn new(b: &Brush) -> PackedBrush {
        let (bw, bh) = (b.width as usize, b.height as usize);
        let (w, h) = (bw.max(2), bh.max(2));
        // A plane's value at (x, y) of the repeated brush in 0..=255; an inconsistent brush reads 0
        // where it has no pixel.
        let at = |plane: &[f32], x: usize, y: usize| {
            let (x, y) = (x.min(w - 1) % bw.max(1), y.min(h - 1) % bh.max(1));
            let o = plane.get(y * bw + x).copied().unwrap_or(0.0);
            (o.clamp(0.0, 1.0) * 255.0).round() as u32
        };
        let quad = |plane: &[f32], x: usize, y: usize| {
            at(plane, x, y) | at(plane, x + 1, y) << 8 | at(plane, x, y + 1) << 16 | at(plane, x + 1, y + 1) << 24
        };
        let taps = (0..w * h)
            .map(|i| {
                let (x, y) = (i % w, i / w);
                [quad(&b.opacity, x, y), quad(&b.relief, x, y)]
            })
            .collect();
        PackedBrush {
            width: w as u32,
            height: h as u32,
            taps,
        }
    }

    /// Bilinear opacity and height at `LANES` points (`u` across, `v` along), mapped as in
    /// [`Brush::sample`] but with `u` and `v` clamped into [0, 1]: callers mask the points outside
    /// themselves.
    #[inline(always)]
    pub(crate) fn sample_lanes<V: Lanes>(&self, u: V, v: V) -> (V, V) {
        let (w, h) = (self.width as f32, self.height as f32);
        let (zero, one) = (V::splat(0.0), V::splat(1.0));
        let x = (u.max(zero).min(one) * V::splat(w) - V::splat(0.5)).max(zero);
        let y = ((one - v.max(zero).min(one)) * V::splat(h) - V::splat(0.5)).max(zero);
        let x0 = x.floor().min(V::splat(w - 2.0));
        let y0 = y.floor().min(V::splat(h - 2.0));
        let (fx, fy) = ((x - x0).min(one), (y - y0).min(one));
        let at = (y0 * V::splat(w) + x0).to_i32();
        let q: [[u32; 2]; LANES] = std::array::from_fn(|l| self.taps.get(at[l] as usize).copied().unwrap_or([0, 0]));
        (
            bilinear(V::bytes(&q.map(|t| t[0])), fx, fy),
            bilinear(V::bytes(&q.map(|t| t[1])), fx, fy),
        )
    }
}

/// A brush at successive halvings of its resolution, so a stroke a few pixels wide samples a
/// profile about as fine as its pixels: point samples of the full 64-texel width on a 5-pixel
/// stroke alias the bristles into noise that changes with every sub-pixel move of a turntable.
pub(crate) struct BrushLevels {
    /// Level k is the brush box-filtered 2^k times in each direction; at least 2 × 2 texels.
    levels: Vec<PackedBrush>,
}

impl BrushLevels {
    /// The brush and its halvings down to 4 texels across.
    pub(crate) fn new(b: &Brush) -> BrushLevels {
        BrushLevels {
            levels: b.levels().iter().map(PackedBrush::new).collect(),
        }
    }

    /// The level for a stroke `width` × `length` pixels ([`level_for`]).
    #[inline(always)]
    pub(crate) fn for_stroke(&self, width: f32, length: f32) -> &PackedBrush {
        let base = &self.levels[0];
        &self.levels[level_for(base.width, base.height, self.levels.len(), width, length)]
    }
}

/// Which of `count` halvings of a `base_width` × `base_height` brush a stroke `width` × `length`
/// pixels (or texels) takes: the finest whose texels are at least as large as the pixels along
/// the axis that is minified less, so the bristles stay as sharp as the pixels can show along
/// that axis and blur only along the other.
#[inline(always)]
pub(crate) fn level_for(base_width: u32, base_height: u32, count: usize, width: f32, length: f32) -> usize {
    let texels_per_pixel = (base_width as f32 / width.max(1e-3)).min(base_height as f32 / length.max(1e-3));
    let k = texels_per_pixel.max(1.0).log2().floor() as usize;
    k.min(count - 1)
}

impl Brush {
    /// The brush and its halvings down to 4 texels across, finest first.
    pub(crate) fn levels(&self) -> Vec<Brush> {
        let mut levels = vec![self.clone()];
        while let Some(last) = levels.last().filter(|l| l.width >= 8 && l.height >= 8) {
            let half = last.halved();
            levels.push(half);
        }
        levels
    }

    /// The brush at half its resolution (sizes rounded up), each texel the mean of a 2 × 2
    /// block (an odd last row or column averaged with itself).
    pub(crate) fn halved(&self) -> Brush {
        let (w, h) = (self.width as usize, self.height as usize);
        let (hw, hh) = (w.div_ceil(2), h.div_ceil(2));
        let half = |plane: &[f32]| -> Vec<f32> {
            (0..hw * hh)
                .map(|i| {
                    let (x, y) = (2 * (i % hw), 2 * (i / hw));
                    let at = |x: usize, y: usize| plane[y.min(h - 1) * w + x.min(w - 1)];
                    0.25 * (at(x, y) + at(x + 1, y) + at(x, y + 1) + at(x + 1, y + 1))
                })
                .collect()
        };
        Brush {
            name: self.name.clone(),
            width: hw as u32,
            height: hh as u32,
            opacity: half(&self.opacity),
            relief: half(&self.relief),
        }
    }
}

/// Four 8-bit taps mixed by the fractions `fx`, `fy`, as 0..1. A function, not a closure: the
/// AVX2 build of the compositor compiles only functions for AVX2, and a closure that is not
/// inlined calls each lane operation (the paint stage took 0.32 s for 0.16 s so).
#[inline(always)]
fn bilinear<V: Lanes>([t00, t01, t10, t11]: [V; 4], fx: V, fy: V) -> V {
    let top = t00 + (t01 - t00) * fx;
    let bot = t10 + (t11 - t10) * fx;
    (top + (bot - top) * fy) * V::splat(1.0 / 255.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::paint::brush::BrushKind;

    #[test]
    fn levels_keep_the_brushs_paint_and_match_the_strokes_pixels() {
        let brush = Brush::generated(BrushKind::Long, 1);
        let half = brush.halved();
        assert_eq!((half.width, half.height), (brush.width / 2, brush.height / 2));
        let mean = |v: &[f32]| v.iter().sum::<f32>() / v.len() as f32;
        assert!((mean(&half.opacity) - mean(&brush.opacity)).abs() < 0.01);
        assert!((mean(&half.relief) - mean(&brush.relief)).abs() < 0.01);
        let levels = BrushLevels::new(&brush);
        let widths: Vec<u32> = levels.levels.iter().map(|l| l.width).collect();
        assert_eq!(widths.first(), Some(&brush.width));
        assert!(
            *widths.last().unwrap() >= 4 && widths.windows(2).all(|w| w[1] == w[0] / 2),
            "{widths:?}"
        );
        // A stroke as wide as the brush samples it whole; one a quarter as wide (and as long), at
        // a quarter; a thin long one is minified along its width only as far as its length allows.
        let (w, h) = (brush.width as f32, brush.height as f32);
        assert_eq!(levels.for_stroke(w, h).width, brush.width);
        assert_eq!(levels.for_stroke(w / 4.0, h / 4.0).width, brush.width / 4);
        assert_eq!(levels.for_stroke(w / 8.0, h / 2.0).width, brush.width / 2);
        assert_eq!(levels.for_stroke(0.01, 0.01).width, *widths.last().unwrap());
    }
}
