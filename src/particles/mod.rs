//! Stroke particles seeded on the surface independently of UVs: a Poisson-disk sample of each
//! layer's parts, with density fields and masks; each particle keeps its position, normal and
//! random stream for every frame.

pub mod poisson;
pub mod seed;
