//! The `impasto` command line: parse arguments, run the library, print errors and exit 1.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use clap::{Parser, Subcommand};
use impasto::output::{self, BitDepth};
use impasto::scene::{Input, Overrides};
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
    /// Render a scene file (.toml) or a bare mesh (.obj, .gltf, .glb) to a PNG or a linear OpenEXR image.
    #[command(
        after_help = "A bare mesh is fitted to a head's size, framed in three-quarter view and painted with the default layers.\nKEY for --set: `seed`, `width`, `SECTION.KEY` (e.g. camera.fov, lighting.preset) or `layer.NAME.KEY`."
    )]
    Render {
        /// Scene file or mesh.
        input: PathBuf,
        /// Output image: .png (sRGB) or .exr (the linear image, float RGB).
        #[arg(short, long)]
        output: PathBuf,
        /// Image width in pixels, 16..16384 (default: the scene's, 1024).
        #[arg(long, allow_negative_numbers = true)]
        width: Option<u32>,
        /// Image height in pixels, 16..16384 (default: the scene's, 1280).
        #[arg(long, allow_negative_numbers = true)]
        height: Option<u32>,
        /// Random seed: the same seed gives the same image.
        #[arg(long, allow_negative_numbers = true)]
        seed: Option<u64>,
        /// Override a scene key: KEY=VALUE (repeatable).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        sets: Vec<String>,
        /// Up axis of a bare mesh (default: detected).
        #[arg(long, value_parser = ["y", "z"])]
        up: Option<String>,
        /// Bits per channel of a PNG output (an .exr holds 32-bit floats).
        #[arg(long, default_value = "8", value_parser = ["8", "16"])]
        depth: String,
        /// Extra outputs beside OUT.png, comma-separated: depth, height, normal, albedo, stroke-id
        /// (float/uint OpenEXR: OUT.<name>.exr), base (the smooth lit surface: OUT.base.png), or all.
        #[arg(long, value_delimiter = ',', value_parser = ["depth", "height", "normal", "albedo", "stroke-id", "base", "all"])]
        aov: Vec<String>,
        /// What to draw: the painting, or the flow field as streaks over the smooth surface.
        #[arg(long, default_value = "paint", value_parser = ["paint", "flow"])]
        show: String,
        /// Worker threads, up to 256 or the core count (default or 0: all cores). The image does not depend on it.
        #[arg(long, allow_negative_numbers = true)]
        threads: Option<usize>,
        /// Refuse scenes that would seed more particles than this, in all layers together.
        #[arg(long, value_name = "N", allow_negative_numbers = true, default_value_t = impasto::budget::DEFAULT_MAX_PARTICLES)]
        max_particles: u64,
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
        #[arg(long, conflicts_with = "spacing", allow_negative_numbers = true)]
        amount: Option<u32>,
        /// Distance between particles, world units.
        #[arg(long, allow_negative_numbers = true)]
        spacing: Option<f32>,
        #[arg(long, allow_negative_numbers = true)]
        seed: Option<u64>,
        /// Override a scene key: KEY=VALUE (repeatable).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        sets: Vec<String>,
        /// Print count, relative radius, mean nearest-neighbour distance and density variation.
        #[arg(long)]
        stats: bool,
        /// Refuse to seed more particles than this, in all layers together.
        #[arg(long, value_name = "N", allow_negative_numbers = true, default_value_t = impasto::budget::DEFAULT_MAX_PARTICLES)]
        max_particles: u64,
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
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => return parse_error(e),
    };
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

/// Prints `--help` and `--version` as clap does (exit 0); any other parse error becomes the same
/// one `error: ...` line with exit 1 as every other bad input, without clap's usage block.
fn parse_error(e: clap::Error) -> ExitCode {
    use clap::error::ErrorKind;
    if matches!(e.kind(), ErrorKind::DisplayHelp | ErrorKind::DisplayVersion) {
        let _ = e.print();
        return ExitCode::SUCCESS;
    }
    let text = e.render().to_string();
    let message: Vec<&str> = text
        .lines()
        .map(str::trim)
        .take_while(|l| !l.starts_with("Usage:") && !l.starts_with("For more information"))
        .filter(|l| !l.is_empty())
        .collect();
    let message = message.join(" ");
    eprintln!("error: {}", message.strip_prefix("error: ").unwrap_or(&message));
    ExitCode::FAILURE
}

fn run(cli: Cli) -> Result<(), Error> {
    match cli.command {
        Command::Brushes { out } => {
            let written = impasto::paint::brush::write_catalogue(&out)?;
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
            max_particles,
        } => {
            let budget = impasto::budget::Budget::new(max_particles);
            particles(
                &input,
                &output,
                layer.as_deref(),
                amount,
                spacing,
                seed,
                &sets,
                stats,
                &budget,
            )
        }
        Command::Render {
            input,
            output,
            width,
            height,
            seed,
            sets,
            up,
            depth,
            aov,
            show,
            threads,
            quiet,
            max_particles,
        } => {
            let target = render_destination(&output, &depth, &aov)?;
            let threads = thread_count(threads)?;
            let overrides = Overrides {
                sets,
                width,
                height,
                seed,
                up,
            };
            let scene = match Input::of(&input)? {
                Input::Mesh => Scene::for_mesh(&input, &overrides)?,
                Input::Scene => Scene::load_with(&input, &overrides)?,
            };
            let depth = if depth == "16" {
                BitDepth::Sixteen
            } else {
                BitDepth::Eight
            };
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .map_err(|e| Error::Usage(format!("--threads: {e}")))?;
            let budget = impasto::budget::Budget::new(max_particles);
            pool.install(|| render(&scene, &budget, &target, depth, &aov, show == "flow", quiet))
        }
    }
}

/// Each AOV: its `--aov` name, the suffix of its file beside OUT, and its encoding.
type Aov = (&'static str, &'static str, fn(&impasto::Frame, BitDepth) -> Vec<u8>);

const AOVS: [Aov; 6] = {
    use output::{Channel, encode_exr, vec3_channels};
    [
        ("depth", "depth.exr", |f, _| {
            encode_exr(
                f.camera.width,
                f.camera.height,
                vec![Channel::F32("Z", f.view.depth.clone())],
            )
        }),
        ("height", "height.exr", |f, _| {
            encode_exr(
                f.camera.width,
                f.camera.height,
                vec![Channel::F32("Y", f.canvas.height_map.clone())],
            )
        }),
        ("normal", "normal.exr", |f, _| {
            let normals = impasto::shade::impasto::normals(&f.canvas, &f.paint_light);
            encode_exr(
                f.camera.width,
                f.camera.height,
                vec3_channels(&normals, ["R", "G", "B"]),
            )
        }),
        ("albedo", "albedo.exr", |f, _| {
            encode_exr(
                f.camera.width,
                f.camera.height,
                vec3_channels(&f.canvas.color, ["R", "G", "B"]),
            )
        }),
        ("stroke-id", "stroke-id.exr", |f, _| {
            encode_exr(
                f.camera.width,
                f.camera.height,
                vec![Channel::U32("id", &f.canvas.stroke_id)],
            )
        }),
        ("base", "base.png", |f, depth| {
            output::encode_png(&f.base, f.camera.width, f.camera.height, depth)
        }),
    ]
};

/// The AOVs asked for.
fn wanted_aovs(aovs: &[String]) -> impl Iterator<Item = &'static Aov> {
    AOVS.iter()
        .filter(|(name, _, _)| aovs.iter().any(|a| a == name || a == "all"))
}

/// Checks the render's output and the sidecars beside it before any work: the format from the
/// extension, `--depth 16` only for a PNG, and `--aov` only beside a regular file (beside
/// `/dev/null` the AOVs would go into `/dev`). A device or FIFO gets no `OUT.json` either.
fn render_destination(out: &Path, depth: &str, aovs: &[String]) -> Result<output::Destination, Error> {
    use output::Format;
    let target = output::destination(out, &[Format::Png, Format::Exr])?;
    if target.format == Format::Exr && depth == "16" {
        return Err(Error::Usage(format!(
            "--depth 16: {} is OpenEXR, which holds the linear image as 32-bit floats; --depth sets the bits of a PNG",
            out.display()
        )));
    }
    if !target.is_file {
        if let Some(first) = aovs.first() {
            return Err(Error::Usage(format!(
                "--aov {first}: {} is not a regular file (a device or FIFO), so there is no folder to put OUT.<name>.exr beside it; write the render to a file",
                out.display()
            )));
        }
        return Ok(target);
    }
    for suffix in wanted_aovs(aovs).map(|(_, suffix, _)| *suffix).chain(["json"]) {
        output::check_writable(&output::beside(out, suffix))?;
    }
    Ok(target)
}

/// Most `--threads` accepts beyond the machine's cores: more only adds switching, and a pool of
/// 100,000 threads took 23-60 s to fail.
const MAX_THREADS: usize = 256;

/// `--threads` (0 or absent: all cores), bounded by `MAX_THREADS` or the core count if larger.
fn thread_count(threads: Option<usize>) -> Result<usize, Error> {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let limit = MAX_THREADS.max(cores);
    match threads.unwrap_or(0) {
        n if n <= limit => Ok(n),
        n => Err(Error::Usage(format!(
            "--threads {n}: expected 0 (all {cores} cores) to {limit} threads"
        ))),
    }
}

/// The AOVs asked for, beside `out`: float (and uint) OpenEXR images and the base PNG.
fn write_aovs(frame: &impasto::Frame, out: &Path, depth: BitDepth, aovs: &[String]) -> Result<(), Error> {
    for (_, suffix, encode) in wanted_aovs(aovs) {
        output::write_atomic(&output::beside(out, suffix), &encode(frame, depth))?;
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
    budget: &impasto::budget::Budget,
) -> Result<(), Error> {
    use impasto::particles::seed::{self, Count, Placement};
    use impasto::surface::geometry::Surface;
    output::destination(out, &[output::Format::Ply])?;
    let count = match (amount, spacing) {
        (_, Some(d)) if !d.is_finite() || d <= 0.0 => {
            return Err(Error::Usage(format!(
                "--spacing {d}: expected a positive distance in world units"
            )));
        }
        (Some(0), _) => return Err(Error::Usage("--amount 0: expected at least 1 particle".into())),
        (Some(n), _) => Some((Count::Amount(n), "--amount")),
        (None, Some(d)) => Some((Count::Spacing(d), "--spacing")),
        (None, None) => None,
    };
    let mut report = Vec::new();
    let all: Vec<seed::Particle> = if Input::of(input)? == Input::Mesh {
        no_sets_on_mesh(input, sets)?;
        if let Some(name) = layer {
            return Err(Error::Usage(format!(
                "--layer {name}: {} is a bare mesh, which has one layer over everything and no names; --layer takes a scene file (.toml)",
                input.display()
            )));
        }
        let surface = Surface::assemble(impasto::surface::load::load_mesh_file(input)?);
        let (count, source) = count.unwrap_or((Count::Amount(100_000), "the default amount"));
        let place = Placement::uniform(0, Vec::new(), count);
        let adjacency = impasto::surface::walk::Adjacency::new(&surface);
        let source = format!("{}: {source}", input.display());
        let mut seeded = impasto::render::seed_within(
            &surface,
            &adjacency,
            None,
            seed.unwrap_or(0),
            &[(source, place)],
            budget,
        )?;
        let ps = seeded.remove(0);
        report.push(("mesh".to_string(), seed::stats(&surface, &[], &ps)));
        ps
    } else {
        let overrides = Overrides {
            seed,
            ..Overrides::sets(sets)
        };
        let scene = Scene::load_with(input, &overrides)?;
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
        let topo = impasto::field::flow::Topology::new(&model_surface);
        let curvature = impasto::render::curvature_for_masks(&scene, &topo);
        let adjacency = impasto::surface::walk::Adjacency::from_welded(&model_surface, &topo.welded);
        let mut places = Vec::new();
        for (i, spec) in scene.file.layers.iter().enumerate() {
            if layer.is_some_and(|n| n != spec.name) {
                continue;
            }
            let mut place = impasto::render::placement(&scene, &model_surface, i, spec)?;
            let mut source = impasto::render::layer_source(&scene, i);
            if let Some((c, flag)) = count {
                place.count = c;
                source = format!("{flag} for layer `{}`", spec.name);
            }
            places.push((source, place));
        }
        let seeded = impasto::render::seed_within(
            &model_surface,
            &adjacency,
            curvature.as_deref(),
            scene.file.seed,
            &places,
            budget,
        )?;
        for ((_, place), ps) in places.iter().zip(&seeded) {
            let name = &scene.file.layers[place.layer as usize].name;
            report.push((name.clone(), seed::stats(&model_surface, &place.parts, ps)));
        }
        seeded.into_iter().flatten().collect()
    };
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
    use impasto::field::flow::{self, FlowMode, Topology};
    use impasto::surface::geometry::Surface;
    output::destination(out, &[output::Format::Ply])?;
    let curvature = mode.and_then(FlowMode::parse);
    let (surface, field) = if Input::of(input)? == Input::Mesh {
        if mode == Some("scene") {
            return Err(Error::Usage(format!(
                "--mode scene takes a scene file (.toml), whose layers and guides it follows; {} is a bare mesh, which renders with curvature-min and no guides: use --mode curvature-min or curvature-max",
                input.display()
            )));
        }
        no_sets_on_mesh(input, sets)?;
        let surface = Surface::assemble(impasto::surface::load::load_mesh_file(input)?);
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
    budget: &impasto::budget::Budget,
    target: &output::Destination,
    depth: BitDepth,
    aovs: &[String],
    show_flow: bool,
    quiet: bool,
) -> Result<(), Error> {
    let out = target.path.as_path();
    let start = Instant::now();
    let bar = if quiet {
        indicatif::ProgressBar::hidden()
    } else {
        indicatif::ProgressBar::new_spinner()
    };
    bar.enable_steady_tick(std::time::Duration::from_millis(120));
    let progress = |stage: &str| bar.set_message(stage.to_string());
    let model = impasto::prepare_within(scene, budget, &progress)?;
    let camera = impasto::camera_for(scene, &model);
    impasto::check_view(scene, &model, &camera)?;
    let frame = if show_flow {
        impasto::render::render_flow(scene, &model, &camera, &progress)
    } else {
        impasto::render_frame(scene, &model, &camera, &progress)
    };
    bar.set_message("writing");
    let image = match target.format {
        output::Format::Exr => output::encode_exr(
            camera.width,
            camera.height,
            output::vec3_channels(&frame.image, ["R", "G", "B"]),
        ),
        _ => output::encode_png(&frame.image, camera.width, camera.height, depth),
    };
    output::write_atomic(out, &image)?;
    if target.is_file {
        write_aovs(&frame, out, depth, aovs)?;
        output::write_atomic(
            &output::beside(out, "json"),
            impasto::render::metadata_json(scene, &model, &frame).as_bytes(),
        )?;
    }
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
