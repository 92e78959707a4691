//! A `[[guide]]`: one shape the flow follows, typed, with where it applies; read from the keys as
//! written and refused, at its table, unless it gives exactly one shape.

use serde::{Deserialize, Deserializer, Serialize};

use super::schema::{one, table_via, vec3};

/// What a flow guide steers the strokes by.
#[derive(Debug, Clone)]
pub enum GuideShapeSpec {
    /// A world direction projected on the surface (applies over the whole of its parts).
    Direction([f32; 3]),
    /// A 3D polyline the strokes follow nearby.
    Curve(Vec<[f32; 3]>),
    /// Strokes run in circles around this point (round the eyes).
    Around([f32; 3]),
    /// Strokes radiate from this point (a hair whorl, hair swept back).
    From([f32; 3]),
    /// Strokes run along the isolines of the distance to this part's surface (e.g. "eye_left").
    Isolines(String),
}

/// A flow guide: one of `direction`, `curve`, `around`, `from` or `isolines`, with where it applies.
#[derive(Debug, Clone, Serialize)]
#[serde(into = "GuideFields")]
pub struct GuideSpec {
    /// What it steers by.
    pub shape: GuideShapeSpec,
    /// Parts the guide steers; empty = all.
    pub parts: Vec<String>,
    /// Full strength within this distance of the curve or point ...
    pub radius: f32,
    /// ... fading to nothing over this distance beyond it.
    pub falloff: f32,
    /// Strength relative to other guides (1 = twice the pull of the most confident curvature).
    pub weight: f32,
}

/// A `[[guide]]`'s keys as written: the shape keys, of which exactly one is given.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct GuideFields {
    #[serde(default, deserialize_with = "vec3::option")]
    direction: Option<[f32; 3]>,
    #[serde(default, deserialize_with = "vec3::option_list")]
    curve: Option<Vec<[f32; 3]>>,
    #[serde(default, deserialize_with = "vec3::option")]
    around: Option<[f32; 3]>,
    #[serde(default, deserialize_with = "vec3::option")]
    from: Option<[f32; 3]>,
    isolines: Option<String>,
    #[serde(default)]
    parts: Vec<String>,
    #[serde(default = "default_guide_radius")]
    radius: f32,
    #[serde(default = "default_guide_falloff")]
    falloff: f32,
    #[serde(default = "one")]
    weight: f32,
}

fn default_guide_radius() -> f32 {
    0.02
}
fn default_guide_falloff() -> f32 {
    0.03
}

impl TryFrom<GuideFields> for GuideSpec {
    type Error = String;

    fn try_from(g: GuideFields) -> Result<Self, String> {
        let shapes: Vec<GuideShapeSpec> = [
            g.direction.map(GuideShapeSpec::Direction),
            g.curve.map(GuideShapeSpec::Curve),
            g.around.map(GuideShapeSpec::Around),
            g.from.map(GuideShapeSpec::From),
            g.isolines.map(GuideShapeSpec::Isolines),
        ]
        .into_iter()
        .flatten()
        .collect();
        let Ok([shape]) = <[_; 1]>::try_from(shapes) else {
            return Err("a [[guide]] needs exactly one of `direction`, `curve`, `around`, `from` or `isolines`".into());
        };
        Ok(GuideSpec {
            shape,
            parts: g.parts,
            radius: g.radius,
            falloff: g.falloff,
            weight: g.weight,
        })
    }
}

impl From<GuideSpec> for GuideFields {
    fn from(g: GuideSpec) -> Self {
        let mut fields = GuideFields {
            direction: None,
            curve: None,
            around: None,
            from: None,
            isolines: None,
            parts: g.parts,
            radius: g.radius,
            falloff: g.falloff,
            weight: g.weight,
        };
        match g.shape {
            GuideShapeSpec::Direction(d) => fields.direction = Some(d),
            GuideShapeSpec::Curve(c) => fields.curve = Some(c),
            GuideShapeSpec::Around(p) => fields.around = Some(p),
            GuideShapeSpec::From(p) => fields.from = Some(p),
            GuideShapeSpec::Isolines(part) => fields.isolines = Some(part),
        }
        fields
    }
}

impl<'de> Deserialize<'de> for GuideSpec {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        table_via::<D, GuideFields, _>(d, "a [[guide]] table")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_guide_is_one_shape_and_writes_back_as_read() {
        let g: GuideSpec = toml::from_str("around = [0, 0, 1]\nparts = [\"skin\"]").unwrap();
        assert!(matches!(g.shape, GuideShapeSpec::Around(p) if p == [0.0, 0.0, 1.0]));
        let written = toml::to_string(&g).unwrap();
        assert!(
            written.starts_with("around = [") && !written.contains("curve"),
            "{written}"
        );
        let back: GuideSpec = toml::from_str(&written).unwrap();
        assert_eq!(toml::to_string(&back).unwrap(), written);
        for text in ["parts = []", "around = [0, 0, 1]\nfrom = [0, 0, 1]"] {
            let e = toml::from_str::<GuideSpec>(text).unwrap_err();
            assert!(e.message().contains("a [[guide]] needs exactly one of"), "{e}");
        }
    }
}
