//! Brushes: procedural oil-paint profiles (`generate`), the committed catalogue and user brush
//! images (`asset`), and the packed levels the compositor samples (`pack`).

mod asset;
mod generate;
mod pack;

pub use asset::height_path;
pub use generate::{BrushImages, BrushKind, catalogue, generate};
pub(crate) use pack::{BrushLevels, PackedBrush, level_for};

/// Paint units of a white height pixel. A brush keeps its height profile in 0..1 of this; a loaded
/// body stands about 1 unit (grey 128), the ridge where the paint piles at the landing end up to 2.
pub const HEIGHT_RANGE: f32 = 2.0;

/// The pile of paint near the landing end (t ≈ 0.08) on a body of 1, `t` along the stroke
/// (0 = landing): it shapes both the generated height profiles and the derived ones.
fn landing_ridge(t: f32) -> f32 {
    1.0 + 0.6 * (-((t - 0.08) * 12.0).powi(2)).exp()
}

/// A brush ready for sampling: its opacity (0..1) and height (0..1 of [`HEIGHT_RANGE`] paint
/// units) profiles, each row-major, row 0 = top of image, `width × height` values.
#[derive(Clone, Debug, PartialEq)]
pub struct Brush {
    /// The brush's name (a catalogue name like `long-2`, or the file stem).
    pub name: String,
    /// Width in pixels (across the stroke).
    pub width: u32,
    /// Height in pixels (along the stroke).
    pub height: u32,
    /// Opacity per pixel, 0..1.
    pub opacity: Vec<f32>,
    /// Height of the paint the brush lays down where it is opaque; a dry stroke lays less.
    pub relief: Vec<f32>,
}

impl Brush {
    /// A brush of an opacity profile alone: its height derived, so that any image paints.
    ///
    /// The paint stands as the square root of its opacity (thin where translucent), piled up by
    /// the landing ridge near the landing end: the height every brush had before brushes carried one.
    pub fn from_opacity(name: &str, width: u32, height: u32, opacity: Vec<f32>) -> Brush {
        let rows = height.max(1) as f32;
        let relief = opacity
            .iter()
            .enumerate()
            .map(|(i, &o)| {
                let v = 1.0 - ((i / width.max(1) as usize) as f32 + 0.5) / rows;
                (o.max(0.0).sqrt() * landing_ridge(v) / HEIGHT_RANGE).min(1.0)
            })
            .collect();
        Brush {
            name: name.to_string(),
            width,
            height,
            opacity,
            relief,
        }
    }

    /// Bilinear opacity at `u` across the width and `v` along the stroke, both in [0, 1].
    ///
    /// `v = 0` is the landing end (bottom row), `v = 1` the lifting end (top row). Pixel
    /// centres sit at `u = (x + 0.5) / width`, `v = 1 - (y + 0.5) / height`; between the
    /// outermost centres and the [0, 1] bounds the edge pixel is held. Outside [0, 1] (or
    /// NaN) the result is 0. Hot path: no allocation, one slice check, no panics even for
    /// an inconsistent hand-built `Brush`.
    #[inline]
    pub fn sample(&self, u: f32, v: f32) -> f32 {
        self.bilinear(&self.opacity, u, v)
    }

    /// Bilinear height (0..1 of [`HEIGHT_RANGE`]) at `u`, `v`, as [`Brush::sample`] samples opacity.
    #[inline]
    pub fn sample_relief(&self, u: f32, v: f32) -> f32 {
        self.bilinear(&self.relief, u, v)
    }

    #[inline]
    fn bilinear(&self, plane: &[f32], u: f32, v: f32) -> f32 {
        if !(0.0..=1.0).contains(&u) || !(0.0..=1.0).contains(&v) {
            return 0.0;
        }
        let w = self.width as usize;
        let h = self.height as usize;
        if w < 2 || h < 2 {
            return self.sample_degenerate(plane, u, v);
        }
        // Continuous pixel coordinates. Below the first pixel centre they clamp to 0; `x0`
        // stops at w - 2 so that `x0 + 1` is always a column, and the fraction is capped at
        // 1, which holds the last pixel between its centre and the edge.
        let x = (u * w as f32 - 0.5).max(0.0);
        let y = ((1.0 - v) * h as f32 - 0.5).max(0.0);
        let x0 = (x as usize).min(w - 2);
        let y0 = (y as usize).min(h - 2);
        let fx = (x - x0 as f32).min(1.0);
        let fy = (y - y0 as f32).min(1.0);
        // One range check covers all four taps (two rows of two, `w` apart).
        let i = y0 * w + x0;
        let Some(q) = plane.get(i..i + w + 2) else {
            return 0.0;
        };
        let top = q[0] + (q[1] - q[0]) * fx;
        let bot = q[w] + (q[w + 1] - q[w]) * fx;
        top + (bot - top) * fy
    }

    /// Nearest-pixel fallback for 1-pixel-wide or -high brushes (cold path).
    #[cold]
    fn sample_degenerate(&self, plane: &[f32], u: f32, v: f32) -> f32 {
        let (w, h) = (self.width as usize, self.height as usize);
        if w == 0 || h == 0 {
            return 0.0;
        }
        let x = ((u * w as f32) as usize).min(w - 1);
        let y = (((1.0 - v) * h as f32) as usize).min(h - 1);
        plane.get(y * w + x).copied().unwrap_or(0.0)
    }
}

/// How a stroke of dryness `dry` (0 loaded, 1 dry) lays paint: the brush opacity under
/// `floor` lays none, the rest is stretched by `gain` back to 0..1, so a dry brush catches only
/// on its bristles.
pub(crate) fn dry_response(dry: f32) -> (f32, f32) {
    let floor = 0.85 * dry;
    (floor, 1.0 / (1.0 - floor))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn test_brush() -> Brush {
        // 3 x 2: top row 0.0 0.5 1.0, bottom row 0.2 0.4 0.6.
        Brush {
            name: "t".into(),
            width: 3,
            height: 2,
            opacity: vec![0.0, 0.5, 1.0, 0.2, 0.4, 0.6],
            relief: vec![0.6, 0.4, 0.2, 1.0, 0.5, 0.0],
        }
    }

    fn close(a: f32, b: f32) -> bool {
        (a - b).abs() < 1e-5
    }

    #[test]
    fn sample_hits_pixel_centres() {
        let b = test_brush();
        for y in 0..2 {
            for x in 0..3 {
                let u = (x as f32 + 0.5) / 3.0;
                let v = 1.0 - (y as f32 + 0.5) / 2.0;
                let want = b.opacity[y * 3 + x];
                assert!(close(b.sample(u, v), want), "({x},{y})");
                assert!(close(b.sample_relief(u, v), b.relief[y * 3 + x]), "({x},{y})");
            }
        }
        // Same on a real profile.
        let images = generate(BrushKind::General, 1);
        let br = Brush::generated(BrushKind::General, 1);
        assert_eq!(br.name, "general-1");
        for &(x, y) in &[(32u32, 80u32), (20, 150), (40, 10), (31, 100)] {
            let u = (x as f32 + 0.5) / br.width as f32;
            let v = 1.0 - (y as f32 + 0.5) / br.height as f32;
            let px = |img: &image::GrayImage| img.get_pixel(x, y)[0] as f32 / 255.0;
            assert!(close(br.sample(u, v), px(&images.opacity)));
            assert!(close(br.sample_relief(u, v), px(&images.height)));
        }
    }

    #[test]
    fn sample_interpolates_and_orients() {
        let b = test_brush();
        // Halfway between the two top-row centres 0 and 1 (u = 1/3), top row centre v = 0.75.
        assert!(close(b.sample(1.0 / 3.0, 0.75), 0.25));
        // Halfway between rows at the middle column: (0.5 + 0.4) / 2.
        assert!(close(b.sample(0.5, 0.5), 0.45));
        // Bilinear in both: centre of the 4 left pixels.
        assert!(close(b.sample(1.0 / 3.0, 0.5), (0.0 + 0.5 + 0.2 + 0.4) / 4.0));
        // v = 0 is the landing end = bottom row, v = 1 the top row.
        assert!(close(b.sample(0.5, 0.0), 0.4));
        assert!(close(b.sample(0.5, 1.0), 0.5));
        assert!(close(b.sample(0.0, 0.0), 0.2));
        assert!(close(b.sample(1.0, 1.0), 1.0));
    }

    #[test]
    fn sample_is_zero_outside() {
        let b = test_brush();
        for (u, v) in [
            (-0.01, 0.5),
            (1.01, 0.5),
            (0.5, -0.01),
            (0.5, 1.01),
            (f32::NAN, 0.5),
            (0.5, f32::INFINITY),
        ] {
            assert_eq!(b.sample(u, v), 0.0, "({u},{v})");
            assert_eq!(b.sample_relief(u, v), 0.0, "({u},{v})");
        }
        // An inconsistent hand-built brush or a degenerate one never panics.
        let bad = Brush {
            name: "bad".into(),
            width: 4,
            height: 4,
            opacity: vec![1.0; 3],
            relief: vec![],
        };
        assert_eq!(bad.sample(0.9, 0.1), 0.0);
        assert_eq!(bad.sample_relief(0.9, 0.1), 0.0);
        let one = Brush::from_opacity("one", 1, 1, vec![0.49]);
        assert!(close(one.sample(0.3, 0.6), 0.49));
        assert!(close(
            one.sample_relief(0.3, 0.6),
            0.7 * landing_ridge(0.5) / HEIGHT_RANGE
        ));
    }

    #[test]
    fn derived_height_is_the_root_of_opacity_piled_at_the_landing() {
        // 1 × 4: rows from the lift (top) to the landing (bottom).
        let b = Brush::from_opacity("d", 1, 4, vec![1.0, 0.25, 1.0, 1.0]);
        let want = |o: f32, v: f32| o.sqrt() * landing_ridge(v) / HEIGHT_RANGE;
        let got = &b.relief;
        for (i, (o, v)) in [(1.0, 0.875), (0.25, 0.625), (1.0, 0.375), (1.0, 0.125)]
            .iter()
            .enumerate()
        {
            assert!(close(got[i], want(*o, *v)), "row {i}: {} vs {}", got[i], want(*o, *v));
        }
        assert!(got[3] > 1.2 * got[2], "no ridge at the landing: {got:?}");
    }
}
