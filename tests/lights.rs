//! The lighting presets light the face as their names say, measured as a viewer would on the
//! final image (`impasto::measure::face_light`): broad and short light opposite halves of the
//! face (left/right mean luminance ≤ 0.75 one way, ≥ 1.33 the other), back light leaves the face's
//! centre darker than its silhouette rim and than broad light does. On the built-in head and on
//! the real heads of `../shared/meshes` rendered bare with `--set lighting.preset=…`.

mod common;

use std::path::Path;

use impasto::measure::{self, FaceLight};
use impasto::scene::Overrides;
use impasto::{FrameBuffers, Model, Scene, prepare, render_frame};

/// Renders `model` under each preset (`scene` with `--set lighting.preset=…`) and measures its face.
fn under(model: &mut Model, scene: impl Fn(&str) -> Scene, presets: &[&str], name: &str) -> Vec<FaceLight> {
    presets
        .iter()
        .map(|p| {
            model.light_with(impasto::resolve::lighting(&scene(p)).unwrap());
            let spec = model.frame_spec();
            let mut buffers = FrameBuffers::default();
            let frame = render_frame(
                model,
                &impasto::check_frame(model, &spec).expect("a paintable view"),
                &mut buffers,
            );
            let light = measure::face_light(model, &frame);
            eprintln!(
                "{name} {p}: left/right {:.2} (left {:.0}, right {:.0}), centre {:.0}, rim {:.0}, ring {:.0}",
                light.ratio(),
                light.left,
                light.right,
                light.centre,
                light.rim,
                light.ring
            );
            light
        })
        .collect()
}

fn assert_studies(lights: &[FaceLight], name: &str) {
    let [broad, short, back] = lights else { unreachable!() };
    let (b, s) = (broad.ratio(), short.ratio());
    assert!(
        (b <= 0.75 && s >= 1.33) || (b >= 1.33 && s <= 0.75),
        "{name}: face halves left/right {b:.2} broad, {s:.2} short: not on opposite sides of 1 by 0.25"
    );
    assert!(
        back.centre < back.rim && back.centre < broad.centre,
        "{name}: back light leaves the face's centre at {:.0}, its rim at {:.0}, broad light's centre at {:.0}",
        back.centre,
        back.rim,
        broad.centre
    );
}

const STUDIES: [&str; 3] = ["broad", "short", "back"];

#[test]
fn the_studies_light_the_built_in_head_as_they_say() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/portrait.toml");
    let scene = |p: &str| {
        Scene::load(
            &path,
            &["width=400".into(), "height=500".into(), format!("lighting.preset={p}")],
        )
        .unwrap()
    };
    let mut model = prepare(&scene("broad"), &|_| {}).unwrap();
    let lights = under(&mut model, scene, &STUDIES, "head");
    assert_studies(&lights, "built-in head");
}

/// In the back-light study the head's silhouette ring is brighter than the face's centre: the
/// light from behind catches the edge of the form and the contour lines give way to it (with them
/// drawn over it, the ring was the darker, 0.249 against 0.262).
#[test]
fn the_back_light_study_lights_the_heads_silhouette_ring() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/study-back.toml");
    let scene = Scene::load(&path, &["width=400".into(), "height=500".into()]).unwrap();
    let model = prepare(&scene, &|_| {}).unwrap();
    let spec = model.frame_spec();
    let mut buffers = FrameBuffers::default();
    let frame = render_frame(
        &model,
        &impasto::check_frame(&model, &spec).expect("a paintable view"),
        &mut buffers,
    );
    let light = measure::face_light(&model, &frame);
    eprintln!("back study: ring {:.1}, centre {:.1}", light.ring, light.centre);
    assert!(
        light.ring > light.centre,
        "the back-light study's silhouette ring ({:.1}) is not brighter than its face's centre ({:.1})",
        light.ring,
        light.centre
    );
}

#[test]
fn the_studies_light_real_heads_as_they_say() {
    for mesh in ["LeePerrySmith.glb", "snowden.obj"] {
        let Some(path) = common::mesh(mesh) else { return };
        let scene = |p: &str| {
            let overrides = Overrides {
                width: Some(400),
                height: Some(500),
                ..Overrides::sets(&[format!("lighting.preset={p}")])
            };
            Scene::for_mesh(&path, &overrides).unwrap()
        };
        let mut model = prepare(&scene("broad"), &|_| {}).unwrap();
        let lights = under(&mut model, scene, &STUDIES, mesh);
        assert_studies(&lights, mesh);
    }
}
