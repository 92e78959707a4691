//! The scene file's tables as serde reads them, with their defaults: the scene, its camera,
//! meshes, lighting, canvas, guides and turntable (a layer's tables are in `layer`).

use serde::{Deserialize, Serialize};

use super::{EnvironmentSpec, GuideSpec, LayerSpec, LightSpec, MeshSpec, ShaderSpec};
use crate::vocab::{Axis, Flesh, Palette, Preset, Srgb, UpAxis};

/// A whole scene as written in TOML. Lengths are in world units (metres for the built-in head).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneFile {
    /// Seed of every random choice; the same seed gives the same image.
    #[serde(default)]
    pub seed: u64,
    /// Image width and height in pixels.
    #[serde(default = "default_width")]
    pub width: u32,
    #[serde(default = "default_height")]
    /// Image height in pixels.
    pub height: u32,
    #[serde(default)]
    /// The camera: framed automatically or placed.
    pub camera: CameraSpec,
    #[serde(default, rename = "mesh")]
    /// The meshes of the model (`[[mesh]]`), painted as one.
    pub meshes: Vec<MeshSpec>,
    #[serde(default)]
    /// The lighting: a preset and explicit lights.
    pub lighting: LightingSpec,
    #[serde(default)]
    /// The bare canvas and the painted backdrop.
    pub canvas: CanvasSpec,
    /// The impasto pass (`[shader]`): relief, specular, reflection, subsurface and the grade.
    #[serde(default)]
    pub shader: ShaderSpec,
    /// A palette preset after the self-portraits: "1889" (pale, grey-blue, cool) or "1887"
    /// (warm yellow-orange with red accents). It grades every stroke's colour and, unless
    /// `[canvas] background` is given, sets the background colours. A year may be written bare.
    #[serde(default)]
    pub palette: Option<Palette>,
    /// The flesh a model without colour of its own is painted in: "1887", "1889" or "off"
    /// (its own grey, as plaster). Unset, it follows `palette`, and is "1887" without one.
    #[serde(default)]
    pub flesh: Option<Flesh>,
    #[serde(default, rename = "layer")]
    /// The layers of paint (`[[layer]]`), painted in order.
    pub layers: Vec<LayerSpec>,
    /// Flow guides (`[[guide]]`), steering every layer's flow field.
    #[serde(default, rename = "guide", skip_serializing_if = "Vec::is_empty")]
    pub guides: Vec<GuideSpec>,
    /// How `impasto turntable` turns the model (`[turntable]`); its flags override these.
    #[serde(default)]
    pub turntable: TurntableSpec,
}

/// A turntable: a full revolution in `frames` frames about a world axis through the model's
/// centre, of the model (the lights stay with the camera, as in a studio) or of the camera.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TurntableSpec {
    /// Frames in the revolution.
    #[serde(default = "default_turntable_frames")]
    pub frames: u32,
    /// The world axis turned about (default: the model's up axis).
    pub axis: Option<Axis>,
    /// Orbit the camera round the still model and its still lights instead.
    #[serde(default)]
    pub camera: bool,
    /// Frames per second of the `--gif` preview and the printed `ffmpeg` line.
    #[serde(default = "default_fps")]
    pub fps: u32,
}

fn default_turntable_frames() -> u32 {
    72
}
fn default_fps() -> u32 {
    24
}

impl Default for TurntableSpec {
    fn default() -> Self {
        TurntableSpec {
            frames: default_turntable_frames(),
            axis: None,
            camera: false,
            fps: default_fps(),
        }
    }
}

impl SceneFile {
    /// The plain tables a `--set SECTION.KEY` can reach.
    pub(super) const SECTIONS: [&'static str; 5] = ["camera", "lighting", "canvas", "shader", "turntable"];
}

pub(super) fn default_width() -> u32 {
    1024
}
pub(super) fn default_height() -> u32 {
    1280
}

/// The camera: either framed automatically (`azimuth`, `elevation`, `fill`) or placed (`position`, `target`).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CameraSpec {
    /// World position of the eye; when absent the camera frames the model automatically.
    #[serde(default, deserialize_with = "vec3::option")]
    pub position: Option<[f32; 3]>,
    /// World point looked at (default: the model's centre).
    #[serde(default, deserialize_with = "vec3::option")]
    pub target: Option<[f32; 3]>,
    /// Vertical field of view in degrees.
    #[serde(default = "default_fov")]
    pub fov: f32,
    /// Automatic framing: degrees around the up axis from the front (positive = toward the model's left).
    #[serde(default = "default_azimuth")]
    pub azimuth: f32,
    /// Automatic framing: degrees above the model's centre.
    #[serde(default = "default_elevation")]
    pub elevation: f32,
    /// Automatic framing: fraction of the frame height the model fills.
    #[serde(default = "default_fill")]
    pub fill: f32,
    /// Automatic framing fits these parts (empty = the whole model), so a bust can be framed on its head.
    #[serde(default)]
    pub frame: Vec<String>,
    /// World up axis: "y", "z" or "auto" (Z only when the model is clearly tallest along Z).
    #[serde(default = "default_up")]
    pub up: UpAxis,
}

fn default_fov() -> f32 {
    28.0
}
fn default_azimuth() -> f32 {
    30.0
}
fn default_elevation() -> f32 {
    6.0
}
fn default_fill() -> f32 {
    0.8
}
fn default_up() -> UpAxis {
    UpAxis::Y
}

impl Default for CameraSpec {
    fn default() -> Self {
        CameraSpec {
            position: None,
            target: None,
            fov: default_fov(),
            azimuth: default_azimuth(),
            elevation: default_elevation(),
            fill: default_fill(),
            frame: Vec::new(),
            up: default_up(),
        }
    }
}

pub(super) fn one() -> f32 {
    1.0
}

/// Lighting: a preset (`broad`, `short`, `back`, `butterfly`, `studio`) and/or explicit lights
/// and an environment, all placed in the rig frame (`lights`'s header).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LightingSpec {
    #[serde(default = "default_preset")]
    /// The preset's lights, placed relative to the camera.
    pub preset: Preset,
    /// Mirror the preset left ↔ right (for a face turned the other way).
    #[serde(default)]
    pub mirror: bool,
    /// Scales every light, the preset's, the scene's and the environment.
    #[serde(default = "one")]
    pub exposure: f32,
    /// The environment, in place of the preset's (`[lighting.environment]`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub environment: Option<EnvironmentSpec>,
    #[serde(default, rename = "light")]
    /// Explicit lights besides the preset's (`[[lighting.light]]`).
    pub lights: Vec<LightSpec>,
}

fn default_preset() -> Preset {
    Preset::Broad
}

impl Default for LightingSpec {
    fn default() -> Self {
        LightingSpec {
            preset: default_preset(),
            mirror: false,
            exposure: 1.0,
            environment: None,
            lights: Vec::new(),
        }
    }
}

pub(super) fn white() -> [f32; 3] {
    [1.0, 1.0, 1.0]
}

/// The canvas: its ground colour shows where no paint lands; the background is painted in swirls.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CanvasSpec {
    /// sRGB ground colour of the bare canvas, "#rrggbb".
    #[serde(default = "default_ground")]
    pub ground: Srgb,
    /// Background stroke colours, sRGB "#rrggbb"; empty = bare canvas.
    #[serde(default = "default_background")]
    pub background: Vec<Srgb>,
    /// Background stroke width in pixels at 1024 px image height.
    #[serde(default = "default_background_size")]
    pub background_size: f32,
    /// Height of the canvas weave relief (0 = smooth).
    #[serde(default = "default_weave")]
    pub weave: f32,
}

fn default_ground() -> Srgb {
    Srgb([0xd8, 0xcd, 0xb4])
}
fn default_background() -> Vec<Srgb> {
    [
        [0x5f, 0x8c, 0x8a],
        [0x7e, 0xa6, 0xa0],
        [0x4d, 0x74, 0x81],
        [0x93, 0xb7, 0xae],
        [0x3f, 0x61, 0x70],
    ]
    .map(Srgb)
    .to_vec()
}
fn default_background_size() -> f32 {
    10.0
}
fn default_weave() -> f32 {
    0.25
}

impl Default for CanvasSpec {
    fn default() -> Self {
        CanvasSpec {
            ground: default_ground(),
            background: default_background(),
            background_size: default_background_size(),
            weave: default_weave(),
        }
    }
}

/// Three-number keys (`translate`, `direction`, `centre`, curve points, ...). toml 1.2 forwards
/// `deserialize_tuple` to `visit_seq` and never checks that the visitor took every element;
/// serde's `[f32; 3]` takes three, so `[0, 0, 0, 0]` silently lost its fourth number. These read
/// the whole array and refuse any length but 3.
pub(super) mod vec3 {
    use serde::de::{Deserialize, Deserializer, Error};

    /// Whether `message` is one of this module's ("expected N numbers, found M"), which
    /// `Scene::parse` recognises to add the key, as serde does not pass it down.
    pub fn is_count(message: &str) -> bool {
        message.starts_with("expected ") && message.contains(" numbers, found ")
    }

    fn counted<E: Error, const N: usize>(v: Vec<f32>) -> Result<[f32; N], E> {
        <[f32; N]>::try_from(v.as_slice()).map_err(|_| E::custom(format!("expected {N} numbers, found {}", v.len())))
    }

    fn three<E: Error>(v: Vec<f32>) -> Result<[f32; 3], E> {
        counted(v)
    }

    /// Exactly three numbers.
    pub fn exact<'de, D: Deserializer<'de>>(d: D) -> Result<[f32; 3], D::Error> {
        three(Vec::deserialize(d)?)
    }

    /// Exactly two numbers (`[shader] levels`): serde's own array takes the first two of more.
    pub fn pair<'de, D: Deserializer<'de>>(d: D) -> Result<[f32; 2], D::Error> {
        counted(Vec::deserialize(d)?)
    }

    /// Three numbers, or the key left out.
    pub fn option<'de, D: Deserializer<'de>>(d: D) -> Result<Option<[f32; 3]>, D::Error> {
        Option::<Vec<f32>>::deserialize(d)?.map(three).transpose()
    }

    /// A list of three-number points, or the key left out.
    pub fn option_list<'de, D: Deserializer<'de>>(d: D) -> Result<Option<Vec<[f32; 3]>>, D::Error> {
        let Some(points) = Option::<Vec<Vec<f32>>>::deserialize(d)? else {
            return Ok(None);
        };
        points.into_iter().map(three).collect::<Result<_, _>>().map(Some)
    }
}

/// Reads a table's keys as written (`F`) and makes them its typed form (`T`), refusing them with
/// `T`'s message. The refusal is raised while the table is read, so its location is the table's
/// own (`[[guide]]` on the fourth guide's line), not the array's that holds it.
pub(super) fn table_via<'de, D, F, T>(d: D, expecting: &'static str) -> Result<T, D::Error>
where
    D: serde::Deserializer<'de>,
    F: Deserialize<'de>,
    T: TryFrom<F, Error = String>,
{
    struct Via<F, T>(&'static str, std::marker::PhantomData<(F, T)>);
    impl<'de, F: Deserialize<'de>, T: TryFrom<F, Error = String>> serde::de::Visitor<'de> for Via<F, T> {
        type Value = T;

        fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
            f.write_str(self.0)
        }

        fn visit_map<A: serde::de::MapAccess<'de>>(self, map: A) -> Result<T, A::Error> {
            let fields = F::deserialize(serde::de::value::MapAccessDeserializer::new(map))?;
            T::try_from(fields).map_err(serde::de::Error::custom)
        }
    }
    d.deserialize_map(Via(expecting, std::marker::PhantomData))
}
