//! A `placement = "uv"` layer painted into the canvas: a pattern map looked up per pixel with the
//! mesh's UVs at the surface point the pixel sees, as the original workflow's renderer textured
//! its mesh. The pattern's colour is lit where it lies and composited over the paint below by its
//! alpha, its displacement into the height buffer (as a stroke's relief is), and its stroke index
//! into the stroke ids, so the impasto pass and the measures treat both placements alike.
//!
//! Lookups are trilinear in a pyramid of box-halved levels, the level chosen from the UV footprint
//! of one pixel (ray differentials through the neighbouring pixel centres onto the hit triangle's
//! plane): a 1024² pattern on a head 600 px tall is minified about 3× on average and 30× where
//! LeePerrySmith's UVs are densest, where plain bilinear lookups alias into noise.

use glam::{Vec2, Vec3};
use rayon::prelude::*;

use crate::camera::Camera;
use crate::paint::brush::HEIGHT_RANGE;
use crate::paint::canvas::Canvas;
use crate::paint::view::SurfaceView;
use crate::surface::geometry::Surface;

/// One level of a pattern's pyramid: per texel premultiplied linear RGB, alpha and height (0..1).
#[derive(Debug, Clone)]
struct Level {
    width: u32,
    height: u32,
    texels: Vec<[f32; 5]>,
}

impl Level {
    /// The texel at (`x`, `y`), wrapping as UVs repeat.
    fn at(&self, x: i64, y: i64) -> [f32; 5] {
        let (w, h) = (self.width as i64, self.height as i64);
        self.texels[(y.rem_euclid(h) * w + x.rem_euclid(w)) as usize]
    }

    /// Bilinear lookup at `uv` ((0, 0) the top-left corner, as the pattern's image).
    fn bilinear(&self, uv: Vec2) -> [f32; 5] {
        let x = uv.x * self.width as f32 - 0.5;
        let y = uv.y * self.height as f32 - 0.5;
        let (x0, y0) = (x.floor(), y.floor());
        let (fx, fy) = (x - x0, y - y0);
        let (x0, y0) = (x0 as i64, y0 as i64);
        let mut out = [0.0; 5];
        for (dx, dy, w) in [
            (0, 0, (1.0 - fx) * (1.0 - fy)),
            (1, 0, fx * (1.0 - fy)),
            (0, 1, (1.0 - fx) * fy),
            (1, 1, fx * fy),
        ] {
            let t = self.at(x0 + dx, y0 + dy);
            for (o, v) in out.iter_mut().zip(t) {
                *o += w * v;
            }
        }
        out
    }

    /// The level half this one's size (rounded up), each texel the mean of the up to four below it.
    fn halved(&self) -> Level {
        let (w, h) = (self.width.div_ceil(2), self.height.div_ceil(2));
        let texels = (0..h)
            .flat_map(|y| (0..w).map(move |x| (x, y)))
            .map(|(x, y)| {
                let mut sum = [0.0; 5];
                let mut n = 0.0;
                for (sx, sy) in [
                    (2 * x, 2 * y),
                    (2 * x + 1, 2 * y),
                    (2 * x, 2 * y + 1),
                    (2 * x + 1, 2 * y + 1),
                ] {
                    if sx < self.width && sy < self.height {
                        let t = self.texels[(sy * self.width + sx) as usize];
                        sum.iter_mut().zip(t).for_each(|(s, v)| *s += v);
                        n += 1.0;
                    }
                }
                sum.map(|s| s / n)
            })
            .collect();
        Level {
            width: w,
            height: h,
            texels,
        }
    }
}

/// A pattern map ready for lookups: its colour, alpha and displacement as a pyramid, and the index
/// of the stroke on top per texel.
#[derive(Debug, Clone)]
pub struct PatternTexture {
    /// Level 0 is the pattern at full size; each next is half the last, down to one texel.
    levels: Vec<Level>,
    /// 1 + the stroke index (in stamping order over all the pattern's layers) of the topmost
    /// stroke whose own alpha exceeds 0.5 per texel of level 0; 0 where none.
    strokes: Vec<u32>,
}

/// What a pattern lookup gives.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PatternSample {
    /// Premultiplied linear RGB.
    pub color: Vec3,
    /// Coverage 0..1.
    pub alpha: f32,
    /// Displacement 0..1 (the pattern's levelled luminance).
    pub height: f32,
    /// 1 + the index of the stroke on top at the nearest texel of level 0; 0 where none.
    pub stroke: u32,
}

impl PatternTexture {
    /// A texture from a pattern of `width` × `height`: premultiplied sRGB-encoded RGBA bytes (as
    /// the stamper makes them), displacement per texel (0..1) and stroke indices per texel (1 +
    /// index, 0 where none).
    pub fn new(width: u32, height: u32, premultiplied: &[u8], displacement: &[f32], strokes: Vec<u32>) -> Self {
        let n = (width * height) as usize;
        debug_assert!(premultiplied.len() == 4 * n && displacement.len() == n && strokes.len() == n);
        let texels = premultiplied
            .chunks_exact(4)
            .zip(displacement)
            .map(|(p, &h)| {
                let a = p[3] as f32 / 255.0;
                // Straight sRGB bytes back from premultiplied ones, to linear, premultiplied again.
                let channel = |c: u8| {
                    if p[3] == 0 {
                        0.0
                    } else {
                        let straight = ((c as f32 * 255.0 / p[3] as f32).round()).min(255.0) as u8;
                        crate::srgb::to_linear(straight) * a
                    }
                };
                [channel(p[0]), channel(p[1]), channel(p[2]), a, h]
            })
            .collect();
        let mut levels = vec![Level { width, height, texels }];
        while let Some(last) = levels.last()
            && (last.width > 1 || last.height > 1)
        {
            levels.push(last.halved());
        }
        PatternTexture { levels, strokes }
    }

    /// Width and height of the full-size pattern, texels.
    pub fn size(&self) -> (u32, u32) {
        (self.levels[0].width, self.levels[0].height)
    }

    /// The pattern at `uv` seen through a pixel whose footprint spans `footprint` texels of the
    /// full-size pattern: trilinear between the two levels about that size.
    pub fn sample(&self, uv: Vec2, footprint: f32) -> PatternSample {
        let top = (self.levels.len() - 1) as f32;
        let lod = footprint.max(1.0).log2().min(top);
        let below = lod.floor() as usize;
        let t = lod - below as f32;
        let mut v = self.levels[below].bilinear(uv);
        if t > 0.0 {
            let above = self.levels[below + 1].bilinear(uv);
            v.iter_mut().zip(above).for_each(|(a, b)| *a += t * (b - *a));
        }
        let base = &self.levels[0];
        let x = ((uv.x.rem_euclid(1.0) * base.width as f32) as u32).min(base.width - 1);
        let y = ((uv.y.rem_euclid(1.0) * base.height as f32) as u32).min(base.height - 1);
        PatternSample {
            color: Vec3::new(v[0], v[1], v[2]),
            alpha: v[3],
            height: v[4],
            stroke: self.strokes[(y * base.width + x) as usize],
        }
    }
}

/// A uv layer as a frame paints it.
pub struct UvPaint<'a> {
    /// The pattern it lays.
    pub texture: &'a PatternTexture,
    /// The parts it covers (part indices, not the view's part + 1); empty means every part.
    pub parts: &'a [u32],
    /// Its stroke ids: `base | index` for the pattern's stroke `index` (then + 1 in the canvas).
    pub id_base: u32,
    /// Multiplies the pattern's alpha.
    pub opacity: f32,
    /// Paint units of a displacement of 1, before [`HEIGHT_RANGE`] (as a stroke's `thickness`).
    pub thickness: f32,
}

/// A surface point a pixel sees, for lighting a uv layer's colour there.
#[derive(Debug, Clone, Copy)]
pub struct SeenPoint {
    /// Object-space position.
    pub position: Vec3,
    /// Unit shading normal.
    pub normal: Vec3,
    /// The stroke id there (`UvPaint::id_base | index`), the key of its light's random samples, so
    /// one stroke's soft shadows are sampled alike in all its pixels, as a particle's are.
    pub stroke: u32,
}

/// Paints `layer` into `canvas` wherever `view` (traced from `camera`, of `surface`) sees one of
/// its parts. `light` gives the lit, graded colour of a straight linear `albedo` at a point.
pub fn paint_uv_layer(
    layer: &UvPaint,
    surface: &Surface,
    camera: &Camera,
    view: &SurfaceView,
    light: &(dyn Fn(SeenPoint, Vec3) -> Vec3 + Sync),
    canvas: &mut Canvas,
) {
    let w = view.width as usize;
    let (tw, th) = layer.texture.size();
    let texels = Vec2::new(tw as f32, th as f32);
    let Canvas {
        color,
        height_map,
        stroke_id,
        paint_depth,
        paint_part,
        ..
    } = canvas;
    color
        .par_chunks_mut(w)
        .zip(height_map.par_chunks_mut(w))
        .zip(stroke_id.par_chunks_mut(w))
        .zip(paint_depth.par_chunks_mut(w).zip(paint_part.par_chunks_mut(w)))
        .enumerate()
        .for_each(|(y, (((color, height), ids), (paint_depth, paint_part)))| {
            for x in 0..w {
                let i = y * w + x;
                let part = view.part[i];
                if part == 0 || !(layer.parts.is_empty() || layer.parts.contains(&(part - 1))) {
                    continue;
                }
                let t = view.triangle[i] as usize;
                let (position, normal, uv) = surface.point(t, view.bary[i]);
                let centre = Vec2::new(x as f32 + 0.5, y as f32 + 0.5);
                let footprint = [Vec2::X, Vec2::Y]
                    .map(|d| match uv_on_plane(surface, t, camera, centre + d) {
                        Some(other) => ((other - uv) * texels).length(),
                        None => f32::INFINITY,
                    })
                    .into_iter()
                    .fold(0.0f32, f32::max);
                let s = layer.texture.sample(uv, footprint);
                let a = (s.alpha * layer.opacity).clamp(0.0, 1.0);
                if a <= 1e-3 {
                    continue;
                }
                let stroke = if s.stroke == 0 {
                    0
                } else {
                    layer.id_base | (s.stroke - 1)
                };
                let seen = SeenPoint {
                    position,
                    normal,
                    stroke,
                };
                let lit = light(seen, s.color / s.alpha.max(1e-6));
                color[x] = color[x] * (1.0 - a) + lit * a;
                let top = layer.thickness * HEIGHT_RANGE * s.height;
                height[x] = height[x] * (1.0 - a) + a * (top + 0.5 * height[x]);
                if a > 0.5 {
                    paint_depth[x] = view.depth[i];
                    paint_part[x] = part as f32;
                    ids[x] = if s.stroke == 0 { 0 } else { stroke + 1 };
                }
            }
        });
}

/// The UV where the ray through pixel position `px` meets the plane of triangle `t` (its UVs
/// extended linearly past its edges); `None` when the ray runs along the plane.
fn uv_on_plane(surface: &Surface, t: usize, camera: &Camera, px: Vec2) -> Option<Vec2> {
    let [i, j, k] = surface.triangles[t].map(|v| v as usize);
    let (a, b, c) = (surface.positions[i], surface.positions[j], surface.positions[k]);
    let (e1, e2) = (b - a, c - a);
    let n = e1.cross(e2);
    let dir = camera.ray(px);
    let denom = dir.dot(n);
    if denom.abs() < 1e-12 * n.length() {
        return None;
    }
    let q = camera.eye + dir * ((a - camera.eye).dot(n) / denom) - a;
    // Barycentrics of q in (e1, e2) by the normal equations.
    let (d11, d12, d22) = (e1.dot(e1), e1.dot(e2), e2.dot(e2));
    let (q1, q2) = (q.dot(e1), q.dot(e2));
    let det = d11 * d22 - d12 * d12;
    let u = (d22 * q1 - d12 * q2) / det;
    let v = (d11 * q2 - d12 * q1) / det;
    let (ua, ub, uc) = (surface.uvs[i], surface.uvs[j], surface.uvs[k]);
    Some(ua + (ub - ua) * u + (uc - ua) * v)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A `w` × `h` pattern, opaque where `on` says, of one colour, displacement `h` there.
    fn texture(w: u32, h: u32, on: impl Fn(u32, u32) -> bool) -> PatternTexture {
        let mut rgba = Vec::new();
        let mut heights = Vec::new();
        let mut strokes = Vec::new();
        for y in 0..h {
            for x in 0..w {
                let o = on(x, y);
                rgba.extend_from_slice(&if o { [255, 128, 0, 255] } else { [0; 4] });
                heights.push(if o { 1.0 } else { 0.0 });
                strokes.push(if o { 1 + x } else { 0 });
            }
        }
        PatternTexture::new(w, h, &rgba, &heights, strokes)
    }

    #[test]
    fn a_texel_centre_reads_its_texel_and_ids_are_nearest() {
        let t = texture(4, 4, |x, _| x == 1);
        let s = t.sample(Vec2::new(1.5 / 4.0, 0.5 / 4.0), 1.0);
        assert_eq!(s.alpha, 1.0);
        assert!((s.color - Vec3::new(1.0, crate::srgb::to_linear(128), 0.0)).length() < 1e-6);
        assert_eq!((s.height, s.stroke), (1.0, 2));
        let off = t.sample(Vec2::new(2.5 / 4.0, 0.5 / 4.0), 1.0);
        assert_eq!((off.alpha, off.stroke), (0.0, 0));
    }

    #[test]
    fn a_wide_footprint_reads_the_mean_and_uvs_wrap() {
        // Every other column opaque: seen from afar, half covered.
        let t = texture(8, 8, |x, _| x % 2 == 0);
        let far = t.sample(Vec2::new(0.3, 0.7), 8.0);
        assert!((far.alpha - 0.5).abs() < 1e-6, "{}", far.alpha);
        assert!((far.height - 0.5).abs() < 1e-6);
        let near = t.sample(Vec2::new(0.5 / 8.0, 0.5 / 8.0), 1.0);
        let wrapped = t.sample(Vec2::new(1.0 + 0.5 / 8.0, -1.0 + 0.5 / 8.0), 1.0);
        assert_eq!(near, wrapped);
    }
}
