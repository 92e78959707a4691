//! The words a scene file and the command line use for their choices, each vocabulary written
//! once as an enum: `scene` reads them (serde), the stages act on the variants, the CLI parses
//! and lists their words (`clap::ValueEnum`, with the `cli` feature). A leaf module, so the first stage and the last can share it without importing
//! each other.

use std::fmt;

use glam::Vec3;
use serde::de::{self, Deserializer, Visitor};
use serde::{Deserialize, Serialize, Serializer};

/// Declares a vocabulary: an enum whose variants each have one word, read and written as that
/// word; an unknown word is refused with the vocabulary's name and every word it knows.
macro_rules! vocabulary {
    ($(#[$meta:meta])* $name:ident, $what:literal { $($(#[$vmeta:meta])* $variant:ident = $word:literal,)+ }) => {
        $(#[$meta])*
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
        pub enum $name {
            $($(#[$vmeta])* $variant,)+
        }

        impl $name {
            /// Every variant, in the order the words are listed.
            pub const ALL: &[$name] = &[$($name::$variant,)+];

            /// The word a scene file uses.
            pub const fn word(self) -> &'static str {
                match self {
                    $($name::$variant => $word,)+
                }
            }

            /// The variant a word names.
            pub fn from_word(word: &str) -> Option<$name> {
                match word {
                    $($word => Some($name::$variant),)+
                    _ => None,
                }
            }

            /// Every word, comma-separated, for messages.
            pub fn words() -> String {
                $name::ALL.iter().map(|v| v.word()).collect::<Vec<_>>().join(", ")
            }
        }

        impl fmt::Display for $name {
            fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str(self.word())
            }
        }

        #[cfg(feature = "cli")]
        impl clap::ValueEnum for $name {
            fn value_variants<'a>() -> &'a [Self] {
                $name::ALL
            }

            fn to_possible_value(&self) -> Option<clap::builder::PossibleValue> {
                Some(clap::builder::PossibleValue::new(self.word()))
            }
        }

        impl Serialize for $name {
            fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
                s.serialize_str(self.word())
            }
        }

        impl<'de> Deserialize<'de> for $name {
            fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
                let word = d.deserialize_any(WordVisitor)?;
                $name::from_word(&word).ok_or_else(|| {
                    de::Error::custom(format!("unknown {} `{word}`: expected one of {}", $what, $name::words()))
                })
            }
        }
    };
}

/// Reads a word: a string, or an integer as its digits (`palette = 1889`, `--set palette=1889`).
struct WordVisitor;

impl Visitor<'_> for WordVisitor {
    type Value = String;

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("a word (a string)")
    }

    fn visit_str<E: de::Error>(self, v: &str) -> Result<String, E> {
        Ok(v.to_string())
    }

    fn visit_i64<E: de::Error>(self, v: i64) -> Result<String, E> {
        Ok(v.to_string())
    }

    fn visit_u64<E: de::Error>(self, v: u64) -> Result<String, E> {
        Ok(v.to_string())
    }
}

vocabulary! {
    /// Which principal direction of curvature a layer's strokes follow.
    FlowMode, "flow" {
        /// Least bending: along a cylinder's axis, down the nose, along the length of locks.
        CurvatureMin = "curvature-min",
        /// Strongest bending: around a cylinder, around the skull.
        CurvatureMax = "curvature-max",
    }
}

vocabulary! {
    /// What a layer lays: strokes along the flow, or contour lines along the silhouettes.
    LayerKind, "layer kind" {
        /// Strokes along the layer's flow, on every part of the surface it covers.
        Paint = "paint",
        /// Long, thin strokes along the occluding contours: where the surface turns away from the
        /// camera, in each frame.
        Contour = "contour",
    }
}

vocabulary! {
    /// Where a layer's strokes live: on the surface (particles seeded by area, as impasto paints),
    /// or in the mesh's UV space (a pattern map stamped once and looked up with the UVs, as the
    /// original workflow paints, with its seams and its dependence on UV density).
    LayerPlacement, "layer placement" {
        /// Particles on the surface: strokes the same size wherever the UVs are dense.
        Surface = "surface",
        /// A pattern map on the mesh's UVs.
        Uv = "uv",
    }
}

vocabulary! {
    /// The world's up axis; `auto` takes Z only when the model is clearly tallest along Z.
    UpAxis, "up axis" {
        /// +Y up (glTF's rule and most OBJ exporters').
        Y = "y",
        /// +Z up (CAD and scanning tools).
        Z = "z",
        /// Detected from the model's proportions.
        Auto = "auto",
    }
}

vocabulary! {
    /// A world axis a turntable turns about.
    Axis, "axis" {
        /// The world's +Y.
        Y = "y",
        /// The world's +Z.
        Z = "z",
    }
}

vocabulary! {
    /// A portrait lighting set-up, placed relative to the camera.
    Preset, "lighting preset" {
        /// Key on the side of the face turned toward the camera, a soft cool fill opposite.
        Broad = "broad",
        /// Key on the side turned away, a second lower key, a weak fill.
        Short = "short",
        /// Two large lights behind, a low fill in front.
        Back = "back",
        /// Key high above the camera: a small shadow under the nose.
        Butterfly = "butterfly",
        /// Key, fill and a hair light from behind above.
        Studio = "studio",
        /// No preset lights: only the scene's own `[[lighting.light]]`s and the environment.
        Bare = "none",
    }
}

vocabulary! {
    /// What shape of light a `[[lighting.light]]` is.
    LightKind, "light kind" {
        /// Parallel light from a direction, with an angular radius for soft shadows (the sun, a
        /// distant window).
        Directional = "directional",
        /// Light from one point, falling off with the square of the distance: hard shadows.
        Point = "point",
        /// A point light confined to a cone round its aim, fading toward the cone's edge.
        Spot = "spot",
        /// A rectangle facing its target (a softbox): soft shadows from samples over its area.
        Rect = "rect",
        /// A disc facing its target (a round softbox, a reflector).
        Disk = "disk",
    }
}

vocabulary! {
    /// How the environment round the model shines.
    EnvironmentKind, "environment" {
        /// One colour from every direction.
        Uniform = "uniform",
        /// A sky: a zenith colour fading to the horizon's, the ground's below.
        Gradient = "gradient",
        /// An equirectangular image (PNG or EXR), its centre straight ahead of the camera.
        Image = "image",
    }
}

vocabulary! {
    /// A palette after one of the self-portraits: a colour grade and background colours.
    Palette, "palette" {
        /// The Orsay self-portrait: pale, cool, grey-blue swirls; flesh greener and paler.
        Orsay1889 = "1889",
        /// Paris 1887: warm yellow-orange ground, red and vermilion accents.
        Paris1887 = "1887",
    }
}

vocabulary! {
    /// The flesh a model without colour of its own is painted in (`flesh`), after one of the
    /// self-portraits, or none.
    Flesh, "flesh" {
        /// The 1887 Paris portraits: yellow ochre and vermilion, green and blue in the shadows.
        Paris1887 = "1887",
        /// The Orsay portrait of 1889: paler and greener.
        Orsay1889 = "1889",
        /// No flesh: the model's own grey or white, painted as plaster.
        Off = "off",
    }
}

vocabulary! {
    /// A model built into the program.
    Builtin, "builtin" {
        /// The procedural head.
        Head = "head",
    }
}

vocabulary! {
    /// A vertex-colour channel a mask reads.
    Channel, "vertex_color channel" {
        /// Red.
        R = "r",
        /// Green.
        G = "g",
        /// Blue.
        B = "b",
    }
}

vocabulary! {
    /// Which sign of curvature a curvature mask selects.
    Bulge, "curvature" {
        /// Surfaces that bulge outward (the nose, the cheekbones).
        Convex = "convex",
        /// Surfaces that dip inward (the eye sockets, the corners of the mouth).
        Concave = "concave",
    }
}

vocabulary! {
    /// The colour `impasto bake` gives each stroke.
    BakeColor, "bake colour" {
        /// The paint under full light: its unlit colour in the mix's lights, jittered and graded,
        /// for a viewer that lights the model itself.
        Albedo = "albedo",
        /// The paint as the render lays it: lit by the scene's lights about its camera, shadows
        /// and accents included.
        Reference = "reference",
    }
}

vocabulary! {
    /// What a frame draws.
    Show, "show" {
        /// The painting.
        Paint = "paint",
        /// The flow field: thin dark streaks traced along it over the smooth lit surface.
        Flow = "flow",
    }
}

vocabulary! {
    /// An extra output beside a render: a float (or integer) OpenEXR map, or the base picture.
    Aov, "aov" {
        /// Depth along the view axis, world units (OUT.depth.exr, `Z`).
        Depth = "depth",
        /// Paint height (OUT.height.exr, `Y`).
        Height = "height",
        /// The paint surface's normal in camera space (OUT.normal.exr, `R G B`).
        Normal = "normal",
        /// The painted colour before the impasto pass (OUT.albedo.exr, `R G B`).
        Albedo = "albedo",
        /// 1 + the id of the topmost stroke per pixel, 0 where none (OUT.stroke-id.exr, `id`).
        StrokeId = "stroke-id",
        /// The smooth lit surface without strokes (OUT.base.png).
        Base = "base",
    }
}

vocabulary! {
    /// Where a render's AOVs go.
    AovFile, "aov file" {
        /// Each in its own file beside the image (OUT.<name>.exr, OUT.base.png).
        Separate = "separate",
        /// All in the image's own OpenEXR, one part each beside its `beauty` part.
        Single = "single",
    }
}

/// An sRGB colour as a scene writes it, `"#rrggbb"`; kept as its bytes so a scene written back
/// (for `--set`) says exactly what was read.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Srgb(pub [u8; 3]);

impl Srgb {
    /// Parses `"#rrggbb"`.
    pub fn parse(text: &str) -> Option<Srgb> {
        let hex = text.strip_prefix('#')?;
        if hex.len() != 6 || !hex.is_ascii() {
            return None;
        }
        let byte = |i: usize| u8::from_str_radix(&hex[i..i + 2], 16).ok();
        Some(Srgb([byte(0)?, byte(2)?, byte(4)?]))
    }

    /// The colour in linear RGB, as every stage works.
    pub fn linear(self) -> Vec3 {
        Vec3::from(self.0.map(crate::srgb::to_linear))
    }
}

impl fmt::Display for Srgb {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let [r, g, b] = self.0;
        write!(f, "#{r:02x}{g:02x}{b:02x}")
    }
}

impl Serialize for Srgb {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(self)
    }
}

impl<'de> Deserialize<'de> for Srgb {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let text = d.deserialize_any(WordVisitor)?;
        Srgb::parse(&text).ok_or_else(|| de::Error::custom(format!("`{text}` is not an sRGB colour \"#rrggbb\"")))
    }
}

/// Where a layer's stroke colours come from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LayerColor {
    /// The lit model (Meier's reference picture): `"reference"`.
    Reference,
    /// The unlit part colour: `"base"`.
    Base,
    /// The layer's `field_colors` in broad noise-shaped regions over the model, lit: `"field"`.
    Field,
    /// One colour for every stroke, lit: `"#rrggbb"`.
    Fixed(Srgb),
}

impl LayerColor {
    /// The words besides a colour.
    const WORDS: [(&'static str, LayerColor); 3] = [
        ("reference", LayerColor::Reference),
        ("base", LayerColor::Base),
        ("field", LayerColor::Field),
    ];
}

impl fmt::Display for LayerColor {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            LayerColor::Fixed(c) => c.fmt(f),
            other => {
                let (word, _) = LayerColor::WORDS
                    .iter()
                    .find(|(_, v)| v == other)
                    .expect("every word is listed");
                f.write_str(word)
            }
        }
    }
}

impl Serialize for LayerColor {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(self)
    }
}

impl<'de> Deserialize<'de> for LayerColor {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let text = d.deserialize_any(WordVisitor)?;
        if let Some((_, v)) = LayerColor::WORDS.iter().find(|(w, _)| *w == text) {
            return Ok(*v);
        }
        Srgb::parse(&text).map(LayerColor::Fixed).ok_or_else(|| {
            de::Error::custom(format!(
                "unknown colour `{text}`: expected \"reference\", \"base\", \"field\" or an sRGB colour \"#rrggbb\""
            ))
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn words_round_trip_and_unknown_words_list_the_vocabulary() {
        for &p in Preset::ALL {
            assert_eq!(Preset::from_word(p.word()), Some(p));
        }
        let e = toml::from_str::<std::collections::BTreeMap<String, Preset>>("p = \"rembrandt\"").unwrap_err();
        assert!(
            e.message()
                .contains("unknown lighting preset `rembrandt`: expected one of broad, short"),
            "{e}"
        );
        let year: std::collections::BTreeMap<String, Palette> = toml::from_str("p = 1887").unwrap();
        assert_eq!(year["p"], Palette::Paris1887);
    }

    #[test]
    fn colours_keep_their_bytes_and_convert_to_linear() {
        let c = Srgb::parse("#ff8000").unwrap();
        assert_eq!(c.to_string(), "#ff8000");
        let l = c.linear();
        assert!(
            (l.x - 1.0).abs() < 1e-6 && (l.y - 0.2158).abs() < 1e-3 && l.z == 0.0,
            "{l}"
        );
        assert!(Srgb::parse("#ff80").is_none() && Srgb::parse("ff8000").is_none());
        assert_eq!(LayerColor::Fixed(c).to_string(), "#ff8000");
        assert_eq!(LayerColor::Base.to_string(), "base");
    }
}
