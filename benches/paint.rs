//! Compositor benchmark (issue 5): `paint::paint` on 300k straight strokes at 1920 × 1080, each
//! covering about 400 pixels as in a dense portrait, against the same strokes drawn with tiny-skia
//! and against a plain premultiplied alpha-over loop writing the same pixels (the memory-bound
//! limit), all in one run. Targets: under 1.5 s on this 2-core machine, at least 3× faster than
//! tiny-skia, within 4× of the plain loop.
//!
//! - `impasto`: `paint::paint` on all cores; `impasto-1-thread` the same inside a 1-thread rayon pool.
//! - `tiny-skia` (one thread, as tiny-skia is): it has no per-draw tint, so each stroke tints a copy
//!   of its brush pixmap (64 × 160, premultiplied) and draws it with `draw_pixmap`, a `Transform`
//!   for position, rotation and scale, `FilterQuality::Bilinear` and opacity 0.9. The tint is
//!   counted: it is what drawing these strokes with tiny-skia costs.
//! - `tiny-skia-prescaled`: the same, from brushes box-filtered 4× to 16 × 40 once (about the drawn
//!   size; the mip level tiny-skia lacks), which makes the per-stroke tint 16× cheaper. It draws
//!   the strokes prefiltered: softer edges, more pixels touched, measurably not the same strokes
//!   (the printed agreement), so the target is judged against `tiny-skia`; this one is a bound.
//! - `plain-blend` (one thread): each stroke's colour, premultiplied at constant alpha 0.9, blended
//!   over exactly its covered pixels in an `[f32; 4]` buffer, row spans computed on the fly, in
//!   painter's order: no sampling, no tiles.
//!
//! Every iteration allocates its own target buffer (the canvas, the pixmap, the f32x4 buffer), so
//! all variants pay for it alike. After the group the medians and ratios are printed, the per-core
//! ratios taken against `impasto-1-thread`. The 2-thread figure varies most between runs: two
//! single-thread runs side by side each slowed by 1.6× on this machine at times, so what the second
//! core adds (1.2–2× here) depends on the host; the per-core ratios are the steadier ones.

use std::hint::black_box;
use std::sync::Mutex;
use std::time::{Duration, Instant};

use criterion::{Criterion, SamplingMode, criterion_group, criterion_main};
use glam::{Vec2, Vec3};
use impasto::paint::brush::{Brush, BrushKind};
use impasto::paint::canvas::Canvas;
use impasto::paint::compositor::{PaintScratch, Painter};
use impasto::paint::marks::Marks;
use impasto::paint::stroke::MAX_POINTS;
use impasto::paint::view::ScreenStroke;
use impasto::rng::{Stream, hash};
use tiny_skia::{BlendMode, FilterQuality, Pixmap, PixmapPaint, Transform};

const W: u32 = 1920;
const H: u32 = 1080;
const STROKES: usize = 300_000;
const OPACITY: f32 = 0.9;
const SAMPLES: usize = 10;

/// The workload: straight strokes at random places and angles, width 8–12 px, length 32–48 px,
/// random colour, one of the three `general` brushes, furrows and shaped ends, the default runout
/// and pickup; the list order is the painter's order.
fn workload() -> (Vec<ScreenStroke>, Vec<Brush>) {
    let brushes = (1..=3).map(|v| Brush::generated(BrushKind::General, v)).collect();
    let strokes = (0..STROKES)
        .map(|i| {
            let mut s = Stream::new(hash(&[0x9A17, i as u64]));
            let centre = Vec2::new(s.f32() * W as f32, s.f32() * H as f32);
            let dir = Vec2::from_angle(s.f32() * std::f32::consts::TAU);
            let length = 40.0 * (0.8 + 0.4 * s.f32());
            let half_width = 5.0 * (0.8 + 0.4 * s.f32());
            let color = Vec3::new(s.f32(), s.f32(), s.f32());
            let (path, len) = ScreenStroke::straight(centre - dir * (0.5 * length), centre + dir * (0.5 * length));
            ScreenStroke {
                path,
                len,
                half_width,
                color,
                opacity: OPACITY,
                thickness: 1.0,
                dry: 0.0,
                runout: 0.5,
                pickup: 0.3,
                marks: Marks::draw(&mut Stream::new(hash(&[0x3A2C5, i as u64]))),
                brush: s.below(3) as u16,
                id: i as u32 + 1,
                layer: 0,
                rank: i as u32,
                depths: [1.0; MAX_POINTS],
                part: 1,
                margin: 1.0,
                part_margin: 1.0,
            }
        })
        .collect();
    (strokes, brushes)
}

/// The pixels a straight stroke covers, as one span `(y, x0..x1)` per row inside the image: those
/// whose centre lies in its rectangle, the test `paint` makes (`0 ≤ v ≤ 1`, `|across| ≤ half width`).
fn spans(s: &ScreenStroke, mut span: impl FnMut(usize, usize, usize)) {
    let (a, b) = (s.path[0], s.path[1]);
    let length = a.distance(b);
    let dir = (b - a) / length;
    let hw = s.half_width;
    let corners = [
        a + dir.perp() * hw,
        a - dir.perp() * hw,
        b + dir.perp() * hw,
        b - dir.perp() * hw,
    ];
    let (lo, hi) = corners
        .iter()
        .fold((f32::MAX, f32::MIN), |(lo, hi), c| (lo.min(c.y), hi.max(c.y)));
    let y0 = (lo - 0.5).ceil().max(0.0) as usize;
    let y1 = ((hi - 0.5).floor() + 1.0).clamp(0.0, H as f32) as usize;
    for y in y0..y1 {
        let qy = y as f32 + 0.5 - a.y;
        // Along t = dir.x·qx + dir.y·qy in [0, length], across = dir.x·qy − dir.y·qx in [−hw, hw]:
        // each bounds qx to an interval (or to all or nothing when its x coefficient is zero).
        let (mut xl, mut xr) = (f32::MIN, f32::MAX);
        let mut bound = |k: f32, c: f32, lo: f32, hi: f32| {
            if k.abs() < 1e-6 {
                if c < lo || c > hi {
                    (xl, xr) = (1.0, 0.0);
                }
            } else {
                let (p, q) = ((lo - c) / k, (hi - c) / k);
                (xl, xr) = (xl.max(p.min(q)), xr.min(p.max(q)));
            }
        };
        bound(dir.x, dir.y * qy, 0.0, length);
        bound(-dir.y, dir.x * qy, -hw, hw);
        let x0 = (xl + a.x - 0.5).ceil().max(0.0);
        let x1 = ((xr + a.x - 0.5).floor() + 1.0).min(W as f32);
        if x1 > x0 {
            span(y, x0 as usize, x1 as usize);
        }
    }
}

/// Mean pixels per stroke inside the image: covered (centre in the stroke's rectangle) and painted
/// (covered, with brush opacity × stroke opacity above the 1e-3 that `paint` skips).
fn coverage(strokes: &[ScreenStroke], brushes: &[Brush]) -> (f64, f64) {
    let (mut covered, mut painted) = (0u64, 0u64);
    for s in strokes {
        let (a, b) = (s.path[0], s.path[1]);
        let dir = (b - a).normalize();
        let length = a.distance(b);
        spans(s, |y, x0, x1| {
            covered += (x1 - x0) as u64;
            for x in x0..x1 {
                let q = Vec2::new(x as f32 + 0.5, y as f32 + 0.5) - a;
                let (u, v) = (0.5 + dir.perp_dot(q) * 0.5 / s.half_width, q.dot(dir) / length);
                if brushes[s.brush as usize].sample(u, v) * s.opacity > 1e-3 {
                    painted += 1;
                }
            }
        });
    }
    (
        covered as f64 / strokes.len() as f64,
        painted as f64 / strokes.len() as f64,
    )
}

fn fresh_canvas() -> Canvas {
    Canvas::blank(W, H, Vec3::new(0.55, 0.5, 0.42))
}

/// A brush as tiny-skia paint: white, premultiplied, its opacity in alpha.
fn brush_pixmap(b: &Brush) -> Pixmap {
    let mut p = Pixmap::new(b.width, b.height).expect("brush size");
    for (px, &o) in p.data_mut().chunks_exact_mut(4).zip(&b.opacity) {
        px.fill((o * 255.0 + 0.5) as u8);
    }
    p
}

/// `b` box-filtered by 4 in both directions (its size must divide by 4).
fn prescaled(b: &Brush) -> Brush {
    let (w, h) = (b.width as usize / 4, b.height as usize / 4);
    let boxed = |plane: &[f32]| -> Vec<f32> {
        (0..w * h)
            .map(|i| {
                let (x, y) = (i % w * 4, i / w * 4);
                let rows = (y..y + 4).map(|r| plane[r * b.width as usize + x..][..4].iter().sum::<f32>());
                rows.sum::<f32>() / 16.0
            })
            .collect()
    };
    Brush {
        name: format!("{}-prescaled", b.name),
        width: w as u32,
        height: h as u32,
        opacity: boxed(&b.opacity),
        relief: boxed(&b.relief),
    }
}

/// tiny-skia has no per-draw tint: paint the brush's alpha in `rgb` into `out` (premultiplied).
fn tint(brush: &Pixmap, rgb: [u8; 3], out: &mut Pixmap) {
    let [r, g, b] = rgb.map(u16::from);
    for (o, s) in out.data_mut().chunks_exact_mut(4).zip(brush.data().chunks_exact(4)) {
        let a = u16::from(s[3]);
        let mul = |c: u16| ((c * a + 128 + ((c * a + 128) >> 8)) >> 8) as u8;
        o.copy_from_slice(&[mul(r), mul(g), mul(b), s[3]]);
    }
}

/// The brush image (x across, y from the lifting end at the top to the landing end at the bottom)
/// mapped onto the stroke as `paint` maps it: row `height` on `path[0]`, row 0 on `path[1]`.
fn stroke_transform(s: &ScreenStroke, bw: u32, bh: u32) -> Transform {
    let (a, b) = (s.path[0], s.path[1]);
    let length = a.distance(b);
    let dir = (b - a) / length;
    let across = dir.perp() * (2.0 * s.half_width / bw as f32);
    let along = -dir * (length / bh as f32);
    let origin = b - dir.perp() * s.half_width;
    Transform::from_row(across.x, across.y, along.x, along.y, origin.x, origin.y)
}

fn tiny_skia_paint(strokes: &[ScreenStroke], pixmaps: &[Pixmap], scratch: &mut [Pixmap]) -> Pixmap {
    let mut canvas = Pixmap::new(W, H).expect("canvas size");
    let paint = PixmapPaint {
        opacity: OPACITY,
        blend_mode: BlendMode::SourceOver,
        quality: FilterQuality::Bilinear,
    };
    for s in strokes {
        let k = s.brush as usize;
        let rgb = s.color.to_array().map(|c| (c.clamp(0.0, 1.0) * 255.0 + 0.5) as u8);
        tint(&pixmaps[k], rgb, &mut scratch[k]);
        let t = stroke_transform(s, pixmaps[k].width(), pixmaps[k].height());
        canvas.draw_pixmap(0, 0, scratch[k].as_ref(), &paint, t, None);
    }
    canvas
}

/// That tiny-skia draws the same strokes: the first `n` strokes painted both ways over black,
/// the mean over painted pixels of the largest channel difference, and the two painted counts.
fn agreement(n: usize, strokes: &[ScreenStroke], brushes: &[Brush], pixmaps: &[Pixmap]) -> (f32, usize, usize) {
    let mut canvas = fresh_canvas();
    canvas.color.fill(Vec3::ZERO);
    Painter::new(brushes).paint(&strokes[..n], &mut canvas, &mut PaintScratch::default());
    let skia = tiny_skia_paint(&strokes[..n], pixmaps, &mut pixmaps.to_vec());
    let (mut diff, mut by_impasto, mut by_skia) = (0.0, 0, 0);
    for (c, p) in canvas.color.iter().zip(skia.pixels()) {
        let q = Vec3::new(p.red().into(), p.green().into(), p.blue().into()) / 255.0;
        by_impasto += usize::from(c.max_element() > 0.0);
        by_skia += usize::from(p.alpha() > 0);
        diff += (*c - q).abs().max_element();
    }
    (diff / by_impasto.max(by_skia) as f32, by_impasto, by_skia)
}

/// Premultiplied alpha-over of each stroke's colour at constant alpha over its covered pixels, in
/// painter's order, one thread, no sampling: the memory-bound limit.
fn plain_blend(strokes: &[ScreenStroke]) -> Vec<[f32; 4]> {
    let mut buf = vec![[0.0f32; 4]; (W * H) as usize];
    for s in strokes {
        let src = [s.color.x * OPACITY, s.color.y * OPACITY, s.color.z * OPACITY, OPACITY];
        let keep = 1.0 - OPACITY;
        spans(s, |y, x0, x1| {
            let row = y * W as usize;
            for px in &mut buf[row + x0..row + x1] {
                for c in 0..4 {
                    px[c] = src[c] + px[c] * keep;
                }
            }
        });
    }
    buf
}

/// Per-iteration times of one benchmark; criterion runs the warm-up first, so the last `SAMPLES`
/// entries are the measured samples.
#[derive(Default)]
struct Times(Mutex<Vec<Duration>>);

impl Times {
    fn run<O>(&self, iters: u64, mut f: impl FnMut() -> O) -> Duration {
        let start = Instant::now();
        for _ in 0..iters {
            black_box(f());
        }
        let d = start.elapsed();
        self.0.lock().unwrap().push(d / iters as u32);
        d
    }

    fn median(&self) -> f64 {
        let all = self.0.lock().unwrap();
        let mut t: Vec<f64> = all[all.len().saturating_sub(SAMPLES)..]
            .iter()
            .map(Duration::as_secs_f64)
            .collect();
        t.sort_by(f64::total_cmp);
        (t[(t.len() - 1) / 2] + t[t.len() / 2]) / 2.0
    }
}

fn compositor(c: &mut Criterion) {
    let (strokes, brushes) = workload();
    let (covered, painted) = coverage(&strokes, &brushes);
    println!(
        "paint workload: {STROKES} strokes at {W}×{H}, mean {covered:.1} covered pixels per stroke \
         ({painted:.1} with paint on them)"
    );
    let pixmaps: Vec<Pixmap> = brushes.iter().map(brush_pixmap).collect();
    let small: Vec<Pixmap> = brushes.iter().map(|b| brush_pixmap(&prescaled(b))).collect();
    let (mut scratch, mut small_scratch) = (pixmaps.clone(), small.clone());
    for (name, p) in [("tiny-skia", &pixmaps), ("tiny-skia-prescaled", &small)] {
        let (diff, by_impasto, by_skia) = agreement(2000, &strokes, &brushes, p);
        println!(
            "same strokes: the first 2000 painted by impasto ({by_impasto} pixels) and {name} ({by_skia}) \
             differ by {diff:.4} on average (largest channel, 0..1)"
        );
    }
    let one_thread = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
    let painter = Painter::new(&brushes);
    let mut paint_scratch = PaintScratch::default();

    let [impasto, impasto_1t, skia, skia_small, plain] = <[Times; 5]>::default();
    let mut g = c.benchmark_group("paint-300k");
    g.sample_size(SAMPLES);
    g.sampling_mode(SamplingMode::Flat);
    g.warm_up_time(Duration::from_millis(500));
    g.measurement_time(Duration::from_secs(10));
    g.bench_function("impasto", |b| {
        b.iter_custom(|n| {
            impasto.run(n, || {
                let mut canvas = fresh_canvas();
                painter.paint(&strokes, &mut canvas, &mut paint_scratch);
                canvas
            })
        })
    });
    g.bench_function("impasto-1-thread", |b| {
        b.iter_custom(|n| {
            impasto_1t.run(n, || {
                let mut canvas = fresh_canvas();
                one_thread.install(|| painter.paint(&strokes, &mut canvas, &mut paint_scratch));
                canvas
            })
        })
    });
    g.bench_function("tiny-skia", |b| {
        b.iter_custom(|n| skia.run(n, || tiny_skia_paint(&strokes, &pixmaps, &mut scratch)))
    });
    g.bench_function("tiny-skia-prescaled", |b| {
        b.iter_custom(|n| skia_small.run(n, || tiny_skia_paint(&strokes, &small, &mut small_scratch)))
    });
    g.bench_function("plain-blend", |b| {
        b.iter_custom(|n| plain.run(n, || plain_blend(&strokes)))
    });
    g.finish();

    let [t, t1, ts_full, ts_small, tp] = [&impasto, &impasto_1t, &skia, &skia_small, &plain].map(Times::median);
    println!(
        "paint-300k medians: impasto {t:.3} s (1 thread {t1:.3} s), tiny-skia {ts_full:.3} s \
         (prescaled {ts_small:.3} s), plain blend {tp:.3} s"
    );
    let met = |ok: bool| if ok { "met" } else { "MISSED" };
    println!(
        "  impasto vs tiny-skia: {:.2}× faster ({:.2}× per core); vs tiny-skia-prescaled {:.2}× ({:.2}× per core)",
        ts_full / t,
        ts_full / t1,
        ts_small / t,
        ts_small / t1
    );
    println!(
        "  impasto vs plain blend: {:.2}× slower ({:.2}× per core)",
        t / tp,
        t1 / tp
    );
    println!(
        "  targets: under 1.5 s {}; ≥3× tiny-skia {} ({} per core); within 4× of plain blend {} ({} per core)",
        met(t < 1.5),
        met(ts_full / t >= 3.0),
        met(ts_full / t1 >= 3.0),
        met(t / tp <= 4.0),
        met(t1 / tp <= 4.0)
    );
}

criterion_group!(benches, compositor);
criterion_main!(benches);
