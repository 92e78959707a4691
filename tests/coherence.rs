//! The coherence metric on sequences of the default portrait written through the library: the
//! same frame twice, small turns, a camera that follows the turn, unrelated views, a sidecar
//! that lies about the motion, and broken frames.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

use glam::{Mat4, Quat};
use impasto::camera::Camera;
use impasto::coherence::{Frames, PairMeasures, Report, measure};
use impasto::output::{self, BitDepth, Format};
use impasto::vocab::{Aov, AovFile};
use impasto::{FrameBuffers, FrameSpec, Scene, prepare, render_frame};

/// The files a frame `NAME.png` is written with.
const BESIDE: [&str; 5] = ["png", "json", "depth.exr", "stroke-id.exr", "base.png"];

/// The frames every test reads, written once into `coherence-frames`: `turn.0000`–`turn.0002`
/// turn the object 0°, 3° and 6° about the up axis; `far` turns it 90°; `follow` turns it 3° and
/// the camera with it, the same picture as `turn.0000` through other matrices. 320 × 400 is the
/// smallest size with 100 or more strokes of 20 pixels (174 on the first frame).
fn frames() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let dir = common::scratch("coherence-frames");
        let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/portrait.toml");
        let model = prepare(
            &Scene::load(&scene, &["width=320".into(), "height=400".into()]).unwrap(),
            &|_| {},
        )
        .unwrap();
        let mut buffers = FrameBuffers::default();
        let turned = |degrees: f32| Mat4::from_axis_angle(model.geometry().up, degrees.to_radians());
        let camera = model.frame_spec().camera;
        let turn = Quat::from_axis_angle(model.geometry().up, 3f32.to_radians());
        let following = Camera {
            eye: turn * camera.eye,
            target: turn * camera.target,
            up: turn * camera.up,
            ..camera
        };
        for (name, object, camera) in [
            ("turn.0000", turned(0.0), camera),
            ("turn.0001", turned(3.0), camera),
            ("turn.0002", turned(6.0), camera),
            ("far", turned(90.0), camera),
            ("follow", turned(3.0), following),
        ] {
            let spec = FrameSpec {
                object,
                camera,
                ..model.frame_spec()
            };
            let frame = render_frame(
                &model,
                &impasto::check_frame(&model, &spec).expect("a paintable view"),
                &mut buffers,
            );
            let target = output::destination(&dir.join(format!("{name}.png")), &[Format::Png]).unwrap();
            let outputs = impasto::render::FrameOutputs {
                depth: BitDepth::Eight,
                aovs: vec![Aov::Depth, Aov::StrokeId, Aov::Base],
                aov_file: AovFile::Separate,
                linear: false,
            };
            impasto::render::write_frame(&model, &frame, &target, &outputs, None).unwrap();
        }
        dir
    })
}

/// A frame of `frames()`.
fn frame(name: &str) -> PathBuf {
    frames().join(format!("{name}.png"))
}

/// Copies the frame `name` of `frames()` with the files beside it into `dir` as `as_name`.
fn copy_frame(name: &str, dir: &Path, as_name: &str) -> PathBuf {
    for suffix in BESIDE {
        std::fs::copy(
            frames().join(format!("{name}.{suffix}")),
            dir.join(format!("{as_name}.{suffix}")),
        )
        .unwrap();
    }
    dir.join(format!("{as_name}.png"))
}

/// The one pair of measuring frames `a` then `b`.
fn pair(a: &Path, b: &Path) -> PairMeasures {
    let report = measure(&Frames::List(vec![a.to_path_buf(), b.to_path_buf()])).unwrap();
    assert_eq!(report.pairs.len(), 1);
    report.pairs[0].clone()
}

fn show(p: &PairMeasures) -> String {
    format!("{p:?}")
}

#[test]
fn a_frame_against_itself_has_no_difference_and_keeps_every_stroke() {
    let p = pair(&frame("turn.0000"), &frame("turn.0000"));
    assert!(p.surface_pixels > 20_000, "{}", show(&p));
    assert_eq!(p.covisible, Some(1.0), "{}", show(&p));
    assert!(p.painting.unwrap() < 1e-9 && p.base.unwrap() < 1e-9, "{}", show(&p));
    // The base does not change: there is no floor to compare the painting with.
    assert_eq!(p.ratio, None);
    assert_eq!((p.same_stroke, p.strokes_kept), (Some(1.0), Some(1.0)), "{}", show(&p));
    assert!(p.strokes >= 100, "{}", show(&p));
}

#[test]
fn a_camera_that_follows_the_turn_sees_the_painting_still() {
    // The object turns 3° and the camera with it: the same picture, through other matrices. The
    // warp has to undo both motions to land every pixel where it was.
    let p = pair(&frame("turn.0000"), &frame("follow"));
    assert!(p.covisible.unwrap() > 0.999, "{}", show(&p));
    assert!(p.painting.unwrap() < 1e-3 && p.base.unwrap() < 1e-3, "{}", show(&p));
    assert!(p.same_stroke.unwrap() > 0.999, "{}", show(&p));
    // Measured against the camera alone (the object matrix of frame 0), the turn shows.
    let dir = common::scratch("coherence-follow-unturned");
    let lying = copy_frame("follow", &dir, "follow");
    set_model(&lying, &frame("turn.0000"));
    let q = pair(&frame("turn.0000"), &lying);
    assert!(
        q.same_stroke.unwrap() < 0.5 && q.painting.unwrap() > 0.02,
        "{}",
        show(&q)
    );
}

#[test]
fn a_small_turn_keeps_most_strokes_and_reports_its_ratio_consistently() {
    let report = measure(&Frames::Pattern(frames().join("turn.####.png"))).unwrap();
    let names: Vec<(&str, &str)> = report.pairs.iter().map(|p| (p.from.as_str(), p.to.as_str())).collect();
    assert_eq!(names, [("0000", "0001"), ("0001", "0002")]);
    for p in &report.pairs {
        assert!(p.covisible.unwrap() > 0.95, "{}", show(p));
        assert!(p.same_stroke.unwrap() > 0.5, "{}", show(p));
        assert!(p.strokes_kept.unwrap() > 0.9, "{}", show(p));
        let (painting, base) = (p.painting.unwrap(), p.base.unwrap());
        assert!(base > 0.002 && painting > base, "{}", show(p));
        assert_eq!(p.ratio, Some(painting / base));
    }
    // Two pairs: the median is their mean, the worst their larger difference or smaller share.
    let [a, b] = [&report.pairs[0], &report.pairs[1]];
    let mean = |f: fn(&PairMeasures) -> Option<f64>| 0.5 * (f(a).unwrap() + f(b).unwrap());
    assert_eq!(report.median.painting, Some(mean(|p| p.painting)));
    assert_eq!(report.mean.ratio, Some(mean(|p| p.ratio)));
    assert_eq!(report.worst.ratio, Some(a.ratio.unwrap().max(b.ratio.unwrap())));
    assert_eq!(
        report.worst.same_stroke,
        Some(a.same_stroke.unwrap().min(b.same_stroke.unwrap()))
    );
    // Measured through the motion, the turn keeps far more strokes than without it.
    let dir = common::scratch("coherence-turn-unturned");
    let lying = copy_frame("turn.0001", &dir, "turn");
    set_model(&lying, &frame("turn.0000"));
    let unwarped = pair(&frame("turn.0000"), &lying);
    assert!(
        unwarped.same_stroke.unwrap() < a.same_stroke.unwrap() - 0.2,
        "{} vs {}",
        show(&unwarped),
        show(a)
    );
}

#[test]
fn views_a_quarter_turn_apart_share_little() {
    let p = pair(&frame("turn.0000"), &frame("far"));
    let near = pair(&frame("turn.0000"), &frame("turn.0001"));
    assert!(p.covisible.unwrap() < 0.6, "{}", show(&p));
    assert!(
        p.strokes_kept.unwrap() < near.strokes_kept.unwrap() - 0.2,
        "{} vs {}",
        show(&p),
        show(&near)
    );
}

#[test]
fn sixteen_bit_frames_measure_as_their_eight_bit_values() {
    let dir = common::scratch("coherence-16-bit");
    let deep: Vec<PathBuf> = ["turn.0000", "turn.0001"]
        .iter()
        .map(|name| {
            let png = copy_frame(name, &dir, name);
            for file in [png.clone(), output::beside(&png, "base.png")] {
                let eight = image::open(&file).unwrap().into_rgb8();
                let sixteen =
                    image::ImageBuffer::<image::Rgb<u16>, _>::from_fn(eight.width(), eight.height(), |x, y| {
                        image::Rgb(eight.get_pixel(x, y).0.map(|v| v as u16 * 257))
                    });
                sixteen.save(&file).unwrap();
            }
            png
        })
        .collect();
    assert_eq!(image::open(&deep[0]).unwrap().color(), image::ColorType::Rgb16);
    let (a, b) = (pair(&frame("turn.0000"), &frame("turn.0001")), pair(&deep[0], &deep[1]));
    assert!(
        (a.painting.unwrap() - b.painting.unwrap()).abs() < 1e-6,
        "{} vs {}",
        show(&a),
        show(&b)
    );
    assert!(
        (a.base.unwrap() - b.base.unwrap()).abs() < 1e-6,
        "{} vs {}",
        show(&a),
        show(&b)
    );
    assert_eq!((a.covisible, a.same_stroke), (b.covisible, b.same_stroke));
}

/// Rewrites the sidecar of frame `path` to carry the object matrices of frame `from`.
fn set_model(path: &Path, from: &Path) {
    let read = |p: &Path| -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(output::beside(p, "json")).unwrap()).unwrap()
    };
    let mut sidecar = read(path);
    sidecar["objects"] = read(from)["objects"].clone();
    std::fs::write(output::beside(path, "json"), sidecar.to_string()).unwrap();
}

/// The error measuring the frames `a` then `b` gives.
fn error(a: &Path, b: &Path) -> String {
    measure(&Frames::List(vec![a.to_path_buf(), b.to_path_buf()]))
        .unwrap_err()
        .to_string()
}

#[test]
fn broken_frames_are_refused_naming_the_file() {
    let dir = common::scratch("coherence-broken");
    let good = copy_frame("turn.0000", &dir, "good");
    let broken = |name: &str| copy_frame("turn.0001", &dir, name);

    let no_depth = broken("no-depth");
    std::fs::remove_file(dir.join("no-depth.depth.exr")).unwrap();
    let e = error(&good, &no_depth);
    assert!(
        e.starts_with(&format!("{}: missing", dir.join("no-depth.depth.exr").display())),
        "{e}"
    );
    assert!(
        e.contains("`depth` AOV") && e.contains("--aov depth,stroke-id,base"),
        "{e}"
    );

    let no_sidecar = broken("no-sidecar");
    std::fs::remove_file(dir.join("no-sidecar.json")).unwrap();
    let e = error(&good, &no_sidecar);
    assert!(
        e.starts_with(&format!("{}: missing", dir.join("no-sidecar.json").display())),
        "{e}"
    );

    let cut = broken("cut");
    let text = std::fs::read_to_string(dir.join("cut.json")).unwrap();
    std::fs::write(dir.join("cut.json"), &text[..text.len() / 2]).unwrap();
    let e = error(&good, &cut);
    assert!(
        e.starts_with(&format!("{}: ", dir.join("cut.json").display())) && e.contains("line"),
        "{e}"
    );

    let no_view = broken("no-view");
    let mut sidecar: serde_json::Value = serde_json::from_str(&text).unwrap();
    sidecar.as_object_mut().unwrap().remove("view");
    std::fs::write(dir.join("no-view.json"), sidecar.to_string()).unwrap();
    let e = error(&good, &no_view);
    assert!(e.contains("no-view.json") && e.contains("missing field `view`"), "{e}");

    let flat = broken("flat");
    sidecar = serde_json::from_str(&text).unwrap();
    sidecar["objects"][0]["model"] = serde_json::json!(vec![0.0; 16]);
    std::fs::write(dir.join("flat.json"), sidecar.to_string()).unwrap();
    let e = error(&good, &flat);
    assert!(
        e.contains("flat.json") && e.contains("`objects[0].model`: cannot be inverted"),
        "{e}"
    );

    // The depth AOV where the stroke ids go: the channel is named.
    let swapped = broken("swapped");
    std::fs::copy(dir.join("swapped.depth.exr"), dir.join("swapped.stroke-id.exr")).unwrap();
    let e = error(&good, &swapped);
    assert!(
        e.contains("swapped.stroke-id.exr") && e.contains("no channel `id` (it has: Z)"),
        "{e}"
    );

    // An AOV of another size: a frame of another render.
    let mixed = broken("mixed");
    let small = image::RgbImage::new(32, 40);
    small.save(dir.join("mixed.base.png")).unwrap();
    let e = error(&good, &mixed);
    assert!(
        e.contains("mixed.base.png: 32×40 pixels, but") && e.contains("320×400"),
        "{e}"
    );

    let garbage = broken("garbage");
    std::fs::write(dir.join("garbage.png"), b"not a png").unwrap();
    let e = error(&good, &garbage);
    assert!(
        e.starts_with(&format!("{}: not a readable PNG", dir.join("garbage.png").display())),
        "{e}"
    );
}

#[test]
fn bad_patterns_and_short_sequences_are_refused() {
    let e = measure(&Frames::Pattern(frames().join("turn.png")))
        .unwrap_err()
        .to_string();
    assert!(e.contains("turn.png: no `#`"), "{e}");
    let e = measure(&Frames::Pattern(frames().join("none.####.png")))
        .unwrap_err()
        .to_string();
    assert!(e.contains("none.####.png: no frame on disk matches it"), "{e}");
    let dir = common::scratch("coherence-one");
    copy_frame("turn.0000", &dir, "one.0007");
    let e = measure(&Frames::Pattern(dir.join("one.####.png")))
        .unwrap_err()
        .to_string();
    assert!(e.contains("only one frame") && e.contains("one.0007.png"), "{e}");
}

/// Runs `impasto coherence ARGS`.
fn run(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_impasto"))
        .arg("coherence")
        .args(args)
        .output()
        .unwrap()
}

#[test]
fn the_command_prints_a_table_or_json_and_fails_in_one_line() {
    let pattern = frames().join("turn.####.png");
    let pattern = pattern.to_str().unwrap();
    let table = run(&[pattern]);
    assert!(table.status.success(), "{}", String::from_utf8_lossy(&table.stderr));
    let text = String::from_utf8(table.stdout).unwrap();
    let rows: Vec<&str> = text
        .lines()
        .map(|l| l.split_whitespace().next().unwrap_or(""))
        .collect();
    assert_eq!(
        rows,
        [
            "frames", "0000", "0001", "median", "mean", "worst", "targets,", "painting", "same", "strokes"
        ],
        "{text}"
    );

    let json = run(&[pattern, "--json"]);
    assert!(json.status.success());
    let value: serde_json::Value = serde_json::from_slice(&json.stdout).unwrap();
    let report: Report = measure(&Frames::Pattern(pattern.into())).unwrap();
    assert_eq!(value["pairs"].as_array().unwrap().len(), 2);
    assert_eq!(value["median"]["same_stroke"].as_f64(), report.median.same_stroke);

    let missing = frames().join("absent.png");
    let failed = run(&[frame("turn.0000").to_str().unwrap(), missing.to_str().unwrap()]);
    let stderr = String::from_utf8(failed.stderr).unwrap();
    assert_eq!(failed.status.code(), Some(1));
    assert!(
        stderr.starts_with(&format!("error: {}", missing.display())) && stderr.lines().count() == 1,
        "{stderr}"
    );
}
