//! Flow-field benchmarks: `Topology::new` and `flow::compute` together, as a render runs them, on a
//! real head scan (`../shared/meshes/snowden.obj`) and on a copy subdivided until it has over a
//! million vertices (the target: under 5 s for 1M). Throughput is in surface vertices per
//! second. Skipped when the mesh is absent.
//!
//! Beside it, on the same data terms: the same line system solved exactly by sparse Cholesky
//! (faer), the reference the library's conjugate gradients are judged by; and the smoother the
//! library had before (30 Jacobi rounds with sign alignment), as the baseline. Before timing, each
//! mesh prints each field's smoothness (mean angle between neighbouring lines, carried between
//! their normals), alignment (mean angle to the curvature direction where the curvature is
//! confident: at least twice the median) and mean angle to the exact solve. The exact solve is
//! timed by criterion on the scan only; on the large mesh (about a minute and 8 GB) the one solve
//! behind the printed figures is timed.

mod common;

use std::hint::black_box;
use std::time::Instant;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use faer::c64;
use faer::prelude::Solve;
use faer::sparse::{SparseColMat, Triplet};
use glam::{DVec2, Quat, Vec3};
use impasto::field::flow::{self, DataTerms, FlowMode, Guides, LineSystem, Topology};
use rayon::prelude::*;

/// The angle between two lines (t ≡ −t), in degrees.
fn line_angle(a: Vec3, b: Vec3) -> f64 {
    (a.cross(b).length().atan2(a.dot(b).abs()) as f64).to_degrees()
}

fn mean(values: impl Iterator<Item = f64>) -> f64 {
    let (sum, n) = values.fold((0.0, 0usize), |(s, n), v| (s + v, n + 1));
    sum / n.max(1) as f64
}

/// Smoothness and alignment of a field of lines per welded vertex, in degrees.
fn quality(topo: &Topology, lines: &[Vec3], terms: &DataTerms) -> (f64, f64) {
    let smoothness = mean((0..lines.len()).flat_map(|i| {
        topo.ring(i).iter().filter(move |&&j| j as usize > i).map(move |&j| {
            let carry = Quat::from_rotation_arc(topo.normals[j as usize], topo.normals[i]);
            line_angle(lines[i], carry * lines[j as usize])
        })
    }));
    let mut sorted = terms.confidence.clone();
    sorted.sort_by(f32::total_cmp);
    let median = sorted[sorted.len() / 2];
    let alignment = mean(
        (0..lines.len())
            .filter(|&v| terms.confidence[v] >= 2.0 * median)
            .map(|v| line_angle(lines[v], terms.direction[v])),
    );
    (smoothness, alignment)
}

/// The exact minimiser of `system`: its lower triangle by sparse Cholesky.
fn sparse_cholesky(topo: &Topology, system: &LineSystem) -> Vec<DVec2> {
    let n = topo.positions.len();
    let mut entries = Vec::with_capacity(n + topo.neighbours.len() / 2);
    for v in 0..n {
        entries.push(Triplet::new(v, v, c64::new(system.diagonal[v], 0.0)));
        for k in topo.offsets[v] as usize..topo.offsets[v + 1] as usize {
            let j = topo.neighbours[k] as usize;
            if j < v {
                let r = system.transport[k];
                entries.push(Triplet::new(v, j, c64::new(-r.x, -r.y)));
            }
        }
    }
    let target: Vec<c64> = system.target.iter().map(|b| c64::new(b.x, b.y)).collect();
    let matrix = SparseColMat::<usize, c64>::try_new_from_triplets(n, n, &entries).expect("valid triplets");
    let factor = matrix
        .sp_cholesky(faer::Side::Lower)
        .expect("L + W is positive definite");
    let z = factor.solve(faer::col::ColRef::from_slice(&target));
    (0..n).map(|v| DVec2::new(z[v].re, z[v].im)).collect()
}

/// The unguided curvature-min field solved exactly, per welded vertex.
fn exact_field(topo: &Topology) -> (Vec<Vec3>, DataTerms) {
    let terms = DataTerms::new(topo, FlowMode::CurvatureMin, &Guides::default());
    let system = LineSystem::new(topo, &terms.direction, &terms.weight);
    (system.lines(topo, &sparse_cholesky(topo, &system)), terms)
}

/// The unguided curvature-min field by the library's former smoother, per welded vertex.
fn jacobi_field(topo: &Topology) -> Vec<Vec3> {
    let terms = DataTerms::new(topo, FlowMode::CurvatureMin, &Guides::default());
    let align = |d: Vec3, own: Vec3| if d.dot(own) < 0.0 { -d } else { d };
    let mut lines = terms.direction.clone();
    for _ in 0..30 {
        lines = (0..lines.len())
            .into_par_iter()
            .map(|v| {
                let own = lines[v];
                let sum = topo
                    .ring(v)
                    .iter()
                    .fold(align(terms.direction[v], own) * terms.weight[v], |sum, &j| {
                        sum + align(lines[j as usize], own)
                    });
                let n = topo.normals[v];
                (sum - n * sum.dot(n)).try_normalize().unwrap_or(own)
            })
            .collect();
    }
    lines
}

fn flow_field(c: &mut Criterion) {
    let Some(scan) = common::snowden() else {
        return;
    };
    let mut fine = scan.subdivided();
    while fine.positions.len() <= 1_000_000 {
        fine = fine.subdivided();
    }
    let mut g = c.benchmark_group("flow");
    g.sample_size(10);
    for surface in [&scan, &fine] {
        let n = surface.positions.len();
        let topo = Topology::new(surface);
        let field = flow::compute(&topo, FlowMode::CurvatureMin);
        let mut gradients = vec![Vec3::ZERO; topo.positions.len()];
        for (v, &w) in topo.welded.iter().enumerate() {
            gradients[w as usize] = field.tangent[v];
        }
        let clock = Instant::now();
        let (exact, terms) = exact_field(&topo);
        let exact_time = clock.elapsed().as_secs_f64();
        for (name, lines) in [
            ("conjugate gradients", &gradients),
            ("Jacobi rounds", &jacobi_field(&topo)),
            ("sparse Cholesky", &exact),
        ] {
            let (smoothness, alignment) = quality(&topo, lines, &terms);
            let apart = mean(lines.iter().zip(&exact).map(|(a, b)| line_angle(*a, *b)));
            eprintln!(
                "snowden-{}k {name}: smoothness {smoothness:.3}°, alignment {alignment:.3}°, {apart:.4}° from the exact solve",
                n / 1000
            );
        }
        eprintln!("snowden-{}k: one exact solve took {exact_time:.1} s", n / 1000);
        g.throughput(Throughput::Elements(n as u64));
        g.bench_function(format!("snowden-{}k-vertices/field", n / 1000), |b| {
            b.iter(|| {
                let topo = Topology::new(surface);
                black_box(flow::compute(&topo, FlowMode::CurvatureMin))
            })
        });
        g.bench_function(format!("snowden-{}k-vertices/jacobi", n / 1000), |b| {
            b.iter(|| black_box(jacobi_field(&Topology::new(surface))))
        });
        if n < 1_000_000 {
            g.bench_function(format!("snowden-{}k-vertices/sparse-cholesky", n / 1000), |b| {
                b.iter(|| black_box(exact_field(&Topology::new(surface))))
            });
        }
    }
    g.finish();
}

criterion_group!(benches, flow_field);
criterion_main!(benches);
