//! Bytes as a `pattern --layers` file: the text up to the first NUL byte is the TOML file, and
//! the bytes after it an image `map.png` beside it, which the file may name as a colour, flow or
//! mask map or a brush. Runs `read_layers_file` and `layers::check` as `impasto pattern` does;
//! when a pattern is accepted and its work is tiny, makes it, its displacement and normal maps,
//! and its stroke ids, and asserts their sizes and that every height is within 0..1.
#![no_main]

mod common;

use impasto::uvmaps::{self, displace, layers};

/// Patterns larger than this (pixels) are only read, not checked: resampling a mask to a 16384²
/// pattern takes seconds, and the fuzzer has to stay fast.
const MAX_CHECKED_AREA: i64 = 1 << 20;

/// Patterns larger than this (pixels) are checked but not made.
const MAX_MADE_AREA: u32 = 128 * 128;

/// The most stamped pixels (the library's own estimate: strokes × (overhead + length² / aspect))
/// of a pattern that is made: a few milliseconds.
const MAX_MADE_WORK: f64 = 2e5;

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let (text, map) = match data.iter().position(|&b| b == 0) {
        Some(i) => (&data[..i], &data[i + 1..]),
        None => (data, &[][..]),
    };
    common::file("map.png", map);
    let Ok(input) = layers::read_layers_file(&common::file("layers.toml", text)) else {
        return;
    };
    if let Some(size) = &input.size {
        if let [w, h] = size.value[..] {
            if (1..=16384).contains(&w) && (1..=16384).contains(&h) && w * h > MAX_CHECKED_AREA {
                return;
            }
        }
    }
    let Ok((spec, relief)) = layers::check(&input) else {
        return;
    };
    let (w, h) = (spec.width, spec.height);
    let area = f64::from(w) * f64::from(h);
    let work: f64 = spec
        .layers
        .iter()
        .map(|l| {
            let long = f64::from(l.stroke_size.max(l.stroke_size_variation)) * f64::from(w);
            let aspect = l
                .brushes
                .iter()
                .map(|b| f64::from(b.aspect()))
                .fold(f64::MAX, f64::min)
                .max(1e-3);
            f64::from(l.amount) * (100.0 + (long * long / aspect).min(area))
        })
        .sum();
    if w * h > MAX_MADE_AREA || work > MAX_MADE_WORK {
        return;
    }
    let pattern = uvmaps::generate(&spec);
    assert_eq!((pattern.width(), pattern.height()), (w, h));
    assert_eq!(pattern.premultiplied().len(), 4 * (w * h) as usize);
    let height = displace::displacement(&pattern, &relief.levels);
    if let Some(bad) = height.heights.iter().find(|v| !(0.0..=1.0).contains(*v)) {
        panic!("height {bad} outside 0..1 with {:?}", relief.levels);
    }
    assert_eq!(height.normal_map(relief.normal_strength).len(), 3 * (w * h) as usize);
    let _ = height.encode_png();
    let ids = uvmaps::stroke_indices(&spec);
    let strokes: u32 = spec.layers.iter().map(|l| l.amount).sum();
    assert_eq!(ids.len(), (w * h) as usize);
    assert!(
        ids.iter().all(|&id| id <= strokes),
        "a stroke id past the {strokes} strokes"
    );
});
