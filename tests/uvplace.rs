//! `placement = "uv"`: a layer painted from a pattern map on the mesh's UVs. On a plane whose UVs
//! crowd its left half into a fifth of the texture, the uv layer's strokes grow with the UV
//! density and the surface layer's do not (stroke areas from the stroke-id AOV); a part without
//! UVs is refused by name; and a uv layer paints its pattern, lit, over the plane, the same bytes
//! on one thread or two, matching its reference image.

mod common;

use std::collections::HashMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use impasto::{Scene, prepare};

/// Quads per side of the test plane.
const GRID: usize = 32;

/// Where the plane's UVs put x = 0 (its middle): the left half takes u in [0, SQUEEZE], the right
/// half [SQUEEZE, 1], so the left half's UVs are (1 − SQUEEZE) / SQUEEZE = 4 times as dense in u.
const SQUEEZE: f32 = 0.2;

/// Writes a unit square in the xy plane facing +z as OBJ, `GRID` × `GRID` quads; with UVs
/// squeezed as `SQUEEZE` says (v runs up y), or none.
fn plane(dir: &Path, uvs: bool) -> PathBuf {
    let mut obj = String::from("o plane\n");
    for j in 0..=GRID {
        for i in 0..=GRID {
            let (s, t) = (i as f32 / GRID as f32, j as f32 / GRID as f32);
            writeln!(obj, "v {} {} 0", s - 0.5, t - 0.5).unwrap();
            let u = if s < 0.5 {
                s * 2.0 * SQUEEZE
            } else {
                SQUEEZE + (s - 0.5) * 2.0 * (1.0 - SQUEEZE)
            };
            if uvs {
                writeln!(obj, "vt {u} {t}").unwrap();
            }
        }
    }
    let at = |i: usize, j: usize| j * (GRID + 1) + i + 1;
    for j in 0..GRID {
        for i in 0..GRID {
            let (a, b, c, d) = (at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1));
            if uvs {
                writeln!(obj, "f {a}/{a} {b}/{b} {c}/{c}\nf {a}/{a} {c}/{c} {d}/{d}").unwrap();
            } else {
                writeln!(obj, "f {a} {b} {c}\nf {a} {c} {d}").unwrap();
            }
        }
    }
    let path = dir.join(if uvs { "plane.obj" } else { "bare.obj" });
    std::fs::write(&path, obj).unwrap();
    path
}

/// A pattern of vertical strokes of one size in broken ochres and greens, as a layers file.
fn pattern(dir: &Path) -> PathBuf {
    let mut text = String::from("size = [512, 512]\nseed = 5\n");
    for (color, brush, amount) in [("#b08040", "general-1", 1200), ("#6a8a70", "general-2", 400)] {
        write!(
            text,
            "\n[[layer]]\ncolor = \"{color}\"\nflow = [0.0, 1.0]\nbrush = \"{brush}\"\namount = {amount}\nstroke_size = 0.06\n"
        )
        .unwrap();
    }
    let path = dir.join("pattern.toml");
    std::fs::write(&path, text).unwrap();
    path
}

/// A 320 × 320 scene of the plane seen square on, one layer (`layer`, TOML) on it.
fn scene(dir: &Path, mesh: &Path, layer: &str) -> Scene {
    let text = common::plane_scene(
        320,
        2,
        mesh.file_name().unwrap().to_str().unwrap(),
        &format!("\n[[layer]]\n{layer}\n"),
    );
    let path = dir.join("scene.toml");
    std::fs::write(&path, text).unwrap();
    Scene::load(&path, &[]).unwrap()
}

const UV_LAYER: &str = r#"name = "pattern"
placement = "uv"
pattern = "pattern.toml""#;

const SURFACE_LAYER: &str = r#"name = "strokes"
brush = "general"
amount = 1600
size = 0.022
length = 3"#;

/// Renders the scene's own frame with `threads` threads: the PNG and the stroke-id buffer.
fn render(scene: &Scene, threads: usize) -> (Vec<u8>, Vec<u32>, u32) {
    common::render_scene(scene, threads, |frame, png| {
        (png, frame.canvas.stroke_id.clone(), frame.camera.width)
    })
}

/// The median area in pixels of the strokes whose pixels lie wholly on the left (crowded) half
/// and of those wholly on the right, with how many of each.
fn median_areas(ids: &[u32], width: u32) -> ((f32, usize), (f32, usize)) {
    let middle = width / 2;
    // Per stroke: pixel count, leftmost and rightmost column.
    let mut strokes: HashMap<u32, (usize, u32, u32)> = HashMap::new();
    for (i, &id) in ids.iter().enumerate() {
        if id == 0 {
            continue;
        }
        let x = i as u32 % width;
        let e = strokes.entry(id).or_insert((0, x, x));
        *e = (e.0 + 1, e.1.min(x), e.2.max(x));
    }
    let median = |mut v: Vec<usize>| {
        v.sort_unstable();
        (v.get(v.len() / 2).copied().unwrap_or(0) as f32, v.len())
    };
    let side = |left: bool| {
        strokes
            .values()
            .filter(|(n, lo, hi)| *n >= 4 && if left { *hi < middle } else { *lo >= middle })
            .map(|s| s.0)
            .collect::<Vec<_>>()
    };
    (median(side(true)), median(side(false)))
}

/// The uv layer's scene on a plane with UVs or without, in a fresh folder `name`.
fn uv_plane_scene(name: &str, uvs: bool) -> Scene {
    let dir = common::scratch(name);
    let mesh = plane(&dir, uvs);
    pattern(&dir);
    scene(&dir, &mesh, UV_LAYER)
}

/// The message of an error that must happen.
fn refused<T>(result: impasto::Result<T>) -> String {
    match result {
        Ok(_) => panic!("expected an error"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn uv_strokes_grow_with_uv_density_and_surface_strokes_do_not() {
    let dir = common::scratch("uvplace-density");
    let mesh = plane(&dir, true);
    pattern(&dir);
    let ratio = |layer: &str| {
        let (_, ids, width) = render(&scene(&dir, &mesh, layer), 2);
        let ((left, nl), (right, nr)) = median_areas(&ids, width);
        eprintln!("{layer:?}: median stroke area left {left} px ({nl} strokes), right {right} px ({nr})");
        assert!(nl >= 30 && nr >= 30, "too few whole strokes to measure: {nl}, {nr}");
        left / right
    };
    // The left half's UVs are 4 times as dense in u: its pattern strokes cover 4 times the
    // surface. Measured: uv 3.82 (107 px against 28 px: visible pieces of overlapping stamps),
    // surface 0.95 (42 px against 44 px).
    let uv = ratio(UV_LAYER);
    let surface = ratio(SURFACE_LAYER);
    eprintln!("left / right median stroke area: uv {uv:.2}, surface {surface:.2}");
    assert!(
        uv > 2.2,
        "uv strokes should be far larger where the UVs are crowded: {uv:.2}"
    );
    assert!(
        (0.8..1.25).contains(&surface),
        "surface strokes should not depend on UVs: {surface:.2}"
    );
}

#[test]
fn a_uv_layer_on_a_part_without_uvs_is_refused_by_name() {
    let scene = uv_plane_scene("uvplace-bare", false);
    let err = refused(prepare(&scene, &|_| {}));
    assert!(err.contains("scene.toml"), "{err}");
    assert!(err.contains("part `plane` has no UVs"), "{err}");
    assert!(err.contains("layer `pattern`"), "{err}");
}

#[test]
fn a_uv_layer_needs_its_pattern_and_refuses_surface_keys() {
    let dir = common::scratch("uvplace-keys");
    let mesh = plane(&dir, true);
    let load = |layer: &str| {
        let text = format!("[[mesh]]\npath = \"{}\"\n\n[[layer]]\n{layer}\n", mesh.display());
        let path = dir.join("keys.toml");
        std::fs::write(&path, text).unwrap();
        refused(Scene::load(&path, &[]))
    };
    let no_pattern = load("name = \"p\"\nplacement = \"uv\"");
    assert!(no_pattern.contains("needs `pattern`"), "{no_pattern}");
    let spacing = load("name = \"p\"\nplacement = \"uv\"\npattern = \"p.toml\"\nspacing = 0.1");
    assert!(
        spacing.contains("keys.toml:") && spacing.contains("`spacing` is a surface layer's"),
        "{spacing}"
    );
    let stray = load("name = \"p\"\npattern = \"p.toml\"\nsize = 0.1\namount = 10");
    assert!(stray.contains("`pattern` needs `placement = \"uv\"`"), "{stray}");
    let missing = {
        let scene = scene(
            &dir,
            &mesh,
            "name = \"p\"\nplacement = \"uv\"\npattern = \"absent.toml\"",
        );
        refused(prepare(&scene, &|_| {}))
    };
    assert!(
        missing.contains("scene.toml:") && missing.contains("absent.toml"),
        "{missing}"
    );
}

#[test]
fn a_uv_layer_paints_its_pattern_lit_the_same_on_any_thread_count() {
    let scene = uv_plane_scene("uvplace-image", true);
    let (one, ids, width) = render(&scene, 1);
    let (two, _, _) = render(&scene, 2);
    assert!(one == two, "1 and 2 threads must give the same bytes");
    // The plane fills the middle of the frame: its stroke ids are the pattern's, many of them.
    let (w, h) = (width as usize, ids.len() / width as usize);
    let centre = ids[h / 2 * w + w / 2];
    assert!(centre != 0, "the pattern's strokes cover the plane's centre");
    let mut distinct: Vec<u32> = ids.iter().copied().filter(|&i| i != 0).collect();
    distinct.sort_unstable();
    distinct.dedup();
    assert!(distinct.len() > 300, "{} strokes visible", distinct.len());
    let img = image::load_from_memory(&one).unwrap().to_rgb8();
    common::assert_matches_reference("uv-layer-plane", &img, 24, 320 * 320 / 50);
}
