//! Preparing a model: the scene resolved and its seeding planned within a budget (all that can
//! fail), then the one-time work (BVH, flow fields, particles and their colours), which cannot.

use std::sync::OnceLock;
use std::time::{Duration, Instant};

use glam::Vec3;
use rayon::prelude::*;

use crate::budget::Budget;
use crate::color::{self};
use crate::error::Result;
use crate::field::flow::{self, FlowField};
use crate::input::Inputs;
use crate::light::Rig;
use crate::paint::compositor::Painter;
use crate::particles::seed::{Count, LayerPlan, Particle};
use crate::particles::stripes;
use crate::resolve::{self, ColorSource, Spec};
use crate::scene::{Scene, Seg};
use crate::surface::trace::Tracer;
use crate::vocab::FlowMode;

use super::model::{Geometry, Layer, Look, Model, Paint};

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
