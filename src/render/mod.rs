//! The pipeline wired: `prepare` turns a scene into a `Model` once per sequence (resolve, BVH,
//! flow fields, particles, their unlit colours); then each frame is
//! `render_frame(&Model, &CheckedFrame, &mut FrameBuffers)`, which cannot fail and reuses the
//! caller's buffers. A particle's stroke path on the surface and its occlusion are the model's
//! too, traced once, the first time a frame shows the particle: one view of the default portrait
//! traces the paths of 29.6k of its 65.9k paint particles (those facing the camera within
//! reach of the frame), under half of what tracing them all in `prepare` would. `check_frame`
//! refuses, before a frame, a view that would not show the painting or would take too long to
//! paint. `bake` composites the paint layers' strokes in the model's texture space instead and
//! writes them as a glTF.

pub mod bake;
mod check;
mod frame;
pub mod inspect;
pub mod sequence;
mod sidecar;
mod still;
mod write;

use std::sync::OnceLock;
use std::time::{Duration, Instant};

use glam::{Mat4, Vec3};
use rayon::prelude::*;

pub use check::{CheckedFrame, check_frame};
pub use frame::{Frame, FrameBuffers, FrameSpec, Lights, render_frame};
pub use sequence::{
    FrameOnDisk, SequenceFrame, SequenceOutput, Turntable, frame_on_disk, frame_range, sequence_digest,
};
pub use sidecar::sidecar_json;
pub use still::{StillReport, render_still};
pub use write::{FrameOutputs, aov_suffix, frame_files, frame_target, sequence_files, write_frame};

use crate::budget::Budget;
use crate::camera::Camera;
use crate::color::{self, Grade};
use crate::error::Result;
use crate::field::flow::{self, FlowField};
use crate::impasto::Shader;
use crate::input::Inputs;
use crate::light::{self, Rig};
use crate::paint::brush::Brush;
use crate::paint::compositor::Painter;
use crate::paint::direction::Direction;
use crate::paint::stroke::Walk;
use crate::paint::view::{self, PathStyle, SurfaceStroke};
use crate::particles::seed::{Count, ID_RANK_BITS, LayerPlan, Particle};
use crate::particles::stripes;
use crate::resolve::{self, CameraRig, CanvasLook, ColorSource, PaintLayer, Spec};
use crate::scene::{Scene, Seg};
use crate::surface::geometry::Surface;
use crate::surface::trace::Tracer;
use crate::surface::walk::Adjacency;
use crate::vocab::FlowMode;

/// A layer ready to paint: its particles and unlit colours, and room for their stroke paths and
/// occlusion, each filled the first time a frame needs it (`Model::stroke`, `Model::openness`).
pub struct Layer {
    /// The layer as the scene resolved it.
    pub spec: PaintLayer,
    /// Its particles, in id order.
    pub particles: Vec<Particle>,
    /// Unlit colour per particle (part colour × texture, the fixed colour, or the colour field's).
    pub albedo: Vec<Vec3>,
    /// Index into `Model::flows` of the field its strokes follow.
    pub flow: usize,
    /// Each particle's stroke on the surface, traced along the flow (never asked for in a
    /// contour layer, whose strokes each frame traces along its silhouettes).
    strokes: Vec<OnceLock<SurfaceStroke>>,
    /// The unoccluded share of each particle's hemisphere.
    openness: Vec<OnceLock<f32>>,
}

impl Layer {
    /// How the layer's strokes lie on the surface.
    pub(crate) fn path_style(&self) -> PathStyle<'_> {
        self.spec.style.path_style()
    }
}

/// Everything about a scene that does not change from frame to frame, made once by `prepare`:
/// the geometry, the look and the paint, each read through its accessor (nothing outside
/// `render` changes a model but [`Model::light_with`]).
pub struct Model {
    seed: u64,
    width: u32,
    height: u32,
    geometry: Geometry,
    look: Look,
    paint: Paint,
    timings: Vec<(&'static str, Duration)>,
    inputs: Inputs,
    /// Flow streaks (`Show::Flow`), traced on the first frame that draws them.
    streaks: OnceLock<Vec<Streaks>>,
}

/// The model's shape: its surface and what is built on it once.
pub struct Geometry {
    /// The model's surface, in object space (a frame's `object` matrix places it in the world).
    pub surface: Surface,
    /// The surface's bounding box (lower and upper corners), object space.
    pub bounds: (Vec3, Vec3),
    /// The BVH over `surface`.
    pub tracer: Tracer,
    /// Triangle neighbours, for tracing stroke paths across triangles.
    pub adjacency: Adjacency,
    /// One flow field per flow mode the layers use.
    pub flows: Vec<(FlowMode, FlowField)>,
    /// World up axis.
    pub up: Vec3,
    /// The direction the model faces.
    pub front: Vec3,
}

/// How the model is seen and lit: the camera's placement, the light, the impasto pass, the
/// canvas and the grade.
pub struct Look {
    /// How the scene's camera is placed.
    pub camera_rig: CameraRig,
    /// Where the scene sets its camera, for errors about the view.
    pub camera_source: String,
    /// The lighting, relative to the camera.
    pub lighting: Rig,
    /// The impasto pass's settings.
    pub shader: Shader,
    /// The canvas and backdrop.
    pub canvas: CanvasLook,
    /// The palette's colour grade.
    pub grade: Grade,
}

/// The paint: the layers and the brushes they are laid with.
pub struct Paint {
    /// The layers of paint, in painting order.
    pub layers: Vec<Layer>,
    /// Every brush, as loaded.
    pub brushes: Vec<Brush>,
    /// The compositor with the packed brushes.
    pub painter: Painter,
    /// Brushes (indices into `brushes`) the backdrop's strokes pick from.
    pub background_brushes: Vec<u16>,
    /// A fully opaque brush, for flow streaks.
    pub solid_brush: Vec<u16>,
}

/// One layer's flow streaks: every fourth particle, with a path twice as long as its stroke.
pub(crate) struct Streaks {
    /// The streaked particles.
    pub particles: Vec<Particle>,
    /// Their paths on the surface.
    pub strokes: Vec<SurfaceStroke>,
}

/// Wall time per stage, in order.
pub(crate) struct Stages {
    pub timings: Vec<(&'static str, Duration)>,
    clock: Instant,
}

impl Stages {
    pub fn start() -> Stages {
        Stages {
            timings: Vec::new(),
            clock: Instant::now(),
        }
    }

    /// Closes the stage that just ended under `name`.
    pub fn lap(&mut self, name: &'static str) {
        self.timings.push((name, self.clock.elapsed()));
        self.clock = Instant::now();
    }
}

/// Reports stage names as they start (for a progress display).
pub type Progress<'a> = &'a (dyn Fn(&str) + Sync);

/// Loads and prepares the model of a scene: everything that does not change from frame to frame.
pub fn prepare(scene: &Scene, progress: Progress) -> Result<Model> {
    prepare_within(scene, &Budget::default(), progress)
}

/// `prepare`, refusing a scene over `budget` before the work it would overrun: the image's
/// buffers before loading, the particles right after (before the BVH and the flow field, which
/// would otherwise run for seconds before a runaway spacing is refused).
pub fn prepare_within(scene: &Scene, budget: &Budget, progress: Progress) -> Result<Model> {
    Ok(resolve_within(scene, budget, progress)?.build(progress))
}

/// A scene resolved and its seeding planned within a budget: all of `prepare` that reads files or
/// can fail. What it read (`inputs`) is known before the one-time work, so a sequence can tell
/// which frames on disk are current without doing that work.
pub struct Resolved {
    spec: Spec,
    plans: Vec<LayerPlan>,
    width: u32,
    height: u32,
    stages: Stages,
}

/// The first half of `prepare_within`: the image's buffers checked against `budget`, the scene
/// resolved and its particles planned and checked.
pub fn resolve_within(scene: &Scene, budget: &Budget, progress: Progress) -> Result<Resolved> {
    let mut stages = Stages::start();
    let f = &scene.file;
    let pixels = f.width as u64 * f.height as u64;
    let image_source = scene.locate(&[Seg::Key("width")]);
    budget.check(&[], pixels, &image_source)?;
    progress("loading meshes");
    let spec = resolve::resolve(scene)?;
    let plans = spec.plan(budget, pixels, &image_source)?;
    stages.lap("load");
    Ok(Resolved {
        spec,
        plans,
        width: f.width,
        height: f.height,
        stages,
    })
}

impl Resolved {
    /// Every file the scene's resolving read, with its checksum.
    pub fn inputs(&self) -> &Inputs {
        &self.spec.inputs
    }

    /// The one-time work that cannot fail: the BVH, flow fields, particles and the rest.
    pub fn build(self, progress: Progress) -> Model {
        build(self.spec, self.plans, self.width, self.height, self.stages, progress)
    }
}

/// The one-time work after resolving, none of which can fail.
fn build(spec: Spec, plans: Vec<LayerPlan>, width: u32, height: u32, mut stages: Stages, progress: Progress) -> Model {
    // The BVH and the flow fields and particles do not depend on one another, and the BVH builds
    // on one thread (0.27-0.43 s for the head's 527k triangles): it builds beside them.
    progress("building BVH, computing flow");
    let ((tracer, bvh_time), (painter, flows, layers, beside)) = rayon::join(
        || {
            let clock = Instant::now();
            (Tracer::new(&spec.surface), clock.elapsed())
        },
        || {
            let mut beside = Stages::start();
            let painter = Painter::new(&spec.brushes);
            beside.lap("brushes");
            let flows = layer_flows(&spec);
            beside.lap("flow");
            progress("seeding particles");
            let layers = seed_layers(&spec, plans, &flows);
            beside.lap("seed");
            (painter, flows, layers, beside)
        },
    );
    stages.timings.push(("bvh", bvh_time));
    stages.timings.extend(beside.timings);
    let bounds = spec.surface.bounds();
    let mut model = Model {
        seed: spec.seed,
        width,
        height,
        geometry: Geometry {
            bounds,
            tracer,
            adjacency: spec.adjacency,
            flows,
            up: spec.up,
            front: spec.front,
            surface: spec.surface,
        },
        look: Look {
            camera_rig: spec.camera,
            camera_source: spec.camera_source,
            lighting: Rig::default(),
            shader: spec.shader,
            canvas: spec.canvas,
            grade: spec.grade,
        },
        paint: Paint {
            layers,
            brushes: spec.brushes,
            painter,
            background_brushes: spec.background_brushes,
            solid_brush: spec.solid_brush,
        },
        inputs: spec.inputs,
        timings: stages.timings,
        streaks: OnceLock::new(),
    };
    model.light_with(spec.lighting);
    model
}

/// Seeds the layers' particles as `plans` say and gives each its unlit colours and its field (an
/// index into `flows`).
fn seed_layers(spec: &Spec, plans: Vec<LayerPlan>, flows: &[(FlowMode, FlowField)]) -> Vec<Layer> {
    let seeded = spec.seed(plans);
    let flesh: Option<Vec<Vec3>> = spec.flesh.map(|f| f.field.iter().map(|c| c.linear()).collect());
    let zones = spec.zone_curvature.as_deref().map(|h| (color::Zones::new(h), h));
    // The flesh's colour at a particle: its broad region's, turned toward its zone's.
    let flesh_at = |flesh: &[Vec3], p: &Particle, i: usize| {
        let c = color::field(flesh, p.position / color::FLESH_SCALE, spec.seed as u32 ^ i as u32);
        match zones {
            Some((zones, h)) => zones.tint(
                c,
                spec.surface.interpolate(h, p.triangle as usize, p.bary),
                p.normal.dot(spec.front),
                p.normal.dot(spec.up),
            ),
            None => c,
        }
    };
    spec.layers
        .iter()
        .zip(seeded)
        .enumerate()
        .map(|(i, (layer, particles))| {
            let flow = flows
                .iter()
                .position(|(m, _)| *m == layer.flow)
                .expect("a field per mode");
            let particles = match layer.placement.count {
                Count::Spacing(across) if layer.spacing_along > 1.0 => {
                    let field = &flows[flow].1;
                    let directions: Vec<Vec3> = particles
                        .par_iter()
                        .map(|p| field.at(&spec.surface, p.triangle as usize, p.bary, p.normal))
                        .collect();
                    let style = &layer.style;
                    let footprint = layer
                        .placement
                        .masks
                        .is_empty()
                        .then(|| stripes::Footprint::of_stroke(style.size, style.size * style.length));
                    stripes::thin_along_flow(
                        particles,
                        &directions,
                        across,
                        across * layer.spacing_along,
                        footprint,
                        spec.seed,
                    )
                }
                _ => particles,
            };
            let albedo = particles
                .iter()
                .map(|p| match &layer.color {
                    ColorSource::Fixed(c) => *c,
                    ColorSource::Field { colors, scale } => {
                        color::field(colors, p.position / *scale, spec.seed as u32 ^ i as u32)
                    }
                    ColorSource::Reference | ColorSource::Base => match &flesh {
                        Some(flesh) => flesh_at(flesh, p, i),
                        None => spec.surface.albedo(p.triangle as usize, p.bary),
                    },
                })
                .collect();
            Layer {
                spec: layer.clone(),
                strokes: (0..particles.len()).map(|_| OnceLock::new()).collect(),
                openness: (0..particles.len()).map(|_| OnceLock::new()).collect(),
                particles,
                albedo,
                flow,
            }
        })
        .collect()
}

impl Model {
    /// Seed of every random choice.
    pub fn seed(&self) -> u64 {
        self.seed
    }

    /// The scene's image width.
    pub fn width(&self) -> u32 {
        self.width
    }

    /// The scene's image height.
    pub fn height(&self) -> u32 {
        self.height
    }

    /// The model's shape.
    pub fn geometry(&self) -> &Geometry {
        &self.geometry
    }

    /// How the model is seen and lit.
    pub fn look(&self) -> &Look {
        &self.look
    }

    /// The layers and their brushes.
    pub fn paint(&self) -> &Paint {
        &self.paint
    }

    /// Wall time of each one-time stage.
    pub fn timings(&self) -> &[(&'static str, Duration)] {
        &self.timings
    }

    /// Every input file the model was made from, with its checksum (see [`Inputs::paths`]).
    pub fn inputs(&self) -> &Inputs {
        &self.inputs
    }

    /// Lights the model with `rig` (as `resolve::lighting` gives it). The rig's x is the broad
    /// side of the face: camera-right unless the scene's camera sees the face turned toward
    /// camera-right, when the rig is mirrored. Decided once here, from the scene's camera, so a
    /// turntable's lights never jump sides.
    pub fn light_with(&mut self, mut rig: Rig) {
        let (right, _, _) = self.camera().basis();
        rig.mirror ^= self.geometry.front.dot(right) > 1e-3;
        self.look.lighting = rig;
    }

    /// Particle `k` of layer `layer`: its stroke on the surface, traced the first time it is
    /// asked for.
    pub fn stroke(&self, layer: usize, k: usize) -> &SurfaceStroke {
        let l = &self.paint.layers[layer];
        l.strokes[k].get_or_init(|| {
            let flow = &self.geometry.flows[l.flow].1;
            view::surface_stroke(&l.particles[k], &l.path_style(), flow, &self.walk(), self.seed)
        })
    }

    /// Particle `k` of layer `layer`: the unoccluded share of its hemisphere, traced the first
    /// time it is asked for.
    pub fn openness(&self, layer: usize, k: usize) -> f32 {
        let reach = occlusion_reach(self.geometry.bounds);
        *self.paint.layers[layer].openness[k].get_or_init(|| {
            light::openness(
                &self.paint.layers[layer].particles[k],
                &self.geometry.tracer,
                self.seed,
                reach,
            )
        })
    }

    /// The particle of id `id` (`Particle::id`), if a layer of the model seeded it.
    pub fn particle(&self, id: u32) -> Option<&Particle> {
        let layer = self.paint.layers.get((id >> ID_RANK_BITS) as usize)?;
        let k = layer.particles.binary_search_by_key(&id, |p| p.id).ok()?;
        Some(&layer.particles[k])
    }

    /// The surface as strokes walk on it.
    pub fn walk(&self) -> Walk<'_> {
        Walk {
            surface: &self.geometry.surface,
            adjacency: &self.geometry.adjacency,
            tracer: &self.geometry.tracer,
        }
    }

    /// The scene's own camera, at the scene's image size.
    pub fn camera(&self) -> Camera {
        self.camera_at(self.width, self.height)
    }

    /// The scene's camera at another image size (the framing keeps the same fill).
    pub fn camera_at(&self, width: u32, height: u32) -> Camera {
        match &self.look.camera_rig {
            CameraRig::Placed { eye, target, fov } => Camera {
                eye: *eye,
                target: *target,
                up: self.geometry.up,
                fov_y: fov.to_radians(),
                width,
                height,
            },
            CameraRig::Framed {
                points,
                azimuth,
                elevation,
                fill,
                fov,
            } => Camera::frame(
                points,
                self.geometry.up,
                self.geometry.front,
                *azimuth,
                *elevation,
                *fill,
                *fov,
                width,
                height,
            ),
        }
    }

    /// The scene's frame: its camera, the model where the scene put it, the painting.
    pub fn frame_spec(&self) -> FrameSpec {
        FrameSpec {
            camera: self.camera(),
            object: Mat4::IDENTITY,
            show: crate::vocab::Show::Paint,
            lights: Lights::WithCamera,
        }
    }

    /// The flow streaks of every layer, traced once.
    pub(crate) fn streaks(&self) -> &[Streaks] {
        self.streaks.get_or_init(|| {
            let walk = self.walk();
            self.paint
                .layers
                .iter()
                .map(|layer| {
                    // One streak per four strokes keeps the field readable.
                    let particles: Vec<Particle> = layer.particles.iter().filter(|p| p.id % 4 == 0).copied().collect();
                    // Thin streaks twice as long as the strokes, with the solid brush, along the
                    // flow itself (not turned as the strokes are): they show the field.
                    let style = PathStyle {
                        size: layer.spec.style.size * STREAK_WIDTH,
                        length: layer.spec.style.length * 2.0 / STREAK_WIDTH,
                        brushes: &self.paint.solid_brush,
                        dryness: 0.0,
                        direction: Direction::default(),
                    };
                    let strokes =
                        view::surface_strokes(&particles, &style, &self.geometry.flows[layer.flow].1, &walk, self.seed);
                    Streaks { particles, strokes }
                })
                .collect()
        })
    }
}

/// How far occlusion rays reach: a quarter of the diagonal of the model's `bounds`.
pub(crate) fn occlusion_reach((lo, hi): (Vec3, Vec3)) -> f32 {
    0.25 * (hi - lo).length()
}

/// The uniform scale of an object matrix (1 for a rigid motion).
pub(crate) fn uniform_scale(object: &Mat4) -> f32 {
    object.determinant().abs().cbrt()
}

/// Width of a flow streak as a fraction of its layer's stroke width.
pub(crate) const STREAK_WIDTH: f32 = 0.15;

/// The flow fields the layers follow, one per flow mode they use (in order of first use),
/// steered by the scene's guides.
pub fn layer_flows(spec: &Spec) -> Vec<(FlowMode, FlowField)> {
    let mut flows: Vec<(FlowMode, FlowField)> = Vec::new();
    for l in &spec.layers {
        if !flows.iter().any(|(m, _)| *m == l.flow) {
            flows.push((l.flow, flow::compute_guided(&spec.topology, l.flow, &spec.guides)));
        }
    }
    flows
}

/// The field the strokes on each vertex follow: that of the last layer painting the vertex's
/// part (it lies on top); vertices of parts no layer paints take the first layer's. `flows` are
/// those of `layer_flows`.
pub fn painted_field(spec: &Spec, flows: &[(FlowMode, FlowField)]) -> FlowField {
    let surface = &spec.surface;
    let mut part_flow = vec![0usize; surface.parts.len()];
    for layer in &spec.layers {
        let k = flows
            .iter()
            .position(|(m, _)| *m == layer.flow)
            .expect("a field per mode");
        let parts = &layer.placement.parts;
        for (p, slot) in part_flow.iter_mut().enumerate() {
            if parts.is_empty() || parts.contains(&(p as u32)) {
                *slot = k;
            }
        }
    }
    let mut vertex_flow = vec![0usize; surface.positions.len()];
    for (tri, &part) in surface.triangles.iter().zip(&surface.triangle_part) {
        for &v in tri {
            vertex_flow[v as usize] = part_flow[part as usize];
        }
    }
    let (tangent, confidence) = vertex_flow
        .iter()
        .enumerate()
        .map(|(v, &k)| (flows[k].1.tangent[v], flows[k].1.confidence[v]))
        .unzip();
    FlowField { tangent, confidence }
}
