//! The pipeline wired: `prepare` turns a scene into a `Model` once per sequence (resolve, BVH,
//! flow fields, particles, their unlit colours); then each frame is
//! `render_frame(&Model, &CheckedFrame, &mut FrameBuffers)`, which cannot fail and reuses the
//! caller's buffers. A particle's stroke path on the surface and its occlusion are the model's
//! too, traced once, the first time a frame shows the particle: one view of the default portrait
//! traces the paths of 29.6k of its 65.9k paint particles (those facing the camera within
//! reach of the frame), under half of what tracing them all in `prepare` would. `check_frame`
//! refuses, before a frame, a view that would not show the painting or would take too long to
//! paint. `bake` composites the paint layers' strokes in the model's texture space instead and
//! writes them as a glTF.

pub mod bake;
mod check;
mod frame;
pub mod inspect;
mod model;
mod prepare;
pub mod sequence;
mod sidecar;
mod still;
mod write;

pub use check::{CheckedFrame, check_frame};
pub use frame::{Frame, FrameBuffers, FrameSpec, Lights, render_frame};
pub use model::{Geometry, Layer, Look, Model, Paint};
pub(crate) use model::{STREAK_WIDTH, occlusion_reach, uniform_scale};
pub(crate) use prepare::Stages;
pub use prepare::{Progress, Resolved, layer_flows, painted_field, prepare, prepare_within, resolve_within};
pub use sequence::{
    FrameOnDisk, SequenceFrame, SequenceOutput, Turntable, frame_on_disk, frame_range, sequence_digest,
};
pub use sidecar::sidecar_json;
pub use still::{StillReport, render_still};
pub use write::{FrameOutputs, aov_suffix, frame_files, frame_target, sequence_files, write_frame};
