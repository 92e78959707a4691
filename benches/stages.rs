//! Stage benchmarks of the default portrait, one-time and per-frame apart: the one-time stages
//! (`once/…`: resolve, which loads and builds the head; BVH; flow; seeding; the stroke paths of
//! every particle, which a model traces as frames first show them; and the whole `prepare`, which
//! leaves the paths to the frames) run once per sequence, the per-frame ones
//! (`frame-1280x720/…`) once per frame: the scene's frame with the buffers reused as a sequence does and, for comparison,
//! fresh, and a turntable's frames 5° apart. Also the BVH
//! and the flow field on a real head scan (`../shared/meshes/snowden.obj`, skipped when absent).

mod common;

use std::hint::black_box;
use std::path::Path;

use criterion::{Criterion, criterion_group, criterion_main};
use impasto::budget::Budget;
use impasto::field::flow::{self, Topology};
use impasto::paint::stroke::Walk;
use impasto::paint::view;
use impasto::render::Turntable;
use impasto::surface::trace::Tracer;
use impasto::vocab::FlowMode;
use impasto::{FrameBuffers, Scene, check_frame, prepare, render_frame};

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

fn portrait(sets: &[&str]) -> Scene {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/portrait.toml");
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    Scene::load(&path, &sets).expect("default scene")
}

fn one_time(c: &mut Criterion) {
    let scene = portrait(&[]);
    let mut g = c.benchmark_group("once");
    g.sample_size(10);
    g.bench_function("resolve", |b| {
        b.iter(|| black_box(impasto::resolve::resolve(&scene).unwrap()))
    });
    let spec = impasto::resolve::resolve(&scene).unwrap();
    g.bench_function("bvh", |b| b.iter(|| black_box(Tracer::new(&spec.surface))));
    g.bench_function("flow", |b| b.iter(|| black_box(impasto::render::layer_flows(&spec))));
    let budget = Budget::default();
    g.bench_function("seed", |b| {
        b.iter(|| black_box(spec.seed(spec.plan(&budget, 0, "bench").unwrap())))
    });
    let tracer = Tracer::new(&spec.surface);
    let flows = impasto::render::layer_flows(&spec);
    let particles = spec.seed(spec.plan(&budget, 0, "bench").unwrap());
    let walk = Walk {
        surface: &spec.surface,
        adjacency: &spec.adjacency,
        tracer: &tracer,
    };
    g.bench_function("paths", |b| {
        b.iter(|| {
            for (layer, ps) in spec.layers.iter().zip(&particles) {
                let field = &flows.iter().find(|(m, _)| *m == layer.flow).unwrap().1;
                black_box(view::surface_strokes(
                    ps,
                    &layer.style.path_style(),
                    field,
                    &walk,
                    spec.seed,
                ));
            }
        })
    });
    g.bench_function("prepare", |b| b.iter(|| black_box(prepare(&scene, &|_| {}).unwrap())));
    g.finish();
}

fn per_frame(c: &mut Criterion) {
    let model = prepare(&portrait(&["width=1280", "height=720"]), &|_| {}).expect("default model");
    let spec = model.frame_spec();
    let checked = check_frame(&model, &spec).expect("the default view");
    let mut g = c.benchmark_group("frame-1280x720");
    g.sample_size(10);
    let mut buffers = FrameBuffers::default();
    g.bench_function("reused-buffers", |b| {
        b.iter(|| black_box(render_frame(&model, &checked, &mut buffers).strokes_visible))
    });
    g.bench_function("fresh-buffers", |b| {
        b.iter(|| black_box(render_frame(&model, &checked, &mut FrameBuffers::default()).strokes_visible))
    });
    // A turntable's frames after the one-time work: each iteration the next 5° of a revolution.
    let turntable = Turntable {
        frames: 72,
        axis: model.geometry().up,
        orbit_camera: false,
    };
    let mut number = 0;
    g.bench_function("turntable-frame", |b| {
        b.iter(|| {
            number = number % 72 + 1;
            // A sequence checks each frame before it paints it.
            let frame = check_frame(&model, &turntable.frame_spec(&model, &spec, number)).expect("a turntable view");
            black_box(render_frame(&model, &frame, &mut buffers).strokes_visible)
        })
    });
    g.finish();
}

criterion_group!(benches, one_time, per_frame, real_mesh);
criterion_main!(benches);
