//! The sequence driver: a turntable's frames checked, planned against what `--resume` finds on
//! disk, rendered from one prepared model and handed to a [`FrameSink`], then the GIF preview.

use std::ops::RangeInclusive;
use std::path::Path;
use std::time::{Duration, Instant};

use super::{FrameOnDisk, SequenceFrame, SequenceOutput, Turntable, frame_on_disk, frame_range, sequence_digest};
use crate::budget::Budget;
use crate::error::{Error, Result};
use crate::output::{self, Format, FramePattern};
use crate::render::{
    Frame, FrameBuffers, FrameOutputs, FrameSpec, Model, Progress, check_frame, render_frame, resolve_within,
    sequence_files, write_frame,
};
use crate::scene::Scene;
use crate::vocab::{Axis, Show};

/// Where a sequence's frames go once rendered.
pub trait FrameSink {
    /// Takes the frame `info.frame`; an error ends the sequence.
    fn frame(&mut self, model: &Model, info: &SequenceFrame, frame: &Frame) -> Result<()>;
}

/// Frames of a prepared model to render: the motion, the frame numbers (from 1) in order, what is
/// drawn, and the digest each frame's sidecar records.
#[derive(Debug, Clone)]
pub struct Sequence {
    /// The revolution the frames are taken from.
    pub turntable: Turntable,
    /// The frames to render, in order.
    pub frames: Vec<u32>,
    /// What is drawn.
    pub show: Show,
    /// [`sequence_digest`] of what the frames depend on.
    pub digest: String,
}

/// Renders `sequence`'s frames of `model` in order into one set of reused buffers, giving each to
/// `sink`. Every frame's view is checked before the first is rendered, so a view that cannot be
/// painted fails the run before it writes anything. Returns how many frames were rendered.
pub fn run(model: &Model, sequence: &Sequence, sink: &mut dyn FrameSink) -> Result<usize> {
    let base = FrameSpec {
        show: sequence.show,
        ..model.frame_spec()
    };
    let turntable = &sequence.turntable;
    let specs = sequence
        .frames
        .iter()
        .map(|&f| Ok((f, check_frame(model, &turntable.frame_spec(model, &base, f))?)))
        .collect::<Result<Vec<_>>>()?;
    let mut buffers = FrameBuffers::default();
    for (number, spec) in &specs {
        let info = SequenceFrame {
            frame: *number,
            frames: turntable.frames,
            angle: turntable.angle(*number),
            scene_hash: sequence.digest.clone(),
        };
        let frame = render_frame(model, spec, &mut buffers);
        sink.frame(model, &info, &frame)?;
    }
    Ok(specs.len())
}

/// Writes each frame to its file of a pattern, with the AOVs and the sidecar `outputs` asks for.
pub struct FrameFiles<'a> {
    /// Where frame N goes.
    pub pattern: &'a FramePattern,
    /// How each frame's files are written.
    pub outputs: &'a FrameOutputs,
}

impl FrameSink for FrameFiles<'_> {
    fn frame(&mut self, model: &Model, info: &SequenceFrame, frame: &Frame) -> Result<()> {
        let path = self.pattern.path(u64::from(info.frame));
        let target = output::destination(&path, &[Format::Png, Format::Exr])?;
        write_frame(model, frame, &target, self.outputs, Some(info))
    }
}

/// A turntable as asked for: where its frames go, which of them, and how.
#[derive(Debug, Clone, Copy)]
pub struct TurntableRun<'a> {
    /// The frame pattern, `DIR/NAME.####.png`.
    pub pattern: &'a FramePattern,
    /// The pattern as given, for messages.
    pub output: &'a Path,
    /// `--range A..B` or `A`; all frames when absent.
    pub range: Option<&'a str>,
    /// Keep the frames on disk that are current.
    pub resume: bool,
    /// Where the GIF preview of the frames goes.
    pub gif: Option<&'a Path>,
    /// How each frame's files are written.
    pub outputs: &'a FrameOutputs,
    /// What is drawn.
    pub show: Show,
}

/// What a turntable run did, for its summary line.
#[derive(Debug, Clone)]
pub struct TurntableReport {
    /// The frames of the run.
    pub frames: RangeInclusive<u32>,
    /// Frames in the revolution.
    pub revolution: u32,
    /// Frames per second of the GIF and of a video made from the frames.
    pub fps: u32,
    /// Frames rendered.
    pub rendered: usize,
    /// Frames `--resume` kept.
    pub kept: usize,
    /// Frames rendered again because what was on disk of them was stale.
    pub stale: usize,
    /// Wall time of each one-time stage (none when every frame was kept).
    pub timings: Vec<(&'static str, Duration)>,
    /// What reading the inputs found that the user may not expect.
    pub warnings: Vec<String>,
}

/// Renders the turntable of `scene` that `run` asks for. Every path the run may write is checked
/// before the first frame or folder is made; a folder made for the frames is removed again when
/// the run fails before writing into it. `stage` reports the one-time stages, `frame_done` each
/// frame written (frames done, frames to do, the frame's wall time).
pub fn render_turntable(
    scene: &Scene,
    budget: &Budget,
    run: &TurntableRun,
    stage: Progress,
    frame_done: &mut dyn FnMut(usize, usize, Duration),
) -> Result<TurntableReport> {
    let revolution = scene.file.turntable.frames;
    run.pattern.check_fits(revolution, run.output)?;
    let frames = frame_range(run.range, revolution)?;
    let exr = run
        .pattern
        .path(1)
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("exr"));
    if let Some(g) = run.gif.filter(|_| exr) {
        return Err(Error::Usage(format!(
            "--gif {}: the frames {} are OpenEXR, the linear image, which a GIF preview is not made from; render PNG frames (NAME.####.png) for a GIF",
            g.display(),
            run.output.display()
        )));
    }
    // A sequence's folder is made for it (render farms point tasks at a fresh one), and taken
    // away again when the run fails before it writes a frame.
    let made = output::create_folders(&run.pattern.dir)?;
    let result = sequence_files(run.pattern, frames.clone(), run.outputs, run.gif)
        .and_then(|files| turntable_frames(scene, budget, run, frames, &files, stage, frame_done));
    if result.is_err() {
        output::remove_empty_folders(&made);
    }
    result
}

/// [`render_turntable`] once its paths are checked (`files`) and its folder made.
fn turntable_frames(
    scene: &Scene,
    budget: &Budget,
    run: &TurntableRun,
    frames: RangeInclusive<u32>,
    files: &[output::alias::Output],
    stage: Progress,
    frame_done: &mut dyn FnMut(usize, usize, Duration),
) -> Result<TurntableReport> {
    let spec = &scene.file.turntable;
    let resolved = resolve_within(scene, budget, stage)?;
    output::alias::refuse_aliases(files)?;
    let output = SequenceOutput {
        show: run.show,
        files: run.outputs,
    };
    let digest = sequence_digest(scene, resolved.inputs(), &output)?;
    let size = (scene.file.width, scene.file.height);
    let aovs = run.outputs.separate_aovs();
    let found: Vec<(u32, FrameOnDisk)> = frames
        .clone()
        .map(|f| match run.resume {
            true => (f, frame_on_disk(&run.pattern.path(f.into()), f, aovs, &digest, size)),
            false => (f, FrameOnDisk::Missing),
        })
        .collect();
    let count = |state: FrameOnDisk| found.iter().filter(|(_, s)| *s == state).count();
    let (kept, stale) = (count(FrameOnDisk::Current), count(FrameOnDisk::Stale));
    let todo: Vec<u32> = found
        .iter()
        .filter(|(_, s)| *s != FrameOnDisk::Current)
        .map(|(f, _)| *f)
        .collect();
    let mut report = TurntableReport {
        frames: frames.clone(),
        revolution: spec.frames,
        fps: spec.fps,
        rendered: 0,
        kept,
        stale,
        timings: Vec::new(),
        warnings: resolved.inputs().warnings().to_vec(),
    };
    if !todo.is_empty() {
        let model = resolved.build(stage);
        let sequence = Sequence {
            turntable: Turntable {
                frames: spec.frames,
                axis: match spec.axis {
                    Some(Axis::Y) => glam::Vec3::Y,
                    Some(Axis::Z) => glam::Vec3::Z,
                    None => model.geometry.up,
                },
                orbit_camera: spec.camera,
            },
            frames: todo,
            show: run.show,
            digest,
        };
        let mut sink = Timed {
            inner: FrameFiles {
                pattern: run.pattern,
                outputs: run.outputs,
            },
            clock: Instant::now(),
            done: 0,
            total: sequence.frames.len(),
            frame_done,
        };
        report.rendered = self::run(&model, &sequence, &mut sink)?;
        report.timings = model.timings.clone();
    }
    if let Some(gif) = run.gif {
        let paths: Vec<_> = frames.map(|f| run.pattern.path(f.into())).collect();
        output::write_atomic(gif, &output::encode_gif(&paths, spec.fps)?)?;
    }
    Ok(report)
}

/// A sink that reports each frame it passes on, with the wall time since the last.
struct Timed<'a, S> {
    inner: S,
    clock: Instant,
    done: usize,
    total: usize,
    frame_done: &'a mut dyn FnMut(usize, usize, Duration),
}

impl<S: FrameSink> FrameSink for Timed<'_, S> {
    fn frame(&mut self, model: &Model, info: &SequenceFrame, frame: &Frame) -> Result<()> {
        self.inner.frame(model, info, frame)?;
        self.done += 1;
        (self.frame_done)(self.done, self.total, self.clock.elapsed());
        self.clock = Instant::now();
        Ok(())
    }
}
