//! The surface flow field baked into a mesh's UV space as a flow map, for the step the original
//! workflow did by hand.
//!
//! The field is a line field (`t` and `−t` are the same), but a flow map holds vectors, and the
//! brush has a landing and a lifting end: so each UV chart (triangles joined across edges whose
//! ends share position and UV) gets one sign, spread from its first vertex over a spanning tree
//! that crosses the edges whose ends agree best first (Prim's order), each vertex taking the sign
//! that agrees with the one it was reached from. The chart's first vertex points its stroke
//! rightwards (or up, when it runs more up and down than across). Around a singularity of the
//! field no sign agrees all round; this order puts the unavoidable seam where the field turns
//! fastest: on the spot mesh at 512², 1,421 of 146,111 horizontal texel pairs point opposite
//! ways, against 2,785 in breadth-first order, whose seams ran as long sawtooth lines. A triangle
//! across a seam follows its first corner.
//!
//! Each texel whose centre falls in a triangle's UVs takes the interpolated tangent, carried into
//! UV by the triangle's own map from its 3D edges to its UV edges and measured in texels (so a
//! non-square map keeps the angle), encoded as the pattern mode reads it: red = x, green = y up,
//! 0.5 + 0.5 v. Texels no triangle covers stay neutral (128, 128, 0: no direction), except a
//! `padding` ring round each chart that copies its border, so strokes near a seam still turn.

use std::cmp::Reverse;
use std::collections::{BinaryHeap, HashMap};

use glam::{Vec2, Vec3};

use crate::field::flow::FlowField;
use crate::surface::geometry::Surface;

/// A baked flow map: RGB8, row-major, top row first.
pub struct BakedFlow {
    /// Width in texels.
    pub width: u32,
    /// Height in texels.
    pub height: u32,
    /// RGB per texel (blue 0).
    pub rgb: Vec<u8>,
    /// The number of UV charts found.
    pub charts: usize,
    /// Texels covered by a triangle (padding not counted).
    pub covered: usize,
}

/// Texels of padding round each chart by default: a stroke centred up to this far outside a
/// chart's border still finds the chart's direction.
pub const DEFAULT_PADDING: u32 = 4;

/// Bakes `field` on `surface` (which has UVs) into a `width × height` flow map.
pub fn bake_flow(surface: &Surface, field: &FlowField, width: u32, height: u32, padding: u32) -> BakedFlow {
    debug_assert_eq!(surface.uvs.len(), surface.positions.len());
    let weld = weld_by_position_and_uv(surface);
    let texel = Vec2::new(width as f32, height as f32);
    let signs = chart_signs(surface, field, &weld, texel);
    let (w, h) = (width as usize, height as usize);
    let mut direction: Vec<Option<Vec2>> = vec![None; w * h];
    for (t, tri) in surface.triangles.iter().enumerate() {
        let uv = tri.map(|i| surface.uvs[i as usize] * texel);
        let Some(to_uv) = tangent_to_uv(surface.corners(t), uv) else {
            continue;
        };
        let mut tangent = tri.map(|i| field.tangent[i as usize] * signs.sign[weld[i as usize]]);
        for k in 1..3 {
            if tangent[k].dot(tangent[0]) < 0.0 {
                tangent[k] = -tangent[k];
            }
        }
        raster(uv, w, h, |x, y, bary| {
            let t3 = tangent[0] * bary[0] + tangent[1] * bary[1] + tangent[2] * bary[2];
            let d = to_uv(t3);
            if d.length_squared() > 1e-12 {
                direction[y * w + x] = Some(d.normalize());
            }
        });
    }
    let covered = direction.iter().filter(|d| d.is_some()).count();
    pad(&mut direction, w, h, padding);
    let rgb = direction
        .iter()
        .flat_map(|d| match d {
            // Green is y up the image; UV's y runs down.
            Some(d) => [encode(d.x), encode(-d.y), 0],
            None => [128, 128, 0],
        })
        .collect();
    BakedFlow {
        width,
        height,
        rgb,
        charts: signs.charts,
        covered,
    }
}

fn encode(v: f32) -> u8 {
    ((0.5 + 0.5 * v.clamp(-1.0, 1.0)) * 255.0 + 0.5) as u8
}

/// One id per distinct (position, UV) pair, per vertex: vertices split only for their normals
/// still belong to one chart.
fn weld_by_position_and_uv(surface: &Surface) -> Vec<usize> {
    let mut ids: HashMap<[u32; 5], usize> = HashMap::new();
    surface
        .positions
        .iter()
        .zip(&surface.uvs)
        .map(|(p, uv)| {
            let key = [
                p.x.to_bits(),
                p.y.to_bits(),
                p.z.to_bits(),
                uv.x.to_bits(),
                uv.y.to_bits(),
            ];
            let next = ids.len();
            *ids.entry(key).or_insert(next)
        })
        .collect()
}

struct Signs {
    /// +1 or −1 per welded vertex.
    sign: Vec<f32>,
    charts: usize,
}

/// Spreads one sign per chart over the welded vertices along triangle edges, the edge whose ends
/// agree best first (Prim's order on |cos| between the ends' tangents).
fn chart_signs(surface: &Surface, field: &FlowField, weld: &[usize], texel: Vec2) -> Signs {
    let count = weld.iter().max().map_or(0, |m| m + 1);
    // A representative surface vertex per welded one, and the welded neighbours of each.
    let mut vertex = vec![usize::MAX; count];
    let mut neighbours: Vec<Vec<usize>> = vec![Vec::new(); count];
    for tri in &surface.triangles {
        let ids = tri.map(|i| weld[i as usize]);
        for k in 0..3 {
            let (a, b) = (ids[k], ids[(k + 1) % 3]);
            vertex[a] = vertex[a].min(tri[k] as usize);
            neighbours[a].push(b);
            neighbours[b].push(a);
        }
    }
    let mut sign = vec![0.0f32; count];
    let mut charts = 0;
    // Strongest agreement first: a max-heap of (|cos| between the ends, then the lowest ids).
    let mut heap = BinaryHeap::new();
    let agreement = |a: usize, b: usize| {
        let cos = field.tangent[vertex[a]].dot(field.tangent[vertex[b]]).abs();
        (
            (cos.clamp(0.0, 1.0) * (1u32 << 30) as f32) as u32,
            Reverse(a),
            Reverse(b),
        )
    };
    for (t, tri) in surface.triangles.iter().enumerate() {
        let start = weld[tri[0] as usize];
        if sign[start] != 0.0 {
            continue;
        }
        charts += 1;
        sign[start] = first_sign(surface, field, t, texel);
        heap.extend(neighbours[start].iter().map(|&b| agreement(start, b)));
        while let Some((_, Reverse(a), Reverse(b))) = heap.pop() {
            if sign[b] != 0.0 {
                continue;
            }
            let ta = field.tangent[vertex[a]] * sign[a];
            sign[b] = if field.tangent[vertex[b]].dot(ta) < 0.0 {
                -1.0
            } else {
                1.0
            };
            heap.extend(
                neighbours[b]
                    .iter()
                    .filter(|&&c| sign[c] == 0.0)
                    .map(|&c| agreement(b, c)),
            );
        }
    }
    Signs { sign, charts }
}

/// The sign that points the first corner of a chart's first triangle rightwards in the map, or
/// up when it runs more up and down than across.
fn first_sign(surface: &Surface, field: &FlowField, t: usize, texel: Vec2) -> f32 {
    let tri = surface.triangles[t];
    let uv = tri.map(|i| surface.uvs[i as usize] * texel);
    let d = tangent_to_uv(surface.corners(t), uv).map_or(Vec2::X, |f| f(field.tangent[tri[0] as usize]));
    let positive = if d.x.abs() >= d.y.abs() { d.x } else { -d.y };
    if positive < 0.0 { -1.0 } else { 1.0 }
}

/// The linear map that carries a 3D vector in the plane of the triangle `p` onto its UV (texel)
/// triangle `uv`: writing the vector as `a e1 + b e2` over the 3D edges (least squares, so a
/// vector a little off the plane still maps), it goes to `a f1 + b f2` over the UV edges. `None`
/// for a degenerate triangle.
fn tangent_to_uv(p: [Vec3; 3], uv: [Vec2; 3]) -> Option<impl Fn(Vec3) -> Vec2> {
    let (e1, e2) = (p[1] - p[0], p[2] - p[0]);
    let (f1, f2) = (uv[1] - uv[0], uv[2] - uv[0]);
    let (a11, a12, a22) = (e1.dot(e1), e1.dot(e2), e2.dot(e2));
    let det = a11 * a22 - a12 * a12;
    if det <= 1e-12 * a11 * a22 || f1.perp_dot(f2).abs() < 1e-9 {
        return None;
    }
    Some(move |t: Vec3| {
        let (b1, b2) = (t.dot(e1), t.dot(e2));
        let a = (a22 * b1 - a12 * b2) / det;
        let b = (a11 * b2 - a12 * b1) / det;
        f1 * a + f2 * b
    })
}

/// Calls `f(x, y, barycentrics)` for every texel whose centre lies in the texel-space triangle
/// `uv` (edges included), within the `w × h` map.
pub(crate) fn raster(uv: [Vec2; 3], w: usize, h: usize, mut f: impl FnMut(usize, usize, [f32; 3])) {
    let min = uv[0].min(uv[1]).min(uv[2]);
    let max = uv[0].max(uv[1]).max(uv[2]);
    let area = (uv[1] - uv[0]).perp_dot(uv[2] - uv[0]);
    let x0 = (min.x - 0.5).ceil().max(0.0) as usize;
    let y0 = (min.y - 0.5).ceil().max(0.0) as usize;
    let x1 = ((max.x - 0.5).floor() as i64).min(w as i64 - 1);
    let y1 = ((max.y - 0.5).floor() as i64).min(h as i64 - 1);
    let tolerance = -1e-4 * area.abs();
    for y in y0 as i64..=y1 {
        for x in x0 as i64..=x1 {
            let c = Vec2::new(x as f32 + 0.5, y as f32 + 0.5);
            let w0 = (uv[1] - c).perp_dot(uv[2] - c) / area;
            let w1 = (uv[2] - c).perp_dot(uv[0] - c) / area;
            let w2 = 1.0 - w0 - w1;
            if w0 * area.abs() >= tolerance && w1 * area.abs() >= tolerance && w2 * area.abs() >= tolerance {
                f(x as usize, y as usize, [w0, w1, w2]);
            }
        }
    }
}

/// Grows the covered texels outwards by `rings`: each empty texel next to a filled one (left,
/// right, above, below, in that order) copies it.
pub(crate) fn pad<T: Copy>(texels: &mut [Option<T>], w: usize, h: usize, rings: u32) {
    for _ in 0..rings {
        let before = texels.to_vec();
        for y in 0..h {
            for x in 0..w {
                let i = y * w + x;
                if before[i].is_some() {
                    continue;
                }
                let candidates = [
                    (x > 0).then(|| i - 1),
                    (x + 1 < w).then(|| i + 1),
                    (y > 0).then(|| i - w),
                    (y + 1 < h).then(|| i + w),
                ];
                texels[i] = candidates.into_iter().flatten().find_map(|j| before[j]);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_tangent_maps_onto_its_uv_edges() {
        let p = [Vec3::ZERO, Vec3::X, Vec3::Z];
        // UV: 3D x → texel x × 2, 3D z → texel −y (mirrored).
        let uv = [Vec2::ZERO, Vec2::new(2.0, 0.0), Vec2::new(0.0, -1.0)];
        let f = tangent_to_uv(p, uv).unwrap();
        assert!((f(Vec3::X) - Vec2::new(2.0, 0.0)).length() < 1e-6);
        assert!((f(Vec3::Z) - Vec2::new(0.0, -1.0)).length() < 1e-6);
        assert!(tangent_to_uv([Vec3::ZERO, Vec3::X, Vec3::X * 2.0], uv).is_none());
    }

    #[test]
    fn raster_covers_the_texel_centres_inside() {
        let mut hits = Vec::new();
        raster(
            [Vec2::ZERO, Vec2::new(4.0, 0.0), Vec2::new(0.0, 4.0)],
            8,
            8,
            |x, y, _| hits.push((x, y)),
        );
        // Centres (x + 0.5, y + 0.5) with x + y + 1 <= 4.
        assert_eq!(hits.len(), 10);
        assert!(hits.iter().all(|&(x, y)| x + y <= 3));
    }

    #[test]
    fn padding_copies_the_border_outwards() {
        let mut d = vec![None; 5];
        d[2] = Some(Vec2::X);
        pad(&mut d, 5, 1, 1);
        assert_eq!(d, vec![None, Some(Vec2::X), Some(Vec2::X), Some(Vec2::X), None]);
    }
}
