//! The JSON sidecar written beside every render (`OUT.json`): what a compositor or a coherence
//! tool needs to line the image up with the 3D scene, and what `--resume` needs to trust the
//! files beside it. It holds nothing that changes from run to run (no timings: those are in the
//! summary line), so the same render writes the same bytes.

use std::collections::BTreeMap;

use glam::Mat4;
use serde::Serialize;

use super::{Frame, Model, SequenceFrame};

/// The sidecar's fields, in the order they are written.
#[derive(Serialize)]
struct Sidecar<'a> {
    width: u32,
    height: u32,
    /// World → camera, row-major.
    view: [f32; 16],
    /// Camera → clip, OpenGL convention, row-major.
    projection: [f32; 16],
    near: f32,
    far: f32,
    objects: Vec<Object<'a>>,
    seed: u64,
    strokes_drawn: usize,
    strokes_visible: usize,
    /// The checksum (`input::checksum_hex`) of each file written with it, by file name: the
    /// image and its AOVs.
    files: BTreeMap<&'a str, &'a str>,
    /// The frame's place in a turntable, for `--resume` and coherence tools.
    #[serde(skip_serializing_if = "Option::is_none")]
    sequence: Option<&'a SequenceFrame>,
}

/// One object of the model: its name and object → world matrix (row-major) in this frame.
#[derive(Serialize)]
struct Object<'a> {
    name: &'a str,
    model: [f32; 16],
}

/// A matrix as 16 numbers, row by row.
fn row_major(m: &Mat4) -> [f32; 16] {
    m.transpose().to_cols_array()
}

/// The frame's metadata as one line of JSON: size, camera matrices (`view` world → camera,
/// `projection` camera → clip with the near and far planes bounding the model), objects, seed,
/// stroke counts, the checksum of each of the frame's `files` (file name, checksum), and its
/// place in a sequence.
pub fn sidecar_json(
    model: &Model,
    frame: &Frame,
    files: &[(String, String)],
    sequence: Option<&SequenceFrame>,
) -> String {
    let cam = &frame.camera;
    let (lo, hi) = model.geometry.bounds;
    let centre = frame.object.transform_point3(0.5 * (lo + hi));
    let scale = super::uniform_scale(&frame.object);
    let dist = (cam.eye - centre).length();
    let radius = 0.5 * (hi - lo).length() * scale;
    let (near, far) = ((dist - radius).max(dist * 1e-3), dist + radius);
    let sidecar = Sidecar {
        width: cam.width,
        height: cam.height,
        view: row_major(&cam.view()),
        projection: row_major(&cam.projection(near, far)),
        near,
        far,
        objects: model
            .geometry
            .surface
            .objects
            .iter()
            .map(|(name, m)| Object {
                name,
                model: row_major(&(frame.object * *m)),
            })
            .collect(),
        seed: model.seed,
        strokes_drawn: frame.strokes_drawn,
        strokes_visible: frame.strokes_visible,
        files: files.iter().map(|(name, sum)| (name.as_str(), sum.as_str())).collect(),
        sequence,
    };
    let mut text = serde_json::to_string(&sidecar).expect("the sidecar is plain data");
    text.push('\n');
    text
}
