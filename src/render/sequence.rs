//! Turntable sequences: which frame shows what (a full revolution of the model or of the camera),
//! which frames a task renders (`--range A..B`),
//! and the hash in each sidecar that lets `--resume` trust a frame already on disk. A frame
//! depends on nothing but the model and its number, so any range rendered alone gives the same
//! bytes as the same frames of a whole run.

use std::ops::RangeInclusive;
use std::path::Path;

use glam::{Mat4, Quat, Vec3};

use super::{FrameSpec, Lights, Model};
use crate::error::{Error, Result};
use crate::paint::camera::Camera;
use crate::rng::hash;
use crate::scene::Scene;
use crate::vocab::Show;

/// A revolution: `frames` frames, frame 1 the scene's own view, each turned 360° / `frames` on
/// from the last about `axis` through the model's centre.
#[derive(Debug, Clone, Copy)]
pub struct Turntable {
    /// Frames in the revolution.
    pub frames: u32,
    /// The unit world axis turned about.
    pub axis: Vec3,
    /// Orbit the camera round the still model and its still lights, instead of turning the model
    /// in front of the camera and its lights.
    pub orbit_camera: bool,
}

impl Turntable {
    /// Degrees turned at frame `frame` (1-based).
    pub fn angle(&self, frame: u32) -> f32 {
        360.0 * (frame - 1) as f32 / self.frames as f32
    }

    /// What frame `frame` (1-based) shows: `base` with the model or the camera turned.
    pub fn frame_spec(&self, model: &Model, base: &FrameSpec, frame: u32) -> FrameSpec {
        let (lo, hi) = model.bounds;
        let centre = base.object.transform_point3(0.5 * (lo + hi));
        let turn = Quat::from_axis_angle(self.axis, self.angle(frame).to_radians());
        if self.orbit_camera {
            let about = |p: Vec3| centre + turn * (p - centre);
            FrameSpec {
                camera: Camera {
                    eye: about(base.camera.eye),
                    target: about(base.camera.target),
                    ..base.camera
                },
                lights: Lights::Around(base.camera),
                ..*base
            }
        } else {
            FrameSpec {
                object: Mat4::from_translation(centre)
                    * Mat4::from_quat(turn)
                    * Mat4::from_translation(-centre)
                    * base.object,
                lights: Lights::WithCamera,
                ..*base
            }
        }
    }
}

/// The frames `--range` names, `A..B` (inclusive) or `A`, within 1..=`frames`; all of them when
/// absent.
pub fn frame_range(range: Option<&str>, frames: u32) -> Result<RangeInclusive<u32>> {
    let Some(text) = range else {
        return Ok(1..=frames);
    };
    let usage = |why: String| Error::Usage(format!("--range {text}: {why}"));
    let number = |s: &str| {
        s.trim().parse::<u32>().map_err(|_| {
            usage(format!(
                "`{s}` is not a frame number; expected A..B or A, frames 1..{frames}"
            ))
        })
    };
    let (a, b) = match text.split_once("..") {
        Some((a, b)) => (number(a)?, number(b)?),
        None => {
            let a = number(text)?;
            (a, a)
        }
    };
    if a == 0 || a > b || b > frames {
        return Err(usage(format!(
            "expected A..B with 1 ≤ A ≤ B ≤ {frames} (frames are numbered from 1, ranges are inclusive)"
        )));
    }
    Ok(a..=b)
}

/// What a sequence's frames depend on, as a hex string: the program's version, the scene as
/// resolved from its file and the command line (its `[turntable]` included), the bytes of every
/// file it reads (meshes, brushes, mask textures) and what is shown. A frame on disk whose
/// sidecar holds another hash is stale.
pub fn sequence_hash(scene: &Scene, show: Show) -> Result<String> {
    let mut words: Vec<u64> = Vec::new();
    let mut add_bytes = |bytes: &[u8]| {
        words.push(bytes.len() as u64);
        words.extend(bytes.chunks(8).map(|c| {
            let mut w = [0u8; 8];
            w[..c.len()].copy_from_slice(c);
            u64::from_le_bytes(w)
        }));
    };
    add_bytes(env!("CARGO_PKG_VERSION").as_bytes());
    let text = toml::to_string(&scene.file).map_err(|e| Error::Usage(format!("scene: {e}")))?;
    add_bytes(text.as_bytes());
    let f = &scene.file;
    let files = f
        .meshes
        .iter()
        .filter_map(|m| m.path.as_deref())
        .chain(f.layers.iter().map(|l| l.brush.as_str()))
        .chain(
            f.layers
                .iter()
                .flat_map(|l| l.masks.iter().filter_map(|m| m.texture.as_deref())),
        );
    for name in files {
        let path = scene.resolve(name);
        // A catalogue brush's name is no file; every file the scene names was read by `prepare`.
        if path.is_file() {
            add_bytes(&crate::input::read(&path, u64::MAX).map_err(|e| Error::io(&path, e))?);
        }
    }
    add_bytes(show.word().as_bytes());
    Ok(format!("{:016x}", hash(&words)))
}

/// A frame of a sequence, as its sidecar records it.
#[derive(Debug, Clone, serde::Serialize)]
pub struct SequenceFrame {
    /// The frame's number, from 1.
    pub frame: u32,
    /// Frames in the revolution.
    pub frames: u32,
    /// Degrees turned.
    pub angle: f32,
    /// `sequence_hash` of what the sequence depends on.
    pub scene_hash: String,
}

/// Whether frame `path` is on disk, done: its image, the `aovs` asked for and its sidecar exist,
/// and the sidecar holds `hash`. Anything unreadable counts as not done.
pub fn frame_done(path: &Path, aovs: &[crate::vocab::Aov], hash: &str) -> bool {
    let sidecar = crate::output::beside(path, "json");
    let files = aovs.iter().map(|a| crate::output::beside(path, super::aov_suffix(*a)));
    if !path.is_file() || !files.into_iter().all(|f| f.is_file()) {
        return false;
    }
    let Ok(text) = crate::input::read_text(&sidecar, crate::input::MAX_TEXT_BYTES) else {
        return false;
    };
    serde_json::from_str::<serde_json::Value>(&text).is_ok_and(|v| v["sequence"]["scene_hash"].as_str() == Some(hash))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges_are_inclusive_and_checked() {
        assert_eq!(frame_range(None, 72).unwrap(), 1..=72);
        assert_eq!(frame_range(Some("37..37"), 72).unwrap(), 37..=37);
        assert_eq!(frame_range(Some("5"), 72).unwrap(), 5..=5);
        assert_eq!(frame_range(Some("1..72"), 72).unwrap(), 1..=72);
        for bad in ["0..3", "5..4", "1..73", "a..b", "3..", "-1..2", ""] {
            let e = frame_range(Some(bad), 72).unwrap_err().to_string();
            assert!(e.starts_with(&format!("--range {bad}:")), "{e}");
        }
    }

    #[test]
    fn frame_one_is_the_scene_view_and_a_revolution_closes() {
        let t = Turntable {
            frames: 72,
            axis: Vec3::Y,
            orbit_camera: false,
        };
        assert_eq!(t.angle(1), 0.0);
        assert_eq!(t.angle(19), 90.0);
        assert!((t.angle(73) - 360.0).abs() < 1e-4);
    }
}
