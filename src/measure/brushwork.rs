//! Brushwork as issue 24 measures it, the same way on a painting's photograph and on a render:
//! how parallel the strokes are (orientation coherence), how far along a stroke the paint stays
//! alike (the along-stroke length scale) and how much of the surface no stroke covers.
//!
//! Every figure is taken on the luminance (Rec. 709 weights on the sRGB-encoded values) of the
//! image scaled bilinearly so that the face is [`FACE_WIDTH`] px wide, over a mask of the face
//! scaled the same way (nearest) and eroded by [`ERODE`] px, so that silhouettes and outlines stay
//! out. On the paintings' faces this gives the figures: coherence 0.336 / 0.471 / 0.268
//! (1887 grey felt hat, 1889 Orsay, 1887 straw hat), 0.451 / 0.567 / 0.365 after the 1 px blur,
//! length scales 7 / 9 / 6 px. The last two sit on the threshold, so another set of sample pixels
//! can move them by a pixel: over eight other sets the straw hat's correlation at 5 px ranged
//! 0.496–0.518 (0.525 with ours), the Orsay's at 9 px 0.495–0.500 (0.493).
//!
//! The bare fraction is read over the face's surface rather than its strokes: a mask made of the
//! strokes cannot see the bare surface between them (on the default portrait at 800 × 1000 the
//! closed skin-stroke mask reads 9.4% bare, the `skin` part's silhouette 12.5%). The figure's
//! bare fraction reads the whole silhouette, every part: the 27% for the default portrait
//! is that figure at 1024 × 1280, unscaled and uneroded (27.4%).

use std::path::{Path, PathBuf};

use rayon::prelude::*;
use serde::Serialize;

use super::median;
use crate::error::{Error, Result};
use crate::output;
use crate::particles::seed::ID_RANK_BITS;
use crate::render::{Frame, Model};
use crate::rng::{Purpose, Stream, hash};
use crate::vocab::LayerKind;

/// The face's width once scaled, pixels: the scale every figure is read at.
pub const FACE_WIDTH: f32 = 400.0;
/// The scaled mask's erosion, pixels: wider than a contour line, so outlines stay out.
pub const ERODE: usize = 8;
/// The structure tensor's smoothing, pixels: about half a stroke's width on a 400 px face.
pub const TENSOR_SIGMA: f32 = 4.0;
/// The blur before the second coherence, pixels: pixel noise alone cannot lower coherence.
pub const BLUR_SIGMA: f32 = 1.0;
/// The Gaussian the high-pass subtracts, pixels: the face's shading goes, the strokes stay.
pub const HIGH_PASS_SIGMA: f32 = 12.0;
/// Pixels the lag correlations are sampled at.
pub const SAMPLES: usize = 20_000;
/// The longest lag, pixels; a length scale of `MAX_LAG + 1` means the correlation stays at or
/// above [`THRESHOLD`] that far.
pub const MAX_LAG: u32 = 39;
/// The correlation a length scale is read at.
pub const THRESHOLD: f32 = 0.5;
/// The closing of a render's skin-stroke mask, pixels: it fills the slivers between strokes.
pub const CLOSE_SKIN: usize = 3;

/// One value per pixel, row-major.
#[derive(Clone, Debug, PartialEq)]
pub struct Plane<T> {
    /// Pixels a row.
    pub width: usize,
    /// Rows.
    pub height: usize,
    /// `width × height` values, top row first.
    pub data: Vec<T>,
}

impl<T: Copy + Send + Sync> Plane<T> {
    /// A plane of `data`, which must hold `width × height` values.
    pub fn new(width: usize, height: usize, data: Vec<T>) -> Self {
        assert_eq!(data.len(), width * height, "a {width}×{height} plane");
        Plane { width, height, data }
    }

    /// The plane scaled by `s` with nearest-neighbour sampling (a mask or a stroke-id buffer).
    pub fn scaled_nearest(&self, s: f32) -> Self {
        let (w, h) = scaled_size(self.width, self.height, s);
        let source = |i: usize, n: usize| (((i as f32 + 0.5) / s) as usize).min(n - 1);
        let xs: Vec<usize> = (0..w).map(|x| source(x, self.width)).collect();
        let data = (0..h)
            .flat_map(|y| {
                let row = source(y, self.height) * self.width;
                xs.iter().map(move |&x| self.data[row + x])
            })
            .collect();
        Plane::new(w, h, data)
    }

    /// The pixels of the window `x0..x1`, `y0..y1`.
    fn window(&self, (x0, y0, x1, y1): (usize, usize, usize, usize)) -> Self {
        let data = (y0..y1)
            .flat_map(|y| self.data[y * self.width + x0..y * self.width + x1].iter().copied())
            .collect();
        Plane::new(x1 - x0, y1 - y0, data)
    }
}

/// The size of a `width × height` image scaled by `s`, at least one pixel a side.
fn scaled_size(width: usize, height: usize, s: f32) -> (usize, usize) {
    let side = |n: usize| ((n as f32 * s).round() as usize).max(1);
    (side(width), side(height))
}

/// Luminance, 0..1, of 8-bit sRGB pixels (R, G, B each): Rec. 709 weights on the encoded values.
pub fn luminance(rgb: &[u8], width: usize, height: usize) -> Plane<f32> {
    let data = rgb
        .chunks_exact(3)
        .map(|p| (0.2126 * p[0] as f32 + 0.7152 * p[1] as f32 + 0.0722 * p[2] as f32) / 255.0)
        .collect();
    Plane::new(width, height, data)
}

/// The plane scaled by `s` with bilinear sampling, pixel centres to pixel centres, the edges
/// clamped.
pub fn scaled_bilinear(p: &Plane<f32>, s: f32) -> Plane<f32> {
    let (w, h) = scaled_size(p.width, p.height, s);
    let source = |i: usize, n: usize| {
        let v = ((i as f32 + 0.5) / s - 0.5).clamp(0.0, (n - 1) as f32);
        let i0 = v as usize;
        (i0, (i0 + 1).min(n - 1), v - i0 as f32)
    };
    let xs: Vec<(usize, usize, f32)> = (0..w).map(|x| source(x, p.width)).collect();
    let mut data = vec![0.0; w * h];
    data.par_chunks_mut(w).enumerate().for_each(|(y, row)| {
        let (y0, y1, fy) = source(y, p.height);
        let (a, b) = (&p.data[y0 * p.width..][..p.width], &p.data[y1 * p.width..][..p.width]);
        for (out, &(x0, x1, fx)) in row.iter_mut().zip(&xs) {
            let top = a[x0] + (a[x1] - a[x0]) * fx;
            let bottom = b[x0] + (b[x1] - b[x0]) * fx;
            *out = top + (bottom - top) * fy;
        }
    });
    Plane::new(w, h, data)
}

/// The mask eroded by a disc of radius `r`: a pixel stays when every pixel within `r` of it is
/// inside, pixels off the plane counting as `outside`.
pub fn eroded(m: &Plane<bool>, r: usize, outside: bool) -> Plane<bool> {
    let w = m.width;
    // Per row, the count of inside pixels before each column.
    let counts: Vec<Vec<u32>> = m
        .data
        .chunks(w)
        .map(|row| {
            std::iter::once(0)
                .chain(row.iter().scan(0, |n, &b| {
                    *n += b as u32;
                    Some(*n)
                }))
                .collect()
        })
        .collect();
    let spans: Vec<(isize, usize)> = (-(r as isize)..=r as isize)
        .map(|dy| (dy, ((r * r) as f32 - (dy * dy) as f32).sqrt() as usize))
        .collect();
    let data = (0..m.data.len())
        .into_par_iter()
        .map(|i| {
            let (x, y) = (i % w, i / w);
            m.data[i]
                && spans.iter().all(|&(dy, half)| {
                    let Some(row) = y.checked_add_signed(dy).filter(|&yy| yy < m.height) else {
                        return outside;
                    };
                    if (x < half || x + half >= w) && !outside {
                        return false;
                    }
                    let (lo, hi) = (x.saturating_sub(half), (x + half).min(w - 1));
                    (counts[row][hi + 1] - counts[row][lo]) as usize == hi - lo + 1
                })
        })
        .collect();
    Plane::new(w, m.height, data)
}

/// The mask closed by a disc of radius `r` (dilated, then eroded): gaps narrower than 2r fill.
pub fn closed(m: &Plane<bool>, r: usize) -> Plane<bool> {
    let not = |p: &Plane<bool>| Plane::new(p.width, p.height, p.data.iter().map(|b| !b).collect());
    let dilated = not(&eroded(&not(m), r, true));
    eroded(&dilated, r, true)
}

/// A normalised Gaussian kernel of `sigma`, truncated at 3σ (rounded, as SciPy's `truncate=3`).
fn kernel(sigma: f32) -> Vec<f32> {
    let radius = (3.0 * sigma + 0.5) as isize;
    let k: Vec<f32> = (-radius..=radius)
        .map(|x| (-(x * x) as f32 / (2.0 * sigma * sigma)).exp())
        .collect();
    let sum: f32 = k.iter().sum();
    k.into_iter().map(|v| v / sum).collect()
}

/// The plane convolved with `k` along its rows, or its columns, the edges clamped.
fn convolve(p: &Plane<f32>, k: &[f32], columns: bool) -> Plane<f32> {
    let (w, h) = (p.width, p.height);
    let r = (k.len() / 2) as isize;
    let mut data = vec![0.0; w * h];
    data.par_chunks_mut(w).enumerate().for_each(|(y, row)| {
        for (x, out) in row.iter_mut().enumerate() {
            *out = k
                .iter()
                .enumerate()
                .map(|(j, &kj)| {
                    let o = j as isize - r;
                    let at = if columns {
                        (y as isize + o).clamp(0, h as isize - 1) as usize * w + x
                    } else {
                        y * w + (x as isize + o).clamp(0, w as isize - 1) as usize
                    };
                    kj * p.data[at]
                })
                .sum();
        }
    });
    Plane::new(w, h, data)
}

/// The plane smoothed by a Gaussian of `sigma` pixels.
pub fn gaussian(p: &Plane<f32>, sigma: f32) -> Plane<f32> {
    let k = kernel(sigma);
    convolve(&convolve(p, &k, false), &k, true)
}

/// The structure tensor of a plane: the products of its Sobel gradients, each smoothed.
#[derive(Clone, Debug)]
pub struct Tensor {
    /// gx·gx, smoothed.
    pub xx: Plane<f32>,
    /// gy·gy, smoothed.
    pub yy: Plane<f32>,
    /// gx·gy, smoothed.
    pub xy: Plane<f32>,
}

impl Tensor {
    /// The tensor of `p`'s Sobel gradients, their products smoothed by a Gaussian of `sigma`.
    pub fn of(p: &Plane<f32>, sigma: f32) -> Tensor {
        let (w, h) = (p.width, p.height);
        let at =
            |x: isize, y: isize| p.data[y.clamp(0, h as isize - 1) as usize * w + x.clamp(0, w as isize - 1) as usize];
        let gradients: Vec<(f32, f32)> = (0..w * h)
            .into_par_iter()
            .map(|i| {
                let (x, y) = ((i % w) as isize, (i / w) as isize);
                let column = |x| at(x, y - 1) + 2.0 * at(x, y) + at(x, y + 1);
                let row = |y| at(x - 1, y) + 2.0 * at(x, y) + at(x + 1, y);
                (column(x + 1) - column(x - 1), row(y + 1) - row(y - 1))
            })
            .collect();
        let product =
            |f: fn((f32, f32)) -> f32| gaussian(&Plane::new(w, h, gradients.iter().map(|&g| f(g)).collect()), sigma);
        Tensor {
            xx: product(|(gx, _)| gx * gx),
            yy: product(|(_, gy)| gy * gy),
            xy: product(|(gx, gy)| gx * gy),
        }
    }

    /// √((Jxx − Jyy)² + 4 Jxy²) / (Jxx + Jyy) at pixel `i`: 1 where every gradient nearby is
    /// parallel, 0 where they point every way (and where there is no gradient).
    pub fn coherence(&self, i: usize) -> f32 {
        let (a, b, c) = (self.xx.data[i], self.yy.data[i], self.xy.data[i]);
        let trace = a + b;
        if trace <= 0.0 {
            return 0.0;
        }
        ((a - b).powi(2) + 4.0 * c * c).sqrt() / trace
    }

    /// The dominant gradient's angle at pixel `i`, radians from +x toward +y (down the image).
    pub fn gradient_angle(&self, i: usize) -> f32 {
        0.5 * (2.0 * self.xy.data[i]).atan2(self.xx.data[i] - self.yy.data[i])
    }
}

/// The plane's value at (x, y) by bilinear interpolation, if the point lies within its pixel
/// centres.
fn bilinear(p: &Plane<f32>, x: f32, y: f32) -> Option<f32> {
    if !(x >= 0.0 && y >= 0.0 && x <= (p.width - 1) as f32 && y <= (p.height - 1) as f32) {
        return None;
    }
    let (x0, y0) = (x as usize, y as usize);
    let (x1, y1) = ((x0 + 1).min(p.width - 1), (y0 + 1).min(p.height - 1));
    let (fx, fy) = (x - x0 as f32, y - y0 as f32);
    let v = |x, y| p.data[y * p.width + x];
    let top = v(x0, y0) + (v(x1, y0) - v(x0, y0)) * fx;
    let bottom = v(x0, y1) + (v(x1, y1) - v(x0, y1)) * fx;
    Some(top + (bottom - top) * fy)
}

/// Pearson's correlation of `h` at each sample pixel with `h` d px away along the sample's
/// direction, for d = 1..=[`MAX_LAG`]; pairs whose far end falls off the plane are left out.
fn lag_correlations(h: &Plane<f32>, samples: &[(usize, (f32, f32))]) -> Vec<f32> {
    (1..=MAX_LAG)
        .map(|d| {
            let (mut n, mut sa, mut sb, mut saa, mut sbb, mut sab) = (0.0f64, 0.0, 0.0, 0.0, 0.0, 0.0);
            for &(i, (dx, dy)) in samples {
                let (x, y) = ((i % h.width) as f32, (i / h.width) as f32);
                let Some(b) = bilinear(h, x + d as f32 * dx, y + d as f32 * dy) else {
                    continue;
                };
                let (a, b) = (h.data[i] as f64, b as f64);
                n += 1.0;
                sa += a;
                sb += b;
                saa += a * a;
                sbb += b * b;
                sab += a * b;
            }
            let cov = sab / n - (sa / n) * (sb / n);
            let var = (saa / n - (sa / n).powi(2)) * (sbb / n - (sb / n).powi(2));
            if n < 2.0 || var <= 0.0 {
                0.0
            } else {
                (cov / var.sqrt()) as f32
            }
        })
        .collect()
}

/// The first lag (1-based) whose correlation is below [`THRESHOLD`], or `MAX_LAG + 1` for none.
pub fn first_below(curve: &[f32]) -> u32 {
    curve
        .iter()
        .position(|&r| r < THRESHOLD)
        .map_or(MAX_LAG + 1, |i| i as u32 + 1)
}

/// The figures of one face.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Brushwork {
    /// Median orientation coherence over the mask, 0..1.
    pub coherence: f32,
    /// The same after a [`BLUR_SIGMA`] blur of the luminance.
    pub blurred_coherence: f32,
    /// The first lag along the strokes at which the high-passed luminance's correlation falls
    /// below [`THRESHOLD`], pixels of the scaled image ([`first_below`]).
    pub length_scale: u32,
    /// The same across the strokes.
    pub width_scale: u32,
    /// The share of the face's surface under no stroke, 0..1 (a render's; none for a photograph).
    pub bare_fraction: Option<f32>,
    /// The same over the figure's whole silhouette, every part (coat, hair...).
    pub figure_bare_fraction: Option<f32>,
    /// The face's width in the image as given, pixels.
    pub face_width: f32,
    /// The mask's pixels measured, after scaling and erosion.
    pub pixels: usize,
    /// The correlation along the strokes at lags 1..=[`MAX_LAG`].
    pub along: Vec<f32>,
    /// The correlation across them.
    pub across: Vec<f32>,
}

impl Brushwork {
    /// One figure a line, as `impasto measure` prints them.
    pub fn table(&self) -> String {
        let share =
            |b: Option<f32>| b.map_or_else(|| "— (no stroke ids)".to_string(), |b| format!("{:.1}%", 100.0 * b));
        format!(
            "coherence {:.3}\nblurred coherence {:.3}\nlength scale {} px\nwidth scale {} px\nbare fraction {}\nfigure bare fraction {}\nface width {:.0} px\n",
            self.coherence,
            self.blurred_coherence,
            self.length_scale,
            self.width_scale,
            share(self.bare_fraction),
            share(self.figure_bare_fraction),
            self.face_width
        )
    }
}

/// Pixels every figure at a mask pixel reaches beyond it: the longest lag, one more for the
/// bilinear sample, and the high-pass's kernel around it (the tensors reach 16 px at most).
/// The planes are cut to the mask's bounds grown by this, so a painting's photograph costs what
/// its face does and the figures are those of the whole image.
fn reach() -> usize {
    MAX_LAG as usize + 1 + kernel(HIGH_PASS_SIGMA).len() / 2
}

/// Measures the face `mask` of the image whose luminance is `luma` (the same size), the face
/// being `face_width` px wide (no bare fraction: [`bare_fraction`] reads it from a render). None
/// when no mask pixel survives the scaling and erosion.
pub fn brushwork(luma: &Plane<f32>, mask: &Plane<bool>, face_width: f32) -> Option<Brushwork> {
    let s = FACE_WIDTH / face_width;
    let luma = scaled_bilinear(luma, s);
    let mask = eroded(&mask.scaled_nearest(s), ERODE, false);
    let (w, h) = (mask.width, mask.height);
    let inside = || mask.data.iter().enumerate().filter(|(_, b)| **b).map(|(i, _)| i);
    let (x0, y0, x1, y1) = inside().fold((w, h, 0, 0), |(a, b, c, d), i| {
        (a.min(i % w), b.min(i / w), c.max(i % w + 1), d.max(i / w + 1))
    });
    if x0 >= x1 {
        return None;
    }
    let r = reach();
    let window = (
        x0.saturating_sub(r),
        y0.saturating_sub(r),
        (x1 + r).min(w),
        (y1 + r).min(h),
    );
    let (luma, mask) = (luma.window(window), mask.window(window));
    let inside: Vec<usize> = mask
        .data
        .iter()
        .enumerate()
        .filter(|(_, b)| **b)
        .map(|(i, _)| i)
        .collect();
    let coherence = |t: &Tensor| median(inside.iter().map(|&i| t.coherence(i)));
    let tensor = Tensor::of(&luma, TENSOR_SIGMA);
    let blurred = Tensor::of(&gaussian(&luma, BLUR_SIGMA), TENSOR_SIGMA);
    let low = gaussian(&luma, HIGH_PASS_SIGMA);
    let high = Plane::new(
        luma.width,
        luma.height,
        luma.data.iter().zip(&low.data).map(|(l, g)| l - g).collect(),
    );
    let mut stream = Stream::new(hash(&[Purpose::MeasureSamples.key()]));
    let picks: Vec<(usize, f32)> = (0..SAMPLES)
        .map(|_| {
            let i = inside[stream.below(inside.len() as u32) as usize];
            (i, tensor.gradient_angle(i))
        })
        .collect();
    let along: Vec<(usize, (f32, f32))> = picks.iter().map(|&(i, a)| (i, (-a.sin(), a.cos()))).collect();
    let across: Vec<(usize, (f32, f32))> = picks.iter().map(|&(i, a)| (i, (a.cos(), a.sin()))).collect();
    let (along, across) = rayon::join(|| lag_correlations(&high, &along), || lag_correlations(&high, &across));
    Some(Brushwork {
        coherence: coherence(&tensor),
        blurred_coherence: coherence(&blurred),
        length_scale: first_below(&along),
        width_scale: first_below(&across),
        bare_fraction: None,
        figure_bare_fraction: None,
        face_width,
        pixels: inside.len(),
        along,
        across,
    })
}

/// The share of the `surface` pixels that no stroke tops (`stroke_id` 0), both scaled and the
/// surface eroded as [`brushwork`] treats its mask for a face `face_width` px wide. None when no
/// surface pixel survives.
pub fn bare_fraction(stroke_id: &Plane<u32>, surface: &Plane<bool>, face_width: f32) -> Option<f32> {
    let s = FACE_WIDTH / face_width;
    let (ids, surface) = (
        stroke_id.scaled_nearest(s),
        eroded(&surface.scaled_nearest(s), ERODE, false),
    );
    let (bare, all) = surface
        .data
        .iter()
        .zip(&ids.data)
        .filter(|(inside, _)| **inside)
        .fold((0usize, 0usize), |(b, n), (_, &id)| (b + (id == 0) as usize, n + 1));
    (all > 0).then(|| bare as f32 / all as f32)
}

/// A sorted list's value at fraction `q` of the way through it (nearest rank).
fn percentile<T: Copy>(sorted: &[T], q: f32) -> T {
    sorted[((sorted.len() - 1) as f32 * q).round() as usize]
}

/// The face's width: the span between the 5th and 95th percentiles of its pixels' columns, so a
/// stray ear or collar does not widen it. None for an empty mask.
pub fn face_width(mask: &Plane<bool>) -> Option<f32> {
    let mut columns: Vec<usize> = (0..mask.data.len())
        .filter(|&i| mask.data[i])
        .map(|i| i % mask.width)
        .collect();
    if columns.is_empty() {
        return None;
    }
    columns.sort_unstable();
    Some((percentile(&columns, 0.95) - percentile(&columns, 0.05)) as f32)
}

/// A render's face when its scene paints a part named `skin`: the pixels topped by the strokes
/// of the paint layers that paint it, closed by [`CLOSE_SKIN`] px. None without such a layer.
pub fn skin_stroke_mask(model: &Model, frame: &Frame) -> Option<Plane<bool>> {
    let skin = model.geometry().surface.part_index("skin")? as u32;
    let painted: Vec<bool> = model
        .paint()
        .layers
        .iter()
        .map(|l| l.spec.kind == LayerKind::Paint && l.spec.placement.parts.contains(&skin))
        .collect();
    if !painted.contains(&true) {
        return None;
    }
    let canvas = frame.canvas;
    let data = canvas
        .stroke_id
        .iter()
        .map(|&id| id != 0 && painted.get(((id - 1) >> ID_RANK_BITS) as usize) == Some(&true))
        .collect();
    let strokes = Plane::new(canvas.width as usize, canvas.height as usize, data);
    Some(closed(&strokes, CLOSE_SKIN))
}

/// A bare head's face: the rows of its silhouette (`part`, 0 off the figure) between the 15th
/// and 60th percentile of the rows it covers, brows to mouth on a bust framed as a bare mesh is.
pub fn silhouette_rows_mask(part: &Plane<u32>) -> Plane<bool> {
    let w = part.width;
    let rows: Vec<usize> = (0..part.height)
        .filter(|y| part.data[y * w..(y + 1) * w].iter().any(|&p| p > 0))
        .collect();
    let (top, bottom) = match rows.is_empty() {
        true => (1, 0),
        false => (percentile(&rows, 0.15), percentile(&rows, 0.60)),
    };
    let data = (0..part.data.len())
        .map(|i| part.data[i] > 0 && (top..=bottom).contains(&(i / w)))
        .collect();
    Plane::new(w, part.height, data)
}

/// A render's face, as [`measure_frame`] reads it.
#[derive(Debug, Clone)]
pub struct FrameFace {
    /// The face: its skin layers' strokes where the scene has them ([`skin_stroke_mask`]), else
    /// its silhouette's face rows ([`silhouette_rows_mask`]).
    pub mask: Plane<bool>,
    /// The surface the bare fraction is read over: the `skin` part's silhouette with the
    /// strokes' mask, the face rows themselves with the silhouette's.
    pub surface: Plane<bool>,
}

/// Finds the face of a rendered frame of `model`.
pub fn frame_face(model: &Model, frame: &Frame) -> FrameFace {
    let part = Plane::new(
        frame.view.width as usize,
        frame.view.height as usize,
        frame.view.part.clone(),
    );
    match (
        skin_stroke_mask(model, frame),
        model.geometry().surface.part_index("skin"),
    ) {
        (Some(mask), Some(skin)) => {
            let surface = part.data.iter().map(|&p| p == skin as u32 + 1).collect();
            FrameFace {
                surface: Plane::new(part.width, part.height, surface),
                mask,
            }
        }
        _ => {
            let rows = silhouette_rows_mask(&part);
            FrameFace {
                surface: rows.clone(),
                mask: rows,
            }
        }
    }
}

/// Measures a rendered frame of `model` on its face ([`frame_face`]), the image read as its 8-bit
/// PNG holds it.
pub fn measure_frame(model: &Model, frame: &Frame) -> Result<Brushwork> {
    let (w, h) = (frame.canvas.width as usize, frame.canvas.height as usize);
    let luma = luminance(&output::rgb8(frame.image), w, h);
    let face = frame_face(model, frame);
    let ids = Plane::new(w, h, frame.canvas.stroke_id.clone());
    let no_face = || {
        Error::Usage(format!(
            "the {w}×{h} render shows no face to measure: frame the head larger"
        ))
    };
    let width = face_width(&face.mask).filter(|&fw| fw > 0.0).ok_or_else(no_face)?;
    let mut figures = brushwork(&luma, &face.mask, width).ok_or_else(no_face)?;
    figures.bare_fraction = bare_fraction(&ids, &face.surface, width);
    let figure = Plane::new(w, h, frame.view.part.iter().map(|&p| p > 0).collect());
    figures.figure_bare_fraction = bare_fraction(&ids, &figure, width);
    Ok(figures)
}

/// Where the face is in an image file.
#[derive(Debug, Clone, PartialEq)]
pub enum Region {
    /// A box `x0, y0, x1, y1` in the image's own pixels (x1, y1 exclusive) and the face's width.
    Box([u32; 4], f32),
    /// A greyscale mask the image's size (white: the face), and the face's width if not the
    /// mask's own ([`face_width`]).
    Mask(PathBuf, Option<f32>),
}

/// Sides of an image measured, pixels: a render's largest.
const MAX_SIDE: u32 = 16384;

/// Bytes a pixel the measure keeps beyond the decoded image (its RGB copy, luma, the face mask
/// and the float planes of the marks), rounded up.
const MEASURE_BYTES_PER_PIXEL: u64 = 64;

/// Reads an image file as 8-bit RGB (PNG or JPEG).
fn read_rgb(path: &Path) -> Result<image::RgbImage> {
    crate::input::image(path, MAX_SIDE, MEASURE_BYTES_PER_PIXEL)
        .map(|i| i.to_rgb8())
        .map_err(|e| Error::image(path, format!("cannot read it as an image (PNG or JPEG): {e}")))
}

/// Measures the face of the photograph or render at `path`, found by `region`.
pub fn measure_image(path: &Path, region: &Region) -> Result<Brushwork> {
    let rgb = read_rgb(path)?;
    let (w, h) = (rgb.width() as usize, rgb.height() as usize);
    let luma = luminance(rgb.as_raw(), w, h);
    let (mask, width) = match region {
        Region::Box([x0, y0, x1, y1], face) => {
            let (x0, y0, x1, y1) = (*x0 as usize, *y0 as usize, *x1 as usize, *y1 as usize);
            if !(x0 < x1 && x1 <= w && y0 < y1 && y1 <= h) {
                return Err(Error::Usage(format!(
                    "--box {x0},{y0},{x1},{y1}: expected X0 < X1 ≤ {w} and Y0 < Y1 ≤ {h}, inside {}'s {w}×{h} pixels",
                    path.display()
                )));
            }
            let data = (0..w * h)
                .map(|i| (x0..x1).contains(&(i % w)) && (y0..y1).contains(&(i / w)))
                .collect();
            (Plane::new(w, h, data), *face)
        }
        Region::Mask(mask_path, face) => {
            let m = crate::input::image(mask_path, MAX_SIDE, 1)
                .map_err(|e| Error::image(mask_path, format!("cannot read it as a mask image: {e}")))?
                .to_luma8();
            if (m.width() as usize, m.height() as usize) != (w, h) {
                return Err(Error::image(
                    mask_path,
                    format!(
                        "is {}×{} pixels, and {} is {w}×{h}: a mask must be its image's size",
                        m.width(),
                        m.height(),
                        path.display()
                    ),
                ));
            }
            let mask = Plane::new(w, h, m.as_raw().iter().map(|&v| v >= 128).collect());
            let own = face_width(&mask)
                .ok_or_else(|| Error::image(mask_path, "has no white pixel: a mask marks the face in white"))?;
            (mask, face.unwrap_or(own))
        }
    };
    if !(width.is_finite() && width > 0.0) {
        return Err(Error::Usage(format!(
            "--face-width {width}: expected a width in pixels above 0"
        )));
    }
    brushwork(&luma, &mask, width).ok_or_else(|| {
        Error::image(
            path,
            format!(
                "the face region keeps no pixel once the face is scaled to {FACE_WIDTH} px and the region eroded by {ERODE} px: give a larger region"
            ),
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plane(w: usize, h: usize, f: impl Fn(usize, usize) -> bool) -> Plane<bool> {
        Plane::new(w, h, (0..w * h).map(|i| f(i % w, i / w)).collect())
    }

    #[test]
    fn erosion_takes_a_disc_off_every_side_and_closing_fills_narrow_gaps() {
        // A 30 × 20 block eroded by 3 keeps 24 × 14; the image's edge erodes it when outside.
        let m = plane(40, 30, |x, y| (5..35).contains(&x) && (5..25).contains(&y));
        let e = eroded(&m, 3, false);
        assert_eq!(e.data.iter().filter(|&&b| b).count(), 24 * 14);
        let full = plane(10, 10, |_, _| true);
        assert_eq!(eroded(&full, 2, false).data.iter().filter(|&&b| b).count(), 36);
        assert!(eroded(&full, 2, true).data.iter().all(|&b| b));
        // A disc, not a square: a corner pixel (3, 3) from a hole is 4.2 px away, kept at r 4.
        let hole = plane(21, 21, |x, y| (x, y) != (10, 10));
        assert!(eroded(&hole, 4, true).data[13 * 21 + 13]);
        assert!(!eroded(&hole, 4, true).data[10 * 21 + 14]);
        // Two blocks 4 px apart join under a closing by 3; 8 px apart they stay apart.
        for (gap, joined) in [(4, true), (8, false)] {
            let m = plane(60, 20, |x, y| (5..20).contains(&y) && (x < 25 || x >= 25 + gap));
            assert_eq!(closed(&m, 3).data[10 * 60 + 25 + gap / 2], joined, "gap {gap}");
        }
    }

    #[test]
    fn scaling_keeps_pixel_centres() {
        let p = Plane::new(4, 1, vec![0.0, 1.0, 2.0, 3.0]);
        assert_eq!(scaled_bilinear(&p, 0.5).data, vec![0.5, 2.5]);
        // Doubled, the row becomes two alike, each clamped at its ends.
        let doubled = scaled_bilinear(&p, 2.0);
        assert_eq!((doubled.width, doubled.height), (8, 2));
        assert_eq!(doubled.data[..8], [0.0, 0.25, 0.75, 1.25, 1.75, 2.25, 2.75, 3.0]);
        assert_eq!(doubled.data[..8], doubled.data[8..]);
        let ids = Plane::new(2, 2, vec![1u32, 2, 3, 4]);
        assert_eq!(ids.scaled_nearest(2.0).data[..4], [1, 1, 2, 2]);
        assert_eq!(ids.scaled_nearest(2.0).data[8..12], [3, 3, 4, 4]);
    }

    #[test]
    fn face_width_and_face_rows() {
        // Columns 10..=109 inside on every row: the 5th and 95th percentiles are 15 and 104.
        let m = plane(120, 10, |x, _| (10..110).contains(&x));
        assert_eq!(face_width(&m), Some(89.0));
        assert_eq!(face_width(&plane(5, 5, |_, _| false)), None);
        // A silhouette over rows 20..=119: its face rows are 35..=79.
        let part = Plane::new(
            8,
            140,
            (0..8 * 140).map(|i| ((20..120).contains(&(i / 8))) as u32).collect(),
        );
        let rows = silhouette_rows_mask(&part);
        let kept: Vec<usize> = (0..140).filter(|y| rows.data[y * 8]).collect();
        assert_eq!((kept[0], *kept.last().unwrap(), kept.len()), (35, 79, 45));
    }

    #[test]
    fn first_below_reads_the_threshold_crossing() {
        assert_eq!(first_below(&[0.9, 0.6, 0.5, 0.49, 0.2]), 4);
        assert_eq!(first_below(&[0.9, 0.8]), MAX_LAG + 1);
    }
}
