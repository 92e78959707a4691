//! The `[lighting]` blocks: each light and the environment as a scene writes them, the presets
//! written as the same blocks (so `impasto lights PRESET` prints what a user can paste and edit),
//! and their checks.
//!
//! Every position is in the **rig frame**: its origin is the camera's target (the centre of the
//! framed head), x points to the side of the face turned toward the camera (camera-right when the
//! face turns to camera-left, as in the default portrait; `mirror` flips it), y is the world's up
//! and z points from the head toward the camera, level with the ground. One unit is the model's
//! radius (half its bounding box's diagonal). A preset therefore lights a head the same way
//! whatever its pose, its size and its units.
//!
//! Every intensity is an irradiance at the head's centre, facing the light: 1 lights a white
//! surface there to white. A point, spot or area light falls off with the square of the
//! distance from there; an environment's intensity is what a uniform one gives an open surface.

use serde::{Deserialize, Serialize};

use super::checks::{LIGHT_LIMIT, Range};
use super::schema::{one, vec3, white};
use super::{LightingSpec, Scene, Seg};
use crate::error::Result;
use crate::vocab::{EnvironmentKind, LightKind, Preset};

/// A light (`[[lighting.light]]`). Which keys it takes depends on its `kind`; a key another kind
/// takes is refused by name.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LightSpec {
    /// `directional`, `point`, `spot`, `rect` or `disk`.
    #[serde(default = "directional")]
    pub kind: LightKind,
    /// Directional: from the head toward the light, rig frame.
    #[serde(default, deserialize_with = "vec3::option", skip_serializing_if = "Option::is_none")]
    pub direction: Option<[f32; 3]>,
    /// Point, spot, rect and disk: where the light is, rig frame (model radii).
    #[serde(default, deserialize_with = "vec3::option", skip_serializing_if = "Option::is_none")]
    pub position: Option<[f32; 3]>,
    /// Spot, rect and disk: the point they aim at, rig frame (default the head's centre, `[0, 0, 0]`).
    #[serde(default, deserialize_with = "vec3::option", skip_serializing_if = "Option::is_none")]
    pub target: Option<[f32; 3]>,
    /// Linear RGB colour.
    #[serde(default = "white", deserialize_with = "vec3::exact")]
    pub color: [f32; 3],
    /// Multiplies the colour: the irradiance at the head's centre.
    #[serde(default = "one")]
    pub intensity: f32,
    /// Directional: angular radius in degrees (default 12; 0 = hard shadows).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub size: Option<f32>,
    /// Spot: the cone's half-angle in degrees (default 30).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub angle: Option<f32>,
    /// Spot: the share of the cone's angle, at its edge, over which the light fades (default 0.25).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub falloff: Option<f32>,
    /// Rect: width in model radii (default 1).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub width: Option<f32>,
    /// Rect: height in model radii (default 1).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub height: Option<f32>,
    /// Disk: radius in model radii (default 0.5).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub radius: Option<f32>,
}

fn directional() -> LightKind {
    LightKind::Directional
}

/// The defaults of the optional keys, as the resolved lights read them.
impl LightSpec {
    /// Directional angular radius, degrees.
    pub const SIZE: f32 = 12.0;
    /// Spot half-angle, degrees.
    pub const ANGLE: f32 = 30.0;
    /// Spot fade, a share of the angle.
    pub const FALLOFF: f32 = 0.25;
    /// Rect sides, model radii.
    pub const SIDE: f32 = 1.0;
    /// Disk radius, model radii.
    pub const RADIUS: f32 = 0.5;

    /// The keys `kind` takes besides `kind`, `color` and `intensity`.
    fn keys(kind: LightKind) -> &'static [&'static str] {
        match kind {
            LightKind::Directional => &["direction", "size"],
            LightKind::Point => &["position"],
            LightKind::Spot => &["position", "target", "angle", "falloff"],
            LightKind::Rect => &["position", "target", "width", "height"],
            LightKind::Disk => &["position", "target", "radius"],
        }
    }

    /// The optional keys that are set, by name.
    fn set_keys(&self) -> Vec<&'static str> {
        let set = [
            ("direction", self.direction.is_some()),
            ("position", self.position.is_some()),
            ("target", self.target.is_some()),
            ("size", self.size.is_some()),
            ("angle", self.angle.is_some()),
            ("falloff", self.falloff.is_some()),
            ("width", self.width.is_some()),
            ("height", self.height.is_some()),
            ("radius", self.radius.is_some()),
        ];
        set.into_iter().filter(|(_, on)| *on).map(|(k, _)| k).collect()
    }

    /// A light of `kind` at `position` aimed at the head's centre, colour × intensity.
    fn at(kind: LightKind, position: [f32; 3], color: [f32; 3], intensity: f32) -> LightSpec {
        LightSpec {
            kind,
            direction: None,
            position: Some(position),
            target: None,
            color,
            intensity,
            size: None,
            angle: None,
            falloff: None,
            width: None,
            height: None,
            radius: None,
        }
    }

    /// A square softbox of side `side`.
    fn rect(position: [f32; 3], side: f32, color: [f32; 3], intensity: f32) -> LightSpec {
        LightSpec {
            width: Some(side),
            height: Some(side),
            ..LightSpec::at(LightKind::Rect, position, color, intensity)
        }
    }

    /// A round softbox of radius `radius`.
    fn disk(position: [f32; 3], radius: f32, color: [f32; 3], intensity: f32) -> LightSpec {
        LightSpec {
            radius: Some(radius),
            ..LightSpec::at(LightKind::Disk, position, color, intensity)
        }
    }
}

/// The environment (`[lighting.environment]`): light from every direction, darkened where the
/// model occludes its own sky. Its colours are irradiances, as a light's intensity is.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EnvironmentSpec {
    /// `uniform`, `gradient` or `image`.
    #[serde(default = "gradient")]
    pub kind: EnvironmentKind,
    /// Uniform: the colour from every direction.
    #[serde(default, deserialize_with = "vec3::option", skip_serializing_if = "Option::is_none")]
    pub color: Option<[f32; 3]>,
    /// Gradient: straight up.
    #[serde(default, deserialize_with = "vec3::option", skip_serializing_if = "Option::is_none")]
    pub zenith: Option<[f32; 3]>,
    /// Gradient: at the horizon.
    #[serde(default, deserialize_with = "vec3::option", skip_serializing_if = "Option::is_none")]
    pub horizon: Option<[f32; 3]>,
    /// Gradient: below the horizon.
    #[serde(default, deserialize_with = "vec3::option", skip_serializing_if = "Option::is_none")]
    pub ground: Option<[f32; 3]>,
    /// Image: an equirectangular PNG (sRGB) or EXR (linear), relative to the scene file; its
    /// centre column is straight ahead of the camera, its top row straight up.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub image: Option<String>,
    /// Image: turns it about the up axis, degrees (positive turns its centre toward camera-right).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rotate: Option<f32>,
    /// Multiplies every colour (or the image).
    #[serde(default = "one")]
    pub intensity: f32,
}

fn gradient() -> EnvironmentKind {
    EnvironmentKind::Gradient
}

impl EnvironmentSpec {
    /// Uniform colour by default.
    pub const COLOR: [f32; 3] = [0.25, 0.25, 0.25];
    /// Gradient colours by default: a grey-blue sky, a neutral horizon, a dark warm floor.
    pub const ZENITH: [f32; 3] = [0.22, 0.26, 0.32];
    /// See `ZENITH`.
    pub const HORIZON: [f32; 3] = [0.17, 0.18, 0.2];
    /// See `ZENITH`.
    pub const GROUND: [f32; 3] = [0.09, 0.08, 0.065];

    /// A gradient sky, its colours scaled by `intensity`.
    pub fn sky(intensity: f32) -> EnvironmentSpec {
        EnvironmentSpec {
            kind: EnvironmentKind::Gradient,
            color: None,
            zenith: Some(Self::ZENITH),
            horizon: Some(Self::HORIZON),
            ground: Some(Self::GROUND),
            image: None,
            rotate: None,
            intensity,
        }
    }

    /// The keys `kind` takes besides `kind` and `intensity`.
    fn keys(kind: EnvironmentKind) -> &'static [&'static str] {
        match kind {
            EnvironmentKind::Uniform => &["color"],
            EnvironmentKind::Gradient => &["zenith", "horizon", "ground"],
            EnvironmentKind::Image => &["image", "rotate"],
        }
    }
}

impl Default for EnvironmentSpec {
    fn default() -> Self {
        EnvironmentSpec::sky(1.0)
    }
}

const WARM: [f32; 3] = [1.0, 0.9, 0.75];
const COOL: [f32; 3] = [0.6, 0.7, 0.9];

/// A preset's lights and environment, as scene blocks. x is the broad side of the face (see the
/// module's header): a broad key is at +x, a short key at −x. The key-to-fill ratios (about 12:1
/// broad and short) put the face's two halves 0.55 and 1.6 apart in mean luminance on the
/// built-in head (issue 16 asks for ≤ 0.75 and ≥ 1.33).
pub fn preset(preset: Preset) -> (Vec<LightSpec>, EnvironmentSpec) {
    match preset {
        // The thesis's four area lights: a key on the broad side, a second lower key, a weak
        // cool fill opposite and a rim behind on the key's side.
        Preset::Broad => (
            vec![
                LightSpec::rect([2.6, 1.5, 2.0], 1.2, WARM, 1.6),
                LightSpec::disk([1.8, -0.4, 2.6], 0.6, WARM, 0.25),
                LightSpec::disk([-2.8, 0.3, 1.8], 0.8, COOL, 0.12),
                LightSpec::rect([2.0, 1.2, -2.6], 1.0, WARM, 0.4),
            ],
            EnvironmentSpec::sky(0.6),
        ),
        // A key on the side turned away, a second lower key there, a weak fill.
        Preset::Short => (
            vec![
                LightSpec::rect([-2.6, 1.5, 1.6], 1.2, WARM, 1.7),
                LightSpec::disk([-2.2, -0.5, 2.0], 0.6, WARM, 0.3),
                LightSpec::disk([2.8, 0.2, 2.0], 0.8, COOL, 0.1),
            ],
            EnvironmentSpec::sky(0.6),
        ),
        // Two large lights behind, a low fill in front: the face mostly in shadow, its
        // silhouette rimmed.
        Preset::Back => (
            vec![
                LightSpec::rect([2.4, 0.8, -2.2], 2.2, WARM, 2.0),
                LightSpec::rect([-2.4, 0.8, -2.2], 2.2, WARM, 1.8),
                LightSpec::disk([0.3, -0.4, 3.2], 0.8, COOL, 0.1),
            ],
            EnvironmentSpec::sky(0.5),
        ),
        // A key high above the camera (a small shadow under the nose), a reflector below.
        Preset::Butterfly => (
            vec![
                LightSpec::disk([0.0, 2.8, 2.4], 0.6, WARM, 1.6),
                LightSpec::disk([0.0, -1.8, 2.6], 0.8, WARM, 0.25),
            ],
            EnvironmentSpec::sky(0.8),
        ),
        // The studio's four: a spot key on the broad side, a fill opposite, a hair light above
        // behind, and a background light low behind the head that rims its back.
        Preset::Studio => (
            vec![
                LightSpec {
                    angle: Some(30.0),
                    falloff: Some(0.3),
                    ..LightSpec::at(LightKind::Spot, [2.2, 1.8, 2.4], WARM, 1.5)
                },
                LightSpec::disk([-2.8, 0.2, 2.2], 0.8, COOL, 0.3),
                LightSpec::rect([-0.6, 3.0, -1.6], 0.8, WARM, 0.9),
                LightSpec {
                    angle: Some(40.0),
                    target: Some([0.0, 0.2, 0.0]),
                    ..LightSpec::at(LightKind::Spot, [0.8, -1.2, -2.4], WARM, 0.5)
                },
            ],
            EnvironmentSpec::sky(0.7),
        ),
        Preset::Bare => (Vec::new(), EnvironmentSpec::sky(1.2)),
    }
}

/// `impasto lights PRESET`: the preset as TOML a scene can take in its place.
pub fn preset_toml(p: Preset) -> String {
    #[derive(Serialize)]
    struct Lighting {
        preset: Preset,
        mirror: bool,
        exposure: f32,
        environment: EnvironmentSpec,
        light: Vec<LightSpec>,
    }
    #[derive(Serialize)]
    struct Printed {
        lighting: Lighting,
    }
    let (light, environment) = preset(p);
    // A preset renders with the defaults of the keys beside it; printed, so a paste changes nothing.
    let LightingSpec { mirror, exposure, .. } = LightingSpec::default();
    let printed = Printed {
        lighting: Lighting {
            preset: Preset::Bare,
            mirror,
            exposure,
            environment,
            light,
        },
    };
    let body = toml::to_string(&printed).expect("lights serialise");
    format!(
        "# The `{p}` lighting preset as explicit lights: paste into a scene in place of its [lighting].\n\
         # Positions are in the rig frame: origin the head's centre, x toward the side of the face turned\n\
         # to the camera, y up, z toward the camera; one unit is the model's radius. Intensities are\n\
         # irradiances at the head's centre.\n{body}"
    )
}

impl Scene {
    /// Lights and the environment: each key in range and taken by its kind.
    pub(super) fn check_lighting(&self) -> Result<()> {
        let l = &self.file.lighting;
        self.number(
            &[Seg::Key("lighting"), Seg::Key("exposure")],
            l.exposure,
            Range::Within(0.0, LIGHT_LIMIT),
        )?;
        for (i, light) in l.lights.iter().enumerate() {
            let at = |k: &'static str| [Seg::Key("lighting"), Seg::Key("light"), Seg::Index(i), Seg::Key(k)];
            let takes = LightSpec::keys(light.kind);
            if let Some(k) = light.set_keys().into_iter().find(|k| !takes.contains(k)) {
                return Err(self.error(
                    &at(k),
                    format!(
                        "a {} light takes no `{k}` (it takes {})",
                        light.kind,
                        takes.iter().map(|t| format!("`{t}`")).collect::<Vec<_>>().join(", ")
                    ),
                ));
            }
            let needs = if light.kind == LightKind::Directional {
                "direction"
            } else {
                "position"
            };
            let required = match needs {
                "direction" => light.direction,
                _ => light.position,
            };
            let Some(required) = required else {
                return Err(self.error(
                    &[Seg::Key("lighting"), Seg::Key("light"), Seg::Index(i)],
                    format!("a {} light needs a `{needs}`", light.kind),
                ));
            };
            if needs == "direction" {
                self.direction(&at("direction"), required)?;
            } else {
                let p = self.point(&at("position"), required)?;
                let t = light.target.map(|t| self.point(&at("target"), t)).transpose()?;
                if p.distance(t.unwrap_or_default()) < 1e-3 {
                    let key = if light.target.is_some() { "target" } else { "position" };
                    return Err(self.error(
                        &at(key),
                        "a light's position and target coincide: it needs a distance to fall off over and a way to face",
                    ));
                }
            }
            for c in light.color {
                self.number(&at("color"), c, Range::Within(0.0, LIGHT_LIMIT))?;
            }
            self.number(&at("intensity"), light.intensity, Range::Within(0.0, LIGHT_LIMIT))?;
            // An angular radius of 90° already spreads the light over the whole hemisphere.
            if let Some(s) = light.size {
                self.number(&at("size"), s, Range::Within(0.0, 90.0))?;
            }
            if let Some(a) = light.angle {
                self.number(&at("angle"), a, Range::Positive(90.0))?;
            }
            if let Some(f) = light.falloff {
                self.number(&at("falloff"), f, Range::Within(0.0, 1.0))?;
            }
            // 100 model radii is a wall of light round the head; any larger is a sky.
            for (k, v) in [
                ("width", light.width),
                ("height", light.height),
                ("radius", light.radius),
            ] {
                if let Some(v) = v {
                    self.number(&at(k), v, Range::Positive(100.0))?;
                }
            }
        }
        if let Some(env) = &l.environment {
            let at = |k: &'static str| [Seg::Key("lighting"), Seg::Key("environment"), Seg::Key(k)];
            let set = [
                ("color", env.color.is_some()),
                ("zenith", env.zenith.is_some()),
                ("horizon", env.horizon.is_some()),
                ("ground", env.ground.is_some()),
                ("image", env.image.is_some()),
                ("rotate", env.rotate.is_some()),
            ];
            let takes = EnvironmentSpec::keys(env.kind);
            if let Some((k, _)) = set.iter().find(|(k, on)| *on && !takes.contains(k)) {
                return Err(self.error(
                    &at(k),
                    format!(
                        "a {} environment takes no `{k}` (it takes {})",
                        env.kind,
                        takes.iter().map(|t| format!("`{t}`")).collect::<Vec<_>>().join(", ")
                    ),
                ));
            }
            for (k, c) in [
                ("color", env.color),
                ("zenith", env.zenith),
                ("horizon", env.horizon),
                ("ground", env.ground),
            ] {
                for v in c.into_iter().flatten() {
                    self.number(&at(k), v, Range::Within(0.0, LIGHT_LIMIT))?;
                }
            }
            self.number(&at("intensity"), env.intensity, Range::Within(0.0, LIGHT_LIMIT))?;
            if let Some(r) = env.rotate {
                self.number(&at("rotate"), r, Range::Within(-360.0, 360.0))?;
            }
            if env.kind == EnvironmentKind::Image && env.image.as_deref().is_none_or(|p| p.trim().is_empty()) {
                return Err(self.error(
                    &[Seg::Key("lighting"), Seg::Key("environment")],
                    "an image environment needs an `image` (an equirectangular PNG or EXR)",
                ));
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// What a scene's `[lighting]` lights with, as the resolved rig reads it: the preset's
    /// lights then the scene's, the scene's environment or else the preset's, mirror, exposure.
    fn lit(l: &LightingSpec) -> (Vec<LightSpec>, EnvironmentSpec, bool, f32) {
        let (mut lights, environment) = preset(l.preset);
        lights.extend(l.lights.iter().cloned());
        (
            lights,
            l.environment.clone().unwrap_or(environment),
            l.mirror,
            l.exposure,
        )
    }

    #[test]
    fn every_preset_prints_as_toml_that_lights_as_the_preset() {
        let head = "[[mesh]]\nbuiltin = \"head\"\n";
        for &p in Preset::ALL {
            let text = preset_toml(p);
            assert!(
                text.contains("mirror = false") && text.contains("exposure = 1.0"),
                "{text}"
            );
            let printed = Scene::parse(&format!("{head}{text}"), None).unwrap();
            let named = Scene::parse(&format!("{head}[lighting]\npreset = \"{p}\"\n"), None).unwrap();
            assert_eq!(printed.file.lighting.preset, Preset::Bare, "{text}");
            assert_eq!(lit(&printed.file.lighting), lit(&named.file.lighting), "{p}");
        }
    }
}
