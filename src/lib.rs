#![warn(missing_docs)]
//! impasto: paints 3D heads in the impasto manner of Van Gogh's self-portraits.
//!
//! The modules are the pipeline, each stage taking the previous one's typed output. A module
//! uses only the modules of earlier lines below, never one of its own line or a later one;
//! `tests/layering.rs` holds every `crate::` path outside the tests to this order.
//!
//! stages:
//! 1. `error`, `srgb`, `rng`
//! 2. `noise`, `vocab`, `aim`, `budget`
//! 3. `input`
//! 4. `scene`
//! 5. `surface`
//! 6. `field`
//! 7. `particles`
//! 8. `camera`, `color`
//! 9. `light`
//! 10. `paint`
//! 11. `impasto`
//! 12. `output`
//! 13. `uvmaps`
//! 14. `resolve`
//! 15. `render`
//! 16. `coherence`, `measure`
//!
//! <!-- end of stages -->
//!
//! The foundation (lines 1–3): errors, colour encoding, the random streams, noise, the words of
//! the scene and the command line, the camera's view check, the budgets and the checked reader of
//! every input file. Then `scene` (the checked scene file) → `surface` (meshes, the built-in
//! head, BVH, walks on the mesh) → `field` (the tangent flow field) → `particles` (stroke
//! particles on the surface) → `camera` (the pinhole camera and its lens) and `color` (OKLab,
//! mixes, flesh presets) → `light` (the rig and the reference shading of each particle) →
//! `paint` (view, strokes, brushes, canvas, compositing) → `impasto` (the pass that lights the
//! paint's relief, and the grade) → `output` (images, AOVs, sidecars, the brush catalogue) →
//! `uvmaps` (the UV workflow as a mode of its own: pattern, displacement and normal maps stamped
//! in texture space) → `resolve` (the scene resolved against its files) → `render` (`prepare`
//! once per sequence, then a frame per camera; stills, sequences, bakes) → `coherence` and
//! `measure` (frame-to-frame and painting measures). The `impasto` binary (`main.rs`, `cli/`)
//! uses the library from outside, as any user does.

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
pub use render::{
    CheckedFrame, Frame, FrameBuffers, FrameSpec, Model, check_frame, prepare, prepare_within, render_frame,
};
pub use scene::Scene;
