//! A textured mesh as glTF 2.0 (`NAME.gltf` + `NAME.bin` beside its PNG textures, or one binary
//! `NAME.glb` holding them), and the writer that puts a set of files into a folder all at once or
//! not at all.
//!
//! Each part of the surface is its own node, mesh and material, named by the part, so a pipeline
//! can assign and override them part by part. The parts share one texture space (the bake's one
//! set of maps): every material takes the same base colour texture, and the normal texture in
//! glTF's convention (tangent space, +X along +u, +Y up the image, that is toward −v, +Z out).
//! Each mesh is one primitive with positions, normals, UVs and tangents of its own vertices.
//! glTF asks for tangents with a normal map or has the viewer derive them (MikkTSpace); they are
//! written here, per vertex, from each triangle's UV derivatives (Lengyel's method), so the map
//! reads as baked in every viewer.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU32, Ordering};

use glam::{Vec3, Vec4};
use serde_json::{Value, json};

use crate::error::{Error, Result};
use crate::surface::geometry::Surface;

/// The URIs of a material's textures, relative to the `.gltf`.
pub struct MaterialMaps<'a> {
    /// The base colour PNG (sRGB).
    pub base_color: &'a str,
    /// The tangent-space normal map PNG.
    pub normal: &'a str,
}

/// The textures' PNG bytes, for a `.glb` that holds them.
pub struct EmbeddedMaps<'a> {
    /// The base colour PNG (sRGB).
    pub base_color: &'a [u8],
    /// The tangent-space normal map PNG.
    pub normal: &'a [u8],
}

/// Roughness of the material: glossy oil paint (the impasto pass's GGX at 0.01 is widened there
/// by each light's size and the relief's turn across a pixel, which a glTF viewer does not do; at
/// 0.35 a studio light's highlight spreads over a cheek rather than a pin-point).
const ROUGHNESS: f32 = 0.35;

const ARRAY: u32 = 34962;
const ELEMENTS: u32 = 34963;
const FLOAT: u32 = 5126;
const UINT: u32 = 5125;

/// The binary buffer as it is laid out, with its views and accessors.
#[derive(Default)]
struct Buffer {
    bytes: Vec<u8>,
    views: Vec<Value>,
    accessors: Vec<Value>,
}

impl Buffer {
    /// Appends `bytes` as a view (for `target`, if any), padded to 4 bytes; returns its index.
    fn view(&mut self, bytes: &[u8], target: Option<u32>) -> usize {
        let mut view = json!({"buffer": 0, "byteOffset": self.bytes.len(), "byteLength": bytes.len()});
        if let Some(t) = target {
            view["target"] = json!(t);
        }
        self.bytes.extend_from_slice(bytes);
        self.bytes.resize(self.bytes.len().next_multiple_of(4), 0);
        self.views.push(view);
        self.views.len() - 1
    }

    /// Appends `bytes` as a view and an accessor of `count` elements of `kind` over it (with
    /// `extra` keys: min and max); returns the accessor's index.
    fn accessor(&mut self, bytes: &[u8], target: u32, component: u32, count: usize, kind: &str, extra: Value) -> usize {
        let view = self.view(bytes, Some(target));
        let mut accessor = json!({"bufferView": view, "componentType": component, "count": count, "type": kind});
        if let (Value::Object(a), Value::Object(e)) = (&mut accessor, extra) {
            a.extend(e);
        }
        self.accessors.push(accessor);
        self.accessors.len() - 1
    }
}

/// Where the document's images are: URIs beside it, or PNG bytes in its buffer.
enum Images<'a> {
    Files(&'a MaterialMaps<'a>),
    Embedded(&'a EmbeddedMaps<'a>),
}

/// The glTF JSON and its binary buffer for `surface` (its positions as they are, world units),
/// named `name`, its buffer at URI `bin` and its textures at `maps`. The surface has UVs.
pub fn encode_gltf(surface: &Surface, name: &str, bin: &str, maps: &MaterialMaps) -> (String, Vec<u8>) {
    let (mut doc, buffer) = document(surface, name, Images::Files(maps));
    doc["buffers"][0]["uri"] = json!(bin);
    let text = serde_json::to_string_pretty(&doc).expect("a JSON value serialises");
    (text, buffer)
}

/// `surface` as one binary glTF (`.glb`): the JSON chunk, then the buffer chunk holding the
/// geometry and the textures' PNGs.
pub fn encode_glb(surface: &Surface, name: &str, maps: &EmbeddedMaps) -> Vec<u8> {
    let (doc, buffer) = document(surface, name, Images::Embedded(maps));
    let mut json = serde_json::to_vec(&doc).expect("a JSON value serialises");
    // Chunks are 4-byte aligned: the JSON padded with spaces, the buffer (already) with zeros.
    json.resize(json.len().next_multiple_of(4), b' ');
    debug_assert_eq!(buffer.len() % 4, 0);
    let length = 12 + 8 + json.len() + 8 + buffer.len();
    let mut out = Vec::with_capacity(length);
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&(length as u32).to_le_bytes());
    for (chunk, kind) in [(&json, b"JSON"), (&buffer, b"BIN\0")] {
        out.extend_from_slice(&(chunk.len() as u32).to_le_bytes());
        out.extend_from_slice(kind);
        out.extend_from_slice(chunk);
    }
    out
}

/// The document (without a buffer URI) and its buffer: per part with triangles, in part order,
/// a node, a mesh and a material named by the part.
fn document(surface: &Surface, name: &str, images: Images) -> (Value, Vec<u8>) {
    debug_assert_eq!(surface.uvs.len(), surface.positions.len());
    let tangents = vertex_tangents(surface);
    let mut triangles: Vec<Vec<[u32; 3]>> = vec![Vec::new(); surface.parts.len()];
    for (tri, &part) in surface.triangles.iter().zip(&surface.triangle_part) {
        triangles[part as usize].push(*tri);
    }
    let floats = |v: &mut dyn Iterator<Item = f32>| v.flat_map(f32::to_le_bytes).collect::<Vec<u8>>();
    let mut buffer = Buffer::default();
    let (mut nodes, mut meshes, mut materials) = (Vec::new(), Vec::new(), Vec::new());
    let mut local = vec![u32::MAX; surface.positions.len()];
    for (part, tris) in surface.parts.iter().zip(&triangles).filter(|(_, t)| !t.is_empty()) {
        // The part's own vertices, in order of first use, and its triangles over them.
        let mut used: Vec<u32> = Vec::new();
        let indices: Vec<u8> = tris
            .iter()
            .flatten()
            .flat_map(|&v| {
                if local[v as usize] == u32::MAX {
                    local[v as usize] = used.len() as u32;
                    used.push(v);
                }
                local[v as usize].to_le_bytes()
            })
            .collect();
        let at = |v: &u32| *v as usize;
        let n = used.len();
        let (lo, hi) = used
            .iter()
            .map(|&v| surface.positions[v as usize])
            .fold((Vec3::splat(f32::MAX), Vec3::splat(f32::MIN)), |(lo, hi), p| {
                (lo.min(p), hi.max(p))
            });
        let bounds = json!({"min": lo.to_array(), "max": hi.to_array()});
        let position = floats(&mut used.iter().flat_map(|v| surface.positions[at(v)].to_array()));
        let position = buffer.accessor(&position, ARRAY, FLOAT, n, "VEC3", bounds);
        let normal = floats(&mut used.iter().flat_map(|v| surface.normals[at(v)].to_array()));
        let normal = buffer.accessor(&normal, ARRAY, FLOAT, n, "VEC3", json!({}));
        let uv = floats(&mut used.iter().flat_map(|v| surface.uvs[at(v)].to_array()));
        let uv = buffer.accessor(&uv, ARRAY, FLOAT, n, "VEC2", json!({}));
        let tangent = floats(&mut used.iter().flat_map(|v| tangents[at(v)].to_array()));
        let tangent = buffer.accessor(&tangent, ARRAY, FLOAT, n, "VEC4", json!({}));
        let index = buffer.accessor(&indices, ELEMENTS, UINT, tris.len() * 3, "SCALAR", json!({}));
        used.iter().for_each(|&v| local[v as usize] = u32::MAX);
        let k = meshes.len();
        nodes.push(json!({"mesh": k, "name": part.name}));
        meshes.push(json!({"name": part.name, "primitives": [{
            "attributes": {"POSITION": position, "NORMAL": normal, "TEXCOORD_0": uv, "TANGENT": tangent},
            "indices": index, "material": k, "mode": 4
        }]}));
        materials.push(json!({
            "name": part.name,
            "pbrMetallicRoughness": {
                "baseColorTexture": {"index": 0},
                "metallicFactor": 0.0,
                "roughnessFactor": ROUGHNESS
            },
            "normalTexture": {"index": 1}
        }));
    }
    let image_list = match images {
        Images::Files(maps) => json!([{"uri": maps.base_color}, {"uri": maps.normal}]),
        Images::Embedded(maps) => {
            let color = buffer.view(maps.base_color, None);
            let normal = buffer.view(maps.normal, None);
            json!([
                {"bufferView": color, "mimeType": "image/png", "name": format!("{name}.color")},
                {"bufferView": normal, "mimeType": "image/png", "name": format!("{name}.normal")}
            ])
        }
    };
    // Linear magnification, trilinear minification, clamped at the edges (the charts are padded).
    let (linear, trilinear, clamp) = (9729, 9987, 33071);
    let doc = json!({
        "asset": {"version": "2.0", "generator": concat!("impasto ", env!("CARGO_PKG_VERSION"))},
        "scene": 0,
        "scenes": [{"name": name, "nodes": (0..nodes.len()).collect::<Vec<_>>()}],
        "nodes": nodes,
        "meshes": meshes,
        "materials": materials,
        "textures": [{"source": 0, "sampler": 0}, {"source": 1, "sampler": 0}],
        "images": image_list,
        "samplers": [{"magFilter": linear, "minFilter": trilinear, "wrapS": clamp, "wrapT": clamp}],
        "buffers": [{"byteLength": buffer.bytes.len()}],
        "bufferViews": buffer.views,
        "accessors": buffer.accessors,
    });
    (doc, buffer.bytes)
}

/// Unit tangents per vertex along +u, with w the sign that makes `cross(normal, tangent) · w`
/// point up the texture image (toward −v), as glTF's normal maps read them. Each vertex sums its
/// triangles' dP/du and dP/d(−v), then the tangent is made perpendicular to its normal; a vertex
/// whose triangles have no UV area takes any tangent perpendicular to its normal.
pub fn vertex_tangents(surface: &Surface) -> Vec<Vec4> {
    let n = surface.positions.len();
    let (mut along_u, mut up) = (vec![Vec3::ZERO; n], vec![Vec3::ZERO; n]);
    for (t, tri) in surface.triangles.iter().enumerate() {
        let [a, b, c] = surface.corners(t);
        let [ta, tb, tc] = tri.map(|i| surface.uvs[i as usize]);
        let (e1, e2, d1, d2) = (b - a, c - a, tb - ta, tc - ta);
        let det = d1.perp_dot(d2);
        if det.abs() < 1e-20 {
            continue;
        }
        let du = (e1 * d2.y - e2 * d1.y) / det;
        let dv = (e2 * d1.x - e1 * d2.x) / det;
        for &i in tri {
            along_u[i as usize] += du;
            up[i as usize] -= dv;
        }
    }
    (0..n)
        .map(|i| {
            let normal = surface.normals[i];
            let t = along_u[i] - normal * normal.dot(along_u[i]);
            let t = t.try_normalize().unwrap_or_else(|| normal.any_orthonormal_vector());
            let w = if normal.cross(t).dot(up[i]) < 0.0 { -1.0 } else { 1.0 };
            t.extend(w)
        })
        .collect()
}

/// Refuses, before any work, what would stop `names` from all being written into `dir`: `dir`
/// being something other than a folder, or a name there held by a folder, a read-only file, a
/// device, FIFO or socket. Errors name the path.
pub fn check_folder(dir: &Path, names: &[String]) -> Result<()> {
    match std::fs::metadata(dir) {
        Ok(m) if !m.is_dir() => {
            return Err(Error::io(dir, std::io::Error::other("is not a folder")));
        }
        Ok(_) => {}
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(()),
        Err(e) => return Err(Error::io(dir, e)),
    }
    for name in names {
        let path = dir.join(name);
        super::check_writable(&path)?;
        if std::fs::metadata(&path).is_ok_and(|m| !m.is_file()) {
            return Err(Error::io(
                &path,
                std::io::Error::other("is not a regular file (a device or FIFO): not replacing it"),
            ));
        }
    }
    Ok(())
}

/// Writes `files` (name, bytes) into `dir` all together or not at all. Each is written into a
/// fresh hidden folder beside `dir` and synced, then `check` is run on that folder. A missing
/// `dir` is that folder renamed into place; into an existing one each file is moved in, the file
/// it replaces kept aside until all are in, so that a failure at any step puts every replaced
/// file back. On failure `dir` is as it was, and folders made for it are removed again.
pub fn write_folder(dir: &Path, files: &[(String, Vec<u8>)], check: impl FnOnce(&Path) -> Result<()>) -> Result<()> {
    let names: Vec<String> = files.iter().map(|(name, _)| name.clone()).collect();
    check_folder(dir, &names)?;
    let beside = match dir.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    let made = super::create_folders(beside)?;
    let result = staging_folder(beside).and_then(|staging| {
        let done = stage(&staging, dir, files)
            .and_then(|()| check(&staging))
            .and_then(|()| move_in(&staging, dir, &names));
        let _ = std::fs::remove_dir_all(&staging);
        done
    });
    if result.is_err() {
        super::remove_empty_folders(&made);
    }
    result
}

/// A new folder `.impasto.<pid>.<n>.bake.tmp` in `beside`, never one that exists already, so
/// bakes beside one another (in one process or several) never share one.
fn staging_folder(beside: &Path) -> Result<PathBuf> {
    static COUNTER: AtomicU32 = AtomicU32::new(0);
    loop {
        let n = COUNTER.fetch_add(1, Ordering::Relaxed);
        let staging = beside.join(format!(".impasto.{}.{n}.bake.tmp", std::process::id()));
        match std::fs::create_dir(&staging) {
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => continue,
            other => return other.map(|()| staging).map_err(|e| Error::io(beside, e)),
        }
    }
}

/// Writes and syncs `files` into the fresh folder `staging`; errors name the file in `dir`.
fn stage(staging: &Path, dir: &Path, files: &[(String, Vec<u8>)]) -> Result<()> {
    for (name, bytes) in files {
        std::fs::File::create(staging.join(name))
            .and_then(|mut f| f.write_all(bytes).and_then(|()| f.sync_all()))
            .map_err(|e| Error::io(&dir.join(name), e))?;
    }
    Ok(())
}

/// Moves the staged `names` into `dir`: all in one rename when `dir` is missing, else one by one,
/// each replaced file moved into `staging/old` first and every step undone on a failure.
fn move_in<'a>(staging: &Path, dir: &Path, names: &'a [String]) -> Result<()> {
    if std::fs::symlink_metadata(dir).is_err() {
        return std::fs::rename(staging, dir).map_err(|e| Error::io(dir, e));
    }
    let old = staging.join("old");
    std::fs::create_dir(&old).map_err(|e| Error::io(staging, e))?;
    // Per name moved in: whether a replaced file was kept aside.
    let mut done: Vec<(&'a String, bool)> = Vec::new();
    let mut step = |name: &'a String| -> std::io::Result<()> {
        let to = dir.join(name);
        // Only a file (or link) is set aside: a folder that took the name since the check stays.
        if std::fs::symlink_metadata(&to).is_ok_and(|m| m.is_dir()) {
            return Err(std::io::Error::new(std::io::ErrorKind::IsADirectory, "is a directory"));
        }
        let kept = match std::fs::rename(&to, old.join(name)) {
            Ok(()) => true,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => false,
            Err(e) => return Err(e),
        };
        done.push((name, kept));
        std::fs::rename(staging.join(name), &to)
    };
    let failed = names
        .iter()
        .find_map(|name| step(name).err().map(|e| Error::io(&dir.join(name), e)));
    let Some(error) = failed else {
        return Ok(());
    };
    for (name, kept) in done.into_iter().rev() {
        let to = dir.join(name);
        let _ = if kept {
            std::fs::rename(old.join(name), &to)
        } else {
            std::fs::remove_file(&to)
        };
    }
    Err(error)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::surface::geometry::{MeshData, Part, Vertices};
    use glam::{Mat4, Vec2};

    /// A unit square in the xy plane facing +z, u along +x and v down the image along −y.
    fn square() -> Surface {
        let p = [Vec3::ZERO, Vec3::X, Vec3::new(1.0, 1.0, 0.0), Vec3::Y];
        let uv = [
            Vec2::new(0.0, 1.0),
            Vec2::new(1.0, 1.0),
            Vec2::new(1.0, 0.0),
            Vec2::ZERO,
        ];
        let mut m = MeshData::new(vec![Part {
            name: "square".into(),
            base_color: Vec3::ONE,
            texture: None,
        }]);
        let vertices = Vertices {
            uvs: Some(&uv),
            ..Vertices::new(&p)
        };
        m.append(0, vertices, [[0, 1, 2], [0, 2, 3]]);
        Surface::assemble(vec![("square".into(), Mat4::IDENTITY, m)])
    }

    #[test]
    fn tangents_run_along_u_and_the_bitangent_up_the_image() {
        let s = square();
        for (t, n) in vertex_tangents(&s).iter().zip(&s.normals) {
            assert!((t.truncate() - Vec3::X).length() < 1e-5, "{t}");
            // Up the image is toward v = 0, which is +y here.
            let bitangent = n.cross(t.truncate()) * t.w;
            assert!((bitangent - Vec3::Y).length() < 1e-5, "{bitangent}");
        }
        // Mirrored in u: the tangent turns round and w flips so the bitangent stays up.
        let mut mirrored = square();
        mirrored.uvs.iter_mut().for_each(|uv| uv.x = 1.0 - uv.x);
        for (t, n) in vertex_tangents(&mirrored).iter().zip(&mirrored.normals) {
            assert!((t.truncate() + Vec3::X).length() < 1e-5, "{t}");
            assert!((n.cross(t.truncate()) * t.w - Vec3::Y).length() < 1e-5);
        }
    }

    #[test]
    fn the_json_names_its_buffer_with_the_right_length() {
        let s = square();
        let maps = MaterialMaps {
            base_color: "sq.color.png",
            normal: "sq.normal.png",
        };
        let (text, bin) = encode_gltf(&s, "sq", "sq.bin", &maps);
        let doc: serde_json::Value = serde_json::from_str(&text).unwrap();
        assert_eq!(doc["buffers"][0]["byteLength"], bin.len());
        // 4 vertices × (12 + 12 + 8 + 16) bytes and 6 indices × 4.
        assert_eq!(bin.len(), 4 * 48 + 24);
        assert_eq!(doc["images"][1]["uri"], "sq.normal.png");
        assert_eq!(doc["buffers"][0]["uri"], "sq.bin");
        assert_eq!(
            (doc["meshes"][0]["name"].as_str(), doc["materials"][0]["name"].as_str()),
            (Some("square"), Some("square"))
        );
    }
}
