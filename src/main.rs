//! The `impasto` command line: parse arguments, run the library, print errors and exit 1.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use clap::{Parser, Subcommand};
use impasto::output::{self, BitDepth};
use impasto::scene::is_mesh_path;
use impasto::{Error, Scene};

#[derive(Parser)]
#[command(
    name = "impasto",
    version,
    about = "Paints 3D heads with thick, directional brushstrokes, in the manner of Van Gogh's self-portraits",
    after_help = "Examples:\n  impasto render scenes/portrait.toml -o portrait.png\n  impasto render head.glb -o head.png --width 800 --height 1000\n  impasto render scenes/portrait.toml -o p.png --set layer.skin-base.size=0.009 --set lighting.preset=short\n  impasto flow bust.obj --mode curvature-max -o bust-flow.ply\n  impasto brushes --out brushes/"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Render a scene file (.toml) or a bare mesh (.obj, .gltf, .glb) to a PNG.
    #[command(
        after_help = "A bare mesh is fitted to a head's size, framed in three-quarter view and painted with the default layers.\nKEY for --set: `seed`, `width`, `SECTION.KEY` (e.g. camera.fov, lighting.preset) or `layer.NAME.KEY`."
    )]
    Render {
        /// Scene file or mesh.
        input: PathBuf,
        /// Output PNG.
        #[arg(short, long)]
        output: PathBuf,
        /// Image width in pixels (default: the scene's, 1024).
        #[arg(long)]
        width: Option<u32>,
        /// Image height in pixels (default: the scene's, 1280).
        #[arg(long)]
        height: Option<u32>,
        /// Random seed: the same seed gives the same image.
        #[arg(long)]
        seed: Option<u64>,
        /// Override a scene key: KEY=VALUE (repeatable).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        sets: Vec<String>,
        /// Up axis of a bare mesh (default: detected).
        #[arg(long, value_parser = ["y", "z"])]
        up: Option<String>,
        /// Bits per channel of the PNG.
        #[arg(long, default_value = "8", value_parser = ["8", "16"])]
        depth: String,
        /// Extra outputs beside OUT.png, comma-separated: depth, height, normal, albedo, stroke-id
        /// (float/uint OpenEXR: OUT.<name>.exr), base (the smooth lit surface: OUT.base.png), or all.
        #[arg(long, value_delimiter = ',', value_parser = ["depth", "height", "normal", "albedo", "stroke-id", "base", "all"])]
        aov: Vec<String>,
        /// What to draw: the painting, or the flow field as streaks over the smooth surface.
        #[arg(long, default_value = "paint", value_parser = ["paint", "flow"])]
        show: String,
        /// Worker threads (default: all cores). The image does not depend on it.
        #[arg(long)]
        threads: Option<usize>,
        /// No progress display and no summary.
        #[arg(short, long)]
        quiet: bool,
    },
    /// Seed stroke particles and write them as a PLY point cloud (x y z nx ny nz id layer part size).
    #[command(
        after_help = "With a mesh as INPUT there is one layer over the whole mesh, in the mesh's own units.\nWith a scene, every layer (or --layer NAME) in world units.\n\nExample:\n  impasto particles bust.obj --spacing 0.02 --stats -o bust.ply"
    )]
    Particles {
        /// Scene file or mesh.
        input: PathBuf,
        /// Output PLY.
        #[arg(short, long)]
        output: PathBuf,
        /// Only this layer of a scene.
        #[arg(long)]
        layer: Option<String>,
        /// Number of particles (default for a mesh: 100000).
        #[arg(long, conflicts_with = "spacing")]
        amount: Option<u32>,
        /// Distance between particles, world units.
        #[arg(long)]
        spacing: Option<f32>,
        #[arg(long)]
        seed: Option<u64>,
        /// Override a scene key: KEY=VALUE (repeatable).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        sets: Vec<String>,
        /// Print count, relative radius, mean nearest-neighbour distance and density variation.
        #[arg(long)]
        stats: bool,
    },
    /// Compute the tangent flow field of a mesh or scene and write it as a PLY mesh (x y z tx ty tz confidence per vertex).
    #[command(
        after_help = "A bare mesh is in its own units, without guides. A scene is the whole model in world units, steered by the\nscene's guides; with --mode scene (its default) each vertex takes the field of the layer that paints its part,\nexactly as a render does. The PLY keeps the vertices and triangles, so a viewer shows the field on the surface.\n\nExamples:\n  impasto flow bust.obj --mode curvature-max -o bust-flow.ply\n  impasto flow scenes/portrait.toml -o portrait-flow.ply\n  impasto flow scenes/portrait.toml --set layer.hair.flow=curvature-min -o hair-min.ply"
    )]
    Flow {
        /// Scene file or mesh (.obj, .gltf, .glb).
        input: PathBuf,
        /// Output PLY.
        #[arg(short, long)]
        output: PathBuf,
        /// The principal direction to follow, along the form (min) or around it (max), or each
        /// layer's own (scene; only for a scene file). Default: scene for a scene, curvature-min for a mesh.
        #[arg(long, value_parser = ["curvature-min", "curvature-max", "scene"])]
        mode: Option<String>,
        /// Override a key of the scene file: KEY=VALUE (repeatable), e.g. layer.hair.flow=curvature-min.
        #[arg(long = "set", value_name = "KEY=VALUE")]
        sets: Vec<String>,
    },
    /// Write the built-in brush catalogue (9 brushes: an opacity and a height PNG profile each) into a folder.
    Brushes {
        #[arg(long, default_value = "brushes")]
        out: PathBuf,
    },
}

fn main() -> ExitCode {
    match run(Cli::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

fn run(cli: Cli) -> Result<(), Error> {
    match cli.command {
        Command::Brushes { out } => {
            let written = impasto::brush::write_catalogue(&out).map_err(|e| Error::io(&out, e))?;
            for p in written {
                println!("{}", p.display());
            }
            Ok(())
        }
        Command::Flow {
            input,
            output,
            mode,
            sets,
        } => flow(&input, &output, mode.as_deref(), &sets),
        Command::Particles {
            input,
            output,
            layer,
            amount,
            spacing,
            seed,
            sets,
            stats,
        } => particles(&input, &output, layer.as_deref(), amount, spacing, seed, &sets, stats),
        Command::Render {
            input,
            output,
            width,
            height,
            seed,
            mut sets,
            up,
            depth,
            aov,
            show,
            threads,
            quiet,
        } => {
            if let Some(w) = width {
                sets.push(format!("width={w}"));
            }
            if let Some(h) = height {
                sets.push(format!("height={h}"));
            }
            if let Some(s) = seed {
                sets.push(format!("seed={s}"));
            }
            let scene = if is_mesh_path(&input) {
                Scene::for_mesh(&input, up.as_deref(), &sets)?
            } else {
                if up.is_some() {
                    sets.push(format!("camera.up={}", up.unwrap_or_default()));
                }
                Scene::load(&input, &sets)?
            };
            let depth = if depth == "16" {
                BitDepth::Sixteen
            } else {
                BitDepth::Eight
            };
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads.unwrap_or(0))
                .build()
                .map_err(|e| Error::Usage(format!("--threads: {e}")))?;
            pool.install(|| render(&scene, &output, depth, &aov, show == "flow", quiet))
        }
    }
}

/// The AOVs asked for, beside `out`: float (and uint) OpenEXR images and the base PNG.
fn write_aovs(frame: &impasto::Frame, out: &Path, depth: BitDepth, aovs: &[String]) -> Result<(), Error> {
    use output::{Channel, encode_exr, vec3_channels};
    let (w, h) = (frame.camera.width, frame.camera.height);
    let wants = |name: &str| aovs.iter().any(|a| a == name || a == "all");
    let mut files: Vec<(&str, Vec<u8>)> = Vec::new();
    if wants("depth") {
        files.push((
            "depth.exr",
            encode_exr(w, h, vec![Channel::F32("Z", frame.view.depth.clone())]),
        ));
    }
    if wants("height") {
        files.push((
            "height.exr",
            encode_exr(w, h, vec![Channel::F32("Y", frame.canvas.height_map.clone())]),
        ));
    }
    if wants("normal") {
        let normals = impasto::impasto::normals(&frame.canvas, &frame.paint_light);
        files.push(("normal.exr", encode_exr(w, h, vec3_channels(&normals, ["R", "G", "B"]))));
    }
    if wants("albedo") {
        files.push((
            "albedo.exr",
            encode_exr(w, h, vec3_channels(&frame.canvas.color, ["R", "G", "B"])),
        ));
    }
    if wants("stroke-id") {
        files.push((
            "stroke-id.exr",
            encode_exr(w, h, vec![Channel::U32("id", &frame.canvas.stroke_id)]),
        ));
    }
    if wants("base") {
        files.push(("base.png", output::encode_png(&frame.base, w, h, depth)));
    }
    for (suffix, bytes) in files {
        output::write_atomic(&output::beside(out, suffix), &bytes)?;
    }
    Ok(())
}

/// `impasto particles`: seeds layers (a bare mesh gets one over everything) and writes a PLY.
#[allow(clippy::too_many_arguments)]
fn particles(
    input: &Path,
    out: &Path,
    layer: Option<&str>,
    amount: Option<u32>,
    spacing: Option<f32>,
    seed: Option<u64>,
    sets: &[String],
    stats: bool,
) -> Result<(), Error> {
    use impasto::geometry::Surface;
    use impasto::seed::{self, Count, Placement};
    let count = match (amount, spacing) {
        (_, Some(d)) if d.is_nan() || d <= 0.0 => return Err(Error::Usage("--spacing must be positive".into())),
        (Some(0), _) => return Err(Error::Usage("--amount must be at least 1".into())),
        (Some(n), _) => Some(Count::Amount(n)),
        (None, Some(d)) => Some(Count::Spacing(d)),
        (None, None) => None,
    };
    let mut all = Vec::new();
    let mut report = Vec::new();
    if is_mesh_path(input) {
        no_sets_on_mesh(input, sets)?;
        let surface = Surface::assemble(impasto::load::load_mesh_file(input)?);
        let place = Placement::uniform(0, Vec::new(), count.unwrap_or(Count::Amount(100_000)));
        let adjacency = impasto::walk::Adjacency::new(&surface);
        let ps = seed::seed_layer(&surface, &adjacency, None, seed.unwrap_or(0), &place);
        report.push(("mesh".to_string(), seed::stats(&surface, &[], &ps)));
        all = ps;
    } else {
        let mut sets = sets.to_vec();
        if let Some(s) = seed {
            sets.push(format!("seed={s}"));
        }
        let scene = Scene::load(input, &sets)?;
        if let Some(name) = layer
            && !scene.file.layers.iter().any(|l| l.name == name)
        {
            let names: Vec<&str> = scene.file.layers.iter().map(|l| l.name.as_str()).collect();
            return Err(Error::Usage(format!(
                "--layer {name}: no such layer (layers: {})",
                names.join(", ")
            )));
        }
        let (model_surface, _) = impasto::render::load_surface(&scene)?;
        let topo = impasto::flow::Topology::new(&model_surface);
        let curvature = impasto::render::curvature_for_masks(&scene, &topo);
        let adjacency = impasto::walk::Adjacency::from_welded(&model_surface, &topo.welded);
        for (i, spec) in scene.file.layers.iter().enumerate() {
            if layer.is_some_and(|n| n != spec.name) {
                continue;
            }
            let mut place = impasto::render::placement(&scene, &model_surface, i, spec)?;
            if let Some(c) = count {
                place.count = c;
            }
            let ps = seed::seed_layer(
                &model_surface,
                &adjacency,
                curvature.as_deref(),
                scene.file.seed,
                &place,
            );
            report.push((spec.name.clone(), seed::stats(&model_surface, &place.parts, &ps)));
            all.extend(ps);
        }
    }
    output::write_atomic(out, &output::encode_ply(&all))?;
    if stats {
        for (name, s) in report {
            println!(
                "{name}: {} particles on area {:.6}, relative radius {:.3}, mean nearest neighbour {:.3} d_max, density CV across triangle sizes {:.4}",
                s.count, s.area, s.relative_radius, s.mean_nearest, s.density_cv
            );
        }
    }
    Ok(())
}

/// `impasto flow`: the flow field of a mesh or of a scene's model as a PLY mesh, for inspecting
/// what strokes will follow.
/// `--set` overrides scene keys; a bare mesh has none, so saying it is a mistake worth reporting.
fn no_sets_on_mesh(input: &Path, sets: &[String]) -> Result<(), Error> {
    match sets.first() {
        Some(set) => Err(Error::Usage(format!(
            "--set {set}: {} is a bare mesh, which has no scene keys to override; --set takes a scene file (.toml)",
            input.display()
        ))),
        None => Ok(()),
    }
}

fn flow(input: &Path, out: &Path, mode: Option<&str>, sets: &[String]) -> Result<(), Error> {
    use impasto::flow::{self, FlowMode, Topology};
    use impasto::geometry::Surface;
    let curvature = mode.and_then(FlowMode::parse);
    let (surface, field) = if is_mesh_path(input) {
        if mode == Some("scene") {
            return Err(Error::Usage(format!(
                "--mode scene takes a scene file (.toml), whose layers and guides it follows; {} is a bare mesh, which renders with curvature-min and no guides: use --mode curvature-min or curvature-max",
                input.display()
            )));
        }
        no_sets_on_mesh(input, sets)?;
        let surface = Surface::assemble(impasto::load::load_mesh_file(input)?);
        let field = flow::compute(&Topology::new(&surface), curvature.unwrap_or(FlowMode::CurvatureMin));
        (surface, field)
    } else {
        let scene = Scene::load(input, sets)?;
        let (surface, _) = impasto::render::load_surface(&scene)?;
        let topo = Topology::new(&surface);
        let field = match curvature {
            Some(mode) => flow::compute_guided(&topo, mode, &impasto::render::scene_guides(&scene, &surface, &topo)?),
            None => {
                let flows = impasto::render::layer_flows(&scene, &surface, &topo)?;
                impasto::render::painted_field(&scene, &surface, &flows)?
            }
        };
        (surface, field)
    };
    output::write_atomic(out, &output::encode_flow_ply(&surface, &field))
}

fn render(
    scene: &Scene,
    out: &Path,
    depth: BitDepth,
    aovs: &[String],
    show_flow: bool,
    quiet: bool,
) -> Result<(), Error> {
    let start = Instant::now();
    let bar = if quiet {
        indicatif::ProgressBar::hidden()
    } else {
        indicatif::ProgressBar::new_spinner()
    };
    bar.enable_steady_tick(std::time::Duration::from_millis(120));
    let progress = |stage: &str| bar.set_message(stage.to_string());
    let model = impasto::prepare(scene, &progress)?;
    let camera = impasto::camera_for(scene, &model);
    let frame = if show_flow {
        impasto::render::render_flow(scene, &model, &camera, &progress)
    } else {
        impasto::render_frame(scene, &model, &camera, &progress)
    };
    bar.set_message("writing");
    let png = output::encode_png(&frame.image, camera.width, camera.height, depth);
    output::write_atomic(out, &png)?;
    write_aovs(&frame, out, depth, aovs)?;
    output::write_atomic(
        &output::beside(out, "json"),
        impasto::render::metadata_json(scene, &model, &frame).as_bytes(),
    )?;
    bar.finish_and_clear();
    if !quiet {
        let stages: Vec<String> = model
            .timings
            .iter()
            .chain(&frame.timings)
            .map(|(name, d)| format!("{name} {:.2}s", d.as_secs_f32()))
            .collect();
        let surface = &model.surface;
        let dropped: Vec<String> = [
            (surface.dropped_triangles, "degenerate"),
            (surface.duplicate_triangles, "duplicate"),
        ]
        .iter()
        .filter(|(n, _)| *n > 0)
        .map(|(n, what)| format!("{n} {what}"))
        .collect();
        let dropped = match dropped.is_empty() {
            true => String::new(),
            false => format!(" ({} dropped)", dropped.join(", ")),
        };
        eprintln!(
            "{}: {}x{}, {} strokes drawn, {} visible, {} triangles{dropped}, {:.1}s ({})",
            out.display(),
            camera.width,
            camera.height,
            frame.strokes_drawn,
            frame.strokes_visible,
            model.surface.triangles.len(),
            start.elapsed().as_secs_f32(),
            stages.join(", ")
        );
    }
    Ok(())
}
