//! A stroke prepared for the tile painter: its centre line as segments with their reciprocals,
//! and the constants each pixel it covers needs.

use glam::Vec2;

use super::LANE_OFFSETS;
use crate::paint::brush::{HEIGHT_RANGE, dry_response};
use crate::paint::lanes::{Lanes, Order};
use crate::paint::stroke::MAX_POINTS;
use crate::paint::view::ScreenStroke;

/// A stroke ready to sweep across a tile: its centre line as segments, and its constants per pixel.
pub(super) struct Sweep {
    segments: [Segment; MAX_POINTS - 1],
    n: usize,
    pub(super) inv_len: f32,
    pub(super) inv_wid: f32,
    half_width: f32,
    pub(super) half_width2: f32,
    /// A dry brush deposits only where the profile is strong: on the bristles, in broken streaks.
    /// Paint is (profile − floor) · gain, at least 0; floor 0 and gain 1 when loaded.
    pub(super) dry_floor: f32,
    pub(super) dry_gain: f32,
    /// Paint units of a white pixel of the brush's height profile: the stroke's thickness times
    /// [`HEIGHT_RANGE`].
    pub(super) height_scale: f32,
    pub(super) inv_margin: f32,
    pub(super) inv_part_margin: f32,
    /// Length of the centre line, pixels.
    pub(super) total: f32,
    /// The stroke's furrows across and clumps along ([`Marks`](crate::paint::marks::Marks)).
    pub(super) furrows: f32,
    pub(super) slant: f32,
    pub(super) phase: f32,
    pub(super) clumps: f32,
    /// How far the furrows show: 0 where a furrow is 1.25 px across or finer (it would alias into
    /// noise that crawls as the stroke moves), 1 from 2.5 px.
    pub(super) furrow_show: f32,
    /// How far the chatter along the stroke shows, as `furrow_show` for its pulses' spacing.
    pub(super) chatter_show: f32,
    /// The ends' cut-backs from square, pixels ([`Marks::lift`](crate::paint::marks::Marks::lift)); the ragged ones fade with
    /// the furrows, which they follow.
    pub(super) lift_round: f32,
    pub(super) lift_point: f32,
    pub(super) lift_ragged: f32,
    pub(super) land_round: f32,
    pub(super) land_ragged: f32,
    /// Over the last two thirds the dry floor rises by this and the paint laid falls by
    /// `runout_thin` ([`RUNOUT_FLOOR`], [`RUNOUT_THIN`] times the stroke's runout).
    pub(super) runout_floor: f32,
    pub(super) runout_thin: f32,
    pub(super) pickup: f32,
}

/// At full runout, how far the dry floor rises over a stroke's last third, and how far its paint
/// stands lower there: with the breaks the floor opens, the last third's height falls by about
/// the runout. Thinning its opacity too blurred neighbouring strokes together (the default
/// portrait's value step fell below the paintings' 0.046).
const RUNOUT_FLOOR: f32 = 0.4;
const RUNOUT_THIN: f32 = 0.8;

/// One segment of a centre line: ends, unit direction and its reciprocals, length and arc length
/// at its start, pixels; camera depth at `a` and its change per pixel along.
#[derive(Clone, Copy, Default)]
struct Segment {
    a: Vec2,
    b: Vec2,
    dir: Vec2,
    inv_dir: Vec2,
    len: f32,
    start: f32,
    depth: f32,
    depth_slope: f32,
}

impl Sweep {
    /// `None` for a stroke of no length.
    pub(super) fn new(s: &ScreenStroke) -> Option<Sweep> {
        let pts = s.points();
        let n = pts.len() - 1;
        let mut segments = [Segment::default(); MAX_POINTS - 1];
        let mut total = 0.0;
        for (k, seg) in segments[..n].iter_mut().enumerate() {
            let d = pts[k + 1] - pts[k];
            let len = d.length();
            let dir = if len > 0.0 { d / len } else { Vec2::X };
            let (da, db) = (s.depths[k], s.depths[k + 1]);
            *seg = Segment {
                a: pts[k],
                b: pts[k + 1],
                dir,
                inv_dir: dir.recip(),
                len,
                start: total,
                depth: da,
                depth_slope: if len > 0.0 { (db - da) / len } else { 0.0 },
            };
            total += len;
        }
        let (dry_floor, dry_gain) = dry_response(s.dry);
        let m = &s.marks;
        let hw = s.half_width;
        let furrow_show = if m.furrows > 0.0 {
            ((2.0 * hw / m.furrows - 1.25) / 1.25).clamp(0.0, 1.0)
        } else {
            0.0
        };
        (total > 0.0).then_some(Sweep {
            segments,
            n,
            inv_len: 1.0 / total,
            inv_wid: 0.5 / s.half_width,
            half_width: s.half_width,
            half_width2: s.half_width * s.half_width,
            dry_floor,
            dry_gain,
            height_scale: s.thickness * HEIGHT_RANGE,
            inv_margin: 1.0 / s.margin,
            inv_part_margin: 1.0 / s.part_margin,
            total,
            furrows: m.furrows,
            slant: m.slant,
            phase: m.phase,
            clumps: m.clumps,
            furrow_show,
            chatter_show: if m.clumps > 0.0 {
                ((total / m.clumps - 1.25) / 1.25).clamp(0.0, 1.0)
            } else {
                0.0
            },
            lift_round: m.lift.round * hw,
            lift_point: m.lift.point * hw,
            lift_ragged: m.lift.ragged * hw * furrow_show,
            land_round: m.land.round * hw,
            land_ragged: m.land.ragged * hw * furrow_show,
            runout_floor: s.runout * RUNOUT_FLOOR,
            runout_thin: s.runout * RUNOUT_THIN,
            pickup: s.pickup,
        })
    }

    /// The x range on the row at height `y` that the stroke can paint: the union of each segment's
    /// band and a disc at each inner joint, each convex, so a hull of their intervals. The ends take
    /// no disc: past them v leaves [0, 1] and nothing is painted (for a straight stroke discs would
    /// add a sixth of the span). Multiplies by the segment's reciprocals instead of dividing four
    /// times a row: the bench's one-core time against the plain loop is 1.30× with them and 1.45×
    /// with divisions (benches/paint.rs, a busy host). `None` when the row misses.
    #[inline(always)]
    pub(super) fn row_span(&self, y: f32) -> Option<(f32, f32)> {
        let r = self.half_width;
        let (mut lo, mut hi) = (f32::INFINITY, f32::NEG_INFINITY);
        let mut cover = |a: f32, b: f32| {
            if a <= b {
                lo = lo.min(a);
                hi = hi.max(b);
            }
        };
        for joint in &self.segments[1..self.n] {
            let dy = y - joint.a.y;
            if dy.abs() <= r {
                let h = (r * r - dy * dy).sqrt();
                cover(joint.a.x - h, joint.a.x + h);
            }
        }
        for seg in &self.segments[..self.n] {
            let (a, u) = (seg.a, seg.dir);
            let dy = y - a.y;
            if seg.len <= 0.0 || u.y.abs() < 1e-6 {
                // Horizontal: the band is the segment's own x range, if the row is within reach.
                if dy.abs() <= r {
                    cover(a.x.min(seg.b.x), a.x.max(seg.b.x));
                }
                continue;
            }
            // along(x) = u.x (x − a.x) + u.y dy ; across(x) = u.x dy − u.y (x − a.x): the band
            // |across| ≤ r and the extent 0 ≤ along ≤ len each bound x − a.x to an interval.
            let mut range = (f32::NEG_INFINITY, f32::INFINITY);
            let mut clamp = |k: f32, inv_k: f32, c: f32, lo_v: f32, hi_v: f32| {
                // k (x − a.x) + c within [lo_v, hi_v]
                if k.abs() < 1e-12 {
                    if c < lo_v || c > hi_v {
                        range = (1.0, 0.0);
                    }
                    return;
                }
                let (x1, x2) = ((lo_v - c) * inv_k, (hi_v - c) * inv_k);
                range = (range.0.max(x1.min(x2)), range.1.min(x1.max(x2)));
            };
            clamp(u.x, seg.inv_dir.x, u.y * dy, 0.0, seg.len);
            clamp(-u.y, -seg.inv_dir.y, u.x * dy, -r, r);
            cover(a.x + range.0, a.x + range.1);
        }
        (lo <= hi).then_some((lo, hi))
    }

    /// For the pixel centres `(x + lane, y)`: squared distance to the nearest point of the centre
    /// line, arc length there, signed distance across, and the stroke's depth there. The end
    /// segments extend past their ends so the brush's own ends shape the stroke's; the depth
    /// stays at theirs.
    #[inline(always)]
    pub(super) fn nearest<V: Lanes>(&self, x: f32, y: f32) -> (V, V, V, V) {
        let px = V::splat(x) + V::load(&LANE_OFFSETS);
        let (mut best, mut along, mut across) = (V::splat(f32::MAX), V::splat(0.0), V::splat(0.0));
        let mut depth = V::splat(0.0);
        for (k, seg) in self.segments[..self.n].iter().enumerate() {
            let (dx, dy) = (V::splat(seg.dir.x), V::splat(seg.dir.y));
            let (qx, qy) = (px - V::splat(seg.a.x), V::splat(y - seg.a.y));
            let mut t = qx * dx + qy * dy;
            if k > 0 {
                t = t.max(V::splat(0.0));
            }
            if k + 1 < self.n {
                t = t.min(V::splat(seg.len));
            }
            let (ex, ey) = (qx - dx * t, qy - dy * t);
            let d2 = ex * ex + ey * ey;
            let nearer = d2.compare(Order::Lt, best);
            best = V::select(nearer, d2, best);
            along = V::select(nearer, V::splat(seg.start) + t, along);
            across = V::select(nearer, dx * qy - dy * qx, across);
            let on_segment = t.max(V::splat(0.0)).min(V::splat(seg.len));
            depth = V::select(
                nearer,
                V::splat(seg.depth) + on_segment * V::splat(seg.depth_slope),
                depth,
            );
        }
        (best, along, across, depth)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::paint::compositor::tests::{polyline, stroke};
    use crate::paint::lanes::{LANES, Portable};
    use crate::rng::Stream;
    use glam::Vec3;

    #[test]
    fn row_spans_hold_every_pixel_the_sweep_can_paint() {
        let mut s = Stream::new(11);
        let mut checked = 0;
        for _ in 0..200 {
            let pts = polyline(&mut s);
            let r = 0.5 + 6.0 * s.f32();
            let Some(sweep) = Sweep::new(&stroke(&pts, r, Vec3::ONE, 0.0, 1)) else {
                continue;
            };
            for y in 0..100 {
                let yc = y as f32 + 0.5;
                let span = sweep.row_span(yc);
                for x0 in (0..100).step_by(LANES) {
                    let (d2, along, _, _) = sweep.nearest::<Portable>(x0 as f32 + 0.5, yc);
                    let (d2, along) = (d2.to_array(), along.to_array());
                    for l in 0..LANES {
                        let v = along[l] * sweep.inv_len;
                        if d2[l] > r * r || !(0.0..=1.0).contains(&v) {
                            continue;
                        }
                        let (x, px) = (x0 + l, x0 as f32 + 0.5 + l as f32);
                        let (lo, hi) = span.unwrap_or_else(|| panic!("row {y} missed pixel {x}"));
                        assert!(
                            px >= lo - 1e-3 && px <= hi + 1e-3,
                            "pixel {x},{y} outside span {lo}..{hi}"
                        );
                        checked += 1;
                    }
                }
            }
        }
        assert!(checked > 10_000, "{checked} pixels checked");
    }
}
