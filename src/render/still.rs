//! One still: the scene prepared, its view checked, the frame rendered and written with its AOVs
//! and sidecar; what the summary line reports comes back as a [`StillReport`].

use std::time::Duration;

use super::{
    FrameBuffers, FrameOutputs, FrameSpec, Progress, check_frame, frame_files, render_frame, resolve_within,
    write_frame,
};
use crate::budget::Budget;
use crate::error::Result;
use crate::output::{Destination, alias};
use crate::scene::Scene;
use crate::vocab::Show;

/// What a still render made, for its summary line.
#[derive(Debug, Clone)]
pub struct StillReport {
    /// The image's size in pixels.
    pub size: (u32, u32),
    /// Strokes painted, the backdrop's included.
    pub strokes_drawn: usize,
    /// Distinct strokes visible in the image.
    pub strokes_visible: usize,
    /// Triangles of the model.
    pub triangles: usize,
    /// Triangles the loaders dropped: degenerate ones, then duplicates.
    pub dropped: (usize, usize),
    /// Wall time of each stage, the one-time ones first.
    pub timings: Vec<(&'static str, Duration)>,
    /// What reading the inputs found that the user may not expect.
    pub warnings: Vec<String>,
}

/// Renders `scene` as a still showing `show` to `target` (checked by
/// [`frame_target`](super::frame_target)) with the files `outputs` asks for. No output may
/// replace an input the model is made from: that is checked once the
/// inputs are read, before the one-time work.
pub fn render_still(
    scene: &Scene,
    budget: &Budget,
    target: &Destination,
    outputs: &FrameOutputs,
    show: Show,
    progress: Progress,
) -> Result<StillReport> {
    let resolved = resolve_within(scene, budget, progress)?;
    // Every input is read now, before the one-time work: no output may replace one.
    alias::refuse_aliases(&frame_files(target, outputs.separate_aovs()))?;
    let model = resolved.build(progress);
    let spec = FrameSpec {
        show,
        ..model.frame_spec()
    };
    let checked = check_frame(&model, &spec)?;
    progress("painting");
    let mut buffers = FrameBuffers::default();
    let frame = render_frame(&model, &checked, &mut buffers);
    progress("writing");
    write_frame(&model, &frame, target, outputs, None)?;
    let surface = &model.geometry.surface;
    Ok(StillReport {
        size: (spec.camera.width, spec.camera.height),
        strokes_drawn: frame.strokes_drawn,
        strokes_visible: frame.strokes_visible,
        triangles: surface.triangles.len(),
        dropped: (surface.dropped_triangles, surface.duplicate_triangles),
        timings: model.timings.iter().chain(&frame.timings).copied().collect(),
        warnings: model.inputs.warnings().to_vec(),
    })
}
