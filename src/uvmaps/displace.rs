//! The displacement map of a pattern (its luminance through a levels adjustment, as 16-bit
//! greyscale) and the tangent-space normal map of that displacement.
//!
//! The luminance is of the pattern over black (Rec. 709 weights on the sRGB-encoded values, an
//! image editor's "desaturate"), so bare canvas is the lowest paint and a stroke's thinning alpha
//! thins its paint. The levels are an image editor's: input black and white points, a gamma that
//! brightens the mid-tones above 1 (`x^(1/gamma)`), and an output range. Contrast between
//! neighbouring strokes is what reads as thick paint, which is why the levels are there.

use crate::error::{Error, Result};

use super::stamp::Pattern;

/// A levels adjustment, each value 0..1 of the full range.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Levels {
    /// Input black point: this luminance and below map to `out_low`.
    pub black: f32,
    /// Input white point: this luminance and above map to `out_high`.
    pub white: f32,
    /// Mid-tone gamma, above 0: above 1 brightens, below 1 darkens.
    pub gamma: f32,
    /// Output of the black point.
    pub out_low: f32,
    /// Output of the white point.
    pub out_high: f32,
}

impl Default for Levels {
    fn default() -> Self {
        Levels {
            black: 0.0,
            white: 1.0,
            gamma: 1.0,
            out_low: 0.0,
            out_high: 1.0,
        }
    }
}

impl Levels {
    /// Checks the values; `at` names where they were given (a flag or `file:line:col`).
    pub fn checked(self, at: &str) -> Result<Levels> {
        let fail = |message: String| {
            Err(Error::Scene {
                location: at.to_string(),
                message,
            })
        };
        let unit = |v: f32| (0.0..=1.0).contains(&v);
        if !(unit(self.black) && unit(self.white)) || self.black >= self.white {
            return fail(format!(
                "levels black {} and white {}: expected 0 <= black < white <= 1",
                self.black, self.white
            ));
        }
        if !(self.gamma.is_finite() && self.gamma > 0.0 && self.gamma <= 10.0) {
            return fail(format!(
                "levels gamma {}: expected a number above 0, at most 10",
                self.gamma
            ));
        }
        if !(unit(self.out_low) && unit(self.out_high)) {
            return fail(format!(
                "output range {}..{}: expected both ends within 0..1",
                self.out_low, self.out_high
            ));
        }
        Ok(self)
    }

    /// The adjusted value of luminance `x` (0..1): non-decreasing in `x` when `out_low <= out_high`.
    pub fn apply(&self, x: f32) -> f32 {
        let t = ((x - self.black) / (self.white - self.black)).clamp(0.0, 1.0);
        self.out_low + (self.out_high - self.out_low) * t.powf(1.0 / self.gamma)
    }
}

/// A displacement map: heights 0..1, row-major, top row first.
#[derive(Clone, Debug, PartialEq)]
pub struct Displacement {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Heights, 0..1.
    pub heights: Vec<f32>,
}

/// The luminance (0..1) of a premultiplied sRGB-encoded RGBA pixel over black.
pub fn luminance(premultiplied: [u8; 4]) -> f32 {
    (0.2126 * premultiplied[0] as f32 + 0.7152 * premultiplied[1] as f32 + 0.0722 * premultiplied[2] as f32) / 255.0
}

/// The pattern desaturated and levelled.
pub fn displacement(pattern: &Pattern, levels: &Levels) -> Displacement {
    let heights = pattern
        .premultiplied()
        .chunks_exact(4)
        .map(|p| levels.apply(luminance([p[0], p[1], p[2], p[3]])))
        .collect();
    Displacement {
        width: pattern.width(),
        height: pattern.height(),
        heights,
    }
}

impl Displacement {
    /// As a 16-bit greyscale PNG.
    pub fn encode_png(&self) -> Vec<u8> {
        let samples: Vec<u16> = self
            .heights
            .iter()
            .map(|h| (h.clamp(0.0, 1.0) * 65535.0 + 0.5) as u16)
            .collect();
        crate::output::encode_grey16_png(&samples, self.width, self.height)
    }

    /// The tangent-space normal map of this relief as RGB8 (`0.5 + 0.5 n`), OpenGL's convention
    /// as Blender and glTF read it: +x right, +y up the image, +z out of the surface. `strength`
    /// is the slope of a height step of 1 across one pixel; gradients are central differences,
    /// edges held.
    pub fn normal_map(&self, strength: f32) -> Vec<u8> {
        let (w, h) = (self.width as usize, self.height as usize);
        let at = |x: usize, y: usize| self.heights[y * w + x];
        let mut out = Vec::with_capacity(w * h * 3);
        for y in 0..h {
            for x in 0..w {
                let dx = (at((x + 1).min(w - 1), y) - at(x.saturating_sub(1), y)) * 0.5;
                let dy_down = (at(x, (y + 1).min(h - 1)) - at(x, y.saturating_sub(1))) * 0.5;
                let n = glam::Vec3::new(-strength * dx, strength * dy_down, 1.0).normalize();
                out.extend(n.to_array().map(|c| ((0.5 + 0.5 * c) * 255.0 + 0.5) as u8));
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn levels_map_black_white_and_gamma() {
        let l = Levels {
            black: 0.2,
            white: 0.6,
            gamma: 2.0,
            out_low: 0.1,
            out_high: 0.9,
        };
        assert_eq!(l.apply(0.0), 0.1);
        assert_eq!(l.apply(0.2), 0.1);
        assert!((l.apply(0.6) - 0.9).abs() < 1e-6);
        assert!((l.apply(1.0) - 0.9).abs() < 1e-6);
        // Half way in, gamma 2: sqrt(0.5) of the range.
        assert!((l.apply(0.4) - (0.1 + 0.8 * 0.5f32.sqrt())).abs() < 1e-5);
        assert!(Levels::default().checked("x").is_ok());
        for bad in [
            Levels { black: 0.7, ..l },
            Levels { gamma: 0.0, ..l },
            Levels { out_high: 1.5, ..l },
        ] {
            assert!(
                bad.checked("--levels")
                    .unwrap_err()
                    .to_string()
                    .starts_with("--levels: ")
            );
        }
    }

    #[test]
    fn a_ramp_to_the_right_tilts_the_normal_left() {
        let d = Displacement {
            width: 3,
            height: 1,
            heights: vec![0.0, 0.5, 1.0],
        };
        let n = d.normal_map(1.0);
        // Middle pixel: slope 0.5 rising to +x, so the normal leans to -x (red below 128), none in y.
        assert!(n[3] < 128 && n[4] == 128 && n[5] > 200, "{n:?}");
    }
}
