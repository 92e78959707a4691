//! The one-time stages on their own, for inspecting what a render will paint: the particles of a
//! scene's layers (`impasto particles`) and the flow field its strokes follow (`impasto flow`),
//! through the same resolve and seeding steps as `prepare`.

use std::path::Path;

use super::{layer_flows, painted_field};
use crate::budget::Budget;
use crate::error::{Error, Result};
use crate::field::flow::{self, FlowField, Topology};
use crate::output::{self, Format, alias};
use crate::particles::seed::{self, Count, Particle, Placement, SeedStats};
use crate::resolve;
use crate::scene::{Input, Overrides, Scene};
use crate::surface::geometry::Surface;
use crate::surface::load;
use crate::surface::walk::Adjacency;
use crate::vocab::FlowMode;

/// A seeded layer: its name, particles and spacing statistics.
pub struct SeededLayer {
    /// The layer's name (`mesh` for a bare mesh's one layer).
    pub name: String,
    /// Its particles, in id order.
    pub particles: Vec<Particle>,
    /// How evenly they are spread.
    pub stats: SeedStats,
}

/// Seeds a scene's layers (only `only`, if given), each with `count` instead of its own if given
/// (with the flag that set it, for budget errors), within `budget`.
pub fn seed_scene(
    scene: &Scene,
    only: Option<&str>,
    count: Option<(Count, &str)>,
    budget: &Budget,
) -> Result<Vec<SeededLayer>> {
    let mut spec = resolve::resolve(scene)?;
    spec.layers.retain(|l| only.is_none_or(|n| n == l.name));
    if let Some((c, flag)) = count {
        for l in &mut spec.layers {
            l.placement.count = c;
            l.count_source = format!("{flag} for layer `{}`", l.name);
        }
    }
    let source = spec.layers.first().map_or(String::new(), |l| l.count_source.clone());
    let plans = spec.plan(budget, 0, &source)?;
    let seeded = spec.seed(plans);
    Ok(spec
        .layers
        .iter()
        .zip(seeded)
        .map(|(l, particles)| SeededLayer {
            name: l.name.clone(),
            stats: seed::stats(&spec.surface, &l.placement.parts, &particles),
            particles,
        })
        .collect())
}

/// Seeds one layer over the whole of a bare mesh, in its own units, within `budget`; `source`
/// names where `count` was set.
pub fn seed_mesh(path: &Path, count: Count, source: &str, seed_value: u64, budget: &Budget) -> Result<SeededLayer> {
    let surface = Surface::assemble(load::load_mesh_file(path)?);
    let place = Placement::uniform(0, Vec::new(), count);
    let adjacency = Adjacency::new(&surface);
    let source = format!("{}: {source}", path.display());
    let layers = [(source.clone(), &place)];
    let plan = resolve::plan_seeding(&surface, None, seed_value, &layers, budget, 0, &source)?.remove(0);
    let particles = seed::seed_planned(&surface, &adjacency, None, seed_value, &place, plan);
    Ok(SeededLayer {
        name: "mesh".into(),
        stats: seed::stats(&surface, &[], &particles),
        particles,
    })
}

/// A scene's model and the field its strokes follow: with `mode`, that principal direction
/// steered by the scene's guides; without, each vertex takes the field of the layer that paints
/// its part, exactly as a render does.
pub fn scene_flow(scene: &Scene, mode: Option<FlowMode>) -> Result<(Surface, FlowField)> {
    let spec = resolve::resolve(scene)?;
    let field = match mode {
        Some(mode) => flow::compute_guided(&spec.topology, mode, &spec.guides),
        None => painted_field(&spec, &layer_flows(&spec)),
    };
    Ok((spec.surface, field))
}

/// A bare mesh, in its own units, and its unguided field along `mode`.
pub fn mesh_flow(path: &Path, mode: FlowMode) -> Result<(Surface, FlowField)> {
    let surface = Surface::assemble(load::load_mesh_file(path)?);
    let field = flow::compute(&Topology::new(&surface), mode);
    Ok((surface, field))
}

/// What `impasto particles` seeds: a scene's layers (or the one named), or one layer over a bare
/// mesh, each with the count given instead of its own.
#[derive(Debug, Clone, Copy, Default)]
pub struct ParticlesRequest<'a> {
    /// Only this layer of a scene.
    pub layer: Option<&'a str>,
    /// Number of particles (`--amount`); for a bare mesh 100,000 when neither this nor `spacing`.
    pub amount: Option<u32>,
    /// Distance between particles, world units (`--spacing`).
    pub spacing: Option<f32>,
    /// Random seed (a scene's own when absent, else 0).
    pub seed: Option<u64>,
    /// The scene keys overridden (`--set KEY=VALUE`).
    pub sets: &'a [String],
}

/// Particles seeded on a bare mesh when no count is given.
const MESH_PARTICLES: u32 = 100_000;

/// `impasto particles`: the layers of the scene or mesh `input` seeded as `request` says, within
/// `budget`, and written to `out` as a PLY point cloud. Returns the layers, for their statistics.
pub fn write_particles(
    input: &Path,
    out: &Path,
    request: &ParticlesRequest,
    budget: &Budget,
) -> Result<Vec<SeededLayer>> {
    output::destination(out, &[Format::Ply])?;
    let count = match (request.amount, request.spacing) {
        (_, Some(d)) if !d.is_finite() || d <= 0.0 => {
            return Err(Error::Usage(format!(
                "--spacing {d}: expected a positive distance in world units"
            )));
        }
        (Some(0), _) => return Err(Error::Usage("--amount 0: expected at least 1 particle".into())),
        (Some(n), _) => Some((Count::Amount(n), "--amount")),
        (None, Some(d)) => Some((Count::Spacing(d), "--spacing")),
        (None, None) => None,
    };
    let layers = if Input::of(input)? == Input::Mesh {
        no_sets_on_mesh(input, request.sets)?;
        if let Some(name) = request.layer {
            return Err(Error::Usage(format!(
                "--layer {name}: {} is a bare mesh, which has one layer over everything and no names; --layer takes a scene file (.toml)",
                input.display()
            )));
        }
        let (count, source) = count.unwrap_or((Count::Amount(MESH_PARTICLES), "the default amount"));
        vec![seed_mesh(input, count, source, request.seed.unwrap_or(0), budget)?]
    } else {
        let overrides = Overrides {
            seed: request.seed,
            ..Overrides::sets(request.sets)
        };
        let scene = Scene::load_with(input, &overrides)?;
        if let Some(name) = request.layer
            && !scene.file.layers.iter().any(|l| l.name == name)
        {
            let names: Vec<&str> = scene.file.layers.iter().map(|l| l.name.as_str()).collect();
            return Err(Error::Usage(format!(
                "--layer {name}: no such layer (layers: {})",
                names.join(", ")
            )));
        }
        seed_scene(&scene, request.layer, count, budget)?
    };
    let all: Vec<Particle> = layers.iter().flat_map(|l| l.particles.iter().copied()).collect();
    alias::refuse_aliases(&[alias::Output::new("-o", out)])?;
    output::write_atomic(out, &output::encode_ply(&all))?;
    Ok(layers)
}

/// The field `impasto flow` and `impasto flowmap` compute.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FieldChoice {
    /// Each vertex takes the field of the layer that paints its part, as a render does (a
    /// scene's default; a bare mesh has no layers).
    Layers,
    /// One principal direction everywhere (steered by a scene's guides).
    Principal(FlowMode),
}

/// `--set` overrides scene keys; a bare mesh has none, so saying it is a mistake worth reporting.
fn no_sets_on_mesh(input: &Path, sets: &[String]) -> Result<()> {
    match sets.first() {
        Some(set) => Err(Error::Usage(format!(
            "--set {set}: {} is a bare mesh, which has no scene keys to override; --set takes a scene file (.toml)",
            input.display()
        ))),
        None => Ok(()),
    }
}

/// The model of a mesh or scene and the field `choice` asks for (by default a scene's layers'
/// fields, a bare mesh's curvature-min), with the scene keys `sets` overridden.
pub fn flow_field(input: &Path, choice: Option<FieldChoice>, sets: &[String]) -> Result<(Surface, FlowField)> {
    if Input::of(input)? == Input::Mesh {
        let mode = match choice {
            Some(FieldChoice::Layers) => {
                return Err(Error::Usage(format!(
                    "--mode scene takes a scene file (.toml), whose layers and guides it follows; {} is a bare mesh, which renders with curvature-min and no guides: use --mode curvature-min or curvature-max",
                    input.display()
                )));
            }
            Some(FieldChoice::Principal(mode)) => mode,
            None => FlowMode::CurvatureMin,
        };
        no_sets_on_mesh(input, sets)?;
        mesh_flow(input, mode)
    } else {
        let mode = match choice {
            Some(FieldChoice::Principal(mode)) => Some(mode),
            Some(FieldChoice::Layers) | None => None,
        };
        scene_flow(&Scene::load(input, sets)?, mode)
    }
}

/// `impasto flow`: the flow field of a mesh or scene written to `out` as a PLY mesh with a
/// tangent and a confidence per vertex. Returns the vertices written.
pub fn write_flow(input: &Path, out: &Path, choice: Option<FieldChoice>, sets: &[String]) -> Result<usize> {
    output::destination(out, &[Format::Ply])?;
    let (surface, field) = flow_field(input, choice, sets)?;
    alias::refuse_aliases(&[alias::Output::new("-o", out)])?;
    output::write_atomic(out, &output::encode_flow_ply(&surface, &field))?;
    Ok(surface.positions.len())
}

/// Bytes a texel `impasto flowmap` holds at its peak: its direction and the copy each padding
/// ring makes (12 each), the RGB map and its PNG (3 each).
const FLOWMAP_BYTES_PER_TEXEL: f64 = 30.0;

/// Sides of a flow map `impasto flowmap` accepts, texels.
pub const FLOWMAP_SIDES: std::ops::RangeInclusive<u32> = 1..=16384;

/// `impasto flowmap`: the flow field of a mesh or scene with UVs baked into its charts, `size`
/// texels with `padding` round each chart, and written to `out` as an RGB PNG.
pub fn write_flowmap(
    input: &Path,
    out: &Path,
    (width, height): (u32, u32),
    padding: u32,
    choice: Option<FieldChoice>,
    sets: &[String],
) -> Result<()> {
    output::destination(out, &[Format::Png])?;
    if !FLOWMAP_SIDES.contains(&width) || !FLOWMAP_SIDES.contains(&height) {
        return Err(Error::Usage(format!(
            "--size {width}x{height}: expected WxH, each {} to {} texels",
            FLOWMAP_SIDES.start(),
            FLOWMAP_SIDES.end()
        )));
    }
    if padding > super::bake::MAX_PADDING {
        return Err(Error::Usage(format!(
            "--padding {padding}: expected 0 to {} texels",
            super::bake::MAX_PADDING
        )));
    }
    let texels = width as f64 * height as f64;
    crate::budget::check_memory(texels * FLOWMAP_BYTES_PER_TEXEL).map_err(|why| {
        Error::Budget(format!(
            "--size {width}x{height}: a {width}×{height} flow map {why}; use a smaller --size"
        ))
    })?;
    let (surface, field) = flow_field(input, choice, sets)?;
    super::bake::check_uvs(&surface, input, "its flow")?;
    alias::refuse_aliases(&[alias::Output::new("-o", out)])?;
    let baked = crate::uvmaps::bake::bake_flow(&surface, &field, width, height, padding);
    output::write_atomic(out, &output::encode_rgb_png(&baked.rgb, width, height))
}
