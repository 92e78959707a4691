//! The `impasto` command line: parse arguments, run the library, print errors and exit 1.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use clap::builder::PossibleValuesParser;
use clap::{Parser, Subcommand};
use impasto::output::{self, BitDepth};
use impasto::render::FrameOutputs;
use impasto::scene::{Input, Overrides};
use impasto::vocab::{Aov, AovFile, Axis, BakeColor, FlowMode, Palette, Preset, Show, UpAxis};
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
    after_help = "Examples:\n  impasto render scenes/portrait.toml -o portrait.png\n  impasto render head.glb -o head.png --width 800 --height 1000\n  impasto render scenes/portrait.toml -o p.png --set layer.skin-base.size=0.009 --set lighting.preset=short\n  impasto flow bust.obj --mode curvature-max -o bust-flow.ply\n  impasto pattern --layers scenes/plane-3-layers.toml -o plane.png --displacement plane.height.png\n  impasto flowmap spot.obj -o spot-flow.png\n  impasto bake head.glb -o baked/ --size 2048\n  impasto measure scenes/portrait.toml --width 800 --height 1000\n  impasto brushes --out brushes/"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Render a scene file (.toml) or a bare mesh (.obj, .gltf, .glb) to a PNG or a linear OpenEXR image.
    #[command(
        after_help = "A bare mesh is fitted to a head's size, framed in three-quarter view and painted with the default layers.\nKEY for --set: `seed`, `width`, `SECTION.KEY` (e.g. camera.fov, lighting.preset) or `layer.NAME.KEY`.\nA PNG is tagged sRGB; an OpenEXR is ZIP compressed, and with --aov-file single holds the AOVs as parts named by them.\n\nExamples:\n  impasto render scenes/portrait.toml -o p.png --aov depth,normal,albedo\n  impasto render scenes/portrait.toml -o p.exr --aov depth,normal,albedo,stroke-id --aov-file single\n  impasto render scenes/portrait.toml -o p.exr --linear"
    )]
    Render {
        /// Scene file or mesh.
        input: PathBuf,
        /// Output image: .png (sRGB) or .exr (float RGB: the graded display-linear image, or with --linear the scene-linear one).
        #[arg(short, long)]
        output: PathBuf,
        #[command(flatten)]
        frame: FrameArgs,
    },
    /// Render a turntable: a full revolution of the model (the lights stay with the camera) or, with --camera, of the camera round the still model and lights.
    #[command(
        after_help = "Frame 1 is the scene's own view; frame N is turned (N - 1) × 360° / FRAMES. Each frame writes NAME.####.png, its\nNAME.####.json sidecar and the AOVs asked for. A frame depends only on the scene and its number, so machines can\nsplit a sequence with --range and the frames are the same bytes as those of a whole run.\n\nExamples:\n  impasto turntable scenes/portrait.toml --frames 72 -o frames/head.####.png\n  impasto turntable head.glb --frames 36 --range 1..12 --aov depth,stroke-id,base -o out/head.###.png\n  impasto turntable scenes/portrait.toml --camera --resume --gif head.gif -o frames/head.####.png\n  impasto turntable head.glb --frames 36 --aov all --aov-file single --linear -o out/head.####.exr"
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
    /// Measure a face's brushwork as the paintings are measured: orientation coherence, the along-stroke length scale and the bare surface.
    #[command(
        after_help = "On an image (PNG or JPEG), give the face as --box and --face-width, or as a --mask the image's size (white: the\nface). A scene or mesh is rendered first (--width, --height, --set ... as for render) and measured on its face: the\npixels of its skin layers' strokes, closed by 3 px, or for a bare mesh the silhouette rows between its 15th and 60th\npercentile. Every figure is read with the face scaled to 400 px wide and the mask eroded by 8 px. The README's\n\"Measuring brushwork\" says what the figures are.\n\nExamples:\n  impasto measure painting.jpg --box 300,450,800,950 --face-width 330\n  impasto measure render.png --mask face.png\n  impasto measure scenes/portrait.toml --width 800 --height 1000 --json"
    )]
    Measure {
        /// An image (.png, .jpg), a scene file (.toml) or a mesh (.obj, .gltf, .glb).
        input: PathBuf,
        /// An image's face: a box X0,Y0,X1,Y1 in its own pixels (X1, Y1 exclusive).
        #[arg(
            long = "box",
            value_name = "X0,Y0,X1,Y1",
            conflicts_with = "mask",
            requires = "face_width"
        )]
        region: Option<String>,
        /// An image's face: a greyscale mask of the image's size, white on the face.
        #[arg(long, value_name = "MASK.png")]
        mask: Option<PathBuf>,
        /// The face's width in the image, pixels (default with --mask: the mask's 5th-95th percentile span of columns).
        #[arg(long, value_name = "PX", allow_negative_numbers = true)]
        face_width: Option<f32>,
        /// Render width in pixels (a scene or mesh; default: the scene's).
        #[arg(long, allow_negative_numbers = true)]
        width: Option<u32>,
        /// Render height in pixels (a scene or mesh; default: the scene's).
        #[arg(long, allow_negative_numbers = true)]
        height: Option<u32>,
        /// Print the figures as JSON, with the correlation curves.
        #[arg(long)]
        json: bool,
        /// Also write a render's face mask as a PNG (white: measured), to see what was measured.
        #[arg(long, value_name = "PATH.png")]
        write_mask: Option<PathBuf>,
        #[command(flatten)]
        model: ModelArgs,
    },
    /// Bake the surface flow field of a mesh with UVs (or a scene's model) into a flow map for `impasto pattern` (RGB PNG).
    #[command(
        after_help = "Red is the stroke direction's x (right), green its y (up the image), each 0.5 + 0.5 v; texels outside every UV chart are\nneutral (128, 128). Each UV chart gets one sign of the line field, so its strokes all run one way.\n\nExamples:\n  impasto flowmap head.glb -o head-flow.png --size 2048x2048\n  impasto flowmap scenes/portrait.toml --mode curvature-max -o flow.png"
    )]
    Flowmap {
        /// Scene file or mesh (.obj, .gltf, .glb) with UVs.
        input: PathBuf,
        /// Output flow map: PNG.
        #[arg(short, long)]
        output: PathBuf,
        /// Map size in texels.
        #[arg(long, value_name = "WxH", default_value = "1024x1024")]
        size: String,
        /// Texels of padding round each UV chart.
        #[arg(long, default_value_t = impasto::uvmaps::bake::DEFAULT_PADDING)]
        padding: u32,
        /// The principal direction to follow, as for `impasto flow`.
        #[arg(long, value_parser = words(FlowMode::ALL, FlowMode::word, &["scene"]))]
        mode: Option<String>,
        /// Override a key of the scene file: KEY=VALUE (repeatable).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        sets: Vec<String>,
    },
    /// Bake the surface painting of a mesh with UVs (or a scene's model) into colour, height and normal textures, written as a glTF 2.0.
    #[command(
        after_help = "Writes DIR/NAME.gltf, NAME.bin, NAME.color.png (sRGB), NAME.height.png (16-bit paint height) and NAME.normal.png\n(tangent space, +Y up, as glTF reads it); NAME is the input's stem. With -o DIR/NAME.glb it writes one binary NAME.glb\nholding the mesh and the colour and normal textures, and NAME.height.png beside it. Each part is its own mesh and\nmaterial, named by the part; the parts share the textures, so parts whose UVs overlap get a warning. The strokes are\nthose a render paints (paint layers; contour lines and the backdrop follow one camera and are left out), composited per\ntexel from their 3D geometry.\n\nExamples:\n  impasto bake head.glb -o baked/ --size 2048\n  impasto bake head.obj -o baked/head-painted.glb\n  impasto bake scenes/head.toml -o baked/ --color reference --set seed=3"
    )]
    Bake {
        /// Scene file or mesh (.obj, .gltf, .glb) with UVs.
        input: PathBuf,
        /// Output folder (made if missing), or a .glb file.
        #[arg(short, long, value_name = "DIR|NAME.glb")]
        output: PathBuf,
        /// Side of the square textures, 16..8192 texels.
        #[arg(long, default_value_t = 2048, allow_negative_numbers = true)]
        size: u32,
        /// Texels each UV chart is grown by past its border, 0..256.
        #[arg(long, default_value_t = impasto::render::bake::DEFAULT_PADDING)]
        padding: u32,
        /// The strokes' colour: albedo (the paint under full light, for a viewer that lights the model) or reference (lit as the render lights it).
        #[arg(long, default_value = "albedo", value_parser = words(BakeColor::ALL, BakeColor::word, &[]))]
        color: String,
        #[command(flatten)]
        model: ModelArgs,
    },
    /// Make a brushstroke pattern map in UV space (RGBA PNG) from a colour map, a flow map and a brush, or from a TOML file of layers.
    #[command(
        after_help = "Sizes are fractions of the pattern's width; the output size defaults to the first layer's colour map's. A flow map's red is x (right)\nand green y (up), each 0.5 + 0.5 v. --color takes an image or #rrggbb, --flow an image or X,Y. Paths in a layers file are relative to it.\n\nExamples:\n  impasto pattern --color c.png --flow f.png --brush long-2 --amount 4000 --stroke-size 0.05 --stroke-size-variation 0.03 -o p.png\n  impasto pattern --layers scenes/plane-3-layers.toml -o p.png --displacement p.height.png --normal p.normal.png"
    )]
    Pattern {
        /// A TOML file of layers, composited in order (instead of the one layer the flags below give).
        #[arg(long, value_name = "FILE.toml", conflicts_with_all = ["color", "flow", "brush", "mask", "amount", "stroke_size", "stroke_size_variation"])]
        layers: Option<PathBuf>,
        /// Colour map: an image, or one colour #rrggbb.
        #[arg(long, value_name = "IMAGE|#rrggbb")]
        color: Option<String>,
        /// Flow map: an image (red = x, green = y up, each 0.5 + 0.5 v), or one vector X,Y.
        #[arg(long, value_name = "IMAGE|X,Y", allow_negative_numbers = true)]
        flow: Option<String>,
        /// Brush: a catalogue name (general, long-2, ...) or a greyscale image (white opaque).
        #[arg(long)]
        brush: Option<String>,
        /// Mask: a greyscale image; black gets no paint.
        #[arg(long, value_name = "IMAGE")]
        mask: Option<String>,
        /// Number of strokes.
        #[arg(long, allow_negative_numbers = true)]
        amount: Option<i64>,
        /// Stroke length, a fraction of the pattern's width.
        #[arg(long, allow_negative_numbers = true)]
        stroke_size: Option<f64>,
        /// The other end of the stroke lengths: each is a random blend of the two (default: no variation).
        #[arg(long, allow_negative_numbers = true)]
        stroke_size_variation: Option<f64>,
        /// Random seed (default: the layers file's, else 0).
        #[arg(long, allow_negative_numbers = true)]
        seed: Option<u64>,
        /// Output size in pixels (default: the first image map's).
        #[arg(long, value_name = "WxH")]
        size: Option<String>,
        /// Output pattern map: RGBA PNG.
        #[arg(short, long)]
        output: PathBuf,
        /// Also write the displacement map (the pattern desaturated, then levelled) as a 16-bit PNG.
        #[arg(long, value_name = "PATH.png")]
        displacement: Option<PathBuf>,
        /// Levels of the displacement: input black, input white (0..1) and gamma.
        #[arg(long, value_name = "BLACK,WHITE,GAMMA")]
        levels: Option<String>,
        /// Output range of the displacement's levels (default 0,1).
        #[arg(long, value_name = "LOW,HIGH")]
        output_range: Option<String>,
        /// Also write the tangent-space normal map of the displacement (OpenGL convention, +y up).
        #[arg(long, value_name = "PATH.png")]
        normal: Option<PathBuf>,
        /// Slope of the normal map for a height step of 1 across one pixel (default 4).
        #[arg(long, allow_negative_numbers = true)]
        normal_strength: Option<f32>,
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
    /// Bits per channel of a PNG output (an .exr holds 32-bit floats).
    #[arg(long, default_value = "8", value_parser = ["8", "16"])]
    depth: String,
    /// Extra outputs beside OUT.png, comma-separated: depth, height, normal, albedo, stroke-id
    /// (float/uint OpenEXR: OUT.<name>.exr), base (the smooth lit surface: OUT.base.png), or all.
    #[arg(long, value_delimiter = ',', value_parser = words(Aov::ALL, Aov::word, &["all"]))]
    aov: Vec<String>,
    /// Where the AOVs go: separate (each its own file beside the image) or single (parts of the
    /// image's own multi-part OpenEXR, beside its `beauty` part; needs -o NAME.exr).
    #[arg(long, default_value = "separate", value_parser = words(AovFile::ALL, AovFile::word, &[]))]
    aov_file: String,
    /// Write the OpenEXR image scene-linear: the light of the impasto pass before the grade
    /// (exposure, white balance, contrast, saturation, filmic curve); needs -o NAME.exr.
    #[arg(long)]
    linear: bool,
    /// What to draw: the painting, or the flow field as streaks over the smooth surface.
    #[arg(long, default_value = "paint", value_parser = words(Show::ALL, Show::word, &[]))]
    show: String,
    #[command(flatten)]
    model: ModelArgs,
}

/// How the model is made and prepared: shared by `render`, `turntable` and `bake`.
#[derive(clap::Args)]
struct ModelArgs {
    /// Random seed: the same seed gives the same result.
    #[arg(long, allow_negative_numbers = true)]
    seed: Option<u64>,
    /// Override a scene key: KEY=VALUE (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    sets: Vec<String>,
    /// Up axis of a bare mesh (default: detected).
    #[arg(long, value_parser = words(UpAxis::ALL, UpAxis::word, &[]))]
    up: Option<String>,
    /// Palette after the self-portraits (the scene's `palette` key): 1889 pale and cool, 1887
    /// warm yellow-orange; it grades every stroke's colour and picks a bare mesh's flesh (unless
    /// `--set flesh=1887|1889|off` does).
    #[arg(long, value_parser = words(Palette::ALL, Palette::word, &[]))]
    palette: Option<String>,
    /// Worker threads, up to 256 or the core count (default or 0: all cores). The output does not depend on it.
    #[arg(long, allow_negative_numbers = true)]
    threads: Option<usize>,
    /// Refuse scenes that would seed more particles than this, in all layers together.
    #[arg(long, value_name = "N", allow_negative_numbers = true, default_value_t = impasto::budget::DEFAULT_MAX_PARTICLES)]
    max_particles: u64,
    /// No progress display and no summary.
    #[arg(short, long)]
    quiet: bool,
}

/// The model's options, checked: the scene with the command line's overrides, its budget and
/// the worker threads.
struct ModelJob {
    scene: Scene,
    budget: impasto::budget::Budget,
    pool: rayon::ThreadPool,
    quiet: bool,
}

impl ModelArgs {
    /// Loads the scene or mesh with these overrides, `flags` (scene keys set by a command's own
    /// flags: the `KEY=VALUE` and the flag) and the image size, and checks the rest.
    fn job(
        self,
        input: &Path,
        mut flags: Vec<(String, String)>,
        size: (Option<u32>, Option<u32>),
    ) -> Result<ModelJob, Error> {
        let threads = thread_count(self.threads)?;
        if let Some(p) = &self.palette {
            flags.push((format!("palette={p}"), format!("--palette {p}")));
        }
        let overrides = Overrides {
            sets: self.sets,
            flags,
            width: size.0,
            height: size.1,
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
        Ok(ModelJob {
            scene,
            budget: impasto::budget::Budget::new(self.max_particles),
            pool,
            quiet: self.quiet,
        })
    }
}

/// A frame's options, checked: the scene with the command line's overrides, and how to write.
struct Job {
    scene: Scene,
    outputs: FrameOutputs,
    show: Show,
    budget: impasto::budget::Budget,
    pool: rayon::ThreadPool,
    quiet: bool,
}

impl FrameArgs {
    /// How the frames are written, as the flags say.
    fn outputs(&self) -> FrameOutputs {
        FrameOutputs {
            depth: if self.depth == "16" {
                BitDepth::Sixteen
            } else {
                BitDepth::Eight
            },
            aovs: wanted_aovs(&self.aov),
            aov_file: AovFile::from_word(&self.aov_file).unwrap_or(AovFile::Separate),
            linear: self.linear,
        }
    }

    /// Loads the scene or mesh with these overrides and `flags` (as [`ModelArgs::job`]) and checks
    /// the rest.
    fn job(self, input: &Path, flags: Vec<(String, String)>) -> Result<Job, Error> {
        let outputs = self.outputs();
        let model = self.model.job(input, flags, (self.width, self.height))?;
        Ok(Job {
            scene: model.scene,
            outputs,
            show: Show::from_word(&self.show).unwrap_or(Show::Paint),
            budget: model.budget,
            pool: model.pool,
            quiet: model.quiet,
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
    let message = impasto::error::one_line(message.strip_prefix("error: ").unwrap_or(&message)).into_owned();
    eprintln!("error: {message}");
    ExitCode::FAILURE
}

fn run(cli: Cli) -> Result<(), Error> {
    match cli.command {
        Command::Coherence { frames, json } => {
            let report = impasto::coherence::measure(&impasto::coherence::Frames::from_args(&frames))?;
            print!("{}", if json { report.json() } else { report.table() });
            Ok(())
        }
        Command::Measure {
            input,
            region,
            mask,
            face_width,
            width,
            height,
            json,
            write_mask,
            model,
        } => {
            let region = ImageRegion {
                region,
                mask,
                face_width,
            };
            let figures = measure(&input, region, (width, height), write_mask.as_deref(), model)?;
            if json {
                println!("{}", serde_json::to_string_pretty(&figures).expect("figures serialise"));
            } else {
                print!("{}", figures.table());
            }
            Ok(())
        }
        Command::Lights { preset } => {
            let preset = Preset::from_word(&preset).expect("clap checked the word");
            print!("{}", impasto::scene::preset_toml(preset));
            Ok(())
        }
        Command::Brushes { out } => {
            let written = impasto::output::brushes::write_catalogue(&out, &impasto::paint::brush::catalogue())?;
            for p in written {
                println!("{}", p.display());
            }
            Ok(())
        }
        Command::Bake {
            input,
            output,
            size,
            padding,
            color,
            model,
        } => {
            if !impasto::render::bake::SIZES.contains(&size) {
                let sizes = impasto::render::bake::SIZES;
                return Err(Error::Usage(format!(
                    "--size {size}: expected {} to {} texels a side",
                    sizes.start(),
                    sizes.end()
                )));
            }
            if padding > 256 {
                return Err(Error::Usage(format!("--padding {padding}: expected 0 to 256 texels")));
            }
            let spec = impasto::render::bake::BakeSpec {
                size,
                padding,
                color: BakeColor::from_word(&color).expect("clap checked the word"),
            };
            let job = model.job(&input, Vec::new(), (None, None))?;
            job.pool.install(|| bake(&job, &input, &output, &spec))
        }
        Command::Flowmap {
            input,
            output,
            size,
            padding,
            mode,
            sets,
        } => flowmap(&input, &output, &size, padding, mode.as_deref(), &sets),
        Command::Pattern {
            layers,
            color,
            flow,
            brush,
            mask,
            amount,
            stroke_size,
            stroke_size_variation,
            seed,
            size,
            output,
            displacement,
            levels,
            output_range,
            normal,
            normal_strength,
        } => {
            let mut input = match layers {
                Some(file) => impasto::uvmaps::layers::read_layers_file(&file)?,
                None => one_layer(color, flow, brush, mask, amount, stroke_size, stroke_size_variation)?,
            };
            use impasto::uvmaps::Given;
            if let Some(s) = seed {
                input.seed = s;
            }
            if let Some(s) = size {
                input.size = Some(Given::new(numbers(&s, 'x', "--size")?, "--size"));
            }
            if displacement.is_none() && normal.is_none() {
                let unused = [
                    ("--levels", levels.is_some()),
                    ("--output-range", output_range.is_some()),
                ]
                .into_iter()
                .chain([("--normal-strength", normal_strength.is_some())])
                .find(|(_, given)| *given);
                if let Some((flag, _)) = unused {
                    return Err(Error::Usage(format!(
                        "{flag} shapes the relief maps, and none is asked for: add --displacement PATH.png or --normal PATH.png"
                    )));
                }
            }
            if let Some(l) = levels {
                input.levels = Some(Given::new(numbers(&l, ',', "--levels")?, "--levels"));
            }
            if let Some(r) = output_range {
                input.output_range = Some(Given::new(numbers(&r, ',', "--output-range")?, "--output-range"));
            }
            if let Some(n) = normal_strength {
                input.normal_strength = Some(Given::new(n, "--normal-strength"));
            }
            pattern(&input, &output, displacement.as_deref(), normal.as_deref())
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
            let target = render_destination(&output, &frame.outputs())?;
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
            let job = frame.job(&input, sets)?;
            let frames = job.scene.file.turntable.frames;
            pattern.check_fits(frames, &output)?;
            let frames = impasto::render::frame_range(range.as_deref(), frames)?;
            let exr = pattern
                .path(1)
                .extension()
                .is_some_and(|e| e.eq_ignore_ascii_case("exr"));
            if let Some(g) = gif.as_ref().filter(|_| exr) {
                return Err(Error::Usage(format!(
                    "--gif {}: the frames {} are OpenEXR, the linear image, which a GIF preview is not made from; render PNG frames (NAME.####.png) for a GIF",
                    g.display(),
                    output.display()
                )));
            }
            // A sequence's folder is made for it (render farms point tasks at a fresh one), and
            // taken away again when the run fails before it writes a frame.
            let made = output::create_folders(&pattern.dir)?;
            let result = sequence_outputs(&pattern, frames.clone(), &job.outputs, gif.as_deref()).and_then(|outputs| {
                let run = SequenceRun {
                    pattern,
                    output: &output,
                    frames,
                    resume,
                    gif: gif.as_deref(),
                    outputs,
                };
                job.pool.install(|| turntable(&job, &run))
            });
            if result.is_err() {
                output::remove_empty_folders(&made);
            }
            result
        }
    }
}

/// The first of some flags that was given.
fn first_given<'a>(flags: &[(&'a str, bool)]) -> Option<&'a str> {
    flags.iter().find(|(_, given)| *given).map(|(flag, _)| *flag)
}

/// `impasto measure`'s flags that find the face in an image.
struct ImageRegion {
    region: Option<String>,
    mask: Option<PathBuf>,
    face_width: Option<f32>,
}

/// `impasto measure`: an image on its given face, or a scene or mesh rendered and measured on
/// its own face (whose mask goes to `write_mask` if asked).
fn measure(
    input: &Path,
    ImageRegion {
        region,
        mask,
        face_width,
    }: ImageRegion,
    size: (Option<u32>, Option<u32>),
    write_mask: Option<&Path>,
    model: ModelArgs,
) -> Result<impasto::measure::brushwork::Brushwork, Error> {
    use impasto::measure::brushwork::{self, Region};
    let ext = input.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
    if matches!(ext.as_deref(), Some("png" | "jpg" | "jpeg")) {
        let render_flags = [
            ("--width", size.0.is_some()),
            ("--height", size.1.is_some()),
            ("--write-mask", write_mask.is_some()),
        ];
        if let Some(flag) = first_given(&render_flags) {
            return Err(Error::Usage(format!(
                "{flag}: {} is an image, measured at its own size on the face given; --width, --height and --write-mask are for a render",
                input.display()
            )));
        }
        let region = match (region, mask) {
            (Some(b), _) => match numbers::<u32>(&b, ',', "--box")?[..] {
                [x0, y0, x1, y1] => Region::Box([x0, y0, x1, y1], face_width.expect("clap requires --face-width")),
                _ => return Err(Error::Usage(format!("--box {b}: expected four numbers X0,Y0,X1,Y1"))),
            },
            (None, Some(m)) => Region::Mask(m, face_width),
            (None, None) => {
                return Err(Error::Usage(format!(
                    "{}: an image needs its face: --box X0,Y0,X1,Y1 --face-width PX, or --mask MASK.png",
                    input.display()
                )));
            }
        };
        return brushwork::measure_image(input, &region);
    }
    if Input::of(input).is_err() {
        return Err(Error::Usage(format!(
            "{}: expected an image (.png, .jpg), a scene file (.toml) or a mesh (.obj, .gltf, .glb)",
            input.display()
        )));
    }
    let image_flags = [
        ("--box", region.is_some()),
        ("--mask", mask.is_some()),
        ("--face-width", face_width.is_some()),
    ];
    if let Some(flag) = first_given(&image_flags) {
        return Err(Error::Usage(format!(
            "{flag}: {} is rendered and measured on its own face; --box, --mask and --face-width are for an image",
            input.display()
        )));
    }
    if let Some(path) = write_mask {
        output::destination(path, &[output::Format::Png])?;
    }
    let job = model.job(input, Vec::new(), size)?;
    job.pool.install(|| {
        let model = impasto::prepare_within(&job.scene, &job.budget, &|_| {})?;
        if let Some(path) = write_mask {
            output::alias::refuse_aliases(&[output::alias::Output::new("--write-mask", path)])?;
        }
        let spec = model.frame_spec();
        impasto::check_frame(&model, &spec)?;
        let mut buffers = FrameBuffers::default();
        let frame = impasto::render_frame(&model, &spec, &mut buffers);
        if let Some(path) = write_mask {
            let mask = brushwork::frame_face(&model, &frame).mask;
            let grey: Vec<u8> = mask.data.iter().flat_map(|&b| [255 * b as u8; 3]).collect();
            output::write_atomic(
                path,
                &output::encode_rgb_png(&grey, spec.camera.width, spec.camera.height),
            )?;
        }
        brushwork::measure_frame(&model, &frame)
    })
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
/// extension, `--depth 16` only for a PNG, `--linear` and `--aov-file single` only for an
/// OpenEXR, and separate AOVs only beside a regular file (beside `/dev/null` they would go into
/// `/dev`). A device or FIFO gets no `OUT.json` either.
fn render_destination(out: &Path, outputs: &FrameOutputs) -> Result<output::Destination, Error> {
    use output::Format;
    let target = output::destination(out, &[Format::Png, Format::Exr])?;
    if target.format == Format::Exr && outputs.depth == BitDepth::Sixteen {
        return Err(Error::Usage(format!(
            "--depth 16: {} is OpenEXR, which holds the linear image as 32-bit floats; --depth sets the bits of a PNG",
            out.display()
        )));
    }
    if target.format == Format::Png {
        let exr_only = [
            ("--linear", outputs.linear, "the scene-linear image is float"),
            (
                "--aov-file single",
                outputs.aov_file == AovFile::Single,
                "the AOVs go into the image's own file as its parts",
            ),
        ];
        if let Some((flag, _, why)) = exr_only.iter().find(|(_, given, _)| *given) {
            return Err(Error::Usage(format!(
                "{flag}: {} is a PNG, which holds the graded 8- or 16-bit display image; {why}: write -o NAME.exr",
                out.display()
            )));
        }
    }
    let aovs = outputs.separate_aovs();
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
    output::check_writable(out)?;
    for file in &frame_outputs(&target, aovs)[1..] {
        output::check_replaceable(&file.path)?;
    }
    Ok(target)
}

/// Every file a frame written to `target` makes: the image and, beside a regular file, its AOVs
/// and sidecar, each named as the error would name it.
fn frame_outputs(target: &output::Destination, aovs: &[Aov]) -> Vec<output::alias::Output> {
    use output::alias::Output;
    let out = &target.path;
    let mut files = vec![Output::new("-o", out)];
    if target.is_file {
        files.extend(aovs.iter().map(|a| {
            Output::new(
                format!("the {} AOV of -o", a.word()),
                output::beside(out, impasto::render::aov_suffix(*a)),
            )
        }));
        files.push(Output::new("the sidecar of -o", output::beside(out, "json")));
    }
    files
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
    output::alias::refuse_aliases(&[output::alias::Output::new("-o", out)])?;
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
    output::destination(out, &[output::Format::Ply])?;
    let (surface, field) = flow_field(input, mode, sets)?;
    output::alias::refuse_aliases(&[output::alias::Output::new("-o", out)])?;
    output::write_atomic(out, &output::encode_flow_ply(&surface, &field))
}

/// The model of a mesh or scene and its flow field, as `impasto flow` computes it.
fn flow_field(
    input: &Path,
    mode: Option<&str>,
    sets: &[String],
) -> Result<(impasto::surface::geometry::Surface, impasto::field::flow::FlowField), Error> {
    use impasto::render::inspect;
    let curvature = mode.and_then(FlowMode::from_word);
    if Input::of(input)? == Input::Mesh {
        if mode == Some("scene") {
            return Err(Error::Usage(format!(
                "--mode scene takes a scene file (.toml), whose layers and guides it follows; {} is a bare mesh, which renders with curvature-min and no guides: use --mode curvature-min or curvature-max",
                input.display()
            )));
        }
        no_sets_on_mesh(input, sets)?;
        inspect::mesh_flow(input, curvature.unwrap_or(FlowMode::CurvatureMin))
    } else {
        inspect::scene_flow(&Scene::load(input, sets)?, curvature)
    }
}

/// `impasto bake`: the model prepared, its paint layers composited in its texture space, written
/// as a glTF with its textures into `dir`.
fn bake(job: &ModelJob, input: &Path, out: &Path, spec: &impasto::render::bake::BakeSpec) -> Result<(), Error> {
    let quiet = job.quiet;
    use impasto::render::bake::{self, Container};
    let glb = out.extension().is_some_and(|e| e.eq_ignore_ascii_case("glb"));
    // A `.glb` goes into its own folder, named as -o says; a folder takes the input's name.
    let (dir, name, container) = match glb {
        true => {
            let dir = out
                .parent()
                .filter(|p| !p.as_os_str().is_empty())
                .unwrap_or(Path::new("."));
            (dir, bake::bake_name(out), Container::Glb)
        }
        false => (out, bake::bake_name(input), Container::Gltf),
    };
    if glb && out.is_dir() {
        return Err(Error::Usage(format!(
            "-o {}: is a folder; a .glb output is a file (give a folder without .glb for NAME.gltf and its files)",
            out.display()
        )));
    }
    if dir.exists() && !dir.is_dir() {
        return Err(Error::Usage(format!(
            "-o {}: is not a folder; bake writes NAME.gltf, NAME.bin and three PNGs into a folder, or NAME.glb and its height map with -o NAME.glb",
            dir.display()
        )));
    }
    // Every file the bake writes is checked before the work: none may be a folder, read-only or
    // one of the bake's inputs (the mesh itself here; its textures once it is loaded).
    let names = bake::bake_file_names(&name, container);
    output::gltf::check_folder(dir, &names)?;
    impasto::input::note_read(input);
    output::alias::refuse_aliases(&bake::bake_outputs(dir, &names))?;
    let texels = spec.size as u64 * spec.size as u64;
    job.budget.check(&[], texels, &format!("--size {}", spec.size))?;
    let start = Instant::now();
    let spinner = progress_bar(quiet, None);
    spinner.enable_steady_tick(std::time::Duration::from_millis(120));
    let progress = |stage: &str| spinner.set_message(stage.to_string());
    let model = impasto::prepare_within(&job.scene, &job.budget, &progress)?;
    bake::check_uvs(&model.surface, input, "its painting")?;
    spinner.finish_and_clear();
    let overlaps = bake::uv_overlaps(&model.surface, spec.size);
    if !overlaps.is_empty() {
        let pairs: Vec<String> = overlaps
            .iter()
            .map(|(a, b, texels)| format!("`{a}` and `{b}` ({texels} texels)"))
            .collect();
        eprintln!(
            "warning: {}: the UVs of parts {} overlap at --size {}, so the baked maps there hold one part's paint over the other's",
            input.display(),
            pairs.join(", "),
            spec.size
        );
    }
    let bar = if quiet {
        indicatif::ProgressBar::hidden()
    } else {
        indicatif::ProgressBar::new(spec.size as u64).with_style(
            indicatif::ProgressStyle::with_template("{bar:30} {pos}/{len} texel rows, {eta} left")
                .expect("a valid template"),
        )
    };
    let prepared = start.elapsed();
    let maps = bake::bake(&model, spec, &|rows| bar.set_position(rows as u64));
    bar.finish_and_clear();
    let baked = start.elapsed() - prepared;
    let files = bake::bake_files(&model, &maps, &name, container);
    bake::write_bake(&model, &files, dir, spec.size)?;
    if !quiet {
        let painted = maps.stroke_id.iter().filter(|&&i| i != 0).count();
        let inside = maps.inside.iter().filter(|&&i| i).count();
        eprintln!(
            "{}: {}x{} textures, {:.1}% of the charts' {} texels under a stroke, {} triangles, {:.1}s (prepare {:.2}s, bake {:.2}s)",
            dir.join(&files[0].0).display(),
            spec.size,
            spec.size,
            100.0 * painted as f64 / inside.max(1) as f64,
            inside,
            model.surface.triangles.len(),
            start.elapsed().as_secs_f32(),
            prepared.as_secs_f32(),
            baked.as_secs_f32(),
        );
    }
    Ok(())
}

/// Bytes a texel `impasto flowmap` holds at its peak: its direction and the copy each padding
/// ring makes (12 each), the RGB map and its PNG (3 each).
const FLOWMAP_BYTES_PER_TEXEL: f64 = 30.0;

/// `impasto flowmap`: the flow field baked into the model's UV charts as a flow map PNG.
fn flowmap(
    input: &Path,
    out: &Path,
    size: &str,
    padding: u32,
    mode: Option<&str>,
    sets: &[String],
) -> Result<(), Error> {
    output::destination(out, &[output::Format::Png])?;
    let (width, height) = match numbers::<u32>(size, 'x', "--size")?[..] {
        [w, h] if (1..=16384).contains(&w) && (1..=16384).contains(&h) => (w, h),
        _ => {
            return Err(Error::Usage(format!(
                "--size {size}: expected WxH, each 1 to 16384 texels"
            )));
        }
    };
    if padding > 256 {
        return Err(Error::Usage(format!("--padding {padding}: expected 0 to 256 texels")));
    }
    let texels = width as f64 * height as f64;
    impasto::budget::check_memory(texels * FLOWMAP_BYTES_PER_TEXEL).map_err(|why| {
        Error::Budget(format!(
            "--size {size}: a {width}×{height} flow map {why}; use a smaller --size"
        ))
    })?;
    let (surface, field) = flow_field(input, mode, sets)?;
    impasto::render::bake::check_uvs(&surface, input, "its flow")?;
    output::alias::refuse_aliases(&[output::alias::Output::new("-o", out)])?;
    let baked = impasto::uvmaps::bake::bake_flow(&surface, &field, width, height, padding);
    output::write_atomic(out, &output::encode_rgb_png(&baked.rgb, width, height))
}

/// The one layer `impasto pattern`'s flags give, each value remembering its flag.
fn one_layer(
    color: Option<String>,
    flow: Option<String>,
    brush: Option<String>,
    mask: Option<String>,
    amount: Option<i64>,
    stroke_size: Option<f64>,
    stroke_size_variation: Option<f64>,
) -> Result<impasto::uvmaps::PatternInput, Error> {
    use impasto::uvmaps::{Given, LayerInput, MapValue, PatternInput};
    fn needed<T>(value: Option<T>, flag: &str) -> Result<Given<T>, Error> {
        value.map(|v| Given::new(v, flag)).ok_or_else(|| {
            Error::Usage(format!(
                "impasto pattern needs {flag} (or --layers FILE.toml); it takes --color, --flow, --brush, --amount and --stroke-size"
            ))
        })
    }
    let flow = needed(flow, "--flow")?;
    let vector = numbers::<f32>(&flow.value, ',', "--flow").ok().filter(|v| v.len() == 2);
    let flow = Given::new(
        vector.map_or_else(|| MapValue::Text(flow.value.clone()), MapValue::Numbers),
        "--flow",
    );
    Ok(PatternInput {
        base: PathBuf::new(),
        size: None,
        seed: 0,
        layers: vec![LayerInput {
            name: "the layer".into(),
            color: needed(color.map(MapValue::Text), "--color")?,
            flow,
            brush: needed(brush, "--brush")?,
            mask: mask.map(|m| Given::new(m, "--mask")),
            use_mask: true,
            amount: needed(amount, "--amount")?,
            stroke_size: needed(stroke_size, "--stroke-size")?,
            stroke_size_variation: stroke_size_variation.map(|v| Given::new(v, "--stroke-size-variation")),
        }],
        levels: None,
        output_range: None,
        normal_strength: None,
    })
}

/// Numbers separated by `separator` (`512x256`, `0.1,0.9,1.2`), or an error naming `flag`.
fn numbers<T: std::str::FromStr>(text: &str, separator: char, flag: &str) -> Result<Vec<T>, Error> {
    text.split(separator)
        .map(|t| t.trim().parse::<T>())
        .collect::<Result<Vec<T>, _>>()
        .map_err(|_| Error::Usage(format!("{flag} {text}: expected numbers separated by `{separator}`")))
}

/// `impasto pattern`: checks every input and output first, makes the pattern (and its relief
/// maps), then writes each file atomically, so bad input leaves nothing behind.
fn pattern(
    input: &impasto::uvmaps::PatternInput,
    out: &Path,
    displacement: Option<&Path>,
    normal: Option<&Path>,
) -> Result<(), Error> {
    use output::alias::Output;
    let outputs: Vec<Output> = [
        ("-o", Some(out)),
        ("--displacement", displacement),
        ("--normal", normal),
    ]
    .into_iter()
    .filter_map(|(flag, path)| path.map(|p| Output::new(flag, p)))
    .collect();
    for file in &outputs {
        output::destination(&file.path, &[output::Format::Png])?;
    }
    let (spec, relief) = impasto::uvmaps::layers::check(input)?;
    // The maps and brushes are read now: no output may replace one of them, or another output.
    output::alias::refuse_aliases(&outputs)?;
    let pattern = impasto::uvmaps::generate(&spec);
    let mut files = vec![(out, pattern.encode_png())];
    if displacement.is_some() || normal.is_some() {
        let height = impasto::uvmaps::displace::displacement(&pattern, &relief.levels);
        if let Some(path) = displacement {
            files.push((path, height.encode_png()));
        }
        if let Some(path) = normal {
            let rgb = height.normal_map(relief.normal_strength);
            files.push((path, output::encode_rgb_png(&rgb, height.width, height.height)));
        }
    }
    for (path, bytes) in files {
        output::write_atomic(path, &bytes)?;
    }
    Ok(())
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
    output::alias::refuse_aliases(&frame_outputs(target, job.outputs.separate_aovs()))?;
    let spec = FrameSpec {
        show: job.show,
        ..model.frame_spec()
    };
    impasto::check_frame(&model, &spec)?;
    bar.set_message("painting");
    let mut buffers = FrameBuffers::default();
    let frame = impasto::render_frame(&model, &spec, &mut buffers);
    bar.set_message("writing");
    impasto::render::write_frame(&model, &frame, target, &job.outputs, None)?;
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
    /// Every file the run may write, checked before the first is.
    outputs: Vec<output::alias::Output>,
}

/// Checks every file a sequence of `frames` may write (each frame, its AOVs and sidecar, and the
/// GIF) before the first is written: as [`render_destination`] checks one frame, and none the
/// same file as another or as an input read so far.
fn sequence_outputs(
    pattern: &impasto::output::FramePattern,
    frames: std::ops::RangeInclusive<u32>,
    files: &FrameOutputs,
    gif: Option<&Path>,
) -> Result<Vec<output::alias::Output>, Error> {
    let mut outputs = Vec::new();
    for number in frames {
        let target = render_destination(&pattern.path(number.into()), files)?;
        outputs.extend(frame_outputs(&target, files.separate_aovs()));
    }
    if let Some(g) = gif {
        output::destination(g, &[output::Format::Gif])?;
        outputs.push(output::alias::Output::new("--gif", g));
    }
    output::alias::refuse_aliases(&outputs)?;
    Ok(outputs)
}

fn turntable(job: &Job, run: &SequenceRun) -> Result<(), Error> {
    use impasto::render::{FrameOnDisk, SequenceOutput, Turntable, frame_on_disk, sequence_digest};
    let start = Instant::now();
    let spec = &job.scene.file.turntable;
    let frames = run.frames.clone();
    let bar = progress_bar(job.quiet, None);
    bar.enable_steady_tick(std::time::Duration::from_millis(120));
    let progress = |stage: &str| bar.set_message(stage.to_string());
    let resolved = impasto::render::resolve_within(&job.scene, &job.budget, &progress)?;
    output::alias::refuse_aliases(&run.outputs)?;
    let output = SequenceOutput {
        show: job.show,
        files: &job.outputs,
    };
    let hash = sequence_digest(&job.scene, resolved.inputs(), &output)?;
    // With --resume, what is on disk of each frame: only current frames are kept.
    let size = (job.scene.file.width, job.scene.file.height);
    let on_disk = |f: u32| match run.resume {
        true => frame_on_disk(&run.pattern.path(f.into()), f, job.outputs.separate_aovs(), &hash, size),
        false => FrameOnDisk::Missing,
    };
    let found: Vec<(u32, FrameOnDisk)> = frames.clone().map(|f| (f, on_disk(f))).collect();
    let count = |state: FrameOnDisk| found.iter().filter(|(_, s)| *s == state).count();
    let (kept, stale) = (count(FrameOnDisk::Current), count(FrameOnDisk::Stale));
    let todo: Vec<u32> = found
        .iter()
        .filter(|(_, s)| *s != FrameOnDisk::Current)
        .map(|(f, _)| *f)
        .collect();
    let mut rendered = 0;
    let mut timings = String::new();
    if todo.is_empty() {
        bar.finish_and_clear();
    } else {
        let model = resolved.build(&progress);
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
            impasto::render::write_frame(&model, &frame, &target, &job.outputs, Some(&info))?;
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
        let resumed = match run.resume {
            true => format!(" ({kept} kept, {stale} re-rendered over stale frames)"),
            false => String::new(),
        };
        eprintln!(
            "{}: frames {}..{} of {}, {rendered} rendered{resumed}, {:.1}s{timings}",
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
