//! Mesh loaders: OBJ (tobj), glTF 2.0 / GLB (gltf) and the built-in procedural head, all into `MeshData`.

use std::cell::RefCell;
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use glam::{Mat4, Vec2, Vec3, Vec4};
use gltf::accessor::{DataType, Dimensions};

use crate::error::{Error, Result};
use crate::surface::geometry::{MeshData, Part, Texture, Vertices};
use crate::surface::head;

/// Neutral clay for meshes that bring no colour of their own.
pub(crate) const CLAY: Vec3 = Vec3::new(0.55, 0.42, 0.33);

/// The most triangles one mesh file may place, counted before any is read: the largest real head
/// we test has 1.75M, and a 200x repeated primitive on 100 nodes (79M) aborted allocating.
pub const MAX_TRIANGLES: u64 = 20_000_000;

/// Refuses `count` triangles when they are over `MAX_TRIANGLES`.
fn check_triangle_budget(path: &Path, count: u64) -> Result<()> {
    if count > MAX_TRIANGLES {
        return Err(Error::mesh(
            path,
            format!("the file places {count} triangles: the limit is {MAX_TRIANGLES}"),
        ));
    }
    Ok(())
}

/// A text file's content without the UTF-8 byte order mark that Windows exporters write.
fn strip_bom(text: &str) -> &str {
    text.strip_prefix('\u{FEFF}').unwrap_or(text)
}

/// Loads a mesh file by its extension. Each returned item is one placed object: its name,
/// its model matrix within the file (glTF node transforms; identity for OBJ) and its data.
pub fn load_mesh_file(path: &Path) -> Result<Vec<(String, Mat4, MeshData)>> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase();
    let items = match ext.as_str() {
        "obj" => vec![(stem(path), Mat4::IDENTITY, load_obj(path)?)],
        "gltf" | "glb" => load_gltf(path)?,
        _ => {
            let found = match ext.as_str() {
                "" => "a file without an extension".to_string(),
                ext => format!("`.{ext}`"),
            };
            return Err(Error::mesh(
                path,
                format!("unsupported mesh format {found}: supported formats are .obj, .gltf and .glb"),
            ));
        }
    };
    let triangles: usize = items.iter().map(|(_, _, m)| m.triangles.len()).sum();
    if triangles == 0 {
        return Err(Error::mesh(path, "the mesh has no (non-degenerate) triangles"));
    }
    Ok(items)
}

fn stem(path: &Path) -> String {
    path.file_stem().and_then(|s| s.to_str()).unwrap_or("mesh").to_string()
}

/// The built-in head: one object, one part per SDF piece (skin, eyes, hair, beard, eyebrows).
pub fn builtin_head(cell: f32) -> MeshData {
    let pieces = head::build_head(cell);
    let parts = pieces
        .iter()
        .map(|p| Part {
            name: p.name.to_string(),
            base_color: p.base_color,
            texture: None,
        })
        .collect();
    let mut data = MeshData::new(parts);
    for (i, piece) in pieces.iter().enumerate() {
        let m = &piece.mesh;
        let vertices = Vertices {
            normals: Some(&m.normals),
            colors: piece.colors.as_deref(),
            ..Vertices::new(&m.positions)
        };
        data.append(i as u32, vertices, m.triangles.iter().copied());
    }
    data
}

/// OBJ: every object/group becomes a part; `Kd` from the material library gives its colour and
/// `map_Kd` (relative to the library) its texture, multiplied as in the MTL format.
///
/// The file is read as bytes and decoded lossily, so Latin-1 names and comments load; a leading
/// byte order mark is dropped. A material library that is missing leaves the parts clay-coloured
/// (exports often leave it behind); one that is there must parse. `Kd` above 1 (some exporters
/// write it) is clamped to 1.
pub fn load_obj(path: &Path) -> Result<MeshData> {
    let bytes = crate::input::read(path, u64::MAX).map_err(|e| Error::io(path, e))?;
    let text = String::from_utf8_lossy(&bytes);
    let text = strip_bom(&text);
    let dir = path.parent().unwrap_or(Path::new("."));
    let mtl_error: RefCell<Option<Error>> = RefCell::new(None);
    // Each material library's folder and how many materials it brings, in the order tobj appends
    // them, so a material's `map_Kd` is found relative to its own library.
    let libraries: RefCell<Vec<(PathBuf, usize)>> = RefCell::new(Vec::new());
    let load_mtl = |lib: &Path| {
        let file = dir.join(lib);
        let loaded = load_mtl(&file).unwrap_or_else(|e| {
            let e = Error::mesh(path, format!("material library {}: {e}", file.display()));
            mtl_error.borrow_mut().get_or_insert(e);
            Err(tobj::LoadError::MaterialParseError)
        });
        if let Ok((materials, _)) = &loaded {
            let folder = file.parent().unwrap_or(Path::new(".")).to_path_buf();
            libraries.borrow_mut().push((folder, materials.len()));
        }
        loaded
    };
    let triangles = scan_obj(text).map_err(|(line, what)| Error::mesh(path, format!("line {line}: {what}")))?;
    check_triangle_budget(path, triangles)?;
    let parsed = tobj::load_obj_buf(&mut text.as_bytes(), &OBJ_OPTIONS, load_mtl);
    if let Some(e) = mtl_error.into_inner() {
        return Err(e);
    }
    let (models, materials) = parsed.map_err(|e| obj_error(path, text, e))?;
    let materials = materials.unwrap_or_default();
    let textures = obj_textures(path, &materials, &libraries.into_inner())?;
    let finite = |v: &[f32]| v.iter().all(|x| x.is_finite());
    if !models.iter().all(|m| {
        let m = &m.mesh;
        finite(&m.positions) && finite(&m.normals) && finite(&m.texcoords) && finite(&m.vertex_color)
    }) {
        let at = find_non_finite_line(text).map_or(String::new(), |l| format!("line {l}: "));
        return Err(Error::mesh(
            path,
            format!("{at}vertex data must be finite numbers (f32 reaches about 3.4e38)"),
        ));
    }
    let mut parts: Vec<Part> = Vec::new();
    let mut part_by_name: HashMap<String, u32> = HashMap::new();
    let mut data = MeshData::new(Vec::new());
    for model in &models {
        let m = &model.mesh;
        let material = m.material_id.filter(|&i| i < materials.len());
        // A texture is looked up with the UVs; without them it cannot be, and the part keeps `Kd`.
        let texture = material
            .and_then(|i| textures[i].clone())
            .filter(|_| !m.texcoords.is_empty());
        // `map_Kd` without `Kd` is the texture as it is.
        let plain = if texture.is_some() { Vec3::ONE } else { CLAY };
        let color = material
            .and_then(|i| materials[i].diffuse)
            .map(|kd| Vec3::from(kd).min(Vec3::ONE))
            .unwrap_or(plain);
        let name = if model.name.is_empty() || model.name == "unnamed_object" {
            stem(path)
        } else {
            model.name.clone()
        };
        let part = *part_by_name.entry(name).or_insert_with_key(|name| {
            parts.push(Part {
                name: name.clone(),
                base_color: color,
                texture,
            });
            (parts.len() - 1) as u32
        });
        let positions: Vec<Vec3> = m
            .positions
            .chunks_exact(3)
            .map(|c| Vec3::new(c[0], c[1], c[2]))
            .collect();
        let normals: Vec<Vec3> = m.normals.chunks_exact(3).map(|c| Vec3::new(c[0], c[1], c[2])).collect();
        let uvs: Vec<Vec2> = m
            .texcoords
            .chunks_exact(2)
            .map(|c| Vec2::new(c[0], 1.0 - c[1]))
            .collect();
        let colors: Vec<Vec3> = m
            .vertex_color
            .chunks_exact(3)
            .map(|c| Vec3::new(c[0], c[1], c[2]))
            .collect();
        let tris = m.indices.chunks_exact(3).map(|c| [c[0], c[1], c[2]]);
        let vertices = Vertices {
            positions: &positions,
            normals: (!normals.is_empty()).then_some(&normals[..]),
            uvs: (!uvs.is_empty()).then_some(&uvs[..]),
            colors: (!colors.is_empty()).then_some(&colors[..]),
        };
        data.append(part, vertices, tris);
    }
    data.parts = parts;
    data.orient_outward();
    Ok(data)
}

/// Each material's `map_Kd` texture, read from its path relative to the material library that
/// names it (each file once); a texture named but missing or unreadable is an error naming the
/// material and the file.
fn obj_textures(
    path: &Path,
    materials: &[tobj::Material],
    libraries: &[(PathBuf, usize)],
) -> Result<Vec<Option<Arc<Texture>>>> {
    let mut folders = libraries.iter().flat_map(|(folder, n)| std::iter::repeat_n(folder, *n));
    let mut read: HashMap<PathBuf, Arc<Texture>> = HashMap::new();
    let mut out = Vec::with_capacity(materials.len());
    for material in materials {
        let folder = folders.next().map_or(Path::new("."), |f| f.as_path());
        let Some(name) = material.diffuse_texture.as_deref().filter(|n| !n.trim().is_empty()) else {
            out.push(None);
            continue;
        };
        let file = folder.join(name.trim());
        let texture = match read.get(&file) {
            Some(t) => t.clone(),
            None => {
                let t = Arc::new(Texture::read(&file).map_err(|e| {
                    Error::mesh(
                        path,
                        format!("material `{}`: map_Kd {}: {e}", material.name, file.display()),
                    )
                })?);
                read.insert(file, t.clone());
                t
            }
        };
        out.push(Some(texture));
    }
    Ok(out)
}

/// Reads a material library as bytes, like the OBJ. One that is missing gives no materials; one
/// that cannot be read or does not parse is an error (said with its line), for the OBJ to name.
fn load_mtl(file: &Path) -> std::result::Result<tobj::MTLLoadResult, String> {
    let bytes = match crate::input::read(file, crate::input::MAX_TEXT_BYTES) {
        Ok(bytes) => bytes,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            crate::inputs::note_absent(file);
            return Ok(Err(tobj::LoadError::OpenFileFailed));
        }
        Err(e) => return Err(e.to_string()),
    };
    let text = String::from_utf8_lossy(&bytes);
    let text = strip_bom(&text);
    if let Some((line, what)) = find_bad_mtl_line(text) {
        return Err(format!("line {line}: {what}"));
    }
    let result = tobj::load_mtl_buf(&mut text.as_bytes());
    if let Err(e) = &result {
        let fails = |prefix: &str| tobj::load_mtl_buf(&mut prefix.as_bytes()).is_err();
        return Err(match first_failing_line(text, fails) {
            Some(line) => format!("line {line}: {e}"),
            None => e.to_string(),
        });
    }
    Ok(result)
}

/// Lines (`l 1 2`) are dropped: triangulated they would put two indices into the triangle list
/// and shift every triangle after them. Faces of one or two vertices are refused by `scan_obj`.
const OBJ_OPTIONS: tobj::LoadOptions = tobj::LoadOptions {
    triangulate: true,
    single_index: true,
    ignore_points: true,
    ignore_lines: true,
};

/// tobj says what went wrong but not where, and accepts some nonsense (a face reference before
/// the first vertex wraps around to a huge index): the scan of `find_bad_obj_line` runs first and
/// names the line. Should tobj still refuse the file, bisecting over prefixes finds the first line
/// it fails on (about 20 re-parses for a million lines).
fn obj_error(path: &Path, text: &str, e: tobj::LoadError) -> Error {
    let fails = |prefix: &str| {
        tobj::load_obj_buf(&mut prefix.as_bytes(), &OBJ_OPTIONS, |_| {
            Err(tobj::LoadError::OpenFileFailed)
        })
        .is_err()
    };
    match first_failing_line(text, fails) {
        Some(line) => Error::mesh(path, format!("line {line}: {e}")),
        None => Error::mesh(path, format!("OBJ parse error: {e}")),
    }
}

/// The 1-based number of the line whose inclusion first makes `fails` true for the file's
/// prefix, given that it is true for the whole `text`; `None` if it is not.
fn first_failing_line(text: &str, fails: impl Fn(&str) -> bool) -> Option<usize> {
    let ends: Vec<usize> = text
        .split_inclusive('\n')
        .scan(0, |end, l| {
            *end += l.len();
            Some(*end)
        })
        .collect();
    if !fails(text) {
        return None;
    }
    // Invariant: the prefix of `lo` lines parses, the prefix of `hi` lines fails.
    let (mut lo, mut hi) = (0, ends.len());
    while hi - lo > 1 {
        let mid = (lo + hi) / 2;
        if fails(&text[..ends[mid - 1]]) {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    Some(hi)
}

/// Scans OBJ text for the first line tobj rejects (with its rules: `vt` needs two numbers, a `v`
/// may carry a `w` or an RGB colour), for faces of fewer than three vertices (tobj drops them
/// silently) and for face references to vertices not defined above, which tobj may wrap around:
/// the (1-based line, problem) of the first, or else the number of triangles the faces make (a
/// face of k vertices makes k - 2). It costs about a fifth of tobj's own parse.
fn scan_obj(text: &str) -> std::result::Result<u64, (usize, String)> {
    let (mut nv, mut nt, mut nn) = (0i64, 0i64, 0i64);
    let mut triangles = 0u64;
    let number = |w: &&str| w.parse::<f32>().is_ok();
    // One buffer for every line's words: a fresh Vec per line made this scan cost as much as tobj.
    let mut args: Vec<&str> = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let mut words = line.split_whitespace();
        let Some(tag) = words.next() else { continue };
        if !matches!(tag, "v" | "vt" | "vn" | "f" | "l" | "usemtl") {
            continue;
        }
        args.clear();
        args.extend(words);
        let numbers = |n: usize| args.len() >= n && args[..n].iter().all(number);
        let problem = match tag {
            "v" if !numbers(3) => Some("expected `v x y z` with three numbers".to_string()),
            "v" => match &args[3..] {
                [] | [_, _, _] => None,
                [w] if !number(w) => Some(format!("the `w` of `v x y z w` must be a number, found `{w}`")),
                [w] if w.parse::<f32>() == Ok(0.0) => Some("`v x y z w` with w = 0 divides by zero".to_string()),
                [_] => None,
                more => Some(format!(
                    "expected `v x y z`, `v x y z w` or `v x y z r g b`, found {} numbers",
                    3 + more.len()
                )),
            },
            "vt" if !numbers(2) => Some("expected `vt u v` with two numbers".to_string()),
            "vn" if !numbers(3) => Some("expected `vn x y z` with three numbers".to_string()),
            "usemtl" if args.is_empty() => Some("`usemtl` needs a material name".to_string()),
            "f" if args.len() < 3 => Some(format!(
                "a face needs at least 3 vertices, found {}",
                ["none", "1", "2"][args.len()]
            )),
            "f" | "l" => args.iter().find_map(|a| {
                let mut refs = a.split('/');
                let first = [refs.next(), refs.next(), refs.next()];
                if refs.any(|r| !r.is_empty()) {
                    return Some(format!(
                        "`{a}` is not a face vertex reference (`v`, `v/vt`, `v/vt/vn` or `v//vn`)"
                    ));
                }
                let counts = [(nv, "vertex"), (nt, "texture coordinate"), (nn, "normal")];
                first
                    .iter()
                    .flatten()
                    .zip(counts)
                    .find_map(|(r, (count, what))| match r.parse::<i64>() {
                        _ if r.is_empty() => None,
                        Err(_) => Some(format!("`{a}` is not a face vertex reference")),
                        // Lines are skipped unchecked, as tobj skips them.
                        Ok(_) if tag == "l" => None,
                        Ok(k) if (k > 0 && k <= count) || (k < 0 && -k <= count) => None,
                        Ok(k) => Some(format!("face refers to {what} {k}, but only {count} are defined above")),
                    })
            }),
            _ => None,
        };
        if let Some(p) = problem {
            return Err((i + 1, p));
        }
        match tag {
            "v" => nv += 1,
            "vt" => nt += 1,
            "vn" => nn += 1,
            "f" => triangles += args.len() as u64 - 2,
            _ => {}
        }
    }
    Ok(triangles)
}

/// The first colour line (`Ka`, `Kd`, `Ks`, `Ke`) of a material library with fewer than three
/// words (tobj panics on those instead of refusing them), or a `Kd` that is not finite or is
/// negative (`nan` and `1e39` read as NaN and infinity and would paint NaN).
fn find_bad_mtl_line(text: &str) -> Option<(usize, String)> {
    let mut material = None;
    text.lines().enumerate().find_map(|(i, line)| {
        let mut words = line.split_whitespace();
        let tag = words.next()?;
        if tag == "newmtl" {
            material = words.next();
            return None;
        }
        if !matches!(tag, "Ka" | "Kd" | "Ks" | "Ke") {
            return None;
        }
        let args: Vec<&str> = words.collect();
        if args.len() < 3 {
            return Some((i + 1, format!("expected `{tag} r g b` with three numbers")));
        }
        let bad = |w: &&&str| w.parse::<f32>().is_ok_and(|x| !x.is_finite() || x < 0.0);
        let found = args[..3].iter().find(bad).filter(|_| tag == "Kd")?;
        let whose = material.map_or(String::new(), |m| format!(" (material `{m}`)"));
        let beyond = match found.parse::<f32>() {
            Ok(x) if x.is_infinite() => ", beyond f32 (about 3.4e38)",
            _ => "",
        };
        Some((
            i + 1,
            format!("Kd{whose} must be 0..1 per channel, found `{found}`{beyond}"),
        ))
    })
}

/// The first `v`, `vt` or `vn` line whose values, as tobj reads them, are not all finite f32s
/// (`nan`, `inf`, `1e39`, or `v 1 1 1 1e-39` whose `w` divides into infinity).
fn find_non_finite_line(text: &str) -> Option<usize> {
    text.lines()
        .position(|line| {
            let mut words = line.split_whitespace();
            let (tag, values): (_, Vec<f32>) = (words.next(), words.map_while(|w| w.parse().ok()).collect());
            let finite = |v: &[f32]| v.iter().all(|x| x.is_finite());
            match (tag, values.as_slice()) {
                (Some("v"), [x, y, z, w]) => !finite(&[x / w, y / w, z / w]),
                (Some("v"), v) => !finite(&v[..v.len().min(6)]),
                (Some("vt"), v) => !finite(&v[..v.len().min(2)]),
                (Some("vn"), v) => !finite(&v[..v.len().min(3)]),
                _ => false,
            }
        })
        .map(|i| i + 1)
}

/// glTF 2.0: every node of the default scene with its world transform; each primitive is a part
/// named after its mesh (or `mesh/material` when a mesh has several primitives).
///
/// Everything the reader relies on is checked before it is used, as the gltf crate trusts the
/// file: the asset version, the GLB container, each buffer's data against its byteLength, each
/// view inside its buffer, each accessor read (type, component, count inside its view), the node
/// tree (a cycle would recurse forever) and each node's transform.
pub fn load_gltf(path: &Path) -> Result<Vec<(String, Mat4, MeshData)>> {
    let bytes = crate::input::read(path, u64::MAX).map_err(|e| Error::io(path, e))?;
    let (json, blob) = split_glb(path, &bytes)?;
    check_json(path, json)?;
    let doc = gltf::Gltf::from_slice(json)
        .map_err(|e| Error::mesh(path, format!("glTF: {e}")))?
        .document;
    let base = path.parent().unwrap_or(Path::new("."));
    let buffers = load_buffers(path, base, &doc, blob)?;
    for view in doc.views() {
        let buffer = view.buffer();
        let end = view.offset().checked_add(view.length());
        if end.is_none_or(|end| end > buffer.length()) {
            return Err(Error::mesh(
                path,
                format!(
                    "buffer view {} (bytes {} to {}) runs past the end of buffer {} ({} bytes)",
                    view.index(),
                    view.offset(),
                    end.map_or("beyond".to_string(), |e| e.to_string()),
                    buffer.index(),
                    buffer.length()
                ),
            ));
        }
    }
    let textures = load_images(path, base, &doc, &buffers)?;
    let scene = doc.default_scene().or_else(|| doc.scenes().next());
    let Some(scene) = scene else {
        return Err(Error::mesh(path, "glTF file has no scene"));
    };
    check_materials(path, &doc)?;
    let mut out = Vec::new();
    let nodes = scene_tree(path, &doc, &scene)?;
    count_scene_triangles(path, &nodes)?;
    let mut worlds: Vec<Mat4> = Vec::with_capacity(nodes.len());
    for (node, parent) in &nodes {
        let local = node_matrix(path, node)?;
        let world = parent.map_or(Mat4::IDENTITY, |p| worlds[p]) * local;
        worlds.push(world);
        let Some(mesh) = node.mesh() else { continue };
        check_world(path, node, local, world)?;
        let data = load_gltf_mesh(path, &mesh, &buffers, &textures)?;
        if data.positions.iter().any(|p| !world.transform_point3(*p).is_finite()) {
            return Err(Error::mesh(
                path,
                format!(
                    "{}: its transform takes {} beyond the f32 range",
                    node_label(node),
                    mesh_label(&mesh)
                ),
            ));
        }
        if !data.triangles.is_empty() {
            out.push((mesh_name(&mesh), world, data));
        }
    }
    Ok(out)
}

/// The triangles a primitive makes from its index (or vertex) count, by its mode; `None` for
/// points and lines, which are skipped.
fn primitive_triangles(prim: &gltf::Primitive) -> Option<u64> {
    use gltf::mesh::Mode;
    let count = prim
        .indices()
        .or_else(|| prim.get(&gltf::Semantic::Positions))
        .map_or(0, |a| a.count() as u64);
    match prim.mode() {
        Mode::Triangles => Some(count / 3),
        Mode::TriangleStrip | Mode::TriangleFan => Some(count.saturating_sub(2)),
        _ => None,
    }
}

fn mode_name(mode: gltf::mesh::Mode) -> &'static str {
    use gltf::mesh::Mode;
    match mode {
        Mode::Points => "POINTS",
        Mode::Lines => "LINES",
        Mode::LineLoop => "LINE_LOOP",
        Mode::LineStrip => "LINE_STRIP",
        Mode::Triangles => "TRIANGLES",
        Mode::TriangleStrip => "TRIANGLE_STRIP",
        Mode::TriangleFan => "TRIANGLE_FAN",
    }
}

/// Counts the triangles the scene's mesh nodes place, from the accessor counts alone, and refuses
/// over `MAX_TRIANGLES` before any primitive is read; a scene of points and lines only is refused
/// naming the modes it has.
fn count_scene_triangles(path: &Path, nodes: &[(gltf::Node, Option<usize>)]) -> Result<()> {
    let mut triangles = 0u64;
    let mut has_triangle_primitive = false;
    let mut skipped: Vec<&str> = Vec::new();
    for prim in nodes.iter().filter_map(|(n, _)| n.mesh()).flat_map(|m| m.primitives()) {
        match primitive_triangles(&prim) {
            Some(n) => {
                has_triangle_primitive = true;
                triangles = triangles.saturating_add(n);
            }
            None => {
                let name = mode_name(prim.mode());
                if !skipped.contains(&name) {
                    skipped.push(name);
                }
            }
        }
    }
    if !has_triangle_primitive && !skipped.is_empty() {
        return Err(Error::mesh(
            path,
            format!(
                "the scene has only {} primitives: expected TRIANGLES, TRIANGLE_STRIP or TRIANGLE_FAN",
                skipped.join(", ")
            ),
        ));
    }
    check_triangle_budget(path, triangles)
}

/// Every material's base colour factor is finite and not negative; above 1 is clamped where it
/// is used, as exporters write such factors.
fn check_materials(path: &Path, doc: &gltf::Document) -> Result<()> {
    for material in doc.materials() {
        let f = material.pbr_metallic_roughness().base_color_factor();
        if f.iter().any(|x| !x.is_finite() || *x < 0.0) {
            let label = format!(
                "material {}{}",
                material.index().map_or("(default)".to_string(), |i| i.to_string()),
                quoted_name(material.name())
            );
            return Err(Error::mesh(
                path,
                format!(
                    "{label}: baseColorFactor is {f:?}: expected finite values, 0..1 per channel (f32 reaches about 3.4e38)"
                ),
            ));
        }
    }
    Ok(())
}

/// Splits a GLB into its JSON and binary chunk after checking the container; any other file is
/// all JSON. The crate would read a truncated GLB as "failed to fill whole buffer".
fn split_glb<'a>(path: &Path, bytes: &'a [u8]) -> Result<(&'a [u8], Option<Vec<u8>>)> {
    if !bytes.starts_with(b"glTF") {
        return Ok((bytes, None));
    }
    let word = |at: usize| {
        bytes
            .get(at..at + 4)
            .map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as usize)
    };
    let (Some(version), Some(length)) = (word(4), word(8)) else {
        return Err(Error::mesh(
            path,
            format!("truncated GLB: {} bytes, less than the 12-byte header", bytes.len()),
        ));
    };
    if version != 2 {
        return Err(Error::mesh(
            path,
            format!("GLB container version {version}: expected glTF 2.0 (version 2)"),
        ));
    }
    if length > bytes.len() {
        return Err(Error::mesh(
            path,
            format!(
                "truncated GLB: the header says {length} bytes, the file has {}",
                bytes.len()
            ),
        ));
    }
    let (mut json, mut bin, mut at) = (None, None, 12);
    while at < length {
        let (Some(size), Some(kind)) = (word(at), word(at + 4)) else {
            return Err(Error::mesh(
                path,
                format!("truncated GLB: a chunk header at byte {at} runs past the {length} bytes"),
            ));
        };
        let body = at + 8..at + 8 + size;
        if body.end > length {
            return Err(Error::mesh(
                path,
                format!(
                    "truncated GLB: the chunk at byte {at} says {size} bytes, {} remain",
                    length.saturating_sub(at + 8)
                ),
            ));
        }
        match kind {
            GLB_JSON if json.is_none() => json = Some(&bytes[body.clone()]),
            GLB_BIN if json.is_some() && bin.is_none() => bin = Some(bytes[body.clone()].to_vec()),
            _ if json.is_none() => {
                return Err(Error::mesh(path, "the first GLB chunk is not the JSON chunk"));
            }
            // Chunks of other types are for extensions; the spec says to skip them.
            _ => {}
        }
        at = body.end;
    }
    match json {
        Some(json) => Ok((json, bin)),
        None => Err(Error::mesh(path, "the GLB has no JSON chunk")),
    }
}

const GLB_JSON: usize = 0x4E4F_534A;
const GLB_BIN: usize = 0x004E_4942;

/// What the gltf crate needs before it parses and validates the JSON: glTF 2.0 (1.0 and assets
/// that need a newer glTF would fail the 2.0 schema with a less useful message), POSITION
/// accessor indices in range (its validation indexes the accessors with them and panics), an
/// image source for every image (the crate unwraps it) and nodes with a matrix or TRS, not both
/// (the crate silently uses the matrix).
fn check_json(path: &Path, json: &[u8]) -> Result<()> {
    let root: gltf::json::Value =
        gltf::json::deserialize::from_slice(json).map_err(|e| Error::mesh(path, format!("glTF JSON: {e}")))?;
    let asset = &root["asset"];
    let version = asset["version"].as_str();
    if version.is_none_or(|v| v.split('.').next() != Some("2")) {
        let found = match (version, &asset["version"]) {
            (Some(v), _) => format!("`{v}`"),
            (None, gltf::json::Value::Null) => "missing".to_string(),
            (None, other) => format!("{other}, not a string"),
        };
        return Err(Error::mesh(
            path,
            format!("asset.version is {found}: expected glTF 2.0"),
        ));
    }
    if let Some(min) = asset["minVersion"].as_str().filter(|&m| m != "2.0") {
        return Err(Error::mesh(
            path,
            format!("asset.minVersion is `{min}`: expected glTF 2.0"),
        ));
    }
    let accessors = root["accessors"].as_array().map_or(0, Vec::len);
    let meshes = root["meshes"].as_array().into_iter().flatten().enumerate();
    for (m, mesh) in meshes {
        let primitives = mesh["primitives"].as_array().into_iter().flatten().enumerate();
        for (k, prim) in primitives {
            let position = prim["attributes"]["POSITION"].as_u64();
            if let Some(a) = position.filter(|&a| a >= accessors as u64) {
                return Err(Error::mesh(
                    path,
                    format!("mesh {m} primitive {k}: POSITION is accessor {a}, but there are {accessors} accessors"),
                ));
            }
        }
    }
    let images = root["images"].as_array().into_iter().flatten().enumerate();
    for (i, image) in images {
        if image.get("uri").is_none() && image.get("bufferView").is_none() {
            return Err(Error::mesh(
                path,
                format!(
                    "image {i}{} has neither `uri` nor `bufferView`: expected one of them",
                    quoted_name(image["name"].as_str())
                ),
            ));
        }
    }
    let nodes = root["nodes"].as_array().into_iter().flatten().enumerate();
    for (i, node) in nodes {
        let trs = ["translation", "rotation", "scale"]
            .into_iter()
            .find(|k| node.get(k).is_some());
        if let Some(trs) = trs.filter(|_| node.get("matrix").is_some()) {
            return Err(Error::mesh(
                path,
                format!(
                    "node {i}{} has both `matrix` and `{trs}`: glTF allows one or the other",
                    quoted_name(node["name"].as_str())
                ),
            ));
        }
    }
    Ok(())
}

/// Each buffer's bytes: the GLB binary chunk, a base64 `data:` URI or a file beside the glTF
/// (a regular file, read up to its byteLength: a URI can name anything, `/dev/zero` too).
fn load_buffers(
    path: &Path,
    base: &Path,
    doc: &gltf::Document,
    mut blob: Option<Vec<u8>>,
) -> Result<Vec<gltf::buffer::Data>> {
    let mut out = Vec::new();
    for buffer in doc.buffers() {
        let label = format!("buffer {}{}", buffer.index(), quoted_name(buffer.name()));
        let data = match buffer.source() {
            gltf::buffer::Source::Bin => blob.take().ok_or_else(|| {
                Error::mesh(
                    path,
                    format!("{label} has no URI and there is no GLB binary chunk for it"),
                )
            })?,
            gltf::buffer::Source::Uri(uri) if uri.starts_with("data:") => {
                gltf::buffer::Data::from_source(buffer.source(), None)
                    .map_err(|e| Error::mesh(path, format!("{label}: its data URI does not decode: {e}")))?
                    .0
            }
            gltf::buffer::Source::Uri(uri) => {
                let file = uri_file(path, base, &label, uri)?;
                // The first byteLength bytes: a file may run on past its buffer.
                crate::input::read_prefix(&file, buffer.length() as u64)
                    .map_err(|e| Error::mesh(path, format!("{label} refers to {}: {e}", file.display())))?
            }
        };
        if data.len() < buffer.length() {
            return Err(Error::mesh(
                path,
                format!(
                    "{label} has {} bytes, but its byteLength says {}",
                    data.len(),
                    buffer.length()
                ),
            ));
        }
        out.push(gltf::buffer::Data(data));
    }
    Ok(out)
}

/// Every image decoded (a missing or broken one is an error even when unused, as it is in
/// every other glTF reader): files and buffer views through the checked, budgeted reader; data
/// URIs by the gltf crate, those in a format we cannot sample becoming `None`.
fn load_images(
    path: &Path,
    base: &Path,
    doc: &gltf::Document,
    buffers: &[gltf::buffer::Data],
) -> Result<Vec<Option<Arc<Texture>>>> {
    let mut out = Vec::new();
    for image in doc.images() {
        let label = format!("image {}{}", image.index(), quoted_name(image.name()));
        let source = image.source();
        if let gltf::image::Source::Uri { uri, .. } = source
            && !uri.starts_with("data:")
        {
            let file = uri_file(path, base, &label, uri)?;
            let texture = Texture::read(&file)
                .map_err(|e| Error::mesh(path, format!("{label} refers to {}: {e}", file.display())))?;
            out.push(Some(Arc::new(texture)));
            continue;
        }
        if let gltf::image::Source::View { view, .. } = source {
            // Every view lies inside its buffer, which holds its byteLength (checked on load).
            let bytes = &buffers[view.buffer().index()][view.offset()..view.offset() + view.length()];
            let texture = Texture::decode(bytes).map_err(|e| Error::mesh(path, format!("{label}: {e}")))?;
            out.push(Some(Arc::new(texture)));
            continue;
        }
        // Only a `data:` URI is left: its bytes are in the glTF, read already.
        let data = gltf::image::Data::from_source(source, Some(base), buffers)
            .map_err(|e| Error::mesh(path, format!("{label}: {e}")))?;
        out.push(texture_from_gltf(&data));
    }
    Ok(out)
}

/// The file a buffer or image URI names: relative to the glTF's folder, or a `file:` URI.
fn uri_file(path: &Path, base: &Path, label: &str, uri: &str) -> Result<PathBuf> {
    if let Some(rest) = uri.strip_prefix("file://").or_else(|| uri.strip_prefix("file:")) {
        return Ok(PathBuf::from(percent_decode(rest)));
    }
    if uri.contains(':') {
        return Err(Error::mesh(
            path,
            format!("{label} refers to `{uri}`: only files and base64 data URIs are supported"),
        ));
    }
    Ok(base.join(percent_decode(uri)))
}

fn percent_decode(s: &str) -> String {
    let b = s.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        let hex = b.get(i + 1..i + 3).filter(|h| h.iter().all(u8::is_ascii_hexdigit));
        match hex {
            Some(h) if b[i] == b'%' => {
                let digit = |c: u8| (c as char).to_digit(16).unwrap_or(0) as u8;
                out.push(digit(h[0]) * 16 + digit(h[1]));
                i += 3;
            }
            _ => {
                out.push(b[i]);
                i += 1;
            }
        }
    }
    String::from_utf8_lossy(&out).into_owned()
}

/// The nodes of `scene` depth first, each with the position of its parent in the list. glTF nodes
/// form strict trees: a node met twice (its own ancestor, or the child of two parents) is refused,
/// as following it would recurse without end or paint the subtree twice.
fn scene_tree<'a>(
    path: &Path,
    doc: &'a gltf::Document,
    scene: &gltf::Scene<'a>,
) -> Result<Vec<(gltf::Node<'a>, Option<usize>)>> {
    // Where each node sits in the output once visited.
    let mut slot: Vec<Option<usize>> = vec![None; doc.nodes().len()];
    let mut out: Vec<(gltf::Node, Option<usize>)> = Vec::new();
    let mut stack: Vec<(gltf::Node, Option<usize>)> = scene.nodes().map(|n| (n, None)).collect();
    stack.reverse();
    while let Some((node, parent)) = stack.pop() {
        if let Some(first) = slot[node.index()] {
            let ancestors = std::iter::successors(parent, |&p| out[p].1).map(|p| out[p].0.index());
            let chain: Vec<usize> = ancestors.collect();
            let message = match chain.iter().position(|&a| a == node.index()) {
                Some(k) => {
                    let mut cycle: Vec<String> = chain[..=k]
                        .iter()
                        .rev()
                        .chain([&node.index()])
                        .map(usize::to_string)
                        .collect();
                    // A long cycle keeps its ends, so the message stays one readable line.
                    if cycle.len() > 8 {
                        let hidden = cycle.len() - 6;
                        cycle.splice(3..cycle.len() - 3, [format!("({hidden} more)")]);
                    }
                    format!(
                        "{} is its own ancestor (nodes {}): node children must form trees",
                        node_label(&node),
                        cycle.join(" → ")
                    )
                }
                None => {
                    let parent_of = |p: Option<usize>| p.map_or("the scene".to_string(), |p| node_label(&out[p].0));
                    format!(
                        "{} is reached twice, from {} and from {}: a glTF node has one parent",
                        node_label(&node),
                        parent_of(out[first].1),
                        parent_of(parent)
                    )
                }
            };
            return Err(Error::mesh(path, message));
        }
        slot[node.index()] = Some(out.len());
        let here = Some(out.len());
        let children: Vec<_> = node.children().collect();
        stack.extend(children.into_iter().rev().map(|c| (c, here)));
        out.push((node, parent));
    }
    Ok(out)
}

/// How far from 1 a node rotation's length may be. Exporters write unit quaternions to about 1e-7;
/// a zero or scaled quaternion would make the crate's rotation matrix a shear or identity.
const MAX_QUATERNION_ERROR: f32 = 1e-3;

/// A node's own transform, finite and affine (1e39 in the file is infinite as an f32).
fn node_matrix(path: &Path, node: &gltf::Node) -> Result<Mat4> {
    let transform = node.transform();
    let finite = match &transform {
        gltf::scene::Transform::Matrix { matrix } => matrix.iter().flatten().all(|x| x.is_finite()),
        gltf::scene::Transform::Decomposed {
            translation,
            rotation,
            scale,
        } => translation.iter().chain(rotation).chain(scale).all(|x| x.is_finite()),
    };
    if !finite {
        return Err(Error::mesh(
            path,
            format!(
                "{}: its transform has a non-finite value (f32 reaches about 3.4e38)",
                node_label(node)
            ),
        ));
    }
    if let gltf::scene::Transform::Decomposed { rotation, .. } = &transform {
        let length = Vec4::from(*rotation).length();
        if (length - 1.0).abs() > MAX_QUATERNION_ERROR {
            return Err(Error::mesh(
                path,
                format!(
                    "{}: its rotation {rotation:?} has length {length}: expected a unit quaternion",
                    node_label(node)
                ),
            ));
        }
    }
    let m = Mat4::from_cols_array_2d(&transform.matrix());
    if m.row(3) != Vec4::W {
        return Err(Error::mesh(
            path,
            format!(
                "{}: its matrix's last row is {}, expected [0, 0, 0, 1]",
                node_label(node),
                m.row(3)
            ),
        ));
    }
    Ok(m)
}

/// Flatness below which a world transform counts as singular: the determinant relative to the
/// cube of the longest axis. f32 positions keep about 7 digits, so 1e-9 is flat to any mesh.
const MIN_FLATNESS: f64 = 1e-9;

/// A mesh node's world transform must be finite and keep three dimensions.
fn check_world(path: &Path, node: &gltf::Node, local: Mat4, world: Mat4) -> Result<()> {
    let whose = |m: Mat4| {
        let m = m.as_dmat4();
        let axes = [m.x_axis, m.y_axis, m.z_axis].map(|a| a.truncate().length());
        let longest = axes.into_iter().fold(0.0, f64::max);
        (glam::DMat3::from_mat4(m).determinant().abs() / longest.powi(3), longest)
    };
    let own = if whose(local).0 >= MIN_FLATNESS {
        "through its ancestors, "
    } else {
        ""
    };
    let (flatness, longest) = whose(world);
    if !world.is_finite() {
        return Err(Error::mesh(
            path,
            format!("{}: {own}its world transform overflows f32", node_label(node)),
        ));
    }
    if flatness.is_nan() || flatness < MIN_FLATNESS {
        let what = if longest == 0.0 {
            "scales to zero".to_string()
        } else {
            format!("is singular (flatness {flatness:.1e})")
        };
        return Err(Error::mesh(
            path,
            format!(
                "{}: {own}its world transform {what}: expected a transform that keeps three dimensions",
                node_label(node)
            ),
        ));
    }
    Ok(())
}

/// One glTF mesh as a `MeshData`, every accessor checked before the reader touches it.
fn load_gltf_mesh(
    path: &Path,
    mesh: &gltf::Mesh,
    buffers: &[gltf::buffer::Data],
    textures: &[Option<Arc<Texture>>],
) -> Result<MeshData> {
    let mesh_name = mesh_name(mesh);
    let several = mesh.primitives().len() > 1;
    let mut data = MeshData::new(Vec::new());
    for (k, prim) in mesh.primitives().enumerate() {
        if primitive_triangles(&prim).is_none() {
            continue;
        }
        let at = format!("{} primitive {k}", mesh_label(mesh));
        let Some(position) = prim.get(&gltf::Semantic::Positions) else {
            return Err(Error::mesh(path, format!("{at} has no POSITION")));
        };
        let vertices = position.count();
        check_accessor(path, &position, &format!("the POSITION of {at}"), &POSITION)?;
        let optional = [
            (gltf::Semantic::Normals, &NORMAL),
            (gltf::Semantic::TexCoords(0), &TEXCOORD),
            (gltf::Semantic::Colors(0), &COLOR),
        ];
        for (semantic, rule) in optional {
            let Some(a) = prim.get(&semantic) else { continue };
            let what = format!("the {} of {at}", semantic_name(&semantic));
            check_accessor(path, &a, &what, rule)?;
            if a.count() != vertices {
                return Err(Error::mesh(
                    path,
                    format!(
                        "{}, {what}, has {} elements, but POSITION has {vertices}",
                        accessor_label(&a),
                        a.count()
                    ),
                ));
            }
        }
        let index_count = match prim.indices() {
            Some(a) => {
                check_accessor(path, &a, &format!("the indices of {at}"), &INDICES)?;
                a.count()
            }
            None => vertices,
        };
        let mode = prim.mode();
        if mode == gltf::mesh::Mode::Triangles && index_count % 3 != 0 {
            return Err(Error::mesh(
                path,
                format!("{at} has {index_count} vertex indices: triangles need a multiple of 3"),
            ));
        }
        if index_count < 3 {
            return Err(Error::mesh(
                path,
                format!(
                    "{at} has {index_count} vertex indices: a {} needs at least 3",
                    mode_name(mode)
                ),
            ));
        }
        // The accessors are checked, so the reader finds every one the primitive has.
        let reader = prim.reader(|b| buffers.get(b.index()).map(|d| &d.0[..]));
        let missing = |what: &str| Error::mesh(path, format!("{at}: its {what} cannot be read"));
        let positions: Vec<Vec3> = reader
            .read_positions()
            .ok_or_else(|| missing("POSITION"))?
            .map(Vec3::from)
            .collect();
        let normals: Option<Vec<Vec3>> = reader.read_normals().map(|n| n.map(Vec3::from).collect());
        let uvs: Option<Vec<Vec2>> = reader
            .read_tex_coords(0)
            .map(|t| t.into_f32().map(Vec2::from).collect());
        let colors: Option<Vec<Vec3>> = reader
            .read_colors(0)
            .map(|c| c.into_rgb_f32().map(Vec3::from).collect());
        let finite = [
            ("POSITION", positions.iter().all(|p| p.is_finite())),
            ("NORMAL", normals.iter().flatten().all(|n| n.is_finite())),
            ("TEXCOORD_0", uvs.iter().flatten().all(|t| t.is_finite())),
            ("COLOR_0", colors.iter().flatten().all(|c| c.is_finite())),
        ];
        if let Some((what, _)) = finite.iter().find(|(_, ok)| !ok) {
            return Err(Error::mesh(path, format!("{at}: its {what} has non-finite values")));
        }
        let indices: Vec<u32> = match prim.indices() {
            Some(_) => reader
                .read_indices()
                .ok_or_else(|| missing("indices"))?
                .into_u32()
                .collect(),
            None => (0..vertices as u32).collect(),
        };
        if let Some(bad) = indices.iter().find(|&&i| i as usize >= vertices) {
            return Err(Error::mesh(
                path,
                format!("{at}: index {bad} is out of range ({vertices} vertices)"),
            ));
        }
        let material = prim.material();
        let pbr = material.pbr_metallic_roughness();
        let f = pbr.base_color_factor();
        let texture = pbr
            .base_color_texture()
            .and_then(|info| textures.get(info.texture().source().index()).cloned().flatten());
        let name = if several {
            let m = material.name().map(str::to_string).unwrap_or_else(|| k.to_string());
            format!("{mesh_name}/{m}")
        } else {
            mesh_name.clone()
        };
        data.parts.push(Part {
            name,
            base_color: Vec3::new(f[0], f[1], f[2]).min(Vec3::ONE),
            texture,
        });
        let part = (data.parts.len() - 1) as u32;
        let tris: Vec<[u32; 3]> = match mode {
            // Strip triangle i is (i, i+1, i+2), odd ones flipped to keep the winding.
            gltf::mesh::Mode::TriangleStrip => indices
                .windows(3)
                .enumerate()
                .map(|(i, w)| {
                    if i % 2 == 0 {
                        [w[0], w[1], w[2]]
                    } else {
                        [w[1], w[0], w[2]]
                    }
                })
                .collect(),
            gltf::mesh::Mode::TriangleFan => indices.windows(2).skip(1).map(|w| [indices[0], w[0], w[1]]).collect(),
            _ => indices.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect(),
        };
        let vertices = Vertices {
            positions: &positions,
            normals: normals.as_deref(),
            uvs: uvs.as_deref(),
            colors: colors.as_deref(),
        };
        data.append(part, vertices, tris);
    }
    data.orient_outward();
    Ok(data)
}

/// What an accessor the loader reads must be: its element shapes and component types, and
/// whether integer components must be normalized (UVs and colours in [0, 1]).
struct Rule {
    dimensions: &'static [Dimensions],
    components: &'static [DataType],
    normalized_integers: bool,
}

const POSITION: Rule = Rule {
    dimensions: &[Dimensions::Vec3],
    components: &[DataType::F32],
    normalized_integers: false,
};
const NORMAL: Rule = POSITION;
const TEXCOORD: Rule = Rule {
    dimensions: &[Dimensions::Vec2],
    components: &[DataType::F32, DataType::U8, DataType::U16],
    normalized_integers: true,
};
const COLOR: Rule = Rule {
    dimensions: &[Dimensions::Vec3, Dimensions::Vec4],
    components: &[DataType::F32, DataType::U8, DataType::U16],
    normalized_integers: true,
};
const INDICES: Rule = Rule {
    dimensions: &[Dimensions::Scalar],
    components: &[DataType::U8, DataType::U16, DataType::U32],
    normalized_integers: false,
};

/// Refuses an accessor the reader would misread or panic on (float indices hit an
/// `unreachable!` in the crate) or read past its view (the crate then silently returns nothing).
fn check_accessor(path: &Path, a: &gltf::Accessor, what: &str, rule: &Rule) -> Result<()> {
    let label = format!("{}, {what},", accessor_label(a));
    let fail = |message: String| Err(Error::mesh(path, format!("{label} {message}")));
    if a.sparse().is_some() {
        return fail("is sparse: sparse accessors are not supported".into());
    }
    let names = |d: &[Dimensions]| d.iter().map(|d| dimensions_name(*d)).collect::<Vec<_>>().join(" or ");
    if !rule.dimensions.contains(&a.dimensions()) {
        return fail(format!(
            "is {}: expected {}",
            dimensions_name(a.dimensions()),
            names(rule.dimensions)
        ));
    }
    if !rule.components.contains(&a.data_type()) {
        let list: Vec<String> = rule.components.iter().map(|c| component_name(*c)).collect();
        return fail(format!(
            "has {} components: expected {}",
            component_name(a.data_type()),
            list.join(", ")
        ));
    }
    if rule.normalized_integers && a.data_type() != DataType::F32 && !a.normalized() {
        return fail(format!(
            "has {} components that are not normalized: expected normalized",
            component_name(a.data_type())
        ));
    }
    if a.count() == 0 {
        return fail("has count 0: expected at least 1".into());
    }
    let Some(view) = a.view() else {
        return fail("has no bufferView".into());
    };
    let size = a.size();
    let stride = view.stride().unwrap_or(size);
    if stride < size {
        return fail(format!(
            "has {size}-byte elements, but buffer view {} strides {stride} bytes",
            view.index()
        ));
    }
    let end = (a.count() - 1)
        .checked_mul(stride)
        .and_then(|n| n.checked_add(a.offset()))
        .and_then(|n| n.checked_add(size));
    if end.is_none_or(|end| end > view.length()) {
        return fail(format!(
            "has {} elements of {size} bytes (stride {stride}) from byte {}, beyond the {} bytes of buffer view {}",
            a.count(),
            a.offset(),
            view.length(),
            view.index()
        ));
    }
    Ok(())
}

fn dimensions_name(d: Dimensions) -> &'static str {
    match d {
        Dimensions::Scalar => "SCALAR",
        Dimensions::Vec2 => "VEC2",
        Dimensions::Vec3 => "VEC3",
        Dimensions::Vec4 => "VEC4",
        Dimensions::Mat2 => "MAT2",
        Dimensions::Mat3 => "MAT3",
        Dimensions::Mat4 => "MAT4",
    }
}

fn component_name(c: DataType) -> String {
    match c {
        DataType::F32 => "float".to_string(),
        other => format!("{other:?}").to_lowercase(),
    }
}

fn semantic_name(s: &gltf::Semantic) -> String {
    match s {
        gltf::Semantic::Normals => "NORMAL".into(),
        gltf::Semantic::TexCoords(i) => format!("TEXCOORD_{i}"),
        gltf::Semantic::Colors(i) => format!("COLOR_{i}"),
        other => format!("{other:?}"),
    }
}

fn quoted_name(name: Option<&str>) -> String {
    name.map_or(String::new(), |n| format!(" (`{n}`)"))
}

fn accessor_label(a: &gltf::Accessor) -> String {
    format!("accessor {}{}", a.index(), quoted_name(a.name()))
}

fn node_label(n: &gltf::Node) -> String {
    format!("node {}{}", n.index(), quoted_name(n.name()))
}

fn mesh_label(m: &gltf::Mesh) -> String {
    format!("mesh {}{}", m.index(), quoted_name(m.name()))
}

fn mesh_name(m: &gltf::Mesh) -> String {
    m.name()
        .map(str::to_string)
        .unwrap_or_else(|| format!("mesh{}", m.index()))
}

fn texture_from_gltf(img: &gltf::image::Data) -> Option<Arc<Texture>> {
    use gltf::image::Format;
    let px = &img.pixels;
    let rgba: Vec<u8> = match img.format {
        Format::R8G8B8A8 => px.clone(),
        Format::R8G8B8 => px.chunks_exact(3).flat_map(|c| [c[0], c[1], c[2], 255]).collect(),
        Format::R8 => px.iter().flat_map(|&g| [g, g, g, 255]).collect(),
        Format::R8G8 => px.chunks_exact(2).flat_map(|c| [c[0], c[0], c[0], c[1]]).collect(),
        _ => return None,
    };
    (img.width > 0 && img.height > 0).then(|| {
        Arc::new(Texture {
            width: img.width,
            height: img.height,
            rgba,
        })
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bad_obj_lines_are_located() {
        let text = "v 0 0 0\nv 1 0 0\nv 0 1\nf 1 2 3\n";
        assert_eq!(scan_obj(text).map_err(|(l, _)| l), Err(3));
        let text = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n";
        let (line, what) = scan_obj(text).unwrap_err();
        assert_eq!(line, 4);
        assert!(what.contains("vertex 4"), "{what}");
        assert_eq!(
            scan_obj("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nf 1 2 3\nf 1 2 4 3\n"),
            Ok(3)
        );
    }
}
