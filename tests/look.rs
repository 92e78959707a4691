//! The look held to the paintings, measured as a viewer would from the stroke ids
//! (`impasto::measure`): on the default portrait and on a bare real head, the face's strokes are
//! hatches (their median visible length at least 1/16 of the face's width and at least 4 times
//! their width), the hair and beard's longer still; the face's colour is broken as much as the
//! paintings' faces are (hue and value steps between stroke-sized cells, measured on the
//! reference photographs here too).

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
    let frame = render_frame(
        &model,
        &impasto::check_frame(&model, &spec).expect("a paintable view"),
        &mut buffers,
    );
    let look = measure::look(&model, &frame);
    eprintln!(
        "{name}: face {:.0} px wide, median chroma {:.4}, hue step {:.2}°, value step {:.4} ({} cells)",
        look.face_width, look.face_chroma, look.face_steps.hue, look.face_steps.value, look.face_steps.cells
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

/// Issue 15's range of the paintings' faces' hue step (degrees) and value step (HSV V) between
/// neighbouring stroke-sized cells.
const HUE_STEP: std::ops::RangeInclusive<f32> = 4.2..=6.4;
const VALUE_STEP: std::ops::RangeInclusive<f32> = 0.046..=0.083;

#[test]
fn the_default_portraits_face_breaks_its_colour_as_the_paintings_do() {
    assert_breaks_as_the_paintings(&measure_scene(&portrait(), "portrait"), "portrait");
}

/// The face's hue and value steps lie inside the paintings' range, over enough cells to count.
fn assert_breaks_as_the_paintings(look: &Look, name: &str) {
    let steps = look.face_steps;
    assert!(steps.cells > 300, "{name}: only {} cells on the face", steps.cells);
    assert!(
        HUE_STEP.contains(&steps.hue) && VALUE_STEP.contains(&steps.value),
        "{name}: the face's hue step {:.2}° and value step {:.4}, outside the paintings' {HUE_STEP:?} and {VALUE_STEP:?}",
        steps.hue,
        steps.value
    );
}

/// The measure read on the paintings themselves (the reference photographs' previews in
/// `../shared/reference/previews`, 800 px tall): the 1887 grey felt hat's face, from the brows
/// to the moustache, measures within 10% of the range's ends; the Orsay 1889 face, painted in
/// longer, calmer strokes, is calmer in hue.
#[test]
fn the_paintings_faces_measure_near_the_range() {
    let Some(shared) = common::shared_dir() else {
        return;
    };
    // The face's box in the preview (x, y, width, height) and the face's width, pixels.
    let measure_painting = |name: &str, (x, y, w, h): (usize, usize, usize, usize), face: f32| {
        let path = shared.join("reference/previews").join(name);
        let image = image::open(&path).unwrap().to_rgb8();
        let width = image.width() as usize;
        let linear: Vec<glam::Vec3> = image
            .pixels()
            .map(|p| glam::Vec3::from(p.0.map(impasto::srgb::to_linear)))
            .collect();
        let inside: Vec<bool> = (0..linear.len())
            .map(|i| (x..x + w).contains(&(i % width)) && (y..y + h).contains(&(i / width)))
            .collect();
        let cell = (face / measure::CELLS_PER_FACE).round() as usize;
        let steps = measure::colour_steps(&linear, width, &inside, cell);
        eprintln!(
            "{name}: hue step {:.2}°, value step {:.4} ({} cells of {cell} px)",
            steps.hue, steps.value, steps.cells
        );
        steps
    };
    let near = |range: &std::ops::RangeInclusive<f32>, v: f32| (range.start() * 0.9..=range.end() * 1.1).contains(&v);
    let paris = measure_painting(
        "van-gogh-self-portrait-grey-felt-hat-1887.png",
        (195, 285, 250, 190),
        270.0,
    );
    assert!(
        near(&HUE_STEP, paris.hue) && near(&VALUE_STEP, paris.value),
        "1887: hue step {:.2}°, value step {:.4}",
        paris.hue,
        paris.value
    );
    let orsay = measure_painting("van-gogh-self-portrait-1889-orsay.png", (240, 190, 190, 160), 230.0);
    assert!(
        orsay.hue < paris.hue,
        "1889's hue step {:.2}° is not under 1887's",
        orsay.hue
    );
}

/// Where the form turns fast the strokes are shorter and finer: on the default portrait, the
/// main skin layer's strokes laid within 1.5 cm of an eye's centre or of the nose's tip are
/// shorter on the surface (their traced paths) and narrower than the face's others.
#[test]
fn the_default_portraits_strokes_are_shorter_round_the_eyes_and_the_nose() {
    use glam::Vec3;
    let model = prepare(&portrait(), &|_| {}).unwrap();
    let surface = &model.geometry().surface;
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
    let index = model
        .paint()
        .layers
        .iter()
        .position(|l| l.spec.name == "skin-mid")
        .unwrap();
    let layer = &model.paint().layers[index];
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

/// Bare real heads without colour (the LeePerrySmith scan, the snowden bust) are painted in the
/// flesh, not as plaster: each face's median chroma is at least the default portrait's face's
/// less 20%.
#[test]
fn a_bare_real_head_without_colour_is_painted_in_flesh() {
    let (Some(lee), Some(snowden)) = (common::mesh("LeePerrySmith.glb"), common::mesh("snowden.obj")) else {
        return;
    };
    let portrait = measure_scene(&portrait(), "portrait").face_chroma;
    for mesh in [lee, snowden] {
        let scene = Scene::for_mesh(&mesh, &Overrides::default()).unwrap();
        let model = prepare(&scene, &|_| {}).unwrap();
        assert!(
            model
                .geometry()
                .surface
                .parts
                .iter()
                .all(|p| p.base_color == impasto::color::flesh_base())
        );
        let name = mesh.file_name().unwrap().to_string_lossy();
        let bare = measure_scene(&scene, &name).face_chroma;
        assert!(
            bare >= 0.8 * portrait,
            "{name}: the bare head's face has chroma {bare:.4}, under 80% of the portrait's {portrait:.4}"
        );
    }
}

/// Bare real heads (the LeePerrySmith scan, the snowden bust) break their faces' colour as the
/// paintings do: the hue and value steps inside the range the default portrait is held to.
#[test]
fn a_bare_real_heads_face_breaks_its_colour_as_the_paintings_do() {
    let (Some(lee), Some(snowden)) = (common::mesh("LeePerrySmith.glb"), common::mesh("snowden.obj")) else {
        return;
    };
    for mesh in [lee, snowden] {
        let name = mesh.file_name().unwrap().to_string_lossy().into_owned();
        let scene = Scene::for_mesh(&mesh, &Overrides::default()).unwrap();
        assert_breaks_as_the_paintings(&measure_scene(&scene, &name), &name);
    }
}

/// A cube in plain grey (`Kd 0.7 0.7 0.7`), written beside its material library in `dir`.
fn grey_cube(dir: &Path) -> std::path::PathBuf {
    let mut obj = String::from("mtllib cube.mtl\nusemtl grey\n");
    for i in 0..8 {
        let c = |bit: i32| if i & bit == 0 { -1 } else { 1 };
        obj += &format!("v {} {} {}\n", c(1), c(2), c(4));
    }
    for f in [
        [1, 3, 4, 2],
        [5, 6, 8, 7],
        [1, 2, 6, 5],
        [3, 7, 8, 4],
        [1, 5, 7, 3],
        [2, 4, 8, 6],
    ] {
        obj += &format!("f {} {} {} {}\n", f[0], f[1], f[2], f[3]);
    }
    std::fs::write(dir.join("cube.obj"), obj).unwrap();
    std::fs::write(dir.join("cube.mtl"), "newmtl grey\nKd 0.7 0.7 0.7\n").unwrap();
    dir.join("cube.obj")
}

/// An uncoloured mesh is painted in the flesh palette: its strokes' colours are the flesh's
/// regions (OKLab chroma of flesh, where the grey has none) broken in the flesh's painter's mix.
/// `flesh` picks the preset, following `palette` when unset; `flesh = "off"` paints the grey.
#[test]
fn an_uncoloured_mesh_gets_the_flesh_palette() {
    use impasto::color::{self, FLESH_MIX_AMOUNT};
    use impasto::vocab::Flesh;
    let dir = common::scratch("grey-cube");
    let cube = grey_cube(&dir);
    let model_with = |sets: &[&str]| {
        let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
        prepare(&Scene::for_mesh(&cube, &Overrides::sets(&sets)).unwrap(), &|_| {}).unwrap()
    };
    let median_chroma = |model: &impasto::Model| {
        measure::median(
            model
                .paint()
                .layers
                .iter()
                .flat_map(|l| l.albedo.iter().map(|c| measure::chroma(*c))),
        )
    };
    let mix_of = |flesh: Flesh| Some(color::flesh(flesh).unwrap().mix(FLESH_MIX_AMOUNT));

    let flesh = model_with(&[]);
    let chroma = median_chroma(&flesh);
    assert!(chroma > 0.05, "the grey cube's strokes have chroma {chroma:.4}");
    assert!(
        flesh
            .paint()
            .layers
            .iter()
            .all(|l| l.spec.mix == mix_of(Flesh::Paris1887))
    );

    for sets in [&["flesh=1889"][..], &["palette=1889"]] {
        let orsay = model_with(sets);
        assert!(
            orsay
                .paint()
                .layers
                .iter()
                .all(|l| l.spec.mix == mix_of(Flesh::Orsay1889)),
            "{sets:?}"
        );
        assert!(median_chroma(&orsay) > 0.02, "{sets:?}");
    }
    let explicit = model_with(&["palette=1889", "flesh=1887"]);
    assert!(
        explicit
            .paint()
            .layers
            .iter()
            .all(|l| l.spec.mix == mix_of(Flesh::Paris1887))
    );

    let plaster = model_with(&["flesh=off"]);
    assert!(median_chroma(&plaster) < 0.005, "flesh = off keeps the grey");
    assert!(plaster.paint().layers.iter().all(|l| l.spec.mix.is_none()));
}
