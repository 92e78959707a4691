//! One frame of a prepared model: the view of the surface, the particles' reference colours, the
//! strokes projected and ordered, the canvas painted and lit as impasto. It cannot fail, and it
//! paints into buffers the caller keeps from frame to frame.

use std::time::Duration;

use glam::{Mat4, Vec2, Vec3};
use rayon::prelude::*;

use super::{CheckedFrame, Model, STREAK_WIDTH, Stages};
use crate::camera::Camera;
use crate::color;
use crate::impasto::{self, Shader};
use crate::light::{self, Lighting};
use crate::paint::canvas::{self, Canvas};
use crate::paint::compositor::PaintScratch;
use crate::paint::contour;
use crate::paint::pattern::{self, SeenPoint, UvPaint};
use crate::paint::view::{self, ScreenStroke, ScreenStyle, SurfaceView};
use crate::particles::seed::{ID_RANK_BITS, Particle};
use crate::resolve::ColorSource;
use crate::rng::Purpose;
use crate::vocab::{LayerKind, Show};

/// Colour of the flow streaks of `Show::Flow`.
const STREAK_COLOR: Vec3 = Vec3::new(0.02, 0.015, 0.03);

/// What one frame shows: the camera, where the model is, and what to draw.
#[derive(Debug, Clone, Copy)]
pub struct FrameSpec {
    /// The camera, in the world.
    pub camera: Camera,
    /// Object → world: where the frame puts the model (a rotation, translation and uniform scale;
    /// the identity leaves it where the scene placed it). The lights move with the camera.
    pub object: Mat4,
    /// The painting, or the flow field.
    pub show: Show,
    /// Where the scene's lights are placed.
    pub lights: Lights,
}

/// Where a frame's lights are. The scene places its lights relative to a camera (key to the
/// right, fill to the left…); that camera is the frame's own, or another fixed in the world.
#[derive(Debug, Clone, Copy)]
pub enum Lights {
    /// Around the frame's camera: they move with it, as a studio's lights do with its camera.
    WithCamera,
    /// Around this camera, fixed in the world while the frame's camera moves.
    Around(Camera),
}

/// Every image-sized buffer a frame paints into, owned by the caller and kept from frame to
/// frame: after the first frame of a size, a frame allocates none of them again.
#[derive(Default)]
pub struct FrameBuffers {
    view: SurfaceView,
    under: Vec<Vec3>,
    canvas: Canvas,
    image: Vec<Vec3>,
    linear: Vec<Vec3>,
    levelled: Vec<f32>,
    base: Vec<Vec3>,
    strokes: Vec<ScreenStroke>,
    scratch: PaintScratch,
    ids: Vec<u32>,
}

impl FrameBuffers {
    /// The start of each image-sized buffer and its capacity, to tell whether a frame reallocated
    /// any of them.
    pub fn image_buffers(&self) -> Vec<(usize, usize)> {
        fn at<T>(v: &Vec<T>) -> (usize, usize) {
            (v.as_ptr() as usize, v.capacity())
        }
        vec![
            at(&self.view.depth),
            at(&self.view.normal),
            at(&self.view.part),
            at(&self.view.albedo),
            at(&self.view.triangle),
            at(&self.view.bary),
            at(&self.under),
            at(&self.canvas.color),
            at(&self.canvas.height_map),
            at(&self.canvas.stroke_id),
            at(&self.image),
            at(&self.linear),
            at(&self.levelled),
            at(&self.base),
            at(&self.ids),
        ]
    }
}

/// A finished frame: its pictures, borrowed from the `FrameBuffers` it was painted into.
pub struct Frame<'a> {
    /// The camera, in the world.
    pub camera: Camera,
    /// Object → world, as the frame was asked.
    pub object: Mat4,
    /// What the camera sees of the smooth surface, in object space (depth in object units).
    pub view: &'a SurfaceView,
    /// The painted canvas: colour, paint height, stroke ids.
    pub canvas: &'a Canvas,
    /// The frame's camera in the model's frame, as the view was traced (for the `normal` AOV).
    pub object_camera: Camera,
    /// The lights the impasto pass used, in the model's frame.
    pub lighting: Lighting,
    /// The impasto pass's settings.
    pub shader: Shader,
    /// Display-linear RGB (0..1) after the impasto pass and the grade.
    pub image: &'a [Vec3],
    /// Scene-linear RGB after the impasto pass, before the grade (`--linear`'s image).
    pub linear: &'a [Vec3],
    /// The smooth lit surface without strokes, over the bare ground, linear RGB before the grade
    /// (the `base` AOV grades it as `image` is, when it is written).
    pub base: &'a [Vec3],
    /// Strokes painted, the backdrop's included.
    pub strokes_drawn: usize,
    /// Distinct strokes visible in the final image.
    pub strokes_visible: usize,
    /// Wall time of each stage of the frame.
    pub timings: Vec<(&'static str, Duration)>,
}

impl Frame<'_> {
    /// Depth along the camera's view axis per pixel, in world units; +inf where no surface.
    pub fn depth(&self) -> Vec<f32> {
        let scale = super::uniform_scale(&self.object);
        self.view.depth.iter().map(|d| d * scale).collect()
    }
}

/// The frame's camera in the model's own frame: seeing the model moved by `object` from
/// `camera` is seeing it unmoved from the camera moved by the inverse.
pub(super) fn object_camera(camera: &Camera, object: &Mat4) -> Camera {
    if *object == Mat4::IDENTITY {
        return *camera;
    }
    let inverse = object.inverse();
    Camera {
        eye: inverse.transform_point3(camera.eye),
        target: inverse.transform_point3(camera.target),
        up: inverse.transform_vector3(camera.up).normalize(),
        ..*camera
    }
}

/// Paints one frame of `model` as its checked spec asks, into `buffers`.
pub fn render_frame<'a>(model: &Model, frame: &CheckedFrame, buffers: &'a mut FrameBuffers) -> Frame<'a> {
    let spec = frame.spec();
    let mut stages = Stages::start();
    let camera = object_camera(&spec.camera, &spec.object);
    let FrameBuffers {
        view,
        under,
        canvas,
        image,
        linear,
        levelled,
        base,
        strokes,
        scratch,
        ids,
    } = buffers;
    view.trace(&model.geometry.surface, &model.geometry.tracer, &camera);
    stages.lap("view");

    let light_camera = match &spec.lights {
        Lights::WithCamera => camera,
        Lights::Around(fixed) => object_camera(fixed, &spec.object),
    };
    let lighting = Lighting::new(&model.look.lighting, &light_camera, model.geometry.bounds);
    let reach = super::occlusion_reach(model.geometry.bounds);
    // The thin underpainting under the figure, a little darker than the strokes that carry the light.
    lit_surface(view, &lighting, &camera, model.look.canvas.ground, under, base);
    let look = &model.look.canvas;
    strokes.clear();
    if spec.show == Show::Paint {
        // At least 2 px: at 16384 × 16 a 10-unit backdrop would otherwise be 9 million dots.
        let size_px = (look.background_size * camera.height as f32 / 1024.0).max(2.0);
        canvas::background_strokes(
            view,
            &look.background,
            &model.paint.background_brushes,
            size_px,
            model.seed,
            model.paint.layers.len() as u16,
            strokes,
        );
    }
    match spec.show {
        Show::Paint => {
            let walk = model.walk();
            let mut silhouettes = None;
            for (i, layer) in model.paint.layers.iter().enumerate() {
                let style = ScreenStyle {
                    size: layer.spec.style.size,
                    length: layer.spec.style.length,
                    opacity: layer.spec.style.opacity,
                    thickness: layer.spec.style.thickness,
                    min_half_width: 0.0,
                    runout: layer.spec.style.runout,
                    pickup: layer.spec.style.pickup,
                    marked: true,
                };
                // Reference colours cost shadow rays: they are shaded only for the strokes that show.
                let color = |k: usize| paint_color(model, i, k, Some((&lighting, reach)));
                match layer.spec.kind {
                    LayerKind::Paint => {
                        let stroke = |k: usize| model.stroke(i, k);
                        view::project(&layer.particles, &stroke, &color, &style, &camera, view, strokes)
                    }
                    LayerKind::Contour => {
                        let field = silhouettes
                            .get_or_insert_with(|| contour::silhouette_field(&model.geometry.surface, camera.eye));
                        let behind = lighting.behind(camera.eye);
                        let backlit = |k: usize| backlit(model, &layer.particles[k], &lighting, &behind, reach);
                        contour::project_contours(
                            &layer.particles,
                            &layer.path_style(),
                            &style,
                            field,
                            &walk,
                            &color,
                            &backlit,
                            &camera,
                            view,
                            model.seed,
                            strokes,
                        );
                    }
                }
            }
        }
        Show::Flow => {
            for (layer, streaks) in model.paint.layers.iter().zip(model.streaks()) {
                let style = ScreenStyle {
                    size: layer.spec.style.size * STREAK_WIDTH,
                    length: layer.spec.style.length * 2.0 / STREAK_WIDTH,
                    opacity: 0.85,
                    thickness: 0.0,
                    min_half_width: 0.6,
                    runout: 0.0,
                    pickup: 0.0,
                    marked: false,
                };
                let color = |_: usize| STREAK_COLOR;
                let stroke = |k: usize| &streaks.strokes[k];
                view::project(&streaks.particles, &stroke, &color, &style, &camera, view, strokes);
            }
        }
    }
    view::order(strokes, model.paint.layers.len() as u16);
    stages.lap("strokes");

    canvas.prime(look.ground, look.weave, view, under);
    match spec.show {
        Show::Paint => paint_in_order(model, strokes, &camera, view, &lighting, canvas, scratch),
        Show::Flow => model.paint.painter.paint(strokes, canvas, scratch),
    }
    stages.lap("paint");

    match spec.show {
        Show::Paint => {
            let scene = impasto::Scene {
                view,
                camera: &camera,
                lighting: &lighting,
            };
            impasto::shade(canvas, &scene, &model.look.shader, levelled, image);
        }
        Show::Flow => {
            image.clear();
            image.extend_from_slice(&canvas.color);
        }
    }
    linear.clear();
    linear.extend_from_slice(image);
    impasto::grade(image, &model.look.shader);
    stages.lap("impasto");
    ids.clear();
    ids.extend(canvas.stroke_id.iter().copied().filter(|&i| i != 0));
    ids.par_sort_unstable();
    ids.dedup();
    Frame {
        camera: spec.camera,
        object: spec.object,
        view,
        canvas,
        object_camera: camera,
        lighting,
        shader: model.look.shader,
        image,
        linear,
        base,
        strokes_drawn: strokes.len(),
        strokes_visible: ids.len(),
        timings: stages.timings,
    }
}

/// How much light particle `p` gets from behind (`behind`, [`Lighting::behind`]), through its
/// shadow rays, against [`contour::RIM_LIT`] of the strongest of `lighting`'s lights: 0 to 1.
fn backlit(model: &Model, p: &Particle, lighting: &Lighting, behind: &Lighting, reach: f32) -> f32 {
    let lum = |v: Vec3| v.dot(Vec3::new(0.2126, 0.7152, 0.0722));
    let strongest = lighting.lights.iter().map(|l| lum(l.color)).fold(0.0, f32::max);
    if behind.lights.iter().all(|l| l.color == Vec3::ZERO) || strongest <= 0.0 {
        return 0.0;
    }
    let back = light::shade(p, Vec3::ONE, 1.0, behind, &model.geometry.tracer, model.seed, reach);
    (lum(back) / (contour::RIM_LIT * strongest)).min(1.0)
}

/// Paints the ordered `strokes` and the uv layers' patterns, each uv layer over the strokes of the
/// layers before it and under those after it, as the scene orders its layers.
fn paint_in_order(
    model: &Model,
    strokes: &[ScreenStroke],
    camera: &Camera,
    view: &SurfaceView,
    lighting: &Lighting,
    canvas: &mut Canvas,
    scratch: &mut PaintScratch,
) {
    let background = model.paint.layers.len() as u16;
    let reach = super::occlusion_reach(model.geometry.bounds);
    let mut start = 0;
    for (i, layer) in model.paint.layers.iter().enumerate() {
        let Some(texture) = &layer.spec.pattern else {
            continue;
        };
        let end = start + strokes[start..].partition_point(|s| s.layer == background || (s.layer as usize) < i);
        model.paint.painter.paint(&strokes[start..end], canvas, scratch);
        start = end;
        let uv = UvPaint {
            texture,
            parts: &layer.spec.placement.parts,
            id_base: (i as u32) << ID_RANK_BITS,
            opacity: layer.spec.style.opacity,
            thickness: layer.spec.style.thickness,
        };
        let light = |p: SeenPoint, albedo: Vec3| uv_color(model, i, p, albedo, lighting, reach);
        pattern::paint_uv_layer(&uv, &model.geometry.surface, camera, view, &light, canvas);
    }
    model.paint.painter.paint(&strokes[start..], canvas, scratch);
}

/// The colour of a uv layer `i`'s pattern (`albedo`, straight linear) at a point the camera sees:
/// lit by the reference shading a particle there would get (the same lights, shadow rays and
/// occlusion, sampled per pattern stroke), unless the layer paints the unlit colour, then graded
/// by the palette. The pattern's colours are already broken: no mix, jitter or accents.
fn uv_color(model: &Model, i: usize, p: SeenPoint, albedo: Vec3, lighting: &Lighting, reach: f32) -> Vec3 {
    let lit = match model.paint.layers[i].spec.color {
        ColorSource::Base => albedo,
        _ => {
            let particle = Particle {
                position: p.position,
                normal: p.normal,
                triangle: 0,
                bary: Vec2::ZERO,
                id: p.stroke,
                layer: i as u16,
                part: 0,
                size: 1.0,
            };
            let openness = light::openness(&particle, &model.geometry.tracer, model.seed, reach);
            light::shade(
                &particle,
                albedo,
                openness,
                lighting,
                &model.geometry.tracer,
                model.seed,
                reach,
            )
        }
    };
    model.look.grade.apply(lit)
}

/// The paint colour of particle `k` of layer `i`: its reference colour (lit by `light`, the
/// lighting and the occlusion rays' reach, unless the layer paints the unlit colour), broken in
/// the layer's painter's mix by its lit value, then by its own jitter and the palette's grade and,
/// in shadow, a complementary accent. Without `light` it is the paint under full light: the unlit
/// colour in the mix's lights, jittered and graded, with no accent (accents go in shadow only),
/// the colour a texture bake gives a viewer that lights the model itself.
pub(crate) fn paint_color(model: &Model, i: usize, k: usize, light: Option<(&Lighting, f32)>) -> Vec3 {
    let layer = &model.paint.layers[i];
    let p = &layer.particles[k];
    let albedo = layer.albedo[k];
    let lit = match (light, &layer.spec.color) {
        (None, _) | (_, ColorSource::Base) => albedo,
        (Some((lighting, reach)), _) => light::shade(
            p,
            albedo,
            model.openness(i, k),
            lighting,
            &model.geometry.tracer,
            model.seed,
            reach,
        ),
    };
    // The lit value against the albedo under full light: 0 in black shadow, about 1 in full light.
    let lum = |v: Vec3| v.dot(Vec3::new(0.2126, 0.7152, 0.0722));
    let value = lum(lit) / lum(albedo).max(1e-4);
    let mixed = match &layer.spec.mix {
        Some(mix) => color::mix(lit, value, mix, &mut p.stream(model.seed, Purpose::StrokeMix)),
        None => lit,
    };
    let mut s = p.stream(model.seed, Purpose::StrokeColor);
    let c = model
        .look
        .grade
        .apply(color::jitter(mixed, layer.spec.color_jitter, &mut s));
    if light.is_none() {
        return c;
    }
    // How far in shadow: lit luminance against the albedo under full light.
    let shade = 1.0 - (lum(c) / (1.2 * lum(albedo)).max(1e-4)).min(1.0);
    color::accent(c, shade, layer.spec.accents, &mut s)
}

/// The smooth surface lit by the scene's lights (each seen from the rig's centre) and its
/// environment, two-sided (the
/// inside of a shell seen past its rim is not black), in one pass into both pictures a frame
/// needs: `under`, the underpainting (direct light × 0.6 plus a flat 0.15, black off the
/// figure), and `base`, the `base` AOV (full light, the bare `ground` off the figure). No
/// shadows: they are quick, smooth pictures.
fn lit_surface(
    view: &SurfaceView,
    lighting: &Lighting,
    camera: &Camera,
    ground: Vec3,
    under: &mut Vec<Vec3>,
    base: &mut Vec<Vec3>,
) {
    let (_, _, back) = camera.basis();
    let n = view.part.len();
    under.resize(n, Vec3::ZERO);
    base.resize(n, Vec3::ZERO);
    under
        .par_iter_mut()
        .zip(base.par_iter_mut())
        .zip(view.part.par_iter().zip(&view.normal).zip(&view.albedo))
        .for_each(|((under, base), ((&part, &n), &albedo))| {
            if part == 0 {
                (*under, *base) = (Vec3::ZERO, ground);
                return;
            }
            let n = if n.dot(back) < 0.0 { -n } else { n };
            let key = lighting.unshadowed(lighting.centre, n);
            let environment = lighting.environment(n);
            let lit = |direct: f32, floor: f32| albedo * (key * direct + environment + Vec3::splat(floor));
            (*under, *base) = (lit(0.6, 0.15), lit(1.0, 0.0));
        });
}
