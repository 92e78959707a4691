//! Writing a frame: the image, the AOVs asked for, and the JSON sidecar with their checksums,
//! replaced together (`output::write_atomic_set`), so the sidecar always describes the image
//! beside it.

use std::ops::RangeInclusive;
use std::path::Path;

use glam::Vec3;

use super::{Frame, Model, SequenceFrame, sidecar_json};
use crate::error::{Error, Result};
use crate::impasto;
use crate::input::checksum_hex;
use crate::output::alias::Output;
use crate::output::{self, BitDepth, Channel, Destination, ExrPart, Format, FramePattern, encode_exr, vec3_channels};
use crate::vocab::{Aov, AovFile};

/// How a frame's files are written.
#[derive(Debug, Clone)]
pub struct FrameOutputs {
    /// Bits per channel of a PNG image.
    pub depth: BitDepth,
    /// The AOVs asked for, in order.
    pub aovs: Vec<Aov>,
    /// Whether the AOVs go into files of their own or into the image's OpenEXR.
    pub aov_file: AovFile,
    /// Whether an OpenEXR image (and its `base` part) is scene-linear, before the grade, rather
    /// than the graded display-linear image a PNG encodes.
    pub linear: bool,
}

impl FrameOutputs {
    /// The AOVs written to files of their own beside the image: none when they are parts of it.
    pub fn separate_aovs(&self) -> &[Aov] {
        match self.aov_file {
            AovFile::Separate => &self.aovs,
            AovFile::Single => &[],
        }
    }
}

/// The file an AOV goes into beside `OUT.png`: `OUT.<suffix>`.
pub fn aov_suffix(aov: Aov) -> &'static str {
    match aov {
        Aov::Depth => "depth.exr",
        Aov::Height => "height.exr",
        Aov::Normal => "normal.exr",
        Aov::Albedo => "albedo.exr",
        Aov::StrokeId => "stroke-id.exr",
        Aov::Base => "base.png",
    }
}

/// The smooth lit surface graded as the image is, or scene-linear when `linear`.
fn base(frame: &Frame, linear: bool) -> Vec<Vec3> {
    let mut base = frame.base.to_vec();
    if !linear {
        impasto::grade(&mut base, &frame.shader);
    }
    base
}

/// An AOV as OpenEXR channels. Albedo is clamped to 0..1, a reflectance: the palette's grade can
/// take paint out of the sRGB gamut (pure red graded warm reached 2.9). `base` is as [`base`].
fn aov_channels<'a>(aov: Aov, frame: &'a Frame, linear: bool) -> Vec<Channel<'a>> {
    const RGB: [&str; 3] = ["R", "G", "B"];
    match aov {
        Aov::Depth => vec![Channel::F32("Z", frame.depth())],
        Aov::Height => vec![Channel::F32("Y", frame.canvas.height_map.clone())],
        Aov::Normal => {
            let scene = impasto::Scene {
                view: frame.view,
                camera: &frame.object_camera,
                lighting: &frame.lighting,
            };
            vec3_channels(&impasto::normals(frame.canvas, &scene, &frame.shader), RGB)
        }
        Aov::Albedo => {
            let albedo: Vec<Vec3> = frame
                .canvas
                .color
                .iter()
                .map(|c| c.clamp(Vec3::ZERO, Vec3::ONE))
                .collect();
            vec3_channels(&albedo, RGB)
        }
        Aov::StrokeId => vec![Channel::U32("id", &frame.canvas.stroke_id)],
        Aov::Base => vec3_channels(&base(frame, linear), RGB),
    }
}

/// An AOV's own file: float (or integer) OpenEXR, the `base` picture a PNG at `depth` bits.
fn encode_aov(aov: Aov, frame: &Frame, depth: BitDepth) -> Vec<u8> {
    let (w, h) = (frame.camera.width, frame.camera.height);
    match aov {
        Aov::Base => output::encode_png(&base(frame, false), w, h, depth),
        _ => encode_exr(w, h, aov_channels(aov, frame, false)),
    }
}

/// Checks a frame's output `out` and the files beside it before any work: the format from the
/// extension, `--depth 16` only for a PNG, `--linear` and `--aov-file single` only for an
/// OpenEXR, and separate AOVs only beside a regular file (beside `/dev/null` they would go into
/// `/dev`). A device or FIFO gets no `OUT.json` either.
pub fn frame_target(out: &Path, outputs: &FrameOutputs) -> Result<Destination> {
    let target = output::destination(out, &[Format::Png, Format::Exr])?;
    if target.format == Format::Exr && outputs.depth == BitDepth::Sixteen {
        return Err(Error::Usage(format!(
            "--depth 16: {} is OpenEXR, which holds the linear image as 32-bit floats; --depth sets the bits of a PNG",
            out.display()
        )));
    }
    if target.format == Format::Png {
        let exr_only = [
            ("--linear", outputs.linear, "the scene-linear image is float"),
            (
                "--aov-file single",
                outputs.aov_file == AovFile::Single,
                "the AOVs go into the image's own file as its parts",
            ),
        ];
        if let Some((flag, _, why)) = exr_only.iter().find(|(_, given, _)| *given) {
            return Err(Error::Usage(format!(
                "{flag}: {} is a PNG, which holds the graded 8- or 16-bit display image; {why}: write -o NAME.exr",
                out.display()
            )));
        }
    }
    let aovs = outputs.separate_aovs();
    if !target.is_file {
        if let Some(first) = aovs.first() {
            return Err(Error::Usage(format!(
                "--aov {}: {} is not a regular file (a device or FIFO), so there is no folder to put OUT.<name>.exr beside it; write the render to a file",
                first.word(),
                out.display()
            )));
        }
        return Ok(target);
    }
    output::check_writable(out)?;
    for file in &frame_files(&target, aovs)[1..] {
        output::check_replaceable(&file.path)?;
    }
    Ok(target)
}

/// Every file a frame written to `target` makes: the image and, beside a regular file, its AOVs
/// and sidecar, each named as an error names it.
pub fn frame_files(target: &Destination, aovs: &[Aov]) -> Vec<Output> {
    let out = &target.path;
    let mut files = vec![Output::new("-o", out)];
    if target.is_file {
        files.extend(aovs.iter().map(|a| {
            Output::new(
                format!("the {} AOV of -o", a.word()),
                output::beside(out, aov_suffix(*a)),
            )
        }));
        files.push(Output::new("the sidecar of -o", output::beside(out, "json")));
    }
    files
}

/// Checks every file a sequence of `frames` may write (each frame, its AOVs and sidecar, and the
/// GIF) before the first is written: each as [`frame_target`] checks one frame, and none the same
/// file as another or as an input read so far.
pub fn sequence_files(
    pattern: &FramePattern,
    frames: RangeInclusive<u32>,
    outputs: &FrameOutputs,
    gif: Option<&Path>,
) -> Result<Vec<Output>> {
    let mut files = Vec::new();
    for number in frames {
        let target = frame_target(&pattern.path(number.into()), outputs)?;
        files.extend(frame_files(&target, outputs.separate_aovs()));
    }
    if let Some(g) = gif {
        output::destination(g, &[Format::Gif])?;
        files.push(Output::new("--gif", g));
    }
    output::alias::refuse_aliases(&files)?;
    Ok(files)
}

/// Writes `frame` to `target` (PNG, or OpenEXR holding its AOVs as parts when `outputs` says so);
/// beside a regular file also the separate AOVs and the sidecar `OUT.json`, which records their
/// checksums and the frame's place in a `sequence`.
pub fn write_frame(
    model: &Model,
    frame: &Frame,
    target: &Destination,
    outputs: &FrameOutputs,
    sequence: Option<&SequenceFrame>,
) -> Result<()> {
    let out: &Path = &target.path;
    let (w, h) = (frame.camera.width, frame.camera.height);
    let image = match target.format {
        Format::Exr => {
            let beauty = if outputs.linear { frame.linear } else { frame.image };
            let mut parts = vec![ExrPart {
                name: "beauty",
                channels: vec3_channels(beauty, ["R", "G", "B"]),
            }];
            if outputs.aov_file == AovFile::Single {
                parts.extend(outputs.aovs.iter().map(|&aov| ExrPart {
                    name: aov.word(),
                    channels: aov_channels(aov, frame, outputs.linear),
                }));
            }
            output::encode_exr_parts(w, h, parts)
        }
        _ => output::encode_png(frame.image, w, h, outputs.depth),
    };
    if !target.is_file {
        return output::write_atomic(out, &image);
    }
    let mut files = vec![(out.to_path_buf(), image)];
    for &aov in outputs.separate_aovs() {
        files.push((
            output::beside(out, aov_suffix(aov)),
            encode_aov(aov, frame, outputs.depth),
        ));
    }
    let checksums: Vec<(String, String)> = files
        .iter()
        .map(|(path, bytes)| {
            let name = path
                .file_name()
                .map_or_else(String::new, |n| n.to_string_lossy().into_owned());
            (name, checksum_hex(bytes))
        })
        .collect();
    let sidecar = sidecar_json(model, frame, &checksums, sequence);
    files.push((output::beside(out, "json"), sidecar.into_bytes()));
    let files: Vec<(&Path, &[u8])> = files.iter().map(|(p, b)| (p.as_path(), b.as_slice())).collect();
    output::write_atomic_set(&files)
}
