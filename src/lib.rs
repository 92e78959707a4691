//! impasto: paints 3D heads in the impasto manner of Van Gogh's self-portraits.
//!
//! The file list is the pipeline: `scene` → `load`/`geometry` → `trace` → `flow` → `seed` →
//! `light` → `view` → `paint` → `impasto` → `output`, orchestrated by `render`.

pub mod brush;
pub mod budget;
pub mod camera;
pub mod color;
pub mod error;
pub mod flow;
pub mod geometry;
pub mod head;
pub mod impasto;
/// The compositor's lanes; crate-private because the AVX2 build is sound only behind detection.
mod lanes;
pub mod light;
pub mod load;
pub mod output;
pub mod paint;
pub mod poisson;
pub mod render;
pub mod rng;
pub mod scene;
pub mod sdf;
pub mod seed;
pub mod stroke;
pub mod trace;
pub mod view;
pub mod walk;

pub use error::{Error, Result};
pub use render::{Frame, Model, camera_for, check_view, prepare, prepare_within, render_frame};
pub use scene::Scene;
