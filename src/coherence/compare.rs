//! One frame pair measured: every surface pixel of frame t warped into frame t+1, the co-visible
//! ones compared, and the strokes of t looked for in t+1.

use glam::DVec2;
use rayon::prelude::*;
use serde::Serialize;

use super::read::RenderedFrame;
use super::warp::object_motion;

/// How far frame t+1's depth may differ from the warped point's, relative to its depth, for the
/// point to count as seen in both. The warped point lies on the same smooth surface, so only
/// where it falls within the pixel moves its depth: half a pixel on a surface at angle θ to the
/// image is tan θ / (2 · focal) of the depth, 0.04% at 45° at 480 × 600 (focal 1203 px), so 1%
/// keeps slopes up to 87°; at the portrait's 1.2 m it still refuses a surface 12 mm in front
/// (the nose over the cheek stands 20–30 mm off). On a 5° turn of the portrait the co-visible
/// share goes from 97.3% at 0.2% to 99.0% at 5%, and the same-stroke share moves under a point.
pub const DEPTH_TOLERANCE: f64 = 0.01;

/// Pixels a stroke covers in frame t for the strokes-kept share to count it: smaller ones are
/// slivers at the silhouette or under other strokes, which come and go with a pixel's change.
pub const MIN_STROKE_PIXELS: u32 = 20;

/// The least base difference the ratio divides by: a millionth, a fifteenth of a 16-bit step.
/// Below it the two base renders are the same picture as displayed (a frame against itself
/// differs by 2·10⁻¹⁶, the warp's rounding) and the ratio would be rounding over rounding.
pub const MIN_BASE_FOR_RATIO: f64 = 1e-6;

/// The measures of one frame pair. A share or difference over no pixels (or strokes) is `None`.
#[derive(Debug, Clone, Serialize)]
pub struct PairMeasures {
    /// Frame t, as the report names it (its number, or its file name).
    pub from: String,
    /// Frame t+1.
    pub to: String,
    /// Pixels of frame t with a surface (finite depth).
    pub surface_pixels: u64,
    /// Of those, the share seen in frame t+1 too: in its image and at the depth it has there.
    pub covisible: Option<f64>,
    /// Mean absolute luma difference of the painting over the co-visible pixels, 0..1.
    pub painting: Option<f64>,
    /// The same for the `base` AOV, the smooth lit surface: what the light alone changes.
    pub base: Option<f64>,
    /// `painting / base`, when base is at least `MIN_BASE_FOR_RATIO`.
    pub ratio: Option<f64>,
    /// Of the co-visible pixels that show a stroke in frame t, the share that show the same
    /// stroke after warping.
    pub same_stroke: Option<f64>,
    /// Strokes covering at least `MIN_STROKE_PIXELS` surface pixels in frame t.
    pub strokes: u64,
    /// Of those, the share with any pixel in frame t+1.
    pub strokes_kept: Option<f64>,
}

/// Counts and sums over some rows of frame t, added up in row order so the result does not
/// depend on the thread count.
#[derive(Default, Clone, Copy)]
struct Tally {
    surface: u64,
    covisible: u64,
    painting: f64,
    base: f64,
    stroked: u64,
    same_stroke: u64,
}

impl Tally {
    fn add(self, o: Tally) -> Tally {
        Tally {
            surface: self.surface + o.surface,
            covisible: self.covisible + o.covisible,
            painting: self.painting + o.painting,
            base: self.base + o.base,
            stroked: self.stroked + o.stroked,
            same_stroke: self.same_stroke + o.same_stroke,
        }
    }
}

/// `part / whole`, when there is a whole.
fn share(part: f64, whole: f64) -> Option<f64> {
    (whole > 0.0).then(|| part / whole)
}

/// Measures the pair (`t`, `next`), named `from` and `to`.
pub fn compare(t: &RenderedFrame, next: &RenderedFrame, from: String, to: String) -> PairMeasures {
    let motion = object_motion(t.object, next.object);
    let (w, h) = (t.camera.width as usize, t.camera.height as usize);
    let (nw, nh) = (next.camera.width as usize, next.camera.height as usize);
    let agrees = |seen: f32, expected: f64| (seen as f64 - expected).abs() <= DEPTH_TOLERANCE * expected;
    let rows: Vec<Tally> = (0..h)
        .into_par_iter()
        .map(|y| {
            let mut tally = Tally::default();
            for x in 0..w {
                let i = y * w + x;
                let depth = t.depth[i];
                if !(depth.is_finite() && depth > 0.0) {
                    continue;
                }
                tally.surface += 1;
                let p = t
                    .camera
                    .unproject(DVec2::new(x as f64 + 0.5, y as f64 + 0.5), depth as f64);
                let Some((at, expected)) = next.camera.project(motion.transform_point3(p)) else {
                    continue;
                };
                if !(at.x >= 0.0 && at.y >= 0.0 && at.x < nw as f64 && at.y < nh as f64) {
                    continue;
                }
                let j = at.y as usize * nw + at.x as usize;
                if !agrees(next.depth[j], expected) {
                    continue;
                }
                tally.covisible += 1;
                let same_surface = |k: usize| agrees(next.depth[k], expected);
                tally.painting += (t.luma[i] as f64 - bilinear(&next.luma, nw, nh, at, same_surface)).abs();
                tally.base += (t.base[i] as f64 - bilinear(&next.base, nw, nh, at, same_surface)).abs();
                if t.ids[i] != 0 {
                    tally.stroked += 1;
                    tally.same_stroke += (next.ids[j] == t.ids[i]) as u64;
                }
            }
            tally
        })
        .collect();
    let tally = rows.into_iter().fold(Tally::default(), Tally::add);
    let covisible = tally.covisible as f64;
    let painting = share(tally.painting, covisible);
    let base = share(tally.base, covisible);
    let (strokes, kept) = strokes_kept(t, next);
    PairMeasures {
        from,
        to,
        surface_pixels: tally.surface,
        covisible: share(covisible, tally.surface as f64),
        painting,
        base,
        ratio: painting
            .zip(base)
            .filter(|&(_, b)| b >= MIN_BASE_FOR_RATIO)
            .map(|(p, b)| p / b),
        same_stroke: share(tally.same_stroke as f64, tally.stroked as f64),
        strokes,
        strokes_kept: share(kept as f64, strokes as f64),
    }
}

/// `values` (w × h) at pixel position `at`, bilinear over the four nearest pixel centres that
/// show the same surface (`same_surface`), weights renormalised: across a silhouette the
/// backdrop does not bleed in. The pixel `at` falls in is one of the four, with at least a
/// quarter of the weight, and the caller has checked it.
fn bilinear(values: &[f32], w: usize, h: usize, at: DVec2, same_surface: impl Fn(usize) -> bool) -> f64 {
    let corner = at - DVec2::splat(0.5);
    let (x0, y0) = (corner.x.floor(), corner.y.floor());
    let (ax, ay) = (corner.x - x0, corner.y - y0);
    let (mut sum, mut weight) = (0.0, 0.0);
    for (dx, dy, k) in [
        (0, 0, (1.0 - ax) * (1.0 - ay)),
        (1, 0, ax * (1.0 - ay)),
        (0, 1, (1.0 - ax) * ay),
        (1, 1, ax * ay),
    ] {
        let (x, y) = (x0 as i64 + dx, y0 as i64 + dy);
        if x < 0 || y < 0 || x >= w as i64 || y >= h as i64 {
            continue;
        }
        let i = y as usize * w + x as usize;
        if k > 0.0 && same_surface(i) {
            sum += k * values[i] as f64;
            weight += k;
        }
    }
    sum / weight
}

/// The strokes covering at least `MIN_STROKE_PIXELS` surface pixels of `t`, and how many of
/// them show anywhere in `next`.
fn strokes_kept(t: &RenderedFrame, next: &RenderedFrame) -> (u64, u64) {
    let mut covering: Vec<u32> = t
        .ids
        .iter()
        .zip(&t.depth)
        .filter(|&(&id, d)| id != 0 && d.is_finite())
        .map(|(&id, _)| id)
        .collect();
    covering.par_sort_unstable();
    let mut seen: Vec<u32> = next.ids.iter().copied().filter(|&id| id != 0).collect();
    seen.par_sort_unstable();
    seen.dedup();
    let (mut strokes, mut kept) = (0, 0);
    for run in covering.chunk_by(|a, b| a == b) {
        if run.len() >= MIN_STROKE_PIXELS as usize {
            strokes += 1;
            kept += seen.binary_search(&run[0]).is_ok() as u64;
        }
    }
    (strokes, kept)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bilinear_interpolates_between_centres_and_skips_another_surface() {
        // 3 × 2 values; pixel centres at x + 0.5, y + 0.5.
        let values = [0.0, 1.0, 2.0, 10.0, 11.0, 12.0];
        let all = |_: usize| true;
        assert_eq!(bilinear(&values, 3, 2, DVec2::new(1.5, 0.5), all), 1.0);
        assert!((bilinear(&values, 3, 2, DVec2::new(1.0, 1.0), all) - 5.5).abs() < 1e-12);
        // Pixel 4 (value 11) is another surface: the other three share its weight.
        let not_4 = |i: usize| i != 4;
        assert!((bilinear(&values, 3, 2, DVec2::new(1.0, 1.0), not_4) - 11.0 / 3.0).abs() < 1e-12);
        // At the border the pixels outside the image drop out.
        assert_eq!(bilinear(&values, 3, 2, DVec2::new(0.2, 0.5), all), 0.0);
    }
}
