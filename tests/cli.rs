//! The command line as a user meets it: help, bad input, atomic output.

mod common;

use std::path::Path;
use std::process::Command;

fn impasto() -> Command {
    Command::new(env!("CARGO_BIN_EXE_impasto"))
}

#[test]
fn help_has_examples_and_version_prints() {
    let out = impasto().arg("--help").output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success() && text.contains("Examples:") && text.contains("render"),
        "{text}"
    );
    let out = impasto().arg("--version").output().unwrap();
    assert!(String::from_utf8_lossy(&out.stdout).contains(env!("CARGO_PKG_VERSION")));
}

fn assert_fails_cleanly(args: &[&str], out_file: &Path, expect: &[&str]) {
    let out = impasto().args(args).arg("-o").arg(out_file).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "should fail: {args:?}");
    for e in expect {
        assert!(err.contains(e), "stderr should mention `{e}`: {err}");
    }
    assert!(!err.contains("panicked"), "{err}");
    assert!(!out_file.exists(), "no output file may be left behind");
    let leftovers: Vec<_> = std::fs::read_dir(out_file.parent().unwrap()).unwrap().collect();
    assert!(
        leftovers
            .iter()
            .all(|e| !e.as_ref().unwrap().file_name().to_string_lossy().contains(".tmp"))
    );
}

#[test]
fn truncated_obj_is_reported_with_file_and_line() {
    let dir = common::scratch("cli-truncated");
    let obj = dir.join("cut.obj");
    std::fs::write(&obj, "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nf 1 2 3\nf 2 4 3\nv 0.5 0.").unwrap();
    std::fs::write(dir.join("cut2.obj"), "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nf 2 3 9").unwrap();
    assert_fails_cleanly(
        &["render", "-q", obj.to_str().unwrap()],
        &dir.join("a.png"),
        &["cut.obj", "line 7"],
    );
    let cut2 = dir.join("cut2.obj");
    assert_fails_cleanly(
        &["render", "-q", cut2.to_str().unwrap()],
        &dir.join("b.png"),
        &["cut2.obj", "line 5", "vertex 9"],
    );
}

#[test]
fn scene_errors_name_the_file_and_key() {
    let dir = common::scratch("cli-scene");
    let scene = dir.join("s.toml");
    std::fs::write(
        &scene,
        "[[mesh]]\nbuiltin = \"head\"\n\n[[layer]]\nname = \"a\"\nspacing = 0.01\nsise = 0.01\n",
    )
    .unwrap();
    assert_fails_cleanly(
        &["render", "-q", scene.to_str().unwrap()],
        &dir.join("a.png"),
        &["s.toml:7:1", "unknown key `sise` in [[layer]]", "did you mean `size`?"],
    );
    std::fs::write(&scene, "[[mesh]]\nbuiltin = \"head\"\n\n[[layer]]\nname = \"a\"\nspacing = 0.01\nsize = 0.01\nbrush = \"missing.png\"\n").unwrap();
    assert_fails_cleanly(
        &["render", "-q", scene.to_str().unwrap()],
        &dir.join("b.png"),
        &["s.toml:8:1", "missing.png", "does not exist"],
    );
    assert_fails_cleanly(
        &["render", "-q", dir.join("nope.toml").to_str().unwrap()],
        &dir.join("c.png"),
        &["nope.toml"],
    );
    assert_fails_cleanly(
        &["render", "-q", dir.join("nope.fbx").to_str().unwrap()],
        &dir.join("d.png"),
        &["nope.fbx"],
    );
}

#[test]
fn unknown_part_lists_the_models_parts() {
    let dir = common::scratch("cli-part");
    let scene = dir.join("s.toml");
    std::fs::write(
        &scene,
        "[[mesh]]\nbuiltin = \"head\"\n\n[[layer]]\nname = \"a\"\nparts = [\"skn\"]\nspacing = 0.01\nsize = 0.01\n",
    )
    .unwrap();
    assert_fails_cleanly(
        &["render", "-q", scene.to_str().unwrap()],
        &dir.join("a.png"),
        &["s.toml:6:", "no part named `skn`", "skin"],
    );
}

#[test]
fn renders_a_bare_mesh_with_16_bit_output() {
    let Some(mesh) = common::mesh("suzanne.obj") else {
        return;
    };
    let dir = common::scratch("cli-mesh");
    let png = dir.join("s.png");
    let out = impasto()
        .args([
            "render",
            mesh.to_str().unwrap(),
            "--width",
            "160",
            "--height",
            "120",
            "--depth",
            "16",
            "-q",
            "-o",
        ])
        .arg(&png)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let img = image::open(&png).unwrap();
    assert_eq!((img.width(), img.height()), (160, 120));
    assert_eq!(img.color(), image::ColorType::Rgb16);
}

#[test]
fn renders_every_shared_mesh() {
    let Some(shared) = common::shared_dir() else { return };
    let dir = common::scratch("cli-all-meshes");
    let meshes = [
        "snowden.obj",
        "LeePerrySmith.glb",
        "suzanne.obj",
        "spot.obj",
        "suzanne_gltf/Suzanne.gltf",
        "flight_helmet/FlightHelmet.gltf",
    ];
    for (i, m) in meshes.iter().enumerate() {
        let png = dir.join(format!("{i}.png"));
        let out = impasto()
            .arg("render")
            .arg(shared.join("meshes").join(m))
            .args(["--width", "120", "--height", "150", "-o"])
            .arg(&png)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(out.status.success(), "{m}: {err}");
        assert!(err.contains("strokes drawn"), "{m}: the summary line is missing: {err}");
        let img = image::open(&png).unwrap().to_rgb8();
        // The model covers a good part of the frame and is painted, not left as bare canvas.
        let (w, h) = img.dimensions();
        let centre = img.get_pixel(w / 2, h / 2).0;
        let corner = img.get_pixel(2, 2).0;
        assert_ne!(centre, corner, "{m}: the centre looks like background");
    }
}

/// A binary little-endian PLY file's header and body.
fn split_ply(bytes: &[u8]) -> (String, &[u8]) {
    let end = bytes.windows(11).position(|w| w == b"end_header\n").unwrap() + 11;
    let header = String::from_utf8_lossy(&bytes[..end]).into_owned();
    assert!(header.starts_with("ply\nformat binary_little_endian 1.0\n"), "{header}");
    (header, &bytes[end..])
}

#[test]
fn particles_command_writes_ply_and_stats() {
    let dir = common::scratch("cli-particles");
    let obj = dir.join("quad.obj");
    std::fs::write(&obj, "v 0 0 0\nv 2 0 0\nv 2 1 0\nv 0 1 0\nf 1 2 3 4\n").unwrap();
    let ply = dir.join("p.ply");
    let out = impasto()
        .args([
            "particles",
            obj.to_str().unwrap(),
            "--amount",
            "1500",
            "--seed",
            "3",
            "--stats",
            "-o",
        ])
        .arg(&ply)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let stats = String::from_utf8_lossy(&out.stdout);
    assert!(
        stats.contains("1500 particles") && stats.contains("relative radius"),
        "{stats}"
    );
    let bytes = std::fs::read(&ply).unwrap();
    let (header, body) = split_ply(&bytes);
    assert!(header.contains("element vertex 1500\n"));
    for prop in [
        "float x",
        "float nz",
        "uint id",
        "uint layer",
        "uint part",
        "float size",
    ] {
        assert!(header.contains(&format!("property {prop}\n")), "{prop}");
    }
    assert_eq!(body.len(), 1500 * 40);
    // Every point lies on the quad.
    for rec in body.chunks_exact(40) {
        let f = |i: usize| f32::from_le_bytes(rec[i * 4..i * 4 + 4].try_into().unwrap());
        assert!((0.0..=2.0).contains(&f(0)) && (0.0..=1.0).contains(&f(1)) && f(2) == 0.0);
    }
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/portrait.toml");
    let out = impasto()
        .arg("particles")
        .arg(&scene)
        .args(["--layer", "nope", "-o"])
        .arg(dir.join("q.ply"))
        .output()
        .unwrap();
    assert!(!out.status.success() && String::from_utf8_lossy(&out.stderr).contains("no such layer"));
    assert_fails_cleanly(
        &["particles", obj.to_str().unwrap(), "--set", "seed=3"],
        &dir.join("r.ply"),
        &["--set seed=3", "quad.obj", "bare mesh"],
    );
}

#[test]
fn a_scene_with_one_user_brush_renders() {
    let dir = common::scratch("cli-user-brush");
    let mut img = image::GrayImage::new(16, 48);
    for (x, _, p) in img.enumerate_pixels_mut() {
        p.0 = [if (2..14).contains(&x) { 230 } else { 0 }];
    }
    img.save(dir.join("flat.png")).unwrap();
    let scene = dir.join("s.toml");
    std::fs::write(
        &scene,
        "width = 96\nheight = 120\n[[mesh]]\nbuiltin = \"head\"\n\n[[layer]]\nname = \"a\"\nbrush = \"flat.png\"\nspacing = 0.01\nsize = 0.01\n",
    )
    .unwrap();
    let png = dir.join("out.png");
    // A flag's seed is any u64, beyond the integers a TOML `--set` can carry.
    let out = impasto()
        .arg("render")
        .arg(&scene)
        .args(["-q", "--seed", "18446744073709551615", "-o"])
        .arg(&png)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(png.exists());
}

#[test]
fn show_flow_draws_dark_streaks_over_the_surface() {
    let dir = common::scratch("cli-show-flow");
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/portrait.toml");
    let png = dir.join("flow.png");
    let out = impasto()
        .arg("render")
        .arg(&scene)
        .args(["--show", "flow", "--width", "160", "--height", "200", "-q", "-o"])
        .arg(&png)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let img = image::open(&png).unwrap().to_rgb8();
    // Streaks are near-black; the bare canvas around the figure has none.
    let dark = img.pixels().filter(|p| p.0.iter().all(|&c| c < 60)).count();
    assert!(dark > 500, "{dark} streak pixels");
    assert!(
        (0..160).all(|x| img.get_pixel(x, 0).0.iter().any(|&c| c > 150)),
        "the top row is bare canvas"
    );
}

#[test]
fn flow_command_writes_the_field_as_a_ply_mesh() {
    let dir = common::scratch("cli-flow");
    // An octahedron: 6 vertices, 8 faces.
    let obj = dir.join("octa.obj");
    std::fs::write(
        &obj,
        "v 1 0 0\nv -1 0 0\nv 0 1 0\nv 0 -1 0\nv 0 0 1\nv 0 0 -1\n\
         f 1 3 5\nf 3 2 5\nf 2 4 5\nf 4 1 5\nf 3 1 6\nf 2 3 6\nf 4 2 6\nf 1 4 6\n",
    )
    .unwrap();
    let ply = dir.join("f.ply");
    let out = impasto()
        .args(["flow", obj.to_str().unwrap(), "--mode", "curvature-max", "-o"])
        .arg(&ply)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let loaded = impasto::surface::geometry::Surface::assemble(impasto::surface::load::load_mesh_file(&obj).unwrap());
    assert_eq!(loaded.positions.len(), 6);
    for t in read_flow_ply(&std::fs::read(&ply).unwrap(), &loaded.positions, 8) {
        assert!((t.length() - 1.0).abs() < 1e-4);
    }
    let truncated = dir.join("cut.obj");
    std::fs::write(&truncated, "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nf 2 3 9").unwrap();
    for (input, expect) in [
        (dir.join("missing.obj"), vec!["missing.obj"]),
        (truncated, vec!["cut.obj", "vertex 9"]),
        (dir.join("missing.toml"), vec!["missing.toml"]),
    ] {
        assert_fails_cleanly(&["flow", input.to_str().unwrap()], &dir.join("bad.ply"), &expect);
    }
    assert_fails_cleanly(
        &["flow", obj.to_str().unwrap(), "--mode", "scene"],
        &dir.join("bad.ply"),
        &[
            "--mode scene takes a scene file (.toml)",
            "octa.obj",
            "--mode curvature-min",
        ],
    );
    assert_fails_cleanly(
        &["flow", obj.to_str().unwrap(), "--set", "seed=3"],
        &dir.join("bad.ply"),
        &["--set seed=3", "octa.obj", "bare mesh"],
    );
}

/// The tangents of a flow PLY, after checking that its header declares `positions.len()` vertices
/// and `faces` triangles with the documented properties, that it holds `positions`, that every
/// confidence is non-negative and every face a triangle of valid indices.
fn read_flow_ply(bytes: &[u8], positions: &[glam::Vec3], faces: usize) -> Vec<glam::Vec3> {
    let (header, body) = split_ply(bytes);
    let n = positions.len();
    let vertex_props = ["x", "y", "z", "tx", "ty", "tz", "confidence"]
        .map(|p| format!("property float {p}\n"))
        .concat();
    assert!(
        header.contains(&format!("element vertex {n}\n{vertex_props}element face {faces}\n"))
            && header.contains("property list uchar uint vertex_indices\n"),
        "{header}"
    );
    assert_eq!(body.len(), n * 28 + faces * 13);
    let (vertices, triangles) = body.split_at(n * 28);
    for rec in triangles.chunks_exact(13) {
        let index = |k: usize| u32::from_le_bytes(rec[1 + 4 * k..5 + 4 * k].try_into().unwrap());
        assert!(rec[0] == 3 && (0..3).all(|k| (index(k) as usize) < n));
    }
    vertices
        .chunks_exact(28)
        .zip(positions)
        .map(|(rec, p)| {
            let f = |i: usize| f32::from_le_bytes(rec[i * 4..i * 4 + 4].try_into().unwrap());
            assert_eq!(glam::Vec3::new(f(0), f(1), f(2)), *p, "the positions are the model's");
            assert!(f(6) >= 0.0, "confidence {}", f(6));
            glam::Vec3::new(f(3), f(4), f(5))
        })
        .collect()
}

#[test]
fn flow_of_a_scene_is_the_field_its_layers_paint_with() {
    let dir = common::scratch("cli-flow-scene");
    // Skin follows curvature-min steered by a guide circling a point on the brow; hair follows
    // curvature-max; the eyes and the rest are painted by no layer.
    let scene_path = dir.join("s.toml");
    std::fs::write(
        &scene_path,
        "[[mesh]]\nbuiltin = \"head\"\n\n\
         [[layer]]\nname = \"skin\"\nparts = [\"skin\"]\nspacing = 0.02\nsize = 0.01\n\n\
         [[layer]]\nname = \"hair\"\nparts = [\"hair\"]\nspacing = 0.02\nsize = 0.01\nflow = \"curvature-max\"\n\n\
         [[guide]]\naround = [0.0, 0.06, 0.09]\nparts = [\"skin\"]\nradius = 0.03\n",
    )
    .unwrap();
    let scene = impasto::Scene::load(&scene_path, &[]).unwrap();
    let model = impasto::prepare(&scene, &|_| {}).unwrap();
    let field = |mode: impasto::field::flow::FlowMode| {
        &model
            .geometry()
            .flows
            .iter()
            .find(|(m, _)| *m == mode)
            .unwrap()
            .1
            .tangent
    };
    let (min, max) = (
        field(impasto::field::flow::FlowMode::CurvatureMin),
        field(impasto::field::flow::FlowMode::CurvatureMax),
    );
    let mut part = vec![0u32; model.geometry().surface.positions.len()];
    for (t, &p) in model
        .geometry()
        .surface
        .triangles
        .iter()
        .zip(&model.geometry().surface.triangle_part)
    {
        for &v in t {
            part[v as usize] = p;
        }
    }
    let hair = model.geometry().surface.part_index("hair").unwrap() as u32;
    let run = |extra: &[&str], name: &str| {
        let ply = dir.join(name);
        let out = impasto()
            .arg("flow")
            .arg(&scene_path)
            .args(extra)
            .arg("-o")
            .arg(&ply)
            .output()
            .unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        read_flow_ply(
            &std::fs::read(&ply).unwrap(),
            &model.geometry().surface.positions,
            model.geometry().surface.triangles.len(),
        )
    };
    let painted = run(&[], "scene.ply");
    assert_eq!(painted, run(&["--mode", "scene"], "explicit.ply"));
    for (v, t) in painted.iter().enumerate() {
        let expected = if part[v] == hair { max[v] } else { min[v] };
        assert_eq!(*t, expected, "vertex {v} (part {}) has not the render's field", part[v]);
    }
    // The two modes really differ on the hair, so the test can tell them apart.
    let hair_vertices: Vec<usize> = (0..part.len()).filter(|&v| part[v] == hair).collect();
    let crossing = hair_vertices
        .iter()
        .filter(|&&v| min[v].dot(max[v]).abs() < 0.5)
        .count();
    assert!(
        crossing * 2 > hair_vertices.len(),
        "{crossing} of {}",
        hair_vertices.len()
    );
    // One mode for the whole model, still steered by the scene's guide.
    assert_eq!(&run(&["--mode", "curvature-max"], "max.ply"), max);
    // A scene key overridden on the command line: the hair layer now paints along the form too.
    assert_eq!(&run(&["--set", "layer.hair.flow=curvature-min"], "set.ply"), min);
}

/// `args` (with `-o out_file`) exits 1 with one line on stderr saying every one of `expect` and
/// none of `absent`, without a panic and without leaving a file.
fn assert_refused(args: &[&str], out_file: &Path, expect: &[&str], absent: &[&str]) {
    assert_fails_cleanly(args, out_file, expect);
    let out = impasto().args(args).arg("-o").arg(out_file).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{args:?}: {err}");
    assert_eq!(err.lines().count(), 1, "{args:?}: one line expected: {err}");
    for a in absent {
        assert!(!err.contains(a), "{args:?}: should not mention `{a}`: {err}");
    }
}

#[test]
fn overrides_and_flags_are_blamed_by_name() {
    let dir = common::scratch("cli-origins");
    let portrait = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/portrait.toml");
    let portrait = portrait.to_str().unwrap();
    let placed = dir.join("placed.toml");
    std::fs::write(
        &placed,
        "[camera]\nposition = [0, 0, 2]\ntarget = [0, 0, 0]\n\n[[mesh]]\nbuiltin = \"head\"\n\n[[layer]]\nname = \"a\"\nspacing = 0.01\nsize = 0.01\n",
    )
    .unwrap();
    let no_name = dir.join("no-name.toml");
    std::fs::write(
        &no_name,
        "[[mesh]]\nbuiltin = \"head\"\n\n[[layer]]\nspacing = 0.01\nsize = 0.01\n",
    )
    .unwrap();
    let rows: &[(&[&str], &[&str])] = &[
        (
            &["--set", "lighting.preset=rembrandt"],
            &["--set lighting.preset=rembrandt", "unknown lighting preset"],
        ),
        (&["--width", "0"], &["--width 0", "16 to 16384"]),
        (&["--height", "99999"], &["--height 99999", "16 to 16384"]),
        (
            &["--set", "camera.fvo=24"],
            &[
                "--set camera.fvo=24",
                "unknown key `fvo` in [camera]; did you mean `fov`?",
            ],
        ),
        (
            &["--set", "camera.fov=24 # x"],
            &["--set camera.fov=24 # x", "unexpected `# x`"],
        ),
        (
            &["--set", "seed=3\nwidth=16"],
            &["--set seed=3\\nwidth=16", "unexpected `width=16`"],
        ),
        (
            &["--set", "camera.fov=24x"],
            &["--set camera.fov=24x", "`24x` is not a value"],
        ),
        (
            &["--set", "camera.elevation=90"],
            &["--set camera.elevation=90", "-89..89"],
        ),
        (
            &["--set", "layer.coat.size=inf"],
            &["--set layer.coat.size=inf", "size must be positive"],
        ),
    ];
    for (i, (args, expect)) in rows.iter().enumerate() {
        let args: Vec<&str> = ["render", "-q", portrait].iter().chain(args.iter()).copied().collect();
        assert_refused(&args, &dir.join(format!("{i}.png")), expect, &["portrait.toml"]);
    }
    assert_refused(
        &["render", "-q", placed.to_str().unwrap(), "--up", "z"],
        &dir.join("up.png"),
        &["--up", "along the up axis"],
        &["placed.toml"],
    );
    assert_refused(
        &["render", "-q", no_name.to_str().unwrap()],
        &dir.join("name.png"),
        &["no-name.toml:4:1", "missing key `name` in [[layer]]"],
        &["[[mesh]]"],
    );
    // Refused before any pool is built: 100,000 threads once ran 23-60 s before failing.
    let start = std::time::Instant::now();
    assert_refused(
        &["render", "-q", portrait, "--threads", "100000"],
        &dir.join("threads.png"),
        &["--threads 100000", "256"],
        &[],
    );
    assert!(start.elapsed().as_secs() < 10, "{:?}", start.elapsed());
}

#[test]
fn inputs_are_told_apart_by_extension() {
    let dir = common::scratch("cli-input-kind");
    // An ASCII STL and a file without an extension: neither is read as a scene.
    let stl = dir.join("mesh.stl");
    std::fs::write(&stl, "solid x\nendsolid x\n").unwrap();
    let bare = dir.join("head");
    std::fs::write(&bare, "[[mesh]]\nbuiltin = \"head\"\n").unwrap();
    for (command, out) in [("render", "out.png"), ("particles", "out.ply"), ("flow", "out.ply")] {
        assert_refused(
            &[command, stl.to_str().unwrap()],
            &dir.join(out),
            &["mesh.stl", "unsupported format `.stl`", ".toml", ".obj, .gltf, .glb"],
            &[":1:"],
        );
        assert_refused(
            &[command, bare.to_str().unwrap()],
            &dir.join(out),
            &["head: no extension", ".obj, .gltf, .glb"],
            &[],
        );
    }
    // The extension's case does not matter.
    let obj = dir.join("QUAD.OBJ");
    std::fs::write(&obj, "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n").unwrap();
    let out = impasto()
        .args(["particles", obj.to_str().unwrap(), "--amount", "50", "-o"])
        .arg(dir.join("q.ply"))
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
}

#[test]
fn particles_flags_are_checked() {
    let dir = common::scratch("cli-particles-flags");
    let obj = dir.join("quad.obj");
    std::fs::write(&obj, "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n").unwrap();
    for (flags, expect) in [
        (["--spacing", "inf"], "--spacing inf"),
        (["--spacing", "NaN"], "--spacing NaN"),
        (["--spacing", "-1"], "--spacing -1"),
        (["--amount", "0"], "--amount 0"),
    ] {
        let args: Vec<&str> = ["particles", obj.to_str().unwrap()].into_iter().chain(flags).collect();
        assert_refused(&args, &dir.join("p.ply"), &[expect], &[]);
    }
}

/// Runs impasto with `args` and returns its exit code and stderr.
fn exit_and_stderr(args: &[&str]) -> (Option<i32>, String) {
    let out = impasto().args(args).output().unwrap();
    (out.status.code(), String::from_utf8_lossy(&out.stderr).into_owned())
}

#[test]
fn argument_errors_are_one_line_naming_the_flag_with_exit_1() {
    let dir = common::scratch("cli-parse-errors");
    let out = dir.join("a.png");
    let out = out.to_str().unwrap();
    for (flag, value) in [
        ("--seed", "abc"),
        ("--width", "1e3"),
        ("--depth", "12"),
        ("--aov", "nope"),
        ("--threads", "-1"),
        ("--height", "-5"),
        ("--max-particles", "-3"),
    ] {
        let (code, err) = exit_and_stderr(&["render", "scene.toml", "-o", out, flag, value]);
        assert_eq!(code, Some(1), "{flag} {value}: {err}");
        assert_eq!(err.trim_end().lines().count(), 1, "{flag} {value}: one line: {err}");
        assert!(
            err.starts_with("error: ") && err.contains(flag) && err.contains(value),
            "{err}"
        );
        assert!(
            !err.contains("Usage:") && !err.contains("For more information"),
            "{err}"
        );
    }
    let (code, err) = exit_and_stderr(&["particles", "m.obj", "-o", "p.ply", "--amount", "-2"]);
    assert!(code == Some(1) && err.contains("--amount -2"), "{err}");
    let (code, err) = exit_and_stderr(&["render", "scene.toml"]);
    assert!(
        code == Some(1) && err.trim_end().lines().count() == 1 && err.contains("--output"),
        "{err}"
    );
    assert!(!out.is_empty() && !Path::new(out).exists());
    for help in [&["--help"][..], &["render", "--help"], &["-V"]] {
        let got = impasto().args(help).output().unwrap();
        assert!(got.status.success() && !got.stdout.is_empty(), "{help:?}");
    }
    let got = impasto().args(["render", "--help"]).output().unwrap();
    assert!(String::from_utf8_lossy(&got.stdout).contains("Usage:"));
}

#[test]
fn layer_flag_on_a_bare_mesh_is_refused() {
    let dir = common::scratch("cli-layer-on-mesh");
    let obj = dir.join("tri.obj");
    std::fs::write(&obj, "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n").unwrap();
    assert_fails_cleanly(
        &["particles", obj.to_str().unwrap(), "--layer", "nope"],
        &dir.join("p.ply"),
        &["--layer nope", "tri.obj", "bare mesh", "scene file"],
    );
}

/// `impasto lights PRESET` prints TOML that, pasted in place of a scene's `[lighting]`, paints
/// the same bytes as the preset.
#[test]
fn a_printed_preset_pasted_into_a_scene_paints_as_the_preset_does() {
    let dir = common::scratch("cli-lights");
    let out = impasto().args(["lights", "back"]).output().unwrap();
    assert!(out.status.success());
    let printed = String::from_utf8(out.stdout).unwrap();
    assert!(
        printed.contains("[[lighting.light]]") && printed.contains("kind = \"rect\""),
        "{printed}"
    );
    // The portrait with its [lighting] table (up to the next table) replaced: by the preset's
    // name alone, and by the printed lights.
    let portrait = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/portrait.toml")).unwrap();
    let start = portrait
        .find("[lighting]\n")
        .expect("the portrait has a [lighting] table");
    let end = start + portrait[start..].find("\n[").expect("a table after [lighting]") + 1;
    let with = |lighting: &str| format!("{}{lighting}\n{}", &portrait[..start], &portrait[end..]);
    let (named, pasted) = (dir.join("named.toml"), dir.join("pasted.toml"));
    std::fs::write(&named, with("[lighting]\npreset = \"broad\"\n")).unwrap();
    std::fs::write(&pasted, with(&printed)).unwrap();
    let render = |input: &Path, name: &str, sets: &[&str]| {
        let png = dir.join(name);
        let mut cmd = impasto();
        cmd.arg("render")
            .arg(input)
            .arg("-o")
            .arg(&png)
            .args(["--width", "96", "--height", "120"]);
        for s in sets {
            cmd.args(["--set", s]);
        }
        let out = cmd.output().unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        std::fs::read(png).unwrap()
    };
    let preset = render(&named, "preset.png", &["lighting.preset=back"]);
    assert!(
        preset == render(&pasted, "pasted.png", &[]),
        "the pasted lights paint differently"
    );
    let unknown = impasto().args(["lights", "rembrandt"]).output().unwrap();
    assert!(!unknown.status.success() && String::from_utf8_lossy(&unknown.stderr).contains("butterfly"));
}

#[test]
fn an_obj_whose_material_library_is_missing_renders_with_a_warning_naming_it() {
    let dir = common::scratch("cli-missing-mtl");
    let obj = dir.join("quad.obj");
    std::fs::write(
        &obj,
        "mtllib gone.mtl\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nusemtl skin\nf 1 2 3 4\n",
    )
    .unwrap();
    let out = dir.join("quad.png");
    let run = impasto()
        .args(["render", obj.to_str().unwrap(), "-o", out.to_str().unwrap(), "-q"])
        .args(["--width", "64", "--height", "80"])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(run.status.success(), "{stderr}");
    assert!(out.is_file());
    let warning = stderr.lines().find(|l| l.starts_with("warning: ")).unwrap_or_default();
    assert!(
        warning.contains("quad.obj") && warning.contains("gone.mtl") && warning.contains("missing"),
        "{stderr}"
    );
}
