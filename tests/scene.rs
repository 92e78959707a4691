//! Scene files: defaults, overrides, and errors that name file, line and key.

use std::path::Path;

use impasto::Scene;
use impasto::scene::{MaskSelector, Overrides};
use impasto::vocab::{FlowMode, Palette, Preset, UpAxis};

const MINIMAL: &str = r#"
[[mesh]]
builtin = "head"

[[layer]]
name = "skin"
spacing = 0.01
size = 0.01
"#;

fn parse_err(text: &str) -> String {
    Scene::parse(text, Some(Path::new("portrait.toml")))
        .expect_err("should fail")
        .to_string()
}

#[test]
fn minimal_scene_gets_defaults() {
    let s = Scene::parse(MINIMAL, None).unwrap();
    assert_eq!(s.file.width, 1024);
    assert_eq!(s.file.lighting.preset, Preset::Broad);
    assert_eq!(s.file.layers[0].brush, "general");
    assert_eq!(s.file.layers[0].flow, FlowMode::CurvatureMin);
}

#[test]
fn unknown_key_names_file_line_table_and_suggestion() {
    let text = MINIMAL.replace("size = 0.01", "sise = 0.01");
    let e = parse_err(&text);
    assert!(e.starts_with("portrait.toml:8:1:"), "{e}");
    assert!(e.contains("unknown key `sise` in [[layer]]"), "{e}");
    assert!(e.contains("did you mean `size`?"), "{e}");
}

#[test]
fn wrong_type_and_syntax_errors_have_locations() {
    let e = parse_err(&MINIMAL.replace("size = 0.01", "size = \"big\""));
    assert!(e.starts_with("portrait.toml:8:"), "{e}");
    let e = parse_err("seed = = 3\n");
    assert!(e.starts_with("portrait.toml:1:"), "{e}");
}

#[test]
fn wrong_types_are_named_in_words_at_their_key() {
    for (text, expect) in [
        (
            format!("{MINIMAL}[camera]\nfov = \"abc\"\n"),
            "portrait.toml:10:7: camera.fov: expected a number, got \"abc\"",
        ),
        (
            MINIMAL.replace("size = 0.01", "size = [1]"),
            "portrait.toml:8:8: layer[0].size: expected a number, got an array",
        ),
        (
            format!("seed = true\n{MINIMAL}"),
            "portrait.toml:1:8: seed: expected a whole number, got true",
        ),
        (
            format!("seed = -1\n{MINIMAL}"),
            "portrait.toml:1:8: seed: expected a whole number from 0 to 18446744073709551615, got -1",
        ),
        (
            format!("camera = 3\n{MINIMAL}"),
            "portrait.toml:1:10: camera: expected a table, got 3",
        ),
    ] {
        assert_eq!(parse_err(&text), expect);
    }
    let dir = std::env::temp_dir().join(format!("impasto-types-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("s.toml");
    std::fs::write(&path, MINIMAL).unwrap();
    let e = Scene::load(&path, &["camera.fov=abc".into()])
        .err()
        .unwrap()
        .to_string();
    std::fs::remove_dir_all(&dir).unwrap();
    assert_eq!(e, "--set camera.fov=abc: camera.fov: expected a number, got \"abc\"");
}

#[test]
fn value_checks_name_the_key() {
    let dir = std::env::temp_dir().join(format!("impasto-scene-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("bad.toml");
    std::fs::write(&path, MINIMAL.replace("spacing = 0.01", "spacing = -1.0")).unwrap();
    let e = Scene::load(&path, &[]).err().unwrap().to_string();
    assert!(
        e.contains("bad.toml:7:1") && e.contains("spacing must be positive"),
        "{e}"
    );
    std::fs::write(&path, MINIMAL.replace("spacing = 0.01", "")).unwrap();
    let e = Scene::load(&path, &[]).err().unwrap().to_string();
    assert!(e.contains("needs exactly one of `amount` or `spacing`"), "{e}");
    std::fs::write(&path, MINIMAL.replace("size = 0.01", "size = 0.01\nspacing_along = 40")).unwrap();
    let e = Scene::load(&path, &[]).err().unwrap().to_string();
    assert!(
        e.contains("bad.toml:9:1") && e.contains("spacing_along") && e.contains("20"),
        "{e}"
    );
    let contour = MINIMAL.replace("size = 0.01", "size = 0.01\nunderpainting = true\nkind = \"contour\"");
    std::fs::write(&path, contour).unwrap();
    let e = Scene::load(&path, &[]).err().unwrap().to_string();
    assert!(
        e.contains("bad.toml:9:1") && e.contains("an underpainting lays strokes"),
        "{e}"
    );
    let masked = MINIMAL.replace(
        "size = 0.01",
        "size = 0.01\nunderpainting = true\n[[layer.mask]]\nfacing = [0, 0, 1]",
    );
    std::fs::write(&path, masked).unwrap();
    let e = Scene::load(&path, &[]).err().unwrap().to_string();
    assert!(
        e.contains("bad.toml:9:1") && e.contains("takes no `[[layer.mask]]`"),
        "{e}"
    );
    let amount = MINIMAL.replace("spacing = 0.01", "amount = 500\nspacing_along = 3");
    std::fs::write(&path, amount).unwrap();
    let e = Scene::load(&path, &[]).err().unwrap().to_string();
    assert!(e.contains("spacing_along needs `spacing`, not `amount`"), "{e}");
    std::fs::write(&path, format!("{MINIMAL}\n[lighting]\npreset = \"rembrandt\"\n")).unwrap();
    let e = Scene::load(&path, &[]).err().unwrap().to_string();
    assert!(
        e.contains("bad.toml:11:1") && e.contains("unknown lighting preset `rembrandt`"),
        "{e}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn set_overrides_layer_and_section_keys() {
    let dir = std::env::temp_dir().join(format!("impasto-set-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("s.toml");
    std::fs::write(&path, MINIMAL).unwrap();
    let sets = [
        "layer.skin.size=0.02",
        "lighting.preset=short",
        "seed=42",
        "camera.fov=35",
    ]
    .map(String::from);
    let s = Scene::load(&path, &sets).unwrap();
    assert_eq!(s.file.layers[0].size, Some(0.02));
    assert_eq!(s.file.lighting.preset, Preset::Short);
    assert_eq!(s.file.seed, 42);
    assert_eq!(s.file.camera.fov, 35.0);
    let e = Scene::load(&path, &["layer.hair.size=1".into()])
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("no layer named `hair`") && e.contains("skin"), "{e}");
    let e = Scene::load(&path, &["layer.skin.sise=1".into()])
        .err()
        .unwrap()
        .to_string();
    assert!(
        e.contains("unknown key `sise`") && e.contains("did you mean `size`"),
        "{e}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn the_shipped_portrait_scene_parses() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/portrait.toml");
    let s = Scene::load(&path, &[]).unwrap();
    assert!(
        s.file.layers.len() >= 5,
        "the default portrait paints at least five layers"
    );
    assert!(s.file.width.max(s.file.height) >= 1024);
}

#[test]
fn density_and_mask_entries_are_checked() {
    let dir = std::env::temp_dir().join(format!("impasto-masks-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("m.toml");
    let ok = format!(
        "{MINIMAL}\n[[layer.density]]\nsphere = {{ centre = [0, 0, 0.07], radius = 0.02 }}\nfalloff = 0.01\nscale = 0.6\n\n[[layer.mask]]\nfacing = [0, 1, 0]\n"
    );
    std::fs::write(&path, &ok).unwrap();
    let s = Scene::load(&path, &[]).unwrap();
    assert_eq!(s.file.layers[0].density.len(), 1);
    assert!(matches!(s.file.layers[0].masks[0].selector, MaskSelector::Facing(_)));

    std::fs::write(&path, ok.replace("scale = 0.6\n", "")).unwrap();
    let e = Scene::load(&path, &[]).unwrap_err().to_string();
    assert!(e.contains("m.toml:10:1") && e.contains("positive `scale`"), "{e}");

    std::fs::write(&path, format!("{ok}vertex_color = \"r\"\n")).unwrap();
    let e = Scene::load(&path, &[]).unwrap_err().to_string();
    assert!(
        e.contains("m.toml:15:1") && e.contains("exactly one of") && e.contains("found vertex_color, facing"),
        "{e}"
    );

    std::fs::write(&path, ok.replace("facing = [0, 1, 0]", "curvature = \"convex\"")).unwrap();
    let e = Scene::load(&path, &[]).unwrap_err().to_string();
    assert!(e.contains("positive `radius`"), "{e}");

    std::fs::write(&path, ok.replace("facing = [0, 1, 0]", "facng = [0, 1, 0]")).unwrap();
    let e = Scene::load(&path, &[]).unwrap_err().to_string();
    assert!(
        e.contains("unknown key `facng` in [[layer.mask]]") && e.contains("did you mean `facing`?"),
        "{e}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn guides_are_checked() {
    let ok = format!("{MINIMAL}\n[[guide]]\naround = [0.03, 0, 0.06]\nparts = [\"skin\"]\n");
    let s = Scene::parse(&ok, None).unwrap();
    assert_eq!(s.file.guides.len(), 1);
    assert_eq!(s.file.guides[0].radius, 0.02);
    let dir = std::env::temp_dir().join(format!("impasto-guides-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("g.toml");
    std::fs::write(&path, format!("{ok}direction = [0, 1, 0]\n")).unwrap();
    let e = Scene::load(&path, &[]).unwrap_err().to_string();
    assert!(
        e.contains("g.toml:10:1") && e.contains("exactly one of `direction`, `curve`, `around`, `from` or `isolines`"),
        "{e}"
    );
    std::fs::write(&path, ok.replace("around = [0.03, 0, 0.06]", "curve = [[0, 0, 0]]")).unwrap();
    let e = Scene::load(&path, &[]).unwrap_err().to_string();
    assert!(e.contains("at least two points"), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn palette_presets_are_checked_and_accept_a_bare_year() {
    let s = Scene::parse(&format!("palette = 1889\n{MINIMAL}"), None).unwrap();
    assert_eq!(s.file.palette, Some(Palette::Orsay1889));
    let dir = std::env::temp_dir().join(format!("impasto-palette-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("p.toml");
    std::fs::write(&path, format!("palette = \"1890\"\n{MINIMAL}")).unwrap();
    let e = Scene::load(&path, &[]).unwrap_err().to_string();
    assert!(e.contains("p.toml:1:1") && e.contains("unknown palette `1890`"), "{e}");
    std::fs::write(&path, MINIMAL).unwrap();
    assert_eq!(
        Scene::load(&path, &["palette=1887".into()]).unwrap().file.palette,
        Some(Palette::Paris1887)
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Writes `text` as `bad.toml` in a fresh folder and loads it with `overrides`.
fn load_text(dir_name: &str, text: &str, overrides: &Overrides) -> Result<Scene, String> {
    let dir = std::env::temp_dir().join(format!("impasto-{dir_name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("bad.toml");
    std::fs::write(&path, text).unwrap();
    let result = Scene::load_with(&path, overrides).map_err(|e| e.to_string());
    std::fs::remove_dir_all(&dir).unwrap();
    result
}

/// One bad value: `MINIMAL` with `from` replaced by `to` (or `to` appended when `from` is empty);
/// the error must point at the last line holding `key` and say `words`.
struct Bad {
    from: &'static str,
    to: &'static str,
    key: &'static str,
    words: &'static str,
}

const fn bad(from: &'static str, to: &'static str, key: &'static str, words: &'static str) -> Bad {
    Bad { from, to, key, words }
}

#[test]
fn every_number_is_finite_and_in_range_with_its_line() {
    let rows = [
        bad(
            "\n[[mesh]]",
            "width = 0\n[[mesh]]",
            "width",
            "width must be 16..16384 pixels, not 0",
        ),
        bad(
            "\n[[mesh]]",
            "height = 20000\n[[mesh]]",
            "height",
            "height must be 16..16384 pixels, not 20000",
        ),
        bad("spacing = 0.01", "spacing = inf", "spacing", "spacing must be positive"),
        bad("size = 0.01", "size = inf", "size", "size must be positive"),
        bad("size = 0.01", "size = nan", "size", "size must be positive"),
        bad("", "length = inf", "length", "length must be 0.5..100, not inf"),
        bad("", "length = 1000", "length", "length must be 0.5..100, not 1000"),
        bad("", "thickness = inf", "thickness", "thickness must be 0..10"),
        bad("", "field_scale = inf", "field_scale", "field_scale must be positive"),
        bad("", "angle = 120", "angle", "angle must be -90..90, not 120"),
        bad("", "group_turn = -5", "group_turn", "group_turn must be 0..90, not -5"),
        bad(
            "",
            "group_size = 0.5",
            "group_size",
            "group_size must be 1..1000, not 0.5",
        ),
        bad(
            "",
            "angle_jitter = nan",
            "angle_jitter",
            "angle_jitter must be 0..90, not NaN",
        ),
        bad("", "opacity = nan", "opacity", "opacity must be 0..1, not NaN"),
        bad(
            "",
            "[lighting]\nexposure = nan",
            "exposure",
            "exposure must be 0..100, not NaN",
        ),
        bad(
            "",
            "[lighting]\nexposure = -1",
            "exposure",
            "exposure must be 0..100, not -1",
        ),
        bad(
            "",
            "[[lighting.light]]\ndirection = [nan, 0, 0]",
            "direction",
            "direction must be a non-zero",
        ),
        bad(
            "",
            "[[lighting.light]]\ndirection = [0, 0, 0]",
            "direction",
            "not [0, 0, 0]",
        ),
        bad(
            "",
            "[[lighting.light]]\ndirection = [0, 0, 1]\nintensity = inf",
            "intensity",
            "intensity must be 0..100",
        ),
        bad(
            "",
            "[[lighting.light]]\ndirection = [0, 0, 1]\nintensity = -2",
            "intensity",
            "not -2",
        ),
        bad(
            "",
            "[[lighting.light]]\ndirection = [0, 0, 1]\ncolor = [1, -1, 1]",
            "color",
            "color must be 0..100",
        ),
        bad(
            "",
            "[[lighting.light]]\ndirection = [0, 0, 1]\ncolor = [inf, 1, 1]",
            "color",
            "not inf",
        ),
        bad(
            "",
            "[[lighting.light]]\ndirection = [0, 0, 1]\nsize = 100",
            "size = 100",
            "size must be 0..90",
        ),
        bad(
            "",
            "[[lighting.light]]\nkind = \"point\"\nposition = [2, 1, 2]\nangle = 20",
            "angle = 20",
            "a point light takes no `angle` (it takes `position`)",
        ),
        bad(
            "",
            "[[lighting.light]]\nkind = \"spot\"\nposition = [2, 1, 2]\ntarget = [2, 1, 2]",
            "target = [2, 1, 2]",
            "position and target coincide",
        ),
        bad(
            "",
            "[[lighting.light]]\nkind = \"disk\"\nposition = [0, 3, 1]\nradius = 0",
            "radius = 0",
            "radius must be positive",
        ),
        bad(
            "",
            "[lighting.environment]\nkind = \"uniform\"\nzenith = [1, 1, 1]",
            "zenith",
            "a uniform environment takes no `zenith` (it takes `color`)",
        ),
        bad("", "[canvas]\nweave = nan", "weave", "weave must be 0..10, not NaN"),
        bad(
            "",
            "[canvas]\nbackground_size = 0",
            "background_size",
            "background_size must be 1..1024, not 0",
        ),
        bad(
            "",
            "[canvas]\nbackground_size = 1e9",
            "background_size",
            "background_size must be 1..1024",
        ),
        bad(
            "",
            "[camera]\nazimuth = nan",
            "azimuth",
            "azimuth must be -360..360, not NaN",
        ),
        bad("", "[camera]\nelevation = 90", "elevation", "elevation must be -89..89"),
        bad("", "[camera]\nfill = 0", "fill", "fill must be 0.01..10, not 0"),
        bad("", "[camera]\nfill = -1", "fill", "not -1"),
        bad("", "[camera]\nfill = 1e6", "fill", "fill must be 0.01..10"),
        bad(
            "",
            "[camera]\nposition = [nan, 0, 0]",
            "position",
            "position must be a point with finite coordinates",
        ),
        bad("", "[camera]\ntarget = [0, inf, 0]", "target", "target must be a point"),
        bad(
            "",
            "[camera]\nposition = [0, 0, 1]\ntarget = [0, 0, 1]",
            "position",
            "position is at its target",
        ),
        bad(
            "",
            "[camera]\nposition = [0, 1, 0]\ntarget = [0, 0, 0]",
            "position",
            "looks along the up axis",
        ),
        bad(
            "",
            "[camera]\nup = \"z\"\nposition = [0, 0, 2]\ntarget = [0, 0, 0]",
            "position",
            "along the up axis",
        ),
        bad(
            "",
            "[[mesh]]\nbuiltin = \"head\"\nrotate = [nan, 0, 0]",
            "rotate",
            "rotate must be -360..360, not NaN",
        ),
        bad(
            "",
            "[[mesh]]\nbuiltin = \"head\"\nrotate = [0, inf, 0]",
            "rotate",
            "not inf",
        ),
        bad(
            "",
            "[[mesh]]\nbuiltin = \"head\"\ntranslate = [0, nan, 0]",
            "translate",
            "translate must be a point",
        ),
        bad(
            "",
            "[[mesh]]\nbuiltin = \"head\"\nscale = inf",
            "scale",
            "scale must be positive",
        ),
        bad(
            "",
            "[[mesh]]\nbuiltin = \"head\"\nfit = inf",
            "fit",
            "fit must be positive",
        ),
        bad(
            "",
            "[[guide]]\ncurve = [[0, 0, 0], [nan, 0, 0]]",
            "curve",
            "curve[1] must be a point",
        ),
        bad("", "[[guide]]\ncurve = [[0, 0, 0], [0, 0, 0]]", "curve", "coincide"),
        bad(
            "",
            "[[guide]]\naround = [nan, 0, 0]",
            "around",
            "around must be a point",
        ),
        bad("", "[[guide]]\nfrom = [0, 0, inf]", "from", "from must be a point"),
        bad(
            "",
            "[[guide]]\ndirection = [0, 0, 0]",
            "direction",
            "direction must be a non-zero",
        ),
        bad(
            "",
            "[[guide]]\naround = [0, 0, 0]\nradius = nan",
            "radius",
            "radius must be 0..1000000, not NaN",
        ),
        bad(
            "",
            "[[guide]]\naround = [0, 0, 0]\nweight = inf",
            "weight",
            "weight must be 0..100",
        ),
        bad(
            "",
            "[[layer.density]]\nsphere = { centre = [0, 0, 0], radius = -1 }\nscale = 0.5",
            "sphere",
            "radius must be 0..1000000, not -1",
        ),
        bad(
            "",
            "[[layer.density]]\nsphere = { centre = [0, 0, 0], radius = nan }\nscale = 0.5",
            "sphere",
            "radius must be",
        ),
        bad(
            "",
            "[[layer.density]]\nsphere = { centre = [nan, 0, 0], radius = 1 }\nscale = 0.5",
            "sphere",
            "centre must be a point",
        ),
        bad(
            "",
            "[[layer.density]]\nbox = { centre = [0, 0, 0], size = [1, -1, 1] }\nscale = 0.5",
            "box",
            "size must be 0..1000000, not -1",
        ),
        bad(
            "",
            "[[layer.density]]\nplane = { point = [0, 0, 0], normal = [0, 0, 0] }\nscale = 0.5",
            "plane",
            "normal must be a non-zero",
        ),
        bad(
            "",
            "[[layer.density]]\nplane = { point = [0, 0, 0], normal = [0, 1, 0] }\nscale = inf",
            "scale",
            "scale must be 0.01..100",
        ),
        bad(
            "",
            "[[layer.density]]\nplane = { point = [0, 0, 0], normal = [0, 1, 0] }\nscale = 0.5\nfalloff = -1",
            "falloff",
            "falloff must be",
        ),
        bad(
            "",
            "[[layer.mask]]\nfacing = [0, 0, 0]",
            "facing",
            "facing must be a non-zero",
        ),
        bad(
            "",
            "[[layer.mask]]\nbox = { centre = [0, 0, 0], size = [nan, 1, 1] }",
            "box",
            "size must be",
        ),
        bad(
            "",
            "[[layer.mask]]\ncurvature = \"convex\"\nradius = inf",
            "radius",
            "radius must be positive",
        ),
    ];
    for row in rows {
        let text = if row.from.is_empty() {
            format!("{MINIMAL}{}\n", row.to)
        } else {
            MINIMAL.replace(row.from, row.to)
        };
        let line = text
            .lines()
            .collect::<Vec<_>>()
            .iter()
            .rposition(|l| l.contains(row.key))
            .unwrap()
            + 1;
        let e = load_text("ranges", &text, &Overrides::default()).err();
        let e = e.unwrap_or_else(|| panic!("`{}` was accepted", row.to));
        assert!(
            e.contains(&format!("/bad.toml:{line}:")) && e.contains(row.words),
            "`{}`: expected line {line} and `{}`: {e}",
            row.to,
            row.words
        );
    }
}

#[test]
fn a_missing_layer_key_names_the_layer_and_its_line() {
    let e = parse_err(&MINIMAL.replace("name = \"skin\"\n", ""));
    assert!(
        e.starts_with("portrait.toml:5:1:") && e.contains("missing key `name` in [[layer]]"),
        "{e}"
    );
    // `size` is a surface layer's only (a uv layer's strokes are its pattern's): the check, not
    // the parse, asks for it.
    let dir = std::env::temp_dir().join(format!("impasto-missing-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("portrait.toml");
    std::fs::write(&path, MINIMAL.replace("size = 0.01\n", "")).unwrap();
    let e = match Scene::load(&path, &[]) {
        Ok(_) => panic!("a surface layer without `size` is refused"),
        Err(e) => e.to_string(),
    };
    let _ = std::fs::remove_dir_all(&dir);
    assert!(
        e.contains("portrait.toml:5:1:") && e.contains("missing key `size` in [[layer]] `skin`"),
        "{e}"
    );
}

#[test]
fn overridden_values_name_the_set_or_the_flag() {
    let sets = |s: &[&str]| Overrides::sets(&s.iter().map(|s| s.to_string()).collect::<Vec<_>>());
    let placed = format!("{MINIMAL}[camera]\nposition = [0, 0, 2]\ntarget = [0, 0, 0]\n");
    let rows: [(&str, Overrides, &str, &str); 14] = [
        (
            MINIMAL,
            sets(&["lighting.preset=rembrandt"]),
            "--set lighting.preset=rembrandt: ",
            "unknown lighting preset `rembrandt`",
        ),
        (
            MINIMAL,
            sets(&["camera.fvo=24"]),
            "--set camera.fvo=24: ",
            "unknown key `fvo` in [camera]; did you mean `fov`?",
        ),
        (
            MINIMAL,
            sets(&["camra.fov=24"]),
            "--set camra.fov=24: ",
            "unknown key `camra` at top level; did you mean `camera`?",
        ),
        (
            MINIMAL,
            sets(&["layer.skin.size=inf"]),
            "--set layer.skin.size=inf: ",
            "size must be positive",
        ),
        (
            MINIMAL,
            sets(&["lighting.exposure=nan"]),
            "--set lighting.exposure=nan: ",
            "exposure must be 0..100",
        ),
        (
            MINIMAL,
            sets(&["lighting.light=[{ direction = [0, 0, 0] }]"]),
            "--set lighting.light=",
            "direction must be a non-zero",
        ),
        (
            MINIMAL,
            sets(&["camera.fov=24 # x"]),
            "--set camera.fov=24 # x: ",
            "unexpected `# x` after the value",
        ),
        (
            MINIMAL,
            sets(&["seed=3\nwidth=16"]),
            "--set seed=3\\nwidth=16: ",
            "unexpected `width=16` after the value",
        ),
        (
            MINIMAL,
            sets(&["camera.fov=24x"]),
            "--set camera.fov=24x: ",
            "`24x` is not a value",
        ),
        (
            MINIMAL,
            sets(&["camera.position=[0, 0, 1]", "camera.target=[0, 0, 1]"]),
            "--set camera.target=[0, 0, 1]: ",
            "position is at its target",
        ),
        (
            &placed,
            Overrides {
                up: Some(UpAxis::Z),
                ..Overrides::default()
            },
            "--up: ",
            "along the up axis",
        ),
        (
            MINIMAL,
            Overrides {
                width: Some(0),
                ..Overrides::default()
            },
            "--width: ",
            "width must be 16..16384",
        ),
        (
            MINIMAL,
            Overrides {
                height: Some(99999),
                ..sets(&["height=20"])
            },
            "--height: ",
            "height must be 16..16384",
        ),
        (
            MINIMAL,
            Overrides {
                width: Some(100),
                ..sets(&["height=8"])
            },
            "--set height=8: ",
            "height must be 16..16384",
        ),
    ];
    for (text, overrides, origin, words) in rows {
        let e = load_text("origins", text, &overrides).err();
        let e = e.unwrap_or_else(|| panic!("{overrides:?} was accepted"));
        assert!(e.starts_with(origin) && e.contains(words), "{overrides:?}: {e}");
    }
    // The file's own values still point at the file, with or without overrides.
    let e = load_text(
        "origins",
        &format!("seed = 99999999999999999999\n{MINIMAL}"),
        &sets(&["width=100"]),
    )
    .err()
    .unwrap();
    assert!(e.contains("/bad.toml:1:"), "{e}");
    let e = load_text(
        "origins",
        &MINIMAL.replace("size = 0.01", "size = -1"),
        &sets(&["layer.skin.length=4"]),
    )
    .err()
    .unwrap();
    assert!(e.contains("/bad.toml:8:") && e.contains("size must be positive"), "{e}");
}

#[test]
fn set_values_are_whole_values_or_bare_words() {
    let ok = |sets: &[&str]| {
        let overrides = Overrides::sets(&sets.iter().map(|s| s.to_string()).collect::<Vec<_>>());
        load_text("bare", MINIMAL, &overrides).unwrap()
    };
    let s = ok(&[
        "lighting.preset=short",
        "layer.skin.color=#c08040",
        "camera.frame=[\"skin\"]",
    ]);
    assert_eq!(s.file.lighting.preset, Preset::Short);
    assert_eq!(s.file.layers[0].color.to_string(), "#c08040");
    assert_eq!(s.file.camera.frame, ["skin"]);
    assert_eq!(
        ok(&["layer.skin.brush=../brushes/flat.png"]).file.layers[0].brush,
        "../brushes/flat.png"
    );
    // A flag's seed is any u64, beyond TOML's integers.
    let s = load_text(
        "bare",
        MINIMAL,
        &Overrides {
            seed: Some(u64::MAX),
            ..Overrides::default()
        },
    )
    .unwrap();
    assert_eq!(s.file.seed, u64::MAX);
}

#[test]
fn three_number_keys_refuse_any_other_length_naming_the_key() {
    let cases = [
        (
            "[[mesh]]\nbuiltin = \"head\"",
            "[[mesh]]\nbuiltin = \"head\"\ntranslate = [0, 0, 0, 0]",
            "translate",
        ),
        (
            "builtin = \"head\"",
            "builtin = \"head\"\nrotate = [0, 0, 0, 0]",
            "rotate",
        ),
        ("", "[camera]\nposition = [0, 0, 1, 0]\n", "position"),
        ("", "[camera]\ntarget = [0, 0, 0, 1]\n", "target"),
        ("", "[[lighting.light]]\ndirection = [0, 0, 1, 0]\n", "direction"),
        (
            "",
            "[[lighting.light]]\ndirection = [0, 0, 1]\ncolor = [1, 1, 1, 1]\n",
            "color",
        ),
        ("", "[[guide]]\ncurve = [\n  [0, 0, 0],\n  [0, 1, 0, 5],\n]\n", "curve"),
        ("", "[[guide]]\ndirection = [0, 1, 0, 0]\n", "direction"),
        ("", "[[guide]]\nfrom = [0, 1, 0, 0]\n", "from"),
        ("", "[[guide]]\naround = [0, 1, 0, 0]\n", "around"),
        ("", "[[layer.mask]]\nfacing = [0, 1, 0, 0]\n", "facing"),
        (
            "",
            "[[layer.mask]]\nsphere = { centre = [0, 0, 0, 0], radius = 1 }\n",
            "centre",
        ),
        (
            "",
            "[[layer.density]]\nscale = 0.5\nbox = { centre = [0, 0, 0], size = [1, 1, 1, 1] }\n",
            "size",
        ),
        (
            "",
            "[[layer.mask]]\nplane = { point = [0, 0, 0, 0], normal = [0, 1, 0] }\n",
            "point",
        ),
        (
            "",
            "[[layer.mask]]\nplane = { point = [0, 0, 0], normal = [0, 1, 0, 0] }\n",
            "normal",
        ),
    ];
    for (from, to, key) in cases {
        let table = to.lines().find(|l| l.starts_with('[')).unwrap_or("[[mesh]]");
        let text = if from.is_empty() {
            format!("{MINIMAL}{to}")
        } else {
            MINIMAL.replacen(from, to, 1)
        };
        let e = parse_err(&text);
        assert!(
            e.contains(&format!("`{key}`: expected 3 numbers, found 4 in {table}")),
            "{key}: {e}"
        );
        let line = text
            .lines()
            .collect::<Vec<_>>()
            .iter()
            .rposition(|l| l.contains(&format!("{key} =")))
            .unwrap()
            + 1;
        assert!(e.starts_with(&format!("portrait.toml:{line}:")), "{key}: {e}");
    }
    let e = parse_err(&MINIMAL.replace("builtin = \"head\"", "builtin = \"head\"\ntranslate = [0, 0]"));
    assert!(e.contains("`translate`: expected 3 numbers, found 2"), "{e}");
    let dir = std::env::temp_dir().join(format!("impasto-vec3-set-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("s.toml");
    std::fs::write(&path, MINIMAL).unwrap();
    let e = Scene::load(&path, &["camera.target=[0,0,0,0]".into()])
        .err()
        .unwrap()
        .to_string();
    std::fs::remove_dir_all(&dir).unwrap();
    assert!(
        e.contains("--set camera.target=[0,0,0,0]") && e.contains("expected 3 numbers, found 4"),
        "{e}"
    );
}

#[test]
fn lists_are_bounded_naming_the_key_and_the_limit() {
    let layer = |i: usize| format!("[[layer]]\nname = \"l{i}\"\nspacing = 0.01\nsize = 0.01\n");
    let many = |n: usize, f: &dyn Fn(usize) -> String| (0..n).map(f).collect::<String>();
    let head = "[[mesh]]\nbuiltin = \"head\"\n";
    let cases = [
        (
            format!("{head}{}", many(65, &layer)),
            "`layer` has 65 entries: at most 64",
        ),
        (
            format!(
                "{MINIMAL}{}",
                many(33, &|_| "[[lighting.light]]\ndirection = [0, 0, 1]\n".into())
            ),
            "`lighting.light` has 33 entries: at most 32",
        ),
        (
            format!(
                "{MINIMAL}{}",
                many(257, &|_| "[[guide]]\ndirection = [0, 1, 0]\n".into())
            ),
            "`guide` has 257 entries: at most 256",
        ),
        (
            format!(
                "{MINIMAL}[[guide]]\ncurve = [{}]\n",
                many(4097, &|k| format!("[{k}, 0, 0],"))
            ),
            "`guide.0.curve` has 4097 entries: at most 4096",
        ),
        (
            format!(
                "{MINIMAL}{}",
                many(65, &|_| "[[layer.mask]]\nfacing = [0, 1, 0]\n".into())
            ),
            "`layer.0.mask` has 65 entries: at most 64",
        ),
        (
            format!(
                "{MINIMAL}{}",
                many(65, &|_| {
                    "[[layer.density]]\nscale = 0.5\nsphere = { centre = [0, 0, 0], radius = 1 }\n".into()
                })
            ),
            "`layer.0.density` has 65 entries: at most 64",
        ),
    ];
    for (text, words) in cases {
        let e = load_text("bounded-lists", &text, &Overrides::default()).err().unwrap();
        assert!(e.contains("bad.toml:") && e.contains(words), "{words}: {e}");
    }
    let at_limit = format!("{head}{}", many(64, &layer));
    load_text("bounded-lists-ok", &at_limit, &Overrides::default()).unwrap();
}

#[test]
fn empty_names_and_paths_are_refused_at_their_line() {
    let rows = [
        (
            "builtin = \"head\"",
            "builtin = \"head\"\nname = \"\"",
            4,
            "mesh name is empty",
        ),
        ("builtin = \"head\"", "path = \"\"", 3, "mesh path is empty"),
        ("name = \"skin\"", "name = \"\"", 6, "layer name is empty"),
        ("name = \"skin\"", "name = \"  \"", 6, "layer name is empty"),
    ];
    for (from, to, line, words) in rows {
        let e = load_text("empty-names", &MINIMAL.replace(from, to), &Overrides::default())
            .err()
            .unwrap();
        assert!(
            e.contains(&format!("bad.toml:{line}:")) && e.contains(words),
            "{words}: {e}"
        );
    }
}

#[test]
fn an_emptied_layer_list_blames_the_set() {
    let e = load_text("layer-set-empty", MINIMAL, &Overrides::sets(&["layer=[]".into()]))
        .err()
        .unwrap();
    assert!(e.starts_with("--set layer=[]:") && e.contains("no [[layer]]"), "{e}");
}

/// The built-in head's lighting studies are the default portrait under another preset: the same
/// camera, canvas and layers, so they cannot drift from it as the portrait is tuned.
#[test]
fn the_studies_are_the_portrait_under_their_preset() {
    let scenes = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes");
    for preset in ["broad", "short", "back"] {
        let study = Scene::load(&scenes.join(format!("study-{preset}.toml")), &[]).unwrap();
        let portrait = Scene::load(&scenes.join("portrait.toml"), &[format!("lighting.preset={preset}")]).unwrap();
        assert_eq!(
            format!("{:?}", study.file),
            format!("{:?}", portrait.file),
            "scenes/study-{preset}.toml differs from scenes/portrait.toml beyond its lighting preset"
        );
    }
}
