//! The camera's view of the model: per frame, the smooth surface it sees (depth, normal, part,
//! colour per pixel) and the particles' strokes projected to the screen: cut where their surface
//! turns away, faded at silhouettes, dropped when hidden at every point (the compositor's depth
//! test hides the rest pixel by pixel). The strokes' paths on the surface and their painting order
//! do not depend on the camera: a model traces each once (`surface_stroke`), the first time a
//! frame asks for it.

use glam::{Vec2, Vec3};
use rayon::prelude::*;

use crate::camera::Camera;
use crate::field::flow::FlowField;
use crate::paint::direction::{Direction, Turn};
use crate::paint::marks::Marks;
use crate::paint::raster::{NO_HIT, Raster};
use crate::paint::stroke::{self, MAX_POINTS, Path, Walk};
use crate::particles::seed::Particle;
use crate::rng::Purpose;
use crate::surface::geometry::Surface;
use crate::surface::trace::{Tracer, TriangleTest};

/// What the camera sees of the smooth surface, one entry per pixel (row-major, top row first).
#[derive(Debug, Default)]
pub struct SurfaceView {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Distance along the view axis, in the units of the surface traced; +inf where no surface is hit.
    pub depth: Vec<f32>,
    /// Unit shading normal, in the surface's frame (zero where no surface).
    pub normal: Vec<Vec3>,
    /// Part index + 1 (0 = background).
    pub part: Vec<u32>,
    /// Unlit surface colour, linear RGB: part colour × vertex colour × texture (zero where no surface).
    pub albedo: Vec<Vec3>,
    /// The triangle hit (`u32::MAX` where no surface), for lookups at the point seen (a uv layer's).
    pub triangle: Vec<u32>,
    /// Barycentric (u, v) of the point seen in `triangle` (weights 1 − u − v, u, v).
    pub bary: Vec<Vec2>,
    /// The pixels at an occlusion or part border, sorted by pixel, with sub-pixel samples: the
    /// compositor's depth test averages them, so a stroke clipped there covers the pixel in part.
    pub fringe: Vec<Fringe>,
    /// Each pixel's first hit (distance, triangle) from the raster, kept between frames.
    first: Vec<(f32, u32)>,
    raster: Raster,
}

/// A pixel where the part or the depth seen changes within a pixel, sampled at [`SUBSAMPLES`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fringe {
    /// Row-major pixel index.
    pub pixel: u32,
    /// Depth seen at each sub-pixel sample, as [`SurfaceView::depth`].
    pub depth: [f32; 4],
    /// Part seen at each sub-pixel sample, as [`SurfaceView::part`].
    pub part: [u32; 4],
}

/// Sub-pixel sample offsets from the pixel centre: a rotated grid, which resolves near-horizontal
/// and near-vertical borders (the collar, the hairline) into four levels of coverage where a
/// square grid gives two.
pub const SUBSAMPLES: [Vec2; 4] = [
    Vec2::new(0.125, -0.375),
    Vec2::new(0.375, 0.125),
    Vec2::new(-0.125, 0.375),
    Vec2::new(-0.375, -0.125),
];

/// A depth step between neighbouring pixels larger than this many pixel footprints, times one
/// plus the surface's slope, is an occlusion border: a smaller one lies within every stroke's
/// depth margin (a stroke's width, 6-12 footprints at 1024 px, times one plus the slope), so it
/// clips nothing. The nose over the cheek at 1024 px steps about 40.
const FRINGE_DEPTH_STEP: f32 = 4.0;

impl SurfaceView {
    /// Casts one ray per pixel centre into this view's buffers, which keep their allocation
    /// from frame to frame when the size does not change.
    pub fn trace(&mut self, surface: &Surface, tracer: &Tracer, camera: &Camera) {
        let (w, h) = (camera.width as usize, camera.height as usize);
        let n = w * h;
        self.width = w as u32;
        self.height = h as u32;
        self.depth.resize(n, 0.0);
        self.normal.resize(n, Vec3::ZERO);
        self.part.resize(n, 0);
        self.albedo.resize(n, Vec3::ZERO);
        self.triangle.resize(n, u32::MAX);
        self.bary.resize(n, Vec2::ZERO);
        let lens = camera.lens();
        let back = lens.back;
        let rastered = self.raster.first_hits(surface, &lens, (w, h), &mut self.first);
        let first = rastered.then_some(&self.first[..]);
        self.depth
            .par_chunks_mut(w)
            .zip(self.normal.par_chunks_mut(w))
            .zip(self.part.par_chunks_mut(w))
            .zip(self.albedo.par_chunks_mut(w))
            .zip(self.triangle.par_chunks_mut(w).zip(self.bary.par_chunks_mut(w)))
            .enumerate()
            .for_each(|(y, ((((depth, normal), part), albedo), (triangle, bary)))| {
                for x in 0..w {
                    let dir = lens.ray(Vec2::new(x as f32 + 0.5, y as f32 + 0.5));
                    let hit = match first {
                        Some(first) => match first[y * w + x] {
                            NO_HIT => None,
                            (t, k) => Some(TriangleTest::new(surface, k).hit(lens.eye, dir, t)),
                        },
                        None => tracer.closest(lens.eye, dir, 0.0),
                    };
                    (depth[x], normal[x], part[x], albedo[x]) = match hit {
                        Some(hit) => {
                            let t = hit.triangle as usize;
                            let (_, n, _) = surface.point(t, hit.bary);
                            let d = hit.t * -dir.dot(back);
                            (triangle[x], bary[x]) = (hit.triangle, hit.bary);
                            (d, n, surface.triangle_part[t] + 1, surface.albedo(t, hit.bary))
                        }
                        None => {
                            (triangle[x], bary[x]) = (u32::MAX, Vec2::ZERO);
                            (f32::INFINITY, Vec3::ZERO, 0, Vec3::ZERO)
                        }
                    };
                }
            });
        self.trace_fringe(surface, tracer, camera);
    }

    /// Finds the pixels whose right or lower neighbour sees another part or a depth step (both
    /// pixels of such a pair are fringe) and casts their sub-pixel rays.
    fn trace_fringe(&mut self, surface: &Surface, tracer: &Tracer, camera: &Camera) {
        let (w, h) = (self.width as usize, self.height as usize);
        let lens = camera.lens();
        let (footprint, back) = (1.0 / lens.focal, lens.back);
        let (depth, part, normal) = (&self.depth, &self.part, &self.normal);
        let slopes: Vec<f32> = normal.par_iter().map(|n| slope(n.dot(back).abs())).collect();
        let step = |i: usize, j: usize| {
            let (a, b) = (depth[i], depth[j]);
            part[i] != part[j]
                || (a - b).abs() > FRINGE_DEPTH_STEP * footprint * a.min(b) * (1.0 + slopes[i].min(slopes[j]))
        };
        // Each pixel tests its right (bit 0) and lower (bit 1) neighbour; a pair that steps
        // makes both pixels fringe.
        let steps: Vec<u8> = (0..w * h)
            .into_par_iter()
            .map(|i| u8::from(i % w + 1 < w && step(i, i + 1)) | u8::from(i + w < w * h && step(i, i + w)) << 1)
            .collect();
        let pixels: Vec<u32> = (0..w * h)
            .into_par_iter()
            .filter(|&i| steps[i] != 0 || (i % w > 0 && steps[i - 1] & 1 != 0) || (i >= w && steps[i - w] & 2 != 0))
            .map(|i| i as u32)
            .collect();
        self.fringe.clear();
        self.fringe.par_extend(pixels.into_par_iter().map(|pixel| {
            let centre = Vec2::new((pixel as usize % w) as f32 + 0.5, (pixel as usize / w) as f32 + 0.5);
            let mut fringe = Fringe {
                pixel,
                depth: [f32::INFINITY; 4],
                part: [0; 4],
            };
            for (k, offset) in SUBSAMPLES.iter().enumerate() {
                let dir = lens.ray(centre + *offset);
                if let Some(hit) = tracer.closest(camera.eye, dir, 0.0) {
                    fringe.depth[k] = hit.t * -dir.dot(back);
                    fringe.part[k] = surface.triangle_part[hit.triangle as usize] + 1;
                }
            }
            fringe
        }));
    }

    /// Depth and part at a pixel position (nearest pixel); `None` outside the image.
    pub fn at(&self, px: Vec2) -> Option<(f32, u32)> {
        if px.x < 0.0 || px.y < 0.0 || px.x >= self.width as f32 || px.y >= self.height as f32 {
            return None;
        }
        let i = px.y as usize * self.width as usize + px.x as usize;
        Some((self.depth[i], self.part[i]))
    }
}

/// The narrowest stroke painted, half width in pixels: a narrower one covers no pixel centre
/// often enough to show.
pub const MIN_HALF_WIDTH: f32 = 0.3;

/// A stroke in pixel space, ready to paint: the brush is swept along `path`.
#[derive(Debug, Clone, Copy)]
pub struct ScreenStroke {
    /// The centre line in pixels, from the landing end to the lifting end; `len` points are used (≥ 2).
    pub path: [Vec2; MAX_POINTS],
    /// Points of `path` in use.
    pub len: u8,
    /// Half width, pixels.
    pub half_width: f32,
    /// Linear RGB paint colour.
    pub color: Vec3,
    /// Opacity 0..1 (faded at silhouettes).
    pub opacity: f32,
    /// Paint thickness (height units added by an opaque stroke).
    pub thickness: f32,
    /// 0 = loaded paint, up to 1 = dry brush that only catches on the bristles (chalky, broken).
    pub dry: f32,
    /// 0..1: how far the paint runs out over the stroke's last two thirds (drier, thinner, broken).
    pub runout: f32,
    /// 0..1: how far the stroke takes up the wet paint it passes over, more as it goes.
    pub pickup: f32,
    /// Its bristle furrows and the shape of its ends.
    pub marks: Marks,
    /// Index into the brush list.
    pub brush: u16,
    /// 1 + the particle id (0 is "no stroke" in the id buffer).
    pub id: u32,
    /// The layer the stroke belongs to (the backdrop's after all of the figure's).
    pub layer: u16,
    /// Its place in the layer's painting order, the same in every frame.
    pub rank: u32,
    /// Camera depth of each point of `path`, in the units of the surface view's depth.
    pub depths: [f32; MAX_POINTS],
    /// The part it lies on, numbered as [`SurfaceView::part`] (0 for the backdrop).
    pub part: u32,
    /// How far behind the paint (or bare surface) on top of its own part a pixel of the stroke
    /// may lie and still take its paint in full; it fades out over one more margin. The surface
    /// slopes across the stroke's width, so this grows as the surface turns away.
    pub margin: f32,
    /// The same behind another part's paint or surface: smaller, since eyebrows, hair and beard
    /// are shells a millimetre or two over the skin.
    pub part_margin: f32,
}

impl ScreenStroke {
    /// The centre line of a straight stroke from `a` to `b`.
    pub fn straight(a: Vec2, b: Vec2) -> ([Vec2; MAX_POINTS], u8) {
        let mut path = [Vec2::ZERO; MAX_POINTS];
        path[0] = a;
        path[1] = b;
        (path, 2)
    }

    /// The centre line's points in use.
    pub fn points(&self) -> &[Vec2] {
        &self.path[..self.len as usize]
    }

    /// Length of the centre line, pixels.
    pub fn length(&self) -> f32 {
        self.points().windows(2).map(|w| w[0].distance(w[1])).sum()
    }
}

/// How a layer's strokes lie on the surface.
pub struct PathStyle<'a> {
    /// World stroke width at size factor 1.
    pub size: f32,
    /// Length as a multiple of width.
    pub length: f32,
    /// Brush indices to pick from per stroke.
    pub brushes: &'a [u16],
    /// 0..1: the driest a stroke of this layer can be.
    pub dryness: f32,
    /// How its strokes turn from the flow.
    pub direction: Direction,
}

/// A particle's stroke on the surface, the same in every frame: its path along the flow and the
/// paint it carries.
#[derive(Debug, Clone, Copy)]
pub struct SurfaceStroke {
    /// The centre line on the surface, with its normals.
    pub path: Path,
    /// Unit tangent at the particle (the flow turned by the stroke's angle), pointing the way the
    /// stroke was laid (for the dab a stroke falls back to when its path is cut short on screen).
    pub tangent: Vec3,
    /// Index into the brush list.
    pub brush: u16,
    /// 0 = loaded paint, up to 1 = dry brush.
    pub dry: f32,
    /// Paint load: the share of the layer's thickness this stroke deposits.
    pub load: f32,
    /// Its place in the layer's painting order.
    pub rank: u32,
    /// Its bristle furrows and ends.
    pub marks: Marks,
}

/// Traces a particle's stroke along `flow` on the surface, turned by its fixed angle, and draws
/// its brush, paint and painting rank from the particle's own stream, so the stroke looks the
/// same in every frame.
pub fn surface_stroke(p: &Particle, style: &PathStyle, flow: &FlowField, walk: &Walk, seed: u64) -> SurfaceStroke {
    let width = style.size * p.size;
    let turn = Turn::new(style.direction.stroke_angle(p, seed));
    let t = turn.apply(flow.at(walk.surface, p.triangle as usize, p.bary, p.normal), p.normal);
    let mut s = p.stream(seed, Purpose::Stroke);
    // The direction along the line field is free (θ ≡ θ + π): let the stream choose the landing end.
    let tangent = if s.f32() < 0.5 { t } else { -t };
    let path = stroke::trace(walk, flow, p, tangent, turn, width * style.length);
    let brush = style.brushes[s.below(style.brushes.len() as u32) as usize];
    // Paint load varies stroke by stroke: most loaded and thick, a few dry and thin.
    let dry = style.dryness * s.f32().powi(3);
    let load = (0.75 + 0.5 * s.f32()) * (1.0 - 0.6 * dry);
    SurfaceStroke {
        path,
        tangent,
        brush,
        dry,
        load,
        rank: s.next_u64() as u32,
        marks: Marks::draw(&mut p.stream(seed, Purpose::Marks)),
    }
}

/// `surface_stroke` for every particle, in parallel.
pub fn surface_strokes(
    particles: &[Particle],
    style: &PathStyle,
    flow: &FlowField,
    walk: &Walk,
    seed: u64,
) -> Vec<SurfaceStroke> {
    particles
        .par_iter()
        .map(|p| surface_stroke(p, style, flow, walk, seed))
        .collect()
}

/// How a layer's strokes show on screen.
pub struct ScreenStyle {
    /// World stroke width at size factor 1.
    pub size: f32,
    /// Stroke length as a multiple of its width: how far a stroke can reach into the frame from
    /// a particle outside it.
    pub length: f32,
    /// Opacity 0..1.
    pub opacity: f32,
    /// Height an opaque, fully loaded stroke adds.
    pub thickness: f32,
    /// Half width floor in pixels (0 for paint: sub-pixel strokes are dropped; flow streaks keep a line).
    pub min_half_width: f32,
    /// 0..1: how far the paint runs out towards a stroke's end.
    pub runout: f32,
    /// 0..1: how far a stroke takes up the wet paint beneath.
    pub pickup: f32,
    /// Whether strokes carry their furrows and shaped ends (flow streaks do not).
    pub marked: bool,
}

/// Projects one layer's strokes into `out`: the run of each path around its particle that faces
/// the camera, cut where the surface turns away at the interpolated crossing so a stroke shortens
/// smoothly as the model turns. Occlusion is left to the compositor's depth test, pixel by pixel,
/// so a stroke going behind a nearer form slides under it instead of popping; only strokes hidden
/// at every point of their path are dropped. `stroke(k)` is particle `k`'s stroke on the surface,
/// asked for only when the particle faces the camera, and `color(k)` its paint colour, asked for
/// only when its stroke is painted.
pub fn project<'s>(
    particles: &[Particle],
    stroke: &(dyn Fn(usize) -> &'s SurfaceStroke + Sync),
    color: &(dyn Fn(usize) -> Vec3 + Sync),
    style: &ScreenStyle,
    camera: &Camera,
    view: &SurfaceView,
    out: &mut Vec<ScreenStroke>,
) {
    let lens = camera.lens();
    let focal = lens.focal;
    let projected = particles.par_iter().enumerate().filter_map(|(k, p)| {
        let (centre, depth) = lens.project(p.position);
        if depth <= 0.0 {
            return None;
        }
        let facing = p.normal.dot((camera.eye - p.position).normalize());
        if facing <= 0.02 {
            return None;
        }
        let width = style.size * p.size;
        // Out of frame by more than the stroke's reach: nothing of it can show (the default
        // portrait's coat runs out of the picture).
        let reach = width * (0.5 * style.length + 0.5) * focal / depth;
        let frame = Vec2::new(camera.width as f32, camera.height as f32);
        if (centre + reach).cmplt(Vec2::ZERO).any() || (centre - reach).cmpgt(frame).any() {
            return None;
        }
        let (margin, part_margin) = depth_margins(width, facing);
        let part = p.part + 1;
        let surface = stroke(k);
        let traced = &surface.path;
        // How squarely path point `i` faces the camera; the path is kept where it is positive.
        let faces = |i: usize| {
            let q = traced.points[i];
            if lens.project(q).1 <= 0.0 {
                return -1.0;
            }
            traced.normals[i].dot((camera.eye - q).normalize())
        };
        let mut lo = traced.centre;
        while lo > 0 && faces(lo - 1) > 0.0 {
            lo -= 1;
        }
        let mut hi = traced.centre;
        while hi + 1 < traced.len && faces(hi + 1) > 0.0 {
            hi += 1;
        }
        // Where the surface turns away between a kept point and the next, linearly.
        let crossing = |kept: usize, lost: usize| {
            let (a, b) = (faces(kept), faces(lost));
            let t = (a / (a - b)).clamp(0.0, 1.0);
            traced.points[kept].lerp(traced.points[lost], t)
        };
        let mut points = [Vec3::ZERO; MAX_POINTS];
        let mut len = 0;
        if lo > 0 {
            points[len] = crossing(lo, lo - 1);
            len += 1;
        }
        for q in &traced.points[lo..=hi] {
            points[len] = *q;
            len += 1;
        }
        if hi + 1 < traced.len {
            points[len] = crossing(hi, hi + 1);
            len += 1;
        }
        let (mut path, mut depths) = ([Vec2::ZERO; MAX_POINTS], [0.0; MAX_POINTS]);
        for (i, q) in points[..len].iter().enumerate() {
            (path[i], depths[i]) = lens.project(*q);
        }
        if (0..len).all(|i| hidden(view, path[i], depths[i], part, margin, part_margin)) {
            return None;
        }
        let width_px = width * focal / depth;
        let length: f32 = path[..len].windows(2).map(|w| w[0].distance(w[1])).sum();
        if len < 2 || length <= 0.0 {
            // No path to follow: a dab as long as it is wide, along the flow.
            let t = surface.tangent;
            let (a, _) = lens.project(p.position - t * width * 0.5);
            let (b, _) = lens.project(p.position + t * width * 0.5);
            let dir = (b - a).try_normalize().unwrap_or(Vec2::X);
            let (dab, n) = ScreenStroke::straight(centre - dir * width_px * 0.5, centre + dir * width_px * 0.5);
            (path, len) = (dab, n as usize);
            depths = [depth; MAX_POINTS];
        } else if length < width_px {
            // Foreshortened: stretched about its middle to be as long as it is wide, so a
            // stroke turning edge-on keeps its direction and shrinks to a dab continuously.
            let middle = path[..len].iter().sum::<Vec2>() / len as f32;
            let stretch = width_px / length;
            for q in &mut path[..len] {
                *q = middle + (*q - middle) * stretch;
            }
        }
        // Fade at silhouettes so strokes do not stick out edge-on.
        let fade = ((facing - 0.02) / 0.25).clamp(0.0, 1.0);
        Some(ScreenStroke {
            path,
            len: len as u8,
            half_width: (0.5 * width_px).max(style.min_half_width),
            color: color(k),
            opacity: style.opacity * fade,
            thickness: style.thickness * surface.load,
            dry: surface.dry,
            runout: style.runout,
            pickup: style.pickup,
            marks: if style.marked { surface.marks } else { Marks::NONE },
            brush: surface.brush,
            id: p.id + 1,
            layer: p.layer,
            rank: surface.rank,
            depths,
            part,
            margin,
            part_margin,
        })
        .filter(|s| s.half_width >= MIN_HALF_WIDTH)
    });
    out.par_extend(projected);
}

/// The depth margins of a stroke of world `width` on a surface facing the camera by `facing`
/// (n·v): for its own part and for another's (see [`ScreenStroke::margin`]). On a surface seen
/// at a slant its depth across half the stroke's width runs ahead of the centre line's by half
/// the width times the slope; bumps (locks of the beard, the lips) add as much again.
pub fn depth_margins(width: f32, facing: f32) -> (f32, f32) {
    (width * (1.0 + slope(facing)), 0.25 * width)
}

/// How far the depth of a surface facing the camera by `facing` (n·v) runs per unit across
/// the screen, capped at 4 (76° from the view).
fn slope(facing: f32) -> f32 {
    (1.0 - facing * facing).sqrt() / facing.max(0.25)
}

/// Whether a point of a stroke on `part` at pixel `px` and camera depth `depth` lies beyond the
/// compositor's fade behind the surface seen there (more than two margins behind it).
pub fn hidden(view: &SurfaceView, px: Vec2, depth: f32, part: u32, margin: f32, part_margin: f32) -> bool {
    match view.at(px) {
        Some((d, seen)) => depth > d + 2.0 * if seen == part { margin } else { part_margin },
        None => false,
    }
}

/// Painter's order: the backdrop (`background_layer`) first, then the figure layer by layer;
/// within a layer by each stroke's fixed rank, ties by id. The order never depends on the view,
/// so overlapping strokes keep their order as the model turns; the compositor's depth test keeps
/// a nearer form's strokes over a farther one's whatever their order.
pub fn order(strokes: &mut [ScreenStroke], background_layer: u16) {
    strokes.par_sort_unstable_by(|a, b| {
        (a.layer != background_layer)
            .cmp(&(b.layer != background_layer))
            .then(a.layer.cmp(&b.layer))
            .then(a.rank.cmp(&b.rank))
            .then(a.id.cmp(&b.id))
    });
}
