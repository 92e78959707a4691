//! The column grid that the elimination, the relaxation and the spacing measures query.
//!
//! In: points (finite coordinates) and optional per-point spacing scales. Out: [`Columns`], the
//! points sorted into a dense 2D grid of columns over the two widest axes of their bounding box,
//! each column sorted along the narrowest, as a struct of arrays in that order (the "slot"
//! order); range queries that find each pair once, from its first slot
//! ([`Columns::forward_runs`]); nearest-neighbour distances ([`Columns::all_nearest`]).
//!
//! A random memory access costs about 160 ns on the 2-core VM these figures come from, and that
//! decides the layout. Slots are in spatial order, so a pass over them reads memory coherently;
//! the coordinates are padded by `LANES`, so the pair kernel reads whole SSE registers. Callers
//! query every slot in slot order, so within a column a query's bounds in the neighbouring columns
//! only move forward: [`Columns::forward_runs`] walks the previous query's bounds on ([`Finger`])
//! rather than binary searching afresh: each step of a binary search is a dependent cache miss,
//! and in a sphere's tall rim columns those searches take 47% of a queue-driven elimination's
//! time. On the 1.75M-triangle head (2.5M candidates, 1M kept)
//! the walk brings the elimination's weights pass to 0.30 s from 0.37-0.41 s, and beats scanning
//! whole rows of columns. Cells twice the query range, so that a query reads 2 × 2 columns
//! instead of 3 × 3, change nothing measurable.

use glam::Vec3;
use rayon::prelude::*;

/// Kernel lane count (one SSE register, `glam::Vec4`).
pub(super) const LANES: usize = 4;
/// Slots per parallel task when the grid gathers coordinates.
const GATHER_CHUNK: usize = 4096;

/// Non-positive or non-finite scales are treated as nominal (1).
#[inline]
pub(super) fn sanitize_scale(s: f32) -> f32 {
    if s > 0.0 && s.is_finite() { s } else { 1.0 }
}

/// Candidates sorted into a dense 2D grid of columns over the two widest
/// bounding-box axes (`a`, `b`); each column sorted along the narrowest (`c`).
/// Struct of arrays in slot order.
pub(super) struct Columns {
    /// Columns along `a` and along `b`.
    pub(super) na: usize,
    pub(super) nb: usize,
    /// The grid's corner along `a` and `b`.
    origin: [f32; 2],
    /// The cell side and its inverse, in the points' units.
    inv_h: f32,
    h: f32,
    /// `start[col]..start[col + 1]` are the slots of column `col = b * na + a`.
    pub(super) start: Vec<u32>,
    /// Per slot coordinates along `a`, `b` and `c`, padded by `LANES` slots (NaN along `a`).
    pub(super) xa: Vec<f32>,
    pub(super) xb: Vec<f32>,
    pub(super) xc: Vec<f32>,
    /// Per slot scale (empty without a scale field).
    pub(super) scale: Vec<f32>,
    /// Per slot: index of the candidate in the caller's order.
    pub(super) order: Vec<u32>,
}

/// Columns of the 3 x 3 around a slot's that come after it in slot order (its own, the next in
/// its row, and the three of the next row).
const FORWARD_COLUMNS: usize = 5;

/// Column bounds of the previous query, reused by the next one.
pub(super) struct Finger {
    center: usize,
    n: usize,
    runs: [(u32, u32); FORWARD_COLUMNS],
    /// Column of each run.
    col: [u32; FORWARD_COLUMNS],
}

impl Finger {
    pub(super) fn new() -> Self {
        Finger {
            center: usize::MAX,
            n: 0,
            runs: [(0, 0); FORWARD_COLUMNS],
            col: [u32::MAX; FORWARD_COLUMNS],
        }
    }
}

impl Columns {
    /// Builds the grid with cells no smaller than `min_cell` and at most about
    /// `max_cols` columns (cells grow if needed: correctness only needs
    /// cell >= query range).
    pub(super) fn build(points: &[Vec3], scale: Option<&[f32]>, min_cell: f32, max_cols: usize) -> Self {
        let (lo, hi) = points
            .par_iter()
            .fold(
                || (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
                |(lo, hi), p| (lo.min(*p), hi.max(*p)),
            )
            .reduce(
                || (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
                |(l0, h0), (l1, h1)| (l0.min(l1), h0.max(h1)),
            );
        let ext = (hi - lo).max(Vec3::ZERO);
        // The narrowest axis becomes the sorted column axis (a plane z = 0
        // gives one cell per column).
        let c_axis = if ext.x < ext.y && ext.x < ext.z {
            0
        } else if ext.y < ext.z {
            1
        } else {
            2
        };
        let (a_axis, b_axis) = match c_axis {
            0 => (1, 2),
            1 => (0, 2),
            _ => (0, 1),
        };
        let (ea, eb) = (ext[a_axis] as f64, ext[b_axis] as f64);
        let cap = max_cols.max(1) as f64;
        let mut h = (min_cell as f64)
            .max((ea * eb / cap).sqrt())
            .max(ea / cap)
            .max(eb / cap);
        if !(h > 0.0 && h.is_finite()) {
            h = 1.0;
        }
        let na = ((ea / h) as usize).saturating_add(1).max(1);
        let nb = ((eb / h) as usize).saturating_add(1).max(1);
        let h = h as f32;
        let inv_h = 1.0 / h;
        let origin = [lo[a_axis], lo[b_axis]];
        let ncols = na * nb;

        let cell = |v: f32, o: f32, n: usize| (((v - o) * inv_h) as usize).min(n - 1);
        let col_of: Vec<u32> = points
            .par_iter()
            .map(|p| (cell(p[b_axis], origin[1], nb) * na + cell(p[a_axis], origin[0], na)) as u32)
            .collect();

        // Counting sort by column, then each column sorted along c (ties by index, so the layout
        // is unique). Done in parts of whole columns: each part reads every point's column but
        // writes only its own slots, so the parts run in parallel, and any split gives the same
        // layout.
        let mut start = vec![0u32; ncols + 1];
        for &c in &col_of {
            start[c as usize + 1] += 1;
        }
        for i in 0..ncols {
            start[i + 1] += start[i];
        }
        let m = points.len();
        let parts = rayon::current_num_threads().clamp(1, 64);
        let mut sorted: Vec<(f32, u32)> = vec![(0.0, 0); m];
        let mut pieces = Vec::with_capacity(parts);
        let (mut rest, mut col0) = (&mut sorted[..], 0);
        for p in 1..=parts {
            let col1 = if p == parts {
                ncols
            } else {
                start
                    .partition_point(|&s| (s as usize) < p * m / parts)
                    .clamp(col0, ncols)
            };
            let (own, tail) = rest.split_at_mut((start[col1] - start[col0]) as usize);
            pieces.push((col0..col1, own));
            (rest, col0) = (tail, col1);
        }
        pieces.into_par_iter().for_each(|(cols, own)| {
            let base = start[cols.start];
            let mut cursor: Vec<u32> = start[cols.clone()].iter().map(|&s| s - base).collect();
            for (i, &c) in col_of.iter().enumerate() {
                if cols.contains(&(c as usize)) {
                    let slot = &mut cursor[c as usize - cols.start];
                    own[*slot as usize] = (points[i][c_axis], i as u32);
                    *slot += 1;
                }
            }
            for col in cols {
                let seg = &mut own[(start[col] - base) as usize..(start[col + 1] - base) as usize];
                if seg.len() > 1 {
                    seg.sort_unstable_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)));
                }
            }
        });
        drop(col_of);

        // Coordinate arrays carry LANES padding slots (NaN: never inside) so the kernels always
        // read whole blocks.
        let mut order = vec![0u32; m];
        let (mut xa, mut xb, mut xc) = (vec![f32::NAN; m + LANES], vec![0.0; m + LANES], vec![0.0; m + LANES]);
        order
            .par_chunks_mut(GATHER_CHUNK)
            .zip(xa.par_chunks_mut(GATHER_CHUNK))
            .zip(xb.par_chunks_mut(GATHER_CHUNK))
            .zip(xc.par_chunks_mut(GATHER_CHUNK))
            .zip(sorted.par_chunks(GATHER_CHUNK))
            .for_each(|((((order, xa), xb), xc), sorted)| {
                for (k, &(_, i)) in sorted.iter().enumerate() {
                    let p = points[i as usize];
                    (order[k], xa[k], xb[k], xc[k]) = (i, p[a_axis], p[b_axis], p[c_axis]);
                }
            });
        drop(sorted);
        let scale: Vec<f32> = scale.map_or(Vec::new(), |s| {
            let mut v: Vec<f32> = order.par_iter().map(|&i| sanitize_scale(s[i as usize])).collect();
            v.resize(order.len() + LANES, 1.0);
            v
        });
        Columns {
            na,
            nb,
            origin,
            inv_h,
            h,
            start,
            xa,
            xb,
            xc,
            scale,
            order,
        }
    }

    #[inline(always)]
    pub(super) fn point(&self, i: usize) -> [f32; 3] {
        [self.xa[i], self.xb[i], self.xc[i]]
    }

    /// The column slot `j` lies in.
    #[inline(always)]
    pub(super) fn column_of(&self, j: usize) -> usize {
        let (a, b) = self.cell_of(&self.point(j));
        b * self.na + a
    }

    #[inline(always)]
    fn cell_of(&self, p: &[f32; 3]) -> (usize, usize) {
        let a = (((p[0] - self.origin[0]) * self.inv_h) as usize).min(self.na - 1);
        let b = (((p[1] - self.origin[1]) * self.inv_h) as usize).min(self.nb - 1);
        (a, b)
    }

    /// Slot runs holding every slot after `j` (in slot order) within `range` (<= `h`) of it: the
    /// rest of its own column up to `range` along `c`, and the part within `range` along `c` of
    /// the columns after its own among the 3 x 3 around it (the next in its row, the three of the
    /// next row). So every pair is found once, from its first slot. Callers query every slot in
    /// slot order, so within a column `c` only grows: the previous query's bounds (`f`) then only
    /// move forward, and walking them costs in all no more than one pass over each neighbouring
    /// column; a new column starts from binary searches.
    #[inline(always)]
    pub(super) fn forward_runs<'f>(&self, j: usize, range: f32, f: &'f mut Finger) -> &'f [(u32, u32)] {
        let p = self.point(j);
        let (ca, cb) = self.cell_of(&p);
        let center = cb * self.na + ca;
        let (clo, chi) = (p[2] - range, p[2] + range);
        let c = &self.xc[..];
        if center == f.center {
            // The own column's run starts right after `j` (its column is sorted along `c`).
            f.runs[0].0 = j as u32 + 1;
            for k in 0..f.n {
                let e = self.start[f.col[k] as usize + 1] as usize;
                let (mut lo, mut hi) = (f.runs[k].0 as usize, f.runs[k].1 as usize);
                while lo < e && c[lo] < clo {
                    lo += 1;
                }
                hi = hi.max(lo);
                while hi < e && c[hi] <= chi {
                    hi += 1;
                }
                f.runs[k] = (lo as u32, hi as u32);
            }
            return &f.runs[..f.n];
        }
        let e = self.start[center + 1] as usize;
        f.runs[0] = (
            j as u32 + 1,
            (j + 1 + c[j + 1..e].partition_point(|&v| v <= chi)) as u32,
        );
        f.col[0] = center as u32;
        let mut k = 1;
        let row_next = (ca + 1 < self.na).then_some((cb, ca + 1));
        let next_row =
            (cb + 1 < self.nb).then(|| (ca.saturating_sub(1)..=(ca + 1).min(self.na - 1)).map(|a| (cb + 1, a)));
        for (b, a) in row_next.into_iter().chain(next_row.into_iter().flatten()) {
            let col = b * self.na + a;
            let (s, e) = (self.start[col] as usize, self.start[col + 1] as usize);
            let lo = s + c[s..e].partition_point(|&v| v < clo);
            let hi = lo + c[lo..e].partition_point(|&v| v <= chi);
            f.runs[k] = (lo as u32, hi as u32);
            f.col[k] = col as u32;
            k += 1;
        }
        f.center = center;
        f.n = k;
        &f.runs[..k]
    }

    /// Distance from slot `i` to its nearest other slot (infinite if alone),
    /// by rings of columns of growing radius.
    fn nearest(&self, i: usize) -> f32 {
        let p = self.point(i);
        let (ca, cb) = self.cell_of(&p);
        let mut best2 = f32::INFINITY;
        let kmax = self.na.max(self.nb);
        for k in 0..=kmax {
            let ring_b0 = cb as isize - k as isize;
            let ring_b1 = cb as isize + k as isize;
            for b in ring_b0.max(0)..=ring_b1.min(self.nb as isize - 1) {
                let on_edge = b == ring_b0 || b == ring_b1;
                let step = if on_edge { 1 } else { 2 * k.max(1) };
                let mut a = ca as isize - k as isize;
                while a <= ca as isize + k as isize {
                    if a >= 0 && a < self.na as isize {
                        let col = b as usize * self.na + a as usize;
                        self.nearest_in_column(i, &p, col, &mut best2);
                    }
                    a += step as isize;
                }
            }
            let reach = k as f32 * self.h;
            if best2 <= reach * reach {
                break;
            }
        }
        best2.sqrt()
    }

    fn nearest_in_column(&self, i: usize, p: &[f32; 3], col: usize, best2: &mut f32) {
        let s = self.start[col] as usize;
        let e = self.start[col + 1] as usize;
        let mid = s + self.xc[s..e].partition_point(|&v| v < p[2]);
        let consider = |k: usize, best2: &mut f32| {
            let d2 = dist2(p, &self.point(k));
            if k != i && d2 < *best2 {
                *best2 = d2;
            }
        };
        for k in mid..e {
            let dc = self.xc[k] - p[2];
            if dc * dc > *best2 {
                break;
            }
            consider(k, best2);
        }
        for k in (s..mid).rev() {
            let dc = p[2] - self.xc[k];
            if dc * dc > *best2 {
                break;
            }
            consider(k, best2);
        }
    }

    /// Nearest-neighbour distance of every point, in slot order.
    pub(super) fn all_nearest(&self) -> Vec<f32> {
        (0..self.order.len())
            .into_par_iter()
            .with_min_len(1024)
            .map(|i| self.nearest(i))
            .collect()
    }
}

#[inline(always)]
fn dist2(p: &[f32; 3], q: &[f32; 3]) -> f32 {
    let dx = q[0] - p[0];
    let dy = q[1] - p[1];
    let dz = q[2] - p[2];
    dx * dx + dy * dy + dz * dz
}

/// Grid for statistics: cells sized so that a column holds a few points.
pub(super) fn stats_grid(points: &[Vec3], scale: Option<&[f32]>) -> Columns {
    Columns::build(points, scale, 0.0, points.len() / 4 + 1)
}
