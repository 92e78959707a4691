//! OBJ meshes through tobj, with the file's lines checked first so errors name a line.

use std::cell::RefCell;
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use glam::{Vec2, Vec3};

use super::{CLAY, check_triangle_budget, stem, strip_bom};
use crate::error::{Error, Result};
use crate::surface::geometry::{MeshData, Part, Texture, Vertices};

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
        match &loaded {
            Ok((materials, _)) => {
                let folder = file.parent().unwrap_or(Path::new(".")).to_path_buf();
                libraries.borrow_mut().push((folder, materials.len()));
            }
            Err(tobj::LoadError::OpenFileFailed) => crate::input::note_warning(format!(
                "{}: its material library {} (mtllib) is missing, so its parts are clay-coloured",
                path.display(),
                file.display()
            )),
            Err(_) => {}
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
            crate::input::note_absent(file);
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
