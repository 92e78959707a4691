#![warn(missing_docs)]
//! impasto: paints 3D heads in the impasto manner of Van Gogh's self-portraits.
//!
//! The modules are the pipeline, each stage taking the previous one's typed output and importing
//! only earlier ones: the foundation (`error`, `srgb`, `rng`, `noise`, `vocab`, `budget`, `input`,
//! `inputs`) → `scene` (the checked scene file) → `surface` (meshes, the built-in head, BVH, walks
//! on the mesh) → `field` (the tangent flow field) → `particles` (stroke particles on the surface) →
//! `camera` (the pinhole camera and its lens) → `color` (OKLab, mixes, flesh presets) → `light`
//! (the rig and the reference shading of each particle) → `paint` (view, strokes, brushes, canvas,
//! compositing) → `impasto` (the pass that lights the paint's relief, and the grade) → `output`
//! (images, AOVs, sidecars, the brush catalogue) → `uvmaps` (the UV workflow as a mode of its own:
//! pattern, displacement and normal maps stamped in texture space) → `resolve` (the scene resolved
//! against its files) → `render` (`prepare` once per sequence, then a frame per camera) →
//! `coherence` and `measure` (frame-to-frame and painting measures).

pub mod aim;
pub mod budget;
pub mod camera;
pub mod coherence;
pub mod color;
pub mod error;
pub mod field;
pub mod impasto;
pub mod input;
pub mod light;
pub mod measure;
pub mod noise;
pub mod output;
pub mod paint;
pub mod particles;
pub mod render;
pub mod resolve;
pub mod rng;
pub mod scene;
pub mod srgb;
pub mod surface;
pub mod uvmaps;
pub mod vocab;

pub use error::{Error, Result};
pub use render::{Frame, FrameBuffers, FrameSpec, Model, check_frame, prepare, prepare_within, render_frame};
pub use scene::Scene;
