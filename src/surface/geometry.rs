//! The surface every later stage works on: triangles in world units with their parts, whatever file they came from.
//!
//! In: `MeshData` from the loaders (one per placed object, in its own object space) with their
//! model matrices. Out: one [`Surface`], placed, merged by part name, with degenerate and duplicate
//! triangles dropped and counted; and the per-triangle queries the later stages ask of it
//! (corners, area, interpolated position, normal, UV, vertex colour, albedo).

use std::collections::HashMap;
use std::path::Path;
use std::sync::Arc;

use glam::{Mat4, Vec2, Vec3, Vec4};
use rayon::prelude::*;

use crate::srgb;

/// A colour texture a mesh brings (glTF base colour, OBJ `map_Kd`) or a mask texture, kept as loaded (sRGB bytes).
#[derive(Debug)]
pub struct Texture {
    /// Width in texels.
    pub width: u32,
    /// Height in texels.
    pub height: u32,
    /// RGBA8, row-major, row 0 at the top (v = 0 in glTF convention).
    pub rgba: Vec<u8>,
}

impl Texture {
    /// The texel at `uv` (nearest, wrapping), as stored. Lookups happen once per particle or
    /// candidate, so nearest is plenty.
    pub fn texel(&self, uv: Vec2) -> [u8; 4] {
        let x = (uv.x.rem_euclid(1.0) * self.width as f32) as u32;
        let y = (uv.y.rem_euclid(1.0) * self.height as f32) as u32;
        let i = ((y.min(self.height - 1) * self.width + x.min(self.width - 1)) * 4) as usize;
        [self.rgba[i], self.rgba[i + 1], self.rgba[i + 2], self.rgba[i + 3]]
    }

    /// The texel at `uv` as linear RGB.
    pub fn sample_linear(&self, uv: Vec2) -> Vec3 {
        let c = self.texel(uv);
        Vec3::new(srgb::to_linear(c[0]), srgb::to_linear(c[1]), srgb::to_linear(c[2]))
    }
}

/// Sides of a colour or mask texture, in pixels: 16k × 16k RGBA is 1 GiB.
pub const MAX_TEXTURE_SIDE: u32 = 16384;

impl Texture {
    /// Reads an image file (any format `image` reads, at most [`MAX_TEXTURE_SIDE`] a side) as
    /// RGBA, as stored.
    pub fn read(path: &Path) -> Result<Texture, String> {
        let img = read_image(path, MAX_TEXTURE_SIDE)?.to_rgba8();
        let (width, height) = img.dimensions();
        Ok(Texture {
            width,
            height,
            rgba: img.into_raw(),
        })
    }
}

/// Decodes a regular image file of any format `image` reads, guessing the format from its bytes,
/// and refuses one with a side over `max_side` pixels before decoding it.
pub(crate) fn read_image(path: &Path, max_side: u32) -> Result<image::DynamicImage, String> {
    crate::output::alias::note_input(path);
    // A FIFO or device would block or never end: only regular files are images.
    match std::fs::metadata(path) {
        Ok(m) if !m.is_file() => return Err("not a regular file".into()),
        Err(e) => return Err(e.to_string()),
        Ok(_) => {}
    }
    let open = || {
        image::ImageReader::open(path)
            .map_err(|e| e.to_string())?
            .with_guessed_format()
            .map_err(|e| e.to_string())
    };
    let (w, h) = open()?.into_dimensions().map_err(|e| e.to_string())?;
    if w > max_side || h > max_side {
        return Err(format!(
            "it is {w}×{h} pixels, more than the {max_side}×{max_side} it may be"
        ));
    }
    open()?.decode().map_err(|e| e.to_string())
}

/// A named piece of the model (skin, hair, a glTF primitive, an OBJ group). Layers select parts by name.
#[derive(Debug, Clone)]
pub struct Part {
    /// The name layers select it by (unique within a `Surface`: parts of one name merge).
    pub name: String,
    /// Linear RGB base colour (glTF base colour factor, OBJ `Kd`, or the built-in head's palette).
    pub base_color: Vec3,
    /// The base-colour texture it multiplies by, looked up with the mesh's UVs (glTF base colour, OBJ `map_Kd`).
    pub texture: Option<Arc<Texture>>,
}

/// One mesh as loaded, in its own object space, before placement.
#[derive(Debug, Clone)]
pub struct MeshData {
    /// Vertex positions, object space.
    pub positions: Vec<Vec3>,
    /// Unit vertex normals, object space, one per position.
    pub normals: Vec<Vec3>,
    /// Empty when the mesh has no UVs; only colour textures and UV masks ever read them.
    pub uvs: Vec<Vec2>,
    /// Linear RGB vertex colours multiplying the part colour; empty when the mesh has none.
    pub colors: Vec<Vec3>,
    /// Vertex indices, wound as the file winds them (`orient_outward` turns parts wound
    /// inside-out).
    pub triangles: Vec<[u32; 3]>,
    /// Index into `parts` per triangle.
    pub triangle_part: Vec<u32>,
    /// The mesh's parts, in the order `triangle_part` indexes them.
    pub parts: Vec<Part>,
    /// Degenerate (zero-area) triangles dropped while loading.
    pub dropped_triangles: usize,
}

/// The whole model in world units (metres for the built-in head), all meshes merged.
///
/// Invariants: `normals.len() == positions.len()`; `uvs` and `colors` are empty or as long as `positions`;
/// `triangle_part.len() == triangles.len()`; normals are unit length.
#[derive(Debug, Clone)]
pub struct Surface {
    /// Vertex positions, world units.
    pub positions: Vec<Vec3>,
    /// Unit vertex (shading) normals, world space.
    pub normals: Vec<Vec3>,
    /// Vertex UVs; empty when no mesh has any.
    pub uvs: Vec<Vec2>,
    /// Linear RGB vertex colours multiplying the part colour; empty when no mesh has any.
    pub colors: Vec<Vec3>,
    /// Vertex indices, wound as the meshes wind them (a mirroring placement re-wound, so faces
    /// keep facing the same way).
    pub triangles: Vec<[u32; 3]>,
    /// Index into `parts` per triangle.
    pub triangle_part: Vec<u32>,
    /// The parts, one per distinct name across the placed meshes.
    pub parts: Vec<Part>,
    /// Name and model matrix (object → world) of each placed mesh, for the render's metadata.
    pub objects: Vec<(String, Mat4)>,
    /// Degenerate triangles the loaders dropped, reported to the user.
    pub dropped_triangles: usize,
    /// Triangles dropped because another one has the same three corners (in any order), reported
    /// to the user: each copy would be painted again (100 copies of one face reached 7.6 GB).
    pub duplicate_triangles: usize,
}

impl MeshData {
    /// An empty mesh with the given parts, filled by the loaders.
    pub fn new(parts: Vec<Part>) -> Self {
        MeshData {
            positions: Vec::new(),
            normals: Vec::new(),
            uvs: Vec::new(),
            colors: Vec::new(),
            triangles: Vec::new(),
            triangle_part: Vec::new(),
            parts,
            dropped_triangles: 0,
        }
    }

    /// Appends triangles of one part, dropping degenerate ones; missing normals are computed.
    pub fn append(&mut self, part: u32, vertices: Vertices, triangles: impl IntoIterator<Item = [u32; 3]>) {
        let Vertices {
            positions,
            normals,
            uvs,
            colors,
        } = vertices;
        let base = self.positions.len() as u32;
        let mut tris = Vec::new();
        for t in triangles {
            let [a, b, c] = t.map(|i| positions[i as usize]);
            if (b - a).cross(c - a).length_squared() > 0.0 {
                tris.push(t);
            } else {
                self.dropped_triangles += 1;
            }
        }
        let normals = match normals {
            Some(n) if n.len() == positions.len() => n.iter().map(|v| v.try_normalize().unwrap_or(Vec3::Y)).collect(),
            _ => vertex_normals(positions, &tris),
        };
        self.positions.extend_from_slice(positions);
        self.normals.extend(normals);
        extend_aligned(&mut self.uvs, base as usize, uvs, positions.len(), Vec2::ZERO);
        extend_aligned(&mut self.colors, base as usize, colors, positions.len(), Vec3::ONE);
        self.triangle_part.extend(std::iter::repeat_n(part, tris.len()));
        self.triangles.extend(tris.into_iter().map(|t| t.map(|i| i + base)));
    }

    /// Turns parts wound inside-out (negative signed volume about their centroid) the right way
    /// round, triangles and normals both, so strokes face the viewer. Returns how many parts flipped.
    pub fn orient_outward(&mut self) -> usize {
        let mut part_triangles: Vec<Vec<usize>> = vec![Vec::new(); self.parts.len()];
        for (t, &p) in self.triangle_part.iter().enumerate() {
            part_triangles[p as usize].push(t);
        }
        let mut flipped = 0;
        // The part that last negated each vertex, so a vertex turns once per part that flips.
        let mut negated_by = vec![u32::MAX; self.positions.len()];
        for (part, tris) in part_triangles.iter().enumerate() {
            let mut centre = Vec3::ZERO;
            for &t in tris {
                centre += self.triangles[t]
                    .iter()
                    .map(|&i| self.positions[i as usize])
                    .sum::<Vec3>();
            }
            centre /= (3 * tris.len()).max(1) as f32;
            let (mut volume, mut area, mut reach) = (0.0f64, 0.0f64, 0.0f32);
            for &t in tris {
                let [a, b, c] = self.triangles[t].map(|i| self.positions[i as usize] - centre);
                volume += a.dot(b.cross(c)) as f64;
                area += 0.5 * (b - a).cross(c - a).length() as f64;
                reach = reach.max(a.length());
            }
            // Flat or balanced open pieces have no inside: leave them as the file says.
            if volume >= -1e-3 * area * reach as f64 {
                continue;
            }
            flipped += 1;
            for &t in tris {
                let [a, b, c] = self.triangles[t];
                self.triangles[t] = [a, c, b];
                for v in [a, b, c] {
                    if std::mem::replace(&mut negated_by[v as usize], part as u32) != part as u32 {
                        self.normals[v as usize] = -self.normals[v as usize];
                    }
                }
            }
        }
        flipped
    }
}

/// One piece of vertex data for `MeshData::append`; optional attributes may be absent.
#[derive(Clone, Copy)]
pub struct Vertices<'a> {
    /// Positions, object space.
    pub positions: &'a [Vec3],
    /// Normals, one per position; computed from the faces when absent (or of another length).
    pub normals: Option<&'a [Vec3]>,
    /// UVs, one per position.
    pub uvs: Option<&'a [Vec2]>,
    /// Linear RGB colours, one per position.
    pub colors: Option<&'a [Vec3]>,
}

impl<'a> Vertices<'a> {
    /// Positions alone, no optional attribute.
    pub fn new(positions: &'a [Vec3]) -> Self {
        Vertices {
            positions,
            normals: None,
            uvs: None,
            colors: None,
        }
    }
}

/// An optional attribute stays empty while no piece brings it; once one does, it is kept as long
/// as the positions, filled with `fill` where a piece has none.
fn extend_aligned<T: Copy>(dst: &mut Vec<T>, base: usize, src: Option<&[T]>, count: usize, fill: T) {
    match src {
        Some(src) if src.len() == count => {
            dst.resize(base, fill);
            dst.extend_from_slice(src);
        }
        _ if !dst.is_empty() => dst.resize(base + count, fill),
        _ => {}
    }
}

/// Axis-aligned bounds (min, max) of `points`; (`f32::MAX`, `f32::MIN`) splats when empty.
pub fn bounds(points: &[Vec3]) -> (Vec3, Vec3) {
    points
        .iter()
        .fold((Vec3::splat(f32::MAX), Vec3::splat(f32::MIN)), |(lo, hi), p| {
            (lo.min(*p), hi.max(*p))
        })
}

/// Area-weighted vertex normals (a face's cross product is twice its area times its normal).
fn vertex_normals(positions: &[Vec3], triangles: &[[u32; 3]]) -> Vec<Vec3> {
    let mut n = vec![Vec3::ZERO; positions.len()];
    for t in triangles {
        let [a, b, c] = t.map(|i| positions[i as usize]);
        let f = (b - a).cross(c - a);
        for &i in t {
            n[i as usize] += f;
        }
    }
    n.into_iter().map(|v| v.try_normalize().unwrap_or(Vec3::Y)).collect()
}

impl Surface {
    /// Places meshes in the world and merges them; parts with the same name become one part,
    /// so a head made of several files is painted as one.
    pub fn assemble(meshes: Vec<(String, Mat4, MeshData)>) -> Surface {
        let mut s = Surface {
            positions: Vec::new(),
            normals: Vec::new(),
            uvs: Vec::new(),
            colors: Vec::new(),
            triangles: Vec::new(),
            triangle_part: Vec::new(),
            parts: Vec::new(),
            objects: Vec::new(),
            dropped_triangles: 0,
            duplicate_triangles: 0,
        };
        let mut part_by_name: HashMap<String, u32> = HashMap::new();
        for (name, model, mesh) in meshes {
            let normal_matrix = model.inverse().transpose();
            let flips = model.determinant() < 0.0;
            let base = s.positions.len() as u32;
            let part_map: Vec<u32> = mesh
                .parts
                .iter()
                .map(|p| {
                    *part_by_name.entry(p.name.clone()).or_insert_with(|| {
                        s.parts.push(p.clone());
                        (s.parts.len() - 1) as u32
                    })
                })
                .collect();
            s.positions
                .extend(mesh.positions.iter().map(|p| model.transform_point3(*p)));
            s.normals.extend(mesh.normals.iter().map(|n| {
                (normal_matrix * Vec4::new(n.x, n.y, n.z, 0.0))
                    .truncate()
                    .try_normalize()
                    .unwrap_or(Vec3::Y)
            }));
            let (n, uvs, colors) = (mesh.positions.len(), &mesh.uvs, &mesh.colors);
            extend_aligned(
                &mut s.uvs,
                base as usize,
                (!uvs.is_empty()).then_some(&uvs[..]),
                n,
                Vec2::ZERO,
            );
            extend_aligned(
                &mut s.colors,
                base as usize,
                (!colors.is_empty()).then_some(&colors[..]),
                n,
                Vec3::ONE,
            );
            s.triangles.extend(mesh.triangles.iter().map(|t| {
                let t = if flips { [t[0], t[2], t[1]] } else { *t };
                t.map(|i| i + base)
            }));
            s.triangle_part
                .extend(mesh.triangle_part.iter().map(|&p| part_map[p as usize]));
            s.objects.push((name, model));
            s.dropped_triangles += mesh.dropped_triangles;
        }
        s.duplicate_triangles = s.drop_duplicate_triangles();
        s
    }

    /// Drops every triangle whose three corners are exactly (bit for bit, in any order or
    /// winding) those of an earlier one; returns how many. Sorting the triangles by their sorted
    /// corners brings copies together: 0.13 s of one core on 1.13M
    /// triangles (LeePerrySmith subdivided three times), 2 ms on its 17.7k.
    fn drop_duplicate_triangles(&mut self) -> usize {
        // `+ 0.0` turns -0.0 into 0.0, which are the same point.
        let corner = |i: u32| (self.positions[i as usize] + Vec3::ZERO).to_array().map(f32::to_bits);
        let mut keyed: Vec<([[u32; 3]; 3], u32)> = self
            .triangles
            .par_iter()
            .enumerate()
            .map(|(t, tri)| {
                let mut key = tri.map(corner);
                key.sort_unstable();
                (key, t as u32)
            })
            .collect();
        // The index breaks ties, so the first copy leads its run and the order is deterministic.
        keyed.par_sort_unstable();
        let mut keep = vec![true; self.triangles.len()];
        for pair in keyed.windows(2) {
            if pair[0].0 == pair[1].0 {
                keep[pair[1].1 as usize] = false;
            }
        }
        let duplicates = keep.iter().filter(|&&k| !k).count();
        if duplicates > 0 {
            let mut k = keep.iter();
            self.triangles.retain(|_| *k.next().unwrap());
            let mut k = keep.iter();
            self.triangle_part.retain(|_| *k.next().unwrap());
        }
        duplicates
    }

    /// World-space bounds (min, max) of the vertices.
    pub fn bounds(&self) -> (Vec3, Vec3) {
        bounds(&self.positions)
    }

    /// The positions of triangle `t`'s three corners.
    pub fn corners(&self, t: usize) -> [Vec3; 3] {
        self.triangles[t].map(|i| self.positions[i as usize])
    }

    /// Area of triangle `t`, world units².
    pub fn triangle_area(&self, t: usize) -> f32 {
        let [a, b, c] = self.corners(t);
        0.5 * (b - a).cross(c - a).length()
    }

    /// Position at barycentric (u, v) of triangle `t`.
    pub fn position(&self, t: usize, bary: Vec2) -> Vec3 {
        let [a, b, c] = self.corners(t);
        a * (1.0 - bary.x - bary.y) + b * bary.x + c * bary.y
    }

    /// Interpolated position, shading normal and UV at barycentric (u, v) of triangle `t`
    /// (weights 1-u-v, u, v for its three corners).
    pub fn point(&self, t: usize, bary: Vec2) -> (Vec3, Vec3, Vec2) {
        let [i, j, k] = self.triangles[t].map(|i| i as usize);
        let w = Vec3::new(1.0 - bary.x - bary.y, bary.x, bary.y);
        let p = self.positions[i] * w.x + self.positions[j] * w.y + self.positions[k] * w.z;
        let n = (self.normals[i] * w.x + self.normals[j] * w.y + self.normals[k] * w.z)
            .try_normalize()
            .unwrap_or_else(|| self.face_normal(t));
        let uv = if self.uvs.is_empty() {
            Vec2::ZERO
        } else {
            self.uvs[i] * w.x + self.uvs[j] * w.y + self.uvs[k] * w.z
        };
        (p, n, uv)
    }

    /// Unit geometric normal of triangle `t` (by its winding; +Y for a degenerate one).
    pub fn face_normal(&self, t: usize) -> Vec3 {
        let [a, b, c] = self.corners(t);
        (b - a).cross(c - a).try_normalize().unwrap_or(Vec3::Y)
    }

    /// Vertex colour at barycentric `bary` of triangle `t` (white when the mesh has none).
    pub fn vertex_color(&self, t: usize, bary: Vec2) -> Vec3 {
        if self.colors.is_empty() {
            return Vec3::ONE;
        }
        let [i, j, k] = self.triangles[t].map(|i| self.colors[i as usize]);
        i * (1.0 - bary.x - bary.y) + j * bary.x + k * bary.y
    }

    /// A per-vertex value (such as the mean curvature) at barycentric `bary` of triangle `t`.
    pub fn interpolate(&self, values: &[f32], t: usize, bary: Vec2) -> f32 {
        let [i, j, k] = self.triangles[t].map(|i| values[i as usize]);
        i * (1.0 - bary.x - bary.y) + j * bary.x + k * bary.y
    }

    /// Unlit colour at barycentric `bary` of triangle `t`: part colour × vertex colour × texture.
    pub fn albedo(&self, t: usize, bary: Vec2) -> Vec3 {
        let part = &self.parts[self.triangle_part[t] as usize];
        let base = part.base_color * self.vertex_color(t, bary);
        match &part.texture {
            Some(tex) => base * tex.sample_linear(self.point(t, bary).2),
            None => base,
        }
    }

    /// Each triangle split into four at its edge midpoints (flat: the surface does not change).
    /// Midpoints are shared between neighbours, so a watertight mesh stays watertight.
    pub fn subdivided(&self) -> Surface {
        let mut s = self.clone();
        let mut midpoint: HashMap<(u32, u32), u32> = HashMap::new();
        let mut mid = |a: u32, b: u32, s: &mut Surface| -> u32 {
            *midpoint.entry((a.min(b), a.max(b))).or_insert_with(|| {
                let (i, j) = (a as usize, b as usize);
                s.positions.push(0.5 * (s.positions[i] + s.positions[j]));
                s.normals
                    .push((s.normals[i] + s.normals[j]).try_normalize().unwrap_or(s.normals[i]));
                if !s.uvs.is_empty() {
                    s.uvs.push(0.5 * (s.uvs[i] + s.uvs[j]));
                }
                if !s.colors.is_empty() {
                    s.colors.push(0.5 * (s.colors[i] + s.colors[j]));
                }
                (s.positions.len() - 1) as u32
            })
        };
        let mut triangles = Vec::with_capacity(self.triangles.len() * 4);
        let mut parts = Vec::with_capacity(self.triangles.len() * 4);
        for (t, &[a, b, c]) in self.triangles.iter().enumerate() {
            let (ab, bc, ca) = (mid(a, b, &mut s), mid(b, c, &mut s), mid(c, a, &mut s));
            triangles.extend([[a, ab, ca], [ab, b, bc], [ca, bc, c], [ab, bc, ca]]);
            parts.extend([self.triangle_part[t]; 4]);
        }
        s.triangles = triangles;
        s.triangle_part = parts;
        s
    }

    /// Part index by name.
    pub fn part_index(&self, name: &str) -> Option<usize> {
        self.parts.iter().position(|p| p.name == name)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn quad() -> MeshData {
        let mut m = MeshData::new(vec![Part {
            name: "a".into(),
            base_color: Vec3::ONE,
            texture: None,
        }]);
        let p = [Vec3::ZERO, Vec3::X, Vec3::new(1.0, 1.0, 0.0), Vec3::Y];
        m.append(0, Vertices::new(&p), [[0, 1, 2], [0, 2, 3], [0, 0, 1]]);
        m
    }

    #[test]
    fn degenerate_triangles_are_dropped_and_counted() {
        let m = quad();
        assert_eq!(m.triangles.len(), 2);
        assert_eq!(m.dropped_triangles, 1);
        assert!(m.normals.iter().all(|n| (*n - Vec3::Z).length() < 1e-6));
    }

    #[test]
    fn inside_out_parts_are_flipped() {
        // A tetrahedron wound inward.
        let p = [Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::Z];
        let mut m = MeshData::new(vec![Part {
            name: "t".into(),
            base_color: Vec3::ONE,
            texture: None,
        }]);
        m.append(0, Vertices::new(&p), [[0, 1, 2], [0, 3, 1], [0, 2, 3], [1, 3, 2]]);
        assert_eq!(m.orient_outward(), 1);
        let s = Surface::assemble(vec![("t".into(), Mat4::IDENTITY, m)]);
        // Flipped, the face on the z = 0 plane points down, out of the solid.
        assert!(s.face_normal(0).z < -0.99);
        assert!(s.normals[3].dot(Vec3::ONE) > 0.0);
    }

    #[test]
    fn assemble_applies_transforms_and_merges_parts() {
        let mirror = Mat4::from_scale(Vec3::new(-1.0, 1.0, 1.0));
        let s = Surface::assemble(vec![
            ("one".into(), Mat4::from_translation(Vec3::Z), quad()),
            ("two".into(), mirror, quad()),
        ]);
        assert_eq!(s.parts.len(), 1);
        assert_eq!(s.triangles.len(), 4);
        assert_eq!(s.positions[1], Vec3::new(1.0, 0.0, 1.0));
        // A mirroring transform flips winding so face normals stay outward (+z here).
        assert!(s.face_normal(2).z > 0.99, "{:?}", s.face_normal(2));
        assert!((s.triangle_area(0) - 0.5).abs() < 1e-6);
        let sub = s.subdivided();
        assert_eq!(sub.triangles.len(), 16);
        let area = |s: &Surface| (0..s.triangles.len()).map(|t| s.triangle_area(t)).sum::<f32>();
        assert!((area(&sub) - area(&s)).abs() < 1e-5);
        // Two quads of 4 vertices, 5 shared midpoints each.
        assert_eq!(sub.positions.len(), 8 + 10);
    }
}
