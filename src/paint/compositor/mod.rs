//! The compositor: screen strokes swept into the canvas's colour, height and stroke-id buffers.
//!
//! Strokes are binned into 64 px tiles and the tiles painted in parallel, each tile taking its strokes
//! in global painter's order, so the result is the same whatever the thread count. Binning is what
//! makes it fast: on this machine alpha-over ran at 0.22–0.26 G blends/s for blocks at random places
//! and 1.5–1.9 G/s for blocks kept within a tile (NOTES-crates.md).
//!
//! Within a tile each row of a stroke is painted `LANES` pixels at a time, every step one operation
//! on all lanes (`lanes`: an array, or an AVX2 register where the CPU has it) with no branch per
//! pixel; the tile is held as planes (red, green, blue, height, id) so a lane step is one load and
//! one store per plane. A pixel-at-a-time loop (nearest segment, bilinear sample and blend,
//! branching on each, and whether a pixel takes paint a coin toss to the branch predictor) takes
//! 3.6 s on one core for the bench's 300k strokes, about 30 ns per covered pixel; lane by lane
//! they take 1.35 s. Brushes are packed once per model (`Painter`), and the tiles and their stroke
//! lists are kept from frame to frame (`PaintScratch`).
//!
//! Occlusion is a soft depth test per pixel against the surface seen and the paint on top
//! (`Canvas::surface_depth`, `Canvas::paint_depth`), so the painting order within a layer can be
//! fixed for a whole turntable: with it the default portrait's turntable at 480 × 600 keeps 73%
//! of its pixels on the same stroke from frame to frame, against 67% painted far to near.

mod sweep;

use glam::{Vec2, Vec3};
use rayon::prelude::*;

use crate::paint::brush::{Brush, BrushLevels, PackedBrush};
use crate::paint::canvas::{Canvas, OFF_FIGURE};
use crate::paint::lanes::{LANES, Lanes, Order, Portable};
use crate::paint::view::ScreenStroke;
use sweep::Sweep;

/// Tile edge in pixels; also the row stride of a tile's planes.
const TILE: usize = 64;

/// Offsets of the lanes from the first, as f32.
const LANE_OFFSETS: [f32; LANES] = [0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0];

/// The compositor for one set of brushes: the brushes packed for sampling, and the build of the
/// tile painter this CPU runs.
pub struct Painter {
    isa: Isa,
    brushes: Vec<BrushLevels>,
}

/// The compositor's working memory, kept from frame to frame: the tiles' stroke lists and pixels.
#[derive(Default)]
pub struct PaintScratch {
    bins: Vec<Vec<u32>>,
    tiles: Vec<TileBuf>,
}

impl Painter {
    /// Packs `brushes` (indexed by the strokes' `brush`).
    pub fn new(brushes: &[Brush]) -> Painter {
        Painter {
            isa: Isa::detect(),
            brushes: brushes.iter().map(BrushLevels::new).collect(),
        }
    }

    /// Paints `strokes` (already in painter's order) into `canvas`.
    pub fn paint(&self, strokes: &[ScreenStroke], canvas: &mut Canvas, scratch: &mut PaintScratch) {
        paint_with(self.isa, strokes, &self.brushes, canvas, scratch);
    }
}

/// Which build of the tile painter runs: one source, compiled plain and for AVX2. Both round every
/// operation alike (Rust never fuses a multiply and an add), so they give the same bytes.
#[derive(Clone, Copy)]
enum Isa {
    Portable,
    #[cfg(target_arch = "x86_64")]
    Avx2,
}

impl Isa {
    fn detect() -> Isa {
        #[cfg(target_arch = "x86_64")]
        if is_x86_feature_detected!("avx2") {
            return Isa::Avx2;
        }
        Isa::Portable
    }
}

fn paint_with(
    isa: Isa,
    strokes: &[ScreenStroke],
    brushes: &[BrushLevels],
    canvas: &mut Canvas,
    scratch: &mut PaintScratch,
) {
    let (w, h) = (canvas.width as usize, canvas.height as usize);
    let (tx, ty) = (w.div_ceil(TILE), h.div_ceil(TILE));
    let bins = &mut scratch.bins;
    bins.resize_with(tx * ty, Vec::new);
    bins.truncate(tx * ty);
    bins.iter_mut().for_each(Vec::clear);
    for (i, s) in strokes.iter().enumerate() {
        let (lo, hi) = footprint(s);
        if hi.x < 0.0 || hi.y < 0.0 || lo.x >= w as f32 || lo.y >= h as f32 {
            continue;
        }
        let (x0, y0) = ((lo.x.max(0.0) as usize) / TILE, (lo.y.max(0.0) as usize) / TILE);
        let (x1, y1) = (((hi.x as usize).min(w - 1)) / TILE, ((hi.y as usize).min(h - 1)) / TILE);
        for by in y0..=y1 {
            for bx in x0..=x1 {
                bins[by * tx + bx].push(i as u32);
            }
        }
    }
    let tiles = &mut scratch.tiles;
    tiles.resize_with(tx * ty, TileBuf::new);
    tiles.truncate(tx * ty);
    let bins = &scratch.bins;
    let source: &Canvas = canvas;
    tiles.par_iter_mut().enumerate().for_each(|(t, tile)| {
        let (bx, by) = (t % tx, t / tx);
        let (x0, y0) = (bx * TILE, by * TILE);
        tile.load(source, x0, y0, TILE.min(w - x0), TILE.min(h - y0));
        tile.paint(isa, &bins[t], strokes, brushes);
    });
    for tile in tiles.iter() {
        tile.store(canvas);
    }
}

/// Pixel bounds (min, max) of a stroke: its centre line grown by the half width.
fn footprint(s: &ScreenStroke) -> (Vec2, Vec2) {
    let (lo, hi) = s
        .points()
        .iter()
        .fold((Vec2::splat(f32::MAX), Vec2::splat(f32::MIN)), |(lo, hi), p| {
            (lo.min(*p), hi.max(*p))
        });
    (lo - Vec2::splat(s.half_width), hi + Vec2::splat(s.half_width))
}

/// A tile's pixels, copied out of the canvas so tiles can be painted independently: one plane per
/// channel, row `y` at `y * TILE`, and `LANES` pixels of slack at the end so a lane step starting
/// on the last pixel stays inside (lanes past a row's span write back what they read).
struct TileBuf {
    x0: usize,
    y0: usize,
    w: usize,
    h: usize,
    red: Vec<f32>,
    green: Vec<f32>,
    blue: Vec<f32>,
    height: Vec<f32>,
    id: Vec<u32>,
    /// Depth and part seen at each sub-pixel sample (`view::SUBSAMPLES`).
    sample_depth: [Vec<f32>; 4],
    sample_part: [Vec<f32>; 4],
    paint_depth: Vec<f32>,
    paint_part: Vec<f32>,
    paint_alpha: Vec<f32>,
    /// Per row, bit g set: lane group g (pixels `g * LANES..`) holds a border pixel, whose four
    /// samples differ.
    fringe_groups: [u8; TILE],
}

/// How far a groove at full depth thins the paint (its opacity) and lowers it (its height): the
/// brush scans' furrows show the ground through the paint and cast a shadow under the impasto light.
const FURROW_THIN: f32 = 0.1;
const FURROW_DEPTH: f32 = 0.7;

/// How far a furrow's streak goes lighter or darker than its stroke's colour, at most half this
/// either way: the 1887 faces' strokes break into streaks within a stroke.
const FURROW_TONE: f32 = 0.1;

/// How far the chatter's pulses raise the paint and lighten it, peak to peak.
const CHATTER_HEIGHT: f32 = 0.2;
const CHATTER_TONE: f32 = 0.16;

/// Spreads whole numbers (a furrow's index) evenly over 0..1: the golden ratio's fraction.
const GOLDEN: f32 = 0.618_034;

/// Lanes whose part (an f32 of a whole number) is `part`. A function, not a closure, as
/// `brush::pack::bilinear` says why.
#[inline(always)]
fn same_part<V: Lanes>(other: V, part: V) -> V::Mask {
    ((other - part) * (other - part)).compare(Order::Lt, V::splat(0.25))
}

/// 1 − |2t − 1|: 0 at 0 and 1, 1 at ½.
#[inline(always)]
fn tent<V: Lanes>(t: V) -> V {
    let (one, two_t) = (V::splat(1.0), t + t);
    one - (two_t - one).max(one - two_t)
}

/// `x` clamped into 0..1.
#[inline(always)]
fn unit<V: Lanes>(x: V) -> V {
    x.max(V::splat(0.0)).min(V::splat(1.0))
}

/// 1 up to one margin (`1 / inv_margin`) behind `over`, 0 past two, linear between.
#[inline(always)]
fn within_margin<V: Lanes>(over: V, depth: V, inv_margin: V) -> V {
    ((over - depth) * inv_margin + V::splat(2.0))
        .max(V::splat(0.0))
        .min(V::splat(1.0))
}

/// The `LANES` entries of `plane` from `i`.
#[inline(always)]
fn lanes<T>(plane: &mut [T], i: usize) -> &mut [T; LANES] {
    plane[i..].first_chunk_mut().expect("tile planes end in LANES of slack")
}

impl TileBuf {
    /// An empty tile with its planes allocated.
    fn new() -> TileBuf {
        let n = TILE * TILE + LANES;
        TileBuf {
            x0: 0,
            y0: 0,
            w: 0,
            h: 0,
            red: vec![0.0; n],
            green: vec![0.0; n],
            blue: vec![0.0; n],
            height: vec![0.0; n],
            id: vec![0; n],
            sample_depth: std::array::from_fn(|_| vec![0.0; n]),
            sample_part: std::array::from_fn(|_| vec![0.0; n]),
            paint_depth: vec![0.0; n],
            paint_part: vec![0.0; n],
            paint_alpha: vec![0.0; n],
            fringe_groups: [0; TILE],
        }
    }

    /// Copies the canvas's `w` × `h` pixels at (`x0`, `y0`) in; the rest of the planes is zero.
    fn load(&mut self, c: &Canvas, x0: usize, y0: usize, w: usize, h: usize) {
        (self.x0, self.y0, self.w, self.h) = (x0, y0, w, h);
        self.red.fill(0.0);
        self.green.fill(0.0);
        self.blue.fill(0.0);
        self.height.fill(0.0);
        self.id.fill(0);
        for plane in self.sample_depth.iter_mut().chain(&mut self.sample_part).chain([
            &mut self.paint_depth,
            &mut self.paint_part,
            &mut self.paint_alpha,
        ]) {
            plane.fill(0.0);
        }
        let t = self;
        t.fringe_groups = [0; TILE];
        for y in 0..h {
            let (row, at) = ((y0 + y) * c.width as usize + x0, y * TILE);
            for x in 0..w {
                let color = c.color[row + x];
                (t.red[at + x], t.green[at + x], t.blue[at + x]) = (color.x, color.y, color.z);
                t.height[at + x] = c.height_map[row + x];
                t.id[at + x] = c.stroke_id[row + x];
                for k in 0..4 {
                    t.sample_depth[k][at + x] = c.surface_depth[row + x];
                    t.sample_part[k][at + x] = c.surface_part[row + x];
                }
                t.paint_depth[at + x] = c.paint_depth[row + x];
                t.paint_part[at + x] = c.paint_part[row + x];
                t.paint_alpha[at + x] = c.paint_alpha[row + x];
            }
            let first = c.fringe.partition_point(|f| (f.pixel as usize) < row);
            for f in c.fringe[first..].iter().take_while(|f| (f.pixel as usize) < row + w) {
                let x = f.pixel as usize - row;
                t.fringe_groups[y] |= 1 << (x / LANES);
                let at = at + x;
                for k in 0..4 {
                    t.sample_depth[k][at] = if f.depth[k].is_finite() { f.depth[k] } else { OFF_FIGURE };
                    t.sample_part[k][at] = f.part[k] as f32;
                }
            }
        }
    }

    fn store(&self, c: &mut Canvas) {
        for y in 0..self.h {
            let (row, at) = ((self.y0 + y) * c.width as usize + self.x0, y * TILE);
            for x in 0..self.w {
                let i = at + x;
                c.color[row + x] = Vec3::new(self.red[i], self.green[i], self.blue[i]);
                c.height_map[row + x] = self.height[i];
                c.stroke_id[row + x] = self.id[i];
                c.paint_depth[row + x] = self.paint_depth[i];
                c.paint_part[row + x] = self.paint_part[i];
                c.paint_alpha[row + x] = self.paint_alpha[i];
            }
        }
    }

    /// The strokes `order` indexes into `strokes`, in that order, built for `isa`.
    fn paint(&mut self, isa: Isa, order: &[u32], strokes: &[ScreenStroke], brushes: &[BrushLevels]) {
        match isa {
            Isa::Portable => self.paint_strokes::<Portable>(order, strokes, brushes),
            // SAFETY: `Isa::detect` chose AVX2 only where the CPU has it.
            #[cfg(target_arch = "x86_64")]
            Isa::Avx2 => unsafe { self.paint_strokes_avx2(order, strokes, brushes) },
        }
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn paint_strokes_avx2(&mut self, order: &[u32], strokes: &[ScreenStroke], brushes: &[BrushLevels]) {
        self.paint_strokes::<crate::paint::lanes::Avx2>(order, strokes, brushes);
    }

    #[inline(always)]
    fn paint_strokes<V: Lanes>(&mut self, order: &[u32], strokes: &[ScreenStroke], brushes: &[BrushLevels]) {
        for &i in order {
            let s = &strokes[i as usize];
            if let Some(sweep) = Sweep::new(s) {
                let brush = brushes[s.brush as usize].for_stroke(2.0 * s.half_width, 1.0 / sweep.inv_len);
                self.sweep::<V>(s, &sweep, brush);
            }
        }
    }

    /// The brush swept along the stroke's centre line: v runs along it by arc length (0 at the
    /// landing end, 1 at the lifting end), u across it by signed distance (0.5 on the line).
    #[inline(always)]
    fn sweep<V: Lanes>(&mut self, s: &ScreenStroke, sweep: &Sweep, brush: &PackedBrush) {
        let (lo, hi) = footprint(s);
        let x_start = (lo.x.floor().max(self.x0 as f32) as usize).max(self.x0);
        let y_start = (lo.y.floor().max(self.y0 as f32) as usize).max(self.y0);
        let x_end = ((hi.x.ceil() as isize).min((self.x0 + self.w) as isize)).max(0) as usize;
        let y_end = ((hi.y.ceil() as isize).min((self.y0 + self.h) as isize)).max(0) as usize;
        for y in y_start..y_end {
            // Only the pixels of this row within the half width of the centre line can take paint:
            // about a third of the bounding box for a slanted stroke (benches/paint.rs).
            let Some((lo_x, hi_x)) = sweep.row_span(y as f32 + 0.5) else {
                continue;
            };
            let xs = (lo_x - 0.5).floor().max(x_start as f32) as usize;
            let xe = ((hi_x - 0.5).ceil() + 1.0).min(x_end as f32) as usize;
            if xs >= xe {
                continue;
            }
            // Lane groups start on the tile's multiples of LANES, so each is wholly a border
            // group or not; the pixels before `xs` lie outside the stroke and take no paint.
            let groups = self.fringe_groups[y - self.y0];
            for x in (self.x0 + (xs - self.x0) / LANES * LANES..xe).step_by(LANES) {
                // A group without border pixels sees what its centres see at every sample: one will do.
                if groups >> ((x - self.x0) / LANES) & 1 == 1 {
                    self.paint_lanes::<V, 4>(s, sweep, brush, x, y, xe);
                } else {
                    self.paint_lanes::<V, 1>(s, sweep, brush, x, y, xe);
                }
            }
        }
    }

    /// How much of a stroke at `depth` on `part` sub-pixel sample `k` of lanes `i..` lets through:
    /// full paint up to one margin behind the surface seen there, none past two.
    #[inline(always)]
    fn sample_seen<V: Lanes>(&mut self, k: usize, i: usize, depth: V, part: V, sweep: &Sweep) -> V {
        let margin = V::select(
            same_part(V::load(lanes(&mut self.sample_part[k], i)), part),
            V::splat(sweep.inv_margin),
            V::splat(sweep.inv_part_margin),
        );
        within_margin(V::load(lanes(&mut self.sample_depth[k], i)), depth, margin)
    }

    /// Pixels `x..x + LANES` of row `y` (those before `end`) under the stroke, depth-tested at
    /// `SAMPLES` (1 or 4) sub-pixel samples.
    #[inline(always)]
    fn paint_lanes<V: Lanes, const SAMPLES: usize>(
        &mut self,
        s: &ScreenStroke,
        sweep: &Sweep,
        brush: &PackedBrush,
        x: usize,
        y: usize,
        end: usize,
    ) {
        let (best, along, across, depth) = sweep.nearest::<V>(x as f32 + 0.5, y as f32 + 0.5);
        let (zero, one) = (V::splat(0.0), V::splat(1.0));
        let v = along * V::splat(sweep.inv_len);
        let u = V::splat(0.5) + across * V::splat(sweep.inv_wid);
        let inside = V::load(&LANE_OFFSETS).compare(Order::Lt, V::splat((end - x) as f32))
            & best.compare(Order::Le, V::splat(sweep.half_width2))
            & u.compare(Order::Ge, zero)
            & u.compare(Order::Le, one)
            & v.compare(Order::Ge, zero)
            & v.compare(Order::Le, one);
        let (profile, relief) = brush.sample_lanes(u, v);
        // Furrows: grooves across the width, drifting a little along it, each deepening and
        // filling in by clumps along its length (its own phase per furrow, so they break apart).
        let f = u * V::splat(sweep.furrows) + v * V::splat(sweep.slant) + V::splat(sweep.phase);
        let furrow = f.floor();
        let bottom = tent(f - furrow);
        let c = v * V::splat(sweep.clumps) + furrow * V::splat(GOLDEN) + V::splat(sweep.phase);
        let clump = tent(c - c.floor());
        let clump = V::splat(sweep.furrow_show) * (V::splat(0.3) + V::splat(1.4) * clump);
        let groove = bottom * bottom * (V::splat(3.0) - bottom - bottom) * clump;
        let opacity = profile * (one - V::splat(FURROW_THIN) * groove);
        // Chatter: the brush's load pulses along the stroke, the paint standing higher and a
        // little lighter at each pulse: across the whole width where the furrows are too fine to
        // show, out of step furrow by furrow where they show (flecks, not a ladder).
        let pulse = v * V::splat(sweep.clumps) + furrow * V::splat(0.5 * sweep.furrow_show) + V::splat(sweep.phase);
        let pulse = (tent(pulse - pulse.floor()) - V::splat(0.5)) * V::splat(sweep.chatter_show);
        let relief = relief * (one - V::splat(FURROW_DEPTH) * groove) * (one + V::splat(CHATTER_HEIGHT) * pulse);
        // Running out over the last two thirds: drier (the floor under which the brush lays
        // nothing rises, so the paint breaks along the furrows first) and lower.
        let run = unit(v * V::splat(3.0) - one);
        let floor = (V::splat(sweep.dry_floor) + run * V::splat(sweep.runout_floor)).min(V::splat(0.9));
        let thin = one - run * V::splat(sweep.runout_thin);
        let paint = ((opacity - floor) * (one / (one - floor))).max(zero);
        // The ends, cut back from square by their shape: rounded and pointed across the width,
        // ragged furrow by furrow; soft over a pixel.
        let side = (u + u - one).max(one - u - u);
        // A number 0..1 per furrow: where its bristles lift, and how light its streak is.
        let jag = furrow * V::splat(GOLDEN) + V::splat(0.5 * sweep.phase);
        let jag = jag - jag.floor();
        let lift =
            side * (side * V::splat(sweep.lift_round) + V::splat(sweep.lift_point)) + jag * V::splat(sweep.lift_ragged);
        let land = side * side * V::splat(sweep.land_round) + jag * V::splat(sweep.land_ragged);
        let ends = unit((V::splat(sweep.total) - along).max(zero) - lift + one) * unit(along.max(zero) - land + one);
        let paint = paint * ends;
        // The stroke's body: the paint its brush lays before furrows and runout thin it. Where
        // it covers a pixel the pixel is the stroke's (its id, its depth on top), thin paint and all.
        let body = ((profile - V::splat(sweep.dry_floor)) * V::splat(sweep.dry_gain)).max(zero) * ends;
        let i = (y - self.y0) * TILE + (x - self.x0);
        // Full paint up to one margin behind the surface seen (at each sub-pixel sample) and behind
        // the paint on top, if it is of the stroke's part; none past two: a stroke sliding behind
        // a form fades over the margin instead of popping.
        let part = V::splat(s.part as f32);
        let mut surface = self.sample_seen(0, i, depth, part, sweep);
        if SAMPLES == 4 {
            let s1 = self.sample_seen(1, i, depth, part, sweep);
            let (s2, s3) = (
                self.sample_seen(2, i, depth, part, sweep),
                self.sample_seen(3, i, depth, part, sweep),
            );
            // Paired so that four equal samples average to exactly the one, as a row without
            // border pixels takes it.
            surface = ((surface + s1) + (s2 + s3)) * V::splat(0.25);
        }
        let (paint_depth, paint_part) = (
            V::load(lanes(&mut self.paint_depth, i)),
            V::load(lanes(&mut self.paint_part, i)),
        );
        let paint_alpha = V::load(lanes(&mut self.paint_alpha, i));
        // Held back by the paint on top from none where it is half opaque (as a pixel it covers
        // less is not its) to all where it is three quarters opaque, so brushes of opacity 0.8
        // and more hide what lies behind them in full.
        let held = ((paint_alpha - V::splat(0.5)) * V::splat(4.0)).max(zero).min(one);
        let under_paint = V::select(
            same_part(paint_part, part),
            one - (one - within_margin(paint_depth, depth, V::splat(sweep.inv_margin))) * held,
            one,
        );
        let seen = surface * under_paint;
        let a = paint * V::splat(s.opacity) * seen;
        let on = inside & a.compare(Order::Gt, V::splat(1e-3));
        let keep = one - a;
        // The brush's height where it lays all its paint; a dry stroke, laying the fraction
        // paint / opacity of it, stands lower by the square root of that (as paint that thin would).
        let dried = (paint / opacity.max(V::splat(1e-6))).sqrt();
        // Paint sits half on the paint below: old relief shows through, thick strokes build up.
        let top = V::splat(sweep.height_scale) * relief * dried * thin;
        // Pick-up: the stroke's colour goes toward the wet paint beneath in its furrows, more as
        // it goes (all over, it would blur neighbouring strokes together: the default portrait's
        // value step fell from 0.0456 to 0.0437). Only this pixel of this tile is read, as composited so far.
        let pick = (v * V::splat(sweep.pickup) * V::splat(1.6) * groove).min(one);
        // Each furrow a streak a little lighter or darker than the stroke's colour.
        let tone = one + V::splat(FURROW_TONE) * (jag - V::splat(0.5)) * clump + V::splat(CHATTER_TONE) * pulse;
        for (plane, paint) in [
            (&mut self.red, s.color.x),
            (&mut self.green, s.color.y),
            (&mut self.blue, s.color.z),
        ] {
            let old = V::load(lanes(plane, i));
            let own = V::splat(paint) * tone;
            let color = own + (old - own) * pick;
            V::select(on, old * keep + color * a, old).store(lanes(plane, i));
        }
        let old = V::load(lanes(&mut self.height, i));
        V::select(on, old * keep + a * (top + V::splat(0.5) * old), old).store(lanes(&mut self.height, i));
        let covered = body * V::splat(s.opacity) * seen;
        let covers = on & covered.compare(Order::Gt, V::splat(0.5));
        V::select(covers, depth, paint_depth).store(lanes(&mut self.paint_depth, i));
        V::select(covers, covered, paint_alpha).store(lanes(&mut self.paint_alpha, i));
        V::select(covers, part, paint_part).store(lanes(&mut self.paint_part, i));
        let id = lanes(&mut self.id, i);
        *id = V::select_u32(covers, s.id, id);
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::paint::brush::HEIGHT_RANGE;
    use crate::paint::marks::Marks;
    use crate::paint::stroke::MAX_POINTS;
    use crate::paint::view::{Fringe, SurfaceView};
    use crate::rng::Stream;

    /// A stroke along `pts` of half width `r` with the given paint, brush 0.
    pub(crate) fn stroke(pts: &[Vec2], r: f32, color: Vec3, dry: f32, id: u32) -> ScreenStroke {
        let mut path = [Vec2::ZERO; MAX_POINTS];
        path[..pts.len()].copy_from_slice(pts);
        ScreenStroke {
            path,
            len: pts.len() as u8,
            half_width: r,
            color,
            opacity: 0.9,
            thickness: 1.0,
            dry,
            runout: 0.0,
            pickup: 0.0,
            marks: Marks::NONE,
            brush: 0,
            id,
            layer: 0,
            rank: id,
            depths: [1.0; MAX_POINTS],
            part: 1,
            margin: 1.0,
            part_margin: 1.0,
        }
    }

    /// A random polyline of 2 to 8 points around (50, 50) with steps up to 8 px.
    pub(crate) fn polyline(s: &mut Stream) -> Vec<Vec2> {
        let n = 2 + s.below(7) as usize;
        let mut pts = vec![Vec2::new(50.0 + 20.0 * s.signed(), 50.0 + 20.0 * s.signed())];
        for _ in 1..n {
            let last = pts[pts.len() - 1];
            pts.push(last + Vec2::new(8.0 * s.signed(), 8.0 * s.signed()));
        }
        pts
    }

    /// A flat grey canvas of `w × h` with no paint on it.
    fn blank(w: u32, h: u32) -> Canvas {
        Canvas::blank(w, h, Vec3::splat(0.5))
    }

    #[test]
    fn painted_height_follows_the_brush_height_profile() {
        // Opaque everywhere; height rising across the brush from 0 to 1 (2 paint units).
        let (w, h) = (16, 16);
        let ramp = Brush {
            relief: (0..w * h).map(|i| (i % w) as f32 / (w - 1) as f32).collect(),
            ..Brush::from_opacity("ramp", w, h, vec![1.0; (w * h) as usize])
        };
        let flat = Brush::from_opacity("flat", w, h, vec![1.0; (w * h) as usize]);
        // Left to right along y = 20: u = 0 on the row above, u = 1 below.
        let s = stroke(&[Vec2::new(10.0, 20.0), Vec2::new(50.0, 20.0)], 8.0, Vec3::ONE, 0.0, 1);
        let column = |brush: Brush| {
            let mut c = blank(60, 40);
            Painter::new(&[brush]).paint(std::slice::from_ref(&s), &mut c, &mut PaintScratch::default());
            (13..28).map(|y| c.height_map[y * 60 + 30]).collect::<Vec<f32>>()
        };
        let ramped = column(ramp);
        assert!(ramped.windows(2).all(|p| p[1] > p[0]), "{ramped:?}");
        // Height = opacity 0.9 × thickness 1 × HEIGHT_RANGE × profile.
        for (k, z) in ramped.iter().enumerate() {
            let u = 0.5 + (13.5 + k as f32 - 20.0) / 16.0;
            let want = 0.9 * HEIGHT_RANGE * ((u * 16.0 - 0.5) / 15.0).clamp(0.0, 1.0);
            assert!((z - want).abs() < 0.02, "row {}: {z} vs {want}", 13 + k);
        }
        // Without a height profile the height is derived from the (flat) opacity.
        let derived = column(flat);
        assert!(derived.iter().all(|z| (z - derived[0]).abs() < 1e-6), "{derived:?}");
    }

    #[test]
    fn a_catalogue_stroke_has_bristle_grooves_and_a_landing_ridge() {
        // General-1 at its own scale: 64 px wide, 160 long, landing at the bottom.
        let brush = Brush::generated(crate::paint::brush::BrushKind::General, 1);
        let derived = Brush::from_opacity("derived", brush.width, brush.height, brush.opacity.clone());
        let s = stroke(
            &[Vec2::new(40.0, 190.0), Vec2::new(40.0, 30.0)],
            32.0,
            Vec3::ONE,
            0.0,
            1,
        );
        let painted = |brush: &Brush| {
            let mut c = blank(80, 220);
            Painter::new(std::slice::from_ref(brush)).paint(
                std::slice::from_ref(&s),
                &mut c,
                &mut PaintScratch::default(),
            );
            c.height_map
        };
        let (with_profile, without) = (painted(&brush), painted(&derived));
        // Mean height over columns 28..52 of rows `ys`, and the mean step between neighbours there.
        let measure = |z: &[f32], ys: std::ops::Range<usize>| {
            let (mut sum, mut steps, mut n) = (0.0, 0.0, 0);
            for y in ys {
                for x in 28..52 {
                    sum += z[y * 80 + x];
                    steps += (z[y * 80 + x + 1] - z[y * 80 + x]).abs();
                    n += 1;
                }
            }
            (sum / n as f32, steps / n as f32)
        };
        let body = 94..134;
        let (body_height, grooves) = measure(&with_profile, body.clone());
        let (derived_height, derived_grooves) = measure(&without, body);
        assert!(
            grooves / body_height > 1.5 * derived_grooves / derived_height,
            "grooves {grooves} on {body_height}, derived {derived_grooves} on {derived_height}"
        );
        let (landing, _) = measure(&with_profile, 172..184);
        assert!(landing > 1.25 * body_height, "landing {landing}, body {body_height}");
    }

    /// A straight stroke along row 40 of a 160 × 80 canvas from x = 10 to 150, 24 px wide, white, with
    /// `marks`, `runout` and `pickup`.
    fn marked(marks: Marks, runout: f32, pickup: f32) -> ScreenStroke {
        ScreenStroke {
            marks,
            runout,
            pickup,
            ..stroke(
                &[Vec2::new(10.0, 40.0), Vec2::new(150.0, 40.0)],
                12.0,
                Vec3::ONE,
                0.0,
                1,
            )
        }
    }

    /// `strokes` painted with `brush` on a black 160 × 80 canvas.
    fn painted_with(brush: &Brush, strokes: &[ScreenStroke]) -> Canvas {
        let mut c = blank(160, 80);
        c.color.fill(Vec3::ZERO);
        Painter::new(std::slice::from_ref(brush)).paint(strokes, &mut c, &mut PaintScratch::default());
        c
    }

    fn flat_brush() -> Brush {
        Brush::from_opacity("flat", 16, 16, vec![1.0; 256])
    }

    /// Five furrows, no slant, square ends.
    const FURROWED: Marks = Marks {
        furrows: 5.0,
        phase: 0.2,
        slant: 0.0,
        clumps: 4.0,
        lift: crate::paint::marks::EndShape::SQUARE,
        land: crate::paint::marks::EndShape::SQUARE,
    };

    /// The correlation of `z` (160 wide) with itself shifted by (`dx`, `dy`) over the body of the
    /// stroke `marked` paints: x 40..120, y 32..48.
    fn correlation(z: &[f32], dx: usize, dy: usize) -> f32 {
        let at = |x: usize, y: usize| z[y * 160 + x];
        let cells: Vec<(usize, usize)> = (32..48 - dy).flat_map(|y| (40..120).map(move |x| (x, y))).collect();
        let n = cells.len() as f32;
        let mean = |d: (usize, usize)| cells.iter().map(|&(x, y)| at(x + d.0, y + d.1)).sum::<f32>() / n;
        let (ma, mb) = (mean((0, 0)), mean((dx, dy)));
        let (mut ab, mut aa, mut bb) = (0.0, 0.0, 0.0);
        for &(x, y) in &cells {
            let (a, b) = (at(x, y) - ma, at(x + dx, y + dy) - mb);
            (ab, aa, bb) = (ab + a * b, aa + a * a, bb + b * b);
        }
        ab / (aa * bb).sqrt()
    }

    #[test]
    fn furrows_run_along_the_stroke_in_its_height_and_colour() {
        let c = painted_with(&flat_brush(), &[marked(FURROWED, 0.0, 0.0)]);
        // Across the width at x = 80: a local minimum of height per furrow.
        let column: Vec<f32> = (29..52).map(|y| c.height_map[y * 160 + 80]).collect();
        let minima = column.windows(3).filter(|w| w[1] < w[0] && w[1] <= w[2]).count();
        assert!(minima >= 4, "{minima} minima across: {column:?}");
        // They run along: the height stays correlated 3 px along and is not 2 px across (a
        // furrow is 4.8 px apart).
        let (along, across) = (correlation(&c.height_map, 3, 0), correlation(&c.height_map, 0, 2));
        assert!(along > 0.8 && across < 0.3, "along {along}, across {across}");
        // The paint is thinner in them: the colour (white over black) shows them too.
        let luma: Vec<f32> = c.color.iter().map(|v| v.x).collect();
        let (along, across) = (correlation(&luma, 3, 0), correlation(&luma, 0, 2));
        assert!(along > 0.8 && across < 0.3, "colour: along {along}, across {across}");
        // Unmarked, the flat brush lays a flat stroke.
        let plain = painted_with(&flat_brush(), &[marked(Marks::NONE, 0.0, 0.0)]);
        let body = |z: &[f32]| {
            (32..48)
                .map(|y| z[y * 160 + 80])
                .fold((f32::MAX, f32::MIN), |(lo, hi), h| (lo.min(h), hi.max(h)))
        };
        let (lo, hi) = body(&plain.height_map);
        assert!(hi - lo < 1e-6, "{lo}..{hi}");
    }

    #[test]
    fn furrows_finer_than_a_pixel_and_a_half_fade_out() {
        let narrow = |hw: f32| {
            let mut s = marked(FURROWED, 0.0, 0.0);
            s.half_width = hw;
            let c = painted_with(&flat_brush(), &[s]);
            let column: Vec<f32> = (36..45).map(|y| c.color[y * 160 + 80].x).collect();
            column.iter().fold(0.0f32, |m, v| m.max(*v)) - column[4]
        };
        // 5 furrows on a 6 px stroke are 1.2 px apart: none show, the centre is as opaque as any.
        assert!(narrow(3.0) < 1e-6, "{}", narrow(3.0));
    }

    #[test]
    fn runout_lowers_the_last_third_by_its_amount() {
        let brush = Brush::generated(crate::paint::brush::BrushKind::General, 1);
        // Mean paint (white over black) and height over the first and last thirds of the body.
        let thirds = |runout: f32| {
            let c = painted_with(&brush, &[marked(FURROWED, runout, 0.0)]);
            let mean = |z: &dyn Fn(usize) -> f32, xs: std::ops::Range<usize>| {
                let cells: Vec<usize> = (32..48).flat_map(|y| xs.clone().map(move |x| y * 160 + x)).collect();
                cells.iter().map(|&i| z(i)).sum::<f32>() / cells.len() as f32
            };
            let paint = |i: usize| c.color[i].x;
            let height = |i: usize| c.height_map[i];
            // The stroke lands at x = 10 and lifts at 150.
            (
                mean(&paint, 100..140) / mean(&paint, 20..56),
                mean(&height, 100..140) / mean(&height, 20..56),
            )
        };
        let (paint0, height0) = thirds(0.0);
        for runout in [0.3, 0.6] {
            let (paint, height) = thirds(runout);
            let (paint_drop, height_drop) = (1.0 - paint / paint0, 1.0 - height / height0);
            assert!(
                (height_drop - runout).abs() < 0.25 * runout && paint_drop > 0.1 * runout,
                "runout {runout}: paint falls {paint_drop}, height {height_drop}"
            );
        }
    }

    #[test]
    fn pickup_drags_the_colour_beneath_and_none_lays_the_strokes_own() {
        // Shaped ends, no furrows or chatter: the stroke's own colour is then one colour.
        let ends = Marks {
            furrows: 0.0,
            clumps: 0.0,
            ..Marks::draw(&mut Stream::new(7))
        };
        let s = marked(ends, 0.4, 0.0);
        // A canvas of varied colour beneath.
        let mut under = blank(160, 80);
        for (i, c) in under.color.iter_mut().enumerate() {
            *c = Vec3::new((i % 160) as f32 / 160.0, 0.6, (i / 160) as f32 / 80.0);
        }
        let paint = Vec3::new(0.9, 0.2, 0.1);
        let flat = flat_brush();
        let on = |marks: Marks, pickup: f32| {
            let mut c = under.clone();
            let mut coloured = s;
            (coloured.color, coloured.pickup, coloured.marks) = (paint, pickup, marks);
            Painter::new(std::slice::from_ref(&flat)).paint(&[coloured], &mut c, &mut PaintScratch::default());
            c.color
        };
        // The coverage: white over black, with no pickup.
        let alpha = painted_with(&flat, &[s]);
        // It takes up paint in its furrows: the drag is measured on a furrowed stroke.
        let (none, plain, dragged) = (on(ends, 0.0), on(FURROWED, 0.0), on(FURROWED, 0.8));
        let furrowed = painted_with(&flat, &[ScreenStroke { marks: FURROWED, ..s }]);
        let mut moved = [0.0f32; 2];
        for i in 0..160 * 80 {
            let a = alpha.color[i].x;
            let want = under.color[i] * (1.0 - a) + paint * a;
            assert!(
                (none[i] - want).abs().max_element() < 1e-5,
                "pixel {i}: {} vs {want}",
                none[i]
            );
            let none = &plain;
            if furrowed.color[i].x > 0.5 {
                // How far the pickup moved the colour back toward the one beneath, as a share of
                // the way, first and last third.
                let gap = (none[i] - under.color[i]).length();
                let back = (gap - (dragged[i] - under.color[i]).length()) / gap;
                assert!(back >= -1e-5, "pixel {i}: {} from {}", dragged[i], none[i]);
                match i % 160 {
                    20..56 => moved[0] += back,
                    100..140 => moved[1] += back,
                    _ => {}
                }
            }
        }
        assert!(moved[1] > 2.0 * moved[0] && moved[0] > 0.0, "{moved:?}");
    }

    #[test]
    fn stroke_ends_are_shaped_and_differ_stroke_by_stroke() {
        // Where each row of the flat brush's stroke ends at the lifting end (last pixel more than
        // half covered), over the rows within the half width less 2 px.
        let ends = |marks: Marks| -> Vec<usize> {
            let c = painted_with(&flat_brush(), &[marked(marks, 0.0, 0.0)]);
            (30..51)
                .map(|y| (0..160).rev().find(|&x| c.color[y * 160 + x].x > 0.5).unwrap_or(0))
                .collect()
        };
        let square = ends(Marks::NONE);
        assert!(square.iter().all(|&x| x == square[0]), "{square:?}");
        let mut s = Stream::new(3);
        let shapes: Vec<Vec<usize>> = (0..4).map(|_| ends(Marks::draw(&mut s))).collect();
        for shape in &shapes {
            let (lo, hi) = (shape.iter().min().unwrap(), shape.iter().max().unwrap());
            // Cut back by at least a quarter of the half width somewhere.
            assert!(hi - lo >= 3, "{shape:?}");
        }
        assert!(shapes.windows(2).all(|w| w[0] != w[1]), "{shapes:?}");
    }

    /// A horizontal stroke across a 60 × 20 canvas at row 10, at `depth` on `part`.
    fn across(depth: f32, part: u32, color: Vec3, id: u32) -> ScreenStroke {
        ScreenStroke {
            depths: [depth; MAX_POINTS],
            part,
            margin: 0.1,
            part_margin: 0.1,
            ..stroke(&[Vec2::new(2.0, 10.0), Vec2::new(58.0, 10.0)], 6.0, color, 0.0, id)
        }
    }

    fn paint_all(strokes: &[ScreenStroke], canvas: &mut Canvas) {
        let flat = Brush::from_opacity("flat", 8, 8, vec![1.0; 64]);
        Painter::new(&[flat]).paint(strokes, canvas, &mut PaintScratch::default());
    }

    #[test]
    fn nearer_paint_of_the_same_part_stays_on_top_in_either_order() {
        let (near, far) = (across(1.0, 1, Vec3::X, 1), across(1.5, 1, Vec3::Y, 2));
        for order in [[near, far], [far, near]] {
            let mut c = blank(60, 20);
            paint_all(&order, &mut c);
            assert_eq!(c.stroke_id[10 * 60 + 30], 1);
            assert!(c.color[10 * 60 + 30].x > 0.9, "{}", c.color[10 * 60 + 30]);
        }
        // Another part's paint is layered by the painting order: the later stroke is on top.
        let other = across(1.5, 2, Vec3::Y, 2);
        let mut c = blank(60, 20);
        paint_all(&[near, other], &mut c);
        assert_eq!(c.stroke_id[10 * 60 + 30], 2);
    }

    #[test]
    fn a_stroke_behind_paint_fades_over_its_margin() {
        // Full up to one margin (0.1) behind, none past two, linear between.
        let coverage = |behind: f32| {
            let mut c = blank(60, 20);
            paint_all(
                &[across(1.0, 1, Vec3::X, 1), across(1.0 + behind, 1, Vec3::Y, 2)],
                &mut c,
            );
            // Green at opacity 0.9 × coverage over red (0.95, 0.05, 0.05).
            (c.color[10 * 60 + 30].y - 0.05) / (0.95 * 0.9)
        };
        let near = |a: f32, b: f32| (a - b).abs() < 1e-3;
        assert!(
            near(coverage(0.05), 1.0) && near(coverage(0.1), 1.0),
            "{}",
            coverage(0.1)
        );
        assert!(near(coverage(0.15), 0.5), "{}", coverage(0.15));
        assert!(near(coverage(0.25), 0.0), "{}", coverage(0.25));
    }

    #[test]
    fn a_stroke_behind_the_surface_seen_paints_only_where_it_is_in_front() {
        // The left half of the canvas sees a surface of part 1 at depth 1, the right half none.
        let mut c = blank(60, 20);
        for (i, (d, p)) in c.surface_depth.iter_mut().zip(&mut c.surface_part).enumerate() {
            if i % 60 < 30 {
                (*d, *p) = (1.0, 1.0);
            }
        }
        c.paint_depth.clone_from(&c.surface_depth);
        c.paint_part.clone_from(&c.surface_part);
        for part in [1, 2] {
            let mut c = c.clone();
            paint_all(&[across(2.0, part, Vec3::Y, 1)], &mut c);
            let row = &c.stroke_id[10 * 60..11 * 60];
            assert!(row[5..29].iter().all(|&i| i == 0), "part {part}: {row:?}");
            assert!(row[31..55].iter().all(|&i| i == 1), "part {part}: {row:?}");
        }
    }

    /// A far quad (part 1 as the view numbers it) filling a 64 × 48 view at depth 10 and a near
    /// one (part 2) at depth 9.5 over its left half, its right edge slanted 1 in 8 from the
    /// vertical; the view traced through them.
    pub(crate) fn occluded_view() -> SurfaceView {
        use crate::camera::Camera;
        use crate::surface::geometry::{MeshData, Part, Surface, Vertices};
        use crate::surface::trace::Tracer;
        let part = |name: &str| Part {
            name: name.into(),
            base_color: Vec3::ONE,
            texture: None,
        };
        let mut m = MeshData::new(vec![part("far"), part("near")]);
        let far = [[-9.0, -9.0, 0.0], [9.0, -9.0, 0.0], [9.0, 9.0, 0.0], [-9.0, 9.0, 0.0]].map(Vec3::from);
        m.append(0, Vertices::new(&far), [[0, 1, 2], [0, 2, 3]]);
        let near = [[-9.0, -9.0, 0.5], [0.5, -9.0, 0.5], [-0.5, 9.0, 0.5], [-9.0, 9.0, 0.5]].map(Vec3::from);
        m.append(1, Vertices::new(&near), [[0, 1, 2], [0, 2, 3]]);
        let surface = Surface::assemble(vec![("quads".into(), glam::Mat4::IDENTITY, m)]);
        let camera = Camera {
            eye: Vec3::new(0.0, 0.0, 10.0),
            target: Vec3::ZERO,
            up: Vec3::Y,
            fov_y: 0.4,
            width: 64,
            height: 48,
        };
        let mut view = SurfaceView::default();
        view.trace(&surface, &Tracer::new(&surface), &camera);
        view
    }

    #[test]
    fn a_stroke_clipped_by_an_occluder_covers_the_border_pixels_in_part() {
        let view = occluded_view();
        assert!(!view.fringe.is_empty());
        let mut c = Canvas::default();
        c.prime(Vec3::ZERO, 0.0, &view, &vec![Vec3::ZERO; 64 * 48]);
        // An opaque green stroke on the far quad, across the whole view, under the near quad's edge.
        let mut s = across(10.0, 1, Vec3::Y, 1);
        (s.path[0], s.path[1], s.half_width, s.opacity) = (Vec2::new(-4.0, 24.0), Vec2::new(68.0, 24.0), 20.0, 1.0);
        paint_all(&[s], &mut c);
        let (mut fractional, mut rows) = (0, 0);
        for y in 8..40 {
            let row: Vec<f32> = (0..64).map(|x| c.color[y * 64 + x].y).collect();
            // Hidden under the near quad on the left, painted in full on the right, and rising
            // monotonically between.
            assert!(
                row[..20].iter().all(|&g| g < 1e-3) && row[44..].iter().all(|&g| g > 0.999),
                "{row:?}"
            );
            assert!(row.windows(2).all(|p| p[1] >= p[0] - 1e-6), "{row:?}");
            fractional += row.iter().filter(|&&g| g > 0.1 && g < 0.9).count();
            rows += 1;
        }
        // A hard clip at pixel centres leaves no pixel in part; a 1-in-8 slant through four
        // sub-pixel samples leaves one in most rows.
        assert!(
            fractional * 4 >= rows * 3,
            "{fractional} pixels in part over {rows} rows"
        );
    }

    #[test]
    fn four_samples_that_agree_paint_as_one() {
        let view = occluded_view();
        let mut c = Canvas::default();
        c.prime(Vec3::ZERO, 0.0, &view, &vec![Vec3::splat(0.3); 64 * 48]);
        c.fringe.clear();
        let mut everywhere = c.clone();
        everywhere.fringe = (0..64 * 48)
            .map(|pixel| Fringe {
                pixel,
                depth: [view.depth[pixel as usize]; 4],
                part: [view.part[pixel as usize]; 4],
            })
            .collect();
        let mut s = Stream::new(3);
        let strokes: Vec<ScreenStroke> = (0..60)
            .map(|i| ScreenStroke {
                depths: [9.4 + 0.7 * s.f32(); MAX_POINTS],
                part: 1 + i % 2,
                margin: 0.1,
                part_margin: 0.05,
                ..stroke(
                    &polyline(&mut s).iter().map(|p| *p * 0.6).collect::<Vec<_>>(),
                    2.0 + 4.0 * s.f32(),
                    Vec3::new(s.f32(), s.f32(), s.f32()),
                    0.0,
                    i + 1,
                )
            })
            .collect();
        paint_all(&strokes, &mut c);
        assert!(c.stroke_id.iter().filter(|&&i| i != 0).count() > 500);
        paint_all(&strokes, &mut everywhere);
        assert!(
            c.color == everywhere.color && c.height_map == everywhere.height_map && c.stroke_id == everywhere.stroke_id
        );
    }

    #[cfg(target_arch = "x86_64")]
    #[test]
    fn portable_and_avx2_builds_paint_the_same_bytes() {
        if !matches!(Isa::detect(), Isa::Avx2) {
            return;
        }
        let brushes = [BrushLevels::new(&Brush::generated(
            crate::paint::brush::BrushKind::General,
            1,
        ))];
        let mut s = Stream::new(5);
        let strokes: Vec<ScreenStroke> = (0..400)
            .map(|i| {
                let pts: Vec<Vec2> = polyline(&mut s).iter().map(|p| *p * 1.3).collect();
                let color = Vec3::new(s.f32(), s.f32(), s.f32());
                let mut painted = stroke(
                    &pts,
                    1.0 + 7.0 * s.f32(),
                    color,
                    if i % 3 == 0 { s.f32() } else { 0.0 },
                    i + 1,
                );
                // Depths, parts and margins that make the depth test cut and fade.
                painted.depths = std::array::from_fn(|_| 1.0 + 0.2 * s.f32());
                (painted.part, painted.margin, painted.part_margin) = (1 + i % 2, 0.05, 0.02);
                // Furrows, shaped ends, runout and pickup on most.
                if i % 4 != 0 {
                    (painted.marks, painted.runout, painted.pickup) = (Marks::draw(&mut s), 0.6 * s.f32(), s.f32());
                }
                painted
            })
            .collect();
        let mut surface = blank(150, 130);
        for (k, (d, p)) in surface
            .surface_depth
            .iter_mut()
            .zip(&mut surface.surface_part)
            .enumerate()
        {
            (*d, *p) = (1.0 + 0.001 * (k % 150) as f32, (1 + k / 150 % 2) as f32);
        }
        surface.paint_depth.clone_from(&surface.surface_depth);
        surface.paint_part.clone_from(&surface.surface_part);
        // Every seventh pixel a border pixel with samples on either part.
        surface.fringe = (0..150 * 130)
            .step_by(7)
            .map(|pixel| Fringe {
                pixel,
                depth: std::array::from_fn(|_| 1.0 + 0.2 * s.f32()),
                part: std::array::from_fn(|k| 1 + (pixel + k as u32) % 2),
            })
            .collect();
        let (mut plain, mut avx2) = (surface.clone(), surface);
        paint_with(
            Isa::Portable,
            &strokes,
            &brushes,
            &mut plain,
            &mut PaintScratch::default(),
        );
        paint_with(Isa::Avx2, &strokes, &brushes, &mut avx2, &mut PaintScratch::default());
        let bits = |c: &Canvas| {
            let colors = c.color.iter().flat_map(|v| v.to_array()).map(f32::to_bits);
            let heights = c.height_map.iter().map(|h| h.to_bits());
            let tops = c
                .paint_depth
                .iter()
                .chain(&c.paint_part)
                .chain(&c.paint_alpha)
                .map(|d| d.to_bits());
            colors
                .chain(heights)
                .chain(tops)
                .chain(c.stroke_id.iter().copied())
                .collect::<Vec<u32>>()
        };
        assert!(
            plain.stroke_id.iter().filter(|&&i| i != 0).count() > 5000,
            "too little painted: {}",
            plain.stroke_id.iter().filter(|&&i| i != 0).count()
        );
        let (bp, ba) = (bits(&plain), bits(&avx2));
        let first = bp.iter().zip(&ba).position(|(a, b)| a != b);
        assert!(first.is_none(), "the two builds differ at {first:?} of {}", bp.len());
    }
}
