//! The whole render as a short list of stages: load the model once (surface, BVH, flow, particles,
//! brushes), then paint a frame (view, reference colour, strokes, compositing, impasto).

use std::time::{Duration, Instant};

use glam::{EulerRot, Mat4, Quat, Vec3};

use crate::budget::{Budget, LayerDemand};
use crate::error::Result;
use crate::field::flow::{self, FeaturePoints, FlowField, FlowMode, Guide, GuideShape, Guides, Topology};
use crate::paint::brush::{Brush, BrushKind};
use crate::paint::camera::Camera;
use crate::paint::compositor::{self, Canvas};
use crate::paint::stroke::Walk;
use crate::paint::view::{self, LayerLook, SurfaceView};
use crate::particles::seed::{self, Count, Density, Mask, Particle, Placement};
use crate::rng::Purpose;
use crate::scene::{CanvasSpec, LayerSpec, Scene, Seg, parse_hex};
use crate::shade::color;
use crate::shade::impasto::{self, PaintLight};
use crate::shade::light::{self, Lighting};
use crate::surface::geometry::{MeshData, Surface};
use crate::surface::load;
use crate::surface::trace::Tracer;
use crate::surface::walk::Adjacency;

/// Colour of the flow streaks of `Show::Flow`.
const STREAK_COLOR: Vec3 = Vec3::new(0.02, 0.015, 0.03);

/// Grid cell of the built-in head in metres (~1.6 mm: 100k+ triangles).
pub const HEAD_CELL: f32 = crate::surface::head::DEFAULT_CELL;

/// Where a layer's colour comes from.
#[derive(Debug, Clone, Copy)]
pub enum ColorSource {
    /// The lit part colour (Meier's reference picture).
    Reference,
    /// The unlit part colour.
    Base,
    /// A fixed linear colour, lit.
    Fixed(Vec3),
    /// An object-space colour map: the layer's `field_colors` in noise-shaped regions, lit.
    Field,
}

/// A layer ready to paint: its particles and how they look.
pub struct Layer {
    pub spec: LayerSpec,
    pub particles: Vec<Particle>,
    /// Unlit colour per particle (part colour × texture, or the fixed colour).
    pub albedo: Vec<Vec3>,
    pub source: ColorSource,
    pub brushes: Vec<u16>,
    pub flow: FlowMode,
}

/// Everything computed once per sequence.
pub struct Model {
    pub surface: Surface,
    pub tracer: Tracer,
    /// A fully opaque brush (index into `brushes`), for flow streaks.
    pub solid_brush: Vec<u16>,
    /// Brushes (indices into `brushes`) the background strokes pick from.
    pub background_brushes: Vec<u16>,
    /// Triangle neighbours, for tracing stroke paths across triangles.
    pub adjacency: Adjacency,
    pub flows: Vec<(FlowMode, FlowField)>,
    pub layers: Vec<Layer>,
    pub brushes: Vec<Brush>,
    /// World up axis, and the direction the model faces.
    pub up: Vec3,
    pub front: Vec3,
    pub timings: Vec<(&'static str, Duration)>,
}

/// A finished frame.
pub struct Frame {
    pub camera: Camera,
    /// What the camera sees of the smooth surface (depth, normals, parts), per pixel.
    pub view: SurfaceView,
    pub canvas: Canvas,
    /// The light the impasto pass used (for the `normal` AOV).
    pub paint_light: PaintLight,
    /// Linear RGB after the impasto pass.
    pub image: Vec<Vec3>,
    /// The smooth lit surface without strokes, over the bare ground, linear RGB.
    pub base: Vec<Vec3>,
    pub strokes_drawn: usize,
    /// Distinct strokes visible in the final image.
    pub strokes_visible: usize,
    pub timings: Vec<(&'static str, Duration)>,
}

/// Distinct stroke ids in a stroke-id buffer (0 = none).
fn distinct_strokes(stroke_id: &[u32]) -> usize {
    let mut ids: Vec<u32> = stroke_id.iter().copied().filter(|&i| i != 0).collect();
    ids.sort_unstable();
    ids.dedup();
    ids.len()
}

/// Wall time per stage, in order.
struct Stages {
    timings: Vec<(&'static str, Duration)>,
    clock: Instant,
}

impl Stages {
    fn start() -> Stages {
        Stages {
            timings: Vec::new(),
            clock: Instant::now(),
        }
    }

    /// Closes the stage that just ended under `name`.
    fn lap(&mut self, name: &'static str) {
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

/// `prepare`, refusing a scene over `budget` before the work it would overrun.
pub fn prepare_within(scene: &Scene, budget: &Budget, progress: Progress) -> Result<Model> {
    let mut stages = Stages::start();
    let f = &scene.file;
    let pixels = f.width as u64 * f.height as u64;
    let image_source = scene.locate(&[Seg::Key("width")]);
    budget.check(&[], pixels, &image_source)?;
    progress("loading meshes");
    let (surface, up) = load_surface(scene)?;
    let front = if up == Vec3::Z { -Vec3::Y } else { Vec3::Z };
    part_indices(
        scene,
        &surface,
        &f.camera.frame,
        &[Seg::Key("camera"), Seg::Key("frame")],
    )?;
    let topo = Topology::new(&surface);
    let adjacency = Adjacency::from_welded(&surface, &topo.welded);
    // Seeding is planned (and the budget checked) before the BVH and the flow field, which would
    // otherwise run for seconds before a runaway spacing is refused.
    let curvature = curvature_for_masks(scene, &topo);
    let places = f
        .layers
        .iter()
        .enumerate()
        .map(|(i, spec)| Ok((layer_source(scene, i), placement(scene, &surface, i, spec)?)))
        .collect::<Result<Vec<_>>>()?;
    let plans = plan_within(
        &surface,
        curvature.as_deref(),
        f.seed,
        &places,
        budget,
        (pixels, &image_source),
    )?;
    stages.lap("load");

    progress("building BVH");
    let tracer = Tracer::new(&surface);
    stages.lap("bvh");

    progress("loading brushes");
    let mut brushes: Vec<Brush> = Vec::new();
    let mut layer_brushes = Vec::new();
    for (i, l) in f.layers.iter().enumerate() {
        layer_brushes.push(resolve_brush(scene, i, &l.brush, &mut brushes)?);
    }
    // The background is always painted with the general brushes of the catalogue.
    let background_brushes = resolve_brush(scene, 0, "general", &mut brushes)?;
    brushes.push(Brush::from_opacity("solid", 2, 2, vec![1.0; 4]));
    let solid_brush = vec![(brushes.len() - 1) as u16];

    stages.lap("brushes");

    progress("computing flow");
    let flows = layer_flows(scene, &surface, &topo)?;
    stages.lap("flow");

    progress("seeding particles");
    let seeded = seed_plans(&surface, &adjacency, curvature.as_deref(), f.seed, &places, plans);
    let mut layers = Vec::new();
    for (i, ((spec, brushes), particles)) in f.layers.iter().zip(layer_brushes).zip(seeded).enumerate() {
        let source = match spec.color.as_str() {
            "reference" => ColorSource::Reference,
            "base" => ColorSource::Base,
            "field" => ColorSource::Field,
            hex => ColorSource::Fixed(parse_hex(hex).unwrap_or(Vec3::ONE)),
        };
        let field: Vec<Vec3> = spec.field_colors.iter().filter_map(|c| parse_hex(c)).collect();
        let albedo = particles
            .iter()
            .map(|p| match source {
                ColorSource::Fixed(c) => c,
                ColorSource::Field => color::field(&field, p.position / spec.field_scale, f.seed as u32 ^ i as u32),
                _ => surface.albedo(p.triangle as usize, p.bary),
            })
            .collect();
        let flow = FlowMode::parse(&spec.flow).unwrap_or(FlowMode::CurvatureMin);
        layers.push(Layer {
            spec: spec.clone(),
            particles,
            albedo,
            source,
            brushes,
            flow,
        });
    }
    stages.lap("seed");
    Ok(Model {
        surface,
        tracer,
        adjacency,
        background_brushes,
        solid_brush,
        flows,
        layers,
        brushes,
        up,
        front,
        timings: stages.timings,
    })
}

/// Seeds layers (each with the source of its count, for errors) after checking their planned
/// particles and memory against `budget`, for `impasto particles` (which paints nothing).
pub fn seed_within(
    surface: &Surface,
    adjacency: &Adjacency,
    curvature: seed::Curvature,
    seed_value: u64,
    places: &[(String, Placement)],
    budget: &Budget,
) -> Result<Vec<Vec<Particle>>> {
    let source = places.first().map_or("", |(s, _)| s.as_str());
    let plans = plan_within(surface, curvature, seed_value, places, budget, (0, source))?;
    Ok(seed_plans(surface, adjacency, curvature, seed_value, places, plans))
}

/// Plans every layer's seeding and checks the whole against `budget`, before anything of the
/// layers' size is allocated.
fn plan_within(
    surface: &Surface,
    curvature: seed::Curvature,
    seed_value: u64,
    places: &[(String, Placement)],
    budget: &Budget,
    (pixels, image_source): (u64, &str),
) -> Result<Vec<seed::LayerPlan>> {
    let plans: Vec<seed::LayerPlan> = places
        .iter()
        .map(|(_, place)| seed::plan_layer(surface, curvature, seed_value, place))
        .collect();
    let demands: Vec<LayerDemand> = places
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

/// Seeds the layers as planned.
fn seed_plans(
    surface: &Surface,
    adjacency: &Adjacency,
    curvature: seed::Curvature,
    seed_value: u64,
    places: &[(String, Placement)],
    plans: Vec<seed::LayerPlan>,
) -> Vec<Vec<Particle>> {
    places
        .iter()
        .zip(plans)
        .map(|((_, place), plan)| seed::seed_planned(surface, adjacency, curvature, seed_value, place, plan))
        .collect()
}

/// Where layer `i`'s particle count is set, for budget errors: its `spacing` or `amount` key (for
/// a bare mesh's default layers, the mesh file).
pub fn layer_source(scene: &Scene, i: usize) -> String {
    let spec = &scene.file.layers[i];
    let key = if spec.amount.is_some() { "amount" } else { "spacing" };
    let at = scene.locate(&[Seg::Key("layer"), Seg::Index(i), Seg::Key(key)]);
    format!("{at}: layer `{}`", spec.name)
}

/// Loads and places every mesh of a scene into one surface; also returns the world up axis.
pub fn load_surface(scene: &Scene) -> Result<(Surface, Vec3)> {
    let f = &scene.file;
    let mut loaded = Vec::new();
    for m in &f.meshes {
        let items: Vec<(String, Mat4, MeshData)> = match (&m.path, &m.builtin) {
            (Some(p), _) => load::load_mesh_file(&scene.resolve(p))?,
            _ => vec![("head".into(), Mat4::IDENTITY, load::builtin_head(HEAD_CELL))],
        };
        loaded.push(items);
    }
    let up = match f.camera.up.as_str() {
        "z" => Vec3::Z,
        "y" => Vec3::Y,
        _ => detect_up(loaded.iter().flatten()),
    };
    let mut placed = Vec::new();
    for (i, (m, items)) in f.meshes.iter().zip(loaded).enumerate() {
        let transform = Mat4::from_scale_rotation_translation(
            Vec3::splat(m.scale),
            Quat::from_euler(
                EulerRot::XYZ,
                m.rotate[0].to_radians(),
                m.rotate[1].to_radians(),
                m.rotate[2].to_radians(),
            ),
            Vec3::from(m.translate),
        );
        let fit = match m.fit {
            Some(height) => fit_matrix(&items, up, height).ok_or_else(|| {
                scene.error(
                    &[Seg::Key("mesh"), Seg::Index(i), Seg::Key("fit")],
                    format!("the mesh is flat along the up axis {up}, so it has no height to fit; choose another up axis (`--up`, `camera.up`) or drop `fit`"),
                )
            })?,
            None => Mat4::IDENTITY,
        };
        let original: Vec<String> = items
            .iter()
            .flat_map(|(_, _, d)| d.parts.iter().map(|p| p.name.clone()))
            .collect();
        for old in m.parts.keys() {
            if !original.contains(old) {
                return Err(scene.error(
                    &[Seg::Key("mesh"), Seg::Index(i), Seg::Key("parts")],
                    format!(
                        "the mesh has no part `{old}` to rename; its parts are: {}",
                        original.join(", ")
                    ),
                ));
            }
        }
        for (name, local, mut data) in items {
            for part in &mut data.parts {
                if let Some(new) = m.parts.get(&part.name) {
                    part.name = new.clone();
                }
            }
            let name = m.name.clone().unwrap_or(name);
            let model = transform * fit * local;
            check_placement(scene, i, &name, &model, &data)?;
            placed.push((name, model, data));
        }
    }
    let surface = Surface::assemble(placed);
    if surface.parts.len() > MAX_PARTS {
        return Err(scene.error(
            &[Seg::Key("mesh")],
            format!(
                "the model has {} parts, more than the {MAX_PARTS} a scene can paint; merge groups in the mesh file",
                surface.parts.len()
            ),
        ));
    }
    let (lo, hi) = surface.bounds();
    if (hi - lo).max_element() <= 0.0 {
        return Err(scene.error(
            &[Seg::Key("mesh")],
            "the placed model has no size: all its vertices are at one point",
        ));
    }
    Ok((surface, up))
}

/// How far from the origin a placed model may reach, in world units: a triangle area is the norm
/// of a cross product of edges, whose square (up to 1.6e37 for edges of 2e9) must stay inside
/// f32; at 1e30 the BVH builder runs for minutes.
const MAX_COORDINATE: f32 = 1e9;

/// Sides of a mask texture, in pixels: 16k × 16k RGBA is 1 GiB.
const MAX_TEXTURE_SIDE: u32 = 16384;

/// Parts a model may have: each costs a few hundred bytes per layer and frame, and no real head
/// has more than a few hundred.
const MAX_PARTS: usize = 1 << 20;

/// Refuses a placement that makes a mesh non-finite, flat or lost in f32 rounding. The map is
/// affine, so the images of the bounding box's corners bound those of all vertices.
fn check_placement(scene: &Scene, i: usize, name: &str, model: &Mat4, data: &MeshData) -> Result<()> {
    let at = [Seg::Key("mesh"), Seg::Index(i)];
    let (lo, hi) = crate::surface::geometry::bounds(&data.positions);
    let corners: Vec<Vec3> = (0..8)
        .map(|k| {
            let pick = |bit: usize, a: f32, b: f32| if k & bit == 0 { a } else { b };
            model.transform_point3(Vec3::new(pick(1, lo.x, hi.x), pick(2, lo.y, hi.y), pick(4, lo.z, hi.z)))
        })
        .collect();
    let (plo, phi) = crate::surface::geometry::bounds(&corners);
    if !model.is_finite() || !plo.is_finite() || !phi.is_finite() {
        return Err(scene.error(
            &at,
            format!("placing mesh `{name}` (its translate, rotate, scale and fit) gives non-finite coordinates"),
        ));
    }
    let extent = (phi - plo).max_element();
    let reach = plo.abs().max(phi.abs()).max_element();
    if reach > MAX_COORDINATE {
        return Err(scene.error(
            &at,
            format!(
                "placing mesh `{name}` puts it {reach:.3e} from the origin, beyond the {MAX_COORDINATE:.0e} units the renderer works in (areas and the BVH overflow f32); check its scale, fit and translate"
            ),
        ));
    }
    // f32 resolves about 1e-7 of a coordinate: below 1e-5 of it a mesh collapses to a few points.
    if (hi - lo).max_element() > 0.0 && !(extent > 1e-5 * reach && extent > 1e-30) {
        return Err(scene.error(
            &at,
            format!(
                "placing mesh `{name}` leaves it {extent:.3e} across at {reach:.3e} from the origin, too small for f32 coordinates to hold its shape; check its scale, fit and translate"
            ),
        ));
    }
    if model.determinant().abs() <= f32::MIN_POSITIVE {
        return Err(scene.error(
            &at,
            format!("placing mesh `{name}` flattens it: its transform is singular (scale 0 along some axis)"),
        ));
    }
    Ok(())
}

/// The flow fields the layers follow, one per flow mode they use, steered by the scene's guides.
pub fn layer_flows(scene: &Scene, surface: &Surface, topo: &Topology) -> Result<Vec<(FlowMode, FlowField)>> {
    let guides = scene_guides(scene, surface, topo)?;
    let mut flows: Vec<(FlowMode, FlowField)> = Vec::new();
    for l in &scene.file.layers {
        let mode = FlowMode::parse(&l.flow).unwrap_or(FlowMode::CurvatureMin);
        if !flows.iter().any(|(m, _)| *m == mode) {
            flows.push((mode, flow::compute_guided(topo, mode, &guides)));
        }
    }
    Ok(flows)
}

/// The scene's flow guides, resolved against the model.
pub fn scene_guides(scene: &Scene, surface: &Surface, topo: &Topology) -> Result<Guides> {
    Ok(Guides::new(guides(scene, surface)?, surface, topo))
}

/// The field the strokes on each vertex follow: that of the last layer painting the vertex's
/// part (it lies on top); vertices of parts no layer paints take the first layer's. `flows` are
/// those of `layer_flows`.
pub fn painted_field(scene: &Scene, surface: &Surface, flows: &[(FlowMode, FlowField)]) -> Result<FlowField> {
    let mut part_flow = vec![0usize; surface.parts.len()];
    for (i, spec) in scene.file.layers.iter().enumerate() {
        let mode = FlowMode::parse(&spec.flow).unwrap_or(FlowMode::CurvatureMin);
        let k = flows.iter().position(|(m, _)| *m == mode).unwrap_or(0);
        let parts = part_indices(
            scene,
            surface,
            &spec.parts,
            &[Seg::Key("layer"), Seg::Index(i), Seg::Key("parts")],
        )?;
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
    Ok(FlowField { tangent, confidence })
}

/// Per-vertex mean curvature, computed only when some layer has a curvature mask.
pub fn curvature_for_masks(scene: &Scene, topo: &Topology) -> Option<Vec<f32>> {
    let needed = scene
        .file
        .layers
        .iter()
        .any(|l| l.masks.iter().any(|m| m.curvature.is_some()));
    needed.then(|| flow::mean_curvature(topo))
}

/// The scene's flow guides, their part names resolved.
fn guides(scene: &Scene, surface: &Surface) -> Result<Vec<Guide>> {
    let mut out = Vec::new();
    for (i, g) in scene.file.guides.iter().enumerate() {
        let at = [Seg::Key("guide"), Seg::Index(i), Seg::Key("parts")];
        let parts = part_indices(scene, surface, &g.parts, &at)?;
        let shape = if let Some(d) = g.direction {
            GuideShape::Direction(Vec3::from(d))
        } else if let Some(c) = &g.curve {
            GuideShape::Curve(c.iter().map(|p| Vec3::from(*p)).collect())
        } else if let Some(c) = g.around {
            GuideShape::Around(Vec3::from(c))
        } else if let Some(name) = &g.isolines {
            let at = [Seg::Key("guide"), Seg::Index(i), Seg::Key("isolines")];
            let part = part_indices(scene, surface, std::slice::from_ref(name), &at)?[0];
            let mut points: Vec<Vec3> = (0..surface.triangles.len())
                .filter(|&t| surface.triangle_part[t] == part)
                .flat_map(|t| surface.triangles[t].map(|v| surface.positions[v as usize]))
                .collect();
            points.sort_by(|a, b| {
                a.to_array()
                    .partial_cmp(&b.to_array())
                    .unwrap_or(std::cmp::Ordering::Equal)
            });
            points.dedup();
            GuideShape::Isolines(FeaturePoints::new(points, g.radius + g.falloff))
        } else {
            GuideShape::From(Vec3::from(g.from.unwrap_or_default()))
        };
        let radius = if matches!(shape, GuideShape::Direction(_)) {
            f32::INFINITY
        } else {
            g.radius
        };
        out.push(Guide {
            shape,
            parts,
            radius,
            falloff: g.falloff,
            weight: g.weight,
        });
    }
    Ok(out)
}

/// Part names → indices; an unknown name is an error at `at` listing the model's parts.
fn part_indices(scene: &Scene, surface: &Surface, names: &[String], at: &[Seg]) -> Result<Vec<u32>> {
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

/// Resolves a layer's parts, count, density regions and masks into a seeding placement.
pub fn placement(scene: &Scene, surface: &Surface, i: usize, spec: &LayerSpec) -> Result<Placement> {
    let at = [Seg::Key("layer"), Seg::Index(i), Seg::Key("parts")];
    let parts = part_indices(scene, surface, &spec.parts, &at).map_err(|e| match e {
        crate::error::Error::Scene { location, message } => crate::error::Error::Scene {
            location,
            message: format!("layer `{}`: {message}", spec.name),
        },
        other => other,
    })?;
    let count = match (spec.amount, spec.spacing) {
        (Some(n), _) => Count::Amount(n),
        (None, Some(d)) => Count::Spacing(d),
        (None, None) => Count::Amount(0),
    };
    // Regions and scales were checked with the scene; only texture files can still fail.
    let density = spec
        .density
        .iter()
        .filter_map(|d| {
            Some(Density {
                region: d.region()?,
                scale: d.scale.unwrap_or(1.0),
            })
        })
        .collect();
    let mut masks = Vec::new();
    for (k, m) in spec.masks.iter().enumerate() {
        let mask = if let Some(region) = m.region() {
            Mask::Region(region)
        } else if let Some(c) = &m.vertex_color {
            Mask::VertexColor(["r", "g", "b"].iter().position(|x| x == c).unwrap_or(0))
        } else if let Some(t) = &m.texture {
            let path = scene.resolve(t);
            let at = [Seg::Key("layer"), Seg::Index(i), Seg::Key("mask"), Seg::Index(k)];
            if surface.uvs.is_empty() {
                return Err(scene.error(
                    &at,
                    "a texture mask is looked up with the mesh's UVs, and the model has none (the built-in head has none); use a region, `facing` or `curvature` mask",
                ));
            }
            let texture = read_mask_texture(&path)
                .map_err(|e| scene.error(&at, format!("mask texture {}: {e}", path.display())))?;
            Mask::Texture(std::sync::Arc::new(texture))
        } else if let Some(d) = m.facing {
            Mask::Facing {
                direction: Vec3::from(d).normalize_or(Vec3::Y),
                falloff: m.falloff.unwrap_or(0.5),
            }
        } else {
            let convex = m.curvature.as_deref() == Some("convex");
            Mask::Curvature {
                convex,
                scale: 1.0 / m.radius.unwrap_or(1.0),
            }
        };
        masks.push(mask);
    }
    Ok(Placement {
        layer: i as u16,
        parts,
        count,
        density,
        masks,
        size_variation: spec.size_variation,
    })
}

/// Reads a mask texture (any format `image` reads, at most `MAX_TEXTURE_SIDE` a side) as RGBA.
pub fn read_mask_texture(path: &std::path::Path) -> std::result::Result<crate::surface::geometry::Texture, String> {
    let img = crate::paint::brush::read_image(path, MAX_TEXTURE_SIDE)?.to_rgba8();
    let (width, height) = img.dimensions();
    Ok(crate::surface::geometry::Texture {
        width,
        height,
        rgba: img.into_raw(),
    })
}

/// Brush names: a catalogue kind (`general`: its three variants), one profile (`long-2`), or a PNG path.
fn resolve_brush(scene: &Scene, layer: usize, name: &str, brushes: &mut Vec<Brush>) -> Result<Vec<u16>> {
    let add = |b: Brush, brushes: &mut Vec<Brush>| {
        if let Some(i) = brushes.iter().position(|o| o.name == b.name) {
            return i as u16;
        }
        brushes.push(b);
        (brushes.len() - 1) as u16
    };
    let kinds = [BrushKind::General, BrushKind::Long, BrushKind::Short];
    if let Some(kind) = kinds.iter().find(|k| k.name() == name) {
        return Ok((1..=3).map(|v| add(Brush::generated(*kind, v), brushes)).collect());
    }
    for kind in kinds {
        for v in 1..=3 {
            if name == format!("{}-{v}", kind.name()) {
                return Ok(vec![add(Brush::generated(kind, v), brushes)]);
            }
        }
    }
    let path = scene.resolve(name);
    let at = [Seg::Key("layer"), Seg::Index(layer), Seg::Key("brush")];
    if !path.exists() {
        return Err(scene.error(
            &at,
            format!("brush `{name}` is neither a catalogue brush (general, long, short, or e.g. long-2) nor a file: {} does not exist", path.display()),
        ));
    }
    let brush = Brush::from_png_file(&path).map_err(|m| scene.error(&at, format!("brush: {m}")))?;
    Ok(vec![add(brush, brushes)])
}

/// The camera a scene asks for, framing the model automatically unless placed explicitly.
pub fn camera_for(scene: &Scene, model: &Model) -> Camera {
    let c = &scene.file.camera;
    let (w, h) = (scene.file.width, scene.file.height);
    match c.position {
        Some(p) => {
            let target = c.target.map(Vec3::from).unwrap_or_else(|| {
                let (lo, hi) = model.surface.bounds();
                0.5 * (lo + hi)
            });
            Camera {
                eye: Vec3::from(p),
                target,
                up: model.up,
                fov_y: c.fov.to_radians(),
                width: w,
                height: h,
            }
        }
        None => Camera::frame(
            &framed_points(&model.surface, &c.frame),
            model.up,
            model.front,
            c.azimuth,
            c.elevation,
            c.fill,
            c.fov,
            w,
            h,
        ),
    }
}

/// Pixels the strokes of a frame may paint in all, estimated as each stroke in the frame's width ×
/// length (at most the image): the default portrait's estimate is 3e7; on two cores its base
/// layer at size 0.3 at 512 × 640 (9e9) took 9.6 s to composite, at size 1 (1e10, every stroke
/// the whole image) 27 s, so this bounds compositing to about 15 s.
const MAX_PAINTED_PIXELS: f64 = 5e9;

/// Refuses a view in which the painting would not show, or would take too long to paint: a
/// camera without a direction, a model wholly outside the frame, strokes under half a pixel wide
/// in every layer (a model spread so far that the framing shrinks its parts to dots), or strokes
/// so large that painting them would run for minutes. Checked before a frame, which cannot fail.
pub fn check_view(scene: &Scene, model: &Model, camera: &Camera) -> Result<()> {
    let at = [Seg::Key("camera")];
    if let Some(problem) = crate::scene::view_problem(camera.eye, camera.target, camera.up) {
        return Err(scene.error(
            &at,
            format!("{problem} (the camera at {} looking at {})", camera.eye, camera.target),
        ));
    }
    // Up to 4096 particles of each layer, evenly spread over its ids.
    let samples = |l: &Layer| {
        let step = l.particles.len().div_ceil(4096).max(1);
        l.particles.iter().step_by(step).map(|p| p.position).collect::<Vec<_>>()
    };
    let in_frame = |p: &Vec3| {
        let (px, depth) = camera.project(*p);
        depth > 0.0 && px.x >= 0.0 && px.y >= 0.0 && px.x < camera.width as f32 && px.y < camera.height as f32
    };
    let mut widest: Option<(f32, &str)> = None;
    let mut any_in_frame = false;
    let pixels = camera.width as f64 * camera.height as f64;
    // Pixels the strokes will paint, and the layer that paints the most.
    let mut painted = 0.0;
    let mut heaviest: Option<(f64, f32, usize)> = None;
    for (i, layer) in model.layers.iter().enumerate() {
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
        let width = layer.spec.size * camera.focal() / depth;
        if widest.is_none_or(|(w, _)| width > w) {
            widest = Some((width, layer.spec.name.as_str()));
        }
        let footprint = (width as f64 * width as f64 * layer.spec.length as f64).min(pixels);
        painted += seen * footprint;
        if heaviest.is_none_or(|(p, _, _)| seen * footprint > p) {
            heaviest = Some((seen * footprint, width, i));
        }
    }
    if let Some((_, width, i)) = heaviest
        && painted > MAX_PAINTED_PIXELS
    {
        return Err(scene.error(
            &[Seg::Key("layer"), Seg::Index(i), Seg::Key("size")],
            format!(
                "the strokes would paint about {painted:.1e} pixels, {:.0} times the image over, beyond the {MAX_PAINTED_PIXELS:.0e} a render may paint (layer `{}` has strokes {width:.0} px wide); use a smaller `size` or fewer strokes",
                painted / pixels,
                model.layers[i].spec.name
            ),
        ));
    }
    if !any_in_frame && model.layers.iter().any(|l| !l.particles.is_empty()) {
        return Err(scene.error(
            &at,
            format!(
                "no part of the model is in view of the camera at {} looking at {}",
                camera.eye, camera.target
            ),
        ));
    }
    if let Some((width, name)) = widest
        && width < 0.5
    {
        let (lo, hi) = model.surface.bounds();
        return Err(scene.error(
            &at,
            format!(
                "the strokes are sub-pixel at this framing: the widest, of layer `{name}`, is {width:.2e} px; the model is {:.3e} units across, far larger than its strokes (parts far apart?): frame the painted parts (`camera.frame`) or bring them together",
                (hi - lo).length()
            ),
        ));
    }
    Ok(())
}

/// The vertices automatic framing fits: those of the named parts, or all.
fn framed_points(surface: &Surface, parts: &[String]) -> Vec<Vec3> {
    if parts.is_empty() {
        return surface.positions.clone();
    }
    let wanted: Vec<u32> = parts
        .iter()
        .filter_map(|n| surface.part_index(n))
        .map(|i| i as u32)
        .collect();
    let mut used = vec![false; surface.positions.len()];
    for (t, tri) in surface.triangles.iter().enumerate() {
        if wanted.contains(&surface.triangle_part[t]) {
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

/// What a frame shows.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Show {
    /// The painting.
    Paint,
    /// The flow field: thin dark streaks traced along it over the smooth lit surface.
    Flow,
}

/// Paints one frame of the model seen by `camera`.
pub fn render_frame(scene: &Scene, model: &Model, camera: &Camera, progress: Progress) -> Frame {
    frame(scene, model, camera, Show::Paint, progress)
}

/// Draws the flow field of the model seen by `camera` (`impasto render --show flow`).
pub fn render_flow(scene: &Scene, model: &Model, camera: &Camera, progress: Progress) -> Frame {
    frame(scene, model, camera, Show::Flow, progress)
}

fn frame(scene: &Scene, model: &Model, camera: &Camera, show: Show, progress: Progress) -> Frame {
    let f = &scene.file;
    let mut stages = Stages::start();
    progress("tracing the view");
    let view = SurfaceView::trace(&model.surface, &model.tracer, camera);
    stages.lap("view");

    progress("shading particles");
    let lighting = Lighting::new(&f.lighting, camera);
    let preset = f.palette.as_deref().and_then(color::palette);
    let grade = preset.map_or(color::Grade::NONE, |(g, _)| g);
    let (lo, hi) = model.surface.bounds();
    let reach = 0.25 * (hi - lo).length();
    let layer_colors: Vec<Vec<Vec3>> = model
        .layers
        .iter()
        .map(|layer| {
            if show == Show::Flow {
                return vec![STREAK_COLOR; layer.particles.len()];
            }
            let lit = match layer.source {
                ColorSource::Base => layer.albedo.clone(),
                _ => light::shade(&layer.particles, &layer.albedo, &lighting, &model.tracer, f.seed, reach),
            };
            lit.iter()
                .zip(&layer.particles)
                .zip(&layer.albedo)
                .map(|((&c, p), &albedo)| {
                    let mut s = p.stream(f.seed, Purpose::StrokeColor);
                    let c = grade.apply(color::jitter(c, layer.spec.color_jitter, &mut s));
                    // How far in shadow: lit luminance against the albedo under full light.
                    let lum = |v: Vec3| v.dot(Vec3::new(0.2126, 0.7152, 0.0722));
                    let shade = 1.0 - (lum(c) / (1.2 * lum(albedo)).max(1e-4)).min(1.0);
                    color::accent(c, shade, layer.spec.accents, &mut s)
                })
                .collect()
        })
        .collect();
    stages.lap("reference");

    progress("placing strokes");
    // The thin underpainting under the figure, a little darker than the strokes that carry the light.
    let under = lit_surface(&view, &lighting, camera, 0.6, 0.15, Vec3::ZERO);
    // A palette preset's background applies unless the scene names its own colours.
    let background: Vec<Vec3> = match preset {
        Some((_, colors)) if f.canvas.background == CanvasSpec::default().background => {
            colors.iter().filter_map(|c| parse_hex(c)).collect()
        }
        _ => f.canvas.background.iter().filter_map(|c| parse_hex(c)).collect(),
    };
    let ground = parse_hex(&f.canvas.ground).unwrap_or(Vec3::splat(0.7));
    // At least 2 px: at 16384 × 16 a 10-unit background would otherwise be 9 million dots.
    let size_px = (f.canvas.background_size * camera.height as f32 / 1024.0).max(2.0);
    let background = if show == Show::Flow { Vec::new() } else { background };
    let mut strokes = compositor::background_strokes(
        &view,
        &background,
        &model.background_brushes,
        size_px,
        f.seed,
        model.layers.len() as u16,
    );
    for (layer, colors) in model.layers.iter().zip(&layer_colors) {
        let flow = &model
            .flows
            .iter()
            .find(|(m, _)| *m == layer.flow)
            .map(|(_, fl)| fl)
            .unwrap_or(&model.flows[0].1);
        let look = match show {
            Show::Paint => LayerLook {
                size: layer.spec.size,
                length: layer.spec.length,
                opacity: layer.spec.opacity,
                thickness: layer.spec.thickness,
                brushes: &layer.brushes,
                flow,
                dryness: layer.spec.dryness,
                min_half_width: 0.0,
            },
            // Thin streaks twice as long as the strokes, with the solid brush.
            Show::Flow => LayerLook {
                size: layer.spec.size * 0.15,
                length: layer.spec.length * 2.0 / 0.15,
                opacity: 0.85,
                thickness: 0.0,
                brushes: &model.solid_brush,
                flow,
                dryness: 0.0,
                min_half_width: 0.6,
            },
        };
        // One streak per four strokes keeps the field readable.
        let thinned: (Vec<Particle>, Vec<Vec3>);
        let (particles, colors): (&[Particle], &[Vec3]) = match show {
            Show::Paint => (&layer.particles, colors),
            Show::Flow => {
                thinned = layer
                    .particles
                    .iter()
                    .zip(colors)
                    .filter(|(p, _)| p.id % 4 == 0)
                    .map(|(p, c)| (*p, *c))
                    .unzip();
                (&thinned.0, &thinned.1)
            }
        };
        let mut layer_strokes = Vec::new();
        view::project(
            particles,
            colors,
            &look,
            &Walk {
                surface: &model.surface,
                adjacency: &model.adjacency,
                tracer: &model.tracer,
            },
            camera,
            &view,
            f.seed,
            &mut layer_strokes,
        );
        strokes.extend(layer_strokes);
    }
    // The background is painted first, then the figure layer by layer.
    let bg_layer = model.layers.len() as u16;
    strokes.sort_by(|a, b| {
        (a.layer != bg_layer)
            .cmp(&(b.layer != bg_layer))
            .then(a.layer.cmp(&b.layer))
            .then(b.depth.total_cmp(&a.depth))
            .then(a.id.cmp(&b.id))
    });
    stages.lap("strokes");

    progress("painting");
    let mut canvas = Canvas::primed(camera.width, camera.height, ground, f.canvas.weave, &view, &under);
    compositor::paint(&strokes, &model.brushes, &mut canvas);
    stages.lap("paint");

    progress("impasto");
    let key = lighting
        .lights
        .first()
        .map(|l| l.direction)
        .unwrap_or(Vec3::new(-0.4, 0.6, 0.7));
    let (r, u, b) = camera.basis();
    let key_cam = Vec3::new(key.dot(r), key.dot(u), key.dot(b).max(0.0) + 0.8).normalize();
    let paint_light = PaintLight {
        direction: key_cam,
        ..Default::default()
    };
    let image = match show {
        Show::Paint => impasto::shade(&canvas, &paint_light),
        Show::Flow => canvas.color.clone(),
    };
    stages.lap("impasto");
    let base = lit_surface(&view, &lighting, camera, 1.0, 0.0, ground);
    let strokes_visible = distinct_strokes(&canvas.stroke_id);
    Frame {
        camera: *camera,
        view,
        canvas,
        paint_light,
        image,
        base,
        strokes_drawn: strokes.len(),
        strokes_visible,
        timings: stages.timings,
    }
}

/// The smooth surface lit by the scene's lights (scaled by `direct`) and its sky and ground
/// bounce, plus a flat `floor`; two-sided, so the inside of a shell seen past its rim is not
/// black; `background` where there is no surface. No shadows: it is a quick, smooth picture.
fn lit_surface(
    view: &SurfaceView,
    lighting: &Lighting,
    camera: &Camera,
    direct: f32,
    floor: f32,
    background: Vec3,
) -> Vec<Vec3> {
    let (_, _, back) = camera.basis();
    view.part
        .iter()
        .zip(&view.normal)
        .zip(&view.albedo)
        .map(|((&part, &n), &albedo)| {
            if part == 0 {
                return background;
            }
            let n = if n.dot(back) < 0.0 { -n } else { n };
            let key: Vec3 = lighting
                .lights
                .iter()
                .map(|l| l.color * n.dot(l.direction).max(0.0))
                .sum();
            let h = 0.5 + 0.5 * n.dot(lighting.up);
            albedo * (key * direct + lighting.sky * h + lighting.ground * (1.0 - h) + Vec3::splat(floor))
        })
        .collect()
}

/// The render's metadata as JSON: size, camera matrices (row-major; `view` world → camera,
/// `projection` camera → clip in the OpenGL convention), objects, seed, stroke counts, timings.
pub fn metadata_json(scene: &Scene, model: &Model, frame: &Frame) -> String {
    use crate::output::{json_matrix, json_string};
    let cam = &frame.camera;
    let (lo, hi) = model.surface.bounds();
    let dist = (cam.eye - 0.5 * (lo + hi)).length();
    let radius = 0.5 * (hi - lo).length();
    let (near, far) = ((dist - radius).max(dist * 1e-3), dist + radius);
    let objects: Vec<String> = model
        .surface
        .objects
        .iter()
        .map(|(name, m)| format!("{{\"name\": {}, \"model\": {}}}", json_string(name), json_matrix(m)))
        .collect();
    let timings: Vec<String> = model
        .timings
        .iter()
        .chain(&frame.timings)
        .map(|(name, d)| format!("{}: {:.6}", json_string(name), d.as_secs_f64()))
        .collect();
    format!(
        "{{\n  \"width\": {},\n  \"height\": {},\n  \"view\": {},\n  \"projection\": {},\n  \"near\": {near},\n  \"far\": {far},\n  \"objects\": [{}],\n  \"seed\": {},\n  \"strokes_drawn\": {},\n  \"strokes_visible\": {},\n  \"timings\": {{{}}}\n}}\n",
        cam.width,
        cam.height,
        json_matrix(&cam.view()),
        json_matrix(&cam.projection(near, far)),
        objects.join(", "),
        scene.file.seed,
        frame.strokes_drawn,
        frame.strokes_visible,
        timings.join(", ")
    )
}

/// Guesses the up axis of meshes that do not say: +Y (glTF's rule and most OBJ exporters') unless
/// the model is clearly tallest along Z.
fn detect_up<'a>(items: impl Iterator<Item = &'a (String, Mat4, MeshData)>) -> Vec3 {
    let points: Vec<Vec3> = items
        .flat_map(|(_, m, d)| d.positions.iter().map(move |p| m.transform_point3(*p)))
        .collect();
    let (lo, hi) = crate::surface::geometry::bounds(&points);
    let e = hi - lo;
    if e.z > 1.25 * e.y && e.z >= e.x {
        Vec3::Z
    } else {
        Vec3::Y
    }
}

/// Scales and centres a mesh so its extent along `up` is `height`, its centre at the origin;
/// `None` when the mesh is flat along `up` (under 1e-9 of its largest extent: zero but for rounding).
fn fit_matrix(items: &[(String, Mat4, MeshData)], up: Vec3, height: f32) -> Option<Mat4> {
    let points: Vec<Vec3> = items
        .iter()
        .flat_map(|(_, m, d)| d.positions.iter().map(move |p| m.transform_point3(*p)))
        .collect();
    let (lo, hi) = crate::surface::geometry::bounds(&points);
    let extent = (hi - lo).dot(up).abs();
    (extent > 1e-9 * (hi - lo).max_element() && extent > 0.0)
        .then(|| Mat4::from_scale(Vec3::splat(height / extent)) * Mat4::from_translation(-0.5 * (lo + hi)))
}
