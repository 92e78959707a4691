//! The check before a frame: a view in which the painting would not show, or that would take
//! minutes to paint, is refused here with the scene key to change, so `render_frame` never fails.

use super::frame::{FrameSpec, object_camera};
use super::{Layer, Model};
use crate::error::{Error, Result};

/// A frame spec that [`check_frame`] has passed for a model: the painting shows in it and paints
/// in bounded time.
#[derive(Debug, Clone, Copy)]
pub struct CheckedFrame {
    spec: FrameSpec,
}

impl CheckedFrame {
    /// What the frame shows.
    pub fn spec(&self) -> &FrameSpec {
        &self.spec
    }
}

/// Pixels the strokes of a frame may paint in all, estimated as each stroke in the frame's width ×
/// length (at most the image): the default portrait's estimate is 3e7; on two cores its base
/// layer at size 0.3 at 512 × 640 (9e9) took 9.6 s to composite, at size 1 (1e10, every stroke
/// the whole image) 27 s, so this bounds compositing to about 15 s.
const MAX_PAINTED_PIXELS: f64 = 5e9;

/// Particles of each layer the check projects, evenly spread over its ids.
const SAMPLES: usize = 4096;

/// Refuses a frame in which the painting would not show, or would take too long to paint: a
/// camera without a direction, a model wholly outside the frame, strokes under half a pixel wide
/// in every layer (a model spread so far that the framing shrinks its parts to dots), or strokes
/// so large that painting them would run for minutes. What passes is the one thing
/// [`render_frame`](super::render_frame) takes.
pub fn check_frame(model: &Model, spec: &FrameSpec) -> Result<CheckedFrame> {
    let error = |location: &str, message: String| Error::Scene {
        location: location.to_string(),
        message,
    };
    let world = &spec.camera;
    if let Some(problem) = crate::aim::view_problem(world.eye, world.target, world.up) {
        return Err(error(
            &model.look.camera_source,
            format!("{problem} (the camera at {} looking at {})", world.eye, world.target),
        ));
    }
    let camera = object_camera(world, &spec.object);
    let samples = |l: &Layer| {
        let step = l.particles.len().div_ceil(SAMPLES).max(1);
        l.particles.iter().step_by(step).map(|p| p.position).collect::<Vec<_>>()
    };
    let in_frame = |p: &glam::Vec3| {
        let (px, depth) = camera.project(*p);
        depth > 0.0 && px.x >= 0.0 && px.y >= 0.0 && px.x < camera.width as f32 && px.y < camera.height as f32
    };
    let mut widest: Option<(f32, &str)> = None;
    let mut any_in_frame = false;
    let pixels = camera.width as f64 * camera.height as f64;
    // Pixels the strokes will paint, and the layer that paints the most.
    let mut painted = 0.0;
    let mut heaviest: Option<(f64, f32, &Layer)> = None;
    for layer in &model.paint.layers {
        let sampled = samples(layer);
        let mut depths: Vec<f32> = sampled
            .iter()
            .filter(|p| in_frame(p))
            .map(|p| camera.project(*p).1)
            .collect();
        if depths.is_empty() {
            continue;
        }
        any_in_frame = true;
        let seen = layer.particles.len() as f64 * depths.len() as f64 / sampled.len() as f64;
        let mid = depths.len() / 2;
        let depth = *depths.select_nth_unstable_by(mid, f32::total_cmp).1;
        let style = &layer.spec.style;
        let width = style.size * camera.focal() / depth;
        if widest.is_none_or(|(w, _)| width > w) {
            widest = Some((width, layer.spec.name.as_str()));
        }
        let footprint = (width as f64 * width as f64 * style.length as f64).min(pixels);
        painted += seen * footprint;
        if heaviest.is_none_or(|(p, _, _)| seen * footprint > p) {
            heaviest = Some((seen * footprint, width, layer));
        }
    }
    if let Some((_, width, layer)) = heaviest
        && painted > MAX_PAINTED_PIXELS
    {
        return Err(error(
            &layer.spec.size_source,
            format!(
                "the strokes would paint about {painted:.1e} pixels, {:.0} times the image over, beyond the {MAX_PAINTED_PIXELS:.0e} a render may paint (layer `{}` has strokes {width:.0} px wide); use a smaller `size` or fewer strokes",
                painted / pixels,
                layer.spec.name
            ),
        ));
    }
    if !any_in_frame && model.paint.layers.iter().any(|l| !l.particles.is_empty()) {
        return Err(error(
            &model.look.camera_source,
            format!(
                "no part of the model is in view of the camera at {} looking at {}",
                world.eye, world.target
            ),
        ));
    }
    if let Some((width, name)) = widest
        && width < 0.5
    {
        let (lo, hi) = model.geometry.bounds;
        return Err(error(
            &model.look.camera_source,
            format!(
                "the strokes are sub-pixel at this framing: the widest, of layer `{name}`, is {width:.2e} px; the model is {:.3e} units across, far larger than its strokes (parts far apart?): frame the painted parts (`camera.frame`) or bring them together",
                (hi - lo).length()
            ),
        ));
    }
    Ok(CheckedFrame { spec: *spec })
}
