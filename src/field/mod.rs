//! The tangent flow field on the surface: a smooth line field per vertex that strokes follow,
//! from curvature or a fixed direction, steered by guides.

pub mod flow;
