//! Procedural oil-paint brush profiles: bristle streaks, a blunt landing and a ragged lift.

use image::{GrayImage, Luma};

use super::{HEIGHT_RANGE, landing_ridge};
use crate::noise::{hash2, lerp, smoothstep, unit, value_noise1, value_noise2};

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
    /// The kinds in catalogue order.
    pub const ALL: [BrushKind; 3] = [BrushKind::General, BrushKind::Long, BrushKind::Short];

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
    for kind in BrushKind::ALL {
        for v in 1..=3 {
            out.push((format!("{}-{v}", kind.name()), generate(kind, v)));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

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
        for kind in BrushKind::ALL {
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
}
