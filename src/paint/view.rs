//! Per frame: the camera's view of the smooth surface (depth, normal) and the particles turned into
//! screen strokes: projected, tested for visibility, faded at silhouettes, ordered (layer, depth, id).

use glam::{Vec2, Vec3};
use rayon::prelude::*;

use crate::field::flow::FlowField;
use crate::paint::camera::Camera;
use crate::paint::stroke::{self, MAX_POINTS, Walk};
use crate::particles::seed::Particle;
use crate::rng::Purpose;
use crate::surface::geometry::Surface;
use crate::surface::trace::Tracer;

/// What the camera sees of the smooth surface, one entry per pixel (row-major, top row first).
pub struct SurfaceView {
    pub width: u32,
    pub height: u32,
    /// Distance along the view axis, world units; +inf where no surface is hit.
    pub depth: Vec<f32>,
    /// Unit world shading normal (zero where no surface).
    pub normal: Vec<Vec3>,
    /// Part index + 1 (0 = background).
    pub part: Vec<u32>,
    /// Unlit surface colour, linear RGB: part colour × vertex colour × texture (zero where no surface).
    pub albedo: Vec<Vec3>,
}

impl SurfaceView {
    /// Casts one ray per pixel centre.
    pub fn trace(surface: &Surface, tracer: &Tracer, camera: &Camera) -> SurfaceView {
        let (w, h) = (camera.width as usize, camera.height as usize);
        let (_, _, back) = camera.basis();
        let rows: Vec<Vec<(f32, Vec3, u32, Vec3)>> = (0..h)
            .into_par_iter()
            .map(|y| {
                (0..w)
                    .map(|x| {
                        let dir = camera.ray(Vec2::new(x as f32 + 0.5, y as f32 + 0.5));
                        match tracer.closest(camera.eye, dir, 0.0) {
                            Some(hit) => {
                                let t = hit.triangle as usize;
                                let (_, n, _) = surface.point(t, hit.bary);
                                let depth = hit.t * -dir.dot(back);
                                (depth, n, surface.triangle_part[t] + 1, surface.albedo(t, hit.bary))
                            }
                            None => (f32::INFINITY, Vec3::ZERO, 0, Vec3::ZERO),
                        }
                    })
                    .collect()
            })
            .collect();
        let mut view = SurfaceView {
            width: w as u32,
            height: h as u32,
            depth: Vec::with_capacity(w * h),
            normal: Vec::with_capacity(w * h),
            part: Vec::with_capacity(w * h),
            albedo: Vec::with_capacity(w * h),
        };
        for (d, n, p, a) in rows.into_iter().flatten() {
            view.depth.push(d);
            view.normal.push(n);
            view.part.push(p);
            view.albedo.push(a);
        }
        view
    }

    /// Depth at a pixel position (nearest pixel), +inf outside the image.
    pub fn depth_at(&self, px: Vec2) -> f32 {
        if px.x < 0.0 || px.y < 0.0 || px.x >= self.width as f32 || px.y >= self.height as f32 {
            return f32::INFINITY;
        }
        self.depth[px.y as usize * self.width as usize + px.x as usize]
    }
}

/// A stroke in pixel space, ready to paint: the brush is swept along `path`.
#[derive(Debug, Clone, Copy)]
pub struct ScreenStroke {
    /// The centre line in pixels, from the landing end to the lifting end; `len` points are used (≥ 2).
    pub path: [Vec2; MAX_POINTS],
    pub len: u8,
    /// Half width, pixels.
    pub half_width: f32,
    /// Linear RGB paint colour.
    pub color: Vec3,
    pub opacity: f32,
    /// Paint thickness (height units added by an opaque stroke).
    pub thickness: f32,
    /// 0 = loaded paint, up to 1 = dry brush that only catches on the bristles (chalky, broken).
    pub dry: f32,
    /// Index into the brush list.
    pub brush: u16,
    /// 1 + the particle id (0 is "no stroke" in the id buffer).
    pub id: u32,
    pub layer: u16,
    /// Camera depth of the stroke centre, for ordering.
    pub depth: f32,
}

impl ScreenStroke {
    /// A straight stroke from `a` to `b`.
    pub fn straight(a: Vec2, b: Vec2) -> ([Vec2; MAX_POINTS], u8) {
        let mut path = [Vec2::ZERO; MAX_POINTS];
        path[0] = a;
        path[1] = b;
        (path, 2)
    }

    pub fn points(&self) -> &[Vec2] {
        &self.path[..self.len as usize]
    }

    /// Length of the centre line, pixels.
    pub fn length(&self) -> f32 {
        self.points().windows(2).map(|w| w[0].distance(w[1])).sum()
    }
}

/// How a layer's particles become strokes.
pub struct LayerLook<'a> {
    /// World stroke width at size factor 1.
    pub size: f32,
    /// Length as a multiple of width.
    pub length: f32,
    pub opacity: f32,
    pub thickness: f32,
    /// Brush indices to pick from per stroke.
    pub brushes: &'a [u16],
    pub flow: &'a FlowField,
    /// 0..1: the driest a stroke of this layer can be.
    pub dryness: f32,
    /// Half width floor in pixels (0 for paint: sub-pixel strokes are dropped; flow streaks keep a line).
    pub min_half_width: f32,
}

/// Projects one layer's particles, tracing each stroke's path along the flow on the surface and
/// cutting it where it turns away from the camera or goes behind something. `colors` are the
/// particles' paint colours.
#[allow(clippy::too_many_arguments)]
pub fn project(
    particles: &[Particle],
    colors: &[Vec3],
    look: &LayerLook,
    walk: &Walk,
    camera: &Camera,
    view: &SurfaceView,
    seed: u64,
    out: &mut Vec<ScreenStroke>,
) {
    let focal = camera.focal();
    let in_frame = |c: Vec2| c.x >= 0.0 && c.y >= 0.0 && c.x < camera.width as f32 && c.y < camera.height as f32;
    let strokes: Vec<Option<ScreenStroke>> = particles
        .par_iter()
        .zip(colors)
        .map(|(p, &color)| {
            let (centre, depth) = camera.project(p.position);
            if depth <= 0.0 {
                return None;
            }
            let facing = p.normal.dot((camera.eye - p.position).normalize());
            if facing <= 0.02 {
                return None;
            }
            let width = look.size * p.size;
            // Visible when nothing nearer than the stroke's own footprint covers its centre.
            let visible = |q: Vec3, d: f32| {
                let (px, _) = camera.project(q);
                let scene = view.depth_at(px);
                if scene.is_finite() {
                    d <= scene + width * 0.75
                } else {
                    in_frame(px)
                }
            };
            if !visible(p.position, depth) {
                return None;
            }
            let t = look.flow.at(walk.surface, p.triangle as usize, p.bary, p.normal);
            let mut s = p.stream(seed, Purpose::Stroke);
            // The direction along the line field is free (θ ≡ θ + π): let the stream choose the landing end.
            let t = if s.f32() < 0.5 { t } else { -t };
            let traced = stroke::trace(walk, look.flow, p, t, width * look.length);
            // Keep the run of points around the centre that face the camera and are not hidden.
            let centre_index = traced.centre;
            let ok = |k: usize| {
                let q = traced.points[k];
                let d = camera.project(q).1;
                d > 0.0 && traced.normals[k].dot(camera.eye - q) > 0.0 && visible(q, d)
            };
            let mut lo = centre_index;
            while lo > 0 && ok(lo - 1) {
                lo -= 1;
            }
            let mut hi = centre_index;
            while hi + 1 < traced.len && ok(hi + 1) {
                hi += 1;
            }
            let (mut path, mut len) = ([Vec2::ZERO; MAX_POINTS], 0u8);
            for q in &traced.points[lo..=hi] {
                path[len as usize] = camera.project(*q).0;
                len += 1;
            }
            let width_px = width * focal / depth;
            if len < 2
                || path[..len as usize]
                    .windows(2)
                    .map(|w| w[0].distance(w[1]))
                    .sum::<f32>()
                    < width_px
            {
                // Too short on screen (edge-on or cut): a dab as long as it is wide, along the flow.
                let (a, _) = camera.project(p.position - t * width * 0.5);
                let (b, _) = camera.project(p.position + t * width * 0.5);
                let dir = (b - a).try_normalize().unwrap_or(Vec2::X);
                (path, len) = ScreenStroke::straight(centre - dir * width_px * 0.5, centre + dir * width_px * 0.5);
            }
            let brush = look.brushes[s.below(look.brushes.len() as u32) as usize];
            // Paint load varies stroke by stroke: most loaded and thick, a few dry and thin.
            let dry = look.dryness * s.f32().powi(3);
            let load = (0.75 + 0.5 * s.f32()) * (1.0 - 0.6 * dry);
            // Fade at silhouettes so strokes do not stick out edge-on.
            let fade = ((facing - 0.02) / 0.25).clamp(0.0, 1.0);
            Some(ScreenStroke {
                path,
                len,
                half_width: (0.5 * width_px).max(look.min_half_width),
                color,
                opacity: look.opacity * fade,
                thickness: look.thickness * load,
                dry,
                brush,
                id: p.id + 1,
                layer: p.layer,
                depth,
            })
        })
        .collect();
    out.extend(strokes.into_iter().flatten().filter(|s| s.half_width >= 0.3));
}

/// Painter's order: layer by layer; within a layer far to near, ties by id.
pub fn order(strokes: &mut [ScreenStroke]) {
    strokes.sort_by(|a, b| {
        a.layer
            .cmp(&b.layer)
            .then(b.depth.total_cmp(&a.depth))
            .then(a.id.cmp(&b.id))
    });
}
