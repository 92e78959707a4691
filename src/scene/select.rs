//! A layer's `[[layer.density]]` and `[[layer.mask]]` entries: each one selector, typed, read from
//! the keys as written and refused, at its table, unless it names exactly one.

use serde::{Deserialize, Deserializer, Serialize};

use super::schema::{table_via, vec3};
use crate::vocab::{Bulge, Channel};

/// A region in world space: a sphere, a box or a half-space.
#[derive(Debug, Clone)]
pub enum RegionShape {
    /// A sphere region (`sphere = { centre, radius }`).
    Sphere(SphereSpec),
    /// An axis-aligned box region (`box = { centre, size }`).
    Box(BoxSpec),
    /// A half-space region (`plane = { point, normal }`).
    Plane(PlaneSpec),
}

/// A `[[layer.density]]`: a spacing multiplier over a region, soft over `falloff`.
#[derive(Debug, Clone, Serialize)]
#[serde(into = "SelectFields")]
pub struct DensitySpec {
    /// Where the spacing is scaled.
    pub region: RegionShape,
    /// Spacing multiplier inside the region (0.5 = strokes twice as close and half the size).
    pub scale: f32,
    /// Width of the region's soft edge (world units).
    pub falloff: Option<f32>,
    /// Swap inside and outside.
    pub invert: bool,
}

/// What a `[[layer.mask]]` selects.
#[derive(Debug, Clone)]
pub enum MaskSelector {
    /// A region in world space.
    Region(RegionShape),
    /// A vertex-colour channel (`vertex_color = "r"`).
    VertexColor(Channel),
    /// A greyscale image looked up with the mesh's UVs, relative to the scene file (`texture`).
    Texture(String),
    /// Surfaces facing this world direction (`facing`).
    Facing([f32; 3]),
    /// Convex or concave surfaces, full where the radius of curvature is below `radius` (world
    /// units).
    Curvature {
        /// Which way the surface bends.
        bulge: Bulge,
        /// The radius of curvature below which the mask is full.
        radius: f32,
    },
}

/// A `[[layer.mask]]`: where the layer lays paint, soft masks thinning strokes out.
#[derive(Debug, Clone, Serialize)]
#[serde(into = "SelectFields")]
pub struct MaskSpec {
    /// What it selects.
    pub selector: MaskSelector,
    /// Width of a region's soft edge (world units); for `facing`, the width in n·d (default 0.5).
    pub falloff: Option<f32>,
    /// Swap inside and outside.
    pub invert: bool,
}

/// A density or mask entry's keys as written: the selector keys, of which exactly one is given.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct SelectFields {
    sphere: Option<SphereSpec>,
    #[serde(rename = "box")]
    cuboid: Option<BoxSpec>,
    plane: Option<PlaneSpec>,
    falloff: Option<f32>,
    #[serde(default)]
    invert: bool,
    scale: Option<f32>,
    vertex_color: Option<Channel>,
    texture: Option<String>,
    #[serde(default, deserialize_with = "vec3::option")]
    facing: Option<[f32; 3]>,
    curvature: Option<Bulge>,
    radius: Option<f32>,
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

impl SelectFields {
    /// The selectors this entry gives, each with its key; a curvature's radius is NaN when it is
    /// not given, which the checks refuse as not positive.
    fn selectors(&mut self) -> Vec<(&'static str, MaskSelector)> {
        let radius = self.radius.unwrap_or(f32::NAN);
        [
            self.sphere
                .take()
                .map(|s| ("sphere", MaskSelector::Region(RegionShape::Sphere(s)))),
            self.cuboid
                .take()
                .map(|b| ("box", MaskSelector::Region(RegionShape::Box(b)))),
            self.plane
                .take()
                .map(|p| ("plane", MaskSelector::Region(RegionShape::Plane(p)))),
            self.vertex_color
                .map(|c| ("vertex_color", MaskSelector::VertexColor(c))),
            self.texture.take().map(|t| ("texture", MaskSelector::Texture(t))),
            self.facing.map(|d| ("facing", MaskSelector::Facing(d))),
            self.curvature
                .map(|bulge| ("curvature", MaskSelector::Curvature { bulge, radius })),
        ]
        .into_iter()
        .flatten()
        .collect()
    }
}

/// The selectors' keys, for an error: `sphere, facing`, or `none`.
fn names(given: &[(&str, MaskSelector)]) -> String {
    let names: Vec<&str> = given.iter().map(|(name, _)| *name).collect();
    if names.is_empty() {
        "none".into()
    } else {
        names.join(", ")
    }
}

impl TryFrom<SelectFields> for DensitySpec {
    type Error = String;

    fn try_from(mut s: SelectFields) -> Result<Self, String> {
        let given = s.selectors();
        let found = names(&given);
        let Ok([(_, MaskSelector::Region(region))]) = <[_; 1]>::try_from(given) else {
            return Err(format!(
                "a [[layer.density]] needs exactly one region (sphere, box or plane), found {found}"
            ));
        };
        let Some(scale) = s.scale else {
            return Err("a [[layer.density]] needs a positive `scale` (the spacing multiplier)".into());
        };
        if s.radius.is_some() {
            return Err("a [[layer.density]] takes no `radius`: a sphere's goes in its `sphere`".into());
        }
        Ok(DensitySpec {
            region,
            scale,
            falloff: s.falloff,
            invert: s.invert,
        })
    }
}

impl TryFrom<SelectFields> for MaskSpec {
    type Error = String;

    fn try_from(mut s: SelectFields) -> Result<Self, String> {
        let given = s.selectors();
        let found = names(&given);
        let Ok([(_, selector)]) = <[_; 1]>::try_from(given) else {
            return Err(format!(
                "a [[layer.mask]] needs exactly one of sphere, box, plane, vertex_color, texture, facing, curvature; found {found}"
            ));
        };
        if s.scale.is_some() {
            return Err("a [[layer.mask]] takes no `scale`: it belongs in [[layer.density]]".into());
        }
        match selector {
            MaskSelector::Curvature { radius, .. } if radius.is_nan() || radius <= 0.0 => {
                return Err("a [[layer.mask]] of `curvature` needs a positive `radius` (world units)".into());
            }
            MaskSelector::Curvature { .. } => {}
            _ if s.radius.is_some() => {
                return Err(
                    "a [[layer.mask]] takes `radius` only with `curvature`; a sphere's goes in its `sphere`".into(),
                );
            }
            _ => {}
        }
        Ok(MaskSpec {
            selector,
            falloff: s.falloff,
            invert: s.invert,
        })
    }
}

impl From<DensitySpec> for SelectFields {
    fn from(d: DensitySpec) -> Self {
        SelectFields {
            scale: Some(d.scale),
            ..SelectFields::with(MaskSelector::Region(d.region), d.falloff, d.invert)
        }
    }
}

impl From<MaskSpec> for SelectFields {
    fn from(m: MaskSpec) -> Self {
        SelectFields::with(m.selector, m.falloff, m.invert)
    }
}

impl SelectFields {
    /// The keys that write `selector`, with its soft edge and inversion.
    fn with(selector: MaskSelector, falloff: Option<f32>, invert: bool) -> Self {
        let mut s = SelectFields {
            falloff,
            invert,
            ..SelectFields::default()
        };
        match selector {
            MaskSelector::Region(RegionShape::Sphere(x)) => s.sphere = Some(x),
            MaskSelector::Region(RegionShape::Box(b)) => s.cuboid = Some(b),
            MaskSelector::Region(RegionShape::Plane(p)) => s.plane = Some(p),
            MaskSelector::VertexColor(c) => s.vertex_color = Some(c),
            MaskSelector::Texture(t) => s.texture = Some(t),
            MaskSelector::Facing(d) => s.facing = Some(d),
            MaskSelector::Curvature { bulge, radius } => {
                s.curvature = Some(bulge);
                s.radius = Some(radius);
            }
        }
        s
    }
}

impl<'de> Deserialize<'de> for DensitySpec {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        table_via::<D, SelectFields, _>(d, "a [[layer.density]] table")
    }
}

impl<'de> Deserialize<'de> for MaskSpec {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        table_via::<D, SelectFields, _>(d, "a [[layer.mask]] table")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn mask(text: &str) -> Result<MaskSpec, String> {
        toml::from_str(text).map_err(|e| e.message().to_string())
    }

    #[test]
    fn a_mask_is_one_selector_and_writes_back_as_read() {
        let m = mask("curvature = \"convex\"\nradius = 0.01\ninvert = true").unwrap();
        assert!(matches!(m.selector, MaskSelector::Curvature { bulge: Bulge::Convex, radius } if radius == 0.01));
        let written = toml::to_string(&m).unwrap();
        assert!(
            written.contains("curvature = \"convex\"") && written.contains("invert = true"),
            "{written}"
        );
        assert_eq!(toml::to_string(&mask(&written).unwrap()).unwrap(), written);
        let e = mask("facing = [0, 1, 0]\nvertex_color = \"r\"").unwrap_err();
        assert!(e.contains("found vertex_color, facing"), "{e}");
        let e = mask("sphere = { centre = [0, 0, 0], radius = 1 }\nradius = 2").unwrap_err();
        assert!(e.contains("`radius` only with `curvature`"), "{e}");
    }

    #[test]
    fn a_density_is_one_region_with_a_scale() {
        let d: DensitySpec = toml::from_str("plane = { point = [0, 0, 0], normal = [0, 1, 0] }\nscale = 0.5").unwrap();
        assert!(matches!(d.region, RegionShape::Plane(_)));
        assert_eq!(d.scale, 0.5);
        let e = toml::from_str::<DensitySpec>("facing = [0, 1, 0]\nscale = 0.5").unwrap_err();
        assert!(
            e.message()
                .contains("exactly one region (sphere, box or plane), found facing"),
            "{e}"
        );
    }
}
