//! Issue 24's brushwork measures (`impasto::measure::brushwork`, `impasto measure`): known answers
//! on drawn images, the paintings' faces pinned to the issue's figures, a render measured in
//! memory and from its PNG alike, and the issue's targets for the default portrait and bare heads.

mod common;

use std::path::Path;
use std::process::Command;

use impasto::measure::brushwork::{self, Brushwork, MAX_LAG, Plane, Region};
use impasto::rng::{Stream, hash};
use impasto::scene::Overrides;
use impasto::{FrameBuffers, Scene};

/// A `w × h` luminance drawn by `f`, measured over all of it but a 20 px border, at its own scale
/// (the face taken as 400 px wide).
fn measure_drawn(w: usize, h: usize, f: impl Fn(f32, f32) -> f32) -> Brushwork {
    let luma = Plane::new(w, h, (0..w * h).map(|i| f((i % w) as f32, (i / w) as f32)).collect());
    let inside = |i: usize| (20..w - 20).contains(&(i % w)) && (20..h - 20).contains(&(i / w));
    let mask = Plane::new(w, h, (0..w * h).map(inside).collect());
    brushwork::brushwork(&luma, &mask, brushwork::FACE_WIDTH).unwrap()
}

/// Stripes of period 8 px whose normal is at `angle` radians.
fn stripes(angle: f32) -> impl Fn(f32, f32) -> f32 {
    move |x, y| 0.5 + 0.3 * (std::f32::consts::TAU / 8.0 * (x * angle.cos() + y * angle.sin())).sin()
}

#[test]
fn parallel_stripes_are_coherent_and_long_at_any_angle() {
    for degrees in [0.0f32, 30.0, 90.0, 135.0] {
        let m = measure_drawn(200, 200, stripes(degrees.to_radians()));
        assert!(m.coherence > 0.98 && m.blurred_coherence > 0.98, "{degrees}°: {m:?}");
        // Along a stripe nothing changes (but for the Sobel gradients' bias of under a degree off
        // the axes, 0.94 at 39 px at 30°); across, the correlation is cos(2π d / 8): 0.71 at 1 px,
        // 0 at 2.
        assert_eq!(m.length_scale, MAX_LAG + 1, "{degrees}°: {m:?}");
        assert!(m.along.iter().all(|&r| r > 0.9), "{degrees}°: {:?}", m.along);
        assert_eq!(m.width_scale, 2, "{degrees}°: {:?}", m.across);
        assert_eq!(m.bare_fraction, None);
    }
}

/// White noise, 0..1, from a fixed stream.
fn noise(w: usize, h: usize, seed: u64) -> Vec<f32> {
    let mut s = Stream::new(hash(&[seed]));
    (0..w * h).map(|_| s.f32()).collect()
}

#[test]
fn isotropic_noise_is_incoherent_and_short() {
    let (w, h) = (200, 200);
    let n = noise(w, h, 1);
    let m = measure_drawn(w, h, |x, y| n[y as usize * w + x as usize]);
    assert!(m.coherence < 0.25, "{m:?}");
    assert!(m.length_scale <= 2 && m.width_scale <= 2, "{m:?}");
}

/// Bands 4 px tall of dashes `dash` px long, each dash one random grey, each band shifted by a
/// random phase: along a band the luminance's correlation falls as 1 − d / dash, so it is 0.5
/// at half a dash and below from the next pixel (5, 7 and 11 px for 8, 12 and 20 px dashes).
fn dashes(dash: usize, seed: u64) -> impl Fn(f32, f32) -> f32 {
    let greys = noise(64, 400, seed);
    move |x, y| {
        let band = y as usize / 4;
        let phase = (greys[band * 64 + 63] * dash as f32) as usize;
        greys[band * 64 + (x as usize + phase) / dash % 63]
    }
}

#[test]
fn dashes_measure_half_their_length() {
    for dash in [8, 12, 20] {
        let m = measure_drawn(400, 300, dashes(dash, dash as u64));
        let half = dash as f32 / 2.0;
        eprintln!(
            "dashes {dash} px: length scale {} px, width scale {} px",
            m.length_scale, m.width_scale
        );
        assert!(
            (m.length_scale as f32 - half).abs() <= 1.5,
            "dashes {dash} px: length scale {} px, not near {half}: {:?}",
            m.length_scale,
            m.along
        );
        assert!(m.width_scale <= 4, "dashes {dash} px: {m:?}");
    }
}

#[test]
fn a_crossed_hatch_is_less_coherent() {
    let single = measure_drawn(200, 200, stripes(0.3));
    // A second hatch laid over the first at 90°: every window holds both directions.
    let (a, b) = (stripes(0.3), stripes(0.3 + std::f32::consts::FRAC_PI_2));
    let over = measure_drawn(200, 200, |x, y| 0.5 * (a(x, y) + b(x, y)));
    // Groups of hatching turned against their neighbours: 24 px squares, alternately at 0° and
    // 60°, each square one direction.
    let (c, d) = (stripes(0.0), stripes(60f32.to_radians()));
    let groups = measure_drawn(240, 240, |x, y| {
        if (x as usize / 24 + y as usize / 24).is_multiple_of(2) {
            c(x, y)
        } else {
            d(x, y)
        }
    });
    eprintln!(
        "coherence: one hatch {:.3}, crossed {:.3}, groups {:.3}",
        single.coherence, over.coherence, groups.coherence
    );
    assert!(
        over.coherence < 0.3 && over.coherence < single.coherence - 0.6,
        "crossed {over:?}, single {single:?}"
    );
    assert!(
        groups.coherence < single.coherence - 0.05 && groups.coherence > over.coherence,
        "groups {groups:?}, single {single:?}"
    );
}

/// The issue's figures for a painting's face (coherence, blurred coherence, length scale) hold
/// within ±0.03 and ±1 px.
fn assert_painting(file: &str, face: [u32; 4], width: f32, (coherence, blurred, length): Figures) {
    let Some(shared) = common::shared_dir() else {
        return;
    };
    let path = shared.join("reference").join(file);
    let m = brushwork::measure_image(&path, &Region::Box(face, width)).unwrap();
    eprintln!("{file}: {}", m.table().replace('\n', "; "));
    assert!(
        (m.coherence - coherence).abs() <= 0.03 && (m.blurred_coherence - blurred).abs() <= 0.03,
        "{file}: coherence {:.3} / {:.3}, the issue's {coherence} / {blurred}",
        m.coherence,
        m.blurred_coherence
    );
    assert!(
        m.length_scale.abs_diff(length) <= 1,
        "{file}: length scale {} px, the issue's {length}: {:?}",
        m.length_scale,
        m.along
    );
    assert_eq!((m.face_width, m.bare_fraction), (width, None));
}

/// Coherence, blurred coherence and length scale.
type Figures = (f32, f32, u32);

/// The issue's paintings: file, face box, face width and the figures it read.
const PAINTINGS: [(&str, [u32; 4], f32, Figures); 3] = [
    (
        "van-gogh-self-portrait-grey-felt-hat-1887.jpg",
        [300, 450, 800, 950],
        330.0,
        (0.34, 0.45, 7),
    ),
    (
        "van-gogh-self-portrait-1889-orsay.jpg",
        [330, 250, 780, 700],
        330.0,
        (0.47, 0.57, 9),
    ),
    (
        "van-gogh-self-portrait-straw-hat-1887.jpg",
        [250, 300, 600, 700],
        300.0,
        (0.27, 0.36, 6),
    ),
];

#[test]
fn the_paintings_read_as_the_issue_says() {
    for (file, face, width, figures) in PAINTINGS {
        assert_painting(file, face, width, figures);
    }
}

/// The scene or mesh at `path` rendered at `width × height` and measured.
fn measure_render(path: &Path, width: u32, height: u32) -> Brushwork {
    let overrides = Overrides {
        width: Some(width),
        height: Some(height),
        ..Overrides::default()
    };
    let scene = match path.extension().and_then(|e| e.to_str()) {
        Some("toml") => Scene::load_with(path, &overrides),
        _ => Scene::for_mesh(path, &overrides),
    }
    .unwrap();
    let model = impasto::prepare(&scene, &|_| {}).unwrap();
    let mut buffers = FrameBuffers::default();
    let frame = impasto::render_frame(
        &model,
        &impasto::check_frame(&model, &model.frame_spec()).expect("a paintable view"),
        &mut buffers,
    );
    let m = brushwork::measure_frame(&model, &frame).unwrap();
    eprintln!(
        "{} at {width}×{height}: {}",
        path.display(),
        m.table().replace('\n', "; ")
    );
    m
}

fn portrait() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/portrait.toml")
}

#[test]
fn a_render_measures_as_its_png_and_face_mask_do() {
    let dir = common::scratch("measure-png");
    let (png, mask) = (dir.join("p.png"), dir.join("face.png"));
    let run = |args: &[&std::ffi::OsStr]| {
        let out = Command::new(env!("CARGO_BIN_EXE_impasto")).args(args).output().unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        serde_json::from_slice::<serde_json::Value>(&out.stdout).unwrap()
    };
    let size = ["--width", "320", "--height", "400", "-q"].map(std::ffi::OsStr::new);
    let s = |t: &'static str| std::ffi::OsStr::new(t);
    let rendered = run(&[
        s("measure"),
        portrait().as_os_str(),
        s("--json"),
        s("--write-mask"),
        mask.as_os_str(),
    ]
    .into_iter()
    .chain(size)
    .collect::<Vec<_>>());
    let status = Command::new(env!("CARGO_BIN_EXE_impasto"))
        .args([s("render"), portrait().as_os_str(), s("-o"), png.as_os_str()])
        .args(size)
        .status()
        .unwrap();
    assert!(status.success());
    // The mask's own face width is the render's: the same mask, the same percentiles.
    let read = run(&[
        s("measure"),
        png.as_os_str(),
        s("--mask"),
        mask.as_os_str(),
        s("--json"),
    ]);
    for key in [
        "coherence",
        "blurred_coherence",
        "length_scale",
        "width_scale",
        "face_width",
        "along",
    ] {
        assert_eq!(rendered[key], read[key], "{key}");
    }
    for key in ["bare_fraction", "figure_bare_fraction"] {
        assert!(rendered[key].is_number() && read[key].is_null(), "{key}");
    }
}

#[test]
fn bad_faces_are_refused_by_name() {
    let dir = common::scratch("measure-errors");
    let (image, small, black) = (dir.join("i.png"), dir.join("small.png"), dir.join("black.png"));
    image::RgbImage::new(64, 48).save(&image).unwrap();
    image::GrayImage::new(32, 48).save(&small).unwrap();
    image::GrayImage::new(64, 48).save(&black).unwrap();
    let error = |args: &[&str]| {
        let out = Command::new(env!("CARGO_BIN_EXE_impasto"))
            .arg("measure")
            .arg(&image)
            .args(args)
            .output()
            .unwrap();
        assert!(!out.status.success(), "{args:?} succeeded");
        String::from_utf8_lossy(&out.stderr).into_owned()
    };
    let e = error(&["--box", "10,10,80,40", "--face-width", "50"]);
    assert!(e.contains("--box 10,10,80,40") && e.contains("64×48"), "{e}");
    let e = error(&["--box", "10,10,40", "--face-width", "50"]);
    assert!(e.contains("--box 10,10,40: expected four whole numbers"), "{e}");
    let e = error(&["--mask", small.to_str().unwrap()]);
    assert!(
        e.contains("small.png") && e.contains("32×48") && e.contains("64×48"),
        "{e}"
    );
    let e = error(&["--mask", black.to_str().unwrap()]);
    assert!(e.contains("black.png") && e.contains("no white pixel"), "{e}");
    // A face too small to survive the erosion once scaled.
    let e = error(&["--box", "10,10,20,20", "--face-width", "400"]);
    assert!(e.contains("i.png") && e.contains("eroded by 8 px"), "{e}");
    let e = error(&["--width", "100", "--box", "0,0,64,48", "--face-width", "60"]);
    assert!(e.contains("--width") && e.contains("is an image"), "{e}");
}

/// Issue 24's "Done when" on a render at 800 × 1000: coherence ≤ 0.50, ≤ 0.60 after the blur,
/// an along-stroke length scale ≤ 11 px and at most 3% of the surface under no stroke.
fn assert_done_when(path: &Path) {
    let m = measure_render(path, 800, 1000);
    let bare = m.bare_fraction.unwrap();
    let missed: Vec<String> = [
        (m.coherence > 0.50, format!("coherence {:.3} > 0.50", m.coherence)),
        (
            m.blurred_coherence > 0.60,
            format!("blurred coherence {:.3} > 0.60", m.blurred_coherence),
        ),
        (m.length_scale > 11, format!("length scale {} px > 11", m.length_scale)),
        (bare > 0.03, format!("{:.1}% bare > 3%", 100.0 * bare)),
    ]
    .into_iter()
    .filter_map(|(missed, what)| missed.then_some(what))
    .collect();
    assert!(missed.is_empty(), "{}: {}", path.display(), missed.join(", "));
}

#[test]
fn the_default_portrait_meets_issue_24s_brushwork_targets() {
    assert_done_when(&portrait());
}

#[test]
fn lee_perry_smith_meets_issue_24s_brushwork_targets() {
    if let Some(mesh) = common::mesh("LeePerrySmith.glb") {
        assert_done_when(&mesh);
    }
}

#[test]
fn snowden_meets_issue_24s_brushwork_targets() {
    if let Some(mesh) = common::mesh("snowden.obj") {
        assert_done_when(&mesh);
    }
}
