//! The look held to the paintings, measured as a viewer would from the stroke ids
//! (`impasto::measure`): on the default portrait and on a bare real head, the face's strokes are
//! hatches (their median visible length at least 1/16 of the face's width and at least 4 times
//! their width), the hair and beard's longer still.

mod common;

use std::path::Path;

use impasto::measure::{self, Look};
use impasto::scene::Overrides;
use impasto::{FrameBuffers, Scene, prepare, render_frame};

/// Renders `scene` at its own size and measures it, printing the table.
fn measure_scene(scene: &Scene, name: &str) -> Look {
    let model = prepare(scene, &|_| {}).unwrap();
    let spec = model.frame_spec();
    let mut buffers = FrameBuffers::default();
    let frame = render_frame(&model, &spec, &mut buffers);
    let look = measure::look(&model, &frame);
    eprintln!(
        "{name}: face {:.0} px wide, median chroma {:.4}",
        look.face_width, look.face_chroma
    );
    eprintln!("| layer | visible strokes | median length | median width | length / width |");
    let rows = look
        .layers
        .iter()
        .map(|(n, s)| (n.as_str(), s))
        .chain([("(skin)", &look.skin), ("(hair, beard)", &look.hair)]);
    for (n, s) in rows {
        eprintln!(
            "| {n} | {} | {:.1} px | {:.1} px | {:.1} |",
            s.count, s.length, s.width, s.ratio
        );
    }
    look
}

fn portrait() -> Scene {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/portrait.toml");
    Scene::load(&path, &[]).unwrap()
}

/// The face's strokes are hatches: long against the face and against their own width.
fn assert_hatches(look: &Look, name: &str) {
    let s = &look.skin;
    assert!(s.count > 500, "{name}: only {} visible skin strokes", s.count);
    assert!(
        s.length >= look.face_width / 16.0,
        "{name}: median skin stroke {:.1} px, under 1/16 of the face's {:.0} px",
        s.length,
        look.face_width
    );
    assert!(
        s.ratio >= 4.0,
        "{name}: skin strokes {:.1} times longer than wide, under 4",
        s.ratio
    );
}

#[test]
fn the_default_portrait_hatches_its_face() {
    let look = measure_scene(&portrait(), "portrait");
    assert_hatches(&look, "portrait");
    assert!(
        look.hair.length >= 1.5 * look.skin.length,
        "hair and beard strokes {:.1} px, under 1.5 × the skin's {:.1} px",
        look.hair.length,
        look.skin.length
    );
}

#[test]
fn a_bare_real_head_hatches_its_face() {
    let Some(mesh) = common::mesh("LeePerrySmith.glb") else {
        return;
    };
    let scene = Scene::for_mesh(&mesh, &Overrides::default()).unwrap();
    let look = measure_scene(&scene, "LeePerrySmith.glb");
    assert_hatches(&look, "LeePerrySmith.glb");
}
