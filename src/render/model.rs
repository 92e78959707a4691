//! The model: what a scene is once prepared, grouped as its geometry, its look and its paint,
//! and what a frame asks of it (a particle's stroke and occlusion, traced the first time).

use std::sync::OnceLock;
use std::time::Duration;

use glam::{Mat4, Vec3};

use super::{FrameSpec, Lights};
use crate::camera::Camera;
use crate::color::Grade;
use crate::field::flow::FlowField;
use crate::impasto::Shader;
use crate::input::Inputs;
use crate::light::{self, Rig};
use crate::paint::brush::Brush;
use crate::paint::compositor::Painter;
use crate::paint::direction::Direction;
use crate::paint::stroke::Walk;
use crate::paint::view::{self, PathStyle, SurfaceStroke};
use crate::particles::seed::{ID_RANK_BITS, Particle};
use crate::resolve::{CameraRig, CanvasLook, PaintLayer};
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
    pub(super) strokes: Vec<OnceLock<SurfaceStroke>>,
    /// The unoccluded share of each particle's hemisphere.
    pub(super) openness: Vec<OnceLock<f32>>,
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
    pub(super) seed: u64,
    pub(super) width: u32,
    pub(super) height: u32,
    pub(super) geometry: Geometry,
    pub(super) look: Look,
    pub(super) paint: Paint,
    pub(super) timings: Vec<(&'static str, Duration)>,
    pub(super) inputs: Inputs,
    /// Flow streaks (`Show::Flow`), traced on the first frame that draws them.
    pub(super) streaks: OnceLock<Vec<Streaks>>,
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
