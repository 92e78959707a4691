//! Helpers shared by the integration tests: the `../shared` data folder and reference-image comparison.
#![allow(dead_code)]

use std::path::{Path, PathBuf};

/// `../shared` beside the checkout, where the real test meshes live. Tests that need it call this:
/// when it is absent they are skipped with a note, unless `IMPASTO_REQUIRE_SHARED=1` (set by `.ci/run`),
/// which turns the absence into a failure.
pub fn shared_dir() -> Option<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared");
    if dir.join("meshes").is_dir() {
        return Some(dir);
    }
    if std::env::var("IMPASTO_REQUIRE_SHARED").is_ok_and(|v| v == "1") {
        panic!(
            "../shared/meshes is required (IMPASTO_REQUIRE_SHARED=1) but missing at {}",
            dir.display()
        );
    }
    eprintln!("skipped: ../shared/meshes not found (needs the project's shared data folder)");
    None
}

pub fn mesh(name: &str) -> Option<PathBuf> {
    shared_dir().map(|d| d.join("meshes").join(name))
}

/// Renders `scene`'s own frame on `threads` threads and hands the frame and its 8-bit PNG to `take`.
pub fn render_scene<R>(
    scene: &impasto::Scene,
    threads: usize,
    take: impl FnOnce(&impasto::Frame, Vec<u8>) -> R + Send,
) -> R
where
    R: Send,
{
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
    pool.install(|| {
        let model = impasto::prepare(scene, &|_| {}).unwrap();
        let spec = model.frame_spec();
        let mut buffers = impasto::FrameBuffers::default();
        let frame = impasto::render_frame(
            &model,
            &impasto::check_frame(&model, &spec).expect("a paintable view"),
            &mut buffers,
        );
        let png = impasto::output::encode_png(
            frame.image,
            spec.camera.width,
            spec.camera.height,
            impasto::output::BitDepth::Eight,
        );
        take(&frame, png)
    })
}

/// The text of a `size`-pixel square scene of the unit plane at `mesh` (scenes/plane/plane.obj or
/// a copy) seen square on, unlit by flesh, with no backdrop, then `rest` (guides and layers).
pub fn plane_scene(size: u32, seed: u64, mesh: &str, rest: &str) -> String {
    format!(
        r#"width = {size}
height = {size}
seed = {seed}
flesh = "off"

[camera]
position = [0.0, 0.0, 2.1]
target = [0.0, 0.0, 0.0]
fov = 28

[canvas]
background = []

[[mesh]]
path = "{mesh}"
{rest}"#
    )
}

/// The names in a folder, sorted.
pub fn names(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    names
}

/// A fresh scratch folder under the target directory.
pub fn scratch(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Compares an RGB8 image with `tests/images/<name>.png`: passes when at most `max_outliers`
/// pixels differ by more than `tolerance` in any channel. On failure writes
/// `target/tmp/<name>.diff.png` (expected | marked differences | actual). `REPLACE=1` writes the reference.
pub fn assert_matches_reference(name: &str, actual: &image::RgbImage, tolerance: u8, max_outliers: usize) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/images")
        .join(format!("{name}.png"));
    if std::env::var("REPLACE").is_ok_and(|v| v == "1") {
        actual.save(&path).unwrap();
        eprintln!("wrote reference {}", path.display());
        return;
    }
    assert!(
        path.exists(),
        "missing reference {}: run the test with REPLACE=1 to create it",
        path.display()
    );
    let expected = image::open(&path).unwrap().to_rgb8();
    assert_eq!(
        expected.dimensions(),
        actual.dimensions(),
        "{name}: size differs from the reference"
    );
    let (w, h) = actual.dimensions();
    let mut marks = image::RgbImage::new(w, h);
    let mut outliers = 0;
    for (x, y, a) in actual.enumerate_pixels() {
        let e = expected.get_pixel(x, y);
        let d = (0..3).map(|c| a[c].abs_diff(e[c])).max().unwrap_or(0);
        if d > tolerance {
            outliers += 1;
            marks.put_pixel(x, y, image::Rgb([255, 0, 0]));
        } else {
            marks.put_pixel(x, y, image::Rgb(a.0.map(|v| v / 4)));
        }
    }
    eprintln!("{name}: {outliers} pixels beyond {tolerance} (allowed {max_outliers})");
    if outliers > max_outliers {
        let mut sheet = image::RgbImage::new(w * 3, h);
        image::imageops::replace(&mut sheet, &expected, 0, 0);
        image::imageops::replace(&mut sheet, &marks, w as i64, 0);
        image::imageops::replace(&mut sheet, actual, 2 * w as i64, 0);
        let diff = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("{name}.diff.png"));
        sheet.save(&diff).unwrap();
        panic!(
            "{name}: {outliers} pixels differ by more than {tolerance} (allowed {max_outliers}); diff at {}",
            diff.display()
        );
    }
}

/// A UV sphere of radius 1 at the origin, `rings` × `segments`, written as `sphere.obj` in `dir`.
pub fn uv_sphere(dir: &Path, rings: u32, segments: u32) -> PathBuf {
    let mut obj = String::new();
    for i in 0..=rings {
        let t = std::f32::consts::PI * i as f32 / rings as f32;
        for j in 0..segments {
            let p = std::f32::consts::TAU * j as f32 / segments as f32;
            obj += &format!("v {} {} {}\n", t.sin() * p.cos(), t.cos(), t.sin() * p.sin());
        }
    }
    for i in 0..rings {
        for j in 0..segments {
            let (a, b) = (i * segments + j + 1, i * segments + (j + 1) % segments + 1);
            let (c, d) = (a + segments, b + segments);
            if i > 0 {
                obj += &format!("f {a} {b} {c}\n");
            }
            if i < rings - 1 {
                obj += &format!("f {b} {d} {c}\n");
            }
        }
    }
    let path = dir.join("sphere.obj");
    std::fs::write(&path, obj).unwrap();
    path
}

/// The chunks of a PNG file, in order: each one's type and data.
pub fn png_chunks(bytes: &[u8]) -> Vec<([u8; 4], Vec<u8>)> {
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "not a PNG");
    let mut chunks = Vec::new();
    let mut at = 8;
    while at < bytes.len() {
        let length = u32::from_be_bytes(bytes[at..at + 4].try_into().unwrap()) as usize;
        let kind: [u8; 4] = bytes[at + 4..at + 8].try_into().unwrap();
        let data = bytes[at + 8..at + 8 + length].to_vec();
        chunks.push((kind, data));
        at += 12 + length;
    }
    chunks
}

/// Whether the PNG file at `path` is tagged sRGB: an `sRGB` chunk (perceptual intent) before
/// its image data.
pub fn tagged_srgb(path: &Path) -> bool {
    let chunks = png_chunks(&std::fs::read(path).unwrap());
    let at = |kind: &[u8; 4]| chunks.iter().position(|(k, _)| k == kind);
    let idat = at(b"IDAT").expect("an IDAT chunk");
    match at(b"sRGB") {
        Some(i) => {
            assert_eq!(
                chunks[i].1,
                [0],
                "{}: the sRGB chunk's rendering intent",
                path.display()
            );
            assert!(i < idat, "{}: sRGB after IDAT", path.display());
            true
        }
        None => false,
    }
}
