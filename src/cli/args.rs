//! The command line's grammar: every command, flag and choice, with the value parsers that refuse
//! a bad value in words before any work.

use std::ops::RangeInclusive;
use std::path::PathBuf;
use std::str::FromStr;
use std::sync::LazyLock;

use clap::builder::PossibleValue;
use clap::{Args, Parser, Subcommand, ValueEnum};
use impasto::output::BitDepth;
use impasto::render::bake::{DEFAULT_PADDING, MAX_PADDING, SIZES};
use impasto::render::inspect::{FLOWMAP_SIDES, FieldChoice};
use impasto::scene::{FPS, IMAGE_SIDES};
use impasto::vocab::{Aov, AovFile, Axis, BakeColor, FlowMode, Palette, Preset, Show, UpAxis};

/// A number of type `T` within `range`, refused in words: `expected 1 to 10000 frames`.
fn within<T>(
    range: RangeInclusive<T>,
    unit: &'static str,
) -> impl Fn(&str) -> Result<T, String> + Clone + Send + Sync + 'static
where
    T: FromStr + PartialOrd + std::fmt::Display + Copy + Send + Sync + 'static,
{
    move |text| {
        let expected = || format!("expected {} to {} {unit}", range.start(), range.end());
        let value: T = text.trim().parse().map_err(|_| expected())?;
        if range.contains(&value) {
            Ok(value)
        } else {
            Err(expected())
        }
    }
}

/// A whole number 0 or more (a seed, a count without a bound).
fn whole<T: FromStr>(text: &str) -> Result<T, String> {
    text.trim()
        .parse()
        .map_err(|_| "expected a whole number, 0 or more".to_string())
}

/// A number with a fraction or without (`0.02`, `1e-3`); its range is the consumer's to check.
fn number<T: FromStr>(text: &str) -> Result<T, String> {
    text.trim().parse().map_err(|_| "expected a number".to_string())
}

/// `WxH` in texels, each side within `FLOWMAP_SIDES`.
fn map_size(text: &str) -> Result<(u32, u32), String> {
    let expected = || {
        format!(
            "expected WxH, each {} to {} texels",
            FLOWMAP_SIDES.start(),
            FLOWMAP_SIDES.end()
        )
    };
    let (w, h) = text.split_once('x').ok_or_else(expected)?;
    let side = |s: &str| s.trim().parse::<u32>().ok().filter(|v| FLOWMAP_SIDES.contains(v));
    side(w).zip(side(h)).ok_or_else(expected)
}

/// `X0,Y0,X1,Y1` in an image's pixels.
fn face_box(text: &str) -> Result<[u32; 4], String> {
    let numbers: Option<Vec<u32>> = text.split(',').map(|s| s.trim().parse().ok()).collect();
    numbers
        .and_then(|n| n.try_into().ok())
        .ok_or_else(|| "expected four whole numbers X0,Y0,X1,Y1".to_string())
}

/// Most `--threads` accepts beyond the machine's cores: more only adds switching, and a pool of
/// 100,000 threads took 23-60 s to fail.
const MAX_THREADS: usize = 256;

/// `--threads`: 0 (all cores) up to `MAX_THREADS`, or the core count if larger.
fn threads(text: &str) -> Result<usize, String> {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    within(0..=MAX_THREADS.max(cores), "threads (0: all cores)")(text)
}

/// The words `--aov` takes: an AOV's, or `all`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AovWord {
    /// Every AOV.
    All,
    /// One AOV.
    One(Aov),
}

impl ValueEnum for AovWord {
    fn value_variants<'a>() -> &'a [Self] {
        static WORDS: LazyLock<Vec<AovWord>> = LazyLock::new(|| {
            Aov::ALL
                .iter()
                .map(|&a| AovWord::One(a))
                .chain([AovWord::All])
                .collect()
        });
        &WORDS
    }

    fn to_possible_value(&self) -> Option<PossibleValue> {
        Some(PossibleValue::new(match self {
            AovWord::All => "all",
            AovWord::One(a) => a.word(),
        }))
    }
}

/// The AOVs `--aov` asks for, in the order they are listed (`all`: every one).
pub fn wanted_aovs(words: &[AovWord]) -> Vec<Aov> {
    Aov::ALL
        .iter()
        .copied()
        .filter(|a| words.iter().any(|w| *w == AovWord::All || *w == AovWord::One(*a)))
        .collect()
}

/// The words `--mode` takes: `scene` (each layer's own field) or a principal direction.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ModeWord(pub FieldChoice);

impl ValueEnum for ModeWord {
    fn value_variants<'a>() -> &'a [Self] {
        static WORDS: LazyLock<Vec<ModeWord>> = LazyLock::new(|| {
            FlowMode::ALL
                .iter()
                .map(|&m| ModeWord(FieldChoice::Principal(m)))
                .chain([ModeWord(FieldChoice::Layers)])
                .collect()
        });
        &WORDS
    }

    fn to_possible_value(&self) -> Option<PossibleValue> {
        Some(PossibleValue::new(match self.0 {
            FieldChoice::Layers => "scene",
            FieldChoice::Principal(m) => m.word(),
        }))
    }
}

/// Bits per channel of a PNG.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Depth {
    /// 8 bits.
    #[value(name = "8")]
    Eight,
    /// 16 bits.
    #[value(name = "16")]
    Sixteen,
}

impl From<Depth> for BitDepth {
    fn from(d: Depth) -> BitDepth {
        match d {
            Depth::Eight => BitDepth::Eight,
            Depth::Sixteen => BitDepth::Sixteen,
        }
    }
}

#[derive(Parser)]
#[command(
    name = "impasto",
    version,
    arg_required_else_help = true,
    about = "Paints 3D heads with thick, directional brushstrokes, in the manner of Van Gogh's self-portraits",
    after_help = "Examples:\n  impasto render scenes/portrait.toml -o portrait.png\n  impasto render head.glb -o head.png --width 800 --height 1000\n  impasto render scenes/portrait.toml -o p.png --set layer.skin-base.size=0.009 --set lighting.preset=short\n  impasto turntable head.glb --frames 36 --gif head.gif -o frames/head.####.png\n  impasto flow bust.obj --mode curvature-max -o bust-flow.ply\n  impasto pattern --layers scenes/plane-3-layers.toml -o plane.png --displacement plane.height.png\n  impasto flowmap spot.obj -o spot-flow.png\n  impasto bake head.glb -o baked/ --size 2048\n  impasto measure scenes/portrait.toml --width 800 --height 1000\n  impasto brushes -o brushes/"
)]
pub struct Cli {
    /// No progress display and no summary line.
    #[arg(short, long, global = true)]
    pub quiet: bool,
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Subcommand)]
pub enum Command {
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
        /// Frames in the revolution (default: the scene's [turntable] frames, 72).
        #[arg(long, allow_negative_numbers = true, value_parser = within(1..=impasto::scene::MAX_FRAMES, "frames"))]
        frames: Option<u32>,
        /// The frames to render, A..B (inclusive) or A, numbered from 1 (default: all).
        #[arg(long, value_name = "A..B", allow_negative_numbers = true)]
        range: Option<String>,
        /// World axis to turn about (default: the scene's [turntable] axis, else the model's up axis).
        #[arg(long)]
        axis: Option<Axis>,
        /// Orbit the camera round the still model and its still lights.
        #[arg(long)]
        camera: bool,
        /// Keep the frames on disk that are current (their sidecar's digest, size and checksums match); render the rest.
        #[arg(long)]
        resume: bool,
        /// Also write the frames of the run as an animated GIF preview.
        #[arg(long, value_name = "PATH")]
        gif: Option<PathBuf>,
        /// Frames per second of the GIF and the printed ffmpeg line (default: the scene's [turntable] fps, 24).
        #[arg(long, allow_negative_numbers = true, value_parser = within(FPS, "frames a second"))]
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
        #[arg(long, conflicts_with = "spacing", allow_negative_numbers = true, value_parser = whole::<u32>)]
        amount: Option<u32>,
        /// Distance between particles, world units.
        #[arg(long, allow_negative_numbers = true, value_parser = number::<f32>)]
        spacing: Option<f32>,
        /// Random seed: the same seed gives the same particles.
        #[arg(long, allow_negative_numbers = true, value_parser = whole::<u64>)]
        seed: Option<u64>,
        /// Override a scene key: KEY=VALUE (repeatable).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        sets: Vec<String>,
        /// Print each layer's count, relative radius, mean nearest-neighbour distance and density variation.
        #[arg(long)]
        stats: bool,
        /// Refuse to seed more particles than this, in all layers together.
        #[arg(long, value_name = "N", allow_negative_numbers = true, default_value_t = impasto::budget::DEFAULT_MAX_PARTICLES, value_parser = whole::<u64>)]
        max_particles: u64,
        #[command(flatten)]
        work: WorkArgs,
    },
    /// Compute the tangent flow field of a mesh or scene and write it as a PLY mesh (x y z tx ty tz confidence per vertex).
    #[command(
        after_help = "A bare mesh is in its own units, without guides. A scene is the whole model in world units, steered by the\nscene's guides; with --mode scene (its default) each vertex takes the field of the layer that paints its part,\nexactly as a render does. The PLY keeps the vertices and triangles, so a viewer shows the field on the surface.\n\nExamples:\n  impasto flow bust.obj --mode curvature-max -o bust-flow.ply\n  impasto flow scenes/portrait.toml -o portrait-flow.ply\n  impasto flow scenes/portrait.toml --set layer.hair-beard.flow=curvature-min -o beard-min.ply"
    )]
    Flow {
        /// Scene file or mesh (.obj, .gltf, .glb).
        input: PathBuf,
        /// Output PLY.
        #[arg(short, long)]
        output: PathBuf,
        #[command(flatten)]
        field: FieldArgs,
    },
    /// Measure how coherent a rendered sequence is: each pair of consecutive frames compared through the known motion.
    #[command(
        after_help = "Every frame needs the AOVs depth, stroke-id and base and its sidecar (render with --aov depth,stroke-id,base).\nPer pair: the share of surface pixels seen in both frames, the motion-compensated luma difference of the painting\nand of the base render, their ratio, the share of pixels that keep their stroke, the share of strokes (20 px or more)\nthat stay visible; then medians, means and the worst pair. docs/measuring.md says how to read them.\n\nExamples:\n  impasto coherence frames/head.####.png\n  impasto coherence a.png b.png --json"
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
        after_help = "On an image (PNG or JPEG), give the face as --box and --face-width, or as a --mask the image's size (white: the\nface). A scene or mesh is rendered first (--width, --height, --set ... as for render) and measured on its face: the\npixels of its skin layers' strokes, closed by 3 px, or for a bare mesh the silhouette rows between its 15th and 60th\npercentile. Every figure is read with the face scaled to 400 px wide and the mask eroded by 8 px. docs/measuring.md\nsays what the figures are.\n\nExamples:\n  impasto measure painting.jpg --box 300,450,800,950 --face-width 330\n  impasto measure render.png --mask face.png\n  impasto measure scenes/portrait.toml --width 800 --height 1000 --json"
    )]
    Measure {
        /// An image (.png, .jpg), a scene file (.toml) or a mesh (.obj, .gltf, .glb).
        input: PathBuf,
        /// An image's face: a box X0,Y0,X1,Y1 in its own pixels (X1, Y1 exclusive).
        #[arg(long = "box", value_name = "X0,Y0,X1,Y1", conflicts_with = "mask", requires = "face_width", value_parser = face_box)]
        region: Option<[u32; 4]>,
        /// An image's face: a greyscale mask of the image's size, white on the face.
        #[arg(long, value_name = "MASK.png")]
        mask: Option<PathBuf>,
        /// The face's width in the image, pixels (default with --mask: the mask's 5th-95th percentile span of columns).
        #[arg(long, value_name = "PX", allow_negative_numbers = true, value_parser = number::<f32>)]
        face_width: Option<f32>,
        /// Render width in pixels (a scene or mesh; default: the scene's).
        #[arg(long, allow_negative_numbers = true, value_parser = within(IMAGE_SIDES, "pixels"))]
        width: Option<u32>,
        /// Render height in pixels (a scene or mesh; default: the scene's).
        #[arg(long, allow_negative_numbers = true, value_parser = within(IMAGE_SIDES, "pixels"))]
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
        /// Map size in texels, each side 1 to 16384.
        #[arg(long, value_name = "WxH", default_value = "1024x1024", value_parser = map_size)]
        size: (u32, u32),
        /// Texels of padding round each UV chart.
        #[arg(long, default_value_t = impasto::uvmaps::bake::DEFAULT_PADDING, allow_negative_numbers = true, value_parser = within(0..=MAX_PADDING, "texels"))]
        padding: u32,
        #[command(flatten)]
        field: FieldArgs,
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
        /// Side of the square textures, 16 to 8192 texels.
        #[arg(long, default_value_t = 2048, allow_negative_numbers = true, value_parser = within(SIZES, "texels a side"))]
        size: u32,
        /// Texels each UV chart is grown by past its border, 0 to 256.
        #[arg(long, default_value_t = DEFAULT_PADDING, allow_negative_numbers = true, value_parser = within(0..=MAX_PADDING, "texels"))]
        padding: u32,
        /// The strokes' colour: albedo (the paint under full light, for a viewer that lights the model) or reference (lit as the render lights it).
        #[arg(long, default_value = "albedo")]
        color: BakeColor,
        #[command(flatten)]
        model: ModelArgs,
    },
    /// Make a brushstroke pattern map in UV space (RGBA PNG) from a colour map, a flow map and a brush, or from a TOML file of layers.
    #[command(
        after_help = "Sizes are fractions of the pattern's width; the output size defaults to the first layer's colour map's. A flow map's red is x (right)\nand green y (up), each 0.5 + 0.5 v. --color takes an image or #rrggbb, --flow an image or X,Y. Paths in a layers file are relative to it.\n\nExamples:\n  impasto pattern --color c.png --flow f.png --brush long-2 --amount 4000 --stroke-size 0.05 --stroke-size-variation 0.03 -o p.png\n  impasto pattern --layers scenes/plane-3-layers.toml -o p.png --displacement p.height.png --normal p.normal.png"
    )]
    Pattern {
        #[command(flatten)]
        pattern: PatternArgs,
        /// Output pattern map: RGBA PNG.
        #[arg(short, long)]
        output: PathBuf,
        /// Also write the displacement map (the pattern desaturated, then levelled) as a 16-bit PNG.
        #[arg(long, value_name = "PATH.png")]
        displacement: Option<PathBuf>,
        /// Also write the tangent-space normal map of the displacement (OpenGL convention, +y up).
        #[arg(long, value_name = "PATH.png")]
        normal: Option<PathBuf>,
        #[command(flatten)]
        work: WorkArgs,
    },
    /// Print a lighting preset as the TOML of its lights and environment, to paste into a scene and edit.
    #[command(
        after_help = "Example:\n  impasto lights back >> my-scene.toml   (then delete the scene's own [lighting] table)"
    )]
    Lights {
        /// The preset.
        preset: Preset,
    },
    /// Write the built-in brush catalogue (9 brushes: an opacity and a height PNG profile each) into a folder.
    Brushes {
        /// The folder (made if missing).
        #[arg(short, long, alias = "out", default_value = "brushes")]
        output: PathBuf,
    },
}

/// `impasto pattern`'s layer: a layers file, or the one layer its flags give.
#[derive(Args)]
pub struct PatternArgs {
    /// A TOML file of layers, composited in order (instead of the one layer the flags below give).
    #[arg(long, value_name = "FILE.toml", conflicts_with_all = ["color", "flow", "brush", "mask", "amount", "stroke_size", "stroke_size_variation"])]
    pub layers: Option<PathBuf>,
    /// Colour map: an image, or one colour #rrggbb.
    #[arg(long, value_name = "IMAGE|#rrggbb")]
    pub color: Option<String>,
    /// Flow map: an image (red = x, green = y up, each 0.5 + 0.5 v), or one vector X,Y.
    #[arg(long, value_name = "IMAGE|X,Y", allow_negative_numbers = true)]
    pub flow: Option<String>,
    /// Brush: a catalogue name (general, long-2, ...) or a greyscale image (white opaque).
    #[arg(long)]
    pub brush: Option<String>,
    /// Mask: a greyscale image; black gets no paint.
    #[arg(long, value_name = "IMAGE")]
    pub mask: Option<String>,
    /// Number of strokes.
    #[arg(long, allow_negative_numbers = true, value_parser = number::<i64>)]
    pub amount: Option<i64>,
    /// Stroke length, a fraction of the pattern's width.
    #[arg(long, allow_negative_numbers = true, value_parser = number::<f64>)]
    pub stroke_size: Option<f64>,
    /// The other end of the stroke lengths: each is a random blend of the two (default: no variation).
    #[arg(long, allow_negative_numbers = true, value_parser = number::<f64>)]
    pub stroke_size_variation: Option<f64>,
    /// Random seed (default: the layers file's, else 0).
    #[arg(long, allow_negative_numbers = true, value_parser = whole::<u64>)]
    pub seed: Option<u64>,
    /// Output size in pixels (default: the first image map's).
    #[arg(long, value_name = "WxH")]
    pub size: Option<String>,
    /// Levels of the displacement: input black, input white (0..1) and gamma.
    #[arg(long, value_name = "BLACK,WHITE,GAMMA")]
    pub levels: Option<String>,
    /// Output range of the displacement's levels (default 0,1).
    #[arg(long, value_name = "LOW,HIGH")]
    pub output_range: Option<String>,
    /// Slope of the normal map for a height step of 1 across one pixel (default 4).
    #[arg(long, allow_negative_numbers = true, value_parser = number::<f32>)]
    pub normal_strength: Option<f32>,
}

/// Which flow field `flow` and `flowmap` compute, and how.
#[derive(Args)]
pub struct FieldArgs {
    /// The principal direction to follow, along the form (min) or around it (max), or each
    /// layer's own (scene; only for a scene file). Default: scene for a scene, curvature-min for a mesh.
    #[arg(long)]
    pub mode: Option<ModeWord>,
    /// Override a key of the scene file: KEY=VALUE (repeatable), e.g. layer.hair-beard.flow=curvature-min.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub sets: Vec<String>,
    #[command(flatten)]
    pub work: WorkArgs,
}

/// What a frame looks like and how it is written: shared by `render` and `turntable`.
#[derive(Args)]
pub struct FrameArgs {
    /// Image width in pixels, 16 to 16384 (default: the scene's, 1024).
    #[arg(long, allow_negative_numbers = true, value_parser = within(IMAGE_SIDES, "pixels"))]
    pub width: Option<u32>,
    /// Image height in pixels, 16 to 16384 (default: the scene's, 1280).
    #[arg(long, allow_negative_numbers = true, value_parser = within(IMAGE_SIDES, "pixels"))]
    pub height: Option<u32>,
    /// Bits per channel of a PNG output (an .exr holds 32-bit floats).
    #[arg(long, default_value = "8")]
    pub depth: Depth,
    /// Extra outputs beside OUT.png, comma-separated: depth, height, normal, albedo, stroke-id
    /// (float/uint OpenEXR: OUT.<name>.exr), base (the smooth lit surface: OUT.base.png), or all.
    #[arg(long, value_delimiter = ',')]
    pub aov: Vec<AovWord>,
    /// Where the AOVs go: separate (each its own file beside the image) or single (parts of the
    /// image's own multi-part OpenEXR, beside its `beauty` part; needs -o NAME.exr).
    #[arg(long, default_value = "separate")]
    pub aov_file: AovFile,
    /// Write the OpenEXR image scene-linear: the light of the impasto pass before the grade
    /// (exposure, white balance, contrast, saturation, filmic curve); needs -o NAME.exr.
    #[arg(long)]
    pub linear: bool,
    /// What to draw: the painting, or the flow field as streaks over the smooth surface.
    #[arg(long, default_value = "paint")]
    pub show: Show,
    #[command(flatten)]
    pub model: ModelArgs,
}

/// How the model is made and prepared: shared by `render`, `turntable`, `measure` and `bake`.
#[derive(Args)]
pub struct ModelArgs {
    /// Random seed: the same seed gives the same result.
    #[arg(long, allow_negative_numbers = true, value_parser = whole::<u64>)]
    pub seed: Option<u64>,
    /// Override a scene key: KEY=VALUE (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub sets: Vec<String>,
    /// Up axis of a bare mesh (default: detected).
    #[arg(long)]
    pub up: Option<UpAxis>,
    /// Palette after the self-portraits (the scene's `palette` key): 1889 pale and cool, 1887
    /// warm yellow-orange; it grades every stroke's colour and picks a bare mesh's flesh (unless
    /// `--set flesh=1887|1889|off` does).
    #[arg(long)]
    pub palette: Option<Palette>,
    /// Refuse scenes that would seed more particles than this, in all layers together.
    #[arg(long, value_name = "N", allow_negative_numbers = true, default_value_t = impasto::budget::DEFAULT_MAX_PARTICLES, value_parser = whole::<u64>)]
    pub max_particles: u64,
    #[command(flatten)]
    pub work: WorkArgs,
}

/// How the work runs: shared by every command that renders or computes.
#[derive(Args)]
pub struct WorkArgs {
    /// Worker threads, up to 256 or the core count (default or 0: all cores). The output does not depend on it.
    #[arg(long, allow_negative_numbers = true, value_parser = threads)]
    pub threads: Option<usize>,
}
