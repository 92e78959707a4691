//! Budgets and model checks: work that would overrun is refused before it starts, and a model
//! placed or framed so that nothing would show is an error that says so.

mod common;

use std::path::Path;
use std::process::Command;
use std::time::{Duration, Instant};

/// Where `impasto ARGS` writes in `dir`: a PLY for `particles`, else a PNG.
fn output(dir: &Path, args: &[&str]) -> std::path::PathBuf {
    dir.join(if args[0] == "particles" { "out.ply" } else { "out.png" })
}

/// Runs `impasto ARGS -o OUTPUT` and returns (exit status, stderr, time taken).
fn run(dir: &Path, args: &[&str]) -> (Option<i32>, String, Duration) {
    let out = output(dir, args);
    let start = Instant::now();
    let result = Command::new(env!("CARGO_BIN_EXE_impasto"))
        .args(args)
        .arg("-o")
        .arg(&out)
        .output()
        .unwrap();
    let taken = start.elapsed();
    let err = String::from_utf8_lossy(&result.stderr).into_owned();
    assert!(!err.contains("panicked"), "{err}");
    (result.status.code(), err, taken)
}

fn assert_refused(dir: &Path, args: &[&str], expect: &[&str]) -> Duration {
    let (code, err, taken) = run(dir, args);
    assert_eq!(code, Some(1), "{args:?} should fail: {err}");
    assert_eq!(err.trim().lines().count(), 1, "one line: {err}");
    for e in expect {
        assert!(err.contains(e), "stderr should mention `{e}`: {err}");
    }
    assert!(!output(dir, args).exists());
    taken
}

/// A small scene on the built-in head with one layer, plus `extra` top-level tables.
fn scene(dir: &Path, name: &str, layer: &str, extra: &str) -> String {
    let path = dir.join(name);
    let text = format!(
        "width = 64\nheight = 80\n\n[[mesh]]\nbuiltin = \"head\"\n{extra}\n\n[[layer]]\nname = \"skin\"\nsize = 0.01\n{layer}\n"
    );
    std::fs::write(&path, text).unwrap();
    path.to_str().unwrap().to_string()
}

#[test]
fn runaway_counts_are_refused_at_once_with_layer_estimate_and_limit() {
    let dir = common::scratch("budget-counts");
    let tiny = scene(&dir, "tiny.toml", "spacing = 1e-12", "");
    let taken = assert_refused(
        &dir,
        &["render", "-q", &tiny],
        &["tiny.toml:11:1", "layer `skin`", "particles", "16,777,215"],
    );
    // Refused after loading the head, before the BVH, flow and seeding (which take seconds).
    assert!(taken < Duration::from_secs(30), "{taken:?}");
    let many = scene(&dir, "many.toml", "amount = 10000000", "");
    assert_refused(
        &dir,
        &["render", "-q", &many],
        &[
            "many.toml:11:1",
            "layer `skin`",
            "10,000,000",
            "4,000,000",
            "--max-particles",
        ],
    );
    let some = scene(&dir, "some.toml", "amount = 3000", "");
    assert_refused(
        &dir,
        &["render", "-q", "--max-particles", "2000", &some],
        &["some.toml", "3,000", "2,000"],
    );
    let (code, err, _) = run(&dir, &["render", "-q", &some]);
    assert_eq!(code, Some(0), "{err}");
}

#[test]
fn particles_command_bounds_its_flags() {
    let dir = common::scratch("budget-particles");
    let obj = dir.join("quad.obj");
    std::fs::write(&obj, "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3\nf 1 3 4\n").unwrap();
    let obj = obj.to_str().unwrap();
    assert_refused(
        &dir,
        &["particles", obj, "--spacing", "1e-9"],
        &["quad.obj", "--spacing", "particles"],
    );
    assert_refused(
        &dir,
        &["particles", obj, "--amount", "5000", "--max-particles", "1000"],
        &["quad.obj", "--amount", "5,000", "1,000"],
    );
}

#[test]
fn placements_that_break_f32_are_refused_naming_the_mesh() {
    let dir = common::scratch("budget-placement");
    let layer = "spacing = 0.02";
    // Each value is in its range; the mesh they place is not.
    let big = dir.join("big.obj");
    std::fs::write(&big, "v 0 0 0\nv 1e5 0 0\nv 0 1e5 0\nf 1 2 3\n").unwrap();
    let huge = dir.join("huge.toml");
    std::fs::write(
        &huge,
        "[[mesh]]\npath = \"big.obj\"\nscale = 1e6\n\n[[layer]]\nname = \"a\"\nspacing = 0.05\nsize = 0.05\n",
    )
    .unwrap();
    assert_refused(
        &dir,
        &["render", "-q", huge.to_str().unwrap()],
        &["huge.toml:1:1", "`big`", "from the origin"],
    );
    let far = scene(&dir, "far.toml", layer, "translate = [9e5, 0, 0]");
    assert_refused(&dir, &["render", "-q", &far], &["far.toml:4:1", "too small for f32"]);
    // A flat mesh cannot be fitted to a height along the axis it is flat in.
    let flat = dir.join("flat.obj");
    std::fs::write(&flat, "v 0 0 0\nv 1 0 0\nv 0 0 1\nf 1 2 3\n").unwrap();
    let flat_scene = dir.join("flat.toml");
    std::fs::write(
        &flat_scene,
        "[camera]\nup = \"y\"\n\n[[mesh]]\npath = \"flat.obj\"\nfit = 1\n\n[[layer]]\nname = \"a\"\nspacing = 0.05\nsize = 0.05\n",
    )
    .unwrap();
    assert_refused(
        &dir,
        &["render", "-q", flat_scene.to_str().unwrap()],
        &["flat.toml:6:1", "flat along the up axis"],
    );
}

#[test]
fn views_that_show_nothing_are_refused() {
    let dir = common::scratch("budget-view");
    let layer = "spacing = 0.02";
    let away = scene(
        &dir,
        "away.toml",
        layer,
        "[camera]\nposition = [0, 0, 1]\ntarget = [0, 0, 2]",
    );
    assert_refused(
        &dir,
        &["render", "-q", &away],
        &["away.toml", "camera", "no part of the model is in view"],
    );
    let along = scene(
        &dir,
        "along.toml",
        layer,
        "[camera]\nposition = [0, 2, 0]\ntarget = [0, 0, 0]",
    );
    assert_refused(&dir, &["render", "-q", &along], &["along.toml", "camera"]);
    // Two small parts a million units apart: framing both shrinks every stroke to a dot.
    let two = dir.join("two.obj");
    std::fs::write(
        &two,
        "o a\nv 0 0 0\nv 0.1 0 0\nv 0 0.1 0\nf 1 2 3\no b\nv 1000000 0 0\nv 1000000.1 0 0\nv 1000000 0.1 0\nf 4 5 6\n",
    )
    .unwrap();
    assert_refused(
        &dir,
        &["render", "-q", two.to_str().unwrap()],
        &["two.obj", "sub-pixel"],
    );
}

#[test]
fn strokes_too_large_to_paint_in_time_are_refused() {
    let dir = common::scratch("budget-paint");
    // 1 m strokes on a head: every one covers the image, 30k times over.
    let big = scene(&dir, "big.toml", "spacing = 0.005", "");
    assert_refused(
        &dir,
        &[
            "render",
            "-q",
            &big,
            "--width",
            "1024",
            "--height",
            "1280",
            "--set",
            "layer.skin.size=1",
        ],
        &["--set layer.skin.size=1", "pixels", "5e9", "layer `skin`"],
    );
}
