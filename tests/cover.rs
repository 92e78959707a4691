//! Every layer that paints a part covers it: at most 3% of the figure's pixels, and at most 5%
//! of any part's, are bare (no stroke more than half opaque over them, `impasto::measure::cover`),
//! on the default portrait and on the real heads of `../shared/meshes` rendered bare.

mod common;

use std::path::Path;

use impasto::measure::cover::{self, PartCover};
use impasto::scene::Overrides;
use impasto::{FrameBuffers, Scene, prepare, render_frame};

/// Renders `scene` at its own size and returns each part's cover, printing them.
fn cover_of(scene: &Scene, name: &str) -> Vec<PartCover> {
    let model = prepare(scene, &|_| {}).unwrap();
    let spec = model.frame_spec();
    let mut buffers = FrameBuffers::default();
    let frame = render_frame(
        &model,
        &impasto::check_frame(&model, &spec).expect("a paintable view"),
        &mut buffers,
    );
    let parts = cover::by_part(&model, &frame);
    eprintln!("{name}: {:.2}% bare", 100.0 * cover::bare_share(&parts));
    for c in &parts {
        eprintln!("  {}: {} px, {:.2}% bare", c.part, c.pixels, 100.0 * c.share());
    }
    let counts: Vec<String> = model
        .paint()
        .layers
        .iter()
        .map(|l| format!("{} {}", l.spec.name, l.particles.len()))
        .collect();
    eprintln!("  particles: {}", counts.join(", "));
    parts
}

/// Parts of fewer pixels than this are not held to the per-part limit: a few pixels of an
/// eyeball between the lids are most of a tiny part.
const SMALL_PART: usize = 400;

fn assert_covered(parts: &[PartCover], name: &str) {
    let share = cover::bare_share(parts);
    assert!(
        share <= 0.03,
        "{name}: {:.1}% of the figure is bare, over 3%",
        100.0 * share
    );
    for c in parts.iter().filter(|c| c.pixels >= SMALL_PART) {
        assert!(
            c.share() <= 0.05,
            "{name}: {:.1}% of its {} ({} px) is bare, over 5%",
            100.0 * c.share(),
            c.part,
            c.pixels
        );
    }
}

#[test]
fn the_default_portrait_is_covered() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/portrait.toml");
    let scene = Scene::load(&path, &["width=400".into(), "height=500".into()]).unwrap();
    assert_covered(&cover_of(&scene, "portrait"), "the default portrait");
}

#[test]
fn bare_real_heads_are_covered() {
    for mesh in ["LeePerrySmith.glb", "snowden.obj"] {
        let Some(path) = common::mesh(mesh) else { return };
        let overrides = Overrides {
            width: Some(400),
            height: Some(500),
            ..Overrides::default()
        };
        let scene = Scene::for_mesh(&path, &overrides).unwrap();
        assert_covered(&cover_of(&scene, mesh), mesh);
    }
}

/// An underpainting is laid loaded: a dry stroke breaks and shows the base through it.
#[test]
fn an_underpainting_has_no_dry_strokes() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/portrait.toml");
    let scene = Scene::load(&path, &[]).unwrap();
    let spec = impasto::resolve::resolve(&scene).unwrap();
    let (under, over): (Vec<_>, Vec<_>) = scene
        .file
        .layers
        .iter()
        .zip(&spec.layers)
        .partition(|(given, _)| given.underpainting);
    assert!(!under.is_empty() && under.iter().all(|(_, l)| l.style.dryness == 0.0));
    assert!(
        over.iter()
            .any(|(given, l)| l.style.dryness == given.dryness && given.dryness > 0.0)
    );
}
