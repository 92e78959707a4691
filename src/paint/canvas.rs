//! The canvas before the figure's strokes: its buffers, the primed ground with its weave and the
//! underpainting, and the backdrop's strokes around the figure.

use glam::{Vec2, Vec3};
use rayon::prelude::*;

use crate::paint::marks::Marks;
use crate::paint::stroke::MAX_POINTS;
use crate::paint::view::{Fringe, ScreenStroke, SurfaceView};
use crate::rng::{Purpose, Stream, hash};

/// The painting as it builds up. Pixel space, row-major, top row first.
///
/// Height is in paint units: an opaque stroke of thickness 1 raises a flat spot by about 1;
/// the impasto pass turns units into relief with its `relief` factor.
#[derive(Clone, Debug, Default)]
pub struct Canvas {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Linear RGB, opaque.
    pub color: Vec<Vec3>,
    /// Paint height per pixel, paint units.
    pub height_map: Vec<f32>,
    /// 1 + id of the topmost stroke covering the pixel (α > 0.5), 0 where none.
    pub stroke_id: Vec<u32>,
    /// Camera depth of the surface seen, [`OFF_FIGURE`] where none: a stroke farther back than
    /// its margin does not paint there.
    pub surface_depth: Vec<f32>,
    /// The part seen, numbered as the view's (0: none), as an f32 for the lanes.
    pub surface_part: Vec<f32>,
    /// Camera depth of the paint on top: the surface's until a stroke covers the pixel
    /// (α > 0.5), then that stroke's. A stroke of the same part farther back than its margin does
    /// not paint over it, so a nearer form's strokes stay over a farther one's, brush edges
    /// and all, in any order; another part's paint is layered by the painting order.
    pub paint_depth: Vec<f32>,
    /// The part of the paint on top, as `surface_part`.
    pub paint_part: Vec<f32>,
    /// The opacity of the paint on top (0 for the bare surface): a farther stroke of its part is
    /// held back by it, from none at opacity 0.5 to all at 0.75, so the border where it passes
    /// under that paint follows the paint's soft edge instead of the pixels it covers more than half.
    pub paint_alpha: Vec<f32>,
    /// The view's sub-pixel samples at occlusion and part borders, sorted by pixel: there the
    /// depth test is the mean of the four samples' (elsewhere all four see what the centre sees).
    pub fringe: Vec<Fringe>,
}

/// The depth of the bare ground and of the backdrop's strokes: finite, so depth differences stay
/// numbers, and behind every surface.
pub const OFF_FIGURE: f32 = f32::MAX;

impl Canvas {
    /// A `width × height` canvas in one `ground` colour, with no paint and no surface seen on it.
    pub fn blank(width: u32, height: u32, ground: Vec3) -> Canvas {
        let n = (width * height) as usize;
        Canvas {
            width,
            height,
            color: vec![ground; n],
            height_map: vec![0.0; n],
            stroke_id: vec![0; n],
            surface_depth: vec![OFF_FIGURE; n],
            surface_part: vec![0.0; n],
            paint_depth: vec![OFF_FIGURE; n],
            paint_part: vec![0.0; n],
            paint_alpha: vec![0.0; n],
            fringe: Vec::new(),
        }
    }

    /// Primes the canvas for a frame of `view`'s size: the bare ground with its weave where
    /// nothing will be painted, and under the figure a thin underpainting of `under` colours (so
    /// gaps between strokes read as paint, not holes). Keeps its buffers' allocation when the
    /// size does not change.
    pub fn prime(&mut self, ground: Vec3, weave: f32, view: &SurfaceView, under: &[Vec3]) {
        let (width, height) = (view.width, view.height);
        let n = (width * height) as usize;
        self.width = width;
        self.height = height;
        self.color.resize(n, Vec3::ZERO);
        self.height_map.resize(n, 0.0);
        self.stroke_id.resize(n, 0);
        self.surface_depth.clear();
        self.surface_depth.par_extend(
            view.depth
                .par_iter()
                .map(|&d| if d.is_finite() { d } else { OFF_FIGURE }),
        );
        self.surface_part.clear();
        self.surface_part.par_extend(view.part.par_iter().map(|&p| p as f32));
        self.paint_depth.clone_from(&self.surface_depth);
        self.paint_part.clone_from(&self.surface_part);
        self.paint_alpha.clear();
        self.paint_alpha.resize(n, 0.0);
        self.fringe.clone_from(&view.fringe);
        let w = width as usize;
        self.color
            .par_chunks_mut(w)
            .zip(self.height_map.par_chunks_mut(w))
            .zip(self.stroke_id.par_chunks_mut(w))
            .enumerate()
            .for_each(|(y, ((color, height), id))| {
                let row = y * w;
                for x in 0..w {
                    let (wx, wy) = weave_at(x, y);
                    height[x] = weave * 0.15 * (wx * wy + 0.5 * (wx + wy));
                    color[x] = if view.part[row + x] != 0 {
                        under[row + x]
                    } else {
                        ground * (1.0 + 0.05 * (wx + wy))
                    };
                    id[x] = 0;
                }
            });
        // At a border the underpainting is the mean of what each sub-pixel sample sees: the
        // colour of the nearest pixel seeing the sample's part, or the ground.
        let fringe_colors: Vec<Vec3> = view
            .fringe
            .par_iter()
            .map(|f| {
                let (x, y) = (f.pixel as usize % w, f.pixel as usize / w);
                let sample = |k: usize| {
                    if f.part[k] == 0 {
                        let (wx, wy) = weave_at(x, y);
                        return ground * (1.0 + 0.05 * (wx + wy));
                    }
                    let neighbours = (y.saturating_sub(1)..(y + 2).min(height as usize))
                        .flat_map(|ny| (x.saturating_sub(1)..(x + 2).min(w)).map(move |nx| ny * w + nx));
                    neighbours
                        .filter(|&j| view.part[j] == f.part[k])
                        .min_by(|&a, &b| {
                            (view.depth[a] - f.depth[k])
                                .abs()
                                .total_cmp(&(view.depth[b] - f.depth[k]).abs())
                        })
                        .map_or(under[f.pixel as usize], |j| under[j])
                };
                ((sample(0) + sample(1)) + (sample(2) + sample(3))) * 0.25
            })
            .collect();
        for (f, c) in view.fringe.iter().zip(fringe_colors) {
            self.color[f.pixel as usize] = c;
        }
    }
}

/// The canvas weave at pixel (`x`, `y`): two crossing sinusoids, a little irregular per thread.
fn weave_at(x: usize, y: usize) -> (f32, f32) {
    let (xf, yf) = (x as f32, y as f32);
    let wx = (xf * 1.9).sin() * (0.8 + 0.2 * ((yf * 0.37).sin()));
    let wy = (yf * 1.9).sin() * (0.8 + 0.2 * ((xf * 0.41).sin()));
    (wx, wy)
}

/// The backdrop's runout and pickup: a layer's defaults, so its dashes break and drag each
/// other's colour as the face's strokes do.
const BACKDROP_RUNOUT: f32 = 0.3;
const BACKDROP_PICKUP: f32 = 0.25;

/// Background strokes over the whole frame where the figure is not: a jittered grid of strokes
/// swirling around a few centres, coloured from `palette`, painted with `brushes`, added to `out`.
/// Their ids follow all particle ids.
pub fn background_strokes(
    view: &SurfaceView,
    palette: &[Vec3],
    brushes: &[u16],
    size_px: f32,
    seed: u64,
    layer: u16,
    out: &mut Vec<ScreenStroke>,
) {
    if palette.is_empty() || brushes.is_empty() {
        return;
    }
    let (w, h) = (view.width as f32, view.height as f32);
    let spacing = size_px * 1.1;
    let (nx, ny) = ((w / spacing).ceil() as u32 + 1, (h / spacing).ceil() as u32 + 1);
    let mut centres_stream = Stream::new(hash(&[seed, Purpose::Background.key()]));
    let centres: Vec<(Vec2, f32)> = (0..4)
        .map(|_| {
            (
                Vec2::new(centres_stream.f32() * w, centres_stream.f32() * h),
                if centres_stream.f32() < 0.5 { 1.0 } else { -1.0 },
            )
        })
        .collect();
    for j in 0..ny {
        for i in 0..nx {
            let k = j * nx + i;
            let mut s = Stream::new(hash(&[seed, Purpose::Background.key(), k as u64]));
            let p = Vec2::new((i as f32 + s.f32()) * spacing, (j as f32 + s.f32()) * spacing);
            let px = p.min(Vec2::new(w - 1.0, h - 1.0));
            if view.part[px.y as usize * view.width as usize + px.x as usize] != 0 {
                continue;
            }
            // Swirl: the sum of tangential pulls around the centres, weaker with distance.
            let swirl = |q: Vec2| {
                let mut d = Vec2::new(0.3, 1.0);
                for (c, spin) in &centres {
                    let r = q - *c;
                    let fall = 1.0 / (1.0 + r.length_squared() / (0.1 * w * h));
                    d += Vec2::new(-r.y, r.x).normalize_or_zero() * (*spin * fall * 2.0);
                }
                d.try_normalize().unwrap_or(Vec2::Y)
            };
            let color = palette[s.below(palette.len() as u32) as usize] * (0.9 + 0.2 * s.f32());
            let half_length = size_px * (1.6 + 0.9 * s.f32());
            // Trace the swirl both ways from the centre: background strokes curve with it.
            let steps = 2;
            let step = half_length / steps as f32;
            let mut path = [Vec2::ZERO; MAX_POINTS];
            let mut q = p;
            let mut back = [p; 3];
            for b in back.iter_mut().skip(1) {
                q -= swirl(q) * step;
                *b = q;
            }
            let mut len = 0;
            for b in back.iter().rev() {
                path[len] = *b;
                len += 1;
            }
            q = p;
            for _ in 0..steps {
                q += swirl(q) * step;
                path[len] = q;
                len += 1;
            }
            out.push(ScreenStroke {
                path,
                len: len as u8,
                half_width: size_px * (0.4 + 0.15 * s.f32()),
                color,
                opacity: 0.95,
                thickness: 0.8,
                dry: 0.0,
                runout: BACKDROP_RUNOUT,
                pickup: BACKDROP_PICKUP,
                marks: Marks::draw(&mut Stream::new(hash(&[seed, Purpose::Marks.key(), k as u64]))),
                brush: brushes[s.below(brushes.len() as u32) as usize],
                id: (layer as u32) << crate::particles::seed::ID_RANK_BITS | k,
                layer,
                rank: k,
                depths: [OFF_FIGURE; MAX_POINTS],
                part: 0,
                // The backdrop lies under everything: figure strokes cover where it runs over.
                margin: f32::INFINITY,
                part_margin: f32::INFINITY,
            });
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::paint::compositor::tests::occluded_view;

    #[test]
    fn the_underpainting_at_a_border_mixes_both_sides() {
        let view = occluded_view();
        let under: Vec<Vec3> = view
            .part
            .iter()
            .map(|&p| if p == 2 { Vec3::ONE } else { Vec3::ZERO })
            .collect();
        let mut c = Canvas::default();
        c.prime(Vec3::ZERO, 0.0, &view, &under);
        let between = c.color.iter().filter(|v| v.x > 0.1 && v.x < 0.9).count();
        assert!(between >= 24, "{between} pixels between the two sides' colours");
    }
}
