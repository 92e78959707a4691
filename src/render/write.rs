//! Writing a frame: the image, the AOVs asked for, and the JSON sidecar with their checksums,
//! replaced together (`output::write_atomic_set`), so the sidecar always describes the image
//! beside it.

use std::path::Path;

use super::{Frame, Model, SequenceFrame, sidecar_json};
use crate::error::Result;
use crate::inputs::checksum_hex;
use crate::output::{self, BitDepth, Channel, Destination, Format, encode_exr, vec3_channels};
use crate::shade::impasto;
use crate::vocab::Aov;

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

/// An AOV's file contents.
fn encode_aov(aov: Aov, frame: &Frame, depth: BitDepth) -> Vec<u8> {
    let (w, h) = (frame.camera.width, frame.camera.height);
    match aov {
        Aov::Depth => encode_exr(w, h, vec![Channel::F32("Z", frame.depth())]),
        Aov::Height => encode_exr(w, h, vec![Channel::F32("Y", frame.canvas.height_map.clone())]),
        Aov::Normal => {
            let scene = impasto::Scene {
                view: frame.view,
                camera: &frame.object_camera,
                lighting: &frame.lighting,
            };
            let normals = impasto::normals(frame.canvas, &scene, &frame.shader);
            encode_exr(w, h, vec3_channels(&normals, ["R", "G", "B"]))
        }
        Aov::Albedo => encode_exr(w, h, vec3_channels(&frame.canvas.color, ["R", "G", "B"])),
        Aov::StrokeId => encode_exr(w, h, vec![Channel::U32("id", &frame.canvas.stroke_id)]),
        Aov::Base => {
            let mut base = frame.base.to_vec();
            impasto::grade(&mut base, &frame.shader);
            output::encode_png(&base, w, h, depth)
        }
    }
}

/// Writes `frame` to `target` (PNG at `depth` bits, or linear OpenEXR); beside a regular file
/// also the `aovs` and the sidecar `OUT.json`, which records their checksums and the frame's
/// place in a `sequence`.
pub fn write_frame(
    model: &Model,
    frame: &Frame,
    target: &Destination,
    depth: BitDepth,
    aovs: &[Aov],
    sequence: Option<&SequenceFrame>,
) -> Result<()> {
    let out: &Path = &target.path;
    let (w, h) = (frame.camera.width, frame.camera.height);
    let image = match target.format {
        Format::Exr => encode_exr(w, h, vec3_channels(frame.image, ["R", "G", "B"])),
        _ => output::encode_png(frame.image, w, h, depth),
    };
    if !target.is_file {
        return output::write_atomic(out, &image);
    }
    let mut files = vec![(out.to_path_buf(), image)];
    for &aov in aovs {
        files.push((output::beside(out, aov_suffix(aov)), encode_aov(aov, frame, depth)));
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
