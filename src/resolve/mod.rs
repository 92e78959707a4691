//! The resolve stage: a checked `Scene` in, a `Spec` out: every mesh loaded and placed into one
//! `Surface`, part and guide names turned into indices, brushes loaded, colours linear, every
//! choice a typed value. Everything that can still fail because of the scene fails here, naming
//! the scene key; the stages after it read no scene text and cannot fail. It is the only stage
//! that sees `crate::scene`.

use glam::Vec3;

mod guides;
mod layers;
mod lights;
mod masks;
mod mesh;
mod pattern;
mod shader;

pub use layers::{ColorSource, PaintLayer, StrokeStyle};
pub use lights::lighting;
pub use mesh::{HEAD_CELL, load_surface};

use crate::budget::{Budget, LayerDemand};
use crate::color::{self, FleshPreset, Grade};
use crate::error::Result;
use crate::field::flow::{self, Guides, Topology};
use crate::impasto::Shader;
use crate::input::Inputs;
use crate::light::Rig;
use crate::paint::brush::Brush;
use crate::particles::seed::{self, LayerPlan, Placement};
use crate::scene::{MaskSelector, Scene, Seg};
use crate::surface::geometry::Surface;
use crate::surface::load;
use crate::surface::walk::Adjacency;
use crate::vocab::{Flesh, Palette};

/// A scene resolved against its model: typed, indexed and loaded, ready for `render::prepare`.
pub struct Spec {
    /// Seed of every random choice.
    pub seed: u64,
    /// The model, every mesh placed in world units.
    pub surface: Surface,
    /// The welded mesh the flow field and the walks work on.
    pub topology: Topology,
    /// Triangle neighbours across welded edges, for tracing stroke paths.
    pub adjacency: Adjacency,
    /// Per-vertex mean curvature, when some layer's mask needs it.
    pub curvature: Option<Vec<f32>>,
    /// World up, and the direction the model faces.
    pub up: Vec3,
    /// The direction the model faces (its front), for automatic framing.
    pub front: Vec3,
    /// How the scene's camera is placed.
    pub camera: CameraRig,
    /// The lighting, relative to the camera.
    pub lighting: Rig,
    /// The impasto pass's settings.
    pub shader: Shader,
    /// The bare canvas and the painted backdrop.
    pub canvas: CanvasLook,
    /// The palette's colour grade (or none).
    pub grade: Grade,
    /// Flow guides, resolved against the model.
    pub guides: Guides,
    /// The flesh the model is painted in ([`color::flesh`]), when it brought no colour of its own
    /// and the scene's `flesh` is not "off".
    pub flesh: Option<FleshPreset>,
    /// With `flesh`: the per-vertex broad mean curvature its zones are read from
    /// ([`flow::broad_mean_curvature`], [`color::Zones`]).
    pub zone_curvature: Option<Vec<f32>>,
    /// The layers of paint, in painting order.
    pub layers: Vec<PaintLayer>,
    /// Every brush the layers and the backdrop use; layers refer to them by index.
    pub brushes: Vec<Brush>,
    /// Brushes the backdrop's strokes pick from.
    pub background_brushes: Vec<u16>,
    /// A fully opaque brush, for flow streaks.
    pub solid_brush: Vec<u16>,
    /// Where the camera is set, for errors about the view.
    pub camera_source: String,
    /// Every file resolving read (the scene file, meshes, material libraries, textures, brushes
    /// and their height maps, masks, uv layers' pattern files and their maps, the environment
    /// image), each with the checksum of its bytes.
    pub inputs: Inputs,
}

/// The scene's camera: framed automatically around some parts, or placed.
#[derive(Debug, Clone)]
pub enum CameraRig {
    /// Frames the given points from an angle around the model.
    Framed {
        /// The points to fit (the vertices of the framed parts, or all).
        points: Vec<Vec3>,
        /// Degrees around the up axis from the front, and above the centre.
        azimuth: f32,
        /// Degrees above the model's centre.
        elevation: f32,
        /// Fraction of the frame height the points fill.
        fill: f32,
        /// Vertical field of view, degrees.
        fov: f32,
    },
    /// An eye looking at a target.
    Placed {
        /// World position of the eye.
        eye: Vec3,
        /// World point looked at.
        target: Vec3,
        /// Vertical field of view, degrees.
        fov: f32,
    },
}

/// The canvas: its bare ground and weave, and the backdrop painted around the figure.
#[derive(Debug, Clone)]
pub struct CanvasLook {
    /// Linear colour of the bare canvas.
    pub ground: Vec3,
    /// Backdrop stroke colours, linear; empty = bare canvas.
    pub background: Vec<Vec3>,
    /// Backdrop stroke width in pixels at 1024 px image height.
    pub background_size: f32,
    /// Height of the weave relief.
    pub weave: f32,
}

/// When the model brings no colour of its own (every part a plain grey or white base colour or
/// the loaders' clay for a missing material, no texture, no vertex colours) and `flesh` is not
/// off, gives its parts the flesh's underpainting colour and returns true, so its strokes are
/// painted in the flesh. A model with some colour keeps it all: the default portrait's white
/// shirt stays white.
fn paint_plain_parts_as_flesh(surface: &mut Surface, flesh: Option<FleshPreset>) -> bool {
    let plain = flesh.is_some()
        && surface.colors.is_empty()
        && surface
            .parts
            .iter()
            .all(|part| part.texture.is_none() && (color::is_plain(part.base_color) || part.base_color == load::CLAY));
    if plain {
        surface
            .parts
            .iter_mut()
            .for_each(|part| part.base_color = color::flesh_base());
    }
    plain
}

/// Resolves a checked scene: loads and places its meshes, resolves every name against the model,
/// loads brushes and mask textures, and types every value. Every file it reads goes into the
/// spec's `inputs`.
pub fn resolve(scene: &Scene) -> Result<Spec> {
    let (spec, inputs) = crate::input::record(|| {
        if let Some(path) = &scene.path {
            crate::input::note_bytes(path, scene.source().as_bytes());
        }
        resolve_unrecorded(scene)
    });
    spec.map(|spec| Spec { inputs, ..spec })
}

/// `resolve`'s work, whose file reads `resolve` records.
fn resolve_unrecorded(scene: &Scene) -> Result<Spec> {
    let f = &scene.file;
    let (mut surface, up) = load_surface(scene)?;
    let flesh = color::flesh(flesh_preset(f.flesh, f.palette));
    let flesh = paint_plain_parts_as_flesh(&mut surface, flesh)
        .then_some(flesh)
        .flatten();
    let front = if up == Vec3::Z { -Vec3::Y } else { Vec3::Z };
    let camera = camera_rig(scene, &surface)?;
    let topology = Topology::new(&surface);
    let adjacency = Adjacency::from_welded(&surface, &topology.welded);
    let needs_curvature = f.layers.iter().any(|l| {
        l.masks
            .iter()
            .any(|m| matches!(m.selector, MaskSelector::Curvature { .. }))
    });
    let curvature = needs_curvature.then(|| flow::mean_curvature(&topology));
    let zone_curvature = flesh.map(|_| flow::broad_mean_curvature(&topology, color::ZONE_RADIUS));
    let mut brushes: Vec<Brush> = Vec::new();
    let mut layers = Vec::new();
    for i in 0..f.layers.len() {
        layers.push(layers::paint_layer(scene, &surface, i, flesh.as_ref(), &mut brushes)?);
    }
    // The backdrop is always painted with the general brushes of the catalogue.
    let background_brushes = layers::resolve_brush(scene, 0, "general", &mut brushes)?;
    brushes.push(Brush::from_opacity("solid", 2, 2, vec![1.0; 4]));
    let solid_brush = vec![(brushes.len() - 1) as u16];
    let palette = f.palette.map(color::palette);
    let c = &f.canvas;
    // A palette's backdrop applies unless the scene names its own colours.
    let background = match palette {
        Some((_, colors)) if c.background == crate::scene::CanvasSpec::default().background => colors.to_vec(),
        _ => c.background.clone(),
    };
    let guides = Guides::new(guides::guides(scene, &surface)?, &surface, &topology);
    Ok(Spec {
        seed: f.seed,
        camera,
        lighting: lighting(scene)?,
        shader: shader::shader(&f.shader),
        canvas: CanvasLook {
            ground: c.ground.linear(),
            background: background.iter().map(|c| c.linear()).collect(),
            background_size: c.background_size,
            weave: c.weave,
        },
        grade: palette.map_or(Grade::NONE, |(g, _)| g),
        guides,
        flesh,
        layers,
        brushes,
        background_brushes,
        solid_brush,
        camera_source: scene.locate(&[Seg::Key("camera")]),
        inputs: Inputs::default(),
        surface,
        topology,
        adjacency,
        curvature,
        zone_curvature,
        up,
        front,
    })
}

impl Spec {
    /// Plans every layer's seeding and checks the whole, with an image of `pixels`, against
    /// `budget`, before anything of the layers' size is allocated.
    pub fn plan(&self, budget: &Budget, pixels: u64, image_source: &str) -> Result<Vec<LayerPlan>> {
        let layers: Vec<(String, &Placement)> = self
            .layers
            .iter()
            .map(|l| (l.count_source.clone(), &l.placement))
            .collect();
        plan_seeding(
            &self.surface,
            self.curvature.as_deref(),
            self.seed,
            &layers,
            budget,
            pixels,
            image_source,
        )
    }

    /// Seeds the layers as planned.
    pub fn seed(&self, plans: Vec<LayerPlan>) -> Vec<Vec<seed::Particle>> {
        self.layers
            .iter()
            .zip(plans)
            .map(|(l, plan)| {
                seed::seed_planned(
                    &self.surface,
                    &self.adjacency,
                    self.curvature.as_deref(),
                    self.seed,
                    &l.placement,
                    plan,
                )
            })
            .collect()
    }
}

/// Plans the seeding of `layers` (each with where its count is set) on `surface` and checks their
/// particles and memory, with an image of `pixels`, against `budget`.
pub fn plan_seeding(
    surface: &Surface,
    curvature: seed::Curvature,
    seed_value: u64,
    layers: &[(String, &Placement)],
    budget: &Budget,
    pixels: u64,
    image_source: &str,
) -> Result<Vec<LayerPlan>> {
    let plans: Vec<LayerPlan> = layers
        .iter()
        .map(|(_, place)| seed::plan_layer(surface, curvature, seed_value, place))
        .collect();
    let demands: Vec<LayerDemand> = layers
        .iter()
        .zip(&plans)
        .map(|((source, _), plan)| LayerDemand {
            source: source.clone(),
            particles: plan.particles(),
            candidates: plan.candidates(),
        })
        .collect();
    budget.check(&demands, pixels, image_source)?;
    Ok(plans)
}

/// The flesh a scene asks for: its `flesh`, else its palette's, else 1887's.
fn flesh_preset(flesh: Option<Flesh>, palette: Option<Palette>) -> Flesh {
    flesh.unwrap_or(match palette {
        Some(Palette::Orsay1889) => Flesh::Orsay1889,
        Some(Palette::Paris1887) | None => Flesh::Paris1887,
    })
}

/// The camera the scene asks for: placed, or framing the named parts (or all of the model).
fn camera_rig(scene: &Scene, surface: &Surface) -> Result<CameraRig> {
    let c = &scene.file.camera;
    Ok(match c.position {
        Some(p) => CameraRig::Placed {
            eye: Vec3::from(p),
            target: c.target.map(Vec3::from).unwrap_or_else(|| {
                let (lo, hi) = surface.bounds();
                0.5 * (lo + hi)
            }),
            fov: c.fov,
        },
        None => {
            let at = [Seg::Key("camera"), Seg::Key("frame")];
            let parts = part_indices(scene, surface, &c.frame, &at)?;
            CameraRig::Framed {
                points: framed_points(surface, &parts),
                azimuth: c.azimuth,
                elevation: c.elevation,
                fill: c.fill,
                fov: c.fov,
            }
        }
    })
}

/// The vertices automatic framing fits: those of `parts`, or all.
fn framed_points(surface: &Surface, parts: &[u32]) -> Vec<Vec3> {
    if parts.is_empty() {
        return surface.positions.clone();
    }
    let mut used = vec![false; surface.positions.len()];
    for (tri, part) in surface.triangles.iter().zip(&surface.triangle_part) {
        if parts.contains(part) {
            for &v in tri {
                used[v as usize] = true;
            }
        }
    }
    surface
        .positions
        .iter()
        .zip(&used)
        .filter(|(_, u)| **u)
        .map(|(p, _)| *p)
        .collect()
}

/// Part names → indices; an unknown name is an error at `at` listing the model's parts.
pub(super) fn part_indices(scene: &Scene, surface: &Surface, names: &[String], at: &[Seg]) -> Result<Vec<u32>> {
    let mut parts = Vec::new();
    for (k, name) in names.iter().enumerate() {
        match surface.part_index(name) {
            Some(p) => parts.push(p as u32),
            None => {
                let known: Vec<&str> = surface.parts.iter().map(|p| p.name.as_str()).collect();
                let mut at = at.to_vec();
                at.push(Seg::Index(k));
                return Err(scene.error(
                    &at,
                    format!("no part named `{name}`; the model's parts are: {}", known.join(", ")),
                ));
            }
        }
    }
    Ok(parts)
}
