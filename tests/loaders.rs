//! Hostile mesh files: each broken glTF, GLB or OBJ is refused with one line naming the file and
//! the accessor, node, buffer, image or line at fault, by the library and by the CLI; files that
//! are odd but valid (Latin-1 OBJ, 70,000 groups, repeated faces) load.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

use glam::Vec3;
use impasto::surface::geometry::Surface;
use impasto::surface::load::load_mesh_file;
use serde_json::{Value, json};

/// VEC3 float positions as little-endian bytes.
fn positions_bin(points: &[[f32; 3]]) -> Vec<u8> {
    points.iter().flatten().flat_map(|x| x.to_le_bytes()).collect()
}

/// A triangle's buffer: three VEC3 float positions (36 bytes), three u16 indices (6), 2 bytes pad.
fn triangle_bin() -> Vec<u8> {
    let mut bin = positions_bin(&[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]);
    bin.extend([0u16, 1, 2].iter().flat_map(|i| i.to_le_bytes()));
    bin.extend([0, 0]);
    bin
}

/// The smallest valid glTF: one node, one mesh, one triangle, its buffer in `triangle.bin`.
fn triangle_gltf() -> Value {
    json!({
        "asset": {"version": "2.0"},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0}],
        "meshes": [{"name": "tri", "primitives": [{"attributes": {"POSITION": 0}, "indices": 1}]}],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3",
             "min": [0.0, 0.0, 0.0], "max": [1.0, 1.0, 0.0]},
            {"bufferView": 1, "componentType": 5123, "count": 3, "type": "SCALAR"}
        ],
        "bufferViews": [
            {"buffer": 0, "byteOffset": 0, "byteLength": 36},
            {"buffer": 0, "byteOffset": 36, "byteLength": 6}
        ],
        "buffers": [{"uri": "triangle.bin", "byteLength": 44}]
    })
}

/// Writes `gltf` as `name` with `triangle.bin` beside it.
fn write_gltf(dir: &Path, name: &str, gltf: &Value) -> PathBuf {
    std::fs::write(dir.join("triangle.bin"), triangle_bin()).unwrap();
    let path = dir.join(name);
    std::fs::write(&path, serde_json::to_vec(gltf).unwrap()).unwrap();
    path
}

/// A GLB container: header, JSON chunk (space-padded), BIN chunk (zero-padded).
fn glb(gltf: &Value, bin: &[u8]) -> Vec<u8> {
    let mut json = serde_json::to_vec(gltf).unwrap();
    json.resize(json.len().next_multiple_of(4), b' ');
    let mut bin = bin.to_vec();
    bin.resize(bin.len().next_multiple_of(4), 0);
    let total = 12 + 8 + json.len() + 8 + bin.len();
    let mut out = Vec::new();
    out.extend(b"glTF");
    out.extend(2u32.to_le_bytes());
    out.extend((total as u32).to_le_bytes());
    out.extend((json.len() as u32).to_le_bytes());
    out.extend(b"JSON");
    out.extend(json);
    out.extend((bin.len() as u32).to_le_bytes());
    out.extend(b"BIN\0");
    out.extend(bin);
    out
}

/// The triangle as a GLB: its buffer has no URI and lives in the BIN chunk.
fn triangle_glb() -> Vec<u8> {
    let mut gltf = triangle_gltf();
    gltf["buffers"][0] = json!({"byteLength": 44});
    glb(&gltf, &triangle_bin())
}

fn base64(bytes: &[u8]) -> String {
    const ALPHABET: &[u8] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::new();
    for chunk in bytes.chunks(3) {
        let n = chunk
            .iter()
            .enumerate()
            .fold(0u32, |n, (i, &b)| n | (b as u32) << (16 - 8 * i));
        for k in 0..4 {
            out.push(match k <= chunk.len() {
                true => ALPHABET[(n >> (18 - 6 * k) & 63) as usize] as char,
                false => '=',
            });
        }
    }
    out
}

fn impasto() -> Command {
    Command::new(env!("CARGO_BIN_EXE_impasto"))
}

/// The library refuses `path` with a message naming it and containing every `expect`; the CLI
/// exits 1 with that one line and writes nothing.
fn refused(path: &Path, expect: &[&str]) {
    let name = path.file_name().unwrap().to_string_lossy().to_string();
    let message = match load_mesh_file(path) {
        Ok(items) => panic!("{name} should be refused, loaded {} objects", items.len()),
        Err(e) => e.to_string(),
    };
    assert!(message.contains(&name), "the message names the file: {message}");
    for e in expect {
        assert!(
            message.contains(e),
            "the message for {name} should mention `{e}`: {message}"
        );
    }
    let out_file = path.with_file_name(format!("{name}.png"));
    let out = impasto()
        .args(["render", "-q"])
        .arg(path)
        .arg("-o")
        .arg(&out_file)
        .args(["--width", "64", "--height", "80"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{name}: {err}");
    assert_eq!(err.lines().count(), 1, "{name}: one line: {err}");
    assert!(err.contains(&name) && err.contains(expect[0]), "{name}: {err}");
    assert!(!out_file.exists(), "{name}: no output file");
}

#[test]
fn valid_gltf_glb_and_data_uri_load() {
    let dir = common::scratch("loaders-valid");
    let mut embedded = triangle_gltf();
    embedded["buffers"][0]["uri"] = format!("data:application/octet-stream;base64,{}", base64(&triangle_bin())).into();
    let glb_path = dir.join("triangle.glb");
    std::fs::write(&glb_path, triangle_glb()).unwrap();
    for path in [
        write_gltf(&dir, "external.gltf", &triangle_gltf()),
        write_gltf(&dir, "embedded.gltf", &embedded),
        glb_path,
    ] {
        let items = load_mesh_file(&path).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(items.len(), 1);
        let s = Surface::assemble(items);
        assert_eq!(s.triangles.len(), 1, "{}", path.display());
        assert_eq!(s.bounds(), (Vec3::ZERO, Vec3::new(1.0, 1.0, 0.0)));
    }
}

#[test]
fn gltf_node_cycles_and_shared_children_are_refused() {
    let dir = common::scratch("loaders-cycles");
    let mut own_child = triangle_gltf();
    own_child["nodes"] = json!([{"mesh": 0, "children": [0]}]);
    refused(
        &write_gltf(&dir, "own_child.gltf", &own_child),
        &["node 0", "own ancestor", "0 → 0"],
    );
    let mut two_cycle = triangle_gltf();
    two_cycle["nodes"] = json!([{"mesh": 0, "children": [1]}, {"name": "back", "children": [0]}]);
    refused(
        &write_gltf(&dir, "two_cycle.gltf", &two_cycle),
        &["node 0", "own ancestor", "0 → 1 → 0"],
    );
    let mut deep = triangle_gltf();
    let mut nodes: Vec<Value> = (0..50).map(|i| json!({"children": [i + 1]})).collect();
    nodes.push(json!({"mesh": 0, "children": [7]}));
    deep["nodes"] = nodes.into();
    refused(
        &write_gltf(&dir, "deep_cycle.gltf", &deep),
        &["node 7", "own ancestor", "7 → 8 → 9 → (39 more) → 49 → 50 → 7"],
    );
    let mut shared = triangle_gltf();
    shared["scenes"] = json!([{"nodes": [0, 1]}]);
    shared["nodes"] = json!([{"children": [2]}, {"children": [2]}, {"mesh": 0}]);
    refused(
        &write_gltf(&dir, "shared_child.gltf", &shared),
        &["node 2", "reached twice", "node 0", "node 1"],
    );
}

#[test]
fn gltf_accessors_of_the_wrong_kind_are_refused() {
    let dir = common::scratch("loaders-accessor-kinds");
    let mut float_indices = triangle_gltf();
    float_indices["accessors"][1]["componentType"] = 5126.into();
    float_indices["bufferViews"][1]["byteLength"] = 12.into();
    float_indices["buffers"][0]["byteLength"] = 48.into();
    let path = write_gltf(&dir, "float_indices.gltf", &float_indices);
    std::fs::write(dir.join("triangle.bin"), [triangle_bin(), vec![0; 4]].concat()).unwrap();
    refused(
        &path,
        &["accessor 1", "indices", "float components", "expected u8, u16, u32"],
    );

    let mut position_2d = triangle_gltf();
    position_2d["accessors"][0]["type"] = "VEC2".into();
    refused(
        &write_gltf(&dir, "position_2d.gltf", &position_2d),
        &["accessor 0", "POSITION", "VEC2: expected VEC3"],
    );

    let mut int_positions = triangle_gltf();
    int_positions["accessors"][0]["componentType"] = 5121.into();
    refused(
        &write_gltf(&dir, "u8_positions.gltf", &int_positions),
        &["accessor 0", "u8 components"],
    );

    // TEXCOORD_0 as unnormalized bytes: the reader would read them as [0, 1] anyway.
    let mut raw_uvs = triangle_gltf();
    raw_uvs["meshes"][0]["primitives"][0]["attributes"]["TEXCOORD_0"] = 2.into();
    raw_uvs["accessors"]
        .as_array_mut()
        .unwrap()
        .push(json!({"bufferView": 0, "componentType": 5121, "count": 3, "type": "VEC2"}));
    refused(
        &write_gltf(&dir, "raw_uvs.gltf", &raw_uvs),
        &["accessor 2", "TEXCOORD_0", "not normalized"],
    );

    let mut sparse = triangle_gltf();
    sparse["accessors"][0]["sparse"] = json!({
        "count": 1,
        "indices": {"bufferView": 1, "componentType": 5123},
        "values": {"bufferView": 0}
    });
    refused(&write_gltf(&dir, "sparse.gltf", &sparse), &["accessor 0", "sparse"]);
}

#[test]
fn gltf_accessors_and_views_beyond_their_buffers_are_refused() {
    let dir = common::scratch("loaders-accessor-bounds");
    // 300 indices in a 6-byte view: the gltf crate reads none of them (and the vertices would be
    // drawn unindexed) unless the loader checks the count against the view.
    let mut long_indices = triangle_gltf();
    long_indices["accessors"][1]["count"] = 300.into();
    refused(
        &write_gltf(&dir, "long_indices.gltf", &long_indices),
        &["accessor 1", "300 elements", "buffer view 1"],
    );

    let mut long_positions = triangle_gltf();
    long_positions["accessors"][0]["byteOffset"] = 4.into();
    refused(
        &write_gltf(&dir, "offset_positions.gltf", &long_positions),
        &["accessor 0", "buffer view 0"],
    );

    let mut long_view = triangle_gltf();
    long_view["bufferViews"][1]["byteLength"] = 600.into();
    refused(
        &write_gltf(&dir, "long_view.gltf", &long_view),
        &["buffer view 1", "buffer 0 (44 bytes)"],
    );

    let mut short_buffer = triangle_gltf();
    short_buffer["buffers"][0]["byteLength"] = 4400.into();
    short_buffer["bufferViews"][1]["byteLength"] = 4000.into();
    refused(
        &write_gltf(&dir, "short_buffer.gltf", &short_buffer),
        &["buffer 0", "44 bytes", "byteLength says 4400"],
    );
}

#[test]
fn gltf_versions_other_than_2_are_refused() {
    let dir = common::scratch("loaders-versions");
    let mut old = triangle_gltf();
    old["asset"]["version"] = "1.0".into();
    refused(
        &write_gltf(&dir, "version_1.gltf", &old),
        &["asset.version is `1.0`", "expected glTF 2.0"],
    );
    let mut newer = triangle_gltf();
    newer["asset"]["minVersion"] = "2.1".into();
    refused(
        &write_gltf(&dir, "min_version.gltf", &newer),
        &["asset.minVersion is `2.1`", "expected glTF 2.0"],
    );
    let mut glb_v1 = triangle_glb();
    glb_v1[4] = 1;
    let path = dir.join("container_1.glb");
    std::fs::write(&path, glb_v1).unwrap();
    refused(&path, &["GLB container version 1", "expected glTF 2.0"]);
}

#[test]
fn missing_files_and_truncated_glb_are_named() {
    let dir = common::scratch("loaders-missing");
    let mut no_bin = triangle_gltf();
    no_bin["buffers"][0]["uri"] = "missing%20data.bin".into();
    let missing = dir.join("missing data.bin");
    refused(
        &write_gltf(&dir, "missing_bin.gltf", &no_bin),
        &["buffer 0", &missing.display().to_string(), "No such file"],
    );
    let mut no_image = triangle_gltf();
    no_image["images"] = json!([{"uri": "skin.png"}]);
    refused(
        &write_gltf(&dir, "missing_image.gltf", &no_image),
        &["image 0", &dir.join("skin.png").display().to_string(), "No such file"],
    );
    let mut device = triangle_gltf();
    device["buffers"][0]["uri"] = "/dev/zero".into();
    refused(
        &write_gltf(&dir, "device_bin.gltf", &device),
        &["buffer 0", "/dev/zero", "is a device, not a file"],
    );

    let whole = triangle_glb();
    let path = dir.join("truncated.glb");
    std::fs::write(&path, &whole[..whole.len() - 10]).unwrap();
    let expect = format!(
        "truncated GLB: the header says {} bytes, the file has {}",
        whole.len(),
        whole.len() - 10
    );
    refused(&path, &[&expect]);
    let path = dir.join("header_only.glb");
    std::fs::write(&path, &whole[..8]).unwrap();
    refused(&path, &["truncated GLB: 8 bytes"]);
    // A BIN chunk that claims more than the file holds, in a header that is honest about the total.
    let mut chunk = whole.clone();
    let json_len = u32::from_le_bytes(chunk[12..16].try_into().unwrap()) as usize;
    chunk[20 + json_len..24 + json_len].copy_from_slice(&1000u32.to_le_bytes());
    let path = dir.join("long_chunk.glb");
    std::fs::write(&path, chunk).unwrap();
    refused(&path, &["truncated GLB", "says 1000 bytes"]);
}

#[test]
fn gltf_transforms_that_overflow_or_flatten_are_refused() {
    let dir = common::scratch("loaders-transforms");
    let cases = [
        (
            "huge_matrix.gltf",
            json!({"mesh": 0, "matrix": [1e39, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]}),
            "non-finite",
        ),
        (
            "zero_scale.gltf",
            json!({"mesh": 0, "scale": [0, 0, 0]}),
            "scales to zero",
        ),
        ("flat_scale.gltf", json!({"mesh": 0, "scale": [1, 1, 0]}), "singular"),
        (
            "skew.gltf",
            json!({"mesh": 0, "matrix": [1, 0, 0, 0, 1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 1]}),
            "singular",
        ),
        (
            "zero_rotation.gltf",
            json!({"mesh": 0, "rotation": [0, 0, 0, 0]}),
            "unit quaternion",
        ),
        (
            "projective.gltf",
            json!({"mesh": 0, "matrix": [1, 0, 0, 1, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]}),
            "last row",
        ),
        (
            "huge_translation.gltf",
            json!({"mesh": 0, "translation": [3e38, 0, 0], "scale": [3e38, 3e38, 3e38]}),
            "beyond the f32 range",
        ),
    ];
    for (name, node, expect) in cases {
        let mut gltf = triangle_gltf();
        gltf["nodes"] = json!([node]);
        refused(&write_gltf(&dir, name, &gltf), &["node 0", expect]);
    }
    // A parent scaled to zero: the mesh node's own transform is fine, its world one is not.
    let mut parent = triangle_gltf();
    parent["nodes"] = json!([{"name": "root", "scale": [0, 0, 0], "children": [1]}, {"mesh": 0}]);
    refused(
        &write_gltf(&dir, "zero_parent.gltf", &parent),
        &["node 1", "through its ancestors", "scales to zero"],
    );
}

/// An OBJ with Latin-1 bytes (é = 0xE9) in a comment, a group name, a material name and its
/// material library.
#[test]
fn latin1_obj_and_mtl_load() {
    let dir = common::scratch("loaders-latin1");
    let mtl = b"# mat\xe9riaux\nnewmtl rouge_\xe9t\xe9\nKd 1 0 0\n".to_vec();
    std::fs::write(dir.join("lib.mtl"), mtl).unwrap();
    let obj =
        b"# caf\xe9\nmtllib lib.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\ng t\xeate\nusemtl rouge_\xe9t\xe9\nf 1 2 3\n".to_vec();
    let path = dir.join("latin1.obj");
    std::fs::write(&path, obj).unwrap();
    let s = Surface::assemble(load_mesh_file(&path).unwrap_or_else(|e| panic!("{e}")));
    assert_eq!(s.triangles.len(), 1);
    assert_eq!(s.parts[0].name, "t\u{FFFD}te");
    assert_eq!(s.parts[0].base_color, Vec3::X, "the Latin-1 material library was read");
}

#[test]
fn obj_parse_errors_name_their_line() {
    let dir = common::scratch("loaders-obj-lines");
    let head = "# three vertices\nv 0 0 0\nv 1 0 0\nv 0 1 0\n";
    let cases = [
        ("two_numbers.obj", "v 0 1\n", "line 5", "three numbers"),
        ("one_uv.obj", "vt 0.5\n", "line 5", "`vt u v`"),
        ("bad_normal.obj", "vn 0 x 1\n", "line 5", "`vn x y z`"),
        ("w_zero.obj", "v 1 1 1 0\n", "line 5", "w = 0"),
        ("five_numbers.obj", "v 1 1 1 1 1\n", "line 5", "found 5 numbers"),
        ("empty_face.obj", "f\n", "line 5", "at least 3 vertices"),
        ("one_vertex_face.obj", "f 1\n", "line 5", "at least 3 vertices, found 1"),
        (
            "two_vertex_face.obj",
            "f 1 2\n",
            "line 5",
            "at least 3 vertices, found 2",
        ),
        ("face_zero.obj", "f 0 1 2\n", "line 5", "vertex 0"),
        ("face_far.obj", "f 1 2 4\n", "line 5", "vertex 4"),
        ("face_text.obj", "f 1 2 x\n", "line 5", "`x`"),
        ("face_slashes.obj", "f 1/1/1/1 2 3\n", "line 5", "`1/1/1/1`"),
        ("usemtl.obj", "usemtl\n", "line 5", "material name"),
        ("nan.obj", "v nan 0 0\nf 1 2 4\n", "line 5", "finite"),
        ("overflow.obj", "v 1e39 0 0\nf 1 2 4\n", "line 5", "finite"),
        ("tiny_w.obj", "v 1 1 1 1e-39\nf 1 2 4\n", "line 5", "finite"),
        ("before_vertices.obj", "g late\nf 1 2 -9\n", "line 6", "vertex -9"),
    ];
    for (name, tail, line, what) in cases {
        let path = dir.join(name);
        std::fs::write(&path, format!("{head}{tail}f 1 2 3\n")).unwrap();
        refused(&path, &[line, what]);
    }
    // A broken material library is named with its own line.
    std::fs::write(dir.join("broken.mtl"), "newmtl a\nKd 1 0 0\nKd 1 x\n").unwrap();
    let path = dir.join("broken_mtl.obj");
    std::fs::write(&path, format!("mtllib broken.mtl\n{head}usemtl a\nf 1 2 3\n")).unwrap();
    let e = load_mesh_file(&path).unwrap_err().to_string();
    assert!(
        e.contains("broken_mtl.obj: material library") && e.contains("broken.mtl: line 3"),
        "{e}"
    );
    // A library that is a device would be read forever.
    let device = dir.join("device_mtl.obj");
    std::fs::write(&device, format!("mtllib /dev/zero\n{head}f 1 2 3\n")).unwrap();
    refused(&device, &["material library /dev/zero", "is a device, not a file"]);
    // `Kd` with two numbers makes tobj panic unless it is caught first.
    std::fs::write(dir.join("broken.mtl"), "newmtl a\nKd 1 0\n").unwrap();
    let e = load_mesh_file(&path).unwrap_err().to_string();
    assert!(e.contains("broken.mtl: line 2: expected `Kd r g b`"), "{e}");
}

/// `l` lines and `p` points are not triangles: triangulated, a line would put two indices into the
/// triangle list and shift every triangle after it.
#[test]
fn obj_lines_and_points_are_skipped() {
    let dir = common::scratch("loaders-obj-lines-points");
    let path = dir.join("lines.obj");
    std::fs::write(
        &path,
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nf 1 2 3\nl 1 4\nl 2 4 3\np 4\nf 2 4 3\n",
    )
    .unwrap();
    let s = Surface::assemble(load_mesh_file(&path).unwrap());
    assert_eq!(s.triangles.len(), 2);
    let corners: Vec<[Vec3; 3]> = (0..2).map(|t| s.corners(t)).collect();
    assert_eq!(corners[0], [Vec3::ZERO, Vec3::X, Vec3::Y]);
    assert_eq!(corners[1], [Vec3::X, Vec3::new(1.0, 1.0, 0.0), Vec3::Y]);
}

#[test]
fn obj_with_70000_groups_loads_every_part() {
    let dir = common::scratch("loaders-groups");
    let groups = 70_000;
    let mut obj = String::new();
    for g in 0..groups {
        let x = g as f32;
        obj += &format!("g part{g}\nv {x} 0 0\nv {x} 1 0\nv {x} 0 1\nf -3 -2 -1\n");
    }
    let path = dir.join("groups.obj");
    std::fs::write(&path, obj).unwrap();
    let start = Instant::now();
    let s = Surface::assemble(load_mesh_file(&path).unwrap());
    eprintln!(
        "70,000-group OBJ loaded and assembled in {:.2} s",
        start.elapsed().as_secs_f32()
    );
    assert_eq!(s.parts.len(), groups);
    assert_eq!(s.triangles.len(), groups);
    let mut ids = s.triangle_part.clone();
    ids.sort_unstable();
    ids.dedup();
    assert_eq!(ids.len(), groups, "every group has its own part id");
    let last = s.triangle_part[groups - 1] as usize;
    assert_eq!(s.parts[last].name, "part69999");
    assert_eq!(s.corners(groups - 1)[0], Vec3::new(69_999.0, 0.0, 0.0));
}

/// A tetrahedron whose every face is repeated 100 times in each winding: 800 triangles, 4 kept.
#[test]
fn coincident_duplicate_triangles_count_once() {
    let dir = common::scratch("loaders-duplicates");
    let mut obj = String::from("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\n");
    for _ in 0..100 {
        obj += "f 1 3 2\nf 1 2 3\nf 1 2 4\nf 1 4 2\nf 1 4 3\nf 1 3 4\nf 2 3 4\nf 2 4 3\n";
    }
    let path = dir.join("repeated.obj");
    std::fs::write(&path, obj).unwrap();
    let s = Surface::assemble(load_mesh_file(&path).unwrap());
    assert_eq!(s.triangles.len(), 4);
    assert_eq!(s.triangle_part.len(), 4);
    assert_eq!(s.duplicate_triangles, 796);
    // The first copy of each face is kept: the tetrahedron's outward winding.
    assert!(s.face_normal(0).z < -0.99);
    let out_file = dir.join("repeated.png");
    let out = impasto()
        .arg("render")
        .arg(&path)
        .arg("-o")
        .arg(&out_file)
        .args(["--width", "64", "--height", "80"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(
        err.contains("4 triangles (796 duplicate dropped)"),
        "the summary says so: {err}"
    );
}

#[test]
fn unknown_extensions_list_the_supported_formats() {
    let dir = common::scratch("loaders-extensions");
    for name in ["mesh.stl", "mesh"] {
        let path = dir.join(name);
        std::fs::write(&path, "solid x\nendsolid x\n").unwrap();
        let e = load_mesh_file(&path).unwrap_err().to_string();
        assert!(e.contains(name) && e.contains(".obj, .gltf and .glb"), "{e}");
    }
    let e = load_mesh_file(&dir.join("mesh")).unwrap_err().to_string();
    assert!(e.contains("without an extension"), "{e}");
}

/// Every mesh in `../shared/meshes` still loads through the checks.
#[test]
fn every_shared_mesh_loads() {
    let Some(dir) = common::shared_dir() else { return };
    let meshes = [
        "snowden.obj",
        "spot.obj",
        "suzanne.obj",
        "LeePerrySmith.glb",
        "flight_helmet/FlightHelmet.gltf",
        "suzanne_gltf/Suzanne.gltf",
    ];
    for name in meshes {
        let path = dir.join("meshes").join(name);
        let start = Instant::now();
        let s = Surface::assemble(load_mesh_file(&path).unwrap_or_else(|e| panic!("{e}")));
        eprintln!(
            "{name}: {} triangles, {} duplicates, {:.3} s",
            s.triangles.len(),
            s.duplicate_triangles,
            start.elapsed().as_secs_f32()
        );
        assert!(!s.triangles.is_empty(), "{name}");
    }
}

#[test]
fn gltf_image_without_source_and_node_with_matrix_and_trs_are_refused() {
    let dir = common::scratch("loaders-image-no-source");
    let mut gltf = triangle_gltf();
    gltf["images"] = json!([{}]);
    gltf["textures"] = json!([{"source": 0}]);
    gltf["materials"] = json!([{"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}}]);
    gltf["meshes"][0]["primitives"][0]["material"] = json!(0);
    refused(
        &write_gltf(&dir, "no_source.gltf", &gltf),
        &["image 0", "neither `uri` nor `bufferView`"],
    );
    // The spec forbids a matrix beside TRS; the crate would silently use the matrix.
    let mut gltf = triangle_gltf();
    gltf["nodes"][0]["matrix"] = json!([1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]);
    gltf["nodes"][0]["scale"] = json!([2, 2, 2]);
    refused(
        &write_gltf(&dir, "both.gltf", &gltf),
        &["node 0", "`matrix` and `scale`"],
    );
}

/// 201 nodes of a mesh of 100 primitives of 1000 triangles: 20.1M triangles, refused from the
/// accessor counts before any is read.
#[test]
fn gltf_triangle_budget_is_counted_before_reading() {
    let dir = common::scratch("loaders-gltf-budget");
    let mut bin = positions_bin(&[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]);
    bin.extend((0..3000u16).flat_map(|i| (i % 3).to_le_bytes()));
    let mut gltf = triangle_gltf();
    gltf["buffers"][0] = json!({"uri": "big.bin", "byteLength": bin.len()});
    gltf["bufferViews"][1]["byteLength"] = json!(6000);
    gltf["accessors"][1]["count"] = json!(3000);
    let primitive = gltf["meshes"][0]["primitives"][0].clone();
    gltf["meshes"][0]["primitives"] = json!(vec![primitive; 100]);
    gltf["nodes"] = json!(vec![json!({"mesh": 0}); 201]);
    gltf["scenes"][0]["nodes"] = json!((0..201).collect::<Vec<_>>());
    std::fs::write(dir.join("big.bin"), &bin).unwrap();
    let path = dir.join("budget.gltf");
    std::fs::write(&path, serde_json::to_vec(&gltf).unwrap()).unwrap();
    refused(&path, &["20100000 triangles", "limit is 20000000"]);
}

/// One polygon of 20,000,004 vertices makes 20,000,002 triangles (k - 2), just over the limit.
#[test]
fn obj_triangle_budget_is_counted_before_parsing() {
    let dir = common::scratch("loaders-obj-budget");
    let path = dir.join("budget.obj");
    let mut text = String::from("v 0 0 0\nv 1 0 0\nv 0 1 0\nf");
    text.push_str(&" 1 2 3".repeat(6_666_668));
    text.push('\n');
    std::fs::write(&path, text).unwrap();
    refused(&path, &["20000002 triangles", "limit is 20000000"]);
}

#[test]
fn non_finite_or_negative_colours_are_refused_and_bright_ones_clamped() {
    let dir = common::scratch("loaders-colours");
    let obj = "mtllib c.mtl\nusemtl a\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n";
    let path = dir.join("colour.obj");
    std::fs::write(&path, obj).unwrap();
    for (kd, found) in [("nan 0 0", "`nan`"), ("1e39 0.5 0", "beyond f32"), ("0.5 -4 2", "`-4`")] {
        std::fs::write(dir.join("c.mtl"), format!("newmtl a\nKd {kd}\n")).unwrap();
        refused(&path, &["c.mtl: line 2", "material `a`", "0..1 per channel", found]);
    }
    std::fs::write(dir.join("c.mtl"), "newmtl a\nKd 2 0.5 0\n").unwrap();
    let s = Surface::assemble(load_mesh_file(&path).unwrap());
    assert_eq!(s.parts[0].base_color, Vec3::new(1.0, 0.5, 0.0));

    let mut gltf = triangle_gltf();
    gltf["materials"] = json!([{"name": "hot", "pbrMetallicRoughness": {"baseColorFactor": [1e39, 2, -1, 1]}}]);
    gltf["meshes"][0]["primitives"][0]["material"] = json!(0);
    refused(
        &write_gltf(&dir, "inf.gltf", &gltf),
        &["material 0 (`hot`)", "baseColorFactor"],
    );
    gltf["materials"][0]["pbrMetallicRoughness"]["baseColorFactor"] = json!([2, 0.5, 0, 1]);
    let s = Surface::assemble(load_mesh_file(&write_gltf(&dir, "bright.gltf", &gltf)).unwrap());
    assert_eq!(s.parts[0].base_color, Vec3::new(1.0, 0.5, 0.0));
}

#[test]
fn obj_with_a_byte_order_mark_keeps_its_first_line() {
    let dir = common::scratch("loaders-bom");
    let path = dir.join("bom.obj");
    std::fs::write(&path, "\u{FEFF}v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n").unwrap();
    let s = Surface::assemble(load_mesh_file(&path).unwrap());
    assert_eq!(s.triangles.len(), 1);
}

/// Four vertices in a square: as a strip (0 1 2, 2 1 3) and as a fan (0 1 2, 0 2 3) both make
/// two triangles covering it; points alone are refused naming their mode.
#[test]
fn gltf_strips_and_fans_become_triangles() {
    let dir = common::scratch("loaders-strip-fan");
    let bin = positions_bin(&[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 1.0, 0.0]]);
    let mut gltf = triangle_gltf();
    gltf["buffers"][0] =
        json!({"uri": format!("data:application/octet-stream;base64,{}", base64(&bin)), "byteLength": 48});
    gltf["bufferViews"] = json!([{"buffer": 0, "byteOffset": 0, "byteLength": 48}]);
    gltf["accessors"] = json!([{"bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3",
        "min": [0.0, 0.0, 0.0], "max": [1.0, 1.0, 0.0]}]);
    gltf["meshes"][0]["primitives"] = json!([{"attributes": {"POSITION": 0}, "mode": 5}]);
    let path = dir.join("strip.gltf");
    std::fs::write(&path, serde_json::to_vec(&gltf).unwrap()).unwrap();
    let s = Surface::assemble(load_mesh_file(&path).unwrap());
    assert_eq!(s.triangles.len(), 2);
    let area: f32 = (0..2)
        .map(|t| s.corners(t))
        .map(|[a, b, c]| (b - a).cross(c - a).length() / 2.0)
        .sum();
    assert!((area - 1.0).abs() < 1e-6, "the strip covers the square: {area}");
    // A fan of the square's corners in order round it.
    let fan = positions_bin(&[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0]]);
    gltf["buffers"][0]["uri"] = json!(format!("data:application/octet-stream;base64,{}", base64(&fan)));
    gltf["meshes"][0]["primitives"][0]["mode"] = json!(6);
    std::fs::write(&path, serde_json::to_vec(&gltf).unwrap()).unwrap();
    let s = Surface::assemble(load_mesh_file(&path).unwrap());
    let area: f32 = (0..s.triangles.len())
        .map(|t| s.corners(t))
        .map(|[a, b, c]| (b - a).cross(c - a).length() / 2.0)
        .sum();
    assert_eq!(s.triangles.len(), 2);
    assert!((area - 1.0).abs() < 1e-6, "the fan covers the square: {area}");
    gltf["meshes"][0]["primitives"][0]["mode"] = json!(0);
    let points = dir.join("points.gltf");
    std::fs::write(&points, serde_json::to_vec(&gltf).unwrap()).unwrap();
    refused(&points, &["only POINTS primitives"]);
}

/// An OBJ whose material has `map_Kd` is painted from its texture: the texture (left half red,
/// right half blue) is read relative to the material library's own folder, and each stroke
/// particle takes the texture's colour under its UV. A texture named but missing is refused
/// naming the material and the file.
#[test]
fn obj_map_kd_textures_colour_the_strokes() {
    use impasto::scene::{Overrides, Scene};
    let dir = common::scratch("obj-map-kd");
    std::fs::create_dir_all(dir.join("materials/maps")).unwrap();
    let texture = image::RgbImage::from_fn(8, 8, |x, _| {
        if x < 4 {
            image::Rgb([200, 30, 20])
        } else {
            image::Rgb([20, 40, 200])
        }
    });
    texture.save(dir.join("materials/maps/paint.png")).unwrap();
    let quad = "mtllib materials/quad.mtl\nv -1 -1 0\nv 1 -1 0\nv 1 1 0\nv -1 1 0\n\
                vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nusemtl painted\nf 1/1 2/2 3/3\nf 1/1 3/3 4/4\n";
    std::fs::write(dir.join("quad.obj"), quad).unwrap();
    std::fs::write(
        dir.join("materials/quad.mtl"),
        "newmtl painted\nmap_Kd maps/paint.png\n",
    )
    .unwrap();
    let scene = Scene::for_mesh(&dir.join("quad.obj"), &Overrides::default()).unwrap();
    let model = impasto::prepare(&scene, &|_| {}).unwrap();
    assert!(model.geometry().surface.parts[0].texture.is_some());
    let layer = &model.paint().layers[0];
    let (mut red, mut blue) = (0, 0);
    for (p, c) in layer.particles.iter().zip(&layer.albedo) {
        if p.position.x < -0.01 {
            assert!(c.x > 5.0 * c.z, "left of the quad at {}: {c}", p.position);
            red += 1;
        } else if p.position.x > 0.01 {
            assert!(c.z > 5.0 * c.x, "right of the quad at {}: {c}", p.position);
            blue += 1;
        }
    }
    assert!(red > 100 && blue > 100, "{red} red and {blue} blue particles");
    assert!(layer.spec.mix.is_none(), "a textured model is not painted in flesh");

    std::fs::write(dir.join("materials/quad.mtl"), "newmtl painted\nmap_Kd maps/gone.png\n").unwrap();
    let e = load_mesh_file(&dir.join("quad.obj")).unwrap_err().to_string();
    assert!(
        e.contains("material `painted`") && e.contains("gone.png") && e.contains("quad.obj"),
        "{e}"
    );
}
