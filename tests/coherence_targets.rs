//! The coherence targets of a turntable (issue 14) on the first frames of a 72-frame, 5°-a-frame
//! turntable at 480 × 600, rendered by the CLI and measured by the library: the painting's
//! motion-compensated difference at most twice the base render's plus 0.01, at least 80% of the
//! co-visible pixels keeping their stroke, at least 90% of the strokes kept. On the default
//! portrait, and on a real head from `../shared/meshes` rendered bare.

mod common;

use std::path::Path;
use std::process::Command;

use impasto::coherence::{Frames, measure};

/// Renders frames 1..=5 of the 72-frame turntable of `input` and checks the medians.
fn assert_turntable_holds_still(input: &Path, name: &str) {
    let dir = common::scratch(&format!("targets-{name}"));
    let pattern = dir.join("f.####.png");
    let out = Command::new(env!("CARGO_BIN_EXE_impasto"))
        .arg("turntable")
        .arg(input)
        .args(["--frames", "72", "--range", "1..5", "--width", "480", "--height", "600"])
        .args(["--aov", "depth,stroke-id,base", "-q", "-o"])
        .arg(&pattern)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let report = measure(&Frames::Pattern(pattern)).unwrap();
    let m = &report.median;
    let (painting, base) = (m.painting.unwrap(), m.base.unwrap());
    let (same, kept) = (m.same_stroke.unwrap(), m.strokes_kept.unwrap());
    eprintln!("{name}: painting {painting:.4}, base {base:.4}, same stroke {same:.3}, kept {kept:.3}");
    assert!(
        painting <= 2.0 * base + 0.01,
        "{name}: painting {painting:.4} against base {base:.4}"
    );
    assert!(
        same >= 0.8,
        "{name}: {same:.3} of the co-visible pixels keep their stroke"
    );
    assert!(kept >= 0.9, "{name}: {kept:.3} of the strokes kept");
}

#[test]
fn the_default_portraits_turntable_holds_still() {
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/portrait.toml");
    assert_turntable_holds_still(&scene, "portrait");
}

/// Needs `../shared/meshes/LeePerrySmith.glb`.
#[test]
fn a_bare_real_heads_turntable_holds_still() {
    let Some(mesh) = common::mesh("LeePerrySmith.glb") else {
        return;
    };
    assert_turntable_holds_still(&mesh, "lee-perry-smith");
}
