//! The `[shader]` table: the impasto pass's settings, each key defaulting to the thesis's value,
//! and their checks.

use serde::{Deserialize, Serialize};

use super::checks::Range;
use super::schema::vec3;
use super::{Scene, Seg};
use crate::error::Result;

/// `[shader]` as a scene writes it; every key optional. docs/scenes.md (`[shader]`) says
/// what each does.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ShaderSpec {
    /// Slope per unit of levelled height difference between neighbouring pixels.
    pub relief: f32,
    /// Paint heights that become 0 and 1 of the levelled height (paint units; a stroke of
    /// thickness 1 stands about 2 high).
    #[serde(deserialize_with = "vec3::pair")]
    pub levels: [f32; 2],
    /// Gamma of the levels.
    pub levels_gamma: f32,
    /// How much of the relief's diffuse modelling shows, 0..1.
    pub diffuse: f32,
    /// Specular strength.
    pub specular: f32,
    /// GGX roughness.
    pub roughness: f32,
    /// Index of refraction of the oil.
    pub ior: f32,
    /// Environment reflection strength.
    pub reflection: f32,
    /// Share of the diffuse light scattered under the surface.
    pub subsurface: f32,
    /// How far round the terminator it wraps.
    pub subsurface_wrap: f32,
    /// Its tint, linear RGB.
    #[serde(deserialize_with = "vec3::exact")]
    pub subsurface_tint: [f32; 3],
    /// Exposure, stops.
    pub exposure: f32,
    /// Contrast about mid-grey.
    pub contrast: f32,
    /// Saturation.
    pub saturation: f32,
    /// The linear colour that becomes neutral.
    #[serde(deserialize_with = "vec3::exact")]
    pub white_balance: [f32; 3],
    /// The filmic curve's toe.
    pub toe: f32,
    /// Where its shoulder starts.
    pub shoulder: f32,
}

/// The thesis's values, as the original shader sets them where it gives one.
impl Default for ShaderSpec {
    fn default() -> Self {
        ShaderSpec {
            relief: 6.4,
            levels: [0.0, 4.0],
            levels_gamma: 1.0,
            diffuse: 0.55,
            specular: 0.5,
            roughness: 0.01,
            ior: 1.5,
            reflection: 0.3,
            subsurface: 0.3,
            subsurface_wrap: 0.5,
            subsurface_tint: [1.0, 0.55, 0.35],
            exposure: 0.0,
            contrast: 1.0,
            saturation: 1.0,
            white_balance: [1.0, 1.0, 1.0],
            toe: 0.01,
            shoulder: 0.8,
        }
    }
}

impl Scene {
    /// Every `[shader]` number finite and in its range.
    pub(super) fn check_shader(&self) -> Result<()> {
        let s = &self.file.shader;
        let at = |k: &'static str| [Seg::Key("shader"), Seg::Key(k)];
        // 100: a slope of 100 per unit is a cliff at every stroke's edge already.
        let ranges = [
            ("relief", s.relief, Range::Within(0.0, 100.0)),
            ("levels_gamma", s.levels_gamma, Range::Within(0.1, 10.0)),
            ("diffuse", s.diffuse, Range::Within(0.0, 1.0)),
            ("specular", s.specular, Range::Within(0.0, 10.0)),
            ("roughness", s.roughness, Range::Within(0.001, 1.0)),
            ("ior", s.ior, Range::Within(1.0, 3.0)),
            ("reflection", s.reflection, Range::Within(0.0, 1.0)),
            ("subsurface", s.subsurface, Range::Within(0.0, 1.0)),
            ("subsurface_wrap", s.subsurface_wrap, Range::Within(0.0, 1.0)),
            // ±10 stops is a thousandfold either way.
            ("exposure", s.exposure, Range::Within(-10.0, 10.0)),
            ("contrast", s.contrast, Range::Within(0.1, 4.0)),
            ("saturation", s.saturation, Range::Within(0.0, 4.0)),
            ("toe", s.toe, Range::Within(0.0, 0.5)),
            ("shoulder", s.shoulder, Range::Within(0.1, 1.0)),
        ];
        for (k, v, range) in ranges {
            self.number(&at(k), v, range)?;
        }
        for v in s.levels {
            self.number(&at("levels"), v, Range::Within(-100.0, 100.0))?;
        }
        if s.levels[1] <= s.levels[0] {
            return Err(self.error(
                &at("levels"),
                format!(
                    "levels [{}, {}]: the white point must be above the black",
                    s.levels[0], s.levels[1]
                ),
            ));
        }
        for v in s.subsurface_tint {
            self.number(&at("subsurface_tint"), v, Range::Within(0.0, 4.0))?;
        }
        for v in s.white_balance {
            self.number(&at("white_balance"), v, Range::Positive(100.0))?;
        }
        if s.toe >= s.shoulder {
            return Err(self.error(&at("toe"), "the toe must end below the shoulder"));
        }
        Ok(())
    }
}
