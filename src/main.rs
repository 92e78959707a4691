//! The `impasto` command line: parse arguments, run the library, print errors and exit 1.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use clap::builder::PossibleValuesParser;
use clap::{Parser, Subcommand};
use impasto::output::{self, BitDepth};
use impasto::scene::{Input, Overrides};
use impasto::vocab::{Aov, Axis, FlowMode, Palette, Preset, Show, UpAxis};
use impasto::{Error, FrameBuffers, FrameSpec, Scene};

/// The words of a vocabulary, for clap's value checking and `--help`.
fn words<T: Copy>(all: &[T], word: fn(T) -> &'static str, extra: &[&'static str]) -> PossibleValuesParser {
    PossibleValuesParser::new(all.iter().map(|v| word(*v)).chain(extra.iter().copied()))
}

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
        #[command(flatten)]
        frame: FrameArgs,
    },
    /// Render a turntable: a full revolution of the model (the lights stay with the camera) or, with --camera, of the camera round the still model and lights.
    #[command(
        after_help = "Frame 1 is the scene's own view; frame N is turned (N - 1) × 360° / FRAMES. Each frame writes NAME.####.png, its\nNAME.####.json sidecar and the AOVs asked for. A frame depends only on the scene and its number, so machines can\nsplit a sequence with --range and the frames are the same bytes as those of a whole run.\n\nExamples:\n  impasto turntable scenes/portrait.toml --frames 72 -o frames/head.####.png\n  impasto turntable head.glb --frames 36 --range 1..12 --aov depth,stroke-id,base -o out/head.###.png\n  impasto turntable scenes/portrait.toml --camera --resume --gif head.gif -o frames/head.####.png"
    )]
    Turntable {
        /// Scene file or mesh.
        input: PathBuf,
        /// Frame pattern: a .png or .exr file name with one run of `#` for the zero-padded frame number.
        #[arg(short, long, value_name = "DIR/NAME.####.png")]
        output: PathBuf,
        /// Frames in the revolution, 1..10000 (default: the scene's [turntable] frames, 72).
        #[arg(long, allow_negative_numbers = true)]
        frames: Option<u32>,
        /// The frames to render, A..B (inclusive) or A, numbered from 1 (default: all).
        #[arg(long, value_name = "A..B", allow_negative_numbers = true)]
        range: Option<String>,
        /// World axis to turn about (default: the scene's [turntable] axis, else the model's up axis).
        #[arg(long, value_parser = words(Axis::ALL, Axis::word, &[]))]
        axis: Option<String>,
        /// Orbit the camera round the still model and its still lights.
        #[arg(long)]
        camera: bool,
        /// Skip frames whose image and sidecar exist and whose sidecar's scene hash matches.
        #[arg(long)]
        resume: bool,
        /// Also write the frames rendered as an animated GIF preview.
        #[arg(long, value_name = "PATH")]
        gif: Option<PathBuf>,
        /// Frames per second of the GIF and the printed ffmpeg line, 1..100 (default: the scene's [turntable] fps, 24).
        #[arg(long, allow_negative_numbers = true)]
        fps: Option<u32>,
        #[command(flatten)]
        frame: FrameArgs,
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
        #[arg(long, value_parser = words(FlowMode::ALL, FlowMode::word, &["scene"]))]
        mode: Option<String>,
        /// Override a key of the scene file: KEY=VALUE (repeatable), e.g. layer.hair.flow=curvature-min.
        #[arg(long = "set", value_name = "KEY=VALUE")]
        sets: Vec<String>,
    },
    /// Measure how coherent a rendered sequence is: each pair of consecutive frames compared through the known motion.
    #[command(
        after_help = "Every frame needs the AOVs depth, stroke-id and base and its sidecar (render with --aov depth,stroke-id,base).\nPer pair: the share of surface pixels seen in both frames, the motion-compensated luma difference of the painting\nand of the base render, their ratio, the share of pixels that keep their stroke, the share of strokes (20 px or more)\nthat stay visible; then medians, means and the worst pair. The README's \"Measuring coherence\" says how to read them.\n\nExamples:\n  impasto coherence frames/head.####.png\n  impasto coherence a.png b.png --json"
    )]
    Coherence {
        /// DIR/NAME.####.png (every frame of the pattern on disk, `#`s for the frame number), or two or more frame PNGs in order.
        #[arg(required = true, value_name = "FRAMES")]
        frames: Vec<PathBuf>,
        /// Print the report as JSON.
        #[arg(long)]
        json: bool,
    },
    /// Print a lighting preset as the TOML of its lights and environment, to paste into a scene and edit.
    #[command(
        after_help = "Example:\n  impasto lights back >> my-scene.toml   (then delete the scene's own [lighting] table)"
    )]
    Lights {
        /// The preset.
        #[arg(value_parser = words(Preset::ALL, Preset::word, &[]))]
        preset: String,
    },
    /// Write the built-in brush catalogue (9 brushes: an opacity and a height PNG profile each) into a folder.
    Brushes {
        #[arg(long, default_value = "brushes")]
        out: PathBuf,
    },
}

/// What a frame looks like and how it is written: shared by `render` and `turntable`.
#[derive(clap::Args)]
struct FrameArgs {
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
    #[arg(long, value_parser = words(UpAxis::ALL, UpAxis::word, &[]))]
    up: Option<String>,
    /// Palette after the self-portraits (the scene's `palette` key): 1889 pale and cool, 1887
    /// warm yellow-orange; it grades every stroke's colour, a bare mesh's flesh mix too.
    #[arg(long, value_parser = words(Palette::ALL, Palette::word, &[]))]
    palette: Option<String>,
    /// Bits per channel of a PNG output (an .exr holds 32-bit floats).
    #[arg(long, default_value = "8", value_parser = ["8", "16"])]
    depth: String,
    /// Extra outputs beside OUT.png, comma-separated: depth, height, normal, albedo, stroke-id
    /// (float/uint OpenEXR: OUT.<name>.exr), base (the smooth lit surface: OUT.base.png), or all.
    #[arg(long, value_delimiter = ',', value_parser = words(Aov::ALL, Aov::word, &["all"]))]
    aov: Vec<String>,
    /// What to draw: the painting, or the flow field as streaks over the smooth surface.
    #[arg(long, default_value = "paint", value_parser = words(Show::ALL, Show::word, &[]))]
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
}

/// A frame's options, checked: the scene with the command line's overrides, and how to write.
struct Job {
    scene: Scene,
    depth: BitDepth,
    aovs: Vec<Aov>,
    show: Show,
    budget: impasto::budget::Budget,
    pool: rayon::ThreadPool,
    quiet: bool,
}

impl FrameArgs {
    /// Loads the scene or mesh with these overrides and `flags` (scene keys set by a command's own
    /// flags: the `KEY=VALUE` and the flag) and checks the rest.
    fn job(self, input: &Path, mut flags: Vec<(String, String)>) -> Result<Job, Error> {
        let threads = thread_count(self.threads)?;
        if let Some(p) = &self.palette {
            flags.push((format!("palette={p}"), format!("--palette {p}")));
        }
        let overrides = Overrides {
            sets: self.sets,
            flags,
            width: self.width,
            height: self.height,
            seed: self.seed,
            up: self.up.as_deref().and_then(UpAxis::from_word),
        };
        let scene = match Input::of(input)? {
            Input::Mesh => Scene::for_mesh(input, &overrides)?,
            Input::Scene => Scene::load_with(input, &overrides)?,
        };
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .map_err(|e| Error::Usage(format!("--threads: {e}")))?;
        Ok(Job {
            scene,
            depth: if self.depth == "16" {
                BitDepth::Sixteen
            } else {
                BitDepth::Eight
            },
            aovs: wanted_aovs(&self.aov),
            show: Show::from_word(&self.show).unwrap_or(Show::Paint),
            budget: impasto::budget::Budget::new(self.max_particles),
            pool,
            quiet: self.quiet,
        })
    }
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
        Command::Coherence { frames, json } => {
            let report = impasto::coherence::measure(&impasto::coherence::Frames::from_args(&frames))?;
            print!("{}", if json { report.json() } else { report.table() });
            Ok(())
        }
        Command::Lights { preset } => {
            let preset = Preset::from_word(&preset).expect("clap checked the word");
            print!("{}", impasto::scene::preset_toml(preset));
            Ok(())
        }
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
        Command::Render { input, output, frame } => {
            let target = render_destination(&output, &frame.depth, &wanted_aovs(&frame.aov))?;
            let job = frame.job(&input, Vec::new())?;
            job.pool.install(|| render(&job, &target))
        }
        Command::Turntable {
            input,
            output,
            frames,
            range,
            axis,
            camera,
            resume,
            gif,
            fps,
            frame,
        } => {
            // The flags set the scene's [turntable] keys, so they are checked as the file's are.
            let mut sets = Vec::new();
            if let Some(n) = frames {
                sets.push((format!("turntable.frames={n}"), format!("--frames {n}")));
            }
            if let Some(a) = &axis {
                sets.push((format!("turntable.axis={a}"), format!("--axis {a}")));
            }
            if camera {
                sets.push(("turntable.camera=true".into(), "--camera".into()));
            }
            if let Some(f) = fps {
                sets.push((format!("turntable.fps={f}"), format!("--fps {f}")));
            }
            let pattern = impasto::output::FramePattern::parse(&output)?;
            if let Some(g) = &gif {
                output::destination(g, &[output::Format::Gif])?;
            }
            let (depth, aovs) = (frame.depth.clone(), wanted_aovs(&frame.aov));
            let job = frame.job(&input, sets)?;
            let frames = job.scene.file.turntable.frames;
            pattern.check_fits(frames, &output)?;
            let frames = impasto::render::frame_range(range.as_deref(), frames)?;
            // A sequence's folder is made for it (render farms point tasks at a fresh one); the
            // first frame's path stands for all: same folder, same format.
            let first = pattern.path(1);
            if let Some(folder) = first.parent().filter(|f| !f.as_os_str().is_empty()) {
                std::fs::create_dir_all(folder).map_err(|e| Error::io(folder, e))?;
            }
            render_destination(&first, &depth, &aovs)?;
            let run = SequenceRun {
                pattern,
                output: &output,
                frames,
                resume,
                gif: gif.as_deref(),
            };
            job.pool.install(|| turntable(&job, &run))
        }
    }
}

/// The AOVs `--aov` asks for, in the order they are listed (`all`: every one).
fn wanted_aovs(names: &[String]) -> Vec<Aov> {
    Aov::ALL
        .iter()
        .copied()
        .filter(|a| names.iter().any(|n| n == a.word() || n == "all"))
        .collect()
}

/// Checks the render's output and the sidecars beside it before any work: the format from the
/// extension, `--depth 16` only for a PNG, and `--aov` only beside a regular file (beside
/// `/dev/null` the AOVs would go into `/dev`). A device or FIFO gets no `OUT.json` either.
fn render_destination(out: &Path, depth: &str, aovs: &[Aov]) -> Result<output::Destination, Error> {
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
                "--aov {}: {} is not a regular file (a device or FIFO), so there is no folder to put OUT.<name>.exr beside it; write the render to a file",
                first.word(),
                out.display()
            )));
        }
        return Ok(target);
    }
    for suffix in aovs.iter().map(|a| impasto::render::aov_suffix(*a)).chain(["json"]) {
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
    use impasto::particles::seed::{Count, Particle};
    use impasto::render::inspect::{self, SeededLayer};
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
    let layers = if Input::of(input)? == Input::Mesh {
        no_sets_on_mesh(input, sets)?;
        if let Some(name) = layer {
            return Err(Error::Usage(format!(
                "--layer {name}: {} is a bare mesh, which has one layer over everything and no names; --layer takes a scene file (.toml)",
                input.display()
            )));
        }
        let (count, source) = count.unwrap_or((Count::Amount(100_000), "the default amount"));
        vec![inspect::seed_mesh(input, count, source, seed.unwrap_or(0), budget)?]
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
        inspect::seed_scene(&scene, layer, count, budget)?
    };
    let all: Vec<Particle> = layers.iter().flat_map(|l| l.particles.iter().copied()).collect();
    output::write_atomic(out, &output::encode_ply(&all))?;
    if stats {
        for SeededLayer { name, stats: s, .. } in &layers {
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
    use impasto::render::inspect;
    output::destination(out, &[output::Format::Ply])?;
    let curvature = mode.and_then(FlowMode::from_word);
    let (surface, field) = if Input::of(input)? == Input::Mesh {
        if mode == Some("scene") {
            return Err(Error::Usage(format!(
                "--mode scene takes a scene file (.toml), whose layers and guides it follows; {} is a bare mesh, which renders with curvature-min and no guides: use --mode curvature-min or curvature-max",
                input.display()
            )));
        }
        no_sets_on_mesh(input, sets)?;
        inspect::mesh_flow(input, curvature.unwrap_or(FlowMode::CurvatureMin))?
    } else {
        inspect::scene_flow(&Scene::load(input, sets)?, curvature)?
    };
    output::write_atomic(out, &output::encode_flow_ply(&surface, &field))
}

/// The progress display: a spinner or bar on a terminal, nothing with `-q` (indicatif hides it
/// when stderr is not a terminal).
fn progress_bar(quiet: bool, length: Option<u64>) -> indicatif::ProgressBar {
    match (quiet, length) {
        (true, _) => indicatif::ProgressBar::hidden(),
        (false, None) => indicatif::ProgressBar::new_spinner(),
        (false, Some(n)) => indicatif::ProgressBar::new(n).with_style(
            indicatif::ProgressStyle::with_template("{bar:30} {pos}/{len} frames, {msg}, {eta} left")
                .expect("a valid template"),
        ),
    }
}

/// The summary line's stage times: `load 1.20s, bvh 0.30s, …`.
fn stage_times<'a>(timings: impl Iterator<Item = &'a (&'static str, std::time::Duration)>) -> String {
    timings
        .map(|(name, d)| format!("{name} {:.2}s", d.as_secs_f32()))
        .collect::<Vec<_>>()
        .join(", ")
}

fn render(job: &Job, target: &output::Destination) -> Result<(), Error> {
    let out = target.path.as_path();
    let start = Instant::now();
    let bar = progress_bar(job.quiet, None);
    bar.enable_steady_tick(std::time::Duration::from_millis(120));
    let progress = |stage: &str| bar.set_message(stage.to_string());
    let model = impasto::prepare_within(&job.scene, &job.budget, &progress)?;
    let spec = FrameSpec {
        show: job.show,
        ..model.frame_spec()
    };
    impasto::check_frame(&model, &spec)?;
    bar.set_message("painting");
    let mut buffers = FrameBuffers::default();
    let frame = impasto::render_frame(&model, &spec, &mut buffers);
    bar.set_message("writing");
    impasto::render::write_frame(&model, &frame, target, job.depth, &job.aovs, None)?;
    bar.finish_and_clear();
    if !job.quiet {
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
            spec.camera.width,
            spec.camera.height,
            frame.strokes_drawn,
            frame.strokes_visible,
            model.surface.triangles.len(),
            start.elapsed().as_secs_f32(),
            stage_times(model.timings.iter().chain(&frame.timings))
        );
    }
    Ok(())
}

/// A turntable's command line beyond the frame options.
struct SequenceRun<'a> {
    pattern: impasto::output::FramePattern,
    output: &'a Path,
    frames: std::ops::RangeInclusive<u32>,
    resume: bool,
    gif: Option<&'a Path>,
}

fn turntable(job: &Job, run: &SequenceRun) -> Result<(), Error> {
    use impasto::render::{Turntable, sequence_hash};
    let start = Instant::now();
    let spec = &job.scene.file.turntable;
    let frames = run.frames.clone();
    let hash = sequence_hash(&job.scene, job.show)?;
    // With --resume, the frames already done (their image, AOVs and a sidecar of this hash).
    let todo: Vec<u32> = frames
        .clone()
        .filter(|&f| !(run.resume && impasto::render::frame_done(&run.pattern.path(f.into()), &job.aovs, &hash)))
        .collect();
    let skipped = frames.clone().count() - todo.len();
    let mut rendered = 0;
    let mut timings = String::new();
    if !todo.is_empty() {
        let bar = progress_bar(job.quiet, None);
        bar.enable_steady_tick(std::time::Duration::from_millis(120));
        let progress = |stage: &str| bar.set_message(stage.to_string());
        let model = impasto::prepare_within(&job.scene, &job.budget, &progress)?;
        bar.finish_and_clear();
        let turntable = Turntable {
            frames: spec.frames,
            axis: match spec.axis {
                Some(Axis::Y) => glam::Vec3::Y,
                Some(Axis::Z) => glam::Vec3::Z,
                None => model.up,
            },
            orbit_camera: spec.camera,
        };
        let base = FrameSpec {
            show: job.show,
            ..model.frame_spec()
        };
        // Every frame's view is checked before the first is written.
        let specs: Vec<(u32, FrameSpec)> = todo
            .iter()
            .map(|&f| (f, turntable.frame_spec(&model, &base, f)))
            .collect();
        for (_, spec) in &specs {
            impasto::check_frame(&model, spec)?;
        }
        let bar = progress_bar(job.quiet, Some(specs.len() as u64));
        let mut buffers = FrameBuffers::default();
        for (number, spec) in &specs {
            let path = run.pattern.path(u64::from(*number));
            let info = impasto::render::SequenceFrame {
                frame: *number,
                frames: turntable.frames,
                angle: turntable.angle(*number),
                scene_hash: hash.clone(),
            };
            let clock = Instant::now();
            let target = output::destination(&path, &[output::Format::Png, output::Format::Exr])?;
            let frame = impasto::render_frame(&model, spec, &mut buffers);
            impasto::render::write_frame(&model, &frame, &target, job.depth, &job.aovs, Some(&info))?;
            rendered += 1;
            bar.set_message(format!("{:.2}s a frame", clock.elapsed().as_secs_f32()));
            bar.inc(1);
        }
        bar.finish_and_clear();
        timings = format!(" ({})", stage_times(model.timings.iter()));
    }
    if let Some(gif) = run.gif {
        let paths: Vec<PathBuf> = frames.clone().map(|f| run.pattern.path(f.into())).collect();
        output::write_atomic(gif, &output::encode_gif(&paths, spec.fps)?)?;
    }
    if !job.quiet {
        eprintln!(
            "{}: frames {}..{} of {}, {rendered} rendered, {skipped} already done, {:.1}s{timings}",
            run.output.display(),
            frames.start(),
            frames.end(),
            spec.frames,
            start.elapsed().as_secs_f32(),
        );
        if which("ffmpeg") {
            let pattern = run.output.to_string_lossy();
            let digits = pattern.matches('#').count();
            let numbered = pattern.replacen(&"#".repeat(digits), &format!("%0{digits}d"), 1);
            eprintln!(
                "an MP4 of it: ffmpeg -framerate {} -start_number {} -i '{numbered}' -c:v libx264 -pix_fmt yuv420p -vf 'pad=ceil(iw/2)*2:ceil(ih/2)*2' turntable.mp4",
                spec.fps,
                frames.start()
            );
        }
    }
    Ok(())
}

/// Whether a program is on the PATH.
fn which(program: &str) -> bool {
    std::env::var_os("PATH").is_some_and(|paths| std::env::split_paths(&paths).any(|dir| dir.join(program).is_file()))
}
