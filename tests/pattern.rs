//! `impasto pattern`: strokes follow the flow map (orientation measured from the image), `amount`
//! is the stroke count, the mask's black gets no paint, the displacement is a monotone function of
//! luminance through the levels, and bad input fails cleanly, naming what is wrong, writing nothing.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

use impasto::uvmaps::layers::{self, LayerInput, MapValue, PatternInput};
use impasto::uvmaps::{Given, Levels, displace, generate};

fn impasto() -> Command {
    Command::new(env!("CARGO_BIN_EXE_impasto"))
}

/// One layer of `brush` strokes in flat white along a uniform `flow`, on a `size`² pattern.
fn one_layer(size: i64, flow: [f32; 2], amount: i64, stroke_size: f64) -> PatternInput {
    PatternInput {
        base: PathBuf::new(),
        size: Some(Given::new(vec![size, size], "test")),
        seed: 3,
        layers: vec![LayerInput {
            name: "test".into(),
            color: Given::new(MapValue::Text("#ffffff".into()), "test"),
            flow: Given::new(MapValue::Numbers(flow.to_vec()), "test"),
            brush: Given::new("general-1".into(), "test"),
            mask: None,
            use_mask: true,
            amount: Given::new(amount, "test"),
            stroke_size: Given::new(stroke_size, "test"),
            stroke_size_variation: None,
        }],
        levels: None,
        output_range: None,
        normal_strength: None,
    }
}

/// The pattern's alpha, 0..1, and its width.
fn alpha(input: &PatternInput) -> (Vec<f32>, usize) {
    let (spec, _) = layers::check(input).unwrap();
    let p = generate(&spec);
    let a = p.straight_rgba().chunks_exact(4).map(|c| c[3] as f32 / 255.0).collect();
    (a, p.width() as usize)
}

/// The strokes' orientation in degrees, 0..180 counter-clockwise from +x with y up, from the
/// structure tensor of the alpha: gradients run across strokes, so the strokes lie 90° from the
/// dominant gradient. Also the anisotropy (1 = perfectly one direction, 0 = none).
fn orientation(a: &[f32], w: usize) -> (f32, f32) {
    let h = a.len() / w;
    let (mut xx, mut yy, mut xy) = (0.0f64, 0.0f64, 0.0f64);
    for y in 1..h - 1 {
        for x in 1..w - 1 {
            let gx = (a[y * w + x + 1] - a[y * w + x - 1]) as f64;
            // y up: the gradient's y is the rows above minus below.
            let gy = (a[(y - 1) * w + x] - a[(y + 1) * w + x]) as f64;
            xx += gx * gx;
            yy += gy * gy;
            xy += gx * gy;
        }
    }
    let gradient = 0.5 * (2.0 * xy).atan2(xx - yy);
    let stroke = (gradient.to_degrees() + 90.0).rem_euclid(180.0);
    let anisotropy = ((xx - yy).powi(2) + 4.0 * xy * xy).sqrt() / (xx + yy);
    (stroke as f32, anisotropy as f32)
}

fn angle_gap(a: f32, b: f32) -> f32 {
    let d = (a - b).rem_euclid(180.0);
    d.min(180.0 - d)
}

#[test]
fn strokes_lie_along_a_uniform_flow() {
    for (flow, want) in [
        ([1.0, 0.0], 0.0),
        ([0.0, 1.0], 90.0),
        ([1.0, 1.0], 45.0),
        ([-1.0, 0.5], 153.43),
    ] {
        let (a, w) = alpha(&one_layer(400, flow, 60, 0.12));
        let (got, anisotropy) = orientation(&a, w);
        assert!(
            // Central differences favour the pixel axes a little: 147° measured for 153°.
            angle_gap(got, want) < 8.0,
            "flow {flow:?}: strokes at {got:.1}°, want {want}°"
        );
        assert!(anisotropy > 0.3, "flow {flow:?}: anisotropy {anisotropy:.2}");
    }
}

#[test]
fn strokes_follow_a_flow_map_image() {
    let dir = common::scratch("pattern-flow-image");
    // Left half flows right (x), right half flows up (y): (255, 128) and (128, 255).
    let flow = image::RgbImage::from_fn(200, 200, |x, _| {
        if x < 100 {
            image::Rgb([255, 128, 0])
        } else {
            image::Rgb([128, 255, 0])
        }
    });
    flow.save(dir.join("flow.png")).unwrap();
    let mut input = one_layer(400, [0.0, 0.0], 80, 0.08);
    input.base = dir.clone();
    input.layers[0].flow = Given::new(MapValue::Text("flow.png".into()), "test");
    let (a, w) = alpha(&input);
    let half = |from: usize| -> Vec<f32> {
        (0..400)
            .flat_map(|y| (from + 40..from + 160).map(move |x| (x, y)))
            .map(|(x, y)| a[y * w + x])
            .collect()
    };
    let (left, _) = orientation(&half(0), 120);
    let (right, _) = orientation(&half(200), 120);
    assert!(angle_gap(left, 0.0) < 8.0, "left half at {left:.1}°");
    assert!(angle_gap(right, 90.0) < 8.0, "right half at {right:.1}°");
}

/// Connected groups of pixels with alpha above one half (4-connected).
fn blobs(a: &[f32], w: usize) -> usize {
    let mut seen = vec![false; a.len()];
    let mut count = 0;
    for start in 0..a.len() {
        if seen[start] || a[start] <= 0.5 {
            continue;
        }
        count += 1;
        let mut stack = vec![start];
        seen[start] = true;
        while let Some(i) = stack.pop() {
            let (x, y) = (i % w, i / w);
            let mut visit = |j: usize| {
                if !seen[j] && a[j] > 0.5 {
                    seen[j] = true;
                    stack.push(j);
                }
            };
            if x > 0 {
                visit(i - 1);
            }
            if x + 1 < w {
                visit(i + 1);
            }
            if y > 0 {
                visit(i - w);
            }
            if i + w < a.len() {
                visit(i + w);
            }
        }
    }
    count
}

#[test]
fn amount_is_the_number_of_strokes() {
    // Small strokes (about 16 × 6 px) on 600²: few touch, so the blobs count the strokes.
    let count = |amount| {
        let (a, w) = alpha(&one_layer(600, [1.0, 0.0], amount, 0.027));
        blobs(&a, w)
    };
    let (few, more) = (count(20), count(80));
    assert!((17..=20).contains(&few), "20 strokes made {few} blobs");
    assert!((68..=80).contains(&more), "80 strokes made {more} blobs");
}

#[test]
fn the_mask_black_gets_no_paint() {
    let dir = common::scratch("pattern-mask");
    // The left half black, the right white, at half the pattern's size (masks are read in UV).
    image::GrayImage::from_fn(128, 128, |x, _| image::Luma([if x < 64 { 0 } else { 255 }]))
        .save(dir.join("mask.png"))
        .unwrap();
    let mut input = one_layer(256, [0.0, 1.0], 2000, 0.1);
    input.base = dir.clone();
    input.layers[0].mask = Some(Given::new("mask.png".into(), "test"));
    let (a, w) = alpha(&input);
    let (mut left, mut right) = (0.0f32, 0.0f32);
    for (i, v) in a.iter().enumerate() {
        match i % w {
            x if x < 127 => left = left.max(*v),
            x if x > 129 => right += v / (127.0 * 256.0),
            _ => {}
        }
    }
    assert_eq!(left, 0.0, "paint under the black half");
    assert!(right > 0.9, "the white half is only {right:.2} covered");
    // Turned off, the mask no longer holds paint back.
    input.layers[0].use_mask = false;
    let (a, w) = alpha(&input);
    assert!(a.iter().enumerate().any(|(i, v)| i % w < 127 && *v > 0.5));
}

#[test]
fn displacement_is_monotone_in_luminance_with_the_levels() {
    let dir = common::scratch("pattern-displacement");
    // A colour map with every shade, so the pattern has many luminances.
    image::RgbImage::from_fn(64, 64, |x, y| {
        image::Rgb([(x * 4) as u8, (y * 4) as u8, ((x + y) * 2) as u8])
    })
    .save(dir.join("colour.png"))
    .unwrap();
    let (out, height) = (dir.join("p.png"), dir.join("p.height.png"));
    let status = impasto()
        .args([
            "pattern",
            "--color",
            "colour.png",
            "--flow",
            "1,0.3",
            "--brush",
            "short",
        ])
        .args([
            "--amount",
            "1500",
            "--stroke-size",
            "0.1",
            "--stroke-size-variation",
            "0.05",
        ])
        .args([
            "--size",
            "256x256",
            "--levels",
            "0.2,0.8,1.6",
            "--output-range",
            "0.1,0.9",
        ])
        .args([
            "-o",
            "p.png",
            "--displacement",
            "p.height.png",
            "--normal",
            "p.normal.png",
        ])
        .current_dir(&dir)
        .status()
        .unwrap();
    assert!(status.success());
    let pattern = image::open(&out).unwrap().to_rgba8();
    let heights = image::open(&height).unwrap().into_luma16();
    assert_eq!(heights.dimensions(), (256, 256));
    let levels = Levels {
        black: 0.2,
        white: 0.8,
        gamma: 1.6,
        out_low: 0.1,
        out_high: 0.9,
    };
    let mut pairs: Vec<(f32, u16)> = pattern
        .pixels()
        .zip(heights.pixels())
        .map(|(p, h)| {
            // Premultiply back: the displacement is of the pattern over black.
            let a = p[3] as u32;
            let pre = |c: u8| ((c as u32 * a + 127) / 255) as u8;
            (displace::luminance([pre(p[0]), pre(p[1]), pre(p[2]), p[3]]), h[0])
        })
        .collect();
    // The PNG's straight alpha loses a little against the premultiplied pattern: within 1%.
    for (lum, h) in &pairs {
        let want = levels.apply(*lum);
        assert!(
            (*h as f32 / 65535.0 - want).abs() < 0.01,
            "luminance {lum}: {h} vs {want}"
        );
    }
    pairs.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut bins: Vec<u32> = pairs.iter().map(|p| (p.0 * 100.0) as u32).collect();
    bins.dedup();
    let distinct = bins.len();
    assert!(distinct > 40, "only {distinct} luminance steps");
    // Monotone: a clearly brighter pixel is never lower.
    let lowest_above = |i: usize| pairs[i..].iter().map(|p| p.1).min().unwrap();
    for i in (0..pairs.len()).step_by(97) {
        let brighter = pairs.partition_point(|p| p.0 <= pairs[i].0 + 0.01);
        if brighter < pairs.len() {
            assert!(
                lowest_above(brighter) + 700 >= pairs[i].1,
                "not monotone at luminance {}",
                pairs[i].0
            );
        }
    }
    let normal = image::open(dir.join("p.normal.png")).unwrap().to_rgb8();
    assert_eq!(normal.dimensions(), (256, 256));
    // Flat canvas and stroke bodies face out (+z, blue high); edges tilt.
    assert!(normal.pixels().filter(|p| p[2] > 250).count() > 256 * 256 / 4);
    assert!(normal.pixels().any(|p| p[0] < 100 || p[0] > 156));
}

#[test]
fn a_layers_file_composites_in_order_and_is_deterministic() {
    let dir = common::scratch("pattern-layers");
    let toml = "size = [200, 100]\nseed = 9\n\n[[layer]]\nname = \"under\"\ncolor = \"#ff0000\"\nflow = [1, 0]\nbrush = \"general\"\namount = 400\nstroke_size = 0.1\n\n[[layer]]\nname = \"over\"\ncolor = \"#0000ff\"\nflow = [0, 1]\nbrush = \"long-1\"\namount = 400\nstroke_size = 0.1\nstroke_size_variation = 0.05\n";
    std::fs::write(dir.join("two.toml"), toml).unwrap();
    let run = |out: &str| {
        let status = impasto()
            .args(["pattern", "--layers", "two.toml", "-o", out])
            .current_dir(&dir)
            .status()
            .unwrap();
        assert!(status.success());
        std::fs::read(dir.join(out)).unwrap()
    };
    let (a, b) = (run("a.png"), run("b.png"));
    assert_eq!(a, b, "same inputs, different bytes");
    let img = image::load_from_memory(&a).unwrap().to_rgba8();
    assert_eq!(img.dimensions(), (200, 100));
    // Both layers show, the blue one on top wherever it is opaque.
    let red = img.pixels().filter(|p| p[0] > 200 && p[2] < 50 && p[3] == 255).count();
    let blue = img.pixels().filter(|p| p[2] > 200 && p[0] < 50 && p[3] == 255).count();
    assert!(red > 500 && blue > 1000, "red {red}, blue {blue}");
    // Another seed moves the strokes.
    let status = impasto()
        .args(["pattern", "--layers", "two.toml", "--seed", "10", "-o", "c.png"])
        .current_dir(&dir)
        .status()
        .unwrap();
    assert!(status.success());
    assert_ne!(std::fs::read(dir.join("c.png")).unwrap(), a);
}

/// Runs `impasto pattern ARGS` in `dir`: it must fail with one error line holding every `want`
/// and leave no file behind.
fn fails(dir: &Path, args: &[&str], want: &[&str]) {
    let before: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    let out = impasto().arg("pattern").args(args).current_dir(dir).output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "{args:?} succeeded");
    assert_eq!(out.status.code(), Some(1), "{args:?}: {stderr}");
    assert_eq!(stderr.lines().count(), 1, "{args:?}: {stderr}");
    for w in want {
        assert!(stderr.contains(w), "{args:?}: `{w}` not in {stderr}");
    }
    let after: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(before, after, "{args:?} left files behind");
}

#[test]
fn bad_input_fails_naming_it_and_writes_nothing() {
    let dir = common::scratch("pattern-errors");
    image::RgbImage::new(64, 64).save(dir.join("c.png")).unwrap();
    image::GrayImage::new(64, 32).save(dir.join("wide.png")).unwrap();
    std::fs::write(dir.join("text.png"), "not an image").unwrap();
    // The flags of a good layer, with some replaced or added.
    let with = |changes: &[(&'static str, &'static str)]| -> Vec<&'static str> {
        let mut flags = vec![
            ("--color", "c.png"),
            ("--flow", "1,0"),
            ("--brush", "general-1"),
            ("--amount", "10"),
            ("--stroke-size", "0.1"),
            ("-o", "p.png"),
        ];
        for &(flag, value) in changes {
            match flags.iter_mut().find(|f| f.0 == flag) {
                Some(f) => f.1 = value,
                None => flags.push((flag, value)),
            }
        }
        flags.into_iter().flat_map(|(f, v)| [f, v]).collect()
    };
    fails(
        &dir,
        &with(&[("--color", "missing.png")]),
        &["--color", "missing.png", "no such file"],
    );
    fails(
        &dir,
        &with(&[("--color", "text.png")]),
        &["text.png", "cannot read the colour map"],
    );
    fails(&dir, &with(&[("--mask", "wide.png")]), &["wide.png", "64×32", "64×64"]);
    fails(
        &dir,
        &with(&[("--size", "640x64")]),
        &["c.png", "colour map is 64×64", "640×64"],
    );
    fails(&dir, &with(&[("--brush", "no-such")]), &["--brush", "catalogue"]);
    fails(&dir, &with(&[("--amount", "0")]), &["--amount", "amount 0"]);
    fails(&dir, &with(&[("--color", "#12345")]), &["--color", "#rrggbb"]);
    fails(
        &dir,
        &with(&[("--levels", "0.9,0.1,1"), ("--displacement", "d.png")]),
        &["--levels", "black"],
    );
    fails(
        &dir,
        &with(&[("--levels", "0.1,0.9,1")]),
        &["--levels", "--displacement"],
    );
    fails(&dir, &with(&[("-o", "p.jpg")]), &["p.jpg", ".png"]);
    fails(
        &dir,
        &with(&[("--normal", "p.png")]),
        &["--normal p.png", "same file as -o p.png"],
    );
    fails(&dir, &["--flow", "1,0", "-o", "p.png"], &["--color"]);
    // A layers file: an unknown key and a bad value, each at its line.
    std::fs::write(
        dir.join("typo.toml"),
        "[[layer]]\ncolor = \"c.png\"\nflow = [1, 0]\nbrush = \"short\"\namount = 10\nstroke_size = 0.1\nstrok_size_variation = 0.2\n",
    )
    .unwrap();
    fails(
        &dir,
        &["--layers", "typo.toml", "-o", "p.png"],
        &["typo.toml:7:", "strok_size_variation"],
    );
    std::fs::write(
        dir.join("value.toml"),
        "[[layer]]\ncolor = \"c.png\"\nflow = [0, 0]\nbrush = \"short\"\namount = 10\nstroke_size = 0.1\n",
    )
    .unwrap();
    fails(
        &dir,
        &["--layers", "value.toml", "-o", "p.png"],
        &["value.toml:3:", "flow"],
    );
    fails(&dir, &["--layers", "none.toml", "-o", "p.png"], &["none.toml"]);
}

#[test]
fn the_plane_studies_make_their_patterns() {
    let scenes = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes");
    for (file, layers, coverage) in [("plane-1-layer.toml", 1, 0.9), ("plane-3-layers.toml", 3, 0.9)] {
        let input = layers::read_layers_file(&scenes.join(file)).unwrap();
        let (spec, _) = layers::check(&input).unwrap();
        assert_eq!(spec.layers.len(), layers, "{file}");
        assert_eq!((spec.width, spec.height), (1024, 1024), "{file}");
        let pattern = generate(&spec);
        // Mostly covered: at least half-opaque paint over the share of the plane the study covers.
        let painted = pattern.premultiplied().chunks_exact(4).filter(|p| p[3] >= 128).count();
        let share = painted as f32 / (1024.0 * 1024.0);
        assert!(share > coverage, "{file}: only {share:.3} of the plane painted");
    }
}
