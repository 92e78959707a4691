//! Procedural oil-paint brush profiles (bristle streaks, ragged ends) and fast sampling of them.

use image::{DynamicImage, GrayImage, ImageEncoder, Luma};

use crate::noise::{hash2, lerp, smoothstep, unit, value_noise1, value_noise2};
use crate::paint::lanes::{LANES, Lanes};
use std::path::{Path, PathBuf};

// Why procedural bristles: a smooth ellipse reads as airbrush, not as Van Gogh. Each
// profile is built the way a real stroke is made: a row of bristles, each with its own load
// of paint, landing together (blunt, heavy end), dragging along (streaks of slightly
// different opacity) and lifting off one by one (tapered end broken into bristle tips,
// dry-brush gaps where a bristle ran out early). Noise is an integer hash of (kind,
// variant, index): no RNG, no global state, the same call always yields the same bytes.

/// The three families of marks the renderer paints with.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum BrushKind {
    /// All-purpose stroke: blunt landing, moderate taper.
    General,
    /// Hair and beard strokes: long, a bit narrower, tapering into separate bristle tips.
    Long,
    /// Skin dabs: stubby, blunt at both ends.
    Short,
}

impl BrushKind {
    /// Lower-case name used in file names and catalogue entries.
    pub fn name(self) -> &'static str {
        match self {
            BrushKind::General => "general",
            BrushKind::Long => "long",
            BrushKind::Short => "short",
        }
    }

    /// Profile size in pixels (width, height).
    fn size(self) -> (u32, u32) {
        match self {
            BrushKind::General => (64, 160),
            BrushKind::Long => (64, 288),
            BrushKind::Short => (64, 112),
        }
    }

    fn seed(self) -> u32 {
        match self {
            BrushKind::General => 0x6e11_ea1d,
            BrushKind::Long => 0x10c9_5eed,
            BrushKind::Short => 0x5407_dab5,
        }
    }
}

// ---------------------------------------------------------------------------------------
// Stroke model.
// ---------------------------------------------------------------------------------------

/// Shape parameters of one profile; the variants of a kind differ in these.
#[derive(Clone, Copy)]
struct Params {
    /// Half-width of the body as a fraction of the usable half-width.
    half_width: f32,
    /// Length (in t) over which the landing end rounds off.
    land_len: f32,
    /// Relative width right at the landing end (1 = square, 0 = pointed).
    land_blunt: f32,
    /// t at which the lifting taper begins.
    taper_start: f32,
    /// Relative width at the lifting end.
    tip_width: f32,
    /// Exponent of the taper curve (>1: stays wide longer, then drops).
    taper_pow: f32,
    /// Number of bristles across the brush.
    bristles: u32,
    /// Fraction of bristles that run dry before the end.
    dry: f32,
    /// Earliest t at which a dry bristle may run out.
    dry_from: f32,
    /// Spread of bristle end positions at the lifting end (in t).
    ragged: f32,
    /// Side-edge irregularity (relative half-width wobble).
    edge: f32,
    /// Opacity contrast between bristle streaks.
    streak: f32,
    /// Bristle thickness at the lifting end relative to the body (splaying tips).
    tip_thin: f32,
    /// Sideways bend of the stroke centre line, in pixels.
    bend: f32,
    /// Amount of fine dry-brush speckle (canvas tooth showing through).
    speckle: f32,
    /// How much earlier (in t) the outermost bristles lift off than the central ones.
    outer_lift: f32,
    /// Length (in t) of a single bristle's pointed tip, as a (min, max) range.
    tip_len: (f32, f32),
}

fn params(kind: BrushKind, variant: u32) -> Params {
    let general = Params {
        half_width: 0.94,
        land_len: 0.08,
        land_blunt: 0.72,
        taper_start: 0.55,
        tip_width: 0.45,
        taper_pow: 1.4,
        bristles: 26,
        dry: 0.22,
        dry_from: 0.45,
        ragged: 0.12,
        edge: 0.06,
        streak: 0.24,
        tip_thin: 0.55,
        bend: 1.5,
        speckle: 0.25,
        outer_lift: 0.12,
        tip_len: (0.04, 0.1),
    };
    let long = Params {
        half_width: 0.9,
        land_len: 0.05,
        land_blunt: 0.7,
        taper_start: 0.5,
        tip_width: 0.38,
        taper_pow: 1.5,
        bristles: 22,
        dry: 0.32,
        dry_from: 0.35,
        ragged: 0.2,
        edge: 0.07,
        streak: 0.26,
        tip_thin: 0.45,
        bend: 3.0,
        speckle: 0.2,
        outer_lift: 0.22,
        tip_len: (0.03, 0.08),
    };
    let short = Params {
        half_width: 0.96,
        land_len: 0.16,
        land_blunt: 0.75,
        taper_start: 0.72,
        tip_width: 0.72,
        taper_pow: 2.0,
        bristles: 28,
        dry: 0.12,
        dry_from: 0.6,
        ragged: 0.07,
        edge: 0.05,
        streak: 0.2,
        tip_thin: 0.75,
        bend: 0.8,
        speckle: 0.3,
        outer_lift: 0.03,
        tip_len: (0.015, 0.04),
    };
    let base = match kind {
        BrushKind::General => general,
        BrushKind::Long => long,
        BrushKind::Short => short,
    };
    // Variants cycle through three hand-tuned characters: as-is, broad/loaded, narrow/dry.
    match variant.wrapping_sub(1) % 3 {
        0 => base,
        1 => Params {
            half_width: (base.half_width * 1.08).min(1.0),
            bristles: base.bristles + 8,
            tip_width: (base.tip_width * 1.35).min(0.9),
            taper_start: base.taper_start + 0.1,
            ragged: base.ragged * 0.7,
            dry: base.dry * 0.6,
            streak: base.streak * 0.8,
            land_len: base.land_len * 1.3,
            bend: -base.bend,
            ..base
        },
        _ => Params {
            // Long strokes are already slim: their dry variant narrows through taper only.
            half_width: if kind == BrushKind::Long {
                base.half_width
            } else {
                base.half_width * 0.92
            },
            bristles: base.bristles - 8,
            tip_width: base.tip_width * 0.8,
            taper_start: base.taper_start - 0.05,
            taper_pow: base.taper_pow * 0.85,
            ragged: base.ragged * 1.5,
            dry: (base.dry * 1.5).min(0.42),
            edge: base.edge * 1.4,
            streak: base.streak * 1.1,
            speckle: base.speckle * 1.3,
            bend: base.bend * if kind == BrushKind::Long { 1.0 } else { 1.3 },
            ..base
        },
    }
}

/// One bristle: a lane across the brush that deposits paint between `t0` and `t1`.
struct Bristle {
    /// Rest position across the brush in [-1, 1].
    s: f32,
    /// Half-thickness in the same normalised units.
    sigma: f32,
    /// Where it starts (landing) and runs out (lifting), in t.
    t0: f32,
    t1: f32,
    /// Length of its tapering tip, in t.
    tip: f32,
    /// Base opacity of its streak.
    tone: f32,
    /// Sideways wander amplitude and noise seed.
    wander: f32,
    seed: u32,
    /// Height of its ridge of paint relative to the fullest bristle.
    crest: f32,
}

struct Stroke {
    p: Params,
    w: f32,
    h: f32,
    margin: f32,
    seed: u32,
    /// Body half-width in pixels at full width.
    hw: f32,
    bristles: Vec<Bristle>,
}

impl Stroke {
    fn new(kind: BrushKind, variant: u32) -> Stroke {
        let p = params(kind, variant);
        let (w, h) = kind.size();
        let seed = hash2(kind.seed(), variant);
        let margin = 3.0;
        let n = p.bristles.max(3);
        let spacing = 2.0 / n as f32;
        // Bristle lanes overlap so that the loaded body is continuous; the outer fringe
        // (up to about 0.6 spacing beyond the outermost lane), edge wobble and the bend must all
        // stay inside the black margin.
        let usable = w as f32 * 0.5 - margin - p.bend.abs();
        let hw = usable * p.half_width / (1.0 + 0.6 * spacing) / (1.0 + p.edge);
        let mut bristles = Vec::with_capacity(n as usize);
        for i in 0..n {
            let r = |k: u32| unit(seed, i * 16 + k);
            let s = -1.0 + (i as f32 + 0.5) * spacing + (r(0) - 0.5) * spacing * 0.5;
            let outer = s.abs();
            let dry = r(1) < p.dry || (outer > 0.8 && r(2) < 0.35);
            let t1 = if dry {
                lerp(p.dry_from, 0.93, r(3))
            } else {
                // The brush rolls off its edges first: outer bristles lift earlier.
                1.0 - p.ragged * r(3).powf(1.6) - p.outer_lift * outer.powf(2.5)
            };
            // Bristles touch down almost together: the landing end is blunt.
            let t0 = 0.008 * r(4);
            bristles.push(Bristle {
                s,
                sigma: spacing * lerp(0.95, 1.45, r(6)),
                t0,
                t1,
                tip: lerp(p.tip_len.0, p.tip_len.1, r(7)),
                tone: 1.0 - p.streak * r(8).powi(3),
                wander: spacing * lerp(0.15, 0.5, r(9)) * (1.0 + 1.5 * smoothstep(0.7, 1.0, outer)),
                seed: hash2(seed, 1000 + i),
                crest: lerp(0.75, 1.0, r(10)),
            });
        }
        Stroke {
            p,
            w: w as f32,
            h: h as f32,
            margin,
            seed,
            hw,
            bristles,
        }
    }

    /// Stroke parameter for an image y coordinate: 0 at the landing end, 1 at the lift.
    fn t_of(&self, y: f32) -> f32 {
        let bottom = self.h - self.margin;
        let top = self.margin;
        (bottom - y) / (bottom - top)
    }

    /// Relative width envelope along the stroke (landing rounding times lifting taper).
    fn envelope(&self, t: f32) -> f32 {
        let p = &self.p;
        let land = if t < p.land_len {
            let q = ((p.land_len - t) / p.land_len).clamp(0.0, 1.0);
            lerp(p.land_blunt, 1.0, (1.0 - q * q).max(0.0).sqrt())
        } else {
            1.0
        };
        let taper = if t > p.taper_start {
            let q = ((t - p.taper_start) / (1.0 - p.taper_start)).clamp(0.0, 1.0);
            1.0 - (1.0 - p.tip_width) * q.powf(p.taper_pow)
        } else {
            1.0
        };
        land * taper
    }

    /// Opacity and height (0..1 of [`HEIGHT_RANGE`]) at an image point (pixel units, y down).
    fn eval(&self, x: f32, y: f32) -> (f32, f32) {
        let p = &self.p;
        let t = self.t_of(y);
        if !(-0.02..=1.02).contains(&t) {
            return (0.0, 0.0);
        }
        let tc = t.clamp(0.0, 1.0);
        let centre = self.w * 0.5 + p.bend * (4.0 * (tc - 0.5) * (tc - 0.5) - 0.33);
        let env = self.envelope(tc);
        // The two sides wobble independently.
        let side_seed = if x < centre { 11 } else { 23 };
        let wob = 1.0 + p.edge * (2.0 * value_noise1(self.seed ^ side_seed, tc * 7.0) - 1.0);
        let half = (self.hw * env * wob).max(0.5);
        let s = (x - centre) / half;
        if s.abs() > 1.6 {
            return (0.0, 0.0);
        }
        // Bristles splay and thin out toward the lift.
        let lift = smoothstep(p.taper_start.min(0.7), 1.0, tc);
        let thin = lerp(1.0, p.tip_thin, lift);
        let min_sig = 1.1 / half;
        let mut density = 0.0;
        let mut tone_sum = 0.0;
        // The crest of the bristle lane the point is on: a bristle's ridge of paint is narrower
        // than the streak it leaves, so grooves open between neighbours.
        let mut ridge: f32 = 0.0;
        for b in &self.bristles {
            if t < b.t0 - 0.01 || t > b.t1 {
                continue;
            }
            // Cheap cull before the noise lookups: too far sideways to touch this sample.
            if (s - b.s).abs() - b.wander >= (b.sigma * thin).max(min_sig) {
                continue;
            }
            let wander = b.wander * (2.0 * value_noise1(b.seed, tc * 3.5) - 1.0);
            let d = s - (b.s + wander);
            // Tip: the bristle narrows to a point over its last `tip` of length.
            let tipf = ((b.t1 - t) / b.tip).clamp(0.0, 1.0).sqrt();
            // Landing: a short, steep onset (loaded, blunt).
            let land = smoothstep(b.t0 - 0.01, b.t0 + 0.012, t);
            // A bristle keeps a visible thickness (about 2 px) until its own tip, even
            // where the stroke has narrowed, so the lifting end breaks into strands.
            let sig = (b.sigma * thin).max(min_sig) * tipf;
            if sig <= 1e-4 || d.abs() >= sig {
                continue;
            }
            let q = d / sig;
            let k = (1.0 - q * q) * (1.0 - q * q) * land;
            density += k;
            let qh = (q / 0.65).min(1.0);
            ridge = ridge.max((1.0 - qh * qh) * (1.0 - qh * qh) * land * b.crest);
            // Paint clumps along each bristle make the streaks flicker a little.
            let clump = 1.0 - 0.2 * p.streak * value_noise1(b.seed ^ 0x55, tc * 9.0);
            tone_sum += k * b.tone * clump;
        }
        // Landing: the paint pushed out as the brush touches down fills the gaps between
        // bristles; its lower outline is a gently irregular curve, not a row of teeth.
        let rim =
            0.03 * value_noise1(self.seed ^ 0x1a1d, s * 2.2 + 7.0) + 0.012 * value_noise1(self.seed ^ 0x2b2e, s * 9.0);
        let landed = smoothstep(rim - 0.006, rim + 0.006, t);
        // How far the loaded landing reaches varies across the brush.
        let lt = tc - 0.07 * value_noise1(self.seed ^ 0xb10b, s * 3.0 + 3.0);
        let blob = (1.0 - smoothstep(0.02, p.land_len + 0.08, lt)) * (1.0 - smoothstep(0.85, 1.05, s.abs()));
        if density + blob <= 0.0 {
            return (0.0, 0.0);
        }
        // Blob paint is full-toned; mix it with the bristles' streak tone.
        let tone = (tone_sum + blob) / (density + blob);
        let density = (density + blob) * landed;
        // Fine bristle lines within the streaks, following the stroke's taper.
        // A ridged noise gives thin dark grooves rather than soft bands.
        // Noise across the stroke only (with a slow sideways drift), so the grooves are
        // continuous lines along the stroke and never close into loops.
        let drift = 2.0 * value_noise1(self.seed ^ 0xd71f, tc * 2.5);
        let fine = value_noise1(self.seed ^ 0xf1e, s * self.hw * 0.45 + drift + 50.0);
        let fade = value_noise2(self.seed ^ 0xfade, s * self.hw * 0.2, tc * 3.0);
        let groove = (1.0 - (2.0 * fine - 1.0).abs()).powi(3) * (0.4 + 0.6 * fade);
        let tone = tone * (1.0 - 0.65 * p.streak * groove);
        // Freshly landed paint is solid; streak contrast develops as the brush drags.
        let tone = lerp(1.0, tone, smoothstep(0.0, 0.12, lt));
        // Levels: well-loaded bristles read as solid paint; only the darker streaks show.
        let tone = (tone * 1.07).min(1.0);
        let cover = smoothstep(0.12, 0.85, density);
        // Paint load thins toward the lift.
        let load = 1.0 - 0.15 * lift * lift;
        // Dry-brush speckle: canvas tooth shows through where the paint is thin.
        let dryness = p.speckle * (0.45 + 0.5 * lift * lift) + 0.35 * (1.0 - density.min(1.0));
        let tooth = 0.7 * value_noise2(self.seed ^ 0x7007, x * 0.7, y * 0.07)
            + 0.3 * value_noise2(self.seed ^ 0x7008, x * 1.4, y * 0.2);
        let speck = smoothstep(dryness - 0.08, dryness + 0.08, tooth);
        let opacity = cover * tone * load * speck;
        // Height: the bristle ridges, filled in where the landing pushed paint out, scored by the
        // fine grooves, piled up at the landing end and thinner where the bristles lift off; zero
        // where there is no paint, as the derived height of an opacity-only brush is.
        let filled = lerp(ridge, 1.0, blob.min(1.0));
        let relief = lerp(0.4, 1.2, filled) * (1.0 - 0.4 * groove) * (1.0 - 0.45 * lift) * landing_ridge(lt);
        (opacity, (opacity.sqrt() * relief / HEIGHT_RANGE).min(1.0))
    }

    fn render(&self) -> BrushImages {
        const SS: u32 = 4;
        let (w, h) = (self.w as u32, self.h as u32);
        let (mut opacity, mut height) = (GrayImage::new(w, h), GrayImage::new(w, h));
        let inv = 1.0 / (SS * SS) as f32;
        let level = |v: f32| Luma([((v * inv).clamp(0.0, 1.0) * 255.0 + 0.5) as u8]);
        for py in 0..h {
            for px in 0..w {
                // Keep the outermost pixels black whatever the noise did.
                if px < 2 || py < 2 || px + 2 >= w || py + 2 >= h {
                    continue;
                }
                let (mut o, mut z) = (0.0, 0.0);
                for sy in 0..SS {
                    for sx in 0..SS {
                        let x = px as f32 + (sx as f32 + 0.5) / SS as f32;
                        let y = py as f32 + (sy as f32 + 0.5) / SS as f32;
                        let (so, sz) = self.eval(x, y);
                        (o, z) = (o + so, z + sz);
                    }
                }
                // No paint, no height (the root of a trace of paint would round up to some).
                let o = level(o);
                opacity.put_pixel(px, py, o);
                height.put_pixel(px, py, if o[0] == 0 { o } else { level(z) });
            }
        }
        BrushImages { opacity, height }
    }
}

/// Paint units of a white height pixel. A brush keeps its height profile in 0..1 of this; a loaded
/// body stands about 1 unit (grey 128), the ridge where the paint piles at the landing end up to 2.
pub const HEIGHT_RANGE: f32 = 2.0;

/// The pile of paint near the landing end (t ≈ 0.08) on a body of 1, `t` along the stroke
/// (0 = landing): it shapes both the generated height profiles and the derived ones.
fn landing_ridge(t: f32) -> f32 {
    1.0 + 0.6 * (-((t - 0.08) * 12.0).powi(2)).exp()
}

/// The two profiles of a generated brush, same size, 8-bit greyscale, laid out alike (the stroke
/// runs from the bottom row, where the brush lands, to the top row, where it lifts).
#[derive(Clone, Debug, PartialEq)]
pub struct BrushImages {
    /// White = opaque paint, black = none.
    pub opacity: GrayImage,
    /// Paint height, white = [`HEIGHT_RANGE`] paint units, black = none.
    pub height: GrayImage,
}

/// Generate the opacity and height profiles of one brush. Deterministic in `(kind, variant)`.
///
/// The stroke runs along the y axis from the bottom row (where the brush lands) to the top row
/// (where it lifts); its width runs across x. A black margin (the outer 2 px exactly 0) lets
/// bilinear sampling fade to nothing at the border. The height has ridges along the bristles with
/// grooves between them, a thick ridge of piled paint near the landing end, and thins at the lift.
///
/// Variants 1, 2 and 3 are the catalogued ones (as-is, broad and loaded, narrow and dry);
/// any other number cycles through those characters with fresh noise.
pub fn generate(kind: BrushKind, variant: u32) -> BrushImages {
    Stroke::new(kind, variant).render()
}

/// All nine catalogued brushes: `general-1..3`, `long-1..3`, `short-1..3`, in that order.
pub fn catalogue() -> Vec<(String, BrushImages)> {
    let mut out = Vec::with_capacity(9);
    for kind in [BrushKind::General, BrushKind::Long, BrushKind::Short] {
        for v in 1..=3 {
            out.push((format!("{}-{v}", kind.name()), generate(kind, v)));
        }
    }
    out
}

/// The committed catalogue, embedded: (kind, variant, opacity PNG, height PNG).
const EMBEDDED: [(BrushKind, u32, &[u8], &[u8]); 9] = {
    macro_rules! brush {
        ($kind:expr, $variant:literal, $name:literal) => {
            (
                $kind,
                $variant,
                include_bytes!(concat!("../../brushes/", $name, ".png")),
                include_bytes!(concat!("../../brushes/", $name, ".height.png")),
            )
        };
    }
    [
        brush!(BrushKind::General, 1, "general-1"),
        brush!(BrushKind::General, 2, "general-2"),
        brush!(BrushKind::General, 3, "general-3"),
        brush!(BrushKind::Long, 1, "long-1"),
        brush!(BrushKind::Long, 2, "long-2"),
        brush!(BrushKind::Long, 3, "long-3"),
        brush!(BrushKind::Short, 1, "short-1"),
        brush!(BrushKind::Short, 2, "short-2"),
        brush!(BrushKind::Short, 3, "short-3"),
    ]
};

/// The profiles of a catalogue brush decoded from the embedded PNGs (`None` for a variant the
/// catalogue does not hold).
fn embedded(kind: BrushKind, variant: u32) -> Option<BrushImages> {
    let &(_, _, opacity, height) = EMBEDDED.iter().find(|e| e.0 == kind && e.1 == variant)?;
    let decode = |png: &[u8]| {
        image::load_from_memory_with_format(png, image::ImageFormat::Png)
            .ok()
            .map(|img| img.into_luma8())
    };
    Some(BrushImages {
        opacity: decode(opacity)?,
        height: decode(height)?,
    })
}

/// Where the height profile of the brush image `path` lives: `NAME.height.EXT` beside `NAME.EXT`.
pub fn height_path(path: &Path) -> PathBuf {
    let ext = path
        .extension()
        .map(|e| e.to_string_lossy().into_owned())
        .unwrap_or_default();
    path.with_extension(format!("height.{ext}"))
}

/// Write every catalogue brush into `dir` (created if needed): `<name>.png` and, beside it,
/// `<name>.height.png`.
///
/// Each file goes through [`crate::output::write_atomic`], so a reader never sees a half-written
/// brush. Returns the final paths in catalogue order, each opacity profile before its height.
pub fn write_catalogue(dir: &Path) -> crate::Result<Vec<PathBuf>> {
    std::fs::create_dir_all(dir).map_err(|e| crate::Error::io(dir, e))?;
    let mut paths = Vec::with_capacity(18);
    for (name, images) in catalogue() {
        let path = dir.join(format!("{name}.png"));
        let height = height_path(&path);
        crate::output::write_atomic(&path, &encode_png(&images.opacity))?;
        crate::output::write_atomic(&height, &encode_png(&images.height))?;
        paths.extend([path, height]);
    }
    Ok(paths)
}

/// An 8-bit greyscale PNG in memory.
fn encode_png(img: &GrayImage) -> Vec<u8> {
    let mut bytes = Vec::new();
    let result = image::codecs::png::PngEncoder::new(&mut bytes).write_image(
        img.as_raw(),
        img.width(),
        img.height(),
        image::ExtendedColorType::L8,
    );
    // Encoding into memory cannot fail for a well-formed buffer; the sizes are the image's own.
    debug_assert!(result.is_ok(), "{result:?}");
    bytes
}

/// A brush ready for sampling: its opacity (0..1) and height (0..1 of [`HEIGHT_RANGE`] paint
/// units) profiles, each row-major, row 0 = top of image, `width × height` values.
#[derive(Clone, Debug, PartialEq)]
pub struct Brush {
    /// The brush's name (a catalogue name like `long-2`, or the file stem).
    pub name: String,
    /// Width in pixels (across the stroke).
    pub width: u32,
    /// Height in pixels (along the stroke).
    pub height: u32,
    /// Opacity per pixel, 0..1.
    pub opacity: Vec<f32>,
    /// Height of the paint the brush lays down where it is opaque; a dry stroke lays less.
    pub relief: Vec<f32>,
}

impl Brush {
    /// The brush [`generate`] makes for `kind` and `variant`, named `<kind>-<variant>`, with its
    /// height profile.
    ///
    /// The nine catalogue brushes (variants 1 to 3) are decoded from the PNGs committed in
    /// `brushes/`, embedded in the binary: 0.2 ms for all nine against 0.7 s to generate them.
    /// `tests/brushes.rs` holds those files equal to the generator's output, byte for byte, so the
    /// two cannot drift apart; other variants are generated.
    pub fn generated(kind: BrushKind, variant: u32) -> Brush {
        let images = embedded(kind, variant).unwrap_or_else(|| generate(kind, variant));
        let plane = |img: &GrayImage| img.as_raw().iter().map(|&p| p as f32 / 255.0).collect();
        Brush {
            name: format!("{}-{variant}", kind.name()),
            width: images.opacity.width(),
            height: images.opacity.height(),
            opacity: plane(&images.opacity),
            relief: plane(&images.height),
        }
    }

    /// The catalogue brushes `name` stands for: a kind (`general`, `long`, `short`: its three
    /// variants) or one profile (`long-2`); `None` for any other name (a file path).
    pub fn catalogue_named(name: &str) -> Option<Vec<Brush>> {
        let kinds = [BrushKind::General, BrushKind::Long, BrushKind::Short];
        if let Some(kind) = kinds.iter().find(|k| k.name() == name) {
            return Some((1..=3).map(|v| Brush::generated(*kind, v)).collect());
        }
        let (kind, variant) = name.split_once('-')?;
        let kind = kinds.into_iter().find(|k| k.name() == kind)?;
        let variant = ["1", "2", "3"].iter().position(|v| *v == variant)? as u32 + 1;
        Some(vec![Brush::generated(kind, variant)])
    }

    /// A brush of an opacity profile alone: its height derived, so that any image paints.
    ///
    /// The paint stands as the square root of its opacity (thin where translucent), piled up by
    /// the landing ridge near the landing end: the height every brush had before brushes carried one.
    pub fn from_opacity(name: &str, width: u32, height: u32, opacity: Vec<f32>) -> Brush {
        let rows = height.max(1) as f32;
        let relief = opacity
            .iter()
            .enumerate()
            .map(|(i, &o)| {
                let v = 1.0 - ((i / width.max(1) as usize) as f32 + 0.5) / rows;
                (o.max(0.0).sqrt() * landing_ridge(v) / HEIGHT_RANGE).min(1.0)
            })
            .collect();
        Brush {
            name: name.to_string(),
            width,
            height,
            opacity,
            relief,
        }
    }

    /// Load a user-supplied brush PNG (any colour type or bit depth), with its height profile
    /// from [`height_path`] when that file exists, else derived ([`Brush::from_opacity`]).
    ///
    /// Colour is reduced to luma. If the image has a meaningful alpha channel (not all
    /// opaque) it is multiplied in; if moreover the visible pixels are all one shade (a
    /// plain silhouette, e.g. black paint on transparency), alpha alone is the opacity,
    /// since the shade carries no shape. A height file is read as luma (any bit depth; alpha
    /// ignored) and must have the brush's size. The brush is named after the file stem.
    pub fn from_png_file(path: &Path) -> Result<Brush, String> {
        let img = crate::input::image(path, MAX_BRUSH_SIDE, BRUSH_BYTES_PER_PIXEL)
            .map_err(|e| format!("cannot load brush {}: {e}", path.display()))?;
        let name = path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        let mut brush = Self::from_dynamic(&name, &img);
        if brush.width == 0 || brush.height == 0 || brush.opacity.iter().all(|&o| o < 0.5 / 255.0) {
            return Err(format!("cannot load brush {}: brush image is empty", path.display()));
        }
        let height_file = height_path(path);
        if height_file.exists() {
            let fail = |what: String| format!("cannot load height profile {}: {what}", height_file.display());
            let img = crate::input::image(&height_file, MAX_BRUSH_SIDE, BRUSH_BYTES_PER_PIXEL).map_err(fail)?;
            if (img.width(), img.height()) != (brush.width, brush.height) {
                return Err(fail(format!(
                    "it is {}×{} pixels, its brush {} is {}×{}",
                    img.width(),
                    img.height(),
                    path.display(),
                    brush.width,
                    brush.height
                )));
            }
            brush.relief = img.to_luma32f().into_raw().iter().map(|h| h.clamp(0.0, 1.0)).collect();
        } else {
            crate::input::note_absent(&height_file);
        }
        Ok(brush)
    }

    fn from_dynamic(name: &str, img: &DynamicImage) -> Brush {
        let la = img.to_luma_alpha32f();
        let (width, height) = la.dimensions();
        let px = la.as_raw();
        let has_alpha = img.color().has_alpha() && px.chunks_exact(2).any(|p| p[1] < 0.999);
        let opacity = if has_alpha {
            // Range of luma over the pixels that are actually visible.
            let (lo, hi) = px
                .chunks_exact(2)
                .filter(|p| p[1] > 0.05)
                .fold((f32::MAX, f32::MIN), |(lo, hi), p| (lo.min(p[0]), hi.max(p[0])));
            let silhouette = hi - lo < 0.02;
            px.chunks_exact(2)
                .map(|p| {
                    let a = p[1].clamp(0.0, 1.0);
                    if silhouette { a } else { p[0].clamp(0.0, 1.0) * a }
                })
                .collect()
        } else {
            px.chunks_exact(2).map(|p| p[0].clamp(0.0, 1.0)).collect()
        };
        Brush::from_opacity(name, width, height, opacity)
    }

    /// Bilinear opacity at `u` across the width and `v` along the stroke, both in [0, 1].
    ///
    /// `v = 0` is the landing end (bottom row), `v = 1` the lifting end (top row). Pixel
    /// centres sit at `u = (x + 0.5) / width`, `v = 1 - (y + 0.5) / height`; between the
    /// outermost centres and the [0, 1] bounds the edge pixel is held. Outside [0, 1] (or
    /// NaN) the result is 0. Hot path: no allocation, one slice check, no panics even for
    /// an inconsistent hand-built `Brush`.
    #[inline]
    pub fn sample(&self, u: f32, v: f32) -> f32 {
        self.bilinear(&self.opacity, u, v)
    }

    /// Bilinear height (0..1 of [`HEIGHT_RANGE`]) at `u`, `v`, as [`Brush::sample`] samples opacity.
    #[inline]
    pub fn sample_relief(&self, u: f32, v: f32) -> f32 {
        self.bilinear(&self.relief, u, v)
    }

    #[inline]
    fn bilinear(&self, plane: &[f32], u: f32, v: f32) -> f32 {
        if !(0.0..=1.0).contains(&u) || !(0.0..=1.0).contains(&v) {
            return 0.0;
        }
        let w = self.width as usize;
        let h = self.height as usize;
        if w < 2 || h < 2 {
            return self.sample_degenerate(plane, u, v);
        }
        // Continuous pixel coordinates. Below the first pixel centre they clamp to 0; `x0`
        // stops at w - 2 so that `x0 + 1` is always a column, and the fraction is capped at
        // 1, which holds the last pixel between its centre and the edge.
        let x = (u * w as f32 - 0.5).max(0.0);
        let y = ((1.0 - v) * h as f32 - 0.5).max(0.0);
        let x0 = (x as usize).min(w - 2);
        let y0 = (y as usize).min(h - 2);
        let fx = (x - x0 as f32).min(1.0);
        let fy = (y - y0 as f32).min(1.0);
        // One range check covers all four taps (two rows of two, `w` apart).
        let i = y0 * w + x0;
        let Some(q) = plane.get(i..i + w + 2) else {
            return 0.0;
        };
        let top = q[0] + (q[1] - q[0]) * fx;
        let bot = q[w] + (q[w + 1] - q[w]) * fx;
        top + (bot - top) * fy
    }

    /// Nearest-pixel fallback for 1-pixel-wide or -high brushes (cold path).
    #[cold]
    fn sample_degenerate(&self, plane: &[f32], u: f32, v: f32) -> f32 {
        let (w, h) = (self.width as usize, self.height as usize);
        if w == 0 || h == 0 {
            return 0.0;
        }
        let x = ((u * w as f32) as usize).min(w - 1);
        let y = (((1.0 - v) * h as f32) as usize).min(h - 1);
        plane.get(y * w + x).copied().unwrap_or(0.0)
    }
}

/// Sides of a brush profile, in pixels: the catalogue's are 64 × 160, and a stroke is rarely
/// drawn more than a few hundred pixels long.
const MAX_BRUSH_SIDE: u32 = 4096;

/// Bytes a pixel a brush keeps beyond its decoded image: its opacity and height as f32, and luma.
const BRUSH_BYTES_PER_PIXEL: u64 = 16;

/// A brush laid out for sampling many pixels at once: texel `i` packs the four bilinear taps of
/// the square whose top-left is `i` (`i`, `i + 1`, `i + w`, `i + w + 1`) as 8-bit values in one
/// `u32`, opacity in `taps[i][0]` and height in `taps[i][1]`, so a sample of both is one 8-byte
/// load instead of eight, and the whole 64 × 160 profile is 80 KiB instead of 320 KiB (eight f32
/// taps). 8 bits lose nothing for the generated profiles, which are 8-bit images. Always at least
/// 2 × 2 (a 1-pixel-wide or -high brush is repeated to 2).
pub(crate) struct PackedBrush {
    width: u32,
    height: u32,
    taps: Vec<[u32; 2]>,
}

impl PackedBrush {
    pub(crate) fn new(b: &Brush) -> PackedBrush {
        let (bw, bh) = (b.width as usize, b.height as usize);
        let (w, h) = (bw.max(2), bh.max(2));
        // A plane's value at (x, y) of the repeated brush in 0..=255; an inconsistent brush reads 0
        // where it has no pixel.
        let at = |plane: &[f32], x: usize, y: usize| {
            let (x, y) = (x.min(w - 1) % bw.max(1), y.min(h - 1) % bh.max(1));
            let o = plane.get(y * bw + x).copied().unwrap_or(0.0);
            (o.clamp(0.0, 1.0) * 255.0).round() as u32
        };
        let quad = |plane: &[f32], x: usize, y: usize| {
            at(plane, x, y) | at(plane, x + 1, y) << 8 | at(plane, x, y + 1) << 16 | at(plane, x + 1, y + 1) << 24
        };
        let taps = (0..w * h)
            .map(|i| {
                let (x, y) = (i % w, i / w);
                [quad(&b.opacity, x, y), quad(&b.relief, x, y)]
            })
            .collect();
        PackedBrush {
            width: w as u32,
            height: h as u32,
            taps,
        }
    }

    /// Bilinear opacity and height at `LANES` points (`u` across, `v` along), mapped as in
    /// [`Brush::sample`] but with `u` and `v` clamped into [0, 1]: callers mask the points outside
    /// themselves.
    #[inline(always)]
    pub(crate) fn sample_lanes<V: Lanes>(&self, u: V, v: V) -> (V, V) {
        let (w, h) = (self.width as f32, self.height as f32);
        let (zero, one) = (V::splat(0.0), V::splat(1.0));
        let x = (u.max(zero).min(one) * V::splat(w) - V::splat(0.5)).max(zero);
        let y = ((one - v.max(zero).min(one)) * V::splat(h) - V::splat(0.5)).max(zero);
        let x0 = x.floor().min(V::splat(w - 2.0));
        let y0 = y.floor().min(V::splat(h - 2.0));
        let (fx, fy) = ((x - x0).min(one), (y - y0).min(one));
        let at = (y0 * V::splat(w) + x0).to_i32();
        let q: [[u32; 2]; LANES] = std::array::from_fn(|l| self.taps.get(at[l] as usize).copied().unwrap_or([0, 0]));
        (
            bilinear(V::bytes(&q.map(|t| t[0])), fx, fy),
            bilinear(V::bytes(&q.map(|t| t[1])), fx, fy),
        )
    }
}

/// A brush at successive halvings of its resolution, so a stroke a few pixels wide samples a
/// profile about as fine as its pixels: point samples of the full 64-texel width on a 5-pixel
/// stroke alias the bristles into noise that changes with every sub-pixel move of a turntable.
pub(crate) struct BrushLevels {
    /// Level k is the brush box-filtered 2^k times in each direction; at least 2 × 2 texels.
    levels: Vec<PackedBrush>,
}

impl BrushLevels {
    /// The brush and its halvings down to 4 texels across.
    pub(crate) fn new(b: &Brush) -> BrushLevels {
        BrushLevels {
            levels: b.levels().iter().map(PackedBrush::new).collect(),
        }
    }

    /// The level for a stroke `width` × `length` pixels ([`level_for`]).
    #[inline(always)]
    pub(crate) fn for_stroke(&self, width: f32, length: f32) -> &PackedBrush {
        let base = &self.levels[0];
        &self.levels[level_for(base.width, base.height, self.levels.len(), width, length)]
    }
}

/// Which of `count` halvings of a `base_width` × `base_height` brush a stroke `width` × `length`
/// pixels (or texels) takes: the finest whose texels are at least as large as the pixels along
/// the axis that is minified less, so the bristles stay as sharp as the pixels can show along
/// that axis and blur only along the other.
#[inline(always)]
pub(crate) fn level_for(base_width: u32, base_height: u32, count: usize, width: f32, length: f32) -> usize {
    let texels_per_pixel = (base_width as f32 / width.max(1e-3)).min(base_height as f32 / length.max(1e-3));
    let k = texels_per_pixel.max(1.0).log2().floor() as usize;
    k.min(count - 1)
}

/// How a stroke of dryness `dry` (0 loaded, 1 dry) lays paint: the brush opacity under
/// `floor` lays none, the rest is stretched by `gain` back to 0..1, so a dry brush catches only
/// on its bristles.
pub(crate) fn dry_response(dry: f32) -> (f32, f32) {
    let floor = 0.85 * dry;
    (floor, 1.0 / (1.0 - floor))
}

impl Brush {
    /// The brush and its halvings down to 4 texels across, finest first.
    pub(crate) fn levels(&self) -> Vec<Brush> {
        let mut levels = vec![self.clone()];
        while let Some(last) = levels.last().filter(|l| l.width >= 8 && l.height >= 8) {
            let half = last.halved();
            levels.push(half);
        }
        levels
    }

    /// The brush at half its resolution (sizes rounded up), each texel the mean of a 2 × 2
    /// block (an odd last row or column averaged with itself).
    pub(crate) fn halved(&self) -> Brush {
        let (w, h) = (self.width as usize, self.height as usize);
        let (hw, hh) = (w.div_ceil(2), h.div_ceil(2));
        let half = |plane: &[f32]| -> Vec<f32> {
            (0..hw * hh)
                .map(|i| {
                    let (x, y) = (2 * (i % hw), 2 * (i / hw));
                    let at = |x: usize, y: usize| plane[y.min(h - 1) * w + x.min(w - 1)];
                    0.25 * (at(x, y) + at(x + 1, y) + at(x, y + 1) + at(x + 1, y + 1))
                })
                .collect()
        };
        Brush {
            name: self.name.clone(),
            width: hw as u32,
            height: hh as u32,
            opacity: half(&self.opacity),
            relief: half(&self.relief),
        }
    }
}

/// Four 8-bit taps mixed by the fractions `fx`, `fy`, as 0..1. A function, not a closure: the
/// AVX2 build of the compositor compiles only functions for AVX2, and a closure that is not
/// inlined calls each lane operation (the paint stage took 0.32 s for 0.16 s so).
#[inline(always)]
fn bilinear<V: Lanes>([t00, t01, t10, t11]: [V; 4], fx: V, fy: V) -> V {
    let top = t00 + (t01 - t00) * fx;
    let bot = t10 + (t11 - t10) * fx;
    (top + (bot - top) * fy) * V::splat(1.0 / 255.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    const KINDS: [BrushKind; 3] = [BrushKind::General, BrushKind::Long, BrushKind::Short];

    fn px(img: &GrayImage, x: u32, y: u32) -> f32 {
        img.get_pixel(x, y)[0] as f32 / 255.0
    }

    /// Image row for a stroke position v (0 = landing = bottom row).
    fn row_at(img: &GrayImage, v: f32) -> u32 {
        (((1.0 - v) * img.height() as f32) as u32).min(img.height() - 1)
    }

    /// Number of pixels > 0.5 in a row.
    fn opaque_width(img: &GrayImage, y: u32) -> u32 {
        (0..img.width()).filter(|&x| px(img, x, y) > 0.5).count() as u32
    }

    /// The pixels of the middle rows (35% to 60% down) inside the opaque span of their row
    /// (opacity > 0.5), 4 px away from its edges.
    fn body_interior(img: &GrayImage) -> Vec<(u32, u32)> {
        let h = img.height();
        let mut out = Vec::new();
        for y in (h * 35 / 100)..(h * 60 / 100) {
            let inside: Vec<u32> = (0..img.width()).filter(|&x| px(img, x, y) > 0.5).collect();
            if let (Some(&l), Some(&r)) = (inside.first(), inside.last()) {
                out.extend(((l + 4)..r.saturating_sub(4)).map(|x| (x, y)));
            }
        }
        out
    }

    /// Streak measure over the middle rows: mean |difference| between horizontal
    /// neighbours (across the stroke) and between vertical neighbours (along it), taken
    /// inside the opaque span of each row, 4 px away from its edges. Streaks running along
    /// the stroke make the first clearly larger than zero and than the second; a smooth
    /// shape has both near zero in its interior.
    fn streak_measure(img: &GrayImage) -> (f32, f32) {
        let (mut across, mut along, mut n) = (0.0, 0.0, 0u32);
        for (x, y) in body_interior(img) {
            across += (px(img, x + 1, y) - px(img, x, y)).abs();
            along += (px(img, x, y + 1) - px(img, x, y)).abs();
            n += 1;
        }
        assert!(n > 100, "too few interior pixels measured: {n}");
        (across / n as f32, along / n as f32)
    }

    #[test]
    fn catalogue_names_sizes_and_order() {
        let cat = catalogue();
        let names: Vec<&str> = cat.iter().map(|(n, _)| n.as_str()).collect();
        assert_eq!(
            names,
            [
                "general-1",
                "general-2",
                "general-3",
                "long-1",
                "long-2",
                "long-3",
                "short-1",
                "short-2",
                "short-3"
            ]
        );
        for (name, BrushImages { opacity: img, .. }) in &cat {
            let want = if name.starts_with("general") {
                (64, 160)
            } else if name.starts_with("long") {
                (64, 288)
            } else {
                (64, 112)
            };
            assert_eq!(img.dimensions(), want, "{name}");
        }
        for (name, images) in &cat {
            assert_eq!(images.height.dimensions(), images.opacity.dimensions(), "{name}");
        }
        assert_eq!(BrushKind::General.name(), "general");
        assert_eq!(BrushKind::Long.name(), "long");
        assert_eq!(BrushKind::Short.name(), "short");
    }

    #[test]
    fn embedded_catalogue_is_the_generators_output() {
        for kind in KINDS {
            for v in 1..=3 {
                assert!(embedded(kind, v) == Some(generate(kind, v)), "{}-{v}", kind.name());
            }
        }
        assert_eq!(embedded(BrushKind::Long, 4), None);
        assert_eq!(Brush::generated(BrushKind::Long, 4).name, "long-4");
    }

    #[test]
    fn generation_is_deterministic() {
        let a = catalogue();
        let b = catalogue();
        for ((na, ia), (nb, ib)) in a.iter().zip(&b) {
            assert_eq!(na, nb);
            assert!(ia == ib, "{na} differs between calls");
        }
        assert_eq!(generate(BrushKind::Long, 7), generate(BrushKind::Long, 7));
    }

    #[test]
    fn profiles_have_meaningful_coverage_and_opaque_body() {
        for (name, BrushImages { opacity: img, .. }) in catalogue() {
            let n = (img.width() * img.height()) as f32;
            let cov = img.pixels().filter(|p| p[0] > 127).count() as f32 / n;
            assert!((0.35..=0.85).contains(&cov), "{name}: coverage {cov}");
            // Body centre: central 9 columns, from v = 0.15 to v = 0.5 along the stroke.
            // Mostly opaque paint (median), with room for a dry-brush gap (mean).
            let (w, h) = img.dimensions();
            let mut vals: Vec<f32> = ((h / 2)..(h * 85 / 100))
                .flat_map(|y| ((w / 2 - 4)..=(w / 2 + 4)).map(move |x| (x, y)))
                .map(|(x, y)| px(&img, x, y))
                .collect();
            vals.sort_by(f32::total_cmp);
            let median = vals[vals.len() / 2];
            let mean = vals.iter().sum::<f32>() / vals.len() as f32;
            assert!(median > 0.85, "{name}: body centre median opacity {median}");
            assert!(mean > 0.78, "{name}: body centre mean opacity {mean}");
        }
    }

    #[test]
    fn profiles_are_black_at_the_border() {
        for (name, BrushImages { opacity: img, .. }) in catalogue() {
            let (w, h) = img.dimensions();
            for y in 0..h {
                for x in 0..w {
                    if x < 2 || y < 2 || x + 2 >= w || y + 2 >= h {
                        assert_eq!(img.get_pixel(x, y)[0], 0, "{name} at ({x},{y})");
                    }
                }
            }
        }
    }

    #[test]
    fn profiles_have_bristle_streaks() {
        for (name, BrushImages { opacity: img, .. }) in catalogue() {
            let (across, along) = streak_measure(&img);
            assert!(across > 0.025, "{name}: across-stroke variation {across} too small");
            assert!(
                across > 1.8 * along,
                "{name}: streaks not directional (across {across}, along {along})"
            );
        }
        // The criterion rejects a smooth, anti-aliased ellipse.
        let smooth = GrayImage::from_fn(64, 160, |x, y| {
            let dx = (x as f32 + 0.5 - 32.0) / 26.0;
            let dy = (y as f32 + 0.5 - 80.0) / 74.0;
            let r = (dx * dx + dy * dy).sqrt();
            Luma([(((1.0 - r) * 20.0).clamp(0.0, 1.0) * 255.0) as u8])
        });
        let (across, _) = streak_measure(&smooth);
        assert!(across < 0.01, "smooth control measured {across}");
    }

    #[test]
    fn landing_end_is_blunter_than_lifting_end() {
        for (name, BrushImages { opacity: img, .. }) in catalogue() {
            let land = opaque_width(&img, row_at(&img, 0.1));
            let lift = opaque_width(&img, row_at(&img, 0.95));
            if name.starts_with("short") {
                // Dabs are blunt at both ends: the lift keeps a good part of the width.
                let lift = opaque_width(&img, row_at(&img, 0.85));
                assert!(lift * 2 >= land, "{name}: land {land}, lift {lift}");
            } else {
                assert!(land > lift + 8, "{name}: land {land}, lift {lift}");
            }
        }
    }

    #[test]
    fn variants_differ_visibly() {
        for kind in KINDS {
            let v: Vec<GrayImage> = (1..=3).map(|i| generate(kind, i).opacity).collect();
            for (a, b) in [(0, 1), (0, 2), (1, 2)] {
                let diff: f32 = v[a]
                    .as_raw()
                    .iter()
                    .zip(v[b].as_raw())
                    .map(|(&p, &q)| (p as f32 - q as f32).abs() / 255.0)
                    .sum::<f32>()
                    / v[a].as_raw().len() as f32;
                assert!(diff > 0.08, "{} {a} vs {b}: mean abs diff {diff}", kind.name());
            }
        }
    }

    fn test_brush() -> Brush {
        // 3 x 2: top row 0.0 0.5 1.0, bottom row 0.2 0.4 0.6.
        Brush {
            name: "t".into(),
            width: 3,
            height: 2,
            opacity: vec![0.0, 0.5, 1.0, 0.2, 0.4, 0.6],
            relief: vec![0.6, 0.4, 0.2, 1.0, 0.5, 0.0],
        }
    }

    fn close(a: f32, b: f32) -> bool {
        (a - b).abs() < 1e-5
    }

    #[test]
    fn sample_hits_pixel_centres() {
        let b = test_brush();
        for y in 0..2 {
            for x in 0..3 {
                let u = (x as f32 + 0.5) / 3.0;
                let v = 1.0 - (y as f32 + 0.5) / 2.0;
                let want = b.opacity[y * 3 + x];
                assert!(close(b.sample(u, v), want), "({x},{y})");
                assert!(close(b.sample_relief(u, v), b.relief[y * 3 + x]), "({x},{y})");
            }
        }
        // Same on a real profile.
        let images = generate(BrushKind::General, 1);
        let br = Brush::generated(BrushKind::General, 1);
        assert_eq!(br.name, "general-1");
        for &(x, y) in &[(32u32, 80u32), (20, 150), (40, 10), (31, 100)] {
            let u = (x as f32 + 0.5) / br.width as f32;
            let v = 1.0 - (y as f32 + 0.5) / br.height as f32;
            assert!(close(br.sample(u, v), px(&images.opacity, x, y)));
            assert!(close(br.sample_relief(u, v), px(&images.height, x, y)));
        }
    }

    #[test]
    fn sample_interpolates_and_orients() {
        let b = test_brush();
        // Halfway between the two top-row centres 0 and 1 (u = 1/3), top row centre v = 0.75.
        assert!(close(b.sample(1.0 / 3.0, 0.75), 0.25));
        // Halfway between rows at the middle column: (0.5 + 0.4) / 2.
        assert!(close(b.sample(0.5, 0.5), 0.45));
        // Bilinear in both: centre of the 4 left pixels.
        assert!(close(b.sample(1.0 / 3.0, 0.5), (0.0 + 0.5 + 0.2 + 0.4) / 4.0));
        // v = 0 is the landing end = bottom row, v = 1 the top row.
        assert!(close(b.sample(0.5, 0.0), 0.4));
        assert!(close(b.sample(0.5, 1.0), 0.5));
        assert!(close(b.sample(0.0, 0.0), 0.2));
        assert!(close(b.sample(1.0, 1.0), 1.0));
    }

    #[test]
    fn sample_is_zero_outside() {
        let b = test_brush();
        for (u, v) in [
            (-0.01, 0.5),
            (1.01, 0.5),
            (0.5, -0.01),
            (0.5, 1.01),
            (f32::NAN, 0.5),
            (0.5, f32::INFINITY),
        ] {
            assert_eq!(b.sample(u, v), 0.0, "({u},{v})");
            assert_eq!(b.sample_relief(u, v), 0.0, "({u},{v})");
        }
        // An inconsistent hand-built brush or a degenerate one never panics.
        let bad = Brush {
            name: "bad".into(),
            width: 4,
            height: 4,
            opacity: vec![1.0; 3],
            relief: vec![],
        };
        assert_eq!(bad.sample(0.9, 0.1), 0.0);
        assert_eq!(bad.sample_relief(0.9, 0.1), 0.0);
        let one = Brush::from_opacity("one", 1, 1, vec![0.49]);
        assert!(close(one.sample(0.3, 0.6), 0.49));
        assert!(close(
            one.sample_relief(0.3, 0.6),
            0.7 * landing_ridge(0.5) / HEIGHT_RANGE
        ));
    }

    /// A fresh scratch directory per test.
    fn scratch(tag: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("impasto-brush-{}-{tag}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn from_png_file_reports_bad_files() {
        let d = scratch("bad");
        let missing = d.join("nope.png");
        let e = Brush::from_png_file(&missing).unwrap_err();
        assert!(e.contains(&missing.display().to_string()), "{e}");
        let text = d.join("notes.png");
        std::fs::write(&text, "this is not a png at all").unwrap();
        let e = Brush::from_png_file(&text).unwrap_err();
        assert!(e.contains(&text.display().to_string()), "{e}");
        let black = d.join("black.png");
        GrayImage::new(8, 8).save(&black).unwrap();
        let e = Brush::from_png_file(&black).unwrap_err();
        assert!(e.contains("brush image is empty") && e.contains("black.png"), "{e}");
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn from_png_file_uses_alpha_and_luma() {
        let d = scratch("alpha");
        // White paint whose shape is in alpha: opacity = alpha.
        let path = d.join("rgba.png");
        let img = image::RgbaImage::from_fn(4, 3, |x, y| image::Rgba([255, 255, 255, (x * 60 + y * 5) as u8]));
        img.save(&path).unwrap();
        let b = Brush::from_png_file(&path).unwrap();
        assert_eq!((b.width, b.height, b.name.as_str()), (4, 3, "rgba"));
        for y in 0..3 {
            for x in 0..4 {
                let want = (x * 60 + y * 5) as f32 / 255.0;
                assert!((b.opacity[(y * 4 + x) as usize] - want).abs() < 1e-3);
            }
        }
        // Luma and alpha both vary: they multiply.
        let path = d.join("mixed.png");
        let img = image::RgbaImage::from_fn(2, 1, |x, _| {
            if x == 0 {
                image::Rgba([255, 255, 255, 128])
            } else {
                image::Rgba([51, 51, 51, 255])
            }
        });
        img.save(&path).unwrap();
        let b = Brush::from_png_file(&path).unwrap();
        assert!((b.opacity[0] - 128.0 / 255.0).abs() < 1e-3, "{:?}", b.opacity);
        assert!((b.opacity[1] - 0.2).abs() < 1e-3, "{:?}", b.opacity);
        // Black silhouette on transparency: alpha alone carries the shape.
        let path = d.join("silhouette.png");
        let img = image::RgbaImage::from_fn(2, 1, |x, _| image::Rgba([0, 0, 0, (x * 200) as u8]));
        img.save(&path).unwrap();
        let b = Brush::from_png_file(&path).unwrap();
        assert!(close(b.opacity[0], 0.0) && (b.opacity[1] - 200.0 / 255.0).abs() < 1e-3);
        // Colour without alpha: luma.
        let path = d.join("rgb.png");
        image::RgbImage::from_pixel(2, 2, image::Rgb([200, 200, 200]))
            .save(&path)
            .unwrap();
        let b = Brush::from_png_file(&path).unwrap();
        assert!(b.opacity.iter().all(|&o| (o - 200.0 / 255.0).abs() < 1e-3));
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn write_catalogue_round_trips_without_temp_files() {
        let d = scratch("cat").join("nested/brushes");
        let paths = write_catalogue(&d).unwrap();
        let cat = catalogue();
        assert_eq!(paths.len(), 18);
        for (pair, (name, images)) in paths.chunks_exact(2).zip(&cat) {
            assert_eq!(
                pair,
                [d.join(format!("{name}.png")), d.join(format!("{name}.height.png"))]
            );
            let back = |p: &Path| image::open(p).unwrap().into_luma8();
            assert!(back(&pair[0]) == images.opacity, "{name} did not read back identical");
            assert!(
                back(&pair[1]) == images.height,
                "{name} height did not read back identical"
            );
        }
        // Loading a catalogue file picks up its height profile beside it.
        let b = Brush::from_png_file(&paths[0]).unwrap();
        assert_eq!(b, Brush::generated(BrushKind::General, 1));
        let mut files: Vec<String> = std::fs::read_dir(&d)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        files.sort();
        assert_eq!(files.len(), 18, "{files:?}");
        assert!(files.iter().all(|f| f.ends_with(".png")), "{files:?}");
        // Writing again over existing files works too.
        write_catalogue(&d).unwrap();
        std::fs::remove_dir_all(d.parent().unwrap().parent().unwrap()).unwrap();
    }

    /// Mean height over the central 9 columns of the rows from `v0` to `v1` along the stroke.
    fn mean_height(images: &BrushImages, v0: f32, v1: f32) -> f32 {
        let img = &images.height;
        let w = img.width();
        let vals: Vec<f32> = (row_at(img, v1)..=row_at(img, v0))
            .flat_map(|y| ((w / 2 - 4)..=(w / 2 + 4)).map(move |x| px(img, x, y)))
            .collect();
        vals.iter().sum::<f32>() / vals.len() as f32
    }

    /// Over the body rows, mean |difference| between horizontal neighbours relative to the mean,
    /// inside the opaque span of each row (4 px in from its edges): of opacity, then of height.
    fn relative_variation_across(images: &BrushImages) -> (f32, f32) {
        let (o, z) = (&images.opacity, &images.height);
        let (mut dvo, mut dvz, mut so, mut sz) = (0.0, 0.0, 0.0, 0.0);
        for (x, y) in body_interior(o) {
            dvo += (px(o, x + 1, y) - px(o, x, y)).abs();
            dvz += (px(z, x + 1, y) - px(z, x, y)).abs();
            so += px(o, x, y);
            sz += px(z, x, y);
        }
        (dvo / so, dvz / sz)
    }

    #[test]
    fn height_profiles_have_grooves_between_bristles() {
        for (name, images) in catalogue() {
            let (opacity, height) = relative_variation_across(&images);
            assert!(height > 0.06, "{name}: height varies by {height} across the bristles");
            assert!(
                height > 1.5 * opacity,
                "{name}: height ({height}) not more grooved than opacity ({opacity})"
            );
        }
    }

    #[test]
    fn height_piles_at_the_landing_and_thins_at_the_lift() {
        for (name, images) in catalogue() {
            let land = mean_height(&images, 0.04, 0.12);
            let body = mean_height(&images, 0.35, 0.6);
            let lift = mean_height(&images, 0.85, 0.95);
            assert!(land > 1.25 * body, "{name}: landing {land}, body {body}");
            assert!(lift < body, "{name}: lift {lift}, body {body}");
            // A loaded body stands about one paint unit.
            assert!((0.6..1.3).contains(&(body * HEIGHT_RANGE)), "{name}: body {body}");
        }
    }

    #[test]
    fn height_is_zero_where_there_is_no_paint() {
        for (name, images) in catalogue() {
            for (o, z) in images.opacity.pixels().zip(images.height.pixels()) {
                assert!(o[0] > 0 || z[0] == 0, "{name}: height {} on opacity 0", z[0]);
            }
        }
    }

    #[test]
    fn derived_height_is_the_root_of_opacity_piled_at_the_landing() {
        // 1 × 4: rows from the lift (top) to the landing (bottom).
        let b = Brush::from_opacity("d", 1, 4, vec![1.0, 0.25, 1.0, 1.0]);
        let want = |o: f32, v: f32| o.sqrt() * landing_ridge(v) / HEIGHT_RANGE;
        let got = &b.relief;
        for (i, (o, v)) in [(1.0, 0.875), (0.25, 0.625), (1.0, 0.375), (1.0, 0.125)]
            .iter()
            .enumerate()
        {
            assert!(close(got[i], want(*o, *v)), "row {i}: {} vs {}", got[i], want(*o, *v));
        }
        assert!(got[3] > 1.2 * got[2], "no ridge at the landing: {got:?}");
    }

    #[test]
    fn from_png_file_reads_the_height_beside_it_or_derives_one() {
        let d = scratch("height");
        let path = d.join("dab.png");
        GrayImage::from_fn(4, 3, |x, _| Luma([60 * x as u8 + 10]))
            .save(&path)
            .unwrap();
        let derived = Brush::from_png_file(&path).unwrap();
        assert_eq!(derived, Brush::from_opacity("dab", 4, 3, derived.opacity.clone()));
        // A 16-bit height file beside it is used as it is.
        let height = d.join("dab.height.png");
        assert_eq!(height_path(&path), height);
        image::ImageBuffer::<Luma<u16>, _>::from_fn(4, 3, |_, y| Luma([20_000 * y as u16]))
            .save(&height)
            .unwrap();
        let b = Brush::from_png_file(&path).unwrap();
        assert_eq!(b.opacity, derived.opacity);
        for (i, z) in b.relief.iter().enumerate() {
            let want = 20_000.0 * (i / 4) as f32 / 65_535.0;
            assert!((z - want).abs() < 1e-4, "pixel {i}: {z} vs {want}");
        }
        // A height file of another size, or not an image: an error that names it.
        GrayImage::new(4, 4).save(&height).unwrap();
        let e = Brush::from_png_file(&path).unwrap_err();
        assert!(e.contains(&height.display().to_string()) && e.contains("4×4"), "{e}");
        std::fs::write(&height, "not a png").unwrap();
        let e = Brush::from_png_file(&path).unwrap_err();
        assert!(e.contains(&height.display().to_string()), "{e}");
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn levels_keep_the_brushs_paint_and_match_the_strokes_pixels() {
        let brush = Brush::generated(BrushKind::Long, 1);
        let half = brush.halved();
        assert_eq!((half.width, half.height), (brush.width / 2, brush.height / 2));
        let mean = |v: &[f32]| v.iter().sum::<f32>() / v.len() as f32;
        assert!((mean(&half.opacity) - mean(&brush.opacity)).abs() < 0.01);
        assert!((mean(&half.relief) - mean(&brush.relief)).abs() < 0.01);
        let levels = BrushLevels::new(&brush);
        let widths: Vec<u32> = levels.levels.iter().map(|l| l.width).collect();
        assert_eq!(widths.first(), Some(&brush.width));
        assert!(
            *widths.last().unwrap() >= 4 && widths.windows(2).all(|w| w[1] == w[0] / 2),
            "{widths:?}"
        );
        // A stroke as wide as the brush samples it whole; one a quarter as wide (and as long), at
        // a quarter; a thin long one is minified along its width only as far as its length allows.
        let (w, h) = (brush.width as f32, brush.height as f32);
        assert_eq!(levels.for_stroke(w, h).width, brush.width);
        assert_eq!(levels.for_stroke(w / 4.0, h / 4.0).width, brush.width / 4);
        assert_eq!(levels.for_stroke(w / 8.0, h / 2.0).width, brush.width / 2);
        assert_eq!(levels.for_stroke(0.01, 0.01).width, *widths.last().unwrap());
    }
}
