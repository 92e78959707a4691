//! The pattern generator: each layer's strokes stamped in order into one RGBA pattern map.
//!
//! A stroke is a random UV position; its colour is the colour map there, its rotation the flow
//! map's direction there, its size the blend of `stroke_size` and `stroke_size_variation` by a
//! random number, and its alpha the brush times the mask. Stamping is tiny-skia's `draw_pixmap`
//! (a transformed image, bilinear, source-over, the mask applied per pixel), in premultiplied
//! 8-bit sRGB-encoded values as an image editor composites. tiny-skia has no per-draw tint, so
//! each stroke tints a copy of its brush first; the copy comes from a pyramid of the brush halved
//! until it is about the stamp's size, which keeps the copy small (a 60 px stroke tints ~1k
//! texels, not the catalogue profile's 10k) and stops a shrunk brush from aliasing.
//!
//! Randomness is a function of (seed, layer, stroke), so the same inputs give the same bytes.

use glam::Vec2;
use tiny_skia::{FilterQuality, Mask, Pixmap, PixmapPaint, Transform};

use super::maps::{ColourMap, FlowMap};
use crate::paint::brush::Brush;
use crate::rng::{Purpose, Stream, hash};

/// A brush laid out for stamping: its opacity with the long axis along +x (the landing end at
/// −x, the lift at +x), as 8-bit alpha, and that halved again and again.
#[derive(Clone, Debug)]
pub struct StampBrush {
    /// Its name (catalogue name or file stem).
    pub name: String,
    /// Level 0 is the brush at full size; each next level is half the last (rounded up), down to
    /// a few texels.
    levels: Vec<AlphaImage>,
}

#[derive(Clone, Debug)]
struct AlphaImage {
    width: u32,
    height: u32,
    alpha: Vec<u8>,
}

impl AlphaImage {
    fn long_side(&self) -> u32 {
        self.width.max(self.height)
    }

    /// The brush's opacity as 8-bit alpha, turned so that its long axis lies along +x: a brush
    /// taller than wide (the catalogue's, which land at the bottom row) turns a quarter
    /// clockwise, so it lands at −x and lifts at +x and a stroke runs the way its flow points.
    fn of(brush: &Brush) -> AlphaImage {
        let (w, h) = (brush.width, brush.height);
        let byte = |i: usize| (brush.opacity.get(i).copied().unwrap_or(0.0).clamp(0.0, 1.0) * 255.0 + 0.5) as u8;
        if h > w {
            // New (x', y') is old (y', h - 1 - x').
            AlphaImage {
                width: h,
                height: w,
                alpha: (0..w)
                    .flat_map(|y| (0..h).map(move |x| (x, y)))
                    .map(|(x, y)| byte(((h - 1 - x) * w + y) as usize))
                    .collect(),
            }
        } else {
            AlphaImage {
                width: w,
                height: h,
                alpha: (0..(w * h) as usize).map(byte).collect(),
            }
        }
    }
}

impl StampBrush {
    /// The brush, its long axis along +x ([`AlphaImage::of`]), and its halvings
    /// ([`Brush::halved`]) down to a few texels a side.
    pub fn new(brush: &Brush) -> StampBrush {
        let mut levels = vec![AlphaImage::of(brush)];
        let mut level = brush.clone();
        while level.width > 4 && level.height > 4 {
            level = level.halved();
            levels.push(AlphaImage::of(&level));
        }
        StampBrush {
            name: brush.name.clone(),
            levels,
        }
    }

    /// Length over width at full size.
    pub fn aspect(&self) -> f32 {
        self.levels[0].width as f32 / self.levels[0].height as f32
    }

    /// The smallest level at least `length` texels long (the full brush for longer strokes).
    fn level_for(&self, length: f32) -> usize {
        self.levels
            .iter()
            .rposition(|l| l.long_side() as f32 >= length)
            .unwrap_or(0)
    }
}

/// One layer of a pattern, checked: its maps, brushes and controls.
pub struct PatternLayer {
    /// Its name, for messages.
    pub name: String,
    /// Where stroke colours come from.
    pub colour: ColourMap,
    /// Where stroke directions come from.
    pub flow: FlowMap,
    /// The brushes a stroke picks from at random (one, or a catalogue kind's three).
    pub brushes: Vec<StampBrush>,
    /// The alpha that multiplies every stroke, per pixel of the pattern (its size), if any.
    pub mask: Option<Mask>,
    /// The number of strokes.
    pub amount: u32,
    /// One end of the stroke lengths, as a fraction of the pattern's width.
    pub stroke_size: f32,
    /// The other end: a stroke's length is the blend from `stroke_size` to this by a random number.
    pub stroke_size_variation: f32,
}

/// A pattern to make: its size in pixels, its seed and its layers in compositing order.
pub struct PatternSpec {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// The seed of every random choice.
    pub seed: u64,
    /// The layers, bottom first.
    pub layers: Vec<PatternLayer>,
}

/// One stroke of a layer, in pattern pixels.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Stamp {
    /// The centre, pixels from the top-left corner (x right, y down).
    pub centre: Vec2,
    /// The unit direction of the brush's +x (its lift end), image space (y down).
    pub direction: Vec2,
    /// Length along the direction, pixels.
    pub length: f32,
    /// sRGB-encoded colour.
    pub colour: [u8; 3],
    /// Index into the layer's brushes.
    pub brush: usize,
}

/// The strokes of layer `index` of `spec`, in stamping order: stroke `k` is a pure function of
/// (seed, layer, k).
pub fn plan(spec: &PatternSpec, index: usize) -> Vec<Stamp> {
    let layer = &spec.layers[index];
    let size = Vec2::new(spec.width as f32, spec.height as f32);
    (0..layer.amount)
        .map(|k| {
            let mut rng = Stream::new(hash(&[spec.seed, index as u64, k as u64, Purpose::PatternStroke.key()]));
            let uv = Vec2::new(rng.f32(), rng.f32());
            let blend = rng.f32();
            let brush = rng.below(layer.brushes.len() as u32) as usize;
            let fraction = layer.stroke_size + (layer.stroke_size_variation - layer.stroke_size) * blend;
            Stamp {
                centre: uv * size,
                direction: layer.flow.direction(uv),
                length: fraction * size.x,
                colour: layer.colour.sample(uv),
                brush,
            }
        })
        .collect()
}

/// A finished pattern map: premultiplied RGBA, 8 bits a channel, sRGB-encoded.
pub struct Pattern {
    pixmap: Pixmap,
}

impl Pattern {
    /// Width in pixels.
    pub fn width(&self) -> u32 {
        self.pixmap.width()
    }

    /// Height in pixels.
    pub fn height(&self) -> u32 {
        self.pixmap.height()
    }

    /// Premultiplied RGBA bytes, row-major, top row first.
    pub fn premultiplied(&self) -> &[u8] {
        self.pixmap.data()
    }

    /// Straight (not premultiplied) RGBA bytes, as a PNG holds them.
    pub fn straight_rgba(&self) -> Vec<u8> {
        self.pixmap
            .pixels()
            .iter()
            .flat_map(|p| {
                let c = p.demultiply();
                [c.red(), c.green(), c.blue(), c.alpha()]
            })
            .collect()
    }

    /// The pattern as an 8-bit RGBA PNG (straight alpha).
    pub fn encode_png(&self) -> Vec<u8> {
        crate::output::encode_rgba_png(&self.straight_rgba(), self.width(), self.height())
    }
}

/// Stamps every layer of `spec` in order into a transparent pattern.
pub fn generate(spec: &PatternSpec) -> Pattern {
    let mut pixmap = Pixmap::new(spec.width, spec.height).expect("the pattern's size is checked on load");
    let paint = PixmapPaint {
        quality: FilterQuality::Bilinear,
        ..PixmapPaint::default()
    };
    for (index, layer) in spec.layers.iter().enumerate() {
        // One scratch pixmap per brush level, tinted afresh for each stroke.
        let mut scratch: Vec<Vec<Option<Pixmap>>> = layer.brushes.iter().map(|b| vec![None; b.levels.len()]).collect();
        for stamp in plan(spec, index) {
            let brush = &layer.brushes[stamp.brush];
            let level = brush.level_for(stamp.length);
            let source = &brush.levels[level];
            let tinted = scratch[stamp.brush][level]
                .get_or_insert_with(|| Pixmap::new(source.width, source.height).expect("a brush level has a size"));
            tint(source, stamp.colour, tinted);
            pixmap.draw_pixmap(
                0,
                0,
                tinted.as_ref(),
                &paint,
                transform(&stamp, source),
                layer.mask.as_ref(),
            );
        }
    }
    Pattern { pixmap }
}

/// Per pixel of the pattern `generate` makes from `spec`, 1 + the index of the topmost stroke
/// whose own alpha (brush × mask, at the nearest texel of its brush level) exceeds one half; 0
/// where none does. Strokes are numbered in stamping order across the layers (the first layer's
/// first stroke is 0): the stroke-id AOV of a uv layer, as the compositor's is for particles.
pub fn stroke_indices(spec: &PatternSpec) -> Vec<u32> {
    let (w, h) = (spec.width as usize, spec.height as usize);
    let mut ids = vec![0u32; w * h];
    let mut index = 0u32;
    for (layer_index, layer) in spec.layers.iter().enumerate() {
        let mask = layer.mask.as_ref().map(|m| m.data());
        for stamp in plan(spec, layer_index) {
            index += 1;
            let brush = &layer.brushes[stamp.brush];
            let level = &brush.levels[brush.level_for(stamp.length)];
            let t = transform(&stamp, level);
            let corners = [(0.0, 0.0), (level.width as f32, 0.0), (0.0, level.height as f32)]
                .map(|(x, y)| Vec2::new(t.sx * x + t.kx * y + t.tx, t.ky * x + t.sy * y + t.ty));
            let far = corners[1] + corners[2] - corners[0];
            let (lo, hi) = corners
                .iter()
                .chain([&far])
                .fold((Vec2::splat(f32::MAX), Vec2::splat(f32::MIN)), |(lo, hi), p| {
                    (lo.min(*p), hi.max(*p))
                });
            let k2 = t.sx * t.sx + t.ky * t.ky;
            let (x0, y0) = (lo.x.floor().max(0.0) as usize, lo.y.floor().max(0.0) as usize);
            let (x1, y1) = (
                (hi.x.ceil().max(0.0) as usize).min(w),
                (hi.y.ceil().max(0.0) as usize).min(h),
            );
            for y in y0..y1 {
                for x in x0..x1 {
                    // The pixel centre back in the brush level's texels (the transform is a
                    // rotation scaled by k, so its inverse is its transpose over k²).
                    let (dx, dy) = (x as f32 + 0.5 - t.tx, y as f32 + 0.5 - t.ty);
                    let bx = (t.sx * dx + t.ky * dy) / k2;
                    let by = (t.kx * dx + t.sy * dy) / k2;
                    if bx < 0.0 || by < 0.0 || bx >= level.width as f32 || by >= level.height as f32 {
                        continue;
                    }
                    let a = level.alpha[by as usize * level.width as usize + bx as usize] as u32;
                    let m = mask.map_or(255, |m| m[y * w + x] as u32);
                    if a * m > 255 * 255 / 2 {
                        ids[y * w + x] = index;
                    }
                }
            }
        }
    }
    ids
}

/// Writes `alpha` tinted with `colour` into `out` (same size) as premultiplied RGBA.
fn tint(alpha: &AlphaImage, colour: [u8; 3], out: &mut Pixmap) {
    let times = |c: u8, a: u8| ((c as u32 * a as u32 + 127) / 255) as u8;
    for (texel, &a) in out.data_mut().chunks_exact_mut(4).zip(&alpha.alpha) {
        texel.copy_from_slice(&[times(colour[0], a), times(colour[1], a), times(colour[2], a), a]);
    }
}

/// The transform from a brush level's texels to pattern pixels: centred on the stamp, its +x along
/// the stamp's direction, scaled to the stamp's length.
fn transform(stamp: &Stamp, level: &AlphaImage) -> Transform {
    let k = stamp.length / level.width as f32;
    let (c, s) = (stamp.direction.x * k, stamp.direction.y * k);
    let (hw, hh) = (level.width as f32 * 0.5, level.height as f32 * 0.5);
    Transform::from_row(
        c,
        s,
        -s,
        c,
        stamp.centre.x - (c * hw - s * hh),
        stamp.centre.y - (s * hw + c * hh),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tall_brushes_turn_to_lie_along_x_landing_at_the_left() {
        // 2 wide, 3 tall; the bottom row (the landing end) is the opaque one.
        let b = Brush::from_opacity("t", 2, 3, vec![0.0, 0.0, 0.5, 0.5, 1.0, 1.0]);
        let s = StampBrush::new(&b);
        let l = &s.levels[0];
        assert_eq!((l.width, l.height), (3, 2));
        assert_eq!(l.alpha, vec![255, 128, 0, 255, 128, 0]);
        assert_eq!(s.aspect(), 1.5);
    }

    #[test]
    fn levels_halve_and_the_stamp_picks_the_smallest_long_enough() {
        let b = Brush::from_opacity("t", 40, 100, vec![1.0; 4000]);
        let s = StampBrush::new(&b);
        let sides: Vec<u32> = s.levels.iter().map(|l| l.long_side()).collect();
        assert_eq!(sides, vec![100, 50, 25, 13, 7]);
        assert_eq!(s.level_for(60.0), 0);
        assert_eq!(s.level_for(50.0), 1);
        assert_eq!(s.level_for(26.0), 1);
        assert_eq!(s.level_for(5.0), 4);
        assert_eq!(s.level_for(500.0), 0);
    }

    #[test]
    fn stroke_indices_mark_where_each_stroke_lays_over_half_its_paint_the_last_on_top() {
        let layer = |amount: u32| PatternLayer {
            name: "solid".into(),
            colour: ColourMap::Flat([200, 100, 50]),
            flow: FlowMap::Uniform(Vec2::X),
            brushes: vec![StampBrush::new(&Brush::from_opacity("t", 8, 24, vec![1.0; 192]))],
            mask: None,
            amount,
            stroke_size: 0.2,
            stroke_size_variation: 0.2,
        };
        let spec = PatternSpec {
            width: 128,
            height: 128,
            seed: 9,
            layers: vec![layer(3), layer(2)],
        };
        let ids = stroke_indices(&spec);
        let pattern = generate(&spec);
        // Wherever a stroke covers more than half, the pattern is mostly opaque, and back.
        let alpha: Vec<u8> = pattern.premultiplied().chunks_exact(4).map(|p| p[3]).collect();
        let disagree = ids
            .iter()
            .zip(&alpha)
            .filter(|&(&id, &a)| (id != 0) != (a > 127))
            .count();
        let covered = ids.iter().filter(|&&id| id != 0).count();
        assert!(covered > 500, "{covered} pixels covered");
        // Pixels on a stroke's edge may fall either side of one half between the two filters.
        assert!(disagree * 10 < covered, "{disagree} of {covered} disagree");
        // Strokes are numbered 1..=5 across both layers; the second layer's lie on top.
        let mut seen: Vec<u32> = ids.iter().copied().filter(|&i| i != 0).collect();
        seen.sort_unstable();
        seen.dedup();
        assert!(
            seen.iter().all(|&i| (1..=5).contains(&i)) && seen.contains(&5),
            "{seen:?}"
        );
        let last = plan(&spec, 1)[1];
        let at = |p: Vec2| ids[p.y as usize * 128 + p.x as usize];
        assert_eq!(at(last.centre), 5, "the last stroke is on top at its centre");
    }

    #[test]
    fn the_transform_centres_turns_and_scales() {
        let level = AlphaImage {
            width: 10,
            height: 4,
            alpha: vec![0; 40],
        };
        let stamp = Stamp {
            centre: Vec2::new(50.0, 30.0),
            direction: Vec2::new(0.0, 1.0),
            length: 20.0,
            colour: [0; 3],
            brush: 0,
        };
        let t = transform(&stamp, &level);
        let map = |x: f32, y: f32| {
            let mut p = [tiny_skia::Point::from_xy(x, y)];
            t.map_points(&mut p);
            (p[0].x, p[0].y)
        };
        let close = |a: (f32, f32), b: (f32, f32)| (a.0 - b.0).abs() < 1e-4 && (a.1 - b.1).abs() < 1e-4;
        // The brush's centre lands on the stamp's; its +x end 10 px along +y (down).
        assert!(close(map(5.0, 2.0), (50.0, 30.0)), "{:?}", map(5.0, 2.0));
        assert!(close(map(10.0, 2.0), (50.0, 40.0)), "{:?}", map(10.0, 2.0));
        assert!(close(map(5.0, 4.0), (46.0, 30.0)), "{:?}", map(5.0, 4.0));
    }
}
