//! Surface strokes composited in a mesh's texture space, for baking the painting into maps.
//!
//! Stamping strokes in UV (as `stamp` does) cuts them at every seam and stretches them with the
//! UV density. Here the texture is only where the answer is written: each texel inside a
//! triangle's UVs is carried to its 3D point on the surface, and the strokes covering that point
//! are composited there from their own 3D centre lines, in the painter's order, with the screen
//! compositor's brush mapping and paint rules (`paint::compositor`): v along the centre line by
//! arc length, u across it by signed distance in the surface's tangent plane, the dry brush's
//! floor, alpha-over for colour, paint half sitting on the paint below for height. A stroke
//! crossing a UV seam so paints both sides from the same geometry, and a stroke is as large in
//! texels as the UVs make its surface, never stretched by them.
//!
//! A stroke lays paint on a texel only when the texel's point lies within reach of the stroke's
//! surface: less than [`OWN_REACH`] (own part) or [`OTHER_REACH`] (another part) of the stroke's
//! width off its tangent plane, and facing within 60° of it, so a stroke on the upper lip leaves
//! the lower one bare and a stroke on one side of an ear leaves the other. These play the part of
//! the screen compositor's depth margins, which need a camera.
//!
//! Strokes are found per texel through a uniform 3D grid of cells about 1.5 stroke widths across,
//! each cell listing the strokes whose bounds reach it in painting order; texel rows are painted
//! in parallel and each texel alone, so the maps do not depend on the thread count.

use std::collections::HashMap;

use glam::{IVec3, Vec2, Vec3};
use rayon::prelude::*;

use crate::paint::brush::{Brush, HEIGHT_RANGE, dry_response, level_for};
use crate::paint::stroke::{MAX_POINTS, Path};
use crate::surface::geometry::Surface;

use super::bake::{pad, raster};

/// How far off a stroke's tangent plane a texel of the stroke's own part may lie and take its
/// paint, as a share of the stroke's width: the surface bends away by (w/2)²/2R across half a
/// width, under a tenth of the width on a head's curves, and the lips or eyelids lie apart by
/// more than half a stroke.
pub const OWN_REACH: f32 = 0.5;

/// The same for a texel of another part: a quarter of the width, the screen compositor's
/// `part_margin`, since hair, beard and eyebrows are shells a millimetre or two over the skin.
pub const OTHER_REACH: f32 = 0.25;

/// The least cosine between a texel's normal and the stroke's there (60°).
const MIN_FACING: f32 = 0.5;

/// One stroke as the texel compositor lays it: its centre line on the surface (world units) and
/// the paint it carries.
#[derive(Debug, Clone, Copy)]
pub struct TexelStroke {
    /// Centre line, from the landing end to the lifting end, with its normals (at least 2 points).
    pub path: Path,
    /// Half the stroke's width, world units.
    pub half_width: f32,
    /// Linear RGB paint colour.
    pub color: Vec3,
    /// Opacity 0..1.
    pub opacity: f32,
    /// Paint height an opaque, loaded pixel of the brush adds at full height (paint units).
    pub thickness: f32,
    /// 0 = loaded paint, up to 1 = dry brush.
    pub dry: f32,
    /// Index into the brush list.
    pub brush: u16,
    /// The part it lies on.
    pub part: u32,
    /// The triangle its particle lies on (for the texel size its brush level is chosen by).
    pub triangle: u32,
    /// 1 + the particle id.
    pub id: u32,
}

impl TexelStroke {
    /// Makes `path` at least as long as the stroke is wide, as the screen compositor does to a
    /// foreshortened stroke: a lone point becomes a dab along `tangent`, a short path is stretched
    /// about its middle.
    pub fn at_least_a_dab(mut path: Path, tangent: Vec3, width: f32) -> Path {
        if path.len < 2 {
            let (c, n) = (path.points[path.centre], path.normals[path.centre]);
            path.points[0] = c - tangent * (0.5 * width);
            path.points[1] = c + tangent * (0.5 * width);
            path.normals[..2].fill(n);
            (path.len, path.centre) = (2, 0);
            return path;
        }
        let points = &mut path.points[..path.len];
        let length: f32 = points.windows(2).map(|w| w[0].distance(w[1])).sum();
        if length < width {
            let middle = points.iter().sum::<Vec3>() / points.len() as f32;
            let stretch = width / length.max(1e-12);
            for q in points.iter_mut() {
                *q = middle + (*q - middle) * stretch;
            }
        }
        path
    }
}

/// A mesh's texture space, each texel carried to the surface: the triangle whose UVs cover the
/// texel's centre (the first one, where UVs overlap) and its barycentrics there.
pub struct TexelSurface {
    /// Width in texels.
    pub width: u32,
    /// Height in texels.
    pub height: u32,
    /// Per texel, row-major, top row first (v = 0): triangle and barycentrics of corners 1 and 2.
    pub texels: Vec<Option<(u32, Vec2)>>,
}

impl TexelSurface {
    /// Rasterises every triangle of `surface` (which has UVs) into a `width × height` texture.
    pub fn new(surface: &Surface, width: u32, height: u32) -> TexelSurface {
        let (w, h) = (width as usize, height as usize);
        let scale = Vec2::new(width as f32, height as f32);
        let mut texels = vec![None; w * h];
        for (t, tri) in surface.triangles.iter().enumerate() {
            let uv = tri.map(|i| surface.uvs[i as usize] * scale);
            raster(uv, w, h, |x, y, bary| {
                let slot = &mut texels[y * w + x];
                if slot.is_none() {
                    *slot = Some((t as u32, Vec2::new(bary[1], bary[2])));
                }
            });
        }
        TexelSurface { width, height, texels }
    }
}

/// The baked maps: the painting in texture space, row-major, top row first.
pub struct TexelMaps {
    /// Width in texels.
    pub width: u32,
    /// Height in texels.
    pub height: u32,
    /// Linear RGB.
    pub color: Vec<Vec3>,
    /// Paint height, paint units (0 where no stroke laid paint).
    pub height_map: Vec<f32>,
    /// 1 + id of the topmost stroke covering the texel (α > 0.5), 0 where none, as the screen
    /// compositor's stroke ids; 0 in the padding.
    pub stroke_id: Vec<u32>,
    /// Whether a triangle's UVs cover the texel (the padding does not count).
    pub inside: Vec<bool>,
}

/// Composites `strokes` (in painting order) over `under` (the colour of each covered texel before
/// any paint) into `surface`'s texture space, then grows every chart by `padding` texels, each
/// empty texel taking its neighbour's colour and height, so a viewer's filtering near a seam reads
/// the chart's paint. Texels still empty take the mean colour inside the charts, so a viewer's
/// smallest mip levels are not darkened by them. `progress(rows_done)` is called as rows finish.
pub fn composite(
    surface: &Surface,
    texels: &TexelSurface,
    strokes: &[TexelStroke],
    brushes: &[Brush],
    under: &(dyn Fn(u32, Vec2) -> Vec3 + Sync),
    padding: u32,
    progress: &(dyn Fn(usize) + Sync),
) -> TexelMaps {
    let (w, h) = (texels.width as usize, texels.height as usize);
    let levels: Vec<Vec<Brush>> = brushes.iter().map(Brush::levels).collect();
    let texel_size = texel_sizes(surface, texels.width, texels.height);
    let sweeps: Vec<Sweep> = strokes
        .par_iter()
        .map(|s| Sweep::new(s, &levels[s.brush as usize], texel_size[s.triangle as usize]))
        .collect();
    let grid = Grid::new(&sweeps);
    let mut paint: Vec<Option<(Vec3, f32, u32)>> = vec![None; w * h];
    let done = std::sync::atomic::AtomicUsize::new(0);
    paint.par_chunks_mut(w).enumerate().for_each(|(y, row)| {
        for (x, out) in row.iter_mut().enumerate() {
            let Some((t, bary)) = texels.texels[y * w + x] else {
                continue;
            };
            let (p, n, _) = surface.point(t as usize, bary);
            let part = surface.triangle_part[t as usize];
            let mut texel = Texel {
                color: under(t, bary),
                height: 0.0,
                id: 0,
            };
            for &k in grid.at(p) {
                sweeps[k as usize].lay(&strokes[k as usize], p, n, part, &mut texel);
            }
            *out = Some((texel.color, texel.height, texel.id));
        }
        progress(done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1);
    });
    let inside: Vec<bool> = paint.iter().map(Option::is_some).collect();
    let stroke_id = paint.iter().map(|t| t.map_or(0, |t| t.2)).collect();
    let painted: Vec<Vec3> = paint.iter().flatten().map(|t| t.0).collect();
    let fill = painted.iter().sum::<Vec3>() / painted.len().max(1) as f32;
    pad(&mut paint, w, h, padding);
    let (color, height_map) = paint.iter().map(|t| t.map_or((fill, 0.0), |(c, h, _)| (c, h))).unzip();
    TexelMaps {
        width: texels.width,
        height: texels.height,
        color,
        height_map,
        stroke_id,
        inside,
    }
}

/// The paint on one texel as the strokes build it up.
struct Texel {
    color: Vec3,
    height: f32,
    id: u32,
}

/// The world size of a texel on each triangle: the square root of its 3D area over its area in
/// texels (0 for a triangle without UV area, whose strokes take the finest brush level).
fn texel_sizes(surface: &Surface, width: u32, height: u32) -> Vec<f32> {
    let scale = Vec2::new(width as f32, height as f32);
    surface
        .triangles
        .iter()
        .enumerate()
        .map(|(t, tri)| {
            let [a, b, c] = surface.corners(t);
            let area = 0.5 * (b - a).cross(c - a).length();
            let [p, q, r] = tri.map(|i| surface.uvs[i as usize] * scale);
            let uv_area = 0.5 * (q - p).perp_dot(r - p).abs();
            if uv_area > 0.0 { (area / uv_area).sqrt() } else { 0.0 }
        })
        .collect()
}

/// A stroke ready to lay on texels: its centre line as segments and its constants.
struct Sweep<'b> {
    points: [Vec3; MAX_POINTS],
    /// Unit direction and length of each segment.
    dirs: [Vec3; MAX_POINTS],
    lens: [f32; MAX_POINTS],
    normals: [Vec3; MAX_POINTS],
    /// Arc length at each point.
    start: [f32; MAX_POINTS],
    segments: usize,
    length: f32,
    /// Bounds of everything the stroke can paint.
    lo: Vec3,
    hi: Vec3,
    /// How far from its centre line it can paint: its half width, and a little for rounding.
    reach: f32,
    /// The brush level its size in texels asks for.
    brush: &'b Brush,
    dry_floor: f32,
    dry_gain: f32,
}

impl<'b> Sweep<'b> {
    fn new(s: &TexelStroke, levels: &'b [Brush], texel: f32) -> Sweep<'b> {
        let path = &s.path;
        let n = path.len.max(2);
        let (mut start, mut dirs, mut lens) = ([0.0; MAX_POINTS], [Vec3::ZERO; MAX_POINTS], [0.0; MAX_POINTS]);
        for k in 1..n {
            let (a, b) = (path.points[k - 1], path.points[k]);
            lens[k - 1] = a.distance(b);
            dirs[k - 1] = if lens[k - 1] > 0.0 {
                (b - a) / lens[k - 1]
            } else {
                Vec3::ZERO
            };
            start[k] = start[k - 1] + lens[k - 1];
        }
        let length = start[n - 1];
        let (lo, hi) = path.points[..n]
            .iter()
            .fold((Vec3::splat(f32::MAX), Vec3::splat(f32::MIN)), |(lo, hi), p| {
                (lo.min(*p), hi.max(*p))
            });
        let reach = s.half_width * 1.01;
        // The level `BrushLevels::for_stroke` would take for a stroke this many texels across.
        let (width_texels, length_texels) = if texel > 0.0 {
            (2.0 * s.half_width / texel, length / texel)
        } else {
            (f32::MAX, f32::MAX)
        };
        let base = &levels[0];
        let level = level_for(base.width, base.height, levels.len(), width_texels, length_texels);
        let (dry_floor, dry_gain) = dry_response(s.dry);
        Sweep {
            points: path.points,
            dirs,
            lens,
            normals: path.normals,
            start,
            segments: n - 1,
            length,
            lo: lo - Vec3::splat(reach),
            hi: hi + Vec3::splat(reach),
            reach,
            brush: &levels[level],
            dry_floor,
            dry_gain,
        }
    }

    /// Lays the stroke's paint on the texel at surface point `p` with normal `n` on `part`, if the
    /// stroke covers it. The end segments extend past their ends, so the brush's own ends shape
    /// the stroke's (there v leaves [0, 1]).
    fn lay(&self, s: &TexelStroke, p: Vec3, n: Vec3, part: u32, texel: &mut Texel) {
        if p.cmplt(self.lo).any() || p.cmpgt(self.hi).any() || self.length <= 0.0 {
            return;
        }
        let mut best = (f32::MAX, 0.0, Vec3::ZERO, Vec3::ZERO, Vec3::ZERO);
        for k in 0..self.segments {
            let (a, dir, len) = (self.points[k], self.dirs[k], self.lens[k]);
            if len <= 0.0 {
                continue;
            }
            let q = p - a;
            let mut t = q.dot(dir);
            if k > 0 {
                t = t.max(0.0);
            }
            if k + 1 < self.segments {
                t = t.min(len);
            }
            let e = q - dir * t;
            let d2 = e.length_squared();
            if d2 < best.0 {
                let f = (t / len).clamp(0.0, 1.0);
                let normal = self.normals[k].lerp(self.normals[k + 1], f).normalize_or_zero();
                best = (d2, self.start[k] + t, e, dir, normal);
            }
        }
        let (_, along, e, dir, normal) = best;
        let width = 2.0 * s.half_width;
        let reach = if part == s.part { OWN_REACH } else { OTHER_REACH } * width;
        if n.dot(normal) < MIN_FACING || e.dot(normal).abs() > reach {
            return;
        }
        // Across the stroke by signed distance in its tangent plane, on the side the screen
        // compositor's u runs for a camera facing the surface (u = 0.5 on the line).
        let across = e.dot(dir.cross(normal).normalize_or_zero());
        let (u, v) = (0.5 + across / width, along / self.length);
        if !(0.0..=1.0).contains(&u) || !(0.0..=1.0).contains(&v) {
            return;
        }
        let opacity = self.brush.sample(u, v);
        let paint = ((opacity - self.dry_floor) * self.dry_gain).max(0.0);
        let a = paint * s.opacity;
        if a <= 1e-3 {
            return;
        }
        let dried = (paint / opacity.max(1e-6)).sqrt();
        let top = s.thickness * HEIGHT_RANGE * self.brush.sample_relief(u, v) * dried;
        texel.color = texel.color * (1.0 - a) + s.color * a;
        texel.height = texel.height * (1.0 - a) + a * (top + 0.5 * texel.height);
        if a > 0.5 {
            texel.id = s.id;
        }
    }
}

/// A uniform grid over the strokes: each cell lists, in painting order, the strokes with a
/// segment whose bounds (grown by the half width) reach it.
struct Grid {
    cell: f32,
    cells: HashMap<IVec3, Vec<u32>>,
}

impl Grid {
    /// Cells 1.5 times the median stroke width, each stroke entered along its segments rather
    /// than its whole bounds, whose corners hold texels far from a long curved stroke's path. On
    /// LeePerrySmith at 1024² the 0.96M texels meet 10.3M candidates, 5.7M of them inside their
    /// stroke's bounds.
    fn new(sweeps: &[Sweep]) -> Grid {
        let mut widths: Vec<f32> = sweeps.iter().map(|s| 2.0 * s.reach).filter(|w| *w > 0.0).collect();
        widths.sort_by(f32::total_cmp);
        let cell = widths.get(widths.len() / 2).map_or(1.0, |w| 1.5 * w);
        let mut cells: HashMap<IVec3, Vec<u32>> = HashMap::new();
        let mut keys = Vec::new();
        for (k, s) in sweeps.iter().enumerate() {
            if s.length <= 0.0 {
                continue;
            }
            keys.clear();
            for seg in 0..s.segments {
                let (a, b) = (s.points[seg], s.points[seg + 1]);
                let (lo, hi) = (
                    Self::key(cell, a.min(b) - Vec3::splat(s.reach)),
                    Self::key(cell, a.max(b) + Vec3::splat(s.reach)),
                );
                for z in lo.z..=hi.z {
                    for y in lo.y..=hi.y {
                        for x in lo.x..=hi.x {
                            keys.push(IVec3::new(x, y, z));
                        }
                    }
                }
            }
            keys.sort_unstable_by_key(|k| (k.x, k.y, k.z));
            keys.dedup();
            for key in &keys {
                cells.entry(*key).or_default().push(k as u32);
            }
        }
        Grid { cell, cells }
    }

    fn key(cell: f32, p: Vec3) -> IVec3 {
        (p / cell).floor().as_ivec3()
    }

    /// The strokes whose bounds may hold `p`, in painting order.
    fn at(&self, p: Vec3) -> &[u32] {
        self.cells.get(&Self::key(self.cell, p)).map_or(&[], Vec::as_slice)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn straight(a: Vec3, b: Vec3, n: Vec3) -> Path {
        let mut path = Path {
            points: [Vec3::ZERO; MAX_POINTS],
            normals: [n; MAX_POINTS],
            len: 2,
            centre: 0,
        };
        path.points[0] = a;
        path.points[1] = b;
        path
    }

    #[test]
    fn a_short_path_grows_to_a_dab_as_long_as_the_stroke_is_wide() {
        let p = straight(Vec3::ZERO, Vec3::X * 0.1, Vec3::Z);
        let grown = TexelStroke::at_least_a_dab(p, Vec3::X, 1.0);
        assert!((grown.points[0].distance(grown.points[1]) - 1.0).abs() < 1e-5);
        let mut lone = p;
        lone.len = 1;
        let dab = TexelStroke::at_least_a_dab(lone, Vec3::Y, 2.0);
        assert_eq!(dab.len, 2);
        assert!((dab.points[1] - dab.points[0] - Vec3::Y * 2.0).length() < 1e-6);
    }

    #[test]
    fn a_stroke_paints_within_its_width_and_length_and_not_off_its_plane() {
        let brush = Brush::from_opacity("solid", 4, 4, vec![1.0; 16]);
        let s = TexelStroke {
            path: straight(Vec3::ZERO, Vec3::X * 4.0, Vec3::Z),
            half_width: 0.5,
            color: Vec3::X,
            opacity: 1.0,
            thickness: 1.0,
            dry: 0.0,
            brush: 0,
            part: 0,
            triangle: 0,
            id: 7,
        };
        let levels = brush.levels();
        let sweep = Sweep::new(&s, &levels, 0.1);
        let lay = |p: Vec3, n: Vec3, part: u32| {
            let mut t = Texel {
                color: Vec3::ZERO,
                height: 0.0,
                id: 0,
            };
            sweep.lay(&s, p, n, part, &mut t);
            t
        };
        let on = lay(Vec3::new(2.0, 0.3, 0.0), Vec3::Z, 0);
        assert_eq!((on.color, on.id), (Vec3::X, 7));
        assert!(on.height > 0.0);
        // Past the half width, past an end, off the plane, facing away, another part's shell.
        for (p, n, part) in [
            (Vec3::new(2.0, 0.6, 0.0), Vec3::Z, 0),
            (Vec3::new(4.2, 0.0, 0.0), Vec3::Z, 0),
            (Vec3::new(2.0, 0.0, 0.6), Vec3::Z, 0),
            (Vec3::new(2.0, 0.0, 0.0), -Vec3::Z, 0),
            (Vec3::new(2.0, 0.0, 0.3), Vec3::Z, 1),
        ] {
            assert_eq!(lay(p, n, part).id, 0, "{p} {n} {part}");
        }
        assert_eq!(lay(Vec3::new(2.0, 0.0, 0.3), Vec3::Z, 0).id, 7);
    }
}
