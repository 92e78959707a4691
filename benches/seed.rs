//! Seeding benchmarks: 100k and 1M blue-noise particles on a real head scan
//! (`../shared/meshes/snowden.obj`, 109k triangles), on a copy subdivided twice (1.75M
//! triangles), and on the LeePerrySmith head subdivided three times (1.13M triangles: the
//! 1M-triangle case of the speed target). Throughput is reported in particles per second
//! (triangles per second for the adjacency). Skipped when the meshes are absent.

mod common;

use std::hint::black_box;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use impasto::particles::seed::{self, Count, Placement};
use impasto::surface::walk::Adjacency;

fn seeding(c: &mut Criterion) {
    let (Some(scan), Some(head)) = (common::snowden(), common::shared_mesh("LeePerrySmith.glb")) else {
        return;
    };
    let fine = scan.subdivided().subdivided();
    let head = head.subdivided().subdivided().subdivided();
    let mut g = c.benchmark_group("seed");
    g.sample_size(10);
    for (name, surface) in [
        ("snowden-109k", &scan),
        ("snowden-1.75M", &fine),
        ("leeperrysmith-1.13M", &head),
    ] {
        // The triangle adjacency the relaxation slides on is built once per model (the strokes
        // walk on it too); timed on its own.
        g.throughput(Throughput::Elements(surface.triangles.len() as u64));
        g.bench_function(format!("{name}/adjacency"), |b| {
            b.iter(|| black_box(Adjacency::new(surface)))
        });
        let adjacency = Adjacency::new(surface);
        for n in [100_000u32, 1_000_000] {
            g.throughput(Throughput::Elements(n as u64));
            let place = Placement::uniform(0, Vec::new(), Count::Amount(n));
            g.bench_function(format!("{name}/{n}"), |b| {
                b.iter(|| black_box(seed::seed_layer(surface, &adjacency, None, 1, &place)))
            });
        }
    }
    g.finish();
}

criterion_group!(benches, seeding);
criterion_main!(benches);
