//! The UV workflow the project grows out of, as a mode of its own: brushstroke pattern maps
//! stamped in UV space from colour, flow and mask maps, their displacement and normal maps, and
//! flow maps baked from the surface flow field for a mesh's UVs, and the surface painting
//! composited in a mesh's texture space.
//!
//! `layers` checks what the user gives into typed data once; `stamp` makes the pattern from it
//! and cannot fail; `displace` turns a pattern into relief maps; `bake` rasterises a mesh's flow
//! field into its UV charts as a flow map; `texels` composites surface strokes per texel from
//! their 3D geometry, for `impasto bake`.

pub mod bake;
pub mod displace;
pub mod layers;
pub mod maps;
pub mod request;
pub mod stamp;
pub mod texels;

pub use displace::{Displacement, Levels};
pub use layers::{Given, LayerInput, MapValue, PatternInput, ReliefSpec};
pub use stamp::{Pattern, PatternSpec, generate, stroke_indices};
