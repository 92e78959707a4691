//! Stroke particles: blue-noise points seeded once on the surface, by area, with stable ids.
//!
//! In: the `Surface` with its `Adjacency` (and per-vertex mean curvature where a layer masks by
//! curvature), the scene seed, and one `Placement` per layer (its parts, count or spacing, density
//! regions and masks). Out: each layer's `Particle`s (position, normal, triangle and barycentrics,
//! part, size, and an id unique across layers that keys the particle's random streams), the same
//! whatever the thread count; and their spacing statistics.
//!
//! The stages, in the order a layer goes through them: `seed` spreads candidates by area and
//! drives the rest; `grid` sorts points into columns for range and nearest-neighbour queries;
//! `pairs` lists every pair within interaction range, once; `eliminate` keeps a Poisson-disk
//! subset by Yuksel's weighted sample elimination; `relax` pushes the closest pairs apart along
//! the surface; `spacing` measures the result; `stripes` thins a layer along its flow field, so its
//! strokes lie side by side.

mod eliminate;
#[cfg(test)]
mod fixtures;
mod grid;
mod pairs;
mod relax;
pub mod seed;
mod spacing;
pub mod stripes;

pub use eliminate::eliminate;
pub use relax::{OnSurface, relax};
pub use spacing::{mean_nearest_neighbour, relative_radius};
