//! Colour by temperature and the face's details, measured on renders as a viewer would see them:
//! the lit side of a face is warmer (yellower, OKLab `b`) than its shadowed side, on the default
//! portrait and on a bare real head; a bare head's cheeks and nose are redder (OKLab `a`) than its
//! forehead, from the flesh's zones; the default portrait's eyes have a dark iris inside a lighter
//! white, and a catch light in the iris.

mod common;

use std::path::Path;

use glam::Vec3;
use impasto::color::to_oklab;
use impasto::measure::{face_crop, median};
use impasto::scene::Overrides;
use impasto::{Frame, FrameBuffers, Model, Scene, prepare, render_frame};

/// Renders `scene`'s own frame and hands the model and the frame to `take`.
fn render<R>(scene: &Scene, take: impl FnOnce(&Model, &Frame) -> R) -> R {
    let model = prepare(scene, &|_| {}).unwrap();
    let spec = model.frame_spec();
    let mut buffers = FrameBuffers::default();
    let frame = render_frame(
        &model,
        &impasto::check_frame(&model, &spec).expect("a paintable view"),
        &mut buffers,
    );
    take(&model, &frame)
}

fn portrait() -> Scene {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/portrait.toml");
    Scene::load(&path, &[]).unwrap()
}

/// The OKLab colours of the face's pixels ([`face_crop`]), with their rows.
fn face_pixels(model: &Model, frame: &Frame) -> Vec<(usize, Vec3)> {
    let w = frame.view.width as usize;
    face_crop(model, frame)
        .iter()
        .enumerate()
        .filter(|(_, inside)| **inside)
        .map(|(i, _)| (i / w, to_oklab(frame.image[i])))
        .collect()
}

/// The median OKLab `b` of the face's lightest and darkest thirds of pixels.
fn lit_and_shadow_b(model: &Model, frame: &Frame) -> (f32, f32) {
    let mut face: Vec<Vec3> = face_pixels(model, frame).into_iter().map(|(_, c)| c).collect();
    face.sort_by(|a, b| a.x.total_cmp(&b.x));
    let third = face.len() / 3;
    let b = |cs: &[Vec3]| median(cs.iter().map(|c| c.z));
    (b(&face[face.len() - third..]), b(&face[..third]))
}

/// How much yellower (OKLab `b`) a face's lit third is than its shadowed third, at least: the
/// 1887 grey felt hat's face measures 0.05 between its yellow lights and its red and blue shadows.
const WARM_OVER_COOL: f32 = 0.02;

#[test]
fn the_portraits_lights_are_warm_and_its_shadows_cool() {
    let (lit, shadow) = render(&portrait(), lit_and_shadow_b);
    eprintln!("portrait: lit b {lit:.4}, shadow b {shadow:.4}");
    assert!(
        lit >= shadow + WARM_OVER_COOL,
        "the portrait's lit face b {lit:.4}, its shadow's {shadow:.4}: not warmer by {WARM_OVER_COOL}"
    );
}

#[test]
fn a_bare_heads_lights_are_warm_and_its_shadows_cool() {
    let Some(mesh) = common::mesh("LeePerrySmith.glb") else {
        return;
    };
    let scene = Scene::for_mesh(&mesh, &Overrides::default()).unwrap();
    let (lit, shadow) = render(&scene, lit_and_shadow_b);
    eprintln!("LeePerrySmith.glb: lit b {lit:.4}, shadow b {shadow:.4}");
    assert!(
        lit >= shadow + WARM_OVER_COOL,
        "LeePerrySmith.glb's lit face b {lit:.4}, its shadow's {shadow:.4}: not warmer by {WARM_OVER_COOL}"
    );
}

/// On bare real heads the face's lower rows (the cheeks, the nose and the mouth: the crop's
/// bottom 40%) are redder than its forehead (the crop's top 30%), by this much OKLab `a` at least.
const CHEEKS_OVER_FOREHEAD: f32 = 0.003;

#[test]
fn a_bare_heads_cheeks_and_nose_are_redder_than_its_forehead() {
    for name in ["LeePerrySmith.glb", "snowden.obj"] {
        let Some(mesh) = common::mesh(name) else {
            return;
        };
        let scene = Scene::for_mesh(&mesh, &Overrides::default()).unwrap();
        let (forehead, cheeks) = render(&scene, |model, frame| {
            let face = face_pixels(model, frame);
            let top = face.iter().map(|(y, _)| *y).min().unwrap() as f32;
            let bottom = face.iter().map(|(y, _)| *y).max().unwrap() as f32;
            let at = |y: usize| (y as f32 - top) / (bottom - top).max(1.0);
            let a = |keep: &dyn Fn(f32) -> bool| median(face.iter().filter(|(y, _)| keep(at(*y))).map(|(_, c)| c.y));
            (a(&|t| t <= 0.3), a(&|t| t >= 0.6))
        });
        eprintln!("{name}: forehead a {forehead:.4}, cheeks and nose a {cheeks:.4}");
        assert!(
            cheeks >= forehead + CHEEKS_OVER_FOREHEAD,
            "{name}: the cheeks and nose have a {cheeks:.4}, the forehead {forehead:.4}: not redder by {CHEEKS_OVER_FOREHEAD}"
        );
    }
}

/// The default portrait's eyes: within 16° of the front (the iris, 23°–27° wide on the built-in head)
/// the median luminance is under half that of the white round it (30°–60°), and inside 27° a
/// cluster of at least 4 pixels is lighter than the white's 90th percentile.
#[test]
fn the_portraits_eyes_have_a_dark_iris_and_a_catch_light() {
    render(&portrait(), |model, frame| {
        let view = frame.view;
        let w = view.width as usize;
        let lum = |c: Vec3| c.dot(Vec3::new(0.2126, 0.7152, 0.0722));
        for eye in ["eye_left", "eye_right"] {
            let part = model
                .geometry()
                .surface
                .parts
                .iter()
                .position(|p| p.name == eye)
                .unwrap() as u32
                + 1;
            let angle = |i: usize| view.normal[i].dot(Vec3::Z).clamp(-1.0, 1.0).acos().to_degrees();
            let on_eye: Vec<usize> = (0..view.part.len()).filter(|&i| view.part[i] == part).collect();
            let region = |lo: f32, hi: f32| -> Vec<f32> {
                on_eye
                    .iter()
                    .filter(|&&i| (lo..hi).contains(&angle(i)))
                    .map(|&i| lum(frame.image[i]))
                    .collect()
            };
            let (iris, white) = (region(0.0, 16.0), region(30.0, 60.0));
            assert!(
                iris.len() > 20 && white.len() > 20,
                "{eye}: {} iris and {} white pixels",
                iris.len(),
                white.len()
            );
            let (iris_median, white_median) = (median(iris.iter().copied()), median(white.iter().copied()));
            let bright = 1.5 * white_median;
            // The largest 4-connected cluster of pixels in the iris's 27° lighter than `bright`.
            let lit: Vec<bool> = (0..view.part.len())
                .map(|i| view.part[i] == part && angle(i) < 27.0 && lum(frame.image[i]) > bright)
                .collect();
            let mut seen = vec![false; lit.len()];
            let mut largest = 0;
            for start in 0..lit.len() {
                if !lit[start] || seen[start] {
                    continue;
                }
                let (mut stack, mut size) = (vec![start], 0);
                seen[start] = true;
                while let Some(i) = stack.pop() {
                    size += 1;
                    let (x, y) = (i % w, i / w);
                    let near = [
                        (x > 0).then(|| i - 1),
                        (x + 1 < w).then(|| i + 1),
                        (y > 0).then(|| i - w),
                        Some(i + w),
                    ];
                    for j in near.into_iter().flatten().filter(|&j| j < lit.len()) {
                        if lit[j] && !seen[j] {
                            seen[j] = true;
                            stack.push(j);
                        }
                    }
                }
                largest = largest.max(size);
            }
            eprintln!("{eye}: iris {iris_median:.4}, white {white_median:.4}, catch light {largest} px");
            assert!(
                iris_median < 0.5 * white_median,
                "{eye}: the iris's median luminance {iris_median:.4} is not under half the white's {white_median:.4}"
            );
            assert!(largest >= 4, "{eye}: the largest catch-light cluster is {largest} px");
        }
    });
}
