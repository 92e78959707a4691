//! Direction as a painter sets it, on a plane whose flow is known (one guide along +x, the plane
//! facing +z): a layer's `angle` turns every stroke by it, `group_turn` turns neighbours together
//! and far-apart strokes differently, `angle_jitter` spreads strokes by its uniform spread; the
//! same on 1 and 2 threads, and a particle's stroke is the same whatever frame is shown first.

mod common;

use glam::{Mat4, Vec3};
use impasto::{FrameSpec, Model, Scene, prepare};

/// The unit plane, one layer of strokes 5 widths long, the flow along +x.
fn plane(name: &str, sets: &[&str]) -> Scene {
    let dir = common::scratch(&format!("direction-{name}"));
    let mesh = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/plane/plane.obj");
    let layer = "\n[[guide]]\ndirection = [1.0, 0.0, 0.0]\n\n[[layer]]\nname = \"paint\"\nspacing = 0.012\nsize = 0.01\nlength = 5\n";
    let text = common::plane_scene(200, 7, &mesh.display().to_string(), layer);
    let path = dir.join("plane.toml");
    std::fs::write(&path, text).unwrap();
    let sets: Vec<String> = sets.iter().map(|s| format!("layer.paint.{s}")).collect();
    Scene::load(&path, &sets).unwrap()
}

/// Each inner stroke's centre and its angle to +x in degrees, as a line (-90..90], read from
/// the ends of its traced path.
fn angles(model: &Model) -> Vec<(Vec3, f32)> {
    (0..model.paint().layers[0].particles.len())
        .filter_map(|k| {
            let p = model.paint().layers[0].particles[k];
            if p.position.x.abs() > 0.4 || p.position.y.abs() > 0.4 {
                return None;
            }
            let path = &model.stroke(0, k).path;
            let chord = path.points[path.len - 1] - path.points[0];
            let mut a = chord.y.atan2(chord.x).to_degrees();
            if a <= -90.0 {
                a += 180.0;
            } else if a > 90.0 {
                a -= 180.0;
            }
            Some((p.position, a))
        })
        .collect()
}

fn mean_and_spread(values: impl Iterator<Item = f32> + Clone) -> (f32, f32) {
    let n = values.clone().count() as f32;
    let mean = values.clone().sum::<f32>() / n;
    let var = values.map(|v| (v - mean) * (v - mean)).sum::<f32>() / n;
    (mean, var.sqrt())
}

fn model(name: &str, sets: &[&str]) -> Model {
    prepare(&plane(name, sets), &|_| {}).unwrap()
}

#[test]
fn a_layers_angle_turns_every_stroke_from_the_flow() {
    for (angle, name) in [(0.0f32, "a0"), (60.0, "a60"), (-40.0, "a-40")] {
        let m = model(name, &[&format!("angle={angle}")]);
        let a = angles(&m);
        assert!(a.len() > 2000, "{} strokes", a.len());
        let (mean, spread) = mean_and_spread(a.iter().map(|x| x.1));
        eprintln!("angle {angle}: mean {mean:.2}°, spread {spread:.2}°");
        assert!((mean - angle).abs() < 2.0, "angle {angle}: mean {mean}");
        assert!(spread < 2.0, "angle {angle}: spread {spread}");
    }
}

#[test]
fn groups_turn_neighbours_together_and_far_apart_strokes_differently() {
    // Cells of 6 widths (0.06): neighbours a spacing apart mostly share one, strokes 0.2 apart
    // never do.
    let a = angles(&model("groups", &["group_turn=40", "group_size=6"]));
    let (mut near, mut far) = (Vec::new(), Vec::new());
    for (i, (p, x)) in a.iter().enumerate() {
        for (q, y) in &a[i + 1..] {
            let d = p.distance(*q);
            if d < 0.015 {
                near.push((x - y).abs());
            } else if (0.2..0.25).contains(&d) {
                far.push((x - y).abs());
            }
        }
    }
    near.sort_by(f32::total_cmp);
    let quartile_near = near[near.len() / 4];
    let (near, _) = mean_and_spread(near.iter().copied());
    let (far, _) = mean_and_spread(far.iter().copied());
    let (_, spread) = mean_and_spread(a.iter().map(|x| x.1));
    eprintln!(
        "groups: neighbours differ by {near:.2}° (lower quartile {quartile_near:.2}°), far strokes by {far:.2}°, spread {spread:.2}°"
    );
    // Independent cells uniform in ±40° differ by 80/3 = 26.7° on average.
    assert!(far > 18.0, "far strokes differ by {far}°");
    // Many neighbours share the middle of a cell, where the turn is one (the cells are cubes cut
    // by the plane: half of its points lie in the middle of theirs); those across a face differ.
    assert!(
        quartile_near < 0.5,
        "a quarter of the neighbours differ by {quartile_near}° or more"
    );
    assert!(near < 0.35 * far, "neighbours differ by {near}°");
    assert!(spread > 12.0 && spread < 40.0 / 3f32.sqrt() + 2.0, "spread {spread}");
}

#[test]
fn jitter_spreads_strokes_uniformly_by_its_amount() {
    let a = angles(&model("jitter", &["angle_jitter=30"]));
    let (mean, spread) = mean_and_spread(a.iter().map(|x| x.1));
    eprintln!("jitter: mean {mean:.2}°, spread {spread:.2}°");
    // Uniform in ±30°: a standard deviation of 30/√3 = 17.3°.
    assert!(mean.abs() < 1.5, "mean {mean}");
    assert!((spread - 30.0 / 3f32.sqrt()).abs() < 1.2, "spread {spread}");
}

#[test]
fn turned_strokes_are_the_same_bytes_on_one_and_two_threads() {
    let scene = plane("threads", &["angle=50", "group_turn=30", "angle_jitter=10"]);
    let one = common::render_scene(&scene, 1, |_, png| png);
    let two = common::render_scene(&scene, 2, |_, png| png);
    assert!(one == two, "the image differs between 1 and 2 threads");
}

#[test]
fn a_particles_turned_stroke_does_not_depend_on_the_frame() {
    let sets = ["angle=50", "group_turn=30", "angle_jitter=10"];
    let (first, second) = (model("frame-a", &sets), model("frame-b", &sets));
    // The first model paints a frame turned 30° about y before its strokes are read: the strokes
    // it traces for that frame must be those the second model traces for none.
    let spec = FrameSpec {
        object: Mat4::from_rotation_y(30f32.to_radians()),
        ..first.frame_spec()
    };
    impasto::render_frame(
        &first,
        &impasto::check_frame(&first, &spec).expect("a paintable view"),
        &mut impasto::FrameBuffers::default(),
    );
    let bits = |m: &Model| -> Vec<u32> {
        (0..m.paint().layers[0].particles.len())
            .flat_map(|k| {
                let path = m.stroke(0, k).path;
                path.points[..path.len]
                    .iter()
                    .flat_map(|q| q.to_array())
                    .collect::<Vec<_>>()
            })
            .map(f32::to_bits)
            .collect()
    };
    assert!(bits(&first) == bits(&second));
}
