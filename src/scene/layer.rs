//! A `[[layer]]` as serde reads it, with its defaults, and its mix.

use serde::{Deserialize, Serialize};

use super::schema::one;
use super::select::{DensitySpec, MaskSpec};
use crate::vocab::{FlowMode, LayerColor, LayerKind, LayerPlacement, Srgb};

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
pub(super) const MAX_MIX_MEMBERS: usize = 64;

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
    pub density: Vec<DensitySpec>,
    /// Where the layer lays paint (`[[layer.mask]]`), multiplied together; soft masks thin strokes out.
    #[serde(default, rename = "mask", skip_serializing_if = "Vec::is_empty")]
    pub masks: Vec<MaskSpec>,
    /// The ground the other layers are painted on: broad strokes over the whole of its parts, all
    /// loaded (none dry), unmasked, so what shows between the strokes above is paint.
    #[serde(default)]
    pub underpainting: bool,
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
pub(super) fn default_field_scale() -> f32 {
    0.04
}
pub(super) fn default_group_size() -> f32 {
    4.0
}
pub(super) fn default_dryness() -> f32 {
    0.5
}
/// Runout and pickup by default: enough to show on every stroke, as they do in the 1887 faces.
pub(super) fn default_runout() -> f32 {
    0.3
}
pub(super) fn default_pickup() -> f32 {
    0.25
}
pub(super) fn default_accents() -> f32 {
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
