//! `impasto turntable`: numbered frames with sidecars, any range alone equal to the same frames
//! of a whole run, `--resume` completing an interrupted run with the same bytes, a GIF preview,
//! and clear errors for bad patterns and ranges. On the built-in head and on a real head scan
//! (`../shared/meshes/LeePerrySmith.glb`).

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

fn impasto() -> Command {
    Command::new(env!("CARGO_BIN_EXE_impasto"))
}

fn portrait() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/portrait.toml")
}

/// Runs `impasto turntable INPUT --frames 6 (small) ARGS`, expecting success.
fn turntable(input: &Path, pattern: &Path, args: &[&str]) {
    let out = impasto()
        .arg("turntable")
        .arg(input)
        .args(["--frames", "6", "--width", "96", "--height", "120", "-q", "-o"])
        .arg(pattern)
        .args(args)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
}

fn read(path: PathBuf) -> Vec<u8> {
    std::fs::read(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// A range rendered alone is the same bytes as those frames of the whole run, image and AOVs.
fn ranges_match_the_whole_run(input: &Path, name: &str) {
    let dir = common::scratch(name);
    let whole = dir.join("whole/t.##.png");
    turntable(input, &whole, &["--aov", "depth,stroke-id"]);
    for f in 1..=6 {
        for suffix in ["png", "depth.exr", "stroke-id.exr", "json"] {
            assert!(
                dir.join(format!("whole/t.{f:02}.{suffix}")).is_file(),
                "frame {f} {suffix}"
            );
        }
    }
    let alone = dir.join("alone/t.##.png");
    turntable(input, &alone, &["--aov", "depth,stroke-id", "--range", "4..5"]);
    assert!(!dir.join("alone/t.03.png").exists() && !dir.join("alone/t.06.png").exists());
    for f in [4, 5] {
        for suffix in ["png", "depth.exr", "stroke-id.exr"] {
            let file = format!("t.{f:02}.{suffix}");
            assert!(
                read(dir.join("whole").join(&file)) == read(dir.join("alone").join(&file)),
                "{file} differs"
            );
        }
    }
    // The frames differ: the model turns.
    assert_ne!(read(dir.join("whole/t.01.png")), read(dir.join("whole/t.02.png")));
    let sidecar: serde_json::Value = serde_json::from_slice(&read(dir.join("whole/t.04.json"))).unwrap();
    assert_eq!(sidecar["sequence"]["frame"], 4);
    assert_eq!(sidecar["sequence"]["angle"], 180.0);
}

#[test]
fn the_built_in_head_renders_any_range_alone_as_in_the_whole_run() {
    ranges_match_the_whole_run(&portrait(), "turntable-head");
}

#[test]
fn a_real_head_renders_any_range_alone_as_in_the_whole_run() {
    let Some(mesh) = common::mesh("LeePerrySmith.glb") else {
        return;
    };
    ranges_match_the_whole_run(&mesh, "turntable-lps");
}

#[test]
fn resume_completes_an_interrupted_run_with_the_same_bytes_and_redoes_stale_frames() {
    let dir = common::scratch("turntable-resume");
    let whole = dir.join("whole/t.#.png");
    turntable(&portrait(), &whole, &["--camera"]);
    // An interrupted run: frames 1..3 finished, frame 4's image written but not its sidecar.
    let part = dir.join("part/t.#.png");
    turntable(&portrait(), &part, &["--camera", "--range", "1..4"]);
    std::fs::remove_file(dir.join("part/t.4.json")).unwrap();
    // Frame 2 was rendered by another scene: its hash does not match.
    let stale = dir.join("part/t.2.json");
    let text = String::from_utf8(read(stale.clone())).unwrap();
    let hash = serde_json::from_str::<serde_json::Value>(&text).unwrap()["sequence"]["scene_hash"]
        .as_str()
        .unwrap()
        .to_string();
    std::fs::write(&stale, text.replace(&hash, "0000000000000000")).unwrap();
    let kept = std::fs::metadata(dir.join("part/t.1.png")).unwrap().modified().unwrap();
    turntable(&portrait(), &part, &["--camera", "--resume"]);
    for f in 1..=6 {
        let file = format!("t.{f}.png");
        assert!(
            read(dir.join("whole").join(&file)) == read(dir.join("part").join(&file)),
            "{file}"
        );
        assert!(dir.join(format!("part/t.{f}.json")).is_file());
    }
    let after = std::fs::metadata(dir.join("part/t.1.png")).unwrap().modified().unwrap();
    assert_eq!(kept, after, "a finished frame is not rendered again");
    let redone: serde_json::Value = serde_json::from_slice(&read(stale)).unwrap();
    assert_eq!(redone["sequence"]["scene_hash"], hash.as_str());
}

#[test]
fn the_gif_preview_holds_every_frame_rendered() {
    let dir = common::scratch("turntable-gif");
    let gif = dir.join("t.gif");
    let pattern = dir.join("t.###.png");
    turntable(
        &portrait(),
        &pattern,
        &["--range", "2..5", "--gif", gif.to_str().unwrap()],
    );
    let decoder =
        image::codecs::gif::GifDecoder::new(std::io::BufReader::new(std::fs::File::open(&gif).unwrap())).unwrap();
    let frames = image::AnimationDecoder::into_frames(decoder).collect_frames().unwrap();
    assert_eq!(frames.len(), 4);
    assert_eq!(frames[0].buffer().dimensions(), (96, 120));
}

#[test]
fn outputs_onto_inputs_or_one_another_are_refused_before_any_frame() {
    let dir = common::scratch("turntable-aliases");
    let frames = dir.join("frames");
    std::fs::create_dir(&frames).unwrap();
    // The GIF through a link onto frame 2; frame 3's sidecar a folder; frame 1 onto the brush.
    std::os::unix::fs::symlink("t.2.png", frames.join("g.gif")).unwrap();
    std::fs::create_dir(frames.join("t.3.json")).unwrap();
    let brush = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/corpus/brush-hb.png");
    std::fs::copy(&brush, dir.join("brush.png")).unwrap();
    std::os::unix::fs::symlink("../brush.png", frames.join("b.1.png")).unwrap();
    let brush_set = format!("layer.skin-base.brush={}", dir.join("brush.png").display());
    let cases: [(&str, Vec<&str>, &str); 3] = [
        (
            "t.#.png",
            vec!["--range", "1..2", "--gif", "frames/g.gif"],
            "is the same file as -o",
        ),
        ("t.#.png", vec![], "t.3.json: is a directory"),
        ("b.#.png", vec!["--set", &brush_set], "is the input"),
    ];
    for (pattern, extra, expected) in cases {
        let out = impasto()
            .arg("turntable")
            .arg(portrait())
            .args(["--frames", "3", "--width", "96", "--height", "120", "-q", "-o"])
            .arg(frames.join(pattern))
            .args(&extra)
            .current_dir(&dir)
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{pattern} {extra:?}: {stderr}");
        assert!(
            stderr.contains(expected) && stderr.lines().count() == 1,
            "{pattern} {extra:?}: {stderr}"
        );
    }
    let mut left: Vec<_> = std::fs::read_dir(&frames)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    left.sort();
    assert_eq!(left, ["b.1.png", "g.gif", "t.3.json"], "a frame was written");
    assert_eq!(
        std::fs::read(dir.join("brush.png")).unwrap(),
        std::fs::read(&brush).unwrap()
    );
}

#[test]
fn bad_patterns_ranges_and_counts_are_clear_errors() {
    let dir = common::scratch("turntable-errors");
    let cases: [(&str, &[&str], &str); 9] = [
        ("t.png", &[], "no `#` to stand for the frame number"),
        (
            "none/t.##.png",
            &["--frames", "6", "--set", "camera.fov=500"],
            "--set camera.fov=500: fov must be 1..120",
        ),
        (
            "t.#.png",
            &["--frames", "12"],
            "12 frames need 2 digits, the pattern has 1 `#`",
        ),
        (
            "new/t.##.png",
            &["--range", "5..3"],
            "--range 5..3: expected A..B with 1 ≤ A ≤ B ≤ 72",
        ),
        ("t.##.png", &["--range", "x"], "--range x: `x` is not a frame number"),
        ("t.##.png", &["--frames", "0"], "--frames 0: expected 1 to 10000 frames"),
        ("t.##.jpg", &[], "unsupported output format `.jpg`"),
        (
            "new/t.##.exr",
            &["--frames", "6", "--gif", "t.gif"],
            "--gif t.gif: the frames",
        ),
        // Checked before the model is loaded: the folder made for the frames goes again.
        (
            "new/t.##.png",
            &["--frames", "6", "--gif", "new/t.png"],
            "unsupported output format `.png`: expected .gif",
        ),
    ];
    for (name, extra, expected) in cases {
        let out = impasto()
            .arg("turntable")
            .arg(portrait())
            .args(["-q", "-o"])
            .arg(dir.join(name))
            .args(extra)
            .current_dir(&dir)
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{name} {extra:?}: {stderr}");
        assert!(
            stderr.contains(expected) && stderr.lines().count() == 1,
            "{name} {extra:?}: {stderr}"
        );
    }
    assert_eq!(
        std::fs::read_dir(&dir).unwrap().count(),
        0,
        "nothing written, no folder made"
    );
}
