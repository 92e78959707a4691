//! `turntable --resume` keeps exactly the frames that are current. A scene that reads every kind of
//! input file (an OBJ, its material library and `map_Kd` texture, a glTF with its `.bin` buffer and
//! image, a brush PNG and its height map, a mask texture, a uv layer's pattern file and its maps,
//! an environment image) lists each of them in `resolve`'s inputs; a change to any of them, or to
//! `--depth`, re-renders every frame, and a damaged frame (0-byte, truncated, edited, the wrong
//! size, a missing AOV, a broken sidecar) is rendered again while the others are kept. Two renders
//! racing to one output leave an image and a sidecar from the same render.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::SystemTime;

mod common;

fn impasto() -> Command {
    Command::new(env!("CARGO_BIN_EXE_impasto"))
}

fn repo(path: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(path)
}

/// A triangle's glTF with its buffer in `tri.bin` and an image `skin.png` (decoded, though unused).
const TRIANGLE_GLTF: &str = r#"{
 "asset": {"version": "2.0"},
 "scene": 0,
 "scenes": [{"nodes": [0]}],
 "nodes": [{"mesh": 0, "translation": [0.0, 0.0, 0.05]}],
 "meshes": [{"name": "tri", "primitives": [{"attributes": {"POSITION": 0}, "indices": 1}]}],
 "accessors": [
  {"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3", "min": [0.0, 0.0, 0.0], "max": [0.3, 0.3, 0.0]},
  {"bufferView": 1, "componentType": 5123, "count": 3, "type": "SCALAR"}
 ],
 "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": 36}, {"buffer": 0, "byteOffset": 36, "byteLength": 6}],
 "buffers": [{"uri": "tri.bin", "byteLength": 44}],
 "images": [{"uri": "skin.png"}]
}"#;

/// The triangle's buffer, its second corner at `x` along the x axis.
fn triangle_bin(x: f32) -> Vec<u8> {
    let corners = [[0.0f32, 0.0, 0.0], [x, 0.0, 0.0], [0.0, 0.3, 0.0]];
    let mut bin: Vec<u8> = corners.iter().flatten().flat_map(|c| c.to_le_bytes()).collect();
    bin.extend([0u16, 1, 2].iter().flat_map(|i| i.to_le_bytes()));
    bin.extend([0, 0]);
    bin
}

/// A `size`² grey PNG whose value falls from `value` across it.
fn grey_png(path: &Path, size: u32, value: u8) {
    let image = image::GrayImage::from_fn(size, size, |x, y| {
        let d = (x as f32 - size as f32 / 2.0).hypot(y as f32 - size as f32 / 2.0) / (size as f32 / 2.0);
        image::Luma([(value as f32 * (1.0 - d).max(0.0)) as u8])
    });
    image.save(path).unwrap();
}

/// An RGB PNG of 64² in one colour.
fn colour_png(path: &Path, rgb: [u8; 3]) {
    image::RgbImage::from_pixel(64, 64, image::Rgb(rgb)).save(path).unwrap();
}

/// The scene's files in `dir`: the scene reads every kind of input file there is.
fn write_scene(dir: &Path) -> PathBuf {
    for file in [
        "plane-ground.obj",
        "plane-ground.mtl",
        "ground.png",
        "patches.png",
        "flow.png",
    ] {
        std::fs::copy(repo("scenes/plane").join(file), dir.join(file)).unwrap();
    }
    std::fs::write(dir.join("tri.gltf"), TRIANGLE_GLTF).unwrap();
    std::fs::write(dir.join("tri.bin"), triangle_bin(0.3)).unwrap();
    colour_png(&dir.join("skin.png"), [200, 150, 120]);
    colour_png(&dir.join("sky.png"), [180, 190, 220]);
    grey_png(&dir.join("dab.png"), 32, 255);
    grey_png(&dir.join("dab.height.png"), 32, 200);
    std::fs::write(
        dir.join("pattern.toml"),
        "size = [256, 256]\nseed = 3\n\n[[layer]]\nname = \"strokes\"\ncolor = \"#a07040\"\nflow = \"flow.png\"\nbrush = \"general-1\"\namount = 300\nstroke_size = 0.1\n",
    )
    .unwrap();
    let scene = r#"width = 64
height = 80
seed = 4
flesh = "off"

[camera]
position = [0.0, 0.0, 2.4]
target = [0.0, 0.0, 0.0]
fov = 30

[lighting.environment]
kind = "image"
image = "sky.png"

[canvas]
background = []

[[mesh]]
path = "plane-ground.obj"
parts = { "ground" = "uv" }

[[mesh]]
path = "tri.gltf"

[[layer]]
name = "pattern"
placement = "uv"
pattern = "pattern.toml"
parts = ["uv"]

[[layer]]
name = "strokes"
parts = ["uv"]
brush = "dab.png"
amount = 400
size = 0.08

[[layer.mask]]
texture = "patches.png"
"#;
    let path = dir.join("scene.toml");
    std::fs::write(&path, scene).unwrap();
    path
}

/// A fresh folder `name` holding the scene's files, and the scene's path.
fn fixture(name: &str) -> (PathBuf, PathBuf) {
    let dir = common::scratch(name);
    let scene = write_scene(&dir);
    (dir, scene)
}

#[test]
fn resolve_lists_every_file_it_reads_an_absent_height_map_included() {
    let (dir, scene_path) = fixture("resume-inputs");
    let scene = impasto::Scene::load(&scene_path, &["layer.strokes.brush=general".into()]).unwrap();
    // With the catalogue's brush, dab.png is not read.
    let catalogue = impasto::render::resolve_within(&scene, &Default::default(), &|_| {}).unwrap();
    assert!(!catalogue.inputs().paths().any(|p| p.ends_with("dab.png")));
    let scene = impasto::Scene::load(&scene_path, &[]).unwrap();
    let resolved = impasto::render::resolve_within(&scene, &Default::default(), &|_| {}).unwrap();
    let names: Vec<String> = resolved
        .inputs()
        .paths()
        .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    for file in [
        "scene.toml",
        "plane-ground.obj",
        "plane-ground.mtl",
        "ground.png",
        "tri.gltf",
        "tri.bin",
        "skin.png",
        "pattern.toml",
        "flow.png",
        "dab.png",
        "dab.height.png",
        "patches.png",
        "sky.png",
    ] {
        assert!(
            names.iter().any(|n| n == file),
            "{file} is not among the inputs {names:?}"
        );
    }
    // Each is listed once, with the checksum of its bytes.
    let mut unique = names.clone();
    unique.sort();
    unique.dedup();
    assert_eq!(unique.len(), names.len(), "{names:?}");
    let obj = resolved
        .inputs()
        .files()
        .iter()
        .find(|f| f.path.ends_with("plane-ground.obj"))
        .unwrap();
    let bytes = std::fs::read(dir.join("plane-ground.obj")).unwrap();
    assert_eq!(obj.checksum, Some(impasto::input::checksum_hex(&bytes)));
    // Without its height map the brush's height map is still listed, as absent: adding one
    // changes the render.
    std::fs::remove_file(dir.join("dab.height.png")).unwrap();
    let resolved = impasto::render::resolve_within(&scene, &Default::default(), &|_| {}).unwrap();
    let height = resolved
        .inputs()
        .files()
        .iter()
        .find(|f| f.path.ends_with("dab.height.png"));
    assert_eq!(height.map(|f| f.checksum.clone()), Some(None));
}

/// `impasto turntable` of `scene`: 8 frames, 1 and 2 of them, with the depth AOV, then `extra`.
fn turntable(scene: &Path, pattern: &Path, extra: &[&str]) -> Output {
    let out = impasto()
        .arg("turntable")
        .arg(scene)
        .args(["--frames", "8", "--aov", "depth", "-o"])
        .arg(pattern)
        .args(extra)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    out
}

/// The summary line's counts with `--resume`: frames rendered, kept, and re-rendered over stale ones.
fn counts(out: &Output) -> (usize, usize, usize) {
    let text = String::from_utf8_lossy(&out.stderr);
    let line = text
        .lines()
        .find(|l| l.contains(" rendered"))
        .unwrap_or_else(|| panic!("{text}"));
    let number_before = |word: &str| -> usize {
        let at = line.find(word).unwrap_or_else(|| panic!("no `{word}` in {line}"));
        line[..at]
            .split_whitespace()
            .last()
            .unwrap()
            .trim_start_matches('(')
            .parse()
            .unwrap()
    };
    (
        number_before(" rendered"),
        number_before(" kept"),
        number_before(" re-rendered"),
    )
}

/// A change to the scene's inputs: what it changes, and the change.
type Change = (&'static str, Box<dyn Fn()>);

fn modified(path: &Path) -> SystemTime {
    std::fs::metadata(path).unwrap().modified().unwrap()
}

#[test]
fn a_change_to_any_input_or_to_depth_renders_every_frame_again() {
    let (dir, scene) = fixture("resume-changes");
    std::fs::create_dir(dir.join("frames")).unwrap();
    let frames = dir.join("frames/t.#.png");
    let range = ["--range", "1..2", "--resume"];
    assert_eq!(counts(&turntable(&scene, &frames, &range)), (2, 0, 0));
    assert_eq!(
        counts(&turntable(&scene, &frames, &range)),
        (0, 2, 0),
        "nothing changed"
    );
    let recolour = |name: &str, rgb: [u8; 3]| {
        let path = dir.join(name);
        move || colour_png(&path, rgb)
    };
    let edit = |name: &str, from: &str, to: &str| {
        let path = dir.join(name);
        let (from, to) = (from.to_string(), to.to_string());
        move || {
            let text = std::fs::read_to_string(&path).unwrap();
            assert!(text.contains(&from), "{}: no `{from}`", path.display());
            std::fs::write(&path, text.replacen(&from, &to, 1)).unwrap();
        }
    };
    let changes: Vec<Change> = vec![
        ("the map_Kd texture", Box::new(recolour("ground.png", [90, 120, 60]))),
        (
            "the .mtl",
            Box::new(edit("plane-ground.mtl", "Kd 1 1 1", "Kd 0.8 0.9 1")),
        ),
        ("the glTF's image", Box::new(recolour("skin.png", [20, 30, 40]))),
        ("the glTF's .bin", {
            let bin = dir.join("tri.bin");
            Box::new(move || std::fs::write(&bin, triangle_bin(0.25)).unwrap())
        }),
        ("the environment image", Box::new(recolour("sky.png", [250, 200, 100]))),
        (
            "the pattern file",
            Box::new(edit("pattern.toml", "seed = 3", "seed = 5")),
        ),
        ("the pattern's flow map", {
            let flow = dir.join("flow.png");
            Box::new(move || {
                image::RgbImage::from_pixel(256, 256, image::Rgb([128, 255, 128]))
                    .save(&flow)
                    .unwrap()
            })
        }),
        ("the brush", {
            let brush = dir.join("dab.png");
            Box::new(move || grey_png(&brush, 32, 180))
        }),
        ("the brush's height map", {
            let height = dir.join("dab.height.png");
            Box::new(move || grey_png(&height, 32, 90))
        }),
        ("the brush's height map removed", {
            let height = dir.join("dab.height.png");
            Box::new(move || std::fs::remove_file(&height).unwrap())
        }),
        ("the mask texture", {
            let mask = dir.join("patches.png");
            Box::new(move || grey_png(&mask, 64, 255))
        }),
        (
            "the scene",
            Box::new(edit("scene.toml", "amount = 400", "amount = 300")),
        ),
    ];
    for (what, change) in &changes {
        let before = modified(&dir.join("frames/t.2.png"));
        change();
        assert_eq!(
            counts(&turntable(&scene, &frames, &range)),
            (2, 0, 2),
            "after a change to {what}"
        );
        assert_ne!(modified(&dir.join("frames/t.2.png")), before, "{what}");
        assert_eq!(counts(&turntable(&scene, &frames, &range)), (0, 2, 0), "{what}, again");
    }
    let depth = [&range[..], &["--depth", "16"]].concat();
    assert_eq!(counts(&turntable(&scene, &frames, &depth)), (2, 0, 2), "--depth 16");
    assert_eq!(
        counts(&turntable(&scene, &frames, &depth)),
        (0, 2, 0),
        "--depth 16, again"
    );
}

#[test]
fn a_damaged_frame_is_rendered_again_and_the_others_are_kept() {
    let (dir, scene) = fixture("resume-damage");
    let frames = dir.join("t.#.png");
    let file = |f: u32, suffix: &str| dir.join(format!("t.{f}.{suffix}"));
    let first = turntable(&scene, &frames, &["--range", "1..7"]);
    assert!(String::from_utf8_lossy(&first.stderr).contains("7 rendered,"));
    let originals: Vec<Vec<u8>> = (1..=7).map(|f| std::fs::read(file(f, "png")).unwrap()).collect();
    // 1: truncated; 2: 0 bytes; 3: one byte changed; 4: its AOV gone; 5: its sidecar broken;
    // 6: another frame's image, of another size, its checksum put in the sidecar; 7: untouched.
    let png = |f| file(f, "png");
    std::fs::write(png(1), &originals[0][..originals[0].len() / 2]).unwrap();
    std::fs::write(png(2), b"").unwrap();
    let mut edited = originals[2].clone();
    let last = edited.len() - 20;
    edited[last] ^= 1;
    std::fs::write(png(3), edited).unwrap();
    std::fs::remove_file(file(4, "depth.exr")).unwrap();
    std::fs::write(file(5, "json"), b"{\"sequence\": ").unwrap();
    let small = dir.join("small.png");
    colour_png(&small, [1, 2, 3]);
    let small_bytes = std::fs::read(&small).unwrap();
    std::fs::write(png(6), &small_bytes).unwrap();
    let sidecar = std::fs::read_to_string(file(6, "json")).unwrap();
    let old_sum = impasto::input::checksum_hex(&originals[5]);
    assert!(sidecar.contains(&old_sum), "{sidecar}");
    std::fs::write(
        file(6, "json"),
        sidecar.replace(&old_sum, &impasto::input::checksum_hex(&small_bytes)),
    )
    .unwrap();
    let kept = modified(&png(7));
    let resumed = turntable(&scene, &frames, &["--range", "1..7", "--resume"]);
    assert_eq!(counts(&resumed), (6, 1, 6));
    assert_eq!(modified(&png(7)), kept, "the current frame is kept");
    for f in 1..=7 {
        assert!(std::fs::read(png(f)).unwrap() == originals[f as usize - 1], "frame {f}");
        assert!(file(f, "depth.exr").is_file() && file(f, "json").is_file(), "frame {f}");
    }
}

#[test]
fn two_renders_of_a_scene_write_the_same_sidecar_bytes() {
    let (dir, scene) = fixture("resume-sidecar-bytes");
    let sidecars: Vec<Vec<u8>> = ["a.png", "b.png"]
        .iter()
        .map(|name| {
            let out = impasto()
                .arg("render")
                .arg(&scene)
                .args(["-q", "--aov", "depth", "-o"])
                .arg(dir.join(name))
                .output()
                .unwrap();
            assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
            std::fs::read(dir.join(name).with_extension("json")).unwrap()
        })
        .collect();
    // The sidecars name their own files; apart from the names they are the same bytes.
    let b = String::from_utf8(sidecars[1].clone()).unwrap().replace("b.", "a.");
    assert!(
        sidecars[0] == b.as_bytes(),
        "{}\n{b}",
        String::from_utf8_lossy(&sidecars[0])
    );
}

#[test]
fn racing_renders_to_one_output_leave_an_image_and_its_own_sidecar() {
    let (dir, scene) = fixture("resume-race");
    let out = dir.join("out/x.png");
    std::fs::create_dir(dir.join("out")).unwrap();
    // Two renders that differ (seeds 1 and 2), 24 times at once to the same file.
    for round in 0..24 {
        let children: Vec<_> = ["1", "2"]
            .iter()
            .map(|seed| {
                impasto()
                    .arg("render")
                    .arg(&scene)
                    .args(["-q", "--threads", "1", "--seed", seed, "-o"])
                    .arg(&out)
                    .spawn()
                    .unwrap()
            })
            .collect();
        for mut child in children {
            assert!(child.wait().unwrap().success(), "round {round}");
        }
        let sidecar: serde_json::Value =
            serde_json::from_slice(&std::fs::read(out.with_extension("json")).unwrap()).unwrap();
        let image = std::fs::read(&out).unwrap();
        assert_eq!(
            sidecar["files"]["x.png"].as_str(),
            Some(impasto::input::checksum_hex(&image).as_str()),
            "round {round}: the image and the sidecar are from different renders"
        );
    }
    let left: Vec<_> = std::fs::read_dir(dir.join("out"))
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(left.len(), 2, "only x.png and x.json are left: {left:?}");
}

#[test]
fn temporaries_of_killed_runs_are_removed_and_those_of_live_ones_kept() {
    let (dir, scene) = fixture("resume-stale");
    // A pid that is no process: past the kernel's largest (4194304).
    let stale = dir.join(".impasto.4194305.0.tmp");
    let live = dir.join(format!(".impasto.{}.0.tmp", std::process::id()));
    let other = dir.join(".impasto.notes.txt");
    for file in [&stale, &live, &other] {
        std::fs::write(file, b"left").unwrap();
    }
    let out = impasto()
        .arg("render")
        .arg(&scene)
        .arg("-q")
        .arg("-o")
        .arg(dir.join("x.png"))
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(!stale.exists(), "the temporary of a gone process is removed");
    assert!(
        live.exists() && other.exists(),
        "a live process's temporary and other files stay"
    );
}
