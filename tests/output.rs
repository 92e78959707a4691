//! What `impasto` does with what it finds at its output path (nothing, a file, a symlink, a FIFO,
//! a read-only file, a directory), the format the extension chooses, 16-bit PNGs against 8-bit
//! ones, and output bytes that do not depend on the thread count. Everything under scratch folders.

mod common;

use std::io::Read;
use std::os::unix::fs::{FileTypeExt, PermissionsExt};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// A UV sphere of 2,208 triangles: a bare mesh that renders in about a second, where the
/// built-in head's 527k triangles take ten.
fn sphere(dir: &Path) -> PathBuf {
    common::uv_sphere(dir, 24, 48)
}

fn impasto(args: &[&str], input: &Path, out: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_impasto"))
        .arg(args[0])
        .arg(input)
        .args(&args[1..])
        .arg("-o")
        .arg(out)
        .output()
        .unwrap()
}

/// Renders the sphere at 96 × 120 (`extra` flags added) and expects success.
fn render(input: &Path, out: &Path, extra: &[&str]) {
    render_at((96, 120), input, out, extra);
}

fn render_at((width, height): (u32, u32), input: &Path, out: &Path, extra: &[&str]) {
    let (width, height) = (width.to_string(), height.to_string());
    let mut args = vec!["render", "--width", &width, "--height", &height, "-q"];
    args.extend(extra);
    let run = impasto(&args, input, out);
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
}

/// Expects exit 1 with one error line holding every piece of `expected`.
fn assert_refused(run: &Output, expected: &[&str]) {
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert_eq!(run.status.code(), Some(1), "{stderr}");
    assert_eq!(stderr.lines().count(), 1, "{stderr}");
    for e in expected {
        assert!(stderr.contains(e), "expected `{e}` in: {stderr}");
    }
}

fn mkfifo(path: &Path) {
    let status = Command::new("mkfifo").arg(path).status().unwrap();
    assert!(status.success(), "mkfifo {}", path.display());
}

#[test]
fn unsupported_formats_are_refused_by_name_before_any_work() {
    let dir = common::scratch("output-formats");
    // The input does not exist: the output is checked first, so its error is the one reported.
    let missing = dir.join("missing.obj");
    for (cmd, out, expected) in [
        (
            "render",
            "x.jpg",
            "x.jpg: unsupported output format `.jpg`: expected .png or .exr",
        ),
        (
            "render",
            "x",
            "x: no extension to choose the output format by: expected .png or .exr",
        ),
        (
            "particles",
            "p.png",
            "p.png: unsupported output format `.png`: expected .ply",
        ),
        (
            "flow",
            "f.PNG",
            "f.PNG: unsupported output format `.PNG`: expected .ply",
        ),
    ] {
        assert_refused(&impasto(&[cmd], &missing, &dir.join(out)), &[expected]);
    }
    let input = sphere(&dir);
    assert_refused(
        &impasto(&["render", "--depth", "16"], &input, &dir.join("x.exr")),
        &["--depth 16", "x.exr is OpenEXR"],
    );
    assert_eq!(common::names(&dir), ["sphere.obj"]);
}

#[test]
fn exr_output_is_the_linear_image_before_tone_and_srgb() {
    let dir = common::scratch("output-exr");
    let input = sphere(&dir);
    render(&input, &dir.join("s.png"), &[]);
    render(&input, &dir.join("s.EXR"), &[]);
    let png = image::open(dir.join("s.png")).unwrap().to_rgb8();
    let exr = exr::prelude::read_all_flat_layers_from_file(dir.join("s.EXR")).unwrap();
    let layer = &exr.layer_data[0];
    assert_eq!((layer.size.0, layer.size.1), (96, 120));
    let mut worst = 0u8;
    for (k, name) in ["R", "G", "B"].into_iter().enumerate() {
        let channel = layer.channel_data.list.iter().find(|c| c.name == *name).unwrap();
        let exr::prelude::FlatSamples::F32(linear) = &channel.sample_data else {
            panic!("{name} is not a float channel");
        };
        assert!(linear.iter().any(|&v| v > 0.0) && linear.iter().all(|v| v.is_finite()));
        for (i, &v) in linear.iter().enumerate() {
            let srgb = impasto::srgb::from_linear(impasto::output::display(v));
            let eight = (srgb * 255.0 + 0.5) as u8;
            worst = worst.max(eight.abs_diff(png.as_raw()[i * 3 + k]));
        }
    }
    assert_eq!(worst, 0, "the PNG is the EXR toned and encoded as sRGB");
}

/// The compression of each part of the OpenEXR file at `path`.
fn exr_compressions(path: &Path) -> Vec<exr::compression::Compression> {
    let meta = exr::meta::MetaData::read_from_file(path, false).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    meta.headers.iter().map(|h| h.compression).collect()
}

#[test]
fn every_exr_is_zip_compressed() {
    let dir = common::scratch("output-exr-zip");
    let input = sphere(&dir);
    render(
        &input,
        &dir.join("s.exr"),
        &["--aov", "depth,height,normal,albedo,stroke-id"],
    );
    let exrs: Vec<String> = common::names(&dir)
        .into_iter()
        .filter(|n| n.ends_with(".exr"))
        .collect();
    assert_eq!(exrs.len(), 6, "{exrs:?}");
    for name in exrs {
        assert_eq!(
            exr_compressions(&dir.join(&name)),
            [exr::compression::Compression::ZIP16],
            "{name}"
        );
    }
}

#[test]
fn colour_pngs_are_tagged_srgb() {
    let dir = common::scratch("output-srgb");
    let input = sphere(&dir);
    render(&input, &dir.join("eight.png"), &["--aov", "base"]);
    render(&input, &dir.join("sixteen.png"), &["--depth", "16"]);
    for name in ["eight.png", "eight.base.png", "sixteen.png"] {
        assert!(common::tagged_srgb(&dir.join(name)), "{name} has no sRGB chunk");
    }
    // gAMA and cHRM say the same for readers that do not know sRGB: 1/2.2 and the sRGB primaries.
    let chunks = common::png_chunks(&std::fs::read(dir.join("eight.png")).unwrap());
    let data = |kind: &[u8; 4]| chunks.iter().find(|(k, _)| k == kind).map(|(_, d)| d.clone());
    assert_eq!(data(b"gAMA"), Some(45455u32.to_be_bytes().to_vec()));
    let chrm: Vec<u8> = [31270u32, 32900, 64000, 33000, 30000, 60000, 15000, 6000]
        .iter()
        .flat_map(|v| v.to_be_bytes())
        .collect();
    assert_eq!(data(b"cHRM"), Some(chrm));
}

/// The float channel `name` of the first part of the OpenEXR file at `path`.
fn exr_channel(path: &Path, name: &str) -> Vec<f32> {
    let image = exr::prelude::read_all_flat_layers_from_file(path).unwrap();
    let channel = image.layer_data[0].channel_data.list.iter().find(|c| c.name == *name);
    match channel.map(|c| &c.sample_data) {
        Some(exr::prelude::FlatSamples::F32(v)) => v.clone(),
        other => panic!("{}: {name} is {other:?}", path.display()),
    }
}

#[test]
fn linear_exr_is_the_image_before_the_grade() {
    let dir = common::scratch("output-linear");
    let input = sphere(&dir);
    render(&input, &dir.join("graded.exr"), &[]);
    render(&input, &dir.join("linear.exr"), &["--linear"]);
    let scene = impasto::Scene::for_mesh(&input, &impasto::scene::Overrides::default()).unwrap();
    let shader = impasto::prepare(&scene, &|_| {}).unwrap().look().shader;
    let pixels = |path: &Path| -> Vec<glam::Vec3> {
        let [r, g, b] = ["R", "G", "B"].map(|c| exr_channel(path, c));
        (0..r.len()).map(|i| glam::Vec3::new(r[i], g[i], b[i])).collect()
    };
    let (linear, graded) = (pixels(&dir.join("linear.exr")), pixels(&dir.join("graded.exr")));
    let mut regraded = linear.clone();
    impasto::impasto::grade(&mut regraded, &shader);
    assert!(regraded == graded, "grading the linear EXR gives the graded one");
    // The grade is no identity here (a tenth of the sphere's pixels move by more than 0.01), so
    // the equality above tells the two images apart.
    let moved = linear
        .iter()
        .zip(&graded)
        .filter(|(l, g)| (**l - **g).abs().max_element() > 0.01)
        .count();
    assert!(
        moved > linear.len() / 20,
        "{moved} of {} pixels moved by the grade",
        linear.len()
    );
}

#[test]
fn linear_and_a_single_aov_file_are_refused_for_a_png() {
    let dir = common::scratch("output-exr-only");
    let input = sphere(&dir);
    assert_refused(
        &impasto(&["render", "--linear"], &input, &dir.join("x.png")),
        &["--linear: ", "x.png is a PNG", "write -o NAME.exr"],
    );
    assert_refused(
        &impasto(
            &["render", "--aov", "depth", "--aov-file", "single"],
            &input,
            &dir.join("x.png"),
        ),
        &["--aov-file single: ", "x.png is a PNG", "write -o NAME.exr"],
    );
    let turntable = impasto(
        &["turntable", "--frames", "2", "--linear"],
        &input,
        &dir.join("f.#.png"),
    );
    assert_refused(&turntable, &["--linear: ", "f.1.png is a PNG"]);
    assert_eq!(common::names(&dir), ["sphere.obj"]);
}

#[test]
fn a_sixteen_bit_png_decodes_to_the_eight_bit_render() {
    let dir = common::scratch("output-16-bit");
    let input = sphere(&dir);
    render(&input, &dir.join("eight.png"), &[]);
    render(&input, &dir.join("sixteen.png"), &["--depth", "16"]);
    let eight = image::open(dir.join("eight.png")).unwrap();
    let sixteen = image::open(dir.join("sixteen.png")).unwrap();
    assert_eq!(sixteen.color(), image::ColorType::Rgb16);
    let (eight, sixteen) = (eight.to_rgb8().into_raw(), sixteen.to_rgb16().into_raw());
    assert_eq!(eight.len(), 96 * 120 * 3);
    let worst = eight
        .iter()
        .zip(&sixteen)
        .map(|(&a, &b)| (b as f32 / 65535.0 - a as f32 / 255.0).abs())
        .fold(0.0, f32::max);
    assert!(worst <= 1.5 / 255.0, "worst sample differs by {:.2}/255", worst * 255.0);
}

#[test]
fn every_output_file_is_the_same_bytes_with_one_thread_and_two() {
    let dir = common::scratch("output-threads");
    let input = sphere(&dir);
    let runs = ["one", "two"].map(|name| dir.join(name));
    for (run, threads) in runs.iter().zip(["1", "2"]) {
        std::fs::create_dir(run).unwrap();
        // 640 × 800 is 50 blocks of 16 lines per EXR: with the exr crate's completion order (then in
        // tiles of 64 px) three of the five EXRs differed between the two runs; at 96 × 120 all came
        // out the same.
        render_at(
            (640, 800),
            &input,
            &run.join("s.png"),
            &["--aov", "all", "--threads", threads],
        );
    }
    let files = common::names(&runs[0]);
    assert_eq!(
        files,
        [
            "s.albedo.exr",
            "s.base.png",
            "s.depth.exr",
            "s.height.exr",
            "s.json",
            "s.normal.exr",
            "s.png",
            "s.stroke-id.exr"
        ]
    );
    assert_eq!(common::names(&runs[1]), files);
    // The sidecar too: it holds no timings, so a render farm can compare it byte for byte.
    for name in &files {
        let [a, b] = runs.clone().map(|r| std::fs::read(r.join(name)).unwrap());
        assert!(a == b, "{name} differs between --threads 1 and --threads 2");
    }
    let sidecar: serde_json::Value = serde_json::from_slice(&std::fs::read(runs[0].join("s.json")).unwrap()).unwrap();
    assert!(sidecar.get("timings").is_none(), "{sidecar}");
}

#[test]
fn a_fifo_is_written_in_place_without_sidecars_and_stays_a_fifo() {
    let dir = common::scratch("output-fifo");
    let input = sphere(&dir);
    let fifo = dir.join("pipe");
    mkfifo(&fifo);
    // Held open for reading and writing, the FIFO never blocks the renderer's open, and the reader
    // sees the end once this handle and the renderer's are closed, whatever the renderer did.
    let hold = std::fs::OpenOptions::new().read(true).write(true).open(&fifo).unwrap();
    let reader = {
        let fifo = fifo.clone();
        std::thread::spawn(move || {
            let mut bytes = Vec::new();
            std::fs::File::open(fifo).unwrap().read_to_end(&mut bytes).unwrap();
            bytes
        })
    };
    // AOVs would go beside the FIFO: refused before rendering.
    assert_refused(
        &impasto(&["render", "--aov", "depth", "-q"], &input, &fifo),
        &["--aov depth", "pipe is not a regular file"],
    );
    render(&input, &fifo, &[]);
    drop(hold);
    let bytes = reader.join().unwrap();
    let png = image::load_from_memory_with_format(&bytes, image::ImageFormat::Png).unwrap();
    assert_eq!((png.width(), png.height()), (96, 120));
    assert!(std::fs::symlink_metadata(&fifo).unwrap().file_type().is_fifo());
    assert_eq!(
        common::names(&dir),
        ["pipe", "sphere.obj"],
        "no pipe.json beside the FIFO"
    );
}

#[test]
fn a_symlink_is_followed_and_its_target_replaced() {
    let dir = common::scratch("output-symlink");
    let input = sphere(&dir);
    std::fs::create_dir(dir.join("real")).unwrap();
    std::fs::write(dir.join("real/target.png"), b"old").unwrap();
    std::os::unix::fs::symlink("real/target.png", dir.join("one.png")).unwrap();
    std::os::unix::fs::symlink("one.png", dir.join("two.png")).unwrap();
    render(&input, &dir.join("two.png"), &[]);
    for link in ["one.png", "two.png"] {
        assert!(
            std::fs::symlink_metadata(dir.join(link))
                .unwrap()
                .file_type()
                .is_symlink()
        );
    }
    let png = image::open(dir.join("real/target.png")).unwrap();
    assert_eq!((png.width(), png.height()), (96, 120));
    assert_eq!(common::names(&dir.join("real")), ["target.png"]);
    // The brush catalogue goes through the same writer.
    std::fs::create_dir(dir.join("brushes")).unwrap();
    std::os::unix::fs::symlink("../real/general-1.png", dir.join("brushes/general-1.png")).unwrap();
    let run = Command::new(env!("CARGO_BIN_EXE_impasto"))
        .args(["brushes", "-o"])
        .arg(dir.join("brushes"))
        .output()
        .unwrap();
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    assert!(
        std::fs::symlink_metadata(dir.join("brushes/general-1.png"))
            .unwrap()
            .file_type()
            .is_symlink()
    );
    assert_eq!(image::open(dir.join("real/general-1.png")).unwrap().width(), 64);
}

#[test]
fn read_only_files_directories_and_missing_folders_are_refused_before_rendering() {
    let dir = common::scratch("output-refused");
    let input = sphere(&dir);
    let keep = |name: &str| {
        let path = dir.join(name);
        std::fs::write(&path, b"keep").unwrap();
        std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o444)).unwrap();
    };
    keep("ro.png");
    assert_refused(
        &impasto(&["render"], &input, &dir.join("ro.png")),
        &["ro.png: is read-only"],
    );
    keep("ro.ply");
    assert_refused(
        &impasto(&["particles"], &input, &dir.join("ro.ply")),
        &["ro.ply: is read-only"],
    );
    // A read-only sidecar stops the render before it starts, not after the PNG is written.
    keep("p.json");
    assert_refused(
        &impasto(&["render"], &input, &dir.join("p.png")),
        &["p.json: is read-only"],
    );
    keep("q.depth.exr");
    assert_refused(
        &impasto(&["render", "--aov", "depth"], &input, &dir.join("q.png")),
        &["q.depth.exr: is read-only"],
    );
    std::fs::create_dir(dir.join("d.png")).unwrap();
    assert_refused(
        &impasto(&["render"], &input, &dir.join("d.png")),
        &["d.png: is a directory"],
    );
    assert_refused(
        &impasto(&["flow"], &input, &dir.join("ro.ply/f.ply")),
        &["ro.ply/f.ply: cannot be created:", "ro.ply is not a folder"],
    );
    for name in ["ro.png", "ro.ply", "p.json", "q.depth.exr"] {
        assert_eq!(std::fs::read(dir.join(name)).unwrap(), b"keep", "{name}");
    }
    assert_eq!(
        common::names(&dir),
        ["d.png", "p.json", "q.depth.exr", "ro.ply", "ro.png", "sphere.obj"]
    );
}

#[test]
fn the_palette_flag_grades_a_bare_mesh_as_the_scene_key_does() {
    let dir = common::scratch("palette-flag");
    let input = sphere(&dir);
    let (plain, flag, key) = (dir.join("plain.png"), dir.join("flag.png"), dir.join("key.png"));
    render(&input, &plain, &[]);
    render(&input, &flag, &["--palette", "1887"]);
    render(&input, &key, &["--set", "palette=1887"]);
    let read = |p: &Path| std::fs::read(p).unwrap();
    assert_ne!(read(&plain), read(&flag), "--palette 1887 left the image as it was");
    assert_eq!(read(&flag), read(&key), "--palette 1887 and --set palette=1887 differ");
    let bad = impasto(&["render", "--palette", "1900"], &input, &dir.join("bad.png"));
    assert_refused(&bad, &["--palette", "1900", "1889, 1887"]);
    assert!(!dir.join("bad.png").exists());
}

#[test]
fn every_command_makes_the_missing_folders_of_its_output_and_a_failed_run_makes_none() {
    let dir = common::scratch("missing-folders");
    let input = sphere(&dir);
    for (command, out) in [
        (&["render", "--width", "96", "--height", "120", "-q"][..], "a/b/x.png"),
        (&["flow", "-q"], "c/d/f.ply"),
        (&["particles", "--amount", "1000", "-q"], "e/p.ply"),
    ] {
        let run = impasto(command, &input, &dir.join(out));
        assert!(
            run.status.success(),
            "{command:?}: {}",
            String::from_utf8_lossy(&run.stderr)
        );
        assert!(dir.join(out).is_file(), "{command:?} {out}");
    }
    let absent = dir.join("absent.obj");
    let run = impasto(&["render"], &absent, &dir.join("g/h/x.png"));
    assert_eq!(run.status.code(), Some(1));
    assert!(!dir.join("g").exists(), "a failed render made its output's folder");
}
