//! `impasto bake`: the surface painting composited in texture space and written as glTF 2.0. The
//! glTF loads back in our own loader with its textures at the size asked and renders; every UV
//! chart (found from the mesh's UV connectivity) gets paint; a stroke crossing a UV seam paints
//! both sides; bad input is one error line and leaves no file.

mod common;

use std::collections::HashMap;
use std::path::Path;
use std::process::{Command, Output};

use glam::{Mat4, Vec2, Vec3};
use impasto::paint::brush::Brush;
use impasto::paint::stroke::{MAX_POINTS, Path as StrokePath};
use impasto::surface::geometry::{MeshData, Part, Surface, Vertices};
use impasto::surface::load::load_gltf;
use impasto::uvmaps::texels::{self, TexelStroke, TexelSurface};

/// A cube of side 1 as OBJ, each face its own UV chart in a 3 × 2 atlas (a gap between the
/// squares), so every edge of the cube is a UV seam.
fn cube_obj(path: &Path) {
    let mut obj = String::new();
    let faces: [(Vec3, Vec3, Vec3); 6] = [
        (Vec3::X, Vec3::NEG_Z, Vec3::Y),
        (Vec3::NEG_X, Vec3::Z, Vec3::Y),
        (Vec3::Y, Vec3::X, Vec3::NEG_Z),
        (Vec3::NEG_Y, Vec3::X, Vec3::Z),
        (Vec3::Z, Vec3::X, Vec3::Y),
        (Vec3::NEG_Z, Vec3::NEG_X, Vec3::Y),
    ];
    for (f, (n, right, up)) in faces.iter().enumerate() {
        let centre = *n * 0.5;
        let (cu, cv) = ((f % 3) as f32 / 3.0, (f / 3) as f32 / 2.0);
        for (a, b) in [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)] {
            let p = centre + *right * (0.5 * a) + *up * (0.5 * b);
            obj += &format!("v {} {} {}\n", p.x, p.y, p.z);
            // 0.02 of a margin round each square; v runs down the image, so "up" is −v.
            let u = cu + 0.02 + (0.5 + 0.5 * a) * (1.0 / 3.0 - 0.04);
            let v = cv + 0.02 + (0.5 - 0.5 * b) * (0.5 - 0.04);
            // OBJ's v runs up: the loader flips it to glTF's.
            obj += &format!("vt {u} {}\n", 1.0 - v);
        }
        let k = 4 * f + 1;
        obj += &format!("f {}/{} {}/{} {}/{}\n", k, k, k + 1, k + 1, k + 2, k + 2);
        obj += &format!("f {}/{} {}/{} {}/{}\n", k, k, k + 2, k + 2, k + 3, k + 3);
    }
    std::fs::write(path, obj).unwrap();
}

/// The files a bake of `cube.obj` writes.
const CUBE_FILES: [&str; 5] = [
    "cube.bin",
    "cube.color.png",
    "cube.gltf",
    "cube.height.png",
    "cube.normal.png",
];

fn impasto(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_impasto")).args(args).output().unwrap()
}

fn bake(input: &Path, out: &Path, extra: &[&str]) -> Output {
    let mut args = vec!["bake", input.to_str().unwrap(), "-o", out.to_str().unwrap(), "-q"];
    args.extend_from_slice(extra);
    impasto(&args)
}

fn ok(out: &Output) {
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
}

/// The 16-bit height map of a bake, 0..65535 per texel.
fn heights(path: &Path) -> (u32, Vec<u16>) {
    let img = image::open(path).unwrap();
    assert_eq!(img.color(), image::ColorType::L16, "{}", path.display());
    let img = img.to_luma16();
    (img.width(), img.into_raw())
}

/// Charts of a surface: triangles joined across edges whose two ends share position and UV
/// (vertices split only for their normals stay joined), by union-find.
fn charts(s: &Surface) -> Vec<usize> {
    let mut weld: HashMap<[u32; 5], usize> = HashMap::new();
    let ids: Vec<usize> = s
        .positions
        .iter()
        .zip(&s.uvs)
        .map(|(p, uv)| {
            let key = [p.x, p.y, p.z, uv.x, uv.y].map(f32::to_bits);
            let next = weld.len();
            *weld.entry(key).or_insert(next)
        })
        .collect();
    let mut parent: Vec<usize> = (0..s.triangles.len()).collect();
    fn root(parent: &mut [usize], mut i: usize) -> usize {
        while parent[i] != i {
            parent[i] = parent[parent[i]];
            i = parent[i];
        }
        i
    }
    let mut edge_owner: HashMap<(usize, usize), usize> = HashMap::new();
    for (t, tri) in s.triangles.iter().enumerate() {
        for k in 0..3 {
            let (a, b) = (ids[tri[k] as usize], ids[tri[(k + 1) % 3] as usize]);
            let key = (a.min(b), a.max(b));
            match edge_owner.get(&key) {
                Some(&other) => {
                    let (ra, rb) = (root(&mut parent, t), root(&mut parent, other));
                    parent[ra.max(rb)] = ra.min(rb);
                }
                None => {
                    edge_owner.insert(key, t);
                }
            }
        }
    }
    (0..s.triangles.len()).map(|t| root(&mut parent, t)).collect()
}

/// Per chart (by its root triangle): the texels whose centres lie inside its triangles' UVs, and
/// how many of those carry paint (height above 0) in the `size`² map `height`.
fn paint_per_chart(s: &Surface, size: u32, height: &[u16]) -> HashMap<usize, (usize, usize)> {
    let chart = charts(s);
    let mut seen = vec![false; (size * size) as usize];
    let mut out: HashMap<usize, (usize, usize)> = HashMap::new();
    for (t, tri) in s.triangles.iter().enumerate() {
        let uv = tri.map(|i| s.uvs[i as usize] * size as f32);
        let area = (uv[1] - uv[0]).perp_dot(uv[2] - uv[0]);
        if area.abs() < 1e-9 {
            continue;
        }
        let lo = uv[0].min(uv[1]).min(uv[2]).max(Vec2::ZERO);
        let hi = uv[0].max(uv[1]).max(uv[2]).min(Vec2::splat(size as f32 - 1.0));
        for y in lo.y as u32..=hi.y as u32 {
            for x in lo.x as u32..=hi.x as u32 {
                let c = Vec2::new(x as f32 + 0.5, y as f32 + 0.5);
                let w0 = (uv[1] - c).perp_dot(uv[2] - c) / area;
                let w1 = (uv[2] - c).perp_dot(uv[0] - c) / area;
                let i = (y * size + x) as usize;
                if w0 >= 0.0 && w1 >= 0.0 && w0 + w1 <= 1.0 && !seen[i] {
                    seen[i] = true;
                    let entry = out.entry(chart[t]).or_default();
                    entry.0 += 1;
                    entry.1 += (height[i] > 0) as usize;
                }
            }
        }
    }
    out
}

/// Loads a bake back with the project's loader: its surface and the base colour texture's size.
fn load_back(gltf: &Path) -> (Surface, (u32, u32)) {
    let meshes = load_gltf(gltf).unwrap();
    let texture = meshes[0].2.parts[0]
        .texture
        .clone()
        .expect("the base colour texture loads");
    (Surface::assemble(meshes), (texture.width, texture.height))
}

#[test]
fn a_cube_bakes_to_a_gltf_that_loads_back_with_its_textures_and_renders() {
    let dir = common::scratch("bake-cube");
    let cube = dir.join("cube.obj");
    cube_obj(&cube);
    let out = dir.join("baked");
    ok(&bake(&cube, &out, &["--size", "256"]));
    assert_eq!(common::names(&out), CUBE_FILES);
    let (surface, texture) = load_back(&out.join("cube.gltf"));
    assert_eq!(texture, (256, 256));
    assert_eq!(surface.triangles.len(), 12);
    for (file, color) in [
        ("cube.color.png", image::ColorType::Rgb8),
        ("cube.normal.png", image::ColorType::Rgb8),
        ("cube.height.png", image::ColorType::L16),
    ] {
        let img = image::open(out.join(file)).unwrap();
        assert_eq!((img.width(), img.height(), img.color()), (256, 256, color), "{file}");
    }
    // Every face is its own chart, and each got paint over most of it.
    let (_, height) = heights(&out.join("cube.height.png"));
    let per_chart = paint_per_chart(&surface, 256, &height);
    assert_eq!(per_chart.len(), 6);
    for (chart, (inside, painted)) in &per_chart {
        assert!(
            *painted as f32 > 0.5 * *inside as f32,
            "chart {chart}: {painted} of {inside} texels painted"
        );
    }
    // The glTF renders.
    let render = dir.join("cube.png");
    ok(&impasto(&[
        "render",
        out.join("cube.gltf").to_str().unwrap(),
        "-o",
        render.to_str().unwrap(),
        "--width",
        "64",
        "--height",
        "64",
        "-q",
    ]));
    assert!(render.exists());
}

#[test]
fn a_bake_is_the_same_bytes_on_one_thread_and_on_two() {
    let dir = common::scratch("bake-threads");
    let cube = dir.join("cube.obj");
    cube_obj(&cube);
    let (one, two) = (dir.join("one"), dir.join("two"));
    ok(&bake(&cube, &one, &["--size", "128", "--threads", "1"]));
    ok(&bake(&cube, &two, &["--size", "128", "--threads", "2", "--seed", "0"]));
    for file in [
        "cube.gltf",
        "cube.bin",
        "cube.color.png",
        "cube.height.png",
        "cube.normal.png",
    ] {
        assert!(
            std::fs::read(one.join(file)).unwrap() == std::fs::read(two.join(file)).unwrap(),
            "{file} differs"
        );
    }
    // Another seed lays other strokes.
    let other = dir.join("other");
    ok(&bake(&cube, &other, &["--size", "128", "--seed", "5"]));
    assert!(std::fs::read(one.join("cube.color.png")).unwrap() != std::fs::read(other.join("cube.color.png")).unwrap());
    // The lit colours change the colour map and nothing else.
    let lit = dir.join("lit");
    ok(&bake(&cube, &lit, &["--size", "128", "--color", "reference"]));
    let read = |d: &Path, f: &str| std::fs::read(d.join(f)).unwrap();
    assert!(read(&one, "cube.color.png") != read(&lit, "cube.color.png"));
    for file in ["cube.height.png", "cube.normal.png", "cube.bin"] {
        assert!(read(&one, file) == read(&lit, file), "{file} differs");
    }
}

/// An open cylinder (radius 1, axis +y, 64 segments, 8 rings from y = 0 to 2) with a UV seam at
/// angle 0: its first column of vertices is repeated as the last, u = 0 and u = 1.
fn seamed_cylinder() -> Surface {
    let (segments, rings) = (64usize, 8usize);
    let (mut p, mut n, mut uv) = (Vec::new(), Vec::new(), Vec::new());
    for j in 0..=rings {
        for i in 0..=segments {
            let a = (i % segments) as f32 / segments as f32 * std::f32::consts::TAU;
            p.push(Vec3::new(a.cos(), 2.0 * j as f32 / rings as f32, a.sin()));
            n.push(Vec3::new(a.cos(), 0.0, a.sin()));
            uv.push(Vec2::new(i as f32 / segments as f32, 1.0 - j as f32 / rings as f32));
        }
    }
    let row = segments as u32 + 1;
    let mut tris = Vec::new();
    for j in 0..rings as u32 {
        for i in 0..segments as u32 {
            let k = j * row + i;
            tris.push([k, k + row + 1, k + 1]);
            tris.push([k, k + row, k + row + 1]);
        }
    }
    let mut m = MeshData::new(vec![Part {
        name: "tube".into(),
        base_color: Vec3::ONE,
        texture: None,
    }]);
    let vertices = Vertices {
        normals: Some(&n),
        uvs: Some(&uv),
        ..Vertices::new(&p)
    };
    m.append(0, vertices, tris);
    Surface::assemble(vec![("tube".into(), Mat4::IDENTITY, m)])
}

#[test]
fn a_stroke_across_a_uv_seam_paints_both_sides_alike() {
    let surface = seamed_cylinder();
    let size = 512;
    let texel_surface = TexelSurface::new(&surface, size, size);
    // A stroke round the ring at y = 1, from 0.3 rad before the seam to 0.3 after, 0.2 wide.
    let mut path = StrokePath {
        points: [Vec3::ZERO; MAX_POINTS],
        normals: [Vec3::ZERO; MAX_POINTS],
        len: MAX_POINTS,
        centre: MAX_POINTS / 2,
    };
    for k in 0..MAX_POINTS {
        let a = -0.3 + 0.6 * k as f32 / (MAX_POINTS - 1) as f32;
        path.normals[k] = Vec3::new(a.cos(), 0.0, a.sin());
        path.points[k] = path.normals[k] + Vec3::Y;
    }
    let stroke = TexelStroke {
        path,
        half_width: 0.1,
        color: Vec3::new(1.0, 0.0, 0.0),
        opacity: 1.0,
        thickness: 1.0,
        dry: 0.0,
        brush: 0,
        part: 0,
        triangle: 0,
        id: 9,
    };
    let solid = Brush::from_opacity("solid", 8, 8, vec![1.0; 64]);
    let maps = texels::composite(
        &surface,
        &texel_surface,
        &[stroke],
        &[solid],
        &|_, _| Vec3::ZERO,
        4,
        &|_| (),
    );
    // Texels per radian around: size / 2π. The stroke spans 0.3 rad each side of u = 0 (= 1),
    // and 0.2 / 2 of v across (v = 1 − y / 2 at y = 1 ± 0.1).
    let texels_per_radian = size as f32 / std::f32::consts::TAU;
    let column = |x: u32| -> Vec<u32> {
        (0..size)
            .filter(|&y| maps.stroke_id[(y * size + x) as usize] == 9)
            .collect()
    };
    let reach = (0.3 * texels_per_radian) as u32;
    for x in [1, reach / 2, reach - 3] {
        let (left, right) = (column(x), column(size - 1 - x));
        assert!(!left.is_empty(), "no paint {x} texels right of the seam");
        assert_eq!(left, right, "the two sides of the seam differ {x} texels from it");
        // 0.2 across in y is 0.1 of v: about 51 texels.
        let rows = left.len() as f32;
        assert!((rows - 0.1 * size as f32).abs() <= 3.0, "{rows} rows at {x}");
    }
    assert!(column(reach + 4).is_empty() && column(size - 5 - reach).is_empty());
}

#[test]
fn every_chart_of_a_real_head_gets_paint_and_the_bake_loads_back() {
    let Some(lee) = common::mesh("LeePerrySmith.glb") else {
        return;
    };
    let dir = common::scratch("bake-lee");
    let out = dir.join("baked");
    ok(&bake(&lee, &out, &["--size", "512"]));
    let (surface, texture) = load_back(&out.join("LeePerrySmith.gltf"));
    assert_eq!(texture, (512, 512));
    let (side, height) = heights(&out.join("LeePerrySmith.height.png"));
    assert_eq!(side, 512);
    let per_chart = paint_per_chart(&surface, 512, &height);
    let (inside, painted) = per_chart.values().fold((0, 0), |(a, b), (i, p)| (a + i, b + p));
    eprintln!(
        "{} charts with texels, {painted} of {inside} texels painted",
        per_chart.len()
    );
    assert!(per_chart.len() >= 2, "{} charts", per_chart.len());
    for (chart, (inside, painted)) in &per_chart {
        assert!(*painted > 0, "chart {chart} ({inside} texels) got no paint");
    }
    // 84% at 512² with seed 0: the rest is the underpainting showing between strokes.
    assert!(painted as f32 > 0.8 * inside as f32, "{painted} of {inside}");
}

#[test]
fn a_mesh_or_part_without_uvs_is_refused_and_nothing_is_written() {
    let dir = common::scratch("bake-errors");
    let bare = dir.join("bare.obj");
    std::fs::write(
        &bare,
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 2 3\nf 1 3 4\nf 1 4 2\nf 2 4 3\n",
    )
    .unwrap();
    let out = dir.join("out");
    let run = bake(&bare, &out, &[]);
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert_eq!(run.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("bare.obj") && stderr.contains("no UVs"), "{stderr}");
    assert!(!stderr.contains("panicked"));
    assert!(!out.exists(), "the output folder was made");

    // Two groups, one with UVs and one without: the error names the part.
    let mixed = dir.join("mixed.obj");
    std::fs::write(
        &mixed,
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nvt 0 0\nvt 1 0\nvt 0 1\n\
         g textured\nf 1/1 2/2 3/3\nf 1/1 3/3 4/2\n\
         g plain\nf 1 4 2\nf 2 4 3\n",
    )
    .unwrap();
    let run = bake(&mixed, &out, &[]);
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert_eq!(run.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("part `plain`") && stderr.contains("no UVs"), "{stderr}");
    assert!(!out.exists());

    let cube = dir.join("cube.obj");
    cube_obj(&cube);
    for (args, says) in [
        (&["--size", "8"][..], "--size 8"),
        (&["--size", "9000"][..], "--size 9000"),
        (&["--padding", "300"][..], "--padding 300"),
        (&["--color", "lit"][..], "lit"),
    ] {
        let run = bake(&cube, &out, args);
        let stderr = String::from_utf8_lossy(&run.stderr);
        assert_eq!(run.status.code(), Some(1), "{args:?}: {stderr}");
        assert!(stderr.starts_with("error: ") && stderr.contains(says), "{stderr}");
        assert!(!out.exists());
    }
    // -o naming a file, not a folder.
    let file = dir.join("file");
    std::fs::write(&file, "keep").unwrap();
    let run = bake(&cube, &file, &[]);
    assert_eq!(run.status.code(), Some(1));
    assert_eq!(std::fs::read_to_string(&file).unwrap(), "keep");
}

#[test]
fn a_failed_check_leaves_the_folder_as_it_was() {
    let dir = common::scratch("bake-atomic");
    let out = dir.join("out");
    std::fs::create_dir(&out).unwrap();
    std::fs::write(out.join("head.gltf"), "old").unwrap();
    let files = vec![
        ("head.gltf".to_string(), b"new".to_vec()),
        ("head.bin".to_string(), vec![0u8; 16]),
    ];
    let failed = impasto::output::gltf::write_folder(&out, &files, |staged| {
        assert_eq!(std::fs::read(staged.join("head.bin")).unwrap().len(), 16);
        Err(impasto::Error::Usage("refused".into()))
    });
    assert!(failed.is_err());
    let left: Vec<_> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(left, ["head.gltf"]);
    assert_eq!(std::fs::read_to_string(out.join("head.gltf")).unwrap(), "old");
    // A folder made for the files goes again.
    let fresh = dir.join("fresh");
    assert!(impasto::output::gltf::write_folder(&fresh, &files, |_| Err(impasto::Error::Usage("no".into()))).is_err());
    assert!(!fresh.exists());
    // And a passing check puts every file in.
    impasto::output::gltf::write_folder(&out, &files, |_| Ok(())).unwrap();
    assert_eq!(std::fs::read_to_string(out.join("head.gltf")).unwrap(), "new");
    assert_eq!(std::fs::read_dir(&out).unwrap().count(), 2);
}

#[test]
fn a_failure_while_moving_in_puts_every_replaced_file_back() {
    let dir = common::scratch("bake-rollback");
    let out = dir.join("out");
    std::fs::create_dir(&out).unwrap();
    std::fs::write(out.join("head.gltf"), "old").unwrap();
    let files: Vec<(String, Vec<u8>)> = ["head.gltf", "head.bin", "head.color.png"]
        .map(|n| (n.to_string(), b"new".to_vec()))
        .to_vec();
    // A folder takes the third name after the check, as another process might: the first two
    // are moved in before the third fails, and the folder is left alone.
    let taken = out.join("head.color.png");
    let failed = impasto::output::gltf::write_folder(&out, &files, |_| {
        std::fs::create_dir_all(taken.join("inside")).map_err(|e| impasto::Error::io(&taken, e))
    });
    let e = failed.unwrap_err().to_string();
    assert!(e.contains("head.color.png") && e.contains("is a directory"), "{e}");
    assert_eq!(std::fs::read_to_string(out.join("head.gltf")).unwrap(), "old");
    assert!(!out.join("head.bin").exists());
    assert!(taken.join("inside").is_dir());
    std::fs::remove_dir_all(&taken).unwrap();
    // A staged file lost before its move: the same, with nothing in its place.
    let failed = impasto::output::gltf::write_folder(&out, &files, |staged| {
        std::fs::remove_file(staged.join("head.color.png")).map_err(|e| impasto::Error::io(staged, e))
    });
    assert!(failed.is_err());
    assert_eq!(common::names(&out), ["head.gltf"]);
    assert_eq!(std::fs::read_to_string(out.join("head.gltf")).unwrap(), "old");
    // Nothing left beside the folder either.
    assert_eq!(common::names(&dir), ["out"]);
}

#[test]
fn a_bake_into_a_missing_nested_folder_makes_it_and_a_failed_one_leaves_none() {
    let dir = common::scratch("bake-nested");
    let cube = dir.join("cube.obj");
    cube_obj(&cube);
    let nested = dir.join("a/b/baked");
    ok(&bake(&cube, &nested, &["--size", "32"]));
    assert_eq!(common::names(&nested), CUBE_FILES);
    assert_eq!(
        std::fs::read_dir(dir.join("a/b")).unwrap().count(),
        1,
        "a temporary was left"
    );
    // Baked again into the same folder: every file replaced, none added.
    ok(&bake(&cube, &nested, &["--size", "16"]));
    assert_eq!(load_back(&nested.join("cube.gltf")).1, (16, 16));
    assert_eq!(std::fs::read_dir(&nested).unwrap().count(), 5);
    // A bake refused after the work (its colour map would be the mesh's own texture) leaves
    // no folder it made.
    let textured = dir.join("textured");
    std::fs::create_dir(&textured).unwrap();
    let obj = std::fs::read_to_string(&cube).unwrap();
    std::fs::write(textured.join("t.obj"), format!("mtllib t.mtl\nusemtl paint\n{obj}")).unwrap();
    std::fs::write(textured.join("t.mtl"), "newmtl paint\nmap_Kd ../c/d/t.color.png\n").unwrap();
    std::fs::create_dir_all(dir.join("c/d")).unwrap();
    std::fs::copy(nested.join("cube.color.png"), dir.join("c/d/t.color.png")).unwrap();
    let before = std::fs::read(dir.join("c/d/t.color.png")).unwrap();
    let run = bake(&textured.join("t.obj"), &dir.join("c/d/e/../../d"), &["--size", "16"]);
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert_eq!(run.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("t.color.png: is the input"), "{stderr}");
    assert_eq!(std::fs::read(dir.join("c/d/t.color.png")).unwrap(), before);
    assert_eq!(std::fs::read_dir(dir.join("c/d")).unwrap().count(), 1);
}

#[test]
fn a_scene_bakes_its_paint_layers_and_leaves_its_contours_out() {
    let dir = common::scratch("bake-scene");
    cube_obj(&dir.join("cube.obj"));
    let scene = dir.join("boxed in.toml");
    std::fs::write(
        &scene,
        "[[mesh]]\npath = \"cube.obj\"\n\n[[layer]]\nname = \"paint\"\nspacing = 0.05\nsize = 0.08\n\n\
         [[layer]]\nname = \"lines\"\nkind = \"contour\"\nspacing = 0.02\nsize = 0.01\ncolor = \"#0000ff\"\n",
    )
    .unwrap();
    let out = dir.join("baked");
    ok(&bake(&scene, &out, &["--size", "128"]));
    // The name is the scene's stem, its space made `_`.
    let (surface, texture) = load_back(&out.join("boxed_in.gltf"));
    assert_eq!((surface.triangles.len(), texture), (12, (128, 128)));
    // No contour paint: no texel is the lines' pure blue (the flesh's own cool strokes, cobalt grey
    // and Prussian blue, stay within 64 of their red or green).
    let color = image::open(out.join("boxed_in.color.png")).unwrap().to_rgb8();
    let blue = color
        .pixels()
        .filter(|p| p[2] as i32 > p[0] as i32 + 64 && p[2] as i32 > p[1] as i32 + 64)
        .count();
    assert_eq!(blue, 0, "{blue} blue texels");
}

/// Two unit quads side by side as OBJ groups `left` and `right`, each UV-mapped onto `uv_of`'s
/// square of the texture (u0, v0, side), written to `path`.
fn two_quads(path: &Path, uv_of: [(f32, f32, f32); 2]) {
    let mut obj = String::new();
    for (k, (group, (u0, v0, side))) in ["left", "right"].iter().zip(uv_of).enumerate() {
        let x0 = k as f32 * 1.2;
        obj += &format!("g {group}\n");
        for (a, b) in [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)] {
            obj += &format!("v {} {b} 0\nvt {} {}\n", x0 + a, u0 + a * side, v0 + b * side);
        }
        let i = 4 * k + 1;
        obj += &format!(
            "f {0}/{0} {1}/{1} {2}/{2}\nf {0}/{0} {2}/{2} {3}/{3}\n",
            i,
            i + 1,
            i + 2,
            i + 3
        );
    }
    std::fs::write(path, obj).unwrap();
}

/// Per mesh of the glTF document: its name, its one primitive's material's name and its triangles.
fn meshes_and_materials(doc: &gltf::Document) -> Vec<(String, String, usize)> {
    doc.meshes()
        .map(|mesh| {
            let primitives: Vec<_> = mesh.primitives().collect();
            assert_eq!(primitives.len(), 1, "one primitive per mesh");
            let material = primitives[0].material().name().unwrap_or_default().to_string();
            let triangles = primitives[0].indices().unwrap().count() / 3;
            (mesh.name().unwrap_or_default().to_string(), material, triangles)
        })
        .collect()
}

fn per_part() -> Vec<(String, String, usize)> {
    vec![("left".into(), "left".into(), 2), ("right".into(), "right".into(), 2)]
}

#[test]
fn each_part_is_its_own_mesh_and_material_and_only_overlapping_uvs_warn() {
    let dir = common::scratch("bake-parts");
    let apart = dir.join("apart.obj");
    two_quads(&apart, [(0.05, 0.05, 0.4), (0.55, 0.55, 0.4)]);
    let out = dir.join("baked");
    let run = bake(&apart, &out, &["--size", "64"]);
    ok(&run);
    assert_eq!(String::from_utf8_lossy(&run.stderr), "", "no warning for charts apart");
    let doc = gltf::Gltf::open(out.join("apart.gltf")).unwrap().document;
    assert_eq!(meshes_and_materials(&doc), per_part());
    assert_eq!(doc.materials().count(), 2);
    assert_eq!(doc.nodes().count(), 2);
    // The parts share the maps; colour is tagged sRGB, the data maps are not.
    assert!(common::tagged_srgb(&out.join("apart.color.png")));
    assert!(!common::tagged_srgb(&out.join("apart.normal.png")));
    assert!(!common::tagged_srgb(&out.join("apart.height.png")));
    // Charts that touch along an edge share no texel.
    let touching = dir.join("touching.obj");
    two_quads(&touching, [(0.0, 0.0, 0.5), (0.5, 0.0, 0.5)]);
    let run = bake(&touching, &out, &["--size", "64"]);
    ok(&run);
    assert_eq!(
        String::from_utf8_lossy(&run.stderr),
        "",
        "no warning for charts that only touch"
    );

    let over = dir.join("over.obj");
    two_quads(&over, [(0.1, 0.1, 0.6), (0.3, 0.3, 0.6)]);
    let run = bake(&over, &out, &["--size", "64"]);
    ok(&run);
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert_eq!(stderr.lines().count(), 1, "{stderr}");
    assert!(
        stderr.starts_with("warning: ") && stderr.contains("over.obj"),
        "{stderr}"
    );
    // The shared square is 0.4 of the texture a side: 25.6² texels.
    let texels: usize = stderr
        .split("` (")
        .nth(1)
        .and_then(|s| s.split(' ').next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("{stderr}"));
    assert!((600..=700).contains(&texels), "{stderr}");
    assert!(stderr.contains("`left` and `right`"), "{stderr}");
    let doc = gltf::Gltf::open(out.join("over.gltf")).unwrap().document;
    assert_eq!(meshes_and_materials(&doc), per_part());
}

#[test]
fn a_glb_output_is_one_binary_file_with_its_textures_and_the_height_map_beside_it() {
    let dir = common::scratch("bake-glb");
    let apart = dir.join("apart.obj");
    two_quads(&apart, [(0.05, 0.05, 0.4), (0.55, 0.55, 0.4)]);
    let out = dir.join("out");
    ok(&bake(&apart, &out.join("Painted.GLB"), &["--size", "64"]));
    assert_eq!(common::names(&out), ["Painted.glb", "Painted.height.png"]);
    let glb = std::fs::read(out.join("Painted.glb")).unwrap();
    assert_eq!(&glb[..4], b"glTF");
    assert_eq!(u32::from_le_bytes(glb[8..12].try_into().unwrap()) as usize, glb.len());
    let (doc, buffers, images) = gltf::import(out.join("Painted.glb")).unwrap();
    assert_eq!(meshes_and_materials(&doc), per_part());
    assert!(doc.buffers().all(|b| matches!(b.source(), gltf::buffer::Source::Bin)));
    assert_eq!(buffers.len(), 1);
    assert_eq!(images.len(), 2);
    for (image, data) in doc.images().zip(&images) {
        assert!(matches!(
            image.source(),
            gltf::image::Source::View {
                mime_type: "image/png",
                ..
            }
        ));
        assert_eq!((data.width, data.height), (64, 64));
    }
    // The same geometry and maps as the folder bake.
    let folder = dir.join("folder");
    ok(&bake(&apart, &folder, &["--size", "64"]));
    let (colour, _) = image::load_from_memory(&std::fs::read(folder.join("apart.color.png")).unwrap())
        .map(|i| (i.to_rgb8().into_raw(), ()))
        .unwrap();
    assert_eq!(images[0].pixels, colour);
    let surface = |path: &Path| Surface::assemble(load_gltf(path).unwrap());
    let (a, b) = (surface(&out.join("Painted.glb")), surface(&folder.join("apart.gltf")));
    assert_eq!((a.positions, a.triangles, a.uvs), (b.positions, b.triangles, b.uvs));
    // A folder named .glb is refused.
    std::fs::create_dir(dir.join("taken.glb")).unwrap();
    let run = bake(&apart, &dir.join("taken.glb"), &["--size", "64"]);
    assert_eq!(run.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&run.stderr).contains("taken.glb: is a folder"));
}
