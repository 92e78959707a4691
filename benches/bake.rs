//! Bake benchmark (issue 17): `render::bake::bake` of the LeePerrySmith head scan from
//! `../shared/meshes` as a bare mesh (the default layers, 2,991 strokes), at 1024² and 2048²:
//! rasterising the UV charts, the strokes' colours and texel compositing. The model is prepared
//! outside the timed loop, and its stroke paths are traced once before it, as the previous
//! stage's output; writing the PNGs is not timed. Skips with a note without the shared folder.

use std::hint::black_box;
use std::path::Path;
use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};
use impasto::render::bake::{BakeSpec, bake, texel_strokes};
use impasto::scene::{Overrides, Scene};
use impasto::vocab::BakeColor;

fn bench(c: &mut Criterion) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/meshes/LeePerrySmith.glb");
    if !path.exists() {
        eprintln!(
            "skipped: {} not found (needs the project's shared data folder)",
            path.display()
        );
        return;
    }
    let scene = Scene::for_mesh(&path, &Overrides::default()).unwrap();
    let model = impasto::prepare(&scene, &|_| ()).unwrap();
    black_box(texel_strokes(&model, BakeColor::Albedo));
    let mut group = c.benchmark_group("bake");
    group.sample_size(10).measurement_time(Duration::from_secs(20));
    for size in [1024, 2048] {
        let spec = BakeSpec {
            size,
            padding: impasto::render::bake::DEFAULT_PADDING,
            color: BakeColor::Albedo,
        };
        group.bench_function(format!("lee-{size}"), |b| {
            b.iter(|| black_box(bake(&model, &spec, &|_| ())))
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
