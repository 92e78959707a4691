//! Pattern generator benchmark (issue 17): `uvmaps::generate` on the two plane studies in
//! `scenes/` (1024², 3,500 strokes in one layer; 8,000 in three layers with masks), and on one
//! layer of 20,000 short strokes (0.02 of the width, ~20 px) at 2048² as a head's skin layer
//! would be. The maps are read and checked outside the timed loop (`layers::check`), as the
//! previous stage's output. After the group, strokes per second are printed from the medians.

use std::hint::black_box;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use criterion::{Criterion, criterion_group, criterion_main};
use impasto::uvmaps::layers::{self, LayerInput, MapValue, PatternInput};
use impasto::uvmaps::{Given, PatternSpec, generate};

fn study(name: &str) -> PatternSpec {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes").join(name);
    layers::check(&layers::read_layers_file(&path).unwrap()).unwrap().0
}

fn short_strokes() -> PatternSpec {
    let given = |v| Given::new(v, "bench");
    let input = PatternInput {
        base: PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("scenes/plane"),
        size: Some(given(vec![2048, 2048])),
        seed: 1,
        layers: vec![LayerInput {
            name: "skin".into(),
            color: Given::new(MapValue::Text("ground.png".into()), "bench"),
            flow: Given::new(MapValue::Text("flow.png".into()), "bench"),
            brush: Given::new("short".into(), "bench"),
            mask: None,
            use_mask: true,
            amount: Given::new(20_000, "bench"),
            stroke_size: Given::new(0.02, "bench"),
            stroke_size_variation: Some(Given::new(0.01, "bench")),
        }],
        levels: None,
        output_range: None,
        normal_strength: None,
    };
    layers::check(&input).unwrap().0
}

fn bench(c: &mut Criterion) {
    let cases = [
        ("plane-1-layer", study("plane-1-layer.toml")),
        ("plane-3-layers", study("plane-3-layers.toml")),
        ("20k-short-2048", short_strokes()),
    ];
    let mut group = c.benchmark_group("pattern");
    group.sample_size(10).measurement_time(Duration::from_secs(8));
    for (name, spec) in &cases {
        group.bench_function(*name, |b| b.iter(|| black_box(generate(spec))));
    }
    group.finish();
    // Medians of a few plain runs, for the strokes-per-second figure.
    for (name, spec) in &cases {
        let strokes: u32 = spec.layers.iter().map(|l| l.amount).sum();
        let mut times: Vec<f64> = (0..5)
            .map(|_| {
                let start = Instant::now();
                black_box(generate(spec));
                start.elapsed().as_secs_f64()
            })
            .collect();
        times.sort_by(f64::total_cmp);
        let median = times[2];
        println!(
            "{name}: {strokes} strokes in {:.0} ms (median of 5): {:.0} strokes/s",
            median * 1e3,
            strokes as f64 / median
        );
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
