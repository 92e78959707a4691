//! Scene files: TOML → `SceneFile`, checked key by key, with `--set` overrides; every error names file, line and key.

use std::path::{Path, PathBuf};

use glam::Vec3;
use serde::{Deserialize, Serialize};

mod lights;
mod shader;

pub use lights::{EnvironmentSpec, LightSpec, preset, preset_toml};
pub use shader::ShaderSpec;

use crate::error::{Error, Result};
use crate::vocab::{
    Axis, Builtin, Bulge, Channel, Flesh, FlowMode, LayerColor, LayerKind, LayerPlacement, Palette, Preset, Srgb,
    UpAxis,
};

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
    const SECTIONS: [&'static str; 5] = ["camera", "lighting", "canvas", "shader", "turntable"];
}

/// A flow guide: exactly one of `direction`, `curve`, `around`, `from` or `isolines`, with where it applies.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GuideSpec {
    /// A world direction projected on the surface (applies over the whole of its parts).
    #[serde(default, deserialize_with = "vec3::option")]
    pub direction: Option<[f32; 3]>,
    /// A 3D polyline the strokes follow nearby.
    #[serde(default, deserialize_with = "vec3::option_list")]
    pub curve: Option<Vec<[f32; 3]>>,
    /// Strokes run in circles around this point (round the eyes).
    #[serde(default, deserialize_with = "vec3::option")]
    pub around: Option<[f32; 3]>,
    /// Strokes radiate from this point (a hair whorl, hair swept back).
    #[serde(default, deserialize_with = "vec3::option")]
    pub from: Option<[f32; 3]>,
    /// Strokes run along the isolines of the distance to this part's surface (e.g. "eye_left").
    pub isolines: Option<String>,
    /// Parts the guide steers; empty = all.
    #[serde(default)]
    pub parts: Vec<String>,
    /// Full strength within this distance of the curve or point ...
    #[serde(default = "default_guide_radius")]
    pub radius: f32,
    /// ... fading to nothing over this distance beyond it.
    #[serde(default = "default_guide_falloff")]
    pub falloff: f32,
    /// Strength relative to other guides (1 = twice the pull of the most confident curvature).
    #[serde(default = "one")]
    pub weight: f32,
}

fn default_guide_radius() -> f32 {
    0.02
}
fn default_guide_falloff() -> f32 {
    0.03
}

fn default_width() -> u32 {
    1024
}
fn default_height() -> u32 {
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

/// One mesh placed in the scene.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MeshSpec {
    /// A mesh file (.obj, .gltf, .glb), relative to the scene file.
    pub path: Option<String>,
    /// A built-in model instead of a file: "head".
    pub builtin: Option<Builtin>,
    /// Object name (default: the file stem or the built-in's name).
    pub name: Option<String>,
    /// Translation, rotation (degrees about x, then y, then z) and uniform scale, applied scale first.
    #[serde(default, deserialize_with = "vec3::exact")]
    pub translate: [f32; 3],
    #[serde(default, deserialize_with = "vec3::exact")]
    /// Rotation in degrees about x, then y, then z.
    pub rotate: [f32; 3],
    #[serde(default = "one")]
    /// Uniform scale.
    pub scale: f32,
    /// Scale the mesh so its height along the up axis is this many world units, centred at the
    /// origin, before the transform above (bare meshes are fitted to a head's 0.25 m).
    pub fit: Option<f32>,
    /// Renames parts: `{ "Hose_low" = "hose" }`. Parts with the same name are painted as one.
    #[serde(default)]
    pub parts: std::collections::BTreeMap<String, String>,
}

fn one() -> f32 {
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

fn white() -> [f32; 3] {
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

/// A painter's mix (`mix = { light = [..], halftone = [..], shadow = [..], amount = 0.5 }`): each
/// stroke takes one member of each band from its own random stream and blends them by its lit
/// value. The three bands are given together, or none of them.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MixSpec {
    /// sRGB members of the lights ("#rrggbb").
    #[serde(default)]
    pub light: Vec<Srgb>,
    /// sRGB members of the halftones.
    #[serde(default)]
    pub halftone: Vec<Srgb>,
    /// sRGB members of the shadows.
    #[serde(default)]
    pub shadow: Vec<Srgb>,
    /// 0..1: how far a stroke's colour goes from its lit colour toward its member.
    #[serde(default = "default_mix_amount")]
    pub amount: f32,
}

fn default_mix_amount() -> f32 {
    0.5
}

/// Members a band of a mix may have: a painter's palette holds a dozen colours.
const MAX_MIX_MEMBERS: usize = 64;

/// One layer of paint: a set of strokes over some parts.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LayerSpec {
    /// The layer's name, unique in the scene (`--set layer.NAME.KEY`, `--layer NAME`).
    pub name: String,
    /// What it lays: "paint" (strokes along the flow) or "contour" (lines along the silhouettes).
    #[serde(default = "default_kind")]
    pub kind: LayerKind,
    /// Where its strokes live: "surface" (particles on the surface) or "uv" (a pattern map on the
    /// mesh's UVs, stamped at load from `pattern`).
    #[serde(default = "default_placement")]
    pub placement: LayerPlacement,
    /// With `placement = "uv"`: the pattern layers file (`impasto pattern --layers`), relative to
    /// the scene file, stamped when the scene loads.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pattern: Option<String>,
    /// A brush kind of the catalogue (`general`, `long`, `short`: one of its three picked per
    /// stroke), one profile (`long-2`), or a PNG file relative to the scene file.
    #[serde(default = "default_brush")]
    pub brush: String,
    /// Part names this layer paints; empty = every part.
    #[serde(default)]
    pub parts: Vec<String>,
    /// Number of strokes (the spacing follows from the area) ...
    pub amount: Option<u32>,
    /// ... or the distance between stroke centres in world units (the count follows).
    pub spacing: Option<f32>,
    /// The spacing along the flow as a multiple of `spacing`: above 1 the strokes lie side by side
    /// in stripes, each about this many spacings from the next along the flow.
    #[serde(default = "default_spacing_along")]
    pub spacing_along: f32,
    /// Stroke width in world units (a surface layer's; a uv layer's strokes are the pattern's).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub size: Option<f32>,
    /// Stroke length as a multiple of its width.
    #[serde(default = "default_length")]
    pub length: f32,
    /// 0..1: how much each stroke's size varies around `size`.
    #[serde(default = "default_size_variation")]
    pub size_variation: f32,
    /// Colour source: "reference" (the lit model), "base" (unlit part colour) or sRGB "#rrggbb".
    #[serde(default = "default_color")]
    pub color: LayerColor,
    /// 0..1: how far each stroke's colour is jittered (hue, chroma, value).
    #[serde(default = "default_jitter")]
    pub color_jitter: f32,
    /// 0..1: the share of strokes in deep shadow that take the complementary hue.
    #[serde(default = "default_accents")]
    pub accents: f32,
    /// With `color = "field"`: sRGB colours laid over the model in broad, noise-shaped regions
    /// (an object-space colour map), lit like the model.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub field_colors: Vec<Srgb>,
    /// Size of the field's regions, world units.
    #[serde(default = "default_field_scale")]
    pub field_scale: f32,
    /// A painter's mix the strokes are broken in: sRGB members of its lights, halftones and
    /// shadows, and how far each stroke goes toward its member. Unset, a model painted in flesh
    /// takes its flesh's mix and any other none; `mix = {}` is none.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mix: Option<MixSpec>,
    /// 0..1: how dry the driest strokes are (dry paint catches only on the bristles: chalky,
    /// broken, thin); each stroke draws its own dryness up to this.
    #[serde(default = "default_dryness")]
    pub dryness: f32,
    /// 0..1: how far the paint runs out over each stroke's last two thirds (drier, thinner,
    /// broken along its furrows).
    #[serde(default = "default_runout")]
    pub runout: f32,
    /// 0..1: how far each stroke takes up the wet paint it passes over, more towards its end.
    #[serde(default = "default_pickup")]
    pub pickup: f32,
    /// Paint thickness: height added by a fully opaque stroke.
    #[serde(default = "one")]
    pub thickness: f32,
    /// Stroke opacity 0..1.
    #[serde(default = "one")]
    pub opacity: f32,
    /// Flow the strokes follow: "curvature-min" (along the form) or "curvature-max" (around it).
    #[serde(default = "default_flow")]
    pub flow: FlowMode,
    /// Degrees the strokes turn from the flow about the normal: a second hatch across the first.
    #[serde(default)]
    pub angle: f32,
    /// Degrees a group of neighbouring strokes turns together from the flow, at most, either way.
    #[serde(default)]
    pub group_turn: f32,
    /// The size of a group, in stroke widths (`size`).
    #[serde(default = "default_group_size")]
    pub group_size: f32,
    /// Degrees each stroke turns from its group's direction, at most, either way.
    #[serde(default)]
    pub angle_jitter: f32,
    /// Spacing multipliers over regions (`[[layer.density]]`): denser round the eyes, sparser on the skull.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub density: Vec<SelectSpec>,
    /// Where the layer lays paint (`[[layer.mask]]`), multiplied together; soft masks thin strokes out.
    #[serde(default, rename = "mask", skip_serializing_if = "Vec::is_empty")]
    pub masks: Vec<SelectSpec>,
    /// The ground the other layers are painted on: broad strokes over the whole of its parts, all
    /// loaded (none dry), unmasked, so what shows between the strokes above is paint.
    #[serde(default)]
    pub underpainting: bool,
}

/// A `[[layer.density]]` or `[[layer.mask]]` entry. A density entry is one region (`sphere`,
/// `box` or `plane`) with a `scale`; a mask entry is one of a region, `vertex_color`, `texture`,
/// `facing` or `curvature`. Regions are in world space and soft over `falloff`.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SelectSpec {
    /// A sphere region.
    pub sphere: Option<SphereSpec>,
    #[serde(rename = "box")]
    /// An axis-aligned box region.
    pub cuboid: Option<BoxSpec>,
    /// A half-space region.
    pub plane: Option<PlaneSpec>,
    /// Width of a region's soft edge (world units); for `facing`, the width in n·d (default 0.5).
    pub falloff: Option<f32>,
    /// Swap inside and outside.
    #[serde(default)]
    pub invert: bool,
    /// Density: spacing multiplier inside the region (0.5 = strokes twice as close and half the size).
    pub scale: Option<f32>,
    /// Mask: a vertex-colour channel, "r", "g" or "b".
    pub vertex_color: Option<Channel>,
    /// Mask: a greyscale image looked up with the mesh's UVs, relative to the scene file.
    pub texture: Option<String>,
    /// Mask: surfaces facing this world direction.
    #[serde(default, deserialize_with = "vec3::option")]
    pub facing: Option<[f32; 3]>,
    /// Mask: "convex" or "concave" surfaces, full where the radius of curvature is below `radius`.
    pub curvature: Option<Bulge>,
    /// With `curvature`: the radius of curvature (world units) below which the mask is full.
    pub radius: Option<f32>,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
/// A sphere: its centre and radius, world units.
pub struct SphereSpec {
    #[serde(deserialize_with = "vec3::exact")]
    /// World centre.
    pub centre: [f32; 3],
    /// Radius, world units.
    pub radius: f32,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
/// An axis-aligned box: its centre and edge lengths, world units.
pub struct BoxSpec {
    #[serde(deserialize_with = "vec3::exact")]
    /// World centre.
    pub centre: [f32; 3],
    /// Full edge lengths.
    #[serde(deserialize_with = "vec3::exact")]
    pub size: [f32; 3],
}

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
/// A half-space: a point on its plane and the normal pointing into it.
pub struct PlaneSpec {
    #[serde(deserialize_with = "vec3::exact")]
    /// A world point on the plane.
    pub point: [f32; 3],
    /// Points into the selected half-space.
    #[serde(deserialize_with = "vec3::exact")]
    pub normal: [f32; 3],
}

impl SelectSpec {
    /// Names of the selectors this entry sets.
    fn selectors(&self) -> Vec<&'static str> {
        [
            ("sphere", self.sphere.is_some()),
            ("box", self.cuboid.is_some()),
            ("plane", self.plane.is_some()),
            ("vertex_color", self.vertex_color.is_some()),
            ("texture", self.texture.is_some()),
            ("facing", self.facing.is_some()),
            ("curvature", self.curvature.is_some()),
        ]
        .into_iter()
        .filter_map(|(k, set)| set.then_some(k))
        .collect()
    }

    /// What is wrong with this entry as a density (`as_density`) or a mask, if anything.
    fn problem(&self, as_density: bool) -> Option<String> {
        let sel = self.selectors();
        if as_density {
            if sel.len() != 1 || !["sphere", "box", "plane"].contains(&sel[0]) {
                return Some(format!(
                    "a [[layer.density]] needs exactly one region (sphere, box or plane), found {}",
                    list(&sel)
                ));
            }
            return match self.scale {
                Some(_) => None,
                None => Some("a [[layer.density]] needs a positive `scale` (the spacing multiplier)".into()),
            };
        }
        if sel.len() != 1 {
            return Some(format!(
                "a [[layer.mask]] needs exactly one of sphere, box, plane, vertex_color, texture, facing, curvature; found {}",
                list(&sel)
            ));
        }
        if self.scale.is_some() {
            return Some("`scale` belongs in [[layer.density]], not [[layer.mask]]".into());
        }
        if self.curvature.is_some() && !self.radius.is_some_and(|r| r > 0.0) {
            return Some("a curvature mask needs a positive `radius` (world units)".into());
        }
        None
    }
}

fn list(names: &[&str]) -> String {
    if names.is_empty() {
        "none".into()
    } else {
        names.join(", ")
    }
}

fn default_brush() -> String {
    "general".into()
}
fn default_length() -> f32 {
    3.0
}
fn default_size_variation() -> f32 {
    0.3
}
fn default_spacing_along() -> f32 {
    1.0
}
fn default_color() -> LayerColor {
    LayerColor::Reference
}
fn default_jitter() -> f32 {
    0.25
}
fn default_field_scale() -> f32 {
    0.04
}
fn default_group_size() -> f32 {
    4.0
}
fn default_dryness() -> f32 {
    0.5
}
/// Runout and pickup by default: enough to show on every stroke, as they do in the 1887 faces.
fn default_runout() -> f32 {
    0.3
}
fn default_pickup() -> f32 {
    0.25
}
fn default_accents() -> f32 {
    0.2
}
fn default_flow() -> FlowMode {
    FlowMode::CurvatureMin
}

fn default_kind() -> LayerKind {
    LayerKind::Paint
}

fn default_placement() -> LayerPlacement {
    LayerPlacement::Surface
}

/// A scene as loaded: its file (for resolving relative paths and locating errors), its text, and
/// which keys the command line overrode.
#[derive(Debug, Clone)]
pub struct Scene {
    /// The scene as read, with the command line's overrides applied.
    pub file: SceneFile,
    /// The scene file's path (`None` for a scene built in code, e.g. for a bare mesh).
    pub path: Option<PathBuf>,
    source: String,
    /// Key paths the command line set (`layer.2.size`), each with the `--set` or flag that did,
    /// in the order applied: errors at these keys name the option, not a line of the file.
    origins: Vec<(String, String)>,
}

/// What the command line changes in a scene: the `--set KEY=VALUE` overrides in order, then the
/// flags, which win over both the file and the `--set`s.
#[derive(Debug, Clone, Default)]
pub struct Overrides {
    /// `--set KEY=VALUE`s, in order.
    pub sets: Vec<String>,
    /// `--width`, `--height`, `--seed`.
    pub width: Option<u32>,
    /// `--height`.
    pub height: Option<u32>,
    /// `--seed`.
    pub seed: Option<u64>,
    /// `--up`: the camera's `up`.
    pub up: Option<UpAxis>,
    /// Flags that set a scene key, each as the `KEY=VALUE` it sets and the flag as typed
    /// (`("turntable.frames=12", "--frames 12")`), applied after the `--set`s; errors at the key
    /// name the flag.
    pub flags: Vec<(String, String)>,
}

impl Overrides {
    /// Only `--set`s.
    pub fn sets(sets: &[String]) -> Overrides {
        Overrides {
            sets: sets.to_vec(),
            ..Overrides::default()
        }
    }
}

/// What the CLI's INPUT is, by its extension (any case).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Input {
    /// A scene file (`.toml`).
    Scene,
    /// A bare mesh (`.obj`, `.gltf`, `.glb`).
    Mesh,
}

impl Input {
    /// The kind of `path`; any other extension (or none) is refused by name, never parsed as TOML.
    pub fn of(path: &Path) -> Result<Input> {
        let ext = path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
        match ext.as_deref() {
            Some("toml") => Ok(Input::Scene),
            Some("obj" | "gltf" | "glb") => Ok(Input::Mesh),
            other => Err(Error::Usage(format!(
                "{}: {}: expected a scene file (.toml) or a mesh (.obj, .gltf, .glb)",
                path.display(),
                match other {
                    Some(e) => format!("unsupported format `.{e}`"),
                    None => "no extension to tell its format".into(),
                }
            ))),
        }
    }
}

impl Scene {
    /// The default look for a bare mesh: fitted to a head's size, framed automatically, broad light.
    pub fn for_mesh(path: &Path, overrides: &Overrides) -> Result<Scene> {
        let file = SceneFile {
            seed: 0,
            width: default_width(),
            height: default_height(),
            camera: CameraSpec {
                up: UpAxis::Auto,
                ..CameraSpec::default()
            },
            meshes: vec![MeshSpec {
                path: Some(path.to_string_lossy().into_owned()),
                builtin: None,
                name: None,
                translate: [0.0; 3],
                rotate: [0.0; 3],
                scale: 1.0,
                fit: Some(MESH_FIT_HEIGHT),
                parts: Default::default(),
            }],
            lighting: LightingSpec {
                exposure: BARE_EXPOSURE,
                ..LightingSpec::default()
            },
            canvas: CanvasSpec::default(),
            shader: ShaderSpec::default(),
            palette: None,
            flesh: None,
            layers: default_layers(MESH_FIT_HEIGHT),
            guides: Vec::new(),
            turntable: TurntableSpec::default(),
        };
        let mut scene = Scene {
            file,
            path: None,
            source: String::new(),
            origins: Vec::new(),
        };
        scene.apply(overrides)?;
        scene.check()?;
        Ok(scene)
    }

    /// Reads, parses and checks a scene file, then applies `--set KEY=VALUE` overrides.
    pub fn load(path: &Path, sets: &[String]) -> Result<Scene> {
        Scene::load_with(path, &Overrides::sets(sets))
    }

    /// Reads and parses a scene file, applies the command line's overrides, and checks the result.
    pub fn load_with(path: &Path, overrides: &Overrides) -> Result<Scene> {
        let source = crate::input::read_text(path, crate::input::MAX_TEXT_BYTES).map_err(|e| Error::io(path, e))?;
        let mut scene = Scene::parse(&source, Some(path))?;
        scene.apply(overrides)?;
        scene.check()?;
        Ok(scene)
    }

    /// Parses scene text; `path` names the file in errors.
    pub fn parse(source: &str, path: Option<&Path>) -> Result<Scene> {
        let file: SceneFile = toml::from_str(source).map_err(|e| {
            let at = e.span().map(|s| s.start).unwrap_or(0);
            let table = table_header_at(source, at);
            Error::Scene {
                location: location(path, source, at),
                message: match key_before(source, at) {
                    Some(key) if vec3::is_count(e.message()) => {
                        explain(&format!("`{key}`: {}", e.message()), table.as_deref())
                    }
                    _ => explain(e.message(), table.as_deref()),
                },
            }
        })?;
        Ok(Scene {
            file,
            path: path.map(Path::to_path_buf),
            source: source.to_string(),
            origins: Vec::new(),
        })
    }

    /// The scene file's text as read (empty for a scene built in code).
    pub fn source(&self) -> &str {
        &self.source
    }

    /// Directory relative paths are resolved against.
    pub fn base_dir(&self) -> PathBuf {
        self.path
            .as_ref()
            .and_then(|p| p.parent())
            .map(Path::to_path_buf)
            .unwrap_or_else(|| PathBuf::from("."))
    }

    /// Resolves a path written in the scene.
    pub fn resolve(&self, relative: &str) -> PathBuf {
        self.base_dir().join(relative)
    }

    /// Where a key came from, e.g. `&[Key("layer"), Index(2), Key("parts")]`: the `--set` or flag
    /// that last set it (or a table above it), else `file:line:col` in the scene file, else the
    /// file alone.
    pub fn locate(&self, at: &[Seg]) -> String {
        let key = key_path(at);
        let overridden =
            self.origins.iter().rev().find(|(set, _)| {
                key == *set || key.strip_prefix(set.as_str()).is_some_and(|rest| rest.starts_with('.'))
            });
        if let Some((_, origin)) = overridden {
            return origin.clone();
        }
        let span = toml::de::DeTable::parse(&self.source).ok().and_then(|doc| {
            let mut value: Option<&toml::de::DeValue> = None;
            let mut table = Some(doc.get_ref());
            let mut span = None;
            for seg in at {
                let next = match (seg, table, value) {
                    (Seg::Key(k), Some(t), _) => t.get_key_value(*k).map(|(key, v)| (key.span(), v)),
                    (Seg::Index(i), _, Some(toml::de::DeValue::Array(a))) => a.get(*i).map(|v| (v.span(), v)),
                    _ => None,
                };
                let (s, v) = next?;
                span = Some(s);
                value = Some(v.get_ref());
                table = match v.get_ref() {
                    toml::de::DeValue::Table(t) => Some(t),
                    _ => None,
                };
            }
            span
        });
        match span {
            Some(s) => location(self.path.as_deref(), &self.source, s.start),
            None => match &self.path {
                Some(p) => p.display().to_string(),
                // A bare mesh's scene: its mesh file is what the user named.
                None => self
                    .file
                    .meshes
                    .iter()
                    .filter_map(|m| m.path.clone())
                    .next()
                    .unwrap_or_else(|| "scene".into()),
            },
        }
    }

    /// An error at a key of this scene.
    pub fn error(&self, at: &[Seg], message: impl Into<String>) -> Error {
        Error::Scene {
            location: self.locate(at),
            message: message.into(),
        }
    }

    /// The command line over the file: `--set`s in order, then the flags; each key it sets
    /// remembers the option, for errors.
    fn apply(&mut self, overrides: &Overrides) -> Result<()> {
        self.apply_sets(&overrides.sets)?;
        let mut flag = |key: &str, name: &str| self.origins.push((key.into(), name.into()));
        if let Some(w) = overrides.width {
            self.file.width = w;
            flag("width", "--width");
        }
        if let Some(h) = overrides.height {
            self.file.height = h;
            flag("height", "--height");
        }
        if let Some(s) = overrides.seed {
            self.file.seed = s;
            flag("seed", "--seed");
        }
        if let Some(up) = overrides.up {
            self.file.camera.up = up;
            flag("camera.up", "--up");
        }
        for (set, name) in &overrides.flags {
            self.apply_sets(std::slice::from_ref(set))?;
            if let Some(last) = self.origins.last_mut() {
                last.1 = name.clone();
            }
        }
        Ok(())
    }

    /// `--set` overrides: `seed=3`, `camera.fov=30`, `layer.skin.size=0.02` (a layer by name),
    /// `lighting.preset=short`. A value is TOML (`24`, `[0, 1, 0]`, `"a b"`) with nothing after
    /// it, or a bare word taken as a string (`short`, `#c08040`, `brush.png`).
    fn apply_sets(&mut self, sets: &[String]) -> Result<()> {
        let usage = |s: &str, why: &str| Error::Usage(format!("--set {}: {why}", escaped(s)));
        for set in sets {
            let Some((key, raw)) = set.split_once('=') else {
                return Err(usage(set, "expected KEY=VALUE"));
            };
            let value = set_value(raw).map_err(|why| usage(set, &why))?;
            let path: Vec<&str> = key.trim().split('.').collect();
            if path.iter().any(|p| p.is_empty()) {
                return Err(usage(set, "expected KEY, SECTION.KEY or layer.NAME.KEY"));
            }
            let mut table = toml::Table::try_from(&self.file).map_err(|e| usage(set, &e.to_string()))?;
            // The key path as errors name it, and the table an unknown key is reported in.
            let (at, place) = match path.as_slice() {
                ["layer", name, field] => {
                    let layers = table.get_mut("layer").and_then(|v| v.as_array_mut());
                    let found = layers.and_then(|ls| {
                        ls.iter_mut()
                            .enumerate()
                            .find(|(_, l)| l.get("name").and_then(|n| n.as_str()) == Some(name))
                    });
                    let Some((i, layer)) = found else {
                        let names: Vec<&str> = self.file.layers.iter().map(|l| l.name.as_str()).collect();
                        return Err(usage(
                            set,
                            &format!("no layer named `{name}` (layers: {})", names.join(", ")),
                        ));
                    };
                    let Some(layer) = layer.as_table_mut() else {
                        return Err(usage(set, &format!("layer `{name}` is not a table")));
                    };
                    layer.insert(field.to_string(), value);
                    (format!("layer.{i}.{field}"), Some("[[layer]]".to_string()))
                }
                [field] => {
                    table.insert(field.to_string(), value);
                    (field.to_string(), None)
                }
                [section, field] => {
                    let t = table
                        .entry(section.to_string())
                        .or_insert_with(|| toml::Value::Table(toml::Table::new()));
                    let Some(t) = t.as_table_mut() else {
                        let hint = if *section == "layer" {
                            "; a layer's key is layer.NAME.KEY"
                        } else {
                            ""
                        };
                        return Err(usage(set, &format!("`{section}` is not a table{hint}")));
                    };
                    t.insert(field.to_string(), value);
                    // An unknown section is itself the unknown key, at top level.
                    let place = SceneFile::SECTIONS.contains(section).then(|| format!("[{section}]"));
                    (format!("{section}.{field}"), place)
                }
                _ => return Err(usage(set, "expected KEY, SECTION.KEY or layer.NAME.KEY")),
            };
            self.file = table
                .try_into()
                .map_err(|e: toml::de::Error| usage(set, &explain(e.message(), place.as_deref())))?;
            self.origins.push((at, format!("--set {}", escaped(set))));
        }
        Ok(())
    }

    /// Every value serde cannot check: numbers finite and in range, directions non-zero, names
    /// known, the camera able to see. Each error names the key where the value came from.
    fn check(&self) -> Result<()> {
        let f = &self.file;
        let t = &f.turntable;
        let at = |k: &'static str| [Seg::Key("turntable"), Seg::Key(k)];
        if !(1..=MAX_FRAMES).contains(&t.frames) {
            return Err(self.error(
                &at("frames"),
                format!("frames must be 1..{MAX_FRAMES}, not {}", t.frames),
            ));
        }
        if !(1..=100).contains(&t.fps) {
            return Err(self.error(&at("fps"), format!("fps must be 1..100, not {}", t.fps)));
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
            self.at_most(&curve, g.curve.as_ref().map_or(0, Vec::len), MAX_CURVE_POINTS)?;
        }
        for (i, l) in f.layers.iter().enumerate() {
            for (kind, n) in [("density", l.density.len()), ("mask", l.masks.len())] {
                self.at_most(&[Seg::Key("layer"), Seg::Index(i), Seg::Key(kind)], n, MAX_SELECTORS)?;
            }
        }
        for (key, v) in [("width", f.width), ("height", f.height)] {
            if !(16..=16384).contains(&v) {
                return Err(self.error(&[Seg::Key(key)], format!("{key} must be 16..16384 pixels, not {v}")));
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
            for (key, value) in [("path", &m.path), ("name", &m.name)] {
                if value.as_deref().is_some_and(|v| v.trim().is_empty()) {
                    return Err(self.error(&at(key), format!("mesh {key} is empty: expected a {key}")));
                }
            }
            match (&m.path, &m.builtin) {
                (Some(_), None) | (None, Some(_)) => {}
                _ => {
                    return Err(self.error(
                        &[Seg::Key("mesh"), Seg::Index(i)],
                        "a [[mesh]] needs exactly one of `path` or `builtin`",
                    ));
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
        let shapes = [
            g.direction.is_some(),
            g.curve.is_some(),
            g.around.is_some(),
            g.from.is_some(),
            g.isolines.is_some(),
        ];
        if shapes.iter().filter(|s| **s).count() != 1 {
            return Err(self.error(
                &[Seg::Key("guide"), Seg::Index(i)],
                "a [[guide]] needs exactly one of `direction`, `curve`, `around`, `from` or `isolines`",
            ));
        }
        if let Some(d) = g.direction {
            self.direction(&at("direction"), d)?;
        }
        if let Some(curve) = &g.curve {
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
        for (k, p) in [("around", g.around), ("from", g.from)] {
            if let Some(p) = p {
                self.point(&at(k), p)?;
            }
        }
        self.number(&at("radius"), g.radius, Range::Within(0.0, WORLD_LIMIT))?;
        self.number(&at("falloff"), g.falloff, Range::Within(0.0, WORLD_LIMIT))?;
        // 100 pulls 200 times as hard as the most confident curvature: the field is all guide already.
        self.number(&at("weight"), g.weight, Range::Within(0.0, 100.0))
    }

    fn check_layer(&self, i: usize) -> Result<()> {
        let layers = &self.file.layers;
        let l = &layers[i];
        let at = |k: &'static str| [Seg::Key("layer"), Seg::Index(i), Seg::Key(k)];
        // `--set layer.NAME.KEY` and `--layer NAME` could not reach a blank name.
        if l.name.trim().is_empty() {
            return Err(self.error(
                &at("name"),
                "layer name is empty: expected a name (--set and --layer use it)",
            ));
        }
        if l.placement == LayerPlacement::Uv {
            return self.check_uv_layer(i);
        }
        if l.pattern.is_some() {
            return Err(self.error(&at("pattern"), "`pattern` needs `placement = \"uv\"`"));
        }
        if l.underpainting && l.kind != LayerKind::Paint {
            return Err(self.error(
                &at("underpainting"),
                "an underpainting lays strokes: kind must be \"paint\"",
            ));
        }
        if l.underpainting && !l.masks.is_empty() {
            return Err(self.error(
                &at("underpainting"),
                "an underpainting covers its parts: it takes no `[[layer.mask]]`",
            ));
        }
        match (l.amount, l.spacing) {
            (Some(0), _) => return Err(self.error(&at("amount"), "amount must be at least 1")),
            (Some(_), None) => {}
            (None, Some(s)) => self.number(&at("spacing"), s, Range::Positive(WORLD_LIMIT))?,
            _ => {
                return Err(self.error(
                    &[Seg::Key("layer"), Seg::Index(i)],
                    format!("layer `{}` needs exactly one of `amount` or `spacing`", l.name),
                ));
            }
        }
        // Stripes thin a blue-noise layer: 20 spacings apart along the flow keeps one stroke in 20.
        self.number(&at("spacing_along"), l.spacing_along, Range::Within(1.0, 20.0))?;
        if l.spacing_along > 1.0 && l.spacing.is_none() {
            return Err(self.error(&at("spacing_along"), "spacing_along needs `spacing`, not `amount`"));
        }
        let Some(size) = l.size else {
            return Err(self.error(
                &[Seg::Key("layer"), Seg::Index(i)],
                format!(
                    "missing key `size` in [[layer]] `{}`: a surface layer needs its stroke width",
                    l.name
                ),
            ));
        };
        self.number(&at("size"), size, Range::Positive(WORLD_LIMIT))?;
        // Longer strokes than 100 widths are lines, and their walk's cost grows with the length.
        self.number(&at("length"), l.length, Range::Within(0.5, 100.0))?;
        for (k, v) in [
            ("size_variation", l.size_variation),
            ("color_jitter", l.color_jitter),
            ("accents", l.accents),
            ("dryness", l.dryness),
            ("runout", l.runout),
            ("pickup", l.pickup),
            ("opacity", l.opacity),
        ] {
            self.number(&at(k), v, Range::Within(0.0, 1.0))?;
        }
        self.number(&at("thickness"), l.thickness, Range::Within(0.0, RELIEF_LIMIT))?;
        // A line field turns by at most a quarter turn either way: 100° is -80°.
        self.number(&at("angle"), l.angle, Range::Within(-90.0, 90.0))?;
        self.number(&at("group_turn"), l.group_turn, Range::Within(0.0, 90.0))?;
        self.number(&at("angle_jitter"), l.angle_jitter, Range::Within(0.0, 90.0))?;
        // A group narrower than a stroke turns strokes one by one, as `angle_jitter` does.
        self.number(&at("group_size"), l.group_size, Range::Within(1.0, 1000.0))?;
        if l.color == LayerColor::Field && l.field_colors.is_empty() {
            return Err(self.error(&at("field_colors"), "color = \"field\" needs `field_colors`"));
        }
        self.number(&at("field_scale"), l.field_scale, Range::Positive(WORLD_LIMIT))?;
        if let Some(mix) = &l.mix {
            let key = |k: &'static str| [Seg::Key("layer"), Seg::Index(i), Seg::Key("mix"), Seg::Key(k)];
            self.number(&key("amount"), mix.amount, Range::Within(0.0, 1.0))?;
            let bands = [
                ("light", &mix.light),
                ("halftone", &mix.halftone),
                ("shadow", &mix.shadow),
            ];
            let given = bands.iter().filter(|(_, b)| !b.is_empty()).count();
            for (name, band) in bands {
                if band.is_empty() && given > 0 {
                    return Err(self.error(
                        &key(name),
                        format!("a mix needs members in each of light, halftone and shadow: `{name}` has none"),
                    ));
                }
                if band.len() > MAX_MIX_MEMBERS {
                    return Err(self.error(
                        &key(name),
                        format!("{} members: a band holds at most {MAX_MIX_MEMBERS}", band.len()),
                    ));
                }
            }
        }
        for (kind, entries) in [("density", &l.density), ("mask", &l.masks)] {
            for (k, entry) in entries.iter().enumerate() {
                let here = [Seg::Key("layer"), Seg::Index(i), Seg::Key(kind), Seg::Index(k)];
                if let Some(p) = entry.problem(kind == "density") {
                    return Err(self.error(&here, p));
                }
                self.check_select(&here, entry)?;
            }
        }
        if layers[..i].iter().any(|o| o.name == l.name) {
            return Err(self.error(&at("name"), format!("two layers are named `{}`", l.name)));
        }
        Ok(())
    }

    /// A `placement = "uv"` layer: its pattern file, its opacity and thickness, and none of the
    /// keys that only surface particles use (each would be silently ignored).
    fn check_uv_layer(&self, i: usize) -> Result<()> {
        let layers = &self.file.layers;
        let l = &layers[i];
        let at = |k: &'static str| [Seg::Key("layer"), Seg::Index(i), Seg::Key(k)];
        let Some(pattern) = &l.pattern else {
            return Err(self.error(
                &at("placement"),
                format!(
                    "layer `{}` has placement = \"uv\" and needs `pattern`, a pattern layers file (impasto pattern --layers)",
                    l.name
                ),
            ));
        };
        if !pattern.ends_with(".toml") {
            return Err(self.error(
                &at("pattern"),
                "expected a pattern layers file (.toml, as `impasto pattern --layers` reads), stamped when the scene loads",
            ));
        }
        if l.kind != LayerKind::Paint {
            return Err(self.error(&at("kind"), "a uv layer paints its pattern: kind must be \"paint\""));
        }
        let surface_only = [
            ("amount", l.amount.is_some()),
            ("spacing", l.spacing.is_some()),
            ("size", l.size.is_some()),
            ("mix", l.mix.is_some()),
            ("density", !l.density.is_empty()),
            ("mask", !l.masks.is_empty()),
            ("field_colors", !l.field_colors.is_empty()),
            ("underpainting", l.underpainting),
        ];
        if let Some((key, _)) = surface_only.iter().find(|(_, given)| *given) {
            return Err(self.error(
                &at(key),
                format!("`{key}` is a surface layer's: a uv layer's strokes, colours and mask are its pattern's"),
            ));
        }
        if !matches!(l.color, LayerColor::Reference | LayerColor::Base) {
            return Err(self.error(
                &at("color"),
                "a uv layer paints its pattern's colours: color must be \"reference\" (lit) or \"base\" (unlit)",
            ));
        }
        self.number(&at("opacity"), l.opacity, Range::Within(0.0, 1.0))?;
        self.number(&at("thickness"), l.thickness, Range::Within(0.0, RELIEF_LIMIT))?;
        if layers[..i].iter().any(|o| o.name == l.name) {
            return Err(self.error(&at("name"), format!("two layers are named `{}`", l.name)));
        }
        Ok(())
    }

    /// The numbers of a density or mask entry at `at` (its kind was checked by `problem`).
    fn check_select(&self, at: &[Seg], s: &SelectSpec) -> Result<()> {
        let key = |keys: &[&'static str]| -> Vec<Seg> {
            at.iter().copied().chain(keys.iter().map(|k| Seg::Key(k))).collect()
        };
        if let Some(sphere) = &s.sphere {
            self.point(&key(&["sphere", "centre"]), sphere.centre)?;
            self.number(
                &key(&["sphere", "radius"]),
                sphere.radius,
                Range::Within(0.0, WORLD_LIMIT),
            )?;
        }
        if let Some(cuboid) = &s.cuboid {
            self.point(&key(&["box", "centre"]), cuboid.centre)?;
            for edge in cuboid.size {
                self.number(&key(&["box", "size"]), edge, Range::Within(0.0, WORLD_LIMIT))?;
            }
        }
        if let Some(plane) = &s.plane {
            self.point(&key(&["plane", "point"]), plane.point)?;
            self.direction(&key(&["plane", "normal"]), plane.normal)?;
        }
        if let Some(d) = s.facing {
            self.direction(&key(&["facing"]), d)?;
        }
        if let Some(f) = s.falloff {
            self.number(&key(&["falloff"]), f, Range::Within(0.0, WORLD_LIMIT))?;
        }
        if let Some(scale) = s.scale {
            // A hundredth of the spacing is ten thousand times the strokes there.
            self.number(&key(&["scale"]), scale, Range::Within(0.01, 100.0))?;
        }
        if let Some(r) = s.radius {
            self.number(&key(&["radius"]), r, Range::Positive(WORLD_LIMIT))?;
        }
        Ok(())
    }

    /// A number finite and within `range`, else an error at `at` naming its key.
    fn number(&self, at: &[Seg], value: f32, range: Range) -> Result<()> {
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
    fn point(&self, at: &[Seg], p: [f32; 3]) -> Result<Vec3> {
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
    fn direction(&self, at: &[Seg], d: [f32; 3]) -> Result<()> {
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

/// What is wrong with a camera at `eye` looking at `target` with `up`, if anything: at its target
/// it looks nowhere, and along `up` its image has no "right" (within 0.5°, where the view turns
/// about the axis at the slightest change).
pub fn view_problem(eye: Vec3, target: Vec3, up: Vec3) -> Option<String> {
    let view = target - eye;
    let scale = eye.abs().max(target.abs()).max_element().max(1.0);
    let Some(dir) = view.try_normalize().filter(|_| view.length() > 1e-6 * scale) else {
        return Some("the camera position is at its target: it looks nowhere".into());
    };
    (dir.cross(up).length() < 0.5f32.to_radians().sin()).then(|| {
        "the camera looks along the up axis, which leaves the image no \"right\": tilt it, or set camera.up to another axis".into()
    })
}

/// Coordinates and positions beyond ±1e6 world units: there an f32 keeps steps of 0.06, coarser
/// than a stroke on a model of any size that fits the frame.
const WORLD_LIMIT: f32 = 1e6;
/// A mesh's `scale`: a millionfold (kilometres to millimetres) is the most a mesh can need.
const SCALE_LIMIT: f32 = 1e6;
/// Paint `thickness` and canvas `weave`: at 10 (ten times the default stroke) the relief
/// is nearly vertical at every ridge (slopes of 16 per pixel).
const RELIEF_LIMIT: f32 = 10.0;
/// Light colours, intensities and the exposure: 100 is 70 times the brightest preset key (1.5).
const LIGHT_LIMIT: f32 = 100.0;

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

/// The range a scene number must lie in, ends included.
#[derive(Debug, Clone, Copy)]
enum Range {
    Within(f32, f32),
    /// Above zero, at most this.
    Positive(f32),
}

/// Height bare meshes are fitted to: a head's, so the default layers' sizes suit them.
pub const MESH_FIT_HEIGHT: f32 = 0.25;

/// The bare-mesh layers' `spacing_along`: hatches side by side in stripes. On a 5° turntable of
/// LeePerrySmith.glb at 480 × 600 the share of pixels keeping their stroke is 72% at 1, 76% at 2
/// and 78% at 3, and the painting's frame-to-frame difference falls from 0.039 to 0.036.
const BARE_SPACING_ALONG: f32 = 3.0;

/// A bare mesh's exposure: the default portrait's. At 1 the flesh's lights clip in the broad light,
/// flattening their values: the face's value step on LeePerrySmith.glb is 0.037 at 1, 0.042 at 0.75.
const BARE_EXPOSURE: f32 = 0.75;

/// The default layers for a bare mesh, scaled to its size (`extent` = bounding-box height).
pub fn default_layers(extent: f32) -> Vec<LayerSpec> {
    let s = extent / 0.25;
    let layer =
        |name: &str, brush: &str, spacing: f32, size: f32, length: f32, jitter: f32, thickness: f32| LayerSpec {
            name: name.into(),
            kind: LayerKind::Paint,
            placement: LayerPlacement::Surface,
            pattern: None,
            brush: brush.into(),
            parts: Vec::new(),
            amount: None,
            spacing: Some(spacing * s),
            spacing_along: BARE_SPACING_ALONG,
            size: Some(size * s),
            length,
            size_variation: 0.3,
            color: LayerColor::Reference,
            color_jitter: jitter,
            accents: default_accents(),
            field_colors: Vec::new(),
            field_scale: default_field_scale(),
            mix: None,
            dryness: default_dryness(),
            runout: default_runout(),
            pickup: default_pickup(),
            thickness,
            opacity: 1.0,
            flow: FlowMode::CurvatureMin,
            angle: 0.0,
            group_turn: 0.0,
            group_size: default_group_size(),
            angle_jitter: 0.0,
            density: Vec::new(),
            masks: Vec::new(),
            underpainting: false,
        };
    // Long hatches as on the default portrait's face, a third broader: a bare head is framed to
    // fill 80% of the frame, so its face is wider in pixels (774 px on LeePerrySmith.glb at
    // 1024 × 1280 against the portrait's 356), and the median visible stroke, 1/16 of it, longer.
    // Their colour jitter is the portrait's (0.07 at most): it turns hue four times as far as value
    // (0.9 rad against 0.22 of the value per unit), so the painter's mix breaks the colour instead;
    // on LeePerrySmith.glb (flesh mix amount 0.7) the face's hue step is 6.8° at 0.25–0.45, 6.0° at
    // 0.05–0.07. The base's strokes, half the face's visible ones, are 5 widths long: at 4.5 the
    // median visible skin stroke on LeePerrySmith.glb is 48.3 px, under 1/16 of its face's 774 px;
    // at 5, 51.7 px.
    //
    // Their strokes lie in groups that turn together from the form, the base 40° one way and the
    // mid layer 45° the other across the underpainting, which follows the form (turned in groups
    // of 4 widths by up to 40° it left 3.0% of snowden.obj's face bare, 1.8% unturned), and the lights 70°
    // across, as the 1887 face is hatched: on LeePerrySmith.glb at 800 × 1000 the face's coherence
    // (`impasto measure`) reads 0.48 (0.76 with every stroke along the form), on snowden.obj 0.45
    // (0.74). Groups of 8–12 widths, a stroke long, left it at 0.51–0.58 once the stripes covered
    // the face. Lights 6 widths long read less as straws but took the median visible skin stroke
    // on LeePerrySmith.glb to 45.5 px, under the 48.4 px of a hatch.
    // Under them, an underpainting in broad, thin strokes 1.6 times the base's width: without it
    // 18–25% of a bare head showed the smooth base between the hatches, with it and the stripes'
    // cover (particles::stripes) 0.2–0.7% at 800 × 1000. The mid and light hatches, thin strokes
    // over the base, lie 0.009 and 0.016 apart: covering, at 0.0054 and 0.0078 they took three
    // and five times their strokes and the 5° turntable of LeePerrySmith.glb at 480 × 600 kept
    // 79.6% of its pixels on their stroke (80.8% at 0.009 and 0.016).
    let turned = |l: LayerSpec, angle: f32, group_turn: f32, group_size: f32| LayerSpec {
        angle,
        group_turn,
        group_size,
        angle_jitter: 6.0,
        ..l
    };
    let under = LayerSpec {
        underpainting: true,
        ..layer("underpainting", "general", 0.0055, 0.008, 4.0, 0.03, 0.4)
    };
    vec![
        under,
        turned(
            layer("base", "general", 0.004, 0.005, 5.0, 0.035, 0.8),
            -40.0,
            45.0,
            4.0,
        ),
        turned(layer("mid", "long", 0.009, 0.004, 10.5, 0.04, 1.0), 45.0, 35.0, 4.0),
        turned(
            layer("lights", "long", 0.016, 0.0029, 11.0, 0.045, 1.3),
            -70.0,
            25.0,
            6.0,
        ),
    ]
}

/// `layer.2.size` for `[Key("layer"), Index(2), Key("size")]`: how overridden keys are remembered.
fn key_path(at: &[Seg]) -> String {
    let segs: Vec<String> = at
        .iter()
        .map(|s| match s {
            Seg::Key(k) => k.to_string(),
            Seg::Index(i) => i.to_string(),
        })
        .collect();
    segs.join(".")
}

/// The key an error is about, as its message names it: `size`, or `curve[2]` for an element.
fn key_name(at: &[Seg]) -> String {
    match at {
        [.., Seg::Key(k), Seg::Index(i)] => format!("{k}[{i}]"),
        [.., Seg::Key(k)] => k.to_string(),
        _ => "value".into(),
    }
}

fn show_vector(v: [f32; 3]) -> String {
    format!("[{}, {}, {}]", v[0], v[1], v[2])
}

/// A `--set` value: one whole TOML value with nothing after it (`24`, `[0, 1, 0]`, `"a b"`,
/// `nan`), or a bare word, which is a string (`short`, `#c08040`, `../brush.png`). A word that
/// starts like a number or an array but is not one (`24x`) is an error, as is trailing text
/// (`24 # x`, a newline and a second key).
fn set_value(raw: &str) -> std::result::Result<toml::Value, String> {
    let error = match raw.parse::<toml::Value>() {
        Ok(v) => return Ok(v),
        Err(e) => e,
    };
    let numeric = raw
        .trim_start_matches(['+', '-', '.'])
        .starts_with(|c: char| c.is_ascii_digit());
    let structured = raw.starts_with(['[', '{', '"', '\'']);
    let word = !raw.chars().any(|c| c.is_whitespace() || c.is_control());
    if !raw.is_empty() && !numeric && !structured && word {
        return Ok(toml::Value::String(raw.to_string()));
    }
    if raw.is_empty() {
        return Err("no value after `=`".into());
    }
    let start = error.span().map_or(0, |s| s.start).min(raw.len());
    let rest = raw.get(start..).unwrap_or("").trim();
    if error.message().contains("expected nothing") && start > 0 && !rest.is_empty() {
        return Err(format!("unexpected `{}` after the value", escaped(rest)));
    }
    Err(format!(
        "`{}` is not a value ({}): write a number, true or false, an array [..], or a word; quote text with spaces as \"a b\"",
        escaped(raw),
        error.message().trim()
    ))
}

/// `s` with control characters escaped, so an error stays on one line.
fn escaped(s: &str) -> String {
    s.chars()
        .map(|c| {
            if c.is_control() {
                c.escape_default().to_string()
            } else {
                c.to_string()
            }
        })
        .collect()
}

/// A step in a key path, for locating errors.
#[derive(Debug, Clone, Copy)]
pub enum Seg {
    /// A table key.
    Key(&'static str),
    /// An entry of an array of tables.
    Index(usize),
}

/// Three-number keys (`translate`, `direction`, `centre`, curve points, ...). toml 1.2 forwards
/// `deserialize_tuple` to `visit_seq` and never checks that the visitor took every element;
/// serde's `[f32; 3]` takes three, so `[0, 0, 0, 0]` silently lost its fourth number. These read
/// the whole array and refuse any length but 3.
mod vec3 {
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

    pub fn exact<'de, D: Deserializer<'de>>(d: D) -> Result<[f32; 3], D::Error> {
        three(Vec::deserialize(d)?)
    }

    /// Exactly two numbers (`[shader] levels`): serde's own array takes the first two of more.
    pub fn pair<'de, D: Deserializer<'de>>(d: D) -> Result<[f32; 2], D::Error> {
        counted(Vec::deserialize(d)?)
    }

    pub fn option<'de, D: Deserializer<'de>>(d: D) -> Result<Option<[f32; 3]>, D::Error> {
        Option::<Vec<f32>>::deserialize(d)?.map(three).transpose()
    }

    pub fn option_list<'de, D: Deserializer<'de>>(d: D) -> Result<Option<Vec<[f32; 3]>>, D::Error> {
        let Some(points) = Option::<Vec<Vec<f32>>>::deserialize(d)? else {
            return Ok(None);
        };
        points.into_iter().map(three).collect::<Result<_, _>>().map(Some)
    }
}

/// The key whose value holds `offset`: the nearest `KEY =` before it with only array or table
/// openings between (a curve point's key is the `curve` that opens its array, lines above).
fn key_before(source: &str, offset: usize) -> Option<&str> {
    let before = &source[..offset.min(source.len())];
    let mut depth = 0i32;
    for (i, c) in before.char_indices().rev() {
        match c {
            ']' | '}' => depth += 1,
            '[' | '{' => depth -= 1,
            '=' if depth <= 0 => {
                let key = before[..i].trim_end();
                // Past the last character that is not of a key, however many bytes it takes.
                let start = key
                    .char_indices()
                    .rfind(|&(_, c)| !(c.is_alphanumeric() || "_-.\"".contains(c)))
                    .map_or(0, |(n, c)| n + c.len_utf8());
                return Some(&key[start..]).filter(|k| !k.is_empty());
            }
            _ => {}
        }
    }
    None
}

/// `file:line:column` of byte `offset` in `source` (`scene` when there is no file).
pub(crate) fn location(path: Option<&Path>, source: &str, offset: usize) -> String {
    let before = &source[..offset.min(source.len())];
    let line = before.matches('\n').count() + 1;
    let col = before.rsplit('\n').next().map(|l| l.chars().count()).unwrap_or(0) + 1;
    let file = path.map(|p| p.display().to_string()).unwrap_or_else(|| "scene".into());
    format!("{file}:{line}:{col}")
}

/// The `[table]` or `[[array]]` header that governs `offset`, if any: the header on its line
/// (a missing key is reported at its table's header) or the last one above. Lines that open
/// with `[` inside a multi-line array (`[0.0, 1.0, 0.0],`) are not headers.
fn table_header_at(source: &str, offset: usize) -> Option<String> {
    let offset = offset.min(source.len());
    let end = source[offset..].find('\n').map_or(source.len(), |n| offset + n);
    source[..end]
        .lines()
        .rev()
        .map(str::trim)
        .find(|l| {
            l.trim_start_matches('[')
                .trim_start()
                .starts_with(|c: char| c.is_alphabetic() || c == '_' || c == '"')
                && l.starts_with('[')
        })
        .map(|l| l.split(']').next().unwrap_or(l).to_string() + if l.starts_with("[[") { "]]" } else { "]" })
}

/// Turns serde's "unknown field `sise`, expected one of `a`, `b`" into "unknown key `sise` in [[layer]]; did you mean `size`?".
fn explain(message: &str, table: Option<&str>) -> String {
    let message = message.trim();
    let place = table
        .map(|t| format!(" in {t}"))
        .unwrap_or_else(|| " at top level".into());
    if let Some(rest) = message.strip_prefix("unknown field `") {
        let (key, tail) = rest.split_once('`').unwrap_or((rest, ""));
        let expected: Vec<&str> = tail.split('`').skip(1).step_by(2).collect();
        let best = expected
            .iter()
            .min_by_key(|e| edit_distance(key, e))
            .filter(|e| edit_distance(key, e) <= 2.max(key.len() / 3));
        return match best {
            Some(b) => format!("unknown key `{key}`{place}; did you mean `{b}`?"),
            None => format!("unknown key `{key}`{place}; expected one of {}", expected.join(", ")),
        };
    }
    if message.starts_with("missing field") {
        return format!("{}{place}", message.replacen("missing field", "missing key", 1));
    }
    format!("{message}{place}")
}

fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut prev = row[0];
        row[0] = i + 1;
        for (j, cb) in b.iter().enumerate() {
            let cur = row[j + 1];
            row[j + 1] = (prev + (ca != *cb) as usize).min(row[j] + 1).min(cur + 1);
            prev = cur;
        }
    }
    row[b.len()]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn edit_distance_counts_edits() {
        assert_eq!(edit_distance("sise", "size"), 1);
        assert_eq!(edit_distance("", "abc"), 3);
        assert_eq!(edit_distance("flaw", "lawn"), 2);
    }

    #[test]
    fn explains_unknown_fields() {
        let m = explain(
            "unknown field `sise`, expected one of `name`, `size`, `spacing`",
            Some("[[layer]]"),
        );
        assert_eq!(m, "unknown key `sise` in [[layer]]; did you mean `size`?");
    }

    #[test]
    fn finds_the_governing_header() {
        let src = "seed = 1\n[[mesh]]\nbuiltin = \"head\"\n[[layer]]\ncurve = [\n  [0, 0, 0],\n]\n";
        assert_eq!(table_header_at(src, src.len()), Some("[[layer]]".into()));
        assert_eq!(table_header_at(src, 3), None);
        // A missing key is reported at its table's header: that table, not the one above.
        let layer = src.find("[[layer]]").unwrap();
        assert_eq!(table_header_at(src, layer), Some("[[layer]]".into()));
        assert_eq!(table_header_at(src, layer - 1), Some("[[mesh]]".into()));
    }
}
