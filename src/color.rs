//! Colour in a perceptual space: OKLab (Ottosson 2020) for broken-colour jitter that changes hue,
//! chroma and value independently, as a painter mixes.

use glam::Vec3;

use crate::noise::smoothstep;
use crate::rng::Stream;
use crate::vocab::{Flesh, Palette, Srgb};

/// Linear sRGB → OKLab (L, a, b).
pub fn to_oklab(c: Vec3) -> Vec3 {
    let l = 0.412_221_46 * c.x + 0.536_332_55 * c.y + 0.051_445_995 * c.z;
    let m = 0.211_903_5 * c.x + 0.680_699_5 * c.y + 0.107_396_96 * c.z;
    let s = 0.088_302_46 * c.x + 0.281_718_85 * c.y + 0.629_978_7 * c.z;
    let (l, m, s) = (l.max(0.0).cbrt(), m.max(0.0).cbrt(), s.max(0.0).cbrt());
    Vec3::new(
        0.210_454_26 * l + 0.793_617_8 * m - 0.004_072_047 * s,
        1.977_998_5 * l - 2.428_592_2 * m + 0.450_593_7 * s,
        0.025_904_037 * l + 0.782_771_77 * m - 0.808_675_77 * s,
    )
}

/// OKLab → linear sRGB (may leave the gamut; callers clamp at output).
pub fn from_oklab(c: Vec3) -> Vec3 {
    let l = c.x + 0.396_337_78 * c.y + 0.215_803_76 * c.z;
    let m = c.x - 0.105_561_346 * c.y - 0.063_854_17 * c.z;
    let s = c.x - 0.089_484_18 * c.y - 1.291_485_5 * c.z;
    let (l, m, s) = (l * l * l, m * m * m, s * s * s);
    Vec3::new(
        4.076_741_7 * l - 3.307_711_6 * m + 0.230_969_94 * s,
        -1.268_438 * l + 2.609_757_4 * m - 0.341_319_38 * s,
        -0.004_196_086_3 * l - 0.703_418_6 * m + 1.707_614_7 * s,
    )
    .max(Vec3::ZERO)
}

/// Broken colour: shifts value, hue and chroma of `c` by up to `amount` (0..1) of a painter's range.
/// Dark strokes lean cool (toward blue-violet), light ones warm, as in Van Gogh's flesh.
pub fn jitter(c: Vec3, amount: f32, s: &mut Stream) -> Vec3 {
    if amount <= 0.0 {
        return c;
    }
    let lab = to_oklab(c);
    let (l, chroma, hue) = (lab.x, lab.y.hypot(lab.z), lab.z.atan2(lab.y));
    let l2 = (l * (1.0 + 0.22 * amount * s.signed())).max(0.0);
    let hue2 = hue + amount * 0.9 * s.signed();
    let chroma2 = (chroma * (1.0 + 0.6 * amount * s.signed())).max(0.0);
    let mut out = Vec3::new(l2, chroma2 * hue2.cos(), chroma2 * hue2.sin());
    // Temperature push: shadows cooler, lights warmer.
    let temp = (l2 - 0.55) * amount * 0.08;
    out.y += temp * 0.5;
    out.z += temp;
    from_oklab(out)
}

/// A complementary accent: with probability `amount × shade` (shade 0 = fully lit, 1 = in deep
/// shadow) the stroke takes the complement of its hue at its own value: blue-violet strokes into
/// orange flesh, green into a red beard, as in the 1887–1889 self-portraits.
pub fn accent(c: Vec3, shade: f32, amount: f32, s: &mut Stream) -> Vec3 {
    if s.f32() >= amount * shade.clamp(0.0, 1.0) {
        return c;
    }
    let lab = to_oklab(c);
    let hue = lab.z.atan2(lab.y) + std::f32::consts::PI + 0.35 * s.signed();
    let chroma = lab.y.hypot(lab.z).max(0.05) * (0.7 + 0.3 * s.f32());
    from_oklab(Vec3::new(
        lab.x * (0.95 + 0.15 * s.f32()),
        chroma * hue.cos(),
        chroma * hue.sin(),
    ))
}

/// A painter's mix for a region: the colours its strokes are laid in, in three value bands
/// (lights, halftones, shadows), each with its warm and cool members, as Van Gogh laid yellow
/// and pale green in the lights of a cheek, ochre and green in its halftones, vermilion, red-brown
/// and blue in its shadows (the 1887 self-portraits). Colours are OKLab.
#[derive(Debug, Clone, PartialEq)]
pub struct Mix {
    /// Members of the lights, halftones and shadows, in that order; none is empty.
    pub bands: [Vec<Vec3>; 3],
    /// 0..1: how far a stroke's colour goes from its lit colour to its member's hue and chroma,
    /// and how much of the member's value step from its band's mean it takes.
    pub amount: f32,
    /// How many times the member's value step from its band's mean a stroke takes, over
    /// `amount`: 1 for a scene's mix, [`FLESH_VALUE_GAIN`] for a bare model's flesh.
    pub value_gain: f32,
}

/// A stroke's lit value against its colour under full light (see [`mix`]) at which its band turns
/// from shadow to halftone and from halftone to light.
const BAND_EDGES: [f32; 2] = [0.5, 0.85];

/// How far each stroke moves its band edges, either way, so neighbouring strokes of one value
/// fall in different bands and the band edges break up instead of drawing contours.
const BAND_DITHER: f32 = 0.22;

/// The value range over which a stroke blends from one band's member to the next, so its colour
/// changes smoothly as its light does (a turntable turns it from shadow to light without a pop).
const BAND_BLEND: f32 = 0.1;

/// The colour a stroke takes from its region's painter's mix: its member of each band, drawn from
/// its own stream (so never from the frame), blended by `value`, the stroke's lit value against
/// its colour under full light (0 in black shadow, about 1 in full light); then `lit` goes
/// `mix.amount` of the way to it in OKLab.
pub fn mix(lit: Vec3, value: f32, mix: &Mix, s: &mut Stream) -> Vec3 {
    let members = mix
        .bands
        .each_ref()
        .map(|band| band[s.below(band.len() as u32) as usize]);
    let value = value + BAND_DITHER * s.signed();
    let above = |edge: f32| ((value - edge) / BAND_BLEND + 0.5).clamp(0.0, 1.0);
    let blend = |[light, halftone, shadow]: [Vec3; 3]| {
        shadow
            .lerp(halftone, above(BAND_EDGES[0]))
            .lerp(light, above(BAND_EDGES[1]))
    };
    let member = blend(members);
    let band_value = blend(
        mix.bands
            .each_ref()
            .map(|band| band.iter().sum::<Vec3>() / band.len() as f32),
    )
    .x;
    let lit = to_oklab(lit);
    let mut out = lit.lerp(member, mix.amount);
    // The light keeps the value: a member steps above or below its band's mean, not to its own
    // value, so the lit side stays lighter than the shadowed one by what the light says.
    out.x = (lit.x + mix.amount * mix.value_gain * (member.x - band_value)).max(0.0);
    from_oklab(out)
}

/// An object-space colour field: `colors` laid in broad regions by 3D gradient noise at `p`
/// (in units of the region size), blending smoothly from one colour to the next.
pub fn field(colors: &[Vec3], p: Vec3, seed: u32) -> Vec3 {
    match colors.len() {
        0 => Vec3::ONE,
        1 => colors[0],
        n => {
            // Gradient noise mostly stays within ±0.5: stretch it so the end colours get their share.
            let t = (0.5 + 1.3 * crate::noise::gradient_noise(p, seed)).clamp(0.0, 0.9999) * (n - 1) as f32;
            let k = t.floor() as usize;
            colors[k].lerp(colors[(k + 1).min(n - 1)], t - k as f32)
        }
    }
}

/// A flesh preset: what a model without colour of its own is painted in. `field` is laid over
/// it in broad regions ([`field`], [`FLESH_SCALE`]) as its colour, and its strokes are broken
/// in the painter's mix `light`, `halftone`, `shadow` ([`Mix`]), all sRGB.
#[derive(Debug, Clone, Copy)]
pub struct FleshPreset {
    /// The colours of the flesh's broad regions.
    pub field: &'static [Srgb],
    /// The mix's lights, halftones and shadows, warm and cool members in each.
    pub bands: [&'static [Srgb]; 3],
}

/// The flesh of a preset (`Flesh::Off` has none).
///
/// 1887, after the grey felt hat's cheeks: yellow ochre, a vermilion pink, a pale light, a warm
/// red-brown halftone and an olive-green one in the regions; the default portrait's skin mix
/// (`scenes/portrait.toml`), its lights a chrome yellow and a pale green more saturated and its
/// halftones holding a viridian and a cobalt grey beside the orange ones, as the grey felt hat's
/// temples and cheeks lay them: strokes of yellow, ochre, cream and pale green in the lights,
/// orange ochre, vermilion, brown, green and blue in the halftones, red-brown, vermilion and
/// Prussian blue in the shadows. Its regions' median OKLab chroma is about that of the
/// default portrait's skin, so a bare head reads as flesh, not plaster. 1889, after the Orsay
/// portrait: paler and greener, grey-green and blue-grey in the shadows.
pub fn flesh(preset: Flesh) -> Option<FleshPreset> {
    match preset {
        Flesh::Paris1887 => Some(FleshPreset {
            field: &[
                Srgb([0xd6, 0xa0, 0x64]),
                Srgb([0xde, 0x8c, 0x6a]),
                Srgb([0xec, 0xc4, 0x9c]),
                Srgb([0xbc, 0x74, 0x50]),
                Srgb([0xb4, 0x9c, 0x66]),
            ],
            bands: [
                &[
                    Srgb([0xf8, 0xdc, 0x70]),
                    Srgb([0xf0, 0xb4, 0x40]),
                    Srgb([0xb0, 0x88, 0x38]),
                    Srgb([0xf8, 0xe8, 0xb0]),
                    Srgb([0xc4, 0xd4, 0x80]),
                    Srgb([0x98, 0x78, 0x30]),
                ],
                &[
                    Srgb([0xe0, 0xa0, 0x40]),
                    Srgb([0xb8, 0x78, 0x38]),
                    Srgb([0xd0, 0x78, 0x48]),
                    Srgb([0x80, 0x54, 0x28]),
                    Srgb([0x7c, 0x8c, 0x50]),
                    Srgb([0xf0, 0xc0, 0x70]),
                    Srgb([0x4e, 0x8a, 0x68]),
                    Srgb([0x5c, 0x84, 0xa4]),
                ],
                &[
                    Srgb([0x6c, 0x2c, 0x1c]),
                    Srgb([0xa8, 0x50, 0x30]),
                    Srgb([0xc0, 0x46, 0x2a]),
                    Srgb([0x3e, 0x5c, 0x8a]),
                ],
            ],
        }),
        Flesh::Orsay1889 => Some(FleshPreset {
            field: &[
                Srgb([0xd8, 0xc4, 0x90]),
                Srgb([0xc8, 0xb0, 0x84]),
                Srgb([0xe8, 0xdc, 0xb4]),
                Srgb([0xb0, 0x90, 0x68]),
                Srgb([0xa8, 0xb0, 0x88]),
            ],
            bands: [
                &[
                    Srgb([0xe8, 0xdc, 0xa4]),
                    Srgb([0xd2, 0xdc, 0xb4]),
                    Srgb([0xf0, 0xd0, 0x98]),
                ],
                &[
                    Srgb([0xc8, 0xa8, 0x70]),
                    Srgb([0x9c, 0xae, 0x88]),
                    Srgb([0xd0, 0x98, 0x70]),
                ],
                &[
                    Srgb([0xa0, 0x6a, 0x48]),
                    Srgb([0x6c, 0x8c, 0x80]),
                    Srgb([0x5a, 0x78, 0x98]),
                ],
            ],
        }),
        Flesh::Off => None,
    }
}

impl FleshPreset {
    /// The preset's painter's mix, at `amount`, its members' value steps taken [`FLESH_VALUE_GAIN`] times.
    pub fn mix(&self, amount: f32) -> Mix {
        Mix {
            bands: self
                .bands
                .map(|band| band.iter().map(|c| to_oklab(c.linear())).collect()),
            amount,
            value_gain: FLESH_VALUE_GAIN,
        }
    }
}

/// How far a bare model's strokes go toward their flesh mix's members' hue and chroma
/// ([`Mix::amount`]): less than the default portrait's 0.72, as a bare head in broad light lays
/// more of its face in the lights and halftones, whose members differ most in hue. With crossed
/// hatches a cell holds strokes of more members: at 0.34 (value gain 3.5, their product 1.2)
/// LeePerrySmith.glb's face reads a hue step near the paintings', where 0.4 read 6.6°.
pub const FLESH_MIX_AMOUNT: f32 = 0.34;

/// How many times its member's value step from its band's mean a bare model's stroke takes, over
/// [`FLESH_MIX_AMOUNT`] ([`Mix::value_gain`]): the broad light models a bare head's form in less
/// value than the portrait's key light does, so the mix carries the value breaks, 1.2 times the
/// members' steps against the portrait's 0.72. On LeePerrySmith.glb and snowden.obj the face's
/// value step is 0.041 and 0.048 at a gain of 1 (amount 0.7), 0.053 and 0.057 at 3 (0.056 and
/// 0.061 with the zones and the green and blue halftones), inside the paintings' 0.046–0.083;
/// 3.5 over the amount of 0.34 keeps that product.
pub const FLESH_VALUE_GAIN: f32 = 3.5;

/// Size, in world units, of the flesh mix's regions on a head (0.25 units tall): a few per cheek.
pub const FLESH_SCALE: f32 = 0.03;

/// The flesh mix's underpainting: one warm mid tone, linear.
pub fn flesh_base() -> Vec3 {
    Srgb([0xcf, 0x94, 0x6c]).linear()
}

/// The flesh's zones on a head, from its form alone (so on any mesh), after the painter's three
/// zones of a face (Van Gogh laid vermilion on the 1887 cheeks and nose, yellow on the forehead,
/// green in the temples and under the brows): where the surface faces the front and level or
/// down (the cheeks, the nose, the lips, the chin) the flesh runs warm, toward vermilion, the more
/// so where it swells; in the form's hollows (the eye sockets, the folds beside the nose and
/// mouth, under the chin) and where it turns aside (the temples, the jaw's sides) it runs cool,
/// toward blue-green; the forehead and the skull, turned up, keep the flesh's ochre.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Zones {
    /// The mesh's median mean curvature magnitude, 1/world units: a skull's roundness, the unit
    /// the zones' curvatures are read in, so they hold at any scale.
    unit: f32,
}

/// The radius, world units, over which the zones read the form's curvature
/// ([`crate::field::flow::broad_mean_curvature`]): about a nose's width on a head 0.25 units
/// tall, so a scan's pores and wrinkles do not break the zones into specks.
pub const ZONE_RADIUS: f32 = 0.01;

/// A surface whose normal has this cosine with the model's front starts to take the warm zone,
/// fully by the second; turned up by the cosines of [`WARM_UP`] with the model's up it leaves it
/// again (the forehead slopes back 10–20°, a cheek is level). A bare head framed in three-quarter view
/// shows its near cheek turned 50–70° from the front, so the warm zone reaches it.
const WARM_FACING: [f32; 2] = [0.3, 0.7];
const WARM_UP: [f32; 2] = [0.0, 0.4];

/// A hollow this many times the head's median curvature (concave) starts to cool, fully by the
/// second: a scan's folds read far deeper than its skull's roundness (on LeePerrySmith.glb a
/// quarter of the vertices lie under −1.5 at 1 cm), so only the deep hollows cool.
const HOLLOW: [f32; 2] = [0.5, 2.0];

/// A surface turned aside below the second cosine with the front starts to cool, fully under the first.
const SIDE_FACING: [f32; 2] = [0.0, 0.35];

/// How far toward its zone's colour (in OKLab hue and chroma) a fully warm and a fully cool
/// surface's flesh goes, so the nose and cheeks read red against an ochre forehead once the
/// painter's mix (amount [`FLESH_MIX_AMOUNT`]) has broken them.
const WARM_REACH: f32 = 1.0;
const COOL_REACH: f32 = 0.6;

/// The zones' colours, sRGB: a vermilion rose, a blue-green.
const WARM_ZONE: Srgb = Srgb([0xe8, 0x4a, 0x36]);
const COOL_ZONE: Srgb = Srgb([0x4c, 0x9a, 0x98]);

impl Zones {
    /// The zones of a mesh of per-vertex mean curvature `curvature` ([`crate::field::flow::broad_mean_curvature`]).
    pub fn new(curvature: &[f32]) -> Zones {
        let mut magnitude: Vec<f32> = curvature.iter().map(|h| h.abs()).filter(|h| h.is_finite()).collect();
        let mid = magnitude.len() / 2;
        let unit = match magnitude.is_empty() {
            true => 1.0,
            false => *magnitude.select_nth_unstable_by(mid, f32::total_cmp).1,
        };
        Zones { unit: unit.max(1e-6) }
    }

    /// How warm and how cool (each 0..1) the flesh is at a point of mean curvature `h` whose
    /// normal has cosines `front` and `up` with the model's front and up.
    pub fn weights(&self, h: f32, front: f32, up: f32) -> (f32, f32) {
        let h = h / self.unit;
        let swell = 0.6 + 0.4 * smoothstep(0.0, 2.0, h);
        let warm =
            smoothstep(WARM_FACING[0], WARM_FACING[1], front) * (1.0 - smoothstep(WARM_UP[0], WARM_UP[1], up)) * swell;
        let hollow = smoothstep(HOLLOW[0], HOLLOW[1], -h);
        let aside = 1.0 - smoothstep(SIDE_FACING[0], SIDE_FACING[1], front);
        (warm, hollow.max(aside) * (1.0 - warm))
    }

    /// Flesh `c` (linear) turned toward its zone's colour (see [`Zones::weights`]): its hue and
    /// chroma move, its value stays, so the light still models the form. Hue and chroma blend
    /// apart: lerping a and b instead, a grey cube's flesh, its sides turned aside and cool, fell
    /// to a median OKLab chroma of 0.037, under the 0.05 of flesh.
    pub fn tint(&self, c: Vec3, h: f32, front: f32, up: f32) -> Vec3 {
        let (warm, cool) = self.weights(h, front, up);
        // Hue turns the shorter way round and chroma blends on its own, so a flesh turned cool
        // goes through olive to blue-green, never through grey.
        let toward = |target: Srgb, t: f32, lab: Vec3| {
            let z = to_oklab(target.linear());
            let (hue, to) = (lab.z.atan2(lab.y), z.z.atan2(z.y));
            let turn = (to - hue + std::f32::consts::PI).rem_euclid(std::f32::consts::TAU) - std::f32::consts::PI;
            let (hue, chroma) = (
                hue + turn * t,
                lab.y.hypot(lab.z) + (z.y.hypot(z.z) - lab.y.hypot(lab.z)) * t,
            );
            Vec3::new(lab.x, chroma * hue.cos(), chroma * hue.sin())
        };
        let lab = toward(WARM_ZONE, warm * WARM_REACH, to_oklab(c));
        from_oklab(toward(COOL_ZONE, cool * COOL_REACH, lab))
    }
}

/// Whether a base colour is a plain grey or white (OKLab chroma under 0.03, where the default
/// clay has 0.06): the colour of a mesh that brings none of its own.
pub fn is_plain(c: Vec3) -> bool {
    let lab = to_oklab(c);
    lab.y.hypot(lab.z) < 0.03
}

/// A palette preset: its grade and backdrop colours.
pub fn palette(palette: Palette) -> (Grade, &'static [Srgb]) {
    match palette {
        Palette::Orsay1889 => (
            Grade {
                hue: 0.0,
                chroma: 0.78,
                lightness: 1.06,
                tint: Vec3::new(0.55, 0.65, 0.7),
                tint_amount: 0.1,
            },
            &[
                Srgb([0x8f, 0xb3, 0xb5]),
                Srgb([0xa9, 0xc6, 0xc4]),
                Srgb([0x6f, 0x97, 0x9e]),
                Srgb([0xc3, 0xd6, 0xcf]),
                Srgb([0x5b, 0x80, 0x89]),
            ],
        ),
        Palette::Paris1887 => (
            Grade {
                hue: 0.08,
                chroma: 1.15,
                lightness: 1.0,
                tint: Vec3::new(0.8, 0.5, 0.2),
                tint_amount: 0.1,
            },
            &[
                Srgb([0xd9, 0xa4, 0x41]),
                Srgb([0xe8, 0xb9, 0x5a]),
                Srgb([0xc9, 0x80, 0x3a]),
                Srgb([0xb5, 0x54, 0x2c]),
                Srgb([0xe0, 0xc2, 0x7a]),
            ],
        ),
    }
}

/// A palette's colour grade, applied to every stroke's colour.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Grade {
    /// Hue rotation in radians (OKLab).
    pub hue: f32,
    /// Chroma multiplier.
    pub chroma: f32,
    /// Lightness multiplier.
    pub lightness: f32,
    /// The colour lifted toward, linear.
    pub tint: Vec3,
    /// How far toward `tint`, 0..1.
    pub tint_amount: f32,
}

impl Grade {
    /// No grade: colours pass unchanged.
    pub const NONE: Grade = Grade {
        hue: 0.0,
        chroma: 1.0,
        lightness: 1.0,
        tint: Vec3::ONE,
        tint_amount: 0.0,
    };

    /// Grades a linear colour.
    pub fn apply(&self, c: Vec3) -> Vec3 {
        if *self == Grade::NONE {
            return c;
        }
        let lab = to_oklab(c.lerp(self.tint, self.tint_amount));
        let (chroma, hue) = (lab.y.hypot(lab.z) * self.chroma, lab.z.atan2(lab.y) + self.hue);
        from_oklab(Vec3::new(
            lab.x * self.lightness,
            chroma * hue.cos(),
            chroma * hue.sin(),
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn oklab_round_trips_and_white_is_neutral() {
        for c in [Vec3::new(0.8, 0.3, 0.1), Vec3::new(0.05, 0.2, 0.6), Vec3::ONE] {
            assert!((from_oklab(to_oklab(c)) - c).abs().max_element() < 1e-3, "{c}");
        }
        let w = to_oklab(Vec3::ONE);
        assert!((w.x - 1.0).abs() < 1e-3 && w.y.abs() < 1e-3 && w.z.abs() < 1e-3);
    }

    #[test]
    fn the_colour_field_uses_its_colours_in_regions() {
        let colors = [Vec3::X, Vec3::Y, Vec3::Z];
        let samples: Vec<Vec3> = (0..400)
            .map(|i| field(&colors, Vec3::new(i as f32 * 0.37, 0.2, 0.1), 1))
            .collect();
        // Every sample is a blend of neighbouring palette colours; all three appear.
        assert!(samples.iter().all(|c| (c.x + c.y + c.z - 1.0).abs() < 1e-4));
        for k in 0..3 {
            assert!(samples.iter().any(|c| c[k] > 0.8), "colour {k} never dominates");
        }
        // Nearby points share a region.
        let (a, b) = (
            field(&colors, Vec3::splat(0.3), 1),
            field(&colors, Vec3::splat(0.31), 1),
        );
        assert!((a - b).length() < 0.05);
    }

    #[test]
    fn accents_are_complementary_and_only_in_shadow() {
        let orange = Vec3::new(0.6, 0.3, 0.1);
        let mut s = Stream::new(3);
        assert!(
            (0..200).all(|_| accent(orange, 0.0, 1.0, &mut s) == orange),
            "no accents in full light"
        );
        let lab = to_oklab(orange);
        let h0 = lab.z.atan2(lab.y);
        let shifted: Vec<Vec3> = (0..200).map(|_| accent(orange, 1.0, 1.0, &mut s)).collect();
        for c in shifted {
            let l = to_oklab(c);
            let dh = (l.z.atan2(l.y) - h0).rem_euclid(std::f32::consts::TAU);
            assert!((dh - std::f32::consts::PI).abs() < 0.4, "hue turned by {dh}");
        }
    }

    #[test]
    fn a_mix_gives_each_stroke_a_member_of_its_value_band() {
        let lab = |c: Vec3| to_oklab(c);
        let (light, halftone, shadow) = (
            [Vec3::new(0.9, 0.8, 0.3), Vec3::new(0.7, 0.8, 0.5)],
            [Vec3::new(0.7, 0.35, 0.1)],
            [Vec3::new(0.3, 0.06, 0.03), Vec3::new(0.05, 0.1, 0.3)],
        );
        let mix = Mix {
            bands: [
                light.map(lab).to_vec(),
                halftone.map(lab).to_vec(),
                shadow.map(lab).to_vec(),
            ],
            amount: 1.0,
            value_gain: 1.0,
        };
        let lit = Vec3::splat(0.5);
        // A stroke of a band takes a member's hue and chroma, and the lit value stepped by the
        // member's difference from the band's mean value.
        let is_member = |c: Vec3, band: &[Vec3], m: Vec3| {
            let (c, m) = (to_oklab(c), to_oklab(m));
            let mean = band.iter().map(|&b| to_oklab(b).x).sum::<f32>() / band.len() as f32;
            let value = to_oklab(lit).x + m.x - mean;
            (c.y - m.y).abs() < 2e-3 && (c.z - m.z).abs() < 2e-3 && (c.x - value).abs() < 2e-3
        };
        let near = |c: Vec3, band: &[Vec3]| band.iter().any(|&m| is_member(c, band, m));
        // Far from the band edges (0.5, 0.85) by more than their dither, a stroke is in one band.
        for (value, members) in [(0.1, &shadow[..]), (1.3, &light[..])] {
            let picked: Vec<Vec3> = (0..200)
                .map(|k| super::mix(lit, value, &mix, &mut Stream::new(k)))
                .collect();
            assert!(picked.iter().all(|&c| near(c, members)), "value {value}");
            // Every member of the band is used: neighbouring strokes differ.
            for m in members {
                assert!(
                    picked.iter().any(|&c| is_member(c, members, *m)),
                    "value {value}: {m} unused"
                );
            }
        }
        // Between the edges most strokes take the halftone, some a light or a shadow member.
        let middle: Vec<Vec3> = (0..400)
            .map(|k| super::mix(lit, 0.675, &mix, &mut Stream::new(k)))
            .collect();
        let halftones = middle.iter().filter(|&&c| near(c, &halftone)).count();
        assert!(halftones > 150 && halftones < 390, "{halftones} of 400 in the halftone");
        // The same stream gives the same member: a stroke keeps its colour from frame to frame.
        let once = super::mix(lit, 0.4, &mix, &mut Stream::new(9));
        assert_eq!(once, super::mix(lit, 0.4, &mix, &mut Stream::new(9)));
        // At amount 0 the lit colour passes.
        let none = Mix { amount: 0.0, ..mix };
        assert!(
            (super::mix(lit, 0.4, &none, &mut Stream::new(9)) - lit)
                .abs()
                .max_element()
                < 1e-3
        );
    }

    #[test]
    fn jitter_changes_hue_but_stays_near() {
        let c = Vec3::new(0.6, 0.35, 0.2);
        let mut s = Stream::new(5);
        let hues: Vec<f32> = (0..100)
            .map(|_| {
                let l = to_oklab(jitter(c, 0.5, &mut s));
                l.z.atan2(l.y)
            })
            .collect();
        let spread = hues.iter().cloned().fold(f32::MIN, f32::max) - hues.iter().cloned().fold(f32::MAX, f32::min);
        assert!(spread > 0.3 && spread < 1.2, "{spread}");
    }
}
