#![warn(missing_docs)]
//! impasto: paints 3D heads in the impasto manner of Van Gogh's self-portraits.
//!
//! The folders are the pipeline, each stage taking the previous one's typed output:
//! `scene` (the checked scene file) → `surface` (meshes, the built-in head, BVH, walks on the
//! mesh) → `field` (the tangent flow field) → `particles` (stroke particles on the surface) →
//! `shade` (reference colour, light, the impasto pass) and `paint` (camera, view, strokes,
//! compositing) → `output` (images, AOVs, sidecars). `render` wires them: `prepare` once per
//! sequence, then a frame per camera. `uvmaps` is the UV workflow as a mode of its own: pattern,
//! displacement and normal maps stamped in texture space.

pub mod aim;
pub mod budget;
pub mod coherence;
pub mod error;
pub mod field;
pub mod input;
pub mod inputs;
pub mod measure;
pub mod noise;
pub mod output;
pub mod paint;
pub mod particles;
pub mod render;
pub mod resolve;
pub mod rng;
pub mod scene;
pub mod shade;
pub mod srgb;
pub mod surface;
pub mod uvmaps;
pub mod vocab;

pub use error::{Error, Result};
pub use render::{Frame, FrameBuffers, FrameSpec, Model, check_frame, prepare, prepare_within, render_frame};
pub use scene::Scene;
