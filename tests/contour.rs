//! Contour lines follow the silhouette: on a sphere, whose outline is known, the contour layer's
//! strokes lie on the outline all the way round, and none stray into the disc or off it.

use std::path::{Path, PathBuf};

use glam::Vec2;
use impasto::{FrameBuffers, Scene, prepare, render_frame};

mod common;

/// A UV sphere of radius 1 at the origin, 48 rings of 96 segments.
fn sphere(dir: &Path) -> PathBuf {
    common::uv_sphere(dir, 48, 96)
}

#[test]
fn a_spheres_contour_strokes_lie_on_its_outline_all_the_way_round() {
    let dir = common::scratch("contour-sphere");
    sphere(&dir);
    let scene = dir.join("sphere.toml");
    std::fs::write(
        &scene,
        r##"seed = 5
width = 320
height = 320

[[mesh]]
path = "sphere.obj"

[[layer]]
name = "lines"
kind = "contour"
color = "#1c2f4a"
spacing = 0.02
size = 0.02
length = 8
"##,
    )
    .unwrap();
    let model = prepare(&Scene::load(&scene, &[]).unwrap(), &|_| {}).unwrap();
    let mut buffers = FrameBuffers::default();
    let frame = render_frame(
        &model,
        &impasto::check_frame(&model, &model.frame_spec()).expect("a paintable view"),
        &mut buffers,
    );
    let camera = frame.camera;
    let (lo, hi) = model.geometry().bounds;
    let (centre, radius) = ((lo + hi) * 0.5, (hi - lo).max_element() * 0.5);
    let to_centre = (centre - camera.eye).normalize();
    // A ray grazing the sphere makes this angle with the ray to its centre.
    let rim = (radius / centre.distance(camera.eye)).asin();
    let (centre_px, _) = camera.project(centre);
    let (w, h) = (camera.width as usize, camera.height as usize);
    let mut bins = [0u32; 72];
    let (mut lines, mut astray) = (0, 0);
    for y in 0..h {
        for x in 0..w {
            let id = frame.canvas.stroke_id[y * w + x];
            // Layer 0 is the contour layer; the backdrop's ids follow it.
            if id == 0 || (id - 1) >> 24 != 0 {
                continue;
            }
            lines += 1;
            let px = Vec2::new(x as f32 + 0.5, y as f32 + 0.5);
            let angle = camera.ray(px).angle_between(to_centre);
            // Within a stroke's width (0.02, 2% of the radius, a few pixels here) of the outline.
            let off = (angle - rim).abs() * camera.focal();
            if off > 6.0 {
                astray += 1;
            }
            let around = (px - centre_px).to_angle() + std::f32::consts::PI;
            bins[((around / std::f32::consts::TAU * 72.0) as usize).min(71)] += 1;
        }
    }
    assert!(lines > 500, "only {lines} contour pixels");
    assert!(
        astray * 50 < lines,
        "{astray} of {lines} contour pixels off the outline"
    );
    let covered = bins.iter().filter(|&&n| n > 0).count();
    assert!(
        covered >= 68,
        "contour strokes in {covered} of 72 sectors of the outline: {bins:?}"
    );
}
