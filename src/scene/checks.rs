//! What serde cannot check of a scene: numbers finite and in range, directions non-zero, lists
//! within their limits, the camera able to see. Each error names the key the value came from.

use glam::Vec3;

use super::{GuideShapeSpec, Scene, Seg, key_name, key_path};
use crate::aim::view_problem;
use crate::error::Result;
use crate::vocab::UpAxis;

impl Scene {
    /// Every value serde cannot check: numbers finite and in range, directions non-zero, names
    /// known, the camera able to see. Each error names the key where the value came from.
    pub(super) fn check(&self) -> Result<()> {
        let f = &self.file;
        let t = &f.turntable;
        let at = |k: &'static str| [Seg::Key("turntable"), Seg::Key(k)];
        if !(1..=MAX_FRAMES).contains(&t.frames) {
            return Err(self.error(
                &at("frames"),
                format!("frames must be 1..{MAX_FRAMES}, not {}", t.frames),
            ));
        }
        if !FPS.contains(&t.fps) {
            return Err(self.error(
                &at("fps"),
                format!("fps must be {}..{}, not {}", FPS.start(), FPS.end(), t.fps),
            ));
        }
        self.at_most(&[Seg::Key("layer")], f.layers.len(), MAX_LAYERS)?;
        self.at_most(
            &[Seg::Key("lighting"), Seg::Key("light")],
            f.lighting.lights.len(),
            MAX_LIGHTS,
        )?;
        self.at_most(&[Seg::Key("guide")], f.guides.len(), MAX_GUIDES)?;
        for (i, g) in f.guides.iter().enumerate() {
            let curve = [Seg::Key("guide"), Seg::Index(i), Seg::Key("curve")];
            let points = match &g.shape {
                GuideShapeSpec::Curve(points) => points.len(),
                _ => 0,
            };
            self.at_most(&curve, points, MAX_CURVE_POINTS)?;
        }
        for (i, l) in f.layers.iter().enumerate() {
            for (kind, n) in [("density", l.density.len()), ("mask", l.masks.len())] {
                self.at_most(&[Seg::Key("layer"), Seg::Index(i), Seg::Key(kind)], n, MAX_SELECTORS)?;
            }
        }
        for (key, v) in [("width", f.width), ("height", f.height)] {
            if !IMAGE_SIDES.contains(&v) {
                return Err(self.error(
                    &[Seg::Key(key)],
                    format!(
                        "{key} must be {}..{} pixels, not {v}",
                        IMAGE_SIDES.start(),
                        IMAGE_SIDES.end()
                    ),
                ));
            }
        }
        if f.meshes.is_empty() {
            return Err(self.error(
                &[],
                "the scene has no [[mesh]]: add one with `path` or `builtin = \"head\"`",
            ));
        }
        for (i, m) in f.meshes.iter().enumerate() {
            let at = |k: &'static str| [Seg::Key("mesh"), Seg::Index(i), Seg::Key(k)];
            for (key, value) in [("path", m.path()), ("name", m.name.as_deref())] {
                if value.is_some_and(|v| v.trim().is_empty()) {
                    return Err(self.error(&at(key), format!("mesh {key} is empty: expected a {key}")));
                }
            }
            self.point(&at("translate"), m.translate)?;
            for r in m.rotate {
                self.number(&at("rotate"), r, Range::Within(-360.0, 360.0))?;
            }
            self.number(&at("scale"), m.scale, Range::Positive(SCALE_LIMIT))?;
            if let Some(h) = m.fit {
                self.number(&at("fit"), h, Range::Positive(WORLD_LIMIT))?;
            }
        }
        self.check_camera()?;
        self.check_lighting()?;
        self.check_shader()?;
        let c = &f.canvas;
        self.number(
            &[Seg::Key("canvas"), Seg::Key("background_size")],
            c.background_size,
            Range::Within(1.0, 1024.0),
        )?;
        self.number(
            &[Seg::Key("canvas"), Seg::Key("weave")],
            c.weave,
            Range::Within(0.0, RELIEF_LIMIT),
        )?;
        for i in 0..f.guides.len() {
            self.check_guide(i)?;
        }
        if f.layers.is_empty() {
            return Err(self.error(&[Seg::Key("layer")], "the scene has no [[layer]] of paint"));
        }
        for i in 0..f.layers.len() {
            self.check_layer(i)?;
        }
        Ok(())
    }

    /// Automatic framing sees the model from a sensible angle; a placed camera is somewhere
    /// other than its target and does not look along the up axis.
    fn check_camera(&self) -> Result<()> {
        let c = &self.file.camera;
        let at = |k: &'static str| [Seg::Key("camera"), Seg::Key(k)];
        let up = match c.up {
            UpAxis::Y => Some(Vec3::Y),
            UpAxis::Z => Some(Vec3::Z),
            UpAxis::Auto => None,
        };
        self.number(&at("fov"), c.fov, Range::Within(1.0, 120.0))?;
        self.number(&at("azimuth"), c.azimuth, Range::Within(-360.0, 360.0))?;
        // At ±90° the automatic view runs along the up axis, which leaves the image no "right".
        self.number(&at("elevation"), c.elevation, Range::Within(-89.0, 89.0))?;
        // 0.01 leaves a 1280-pixel-high model 13 pixels; 10 shows a tenth of it.
        self.number(&at("fill"), c.fill, Range::Within(0.01, 10.0))?;
        let target = c.target.map(|t| self.point(&at("target"), t)).transpose()?;
        let Some(eye) = c.position.map(|p| self.point(&at("position"), p)).transpose()? else {
            return Ok(());
        };
        if let (Some(target), Some(up)) = (target, up)
            && let Some(problem) = view_problem(eye, target, up)
        {
            let keys: &[&[Seg]] = &[&at("position"), &at("target"), &at("up")];
            return Err(self.error(self.blame(keys), problem));
        }
        Ok(())
    }

    fn check_guide(&self, i: usize) -> Result<()> {
        let g = &self.file.guides[i];
        let at = |k: &'static str| [Seg::Key("guide"), Seg::Index(i), Seg::Key(k)];
        match &g.shape {
            GuideShapeSpec::Direction(d) => self.direction(&at("direction"), *d)?,
            GuideShapeSpec::Curve(curve) => {
                if curve.len() < 2 {
                    return Err(self.error(&at("curve"), "a guide curve needs at least two points"));
                }
                for (k, p) in curve.iter().enumerate() {
                    let here = [Seg::Key("guide"), Seg::Index(i), Seg::Key("curve"), Seg::Index(k)];
                    self.point(&here, *p)?;
                    if k > 0 && curve[k - 1] == *p {
                        return Err(self.error(
                            &here,
                            format!("curve points {k} and {} coincide: a curve needs a direction", k + 1),
                        ));
                    }
                }
            }
            GuideShapeSpec::Around(p) => {
                self.point(&at("around"), *p)?;
            }
            GuideShapeSpec::From(p) => {
                self.point(&at("from"), *p)?;
            }
            GuideShapeSpec::Isolines(_) => {}
        }
        self.number(&at("radius"), g.radius, Range::Within(0.0, WORLD_LIMIT))?;
        self.number(&at("falloff"), g.falloff, Range::Within(0.0, WORLD_LIMIT))?;
        // 100 pulls 200 times as hard as the most confident curvature: the field is all guide already.
        self.number(&at("weight"), g.weight, Range::Within(0.0, 100.0))
    }

    /// A number finite and within `range`, else an error at `at` naming its key.
    pub(super) fn number(&self, at: &[Seg], value: f32, range: Range) -> Result<()> {
        let ok = match range {
            Range::Within(lo, hi) => (lo..=hi).contains(&value),
            Range::Positive(hi) => value > 0.0 && value <= hi,
        };
        if ok {
            return Ok(());
        }
        let expected = match range {
            Range::Within(lo, hi) => format!("{lo}..{hi}"),
            Range::Positive(hi) => format!("positive (at most {hi})"),
        };
        Err(self.error(at, format!("{} must be {expected}, not {value}", key_name(at))))
    }

    /// A world point: finite coordinates within ±`WORLD_LIMIT`.
    pub(super) fn point(&self, at: &[Seg], p: [f32; 3]) -> Result<Vec3> {
        if p.iter().all(|c| c.abs() <= WORLD_LIMIT) {
            return Ok(Vec3::from(p));
        }
        Err(self.error(
            at,
            format!(
                "{} must be a point with finite coordinates within ±{WORLD_LIMIT}, not {}",
                key_name(at),
                show_vector(p)
            ),
        ))
    }

    /// A direction: finite and long enough to normalise.
    pub(super) fn direction(&self, at: &[Seg], d: [f32; 3]) -> Result<()> {
        if d.iter().all(|c| c.is_finite()) && Vec3::from(d).try_normalize().is_some() {
            return Ok(());
        }
        Err(self.error(
            at,
            format!(
                "{} must be a non-zero, finite vector, not {}",
                key_name(at),
                show_vector(d)
            ),
        ))
    }

    /// A list of at most `limit` entries, reported at the first one too many.
    fn at_most(&self, at: &[Seg], len: usize, limit: usize) -> Result<()> {
        if len <= limit {
            return Ok(());
        }
        let first_extra = [at, &[Seg::Index(limit)]].concat();
        Err(self.error(
            &first_extra,
            format!("`{}` has {len} entries: at most {limit}", key_path(at)),
        ))
    }

    /// Of the keys a problem involves, the one the command line set last (the likely culprit),
    /// else the first.
    fn blame<'k>(&self, keys: &[&'k [Seg]]) -> &'k [Seg] {
        let paths: Vec<String> = keys.iter().map(|k| key_path(k)).collect();
        self.origins
            .iter()
            .rev()
            .find_map(|(set, _)| paths.iter().position(|p| p == set))
            .map_or(keys[0], |k| keys[k])
    }
}

/// Coordinates and positions beyond ±1e6 world units: there an f32 keeps steps of 0.06, coarser
/// than a stroke on a model of any size that fits the frame.
pub(super) const WORLD_LIMIT: f32 = 1e6;
/// A mesh's `scale`: a millionfold (kilometres to millimetres) is the most a mesh can need.
const SCALE_LIMIT: f32 = 1e6;
/// Paint `thickness` and canvas `weave`: at 10 (ten times the default stroke) the relief
/// is nearly vertical at every ridge (slopes of 16 per pixel).
pub(super) const RELIEF_LIMIT: f32 = 10.0;
/// Light colours, intensities and the exposure: 100 is 70 times the brightest preset key (1.5).
pub(super) const LIGHT_LIMIT: f32 = 100.0;

/// `[[layer]]`s: particle ids keep the layer in the 8 bits above their 24-bit rank (256 at
/// most); the portrait paints with 7.
const MAX_LAYERS: usize = 64;
/// `[[lighting.light]]`s: every pixel shades every light (with a shadow ray each), and a
/// studio rig has 3 to 5; 10,000 took over 60 s.
const MAX_LIGHTS: usize = 32;
/// `[[guide]]`s: each one is blended at every vertex; the portrait steers with 7.
const MAX_GUIDES: usize = 256;
/// Points of one guide `curve`: every vertex near it searches its segments; a hand-written
/// curve has tens, and 100,000 took over 60 s.
const MAX_CURVE_POINTS: usize = 4096;
/// `[[layer.density]]` and `[[layer.mask]]` entries of one layer, each: every particle and
/// vertex evaluates all of them; the portrait's busiest layer has 4.
const MAX_SELECTORS: usize = 64;

/// Frames a turntable may have: ten thousand is a revolution in 0.036° steps, seven minutes at 24 fps.
pub const MAX_FRAMES: u32 = 10_000;

/// Sides of a rendered image, pixels.
pub const IMAGE_SIDES: std::ops::RangeInclusive<u32> = 16..=16384;

/// Frames a second of a turntable's GIF and of the video line it prints.
pub const FPS: std::ops::RangeInclusive<u32> = 1..=100;

/// The range a scene number must lie in, ends included.
#[derive(Debug, Clone, Copy)]
pub(super) enum Range {
    Within(f32, f32),
    /// Above zero, at most this.
    Positive(f32),
}

fn show_vector(v: [f32; 3]) -> String {
    format!("[{}, {}, {}]", v[0], v[1], v[2])
}
