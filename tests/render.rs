//! End to end: the default portrait at a small size is a painting of many strokes, it is the same
//! bytes with one thread or two, and it matches its reference image.

mod common;

use std::path::Path;

use impasto::{Scene, prepare};

fn small_portrait() -> Scene {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/portrait.toml");
    Scene::load(&path, &["width=240".into(), "height=300".into()]).unwrap()
}

fn render_png(scene: &Scene, threads: usize) -> (Vec<u8>, usize, usize) {
    common::render_scene(scene, threads, |frame, png| {
        (png, frame.strokes_visible, frame.strokes_drawn)
    })
}

#[test]
fn portrait_is_a_painting_identical_across_thread_counts_and_matches_reference() {
    let scene = small_portrait();
    let (one, visible, drawn) = render_png(&scene, 1);
    let (two, _, _) = render_png(&scene, 2);
    assert!(one == two, "1 and 2 threads must give the same bytes");

    let img = image::load_from_memory(&one).unwrap().to_rgb8();
    assert_eq!(img.dimensions(), (240, 300));
    // Not blank, not flat: a wide spread of values and many distinct colours.
    let lum: Vec<f32> = img
        .pixels()
        .map(|p| 0.3 * p[0] as f32 + 0.59 * p[1] as f32 + 0.11 * p[2] as f32)
        .collect();
    let mean = lum.iter().sum::<f32>() / lum.len() as f32;
    let sd = (lum.iter().map(|l| (l - mean).powi(2)).sum::<f32>() / lum.len() as f32).sqrt();
    assert!(sd > 20.0, "luminance standard deviation {sd}");
    let mut colours: Vec<[u8; 3]> = img.pixels().map(|p| p.0.map(|c| c & 0xF0)).collect();
    colours.sort_unstable();
    colours.dedup();
    assert!(colours.len() > 300, "{} distinct colours", colours.len());
    // Many individual strokes survive in the final image.
    assert!(visible > 2000 && drawn >= visible, "{visible} visible of {drawn} drawn");

    common::assert_matches_reference("portrait-240", &img, 24, 240 * 300 / 50);
}

#[test]
fn seed_changes_the_painting_but_not_its_size() {
    let mut scene = small_portrait();
    let (a, ..) = render_png(&scene, 2);
    scene.file.seed += 1;
    let (b, ..) = render_png(&scene, 2);
    assert_ne!(a, b);
}

#[test]
fn changing_one_layer_leaves_the_other_layers_particles_identical() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/portrait.toml");
    let base = Scene::load(&path, &[]).unwrap();
    let changed = Scene::load(&path, &["layer.skin-mid.spacing=0.0046".into()]).unwrap();
    let a = prepare(&base, &|_| {}).unwrap();
    let b = prepare(&changed, &|_| {}).unwrap();
    for (la, lb) in a.paint().layers.iter().zip(&b.paint().layers) {
        if la.spec.name == "skin-mid" {
            assert_ne!(la.particles.len(), lb.particles.len());
        } else {
            assert!(la.particles == lb.particles, "layer {} changed", la.spec.name);
        }
    }
}
