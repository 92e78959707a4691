//! The render's extra outputs: float AOVs in OpenEXR, the stroke-id channel, the base image and
//! the JSON metadata; and what the stroke ids tell about the default portrait.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

use exr::prelude::{FlatSamples, read_all_flat_layers_from_file};

/// Renders the default portrait to `dir/p.png` with `extra` flags.
fn render(dir: &Path, extra: &[&str]) -> PathBuf {
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/portrait.toml");
    let png = dir.join("p.png");
    render_to(&scene, &png, extra);
    png
}

/// Renders `input` to `out` with `extra` flags, expecting success.
fn render_to(input: &Path, out: &Path, extra: &[&str]) {
    let done = Command::new(env!("CARGO_BIN_EXE_impasto"))
        .arg("render")
        .arg(input)
        .args(extra)
        .args(["-q", "-o"])
        .arg(out)
        .output()
        .unwrap();
    assert!(done.status.success(), "{}", String::from_utf8_lossy(&done.stderr));
}

fn channel(path: &Path, name: &str) -> FlatSamples {
    let image = read_all_flat_layers_from_file(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let layer = &image.layer_data[0];
    layer
        .channel_data
        .list
        .iter()
        .find(|c| c.name == *name)
        .unwrap_or_else(|| panic!("{name} in {}", path.display()))
        .sample_data
        .clone()
}

fn f32s(s: FlatSamples) -> Vec<f32> {
    match s {
        FlatSamples::F32(v) => v,
        other => panic!("expected f32 samples, got {other:?}"),
    }
}

#[test]
fn all_aovs_and_metadata_are_written() {
    let dir = common::scratch("aov-all");
    let png = render(&dir, &["--width", "200", "--height", "250", "--aov", "all"]);
    let n = 200 * 250;
    let depth = f32s(channel(&dir.join("p.depth.exr"), "Z"));
    assert_eq!(depth.len(), n);
    assert!(depth[0].is_infinite(), "no surface in the corner: +inf");
    assert!(
        depth[n / 2 + 100].is_finite() && depth[n / 2 + 100] > 0.0,
        "the figure at the centre"
    );
    let height = f32s(channel(&dir.join("p.height.exr"), "Y"));
    let (lo, hi) = height
        .iter()
        .fold((f32::MAX, f32::MIN), |(a, b), &h| (a.min(h), b.max(h)));
    assert!(hi - lo > 0.5, "relief varies stroke by stroke: {lo}..{hi}");
    for name in ["R", "G", "B"] {
        assert_eq!(f32s(channel(&dir.join("p.normal.exr"), name)).len(), n);
        assert_eq!(f32s(channel(&dir.join("p.albedo.exr"), name)).len(), n);
    }
    let nz = f32s(channel(&dir.join("p.normal.exr"), "B"));
    assert!(
        nz.iter().all(|z| *z > 0.0 && *z <= 1.0),
        "paint normals face the viewer"
    );
    match channel(&dir.join("p.stroke-id.exr"), "id") {
        FlatSamples::U32(ids) => assert!(ids.iter().filter(|&&i| i != 0).count() > n / 2),
        other => panic!("id must be a u32 channel, got {other:?}"),
    }
    let base = image::open(dir.join("p.base.png")).unwrap();
    assert_eq!((base.width(), base.height()), (200, 250));

    let meta: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(dir.join("p.json")).unwrap()).unwrap();
    assert_eq!(meta["width"], 200);
    assert_eq!(meta["seed"], 1889);
    assert!(meta["strokes_visible"].as_u64().unwrap() > 1000);
    assert_eq!(meta["objects"][0]["name"], "head");
    // projection · view takes the model's centre into the frame, in front of the camera.
    let m = |k: &str| -> glam::Mat4 {
        let v: Vec<f32> = meta[k]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap() as f32)
            .collect();
        glam::Mat4::from_cols_array(&v.try_into().unwrap()).transpose()
    };
    let clip = m("projection") * m("view") * glam::Vec4::new(0.0, -0.02, 0.0, 1.0);
    let ndc = clip / clip.w;
    assert!(
        clip.w > 0.0 && ndc.x.abs() < 1.0 && ndc.y.abs() < 1.0 && ndc.z.abs() < 1.0,
        "{ndc}"
    );
    assert!(png.exists());
}

#[test]
fn the_default_portrait_has_many_strokes_and_long_hair_strokes() {
    let dir = common::scratch("aov-portrait");
    render(&dir, &["--aov", "stroke-id"]);
    let ids = match channel(&dir.join("p.stroke-id.exr"), "id") {
        FlatSamples::U32(ids) => ids,
        other => panic!("{other:?}"),
    };
    let (w, _h) = (1024usize, 1280usize);
    // Per stroke: pixel count and the second moments of its pixels.
    let mut acc: std::collections::HashMap<u32, [f64; 6]> = std::collections::HashMap::new();
    for (i, &id) in ids.iter().enumerate() {
        if id == 0 {
            continue;
        }
        let (x, y) = ((i % w) as f64, (i / w) as f64);
        let a = acc.entry(id).or_default();
        a[0] += 1.0;
        a[1] += x;
        a[2] += y;
        a[3] += x * x;
        a[4] += y * y;
        a[5] += x * y;
    }
    let big: Vec<(u32, f64)> = acc
        .iter()
        .filter(|(_, a)| a[0] >= 20.0)
        .map(|(&id, a)| {
            let n = a[0];
            let (mx, my) = (a[1] / n, a[2] / n);
            let (sxx, syy, sxy) = (a[3] / n - mx * mx, a[4] / n - my * my, a[5] / n - mx * my);
            let l = 0.5 * (sxx + syy) + (0.25 * (sxx - syy).powi(2) + sxy * sxy).sqrt();
            // A uniform segment of length L has variance L² / 12 along it.
            (id, (12.0 * l).sqrt())
        })
        .collect();
    assert!(
        big.len() >= 5000,
        "{} distinct visible strokes of 20 px or more",
        big.len()
    );
    // The stroke id's top bits are the layer's index in scenes/portrait.toml.
    let scene = impasto::Scene::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/portrait.toml"), &[]).unwrap();
    let index = |name: &str| scene.file.layers.iter().position(|l| l.name == name).unwrap() as u32;
    let mean = |name: &str| {
        let layer = index(name);
        let l: Vec<f64> = big
            .iter()
            .filter(|(id, _)| (id - 1) >> 24 == layer)
            .map(|(_, l)| *l)
            .collect();
        l.iter().sum::<f64>() / l.len().max(1) as f64
    };
    let (skin, hair) = ((mean("skin-base") + mean("skin-mid")) / 2.0, mean("hair-beard"));
    assert!(
        hair >= 1.5 * skin,
        "hair and beard strokes {hair:.1} px long against {skin:.1} px on the skin"
    );
}

#[test]
fn neighbouring_strokes_differ_in_hue() {
    let dir = common::scratch("aov-broken-colour");
    render(
        &dir,
        &["--width", "300", "--height", "375", "--aov", "albedo,stroke-id"],
    );
    let ids = match channel(&dir.join("p.stroke-id.exr"), "id") {
        FlatSamples::U32(ids) => ids,
        other => panic!("{other:?}"),
    };
    let rgb: Vec<[f32; 3]> = {
        let (r, g, b) = (
            f32s(channel(&dir.join("p.albedo.exr"), "R")),
            f32s(channel(&dir.join("p.albedo.exr"), "G")),
            f32s(channel(&dir.join("p.albedo.exr"), "B")),
        );
        (0..r.len()).map(|i| [r[i], g[i], b[i]]).collect()
    };
    let hue = |c: [f32; 3]| {
        let lab = impasto::color::to_oklab(glam::Vec3::from(c));
        (lab.z.atan2(lab.y), lab.y.hypot(lab.z))
    };
    // Across every border between two figure strokes (not the background's layer), the hue jumps.
    let scene = impasto::Scene::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/portrait.toml"), &[]).unwrap();
    let background = scene.file.layers.len() as u32;
    let w = 300;
    let (mut sum, mut count) = (0.0f64, 0usize);
    for i in 0..ids.len() - 1 {
        let (a, b) = (ids[i], ids[i + 1]);
        if a == 0
            || b == 0
            || a == b
            || (i + 1) % w == 0
            || ((a - 1) >> 24) == background
            || ((b - 1) >> 24) == background
        {
            continue;
        }
        let ((ha, ca), (hb, cb)) = (hue(rgb[i]), hue(rgb[i + 1]));
        if ca < 0.02 || cb < 0.02 {
            continue;
        }
        let d = (ha - hb).rem_euclid(std::f32::consts::TAU);
        sum += d.min(std::f32::consts::TAU - d) as f64;
        count += 1;
    }
    let mean = sum / count.max(1) as f64;
    assert!(count > 1000, "{count} stroke borders");
    assert!(mean > 0.2, "mean hue step between neighbouring strokes {mean:.3} rad");
}

#[test]
fn albedo_stays_within_0_and_1_where_the_palette_pushes_paint_out_of_gamut() {
    let dir = common::scratch("aov-albedo-range");
    common::uv_sphere(&dir, 24, 48);
    let scene = dir.join("saturated.toml");
    // Pure red and white graded by the warm 1887 palette leave the sRGB gamut on both sides.
    std::fs::write(
        &scene,
        r##"seed = 3
width = 96
height = 120
palette = "1887"

[[mesh]]
path = "sphere.obj"

[[layer]]
name = "red"
color = "#ff0000"
spacing = 0.08
size = 0.12

[[layer]]
name = "white"
color = "#ffffff"
spacing = 0.1
size = 0.1
"##,
    )
    .unwrap();
    render_to(&scene, &dir.join("s.png"), &["--aov", "albedo"]);
    let albedo = dir.join("s.albedo.exr");
    for name in ["R", "G", "B"] {
        let v = f32s(channel(&albedo, name));
        let (lo, hi) = v.iter().fold((f32::MAX, f32::MIN), |(a, b), &x| (a.min(x), b.max(x)));
        assert!(
            (0.0..=1.0).contains(&lo) && (0.0..=1.0).contains(&hi),
            "{name}: {lo}..{hi}"
        );
    }
}

/// Each part of the OpenEXR file at `path`: its name, its channels' names (sorted, as stored)
/// and its compression.
fn parts(path: &Path) -> Vec<(String, Vec<String>, exr::compression::Compression)> {
    let image = read_all_flat_layers_from_file(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    image
        .layer_data
        .iter()
        .map(|layer| {
            let name = layer
                .attributes
                .layer_name
                .as_ref()
                .map(|n| n.to_string())
                .unwrap_or_default();
            let channels = layer.channel_data.list.iter().map(|c| c.name.to_string()).collect();
            (name, channels, layer.encoding.compression)
        })
        .collect()
}

#[test]
fn a_single_aov_file_holds_every_aov_as_a_named_part() {
    let dir = common::scratch("aov-single");
    let sphere = common::uv_sphere(&dir, 24, 48);
    let run = |out: &str, extra: &[&str]| {
        let flags = [&["--width", "96", "--height", "120", "--aov", "all"], extra].concat();
        render_to(&sphere, &dir.join(out), &flags);
    };
    std::fs::create_dir(dir.join("single")).unwrap();
    run("single/s.exr", &["--aov-file", "single"]);
    assert_eq!(common::names(&dir.join("single")), ["s.exr", "s.json"]);
    let zip = exr::compression::Compression::ZIP16;
    let rgb = || vec!["B".to_string(), "G".into(), "R".into()];
    let expected: Vec<(String, Vec<String>, _)> = [
        ("beauty", rgb()),
        ("depth", vec!["Z".into()]),
        ("height", vec!["Y".into()]),
        ("normal", rgb()),
        ("albedo", rgb()),
        ("stroke-id", vec!["id".into()]),
        ("base", rgb()),
    ]
    .into_iter()
    .map(|(name, channels)| (name.to_string(), channels, zip))
    .collect();
    assert_eq!(parts(&dir.join("single/s.exr")), expected);
    // Each part holds what the AOV's own file holds.
    std::fs::create_dir(dir.join("separate")).unwrap();
    run("separate/s.exr", &[]);
    let single = read_all_flat_layers_from_file(dir.join("single/s.exr")).unwrap();
    let part = |name: &str| {
        let layer = single
            .layer_data
            .iter()
            .find(|l| l.attributes.layer_name.as_ref().is_some_and(|n| n == name));
        layer.unwrap().channel_data.list.clone()
    };
    let depth = &part("depth")[0].sample_data;
    assert_eq!(*depth, channel(&dir.join("separate/s.depth.exr"), "Z"));
    assert_eq!(
        part("stroke-id")[0].sample_data,
        channel(&dir.join("separate/s.stroke-id.exr"), "id")
    );
    let beauty = &part("beauty")[2];
    assert_eq!(beauty.sample_data, channel(&dir.join("separate/s.exr"), "R"));
}

#[test]
fn a_turntable_of_single_aov_files_resumes_without_separate_files() {
    let dir = common::scratch("aov-single-turntable");
    let sphere = common::uv_sphere(&dir, 24, 48);
    let pattern = dir.join("frames/t.#.exr");
    let run = |extra: &[&str]| {
        let done = Command::new(env!("CARGO_BIN_EXE_impasto"))
            .arg("turntable")
            .arg(&sphere)
            .args(["--frames", "2", "--width", "64", "--height", "80", "--aov", "depth"])
            .args(["--aov-file", "single", "--linear", "-o"])
            .arg(&pattern)
            .args(extra)
            .output()
            .unwrap();
        assert!(done.status.success(), "{}", String::from_utf8_lossy(&done.stderr));
        String::from_utf8_lossy(&done.stderr).into_owned()
    };
    run(&["-q"]);
    assert_eq!(
        common::names(&dir.join("frames")),
        ["t.1.exr", "t.1.json", "t.2.exr", "t.2.json"]
    );
    let names_of = |f: &str| {
        parts(&dir.join("frames").join(f))
            .into_iter()
            .map(|p| p.0)
            .collect::<Vec<_>>()
    };
    assert_eq!(names_of("t.2.exr"), ["beauty", "depth"]);
    let summary = run(&["--resume"]);
    assert!(summary.contains("0 rendered (2 kept"), "{summary}");
}
