//! Stage benchmarks: the flow field and the BVH on a real head scan (`../shared/meshes/snowden.obj`,
//! skipped when absent), and a whole frame of the default portrait at 512 × 640, the model
//! prepared outside the timed loop.

mod common;

use std::hint::black_box;
use std::path::Path;

use criterion::{Criterion, criterion_group, criterion_main};
use impasto::field::flow::{self, FlowMode, Topology};
use impasto::surface::trace::Tracer;
use impasto::{Scene, camera_for, prepare, render_frame};

fn real_mesh(c: &mut Criterion) {
    let Some(surface) = common::snowden() else {
        return;
    };
    let mut g = c.benchmark_group("snowden-109k");
    g.sample_size(10);
    g.bench_function("bvh", |b| b.iter(|| black_box(Tracer::new(&surface))));
    let topo = Topology::new(&surface);
    g.bench_function("flow", |b| {
        b.iter(|| black_box(flow::compute(&topo, FlowMode::CurvatureMin)))
    });
    g.finish();
}

fn portrait_frame(c: &mut Criterion) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/portrait.toml");
    let scene = Scene::load(&path, &["width=512".into(), "height=640".into()]).expect("default scene");
    let model = prepare(&scene, &|_| {}).expect("default model");
    let camera = camera_for(&scene, &model);
    let mut g = c.benchmark_group("portrait-512");
    g.sample_size(10);
    g.bench_function("frame", |b| {
        b.iter(|| black_box(render_frame(&scene, &model, &camera, &|_| {})))
    });
    g.finish();
}

criterion_group!(benches, real_mesh, portrait_frame);
criterion_main!(benches);
