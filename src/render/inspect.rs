//! The one-time stages on their own, for inspecting what a render will paint: the particles of a
//! scene's layers (`impasto particles`) and the flow field its strokes follow (`impasto flow`),
//! through the same resolve and seeding steps as `prepare`.

use std::path::Path;

use super::{layer_flows, painted_field};
use crate::budget::Budget;
use crate::error::Result;
use crate::field::flow::{self, FlowField, Topology};
use crate::particles::seed::{self, Count, Particle, Placement, SeedStats};
use crate::resolve;
use crate::scene::Scene;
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
