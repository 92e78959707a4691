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

/// Where the form turns fast the strokes are shorter and finer: on the default portrait, the
/// main skin layer's strokes laid within 1.5 cm of an eye's centre or of the nose's tip are
/// shorter on the surface (their traced paths) and narrower than the face's others.
#[test]
fn the_default_portraits_strokes_are_shorter_round_the_eyes_and_the_nose() {
    use glam::Vec3;
    let model = prepare(&portrait(), &|_| {}).unwrap();
    let surface = &model.surface;
    let part = |name: &str| surface.parts.iter().position(|p| p.name == name).unwrap() as u32;
    let vertices_of = |k: u32| {
        surface
            .triangles
            .iter()
            .zip(&surface.triangle_part)
            .filter(move |(_, p)| **p == k)
            .map(|(t, _)| surface.positions[t[0] as usize])
    };
    // Each eye's centre is the mean of its part's vertices; the nose's tip is the skin's
    // foremost point (the head faces +z).
    let mut centres: Vec<Vec3> = ["eye_left", "eye_right"]
        .iter()
        .map(|&name| {
            let (sum, n) = vertices_of(part(name)).fold((Vec3::ZERO, 0.0), |(s, n), q| (s + q, n + 1.0));
            sum / n
        })
        .collect();
    centres.push(vertices_of(part("skin")).max_by(|a, b| a.z.total_cmp(&b.z)).unwrap());
    let index = model.layers.iter().position(|l| l.spec.name == "skin-mid").unwrap();
    let layer = &model.layers[index];
    let (mut near, mut far) = ((Vec::new(), Vec::new()), (Vec::new(), Vec::new()));
    for (k, p) in layer.particles.iter().enumerate() {
        let stroke = model.stroke(index, k);
        let path = &stroke.path.points[..stroke.path.len];
        let length: f32 = path.windows(2).map(|w| w[0].distance(w[1])).sum();
        let width = layer.spec.style.size * p.size;
        let side = if centres.iter().any(|c| c.distance(p.position) < 0.015) {
            &mut near
        } else {
            &mut far
        };
        side.0.push(length);
        side.1.push(width);
    }
    let count = near.0.len();
    let [near_length, near_width, far_length, far_width] =
        [near.0, near.1, far.0, far.1].map(|v| measure::median(v) * 1000.0);
    eprintln!(
        "{count} strokes near the eyes and nose: {near_length:.1} × {near_width:.1} mm; elsewhere {far_length:.1} × {far_width:.1} mm"
    );
    assert!(
        count > 30,
        "{count} strokes near the eyes and nose: too few for a median"
    );
    assert!(
        near_length < 0.75 * far_length && near_width < 0.85 * far_width,
        "strokes near the eyes and nose {near_length:.1} × {near_width:.1} mm, elsewhere {far_length:.1} × {far_width:.1} mm"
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

/// A bare real head without colour is painted in the flesh mix, not as plaster: its face's
/// median chroma is at least the default portrait's face's less 20%.
#[test]
fn a_bare_real_head_without_colour_is_painted_in_flesh() {
    let Some(mesh) = common::mesh("LeePerrySmith.glb") else {
        return;
    };
    let scene = Scene::for_mesh(&mesh, &Overrides::default()).unwrap();
    let model = prepare(&scene, &|_| {}).unwrap();
    assert!(
        model
            .surface
            .parts
            .iter()
            .all(|p| p.base_color == impasto::shade::color::flesh_base())
    );
    let bare = measure_scene(&scene, "LeePerrySmith.glb").face_chroma;
    let portrait = measure_scene(&portrait(), "portrait").face_chroma;
    assert!(
        bare >= 0.8 * portrait,
        "the bare head's face has chroma {bare:.4}, under 80% of the portrait's {portrait:.4}"
    );
}
