//! `impasto flowmap`: the flow field baked into UV space. On a cylinder, whose least curvature runs
//! along its axis, the map points along v (and across with curvature-max), one sign per chart.

mod common;

use std::path::Path;
use std::process::Command;

use impasto::render::inspect;
use impasto::uvmaps::bake::bake_flow;
use impasto::vocab::FlowMode;

/// An open cylinder (radius 1, height 3, axis +y) as OBJ with `segments` around and 12 rings; `u`
/// around, `v` up. With `split`, the UVs of each half go to their own chart (u 0..0.45 and
/// 0.55..1), joined in 3D but not in UV.
fn cylinder(path: &Path, segments: usize, split: bool) {
    let rings = 12;
    let mut obj = String::new();
    for j in 0..=rings {
        for i in 0..segments {
            let a = i as f32 / segments as f32 * std::f32::consts::TAU;
            obj += &format!("v {} {} {}\n", a.cos(), 3.0 * j as f32 / rings as f32, a.sin());
        }
    }
    // One UV column per segment edge; the split duplicates the middle column.
    let half = segments / 2;
    let u = |i: usize, second: bool| -> f32 {
        let s = i as f32 / segments as f32;
        if !split {
            s
        } else if second {
            0.55 + 0.9 * (s - 0.5)
        } else {
            0.9 * s
        }
    };
    let mut columns = Vec::new();
    for i in 0..=segments {
        columns.push((i, false));
    }
    if split {
        columns.retain(|&(i, _)| i <= half);
        columns.extend((half..=segments).map(|i| (i, true)));
    }
    for j in 0..=rings {
        for &(i, second) in &columns {
            obj += &format!("vt {} {}\n", u(i, second), j as f32 / rings as f32);
        }
    }
    let column_of = |i: usize, second: bool| columns.iter().position(|&c| c == (i, second)).unwrap();
    for j in 0..rings {
        for i in 0..segments {
            let second = split && i >= half;
            let (c0, c1) = (column_of(i, second), column_of(i + 1, second));
            let v = |i: usize, j: usize| j * segments + i % segments + 1;
            let t = |c: usize, j: usize| j * columns.len() + c + 1;
            let (a, b, c, d) = (
                (v(i, j), t(c0, j)),
                (v(i + 1, j), t(c1, j)),
                (v(i + 1, j + 1), t(c1, j + 1)),
                (v(i, j + 1), t(c0, j + 1)),
            );
            obj += &format!("f {}/{} {}/{} {}/{}\n", a.0, a.1, b.0, b.1, c.0, c.1);
            obj += &format!("f {}/{} {}/{} {}/{}\n", a.0, a.1, c.0, c.1, d.0, d.1);
        }
    }
    std::fs::write(path, obj).unwrap();
}

/// Decoded (x, y up) vectors of the covered texels (those not neutral).
fn vectors(rgb: &[u8]) -> Vec<(f32, f32)> {
    rgb.chunks_exact(3)
        .filter(|p| (p[0], p[1]) != (128, 128))
        .map(|p| (p[0] as f32 / 255.0 * 2.0 - 1.0, p[1] as f32 / 255.0 * 2.0 - 1.0))
        .collect()
}

/// `impasto flowmap MESH --size 128x64 EXTRA -o OUT`; whether it succeeded.
fn bake(mesh: &Path, out: &Path, extra: &[&str]) -> bool {
    Command::new(env!("CARGO_BIN_EXE_impasto"))
        .arg("flowmap")
        .arg(mesh)
        .args(["--size", "128x64"])
        .args(extra)
        .arg("-o")
        .arg(out)
        .status()
        .unwrap()
        .success()
}

#[test]
fn a_cylinder_bakes_along_its_axis_with_one_sign() {
    let dir = common::scratch("flowmap-cylinder");
    let mesh = dir.join("cylinder.obj");
    cylinder(&mesh, 48, false);
    let out = dir.join("flow.png");
    assert!(bake(&mesh, &out, &[]));
    let img = image::open(&out).unwrap().to_rgb8();
    assert_eq!(img.dimensions(), (128, 64));
    let v = vectors(img.as_raw());
    // The UVs cover the whole map.
    assert!(v.len() > 128 * 64 * 95 / 100, "{} covered", v.len());
    let along = v.iter().filter(|(x, y)| y.abs() > 0.95 && x.abs() < 0.3).count();
    assert!(along > v.len() * 95 / 100, "{along} of {} along the axis", v.len());
    let up = v.iter().filter(|(_, y)| *y > 0.0).count();
    assert!(up > v.len() * 99 / 100, "{up} of {} point up: the sign flips", v.len());
    // Around the cylinder: across the map.
    assert!(bake(&mesh, &out, &["--mode", "curvature-max"]));
    let v = vectors(image::open(&out).unwrap().to_rgb8().as_raw());
    let across = v.iter().filter(|(x, _)| x.abs() > 0.95).count();
    assert!(across > v.len() * 95 / 100, "{across} of {} across", v.len());
    let right = v.iter().filter(|(x, _)| *x > 0.0).count();
    assert!(right > v.len() * 99 / 100, "{right} of {} point right", v.len());
}

#[test]
fn each_chart_gets_its_own_consistent_sign_and_padding() {
    let dir = common::scratch("flowmap-charts");
    let mesh = dir.join("split.obj");
    cylinder(&mesh, 48, true);
    let (surface, field) = inspect::mesh_flow(&mesh, FlowMode::CurvatureMin).unwrap();
    let baked = bake_flow(&surface, &field, 200, 40, 4);
    assert_eq!(baked.charts, 2);
    let column = |x: usize| -> Vec<(u8, u8)> {
        (0..40)
            .map(|y| (baked.rgb[(y * 200 + x) * 3], baked.rgb[(y * 200 + x) * 3 + 1]))
            .collect()
    };
    // Both charts point up (green high); the gap between them (u 0.45..0.55, texels 90..110) is
    // neutral except for 4 texels of padding each side.
    for x in [10, 80, 120, 190] {
        assert!(column(x).iter().all(|&(_, g)| g > 240), "column {x}: {:?}", column(x));
    }
    assert!(column(92).iter().all(|&(_, g)| g > 240), "padding missing at 92");
    assert!(
        column(100).iter().all(|&p| p == (128, 128)),
        "column 100: {:?}",
        column(100)
    );
}

#[test]
fn a_mesh_without_uvs_is_refused() {
    let dir = common::scratch("flowmap-no-uvs");
    let mesh = dir.join("tri.obj");
    std::fs::write(&mesh, "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 2 3\nf 1 3 4\nf 1 4 2\n").unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_impasto"))
        .args([
            "flowmap",
            mesh.to_str().unwrap(),
            "-o",
            dir.join("f.png").to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("tri.obj") && stderr.contains("no UVs"), "{stderr}");
    assert!(!dir.join("f.png").exists());
}

#[test]
fn guides_on_a_plane_bake_into_its_flow_map() {
    // The plane of scenes/plane-guides.toml with only its direction guide: every texel points
    // along (1, 0.3), y up, which holds the encoding's sign conventions end to end.
    let dir = common::scratch("flowmap-plane-guides");
    let scenes = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes");
    let scene = dir.join("plane.toml");
    let plane = scenes.join("plane/plane.obj");
    std::fs::write(
        &scene,
        format!(
            "[[mesh]]\npath = {:?}\n\n[[guide]]\ndirection = [1.0, 0.3, 0.0]\n\n[[layer]]\nname = \"paint\"\nsize = 0.02\namount = 100\n",
            plane.to_str().unwrap()
        ),
    )
    .unwrap();
    let out = dir.join("flow.png");
    assert!(bake(&scene, &out, &[]));
    let v = vectors(image::open(&out).unwrap().to_rgb8().as_raw());
    assert_eq!(v.len(), 128 * 64);
    let want = glam::Vec2::new(1.0, 0.3).normalize();
    // In texels of a 128 × 64 map the plane's y is stretched half as much as its x.
    let want = glam::Vec2::new(want.x * 128.0, want.y * 64.0).normalize();
    for (x, y) in &v {
        assert!((glam::Vec2::new(*x, *y) - want).length() < 0.03, "({x}, {y}) vs {want}");
    }
    // The committed scene bakes too.
    assert!(bake(&scenes.join("plane-guides.toml"), &dir.join("scene.png"), &[]));
}
