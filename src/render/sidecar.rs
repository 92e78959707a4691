//! The JSON sidecar written beside every render (`OUT.json`): what a compositor or a coherence
//! tool needs to line the image up with the 3D scene.

use std::time::Duration;

use glam::Mat4;
use serde::Serialize;
use serde::ser::{SerializeMap, Serializer};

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
    timings: Timings<'a>,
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

/// Stage wall times in seconds, as a JSON object in stage order.
struct Timings<'a>(Vec<&'a (&'static str, Duration)>);

impl Serialize for Timings<'_> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut map = s.serialize_map(Some(self.0.len()))?;
        for (name, d) in &self.0 {
            map.serialize_entry(name, &d.as_secs_f64())?;
        }
        map.end()
    }
}

/// A matrix as 16 numbers, row by row.
fn row_major(m: &Mat4) -> [f32; 16] {
    m.transpose().to_cols_array()
}

/// The frame's metadata as one line of JSON: size, camera matrices (`view` world → camera,
/// `projection` camera → clip with the near and far planes bounding the model), objects, seed,
/// stroke counts, the one-time and per-frame stage timings, and its place in a sequence.
pub fn sidecar_json(model: &Model, frame: &Frame, sequence: Option<&SequenceFrame>) -> String {
    let cam = &frame.camera;
    let (lo, hi) = model.bounds;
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
        timings: Timings(model.timings.iter().chain(&frame.timings).collect()),
        sequence,
    };
    let mut text = serde_json::to_string(&sidecar).expect("the sidecar is plain data");
    text.push('\n');
    text
}
