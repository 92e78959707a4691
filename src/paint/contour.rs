//! Contour lines: long, thin, dark strokes along the occluding contours, where the surface turns
//! away from the camera (the jaw over the neck, the nose's profile, the outline of the head), as
//! Van Gogh drew the eyelids, the nose and the silhouette in Prussian blue and red-brown.
//!
//! A contour layer's particles are seeded on the surface once, like any layer's, so a line is
//! made of the same strokes from frame to frame and they stay on the surface as the model turns.
//! Each frame, the particles within [`BAND`] of edge-on take a stroke traced on the surface along
//! the silhouette direction, n × v (perpendicular to the normal and to the view ray: at the rim
//! the normal projects onto the outline's normal, so n × v projects onto its tangent), and they
//! fade in as they near the rim, so a line slides over the surface with the contour instead of
//! popping. Where the light from behind catches the rim, the line gives way to it: Van Gogh drew
//! the outline where the form turns into shadow, not across a lit edge. In the back-light study
//! the Prussian blue over the rim left the head's silhouette ring (luminance 0.249) darker than
//! its face's centre (0.262).

use glam::{Vec2, Vec3};
use rayon::prelude::*;

use crate::camera::Camera;
use crate::field::flow::{FlowField, any_tangent};
use crate::paint::direction::Turn;
use crate::paint::marks::Marks;
use crate::paint::stroke::{self, MAX_POINTS, Walk};
use crate::paint::view::{self, PathStyle, ScreenStroke, ScreenStyle, SurfaceView};
use crate::particles::seed::Particle;
use crate::rng::Purpose;
use crate::surface::geometry::Surface;

/// Particles facing the camera by less than this (n·v) draw a contour stroke: on a sphere, the
/// outer 2% of the outline's radius. At 0.3 the default portrait drew 10k contour strokes for
/// lines no darker.
pub const BAND: f32 = 0.2;

/// The silhouette direction n × v at every vertex for a camera at `eye`, as a line field the
/// surface walk follows.
pub fn silhouette_field(surface: &Surface, eye: Vec3) -> FlowField {
    let tangent = surface
        .positions
        .par_iter()
        .zip(&surface.normals)
        .map(|(&p, &n)| {
            n.cross((eye - p).normalize_or_zero())
                .try_normalize()
                .unwrap_or_else(|| any_tangent(n))
        })
        .collect();
    FlowField {
        tangent,
        confidence: vec![1.0; surface.positions.len()],
    }
}

/// How much of the light from behind puts a contour out: a line gives way in full where the
/// surface under it gets half the strongest light's irradiance from behind.
pub const RIM_LIT: f32 = 0.5;

/// Adds one contour layer's strokes for this frame to `out`: a stroke traced along `field` (the
/// frame's [`silhouette_field`]) for each particle near edge-on, its opacity rising from nothing
/// at [`BAND`] to full at the rim, times one less `backlit(k)` (0..1, how much light particle
/// `k` gets from behind, against [`RIM_LIT`]); always loaded (the style's dryness does not
/// apply). Its brush and painting order come from the particle's own stream. `color(k)` is
/// particle `k`'s paint colour.
#[allow(clippy::too_many_arguments)]
pub fn project_contours(
    particles: &[Particle],
    path_style: &PathStyle,
    style: &ScreenStyle,
    field: &FlowField,
    walk: &Walk,
    color: &(dyn Fn(usize) -> Vec3 + Sync),
    backlit: &(dyn Fn(usize) -> f32 + Sync),
    camera: &Camera,
    view: &SurfaceView,
    seed: u64,
    out: &mut Vec<ScreenStroke>,
) {
    let lens = camera.lens();
    let focal = lens.focal;
    let projected = particles.par_iter().enumerate().filter_map(|(k, p)| {
        let (_, depth) = lens.project(p.position);
        let facing = p.normal.dot((camera.eye - p.position).normalize());
        if depth <= 0.0 || facing <= 0.0 || facing >= BAND {
            return None;
        }
        let width = path_style.size * p.size;
        // A line at the rim lies behind the surface just inside the outline by about
        // √(2 R w) (R the radius of curvature): for a head several widths, not one.
        let (_, part_margin) = view::depth_margins(width, facing);
        let margin = 6.0 * width;
        let part = p.part + 1;
        let mut s = p.stream(seed, Purpose::Stroke);
        let along = field.at(walk.surface, p.triangle as usize, p.bary, p.normal);
        let along = if s.f32() < 0.5 { along } else { -along };
        let traced = stroke::trace(walk, field, p, along, Turn::NONE, width * path_style.length);
        let (mut path, mut depths) = ([Vec2::ZERO; MAX_POINTS], [0.0; MAX_POINTS]);
        let mut len = 0;
        for q in &traced.points[..traced.len] {
            let (px, d) = lens.project(*q);
            if d > 0.0 {
                (path[len], depths[len]) = (px, d);
                len += 1;
            }
        }
        if len < 2 || (0..len).all(|i| view::hidden(view, path[i], depths[i], part, margin, part_margin)) {
            return None;
        }
        let brush = path_style.brushes[s.below(path_style.brushes.len() as u32) as usize];
        let strength = (1.0 - facing / BAND) * (1.0 - backlit(k));
        Some(ScreenStroke {
            path,
            len: len as u8,
            half_width: (0.5 * width * focal / depth).max(style.min_half_width),
            color: color(k),
            opacity: style.opacity * strength,
            thickness: style.thickness,
            dry: 0.0,
            runout: 0.0,
            pickup: 0.0,
            marks: Marks::NONE,
            brush,
            id: p.id + 1,
            layer: p.layer,
            rank: s.next_u64() as u32,
            depths,
            part,
            margin,
            part_margin,
        })
        .filter(|s| s.half_width >= view::MIN_HALF_WIDTH)
    });
    out.par_extend(projected);
}
