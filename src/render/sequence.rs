//! Turntable sequences: which frame shows what (a full revolution of the model or of the camera),
//! which frames a task renders (`--range A..B`),
//! and the digest and checksums in each sidecar that let `--resume` trust a frame already on disk. A frame
//! depends on nothing but the model and its number, so any range rendered alone gives the same
//! bytes as the same frames of a whole run.

mod run;

pub use run::{FrameFiles, FrameSink, Sequence, TurntableReport, TurntableRun, render_turntable, run};

use std::ops::RangeInclusive;
use std::path::Path;

use glam::{Mat4, Quat, Vec3};

use super::FrameOutputs;
use super::{FrameSpec, Lights, Model, aov_suffix};
use crate::camera::Camera;
use crate::error::{Error, Result};
use crate::input::{Checksum, Inputs, checksum_hex};
use crate::output::BitDepth;
use crate::scene::Scene;
use crate::vocab::{Aov, Show};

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
        let (lo, hi) = model.geometry.bounds;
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

/// How a sequence's frames are drawn and written, beyond the scene: what changes their bytes
/// though no input file does.
#[derive(Debug, Clone, Copy)]
pub struct SequenceOutput<'a> {
    /// What is drawn.
    pub show: Show,
    /// How each frame's files are written: bit depth, AOVs, one file or several, linear or graded.
    pub files: &'a FrameOutputs,
}

/// What a sequence's frames depend on, as 16 hex digits: the program's version, the scene as
/// resolved from its file and the command line (size, seed, `[turntable]` and every other key),
/// the checksum of every file resolving read (`inputs`, in order, an absent optional file
/// included) and how the frames are drawn and written. A frame on disk whose sidecar holds
/// another digest is stale. File paths are left out, so a sequence moved with its inputs stays
/// current.
pub fn sequence_digest(scene: &Scene, inputs: &Inputs, output: &SequenceOutput) -> Result<String> {
    let mut sum = Checksum::default();
    let mut add = |bytes: &[u8]| {
        sum.update(&(bytes.len() as u64).to_le_bytes());
        sum.update(bytes);
    };
    add(env!("CARGO_PKG_VERSION").as_bytes());
    let text = toml::to_string(&scene.file).map_err(|e| Error::Usage(format!("scene: {e}")))?;
    add(text.as_bytes());
    for file in inputs.files() {
        add(file.checksum.as_deref().unwrap_or("absent").as_bytes());
    }
    add(output.show.word().as_bytes());
    let files = output.files;
    add(match files.depth {
        BitDepth::Eight => b"8",
        BitDepth::Sixteen => b"16",
    });
    for aov in &files.aovs {
        add(aov.word().as_bytes());
    }
    add(files.aov_file.word().as_bytes());
    add(if files.linear { b"linear" } else { b"graded" });
    Ok(format!("{:016x}", sum.finish()))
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
    /// `sequence_digest` of what the sequence depends on.
    pub scene_hash: String,
}

/// What `--resume` finds of a frame on disk.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FrameOnDisk {
    /// Its image, AOVs and sidecar are there and current: it is kept.
    Current,
    /// Something of it is there but cannot be trusted: it is rendered again.
    Stale,
    /// Its image is not there.
    Missing,
}

/// Largest sidecar `frame_on_disk` reads: a real one is a few kilobytes.
const MAX_SIDECAR_BYTES: u64 = 1 << 20;

/// Whether frame `frame` at `path` is current: its sidecar holds `digest` and `frame`, the size
/// `width`×`height`, and a checksum for the image and for each of `aovs`; each of those files is
/// a regular file whose bytes have that checksum and which decodes at that size. A 0-byte,
/// truncated or edited file, a missing AOV and an unreadable sidecar all make it stale.
pub fn frame_on_disk(path: &Path, frame: u32, aovs: &[Aov], digest: &str, (width, height): (u32, u32)) -> FrameOnDisk {
    if std::fs::symlink_metadata(path).is_err() {
        return FrameOnDisk::Missing;
    }
    let sidecar = crate::input::read(&crate::output::beside(path, "json"), MAX_SIDECAR_BYTES)
        .ok()
        .and_then(|bytes| serde_json::from_slice::<serde_json::Value>(&bytes).ok());
    let current = sidecar.is_some_and(|s| {
        let sequence = &s["sequence"];
        let files = &s["files"];
        sequence["scene_hash"].as_str() == Some(digest)
            && sequence["frame"].as_u64() == Some(u64::from(frame))
            && s["width"].as_u64() == Some(u64::from(width))
            && s["height"].as_u64() == Some(u64::from(height))
            && std::iter::once(path.to_path_buf())
                .chain(aovs.iter().map(|a| crate::output::beside(path, aov_suffix(*a))))
                .all(|file| {
                    let recorded = file
                        .file_name()
                        .and_then(|n| files[n.to_string_lossy().as_ref()].as_str());
                    recorded.is_some_and(|sum| file_is(&file, sum, (width, height)))
                })
    });
    if current {
        FrameOnDisk::Current
    } else {
        FrameOnDisk::Stale
    }
}

/// Bytes a pixel of a frame's file may take at most, over a header of `FILE_OVERHEAD`: an AOV of
/// three 32-bit floats is 12, uncompressed; a 16-bit RGB PNG 6.
const MAX_BYTES_PER_PIXEL: u64 = 16;
const FILE_OVERHEAD: u64 = 1 << 20;

/// Whether `file` is a regular file with checksum `sum` that decodes (its header) at `size`. One
/// too large to be a frame of that size is not read.
fn file_is(file: &Path, sum: &str, size: (u32, u32)) -> bool {
    let limit = u64::from(size.0) * u64::from(size.1) * MAX_BYTES_PER_PIXEL + FILE_OVERHEAD;
    let Ok(bytes) = crate::input::read(file, limit) else {
        return false;
    };
    if checksum_hex(&bytes) != sum {
        return false;
    }
    let exr = file.extension().is_some_and(|e| e.eq_ignore_ascii_case("exr"));
    let decoded = if exr {
        exr::meta::MetaData::read_from_buffered(std::io::Cursor::new(&bytes), false)
            .ok()
            .and_then(|m| {
                m.headers
                    .first()
                    .map(|h| (h.layer_size.0 as u32, h.layer_size.1 as u32))
            })
    } else {
        image::ImageReader::new(std::io::Cursor::new(&bytes))
            .with_guessed_format()
            .ok()
            .and_then(|r| r.into_dimensions().ok())
    };
    decoded == Some(size)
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
