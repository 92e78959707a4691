//! One model, many frames: frames of different cameras and object transforms from one prepared
//! model, painted into one set of reused buffers, allocating no image-sized buffer after the first.

use std::path::Path;

use glam::{Mat4, Quat, Vec3};
use impasto::camera::Camera;
use impasto::render::Lights;
use impasto::vocab::Show;
use impasto::{FrameBuffers, FrameSpec, Model, Scene, check_frame, prepare, render_frame};

fn model(width: u32, height: u32) -> Model {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/portrait.toml");
    let sets = [format!("width={width}"), format!("height={height}")];
    prepare(&Scene::load(&path, &sets).unwrap(), &|_| {}).unwrap()
}

/// The camera turned `degrees` about the model's up axis through its target.
fn orbit(camera: &Camera, up: Vec3, degrees: f32) -> Camera {
    let turn = Quat::from_axis_angle(up, degrees.to_radians());
    Camera {
        eye: camera.target + turn * (camera.eye - camera.target),
        ..*camera
    }
}

/// The frame's image as 8-bit sRGB-ish bytes, to compare frames exactly.
fn bytes(image: &[Vec3]) -> Vec<u32> {
    image.iter().flat_map(|c| c.to_array()).map(f32::to_bits).collect()
}

/// Mean pixel position of the painted figure: where the stroke ids of the figure's layers are.
fn figure_centre(ids: &[u32], width: u32, background_layer: u32) -> (f32, f32) {
    let (mut sx, mut sy, mut n) = (0.0f64, 0.0f64, 0u64);
    for (i, &id) in ids.iter().enumerate() {
        if id != 0 && (id - 1) >> impasto::particles::seed::ID_RANK_BITS != background_layer {
            sx += (i as u32 % width) as f64;
            sy += (i as u32 / width) as f64;
            n += 1;
        }
    }
    ((sx / n as f64) as f32, (sy / n as f64) as f32)
}

#[test]
fn frames_of_one_model_reuse_their_buffers_and_match_fresh_ones() {
    let model = model(200, 250);
    let scene_frame = model.frame_spec();
    let turned = FrameSpec {
        camera: orbit(&scene_frame.camera, model.geometry().up, 35.0),
        object: Mat4::from_rotation_translation(
            Quat::from_axis_angle(model.geometry().up, 20f32.to_radians()),
            Vec3::new(0.01, 0.0, 0.0),
        ),
        show: Show::Paint,
        lights: Lights::WithCamera,
    };
    let flow = FrameSpec {
        show: Show::Flow,
        ..scene_frame
    };
    for spec in [&scene_frame, &turned, &flow] {
        check_frame(&model, spec).unwrap();
    }
    let mut buffers = FrameBuffers::default();
    let first = bytes(
        render_frame(
            &model,
            &impasto::check_frame(&model, &scene_frame).expect("a paintable view"),
            &mut buffers,
        )
        .image,
    );
    let allocated = buffers.image_buffers();
    assert!(
        allocated.iter().all(|&(_, capacity)| capacity >= 200 * 250),
        "{allocated:?}"
    );
    let second = bytes(
        render_frame(
            &model,
            &impasto::check_frame(&model, &turned).expect("a paintable view"),
            &mut buffers,
        )
        .image,
    );
    assert_eq!(
        buffers.image_buffers(),
        allocated,
        "the second frame reallocated an image-sized buffer"
    );
    let streaks = bytes(
        render_frame(
            &model,
            &impasto::check_frame(&model, &flow).expect("a paintable view"),
            &mut buffers,
        )
        .image,
    );
    assert_eq!(buffers.image_buffers(), allocated);
    assert_ne!(first, second, "another camera and pose paint another picture");
    assert_ne!(first, streaks);
    // Reused buffers carry nothing from one frame into the next.
    for (spec, reused) in [(&turned, &second), (&flow, &streaks)] {
        let mut fresh = FrameBuffers::default();
        assert!(
            bytes(
                render_frame(
                    &model,
                    &impasto::check_frame(&model, spec).expect("a paintable view"),
                    &mut fresh
                )
                .image
            ) == *reused
        );
    }
    let again = bytes(
        render_frame(
            &model,
            &impasto::check_frame(&model, &scene_frame).expect("a paintable view"),
            &mut buffers,
        )
        .image,
    );
    assert!(
        again == first,
        "the scene's frame again, after two others, is the same bytes"
    );
}

#[test]
fn the_object_transform_moves_the_painted_model_and_keeps_depth_in_world_units() {
    let model = model(200, 250);
    let spec = model.frame_spec();
    let camera = spec.camera;
    let (right, _, back) = camera.basis();
    let background = model.paint().layers.len() as u32;
    let mut buffers = FrameBuffers::default();
    let (still, still_depth) = {
        let frame = render_frame(
            &model,
            &impasto::check_frame(&model, &spec).expect("a paintable view"),
            &mut buffers,
        );
        let ids = frame.canvas.stroke_id.to_vec();
        (figure_centre(&ids, 200, background), frame.depth())
    };
    // 2 cm to the camera's right: the figure moves right by the focal length × 2 cm / distance.
    let shift = 0.02;
    let moved = FrameSpec {
        object: Mat4::from_translation(right * shift),
        ..spec
    };
    let frame = render_frame(
        &model,
        &impasto::check_frame(&model, &moved).expect("a paintable view"),
        &mut buffers,
    );
    let after = figure_centre(&frame.canvas.stroke_id, 200, background);
    let distance = (camera.eye - camera.target).dot(back);
    let expected = camera.focal() * shift / distance;
    assert!(
        ((after.0 - still.0) - expected).abs() < 0.25 * expected && (after.1 - still.1).abs() < 0.25 * expected,
        "moved {:?} → {:?}, expected {expected} px right",
        still,
        after
    );
    // Twice the size, seen from twice as far along the same line: the same picture, depth doubled.
    let target = camera.target;
    let doubled = FrameSpec {
        camera: Camera {
            eye: target + 2.0 * (camera.eye - target),
            ..camera
        },
        object: Mat4::from_translation(target) * Mat4::from_scale(Vec3::splat(2.0)) * Mat4::from_translation(-target),
        ..spec
    };
    let frame = render_frame(
        &model,
        &impasto::check_frame(&model, &doubled).expect("a paintable view"),
        &mut buffers,
    );
    let depth = frame.depth();
    let (mut compared, mut close) = (0, 0);
    for (a, b) in still_depth.iter().zip(&depth) {
        if a.is_finite() && b.is_finite() {
            compared += 1;
            if (b / a - 2.0).abs() < 0.01 {
                close += 1;
            }
        }
    }
    assert!(
        compared > 5000 && close as f32 > 0.98 * compared as f32,
        "{close} of {compared}"
    );
}
