//! Blue-noise (Poisson-disk) subsets of surface samples by weighted sample elimination.
//!
//! Implements Cem Yuksel, "Sample Elimination for Generating Poisson Disk Sample
//! Sets", Computer Graphics Forum 34(2), Eurographics 2015. From `M` candidates
//! (3-5x the target, spread by area over a mesh) the candidate of largest weight
//! `w_i = sum_j (1 - d^_ij / d_max)^alpha` is removed until `N = target` remain,
//! with `alpha = 8`, `d_max = 2 r_max`, `r_max = sqrt(A / (2 sqrt(3) N))` (the 2D
//! disk radius: the samples lie on a surface of area `A`) and the paper's weight
//! limiting `d^_ij = max(d_ij, d_min)`, `d_min = d_max * beta * (1 - (N/M)^gamma)`,
//! `beta = 0.65`, `gamma = 1.5` (the formula of Yuksel's cySampleElim.h).
//! Distances are Euclidean in 3D, so thin or touching parts keep their spacing.
//! With per-candidate scales `s_i`, a pair uses `d_max_ij = r_max (s_i + s_j)`.
//! [`relax`] then pushes the closest pairs of the result apart, which elimination
//! alone cannot do (it only removes points).
//!
//! The timings below are from the sessions that tuned the sweep, with 4 candidates
//! per point; the seeding now uses 2.5 (see `seed`). Speed, 1M kept of 4M uniform
//! candidates on a unit sphere, release build, 2-core dev VM (another job often
//! running beside), medians: **2.1 s** (grid
//! build 0.16 s, initial weights 0.27 s on 2 threads, elimination 1.7 s
//! single-threaded); a 1x1 plane 1.1 s; 100k of 400k 0.21 s. The sweep now runs
//! stripes of rows in parallel (see `run`); on the 1.75M-triangle head with the
//! VM's second core mostly taken by other jobs it measured 4.5 s with 2 threads
//! against 5.6 s with 1 (grid 0.3 s, weights 1.1 s, sweep 3.1 s), relaxation
//! another 1.3 s. This misses the 1 s goal. On this VM a random memory access costs ~160 ns, which
//! decided most of the design. Each row below was measured on the sphere job:
//! * lazy bucket queue (f32-bit keys, 10 mantissa bits) over a column grid:
//!   11.2 s, 13.9M pops; binary search in the sphere's tall rim columns was
//!   47% of it (one dependent cache miss per step);
//! * *threshold sweeps in memory order* instead of any queue (see `run`:
//!   removing any local maximum commutes with removing the global one):
//!   5.5 s in its first form, with the same output as the exact heap;
//! * struct-of-arrays, branchless masked kernels, and "finger" searches
//!   (a query reuses the previous query's column bounds): 4.2-5 s (too noisy
//!   to rank); the 8-lane scalar loops never vectorised;
//! * explicit SSE via `glam::Vec4` (4 lanes): 3.6 s;
//! * scanning whole rows of 3 columns up to 160 points (whole columns up to
//!   48) rather than searching along `c`: 2.3 s (24/12: 3.4 s; 96/32: 2.5 s);
//!   no longer so since the sweep stopped querying the grid (below);
//! * level step 2^-1/4, coarsened to 1/2 while candidates are few: best of
//!   those tried (2^-1/2: 3.1 s, 2^-1/8: 2.6 s, no coarsening: 2.5 s);
//! * a 3-stage software prefetch along the candidate list: no gain (2.25 s vs
//!   2.12 s without), removed.
//!
//! * sweeping each stripe until it settles before the next round: no gain
//!   within the noise, not kept.
//!
//! Interaction lists (figures on the 1.75M-triangle head, 2.5M candidates, 1M
//! kept): the initial weights pass keeps each candidate's interacting pairs with their
//! weights (`Interactions`, ~9 per candidate, 8 bytes each), so a removal
//! and a local-maximum test read one short list instead of querying the grid:
//! sweep 0.68-0.71 s -> 0.25-0.29 s, weights pass 0.28 s -> 0.37-0.41 s. The
//! queries of that pass go in slot order, so within a column each
//! neighbouring column's bounds only move forward: walking them (one pass per
//! neighbour column in all) instead of searching both ways brought the pass
//! to 0.30 s, and beats scanning whole rows. Levels after a full scan look
//! only at the slots that scan found above half its threshold (weights only
//! fall): sweep 0.30 -> 0.25 s (best of 6). Tried there and not kept: cells
//! twice the range, so that a query reads 2 x 2 columns instead of 3 x 3 (no
//! change); each stripe's level list sorted by weight, heaviest first (28%
//! fewer examinations, but slower: the lists are then read out of order);
//! level step 2^-1/8 or 2^-1/2 (no gain); packing pairs through a small
//! buffer instead of writing whole blocks (10-20% slower).
//!
//! Pairs once (figures on the 1.13M-triangle head, 2.5M candidates, 1M kept,
//! medians of interleaved runs): each pair is computed once, from its first slot, which
//! queries only the 5 columns after its own (`Columns::forward_runs`); the
//! later slot's copy is read off two windows of source slots branch-free
//! (`Interactions::before`): weights pass 0.29-0.32 -> 0.22-0.23 s. Reading
//! the two lists of a slot as two slices cost the relaxation 10%, so it merges
//! them (`Neighbours`). The sweep picks a level's slots and refreshes the
//! pending set in one branch-free pass, and a level whose threshold is raised
//! re-filters its own list: 0.27-0.30 -> 0.20-0.21 s (the rayon filter-collects
//! it replaced took a third of the sweep).
//!
//! Initial weights are computed in parallel (rayon), each one a fixed-order
//! sum, and the sweep's stripes are fixed by the grid, so results do not depend
//! on the thread count.

use std::sync::atomic::{AtomicBool, AtomicU32, Ordering};

use glam::{BVec4A, Vec3, Vec4};
use rayon::prelude::*;

/// Yuksel's weight-limiting parameters (paper §3.2).
const BETA: f64 = 0.65;
const GAMMA: f64 = 1.5;

/// Kernel lane count (one SSE register, `glam::Vec4`).
const LANES: usize = 4;
/// Slots per parallel task when the grid gathers coordinates.
const GATHER_CHUNK: usize = 4096;
/// Bound of a full scan for the sweep's coming levels, relative to the level that made it.
const LOOKAHEAD: f32 = 0.5;
/// Rows of columns per stripe of the parallel sweep (at least 2, so that stripes two apart
/// never touch the same slot).
const STRIPE_ROWS: usize = 2;
/// Threshold ratio between successive sweep levels (2^-1/4).
const LEVEL_STEP: f32 = 0.840_896_4;
/// Coarsest level step (used while candidates are few).
const COARSE_STEP: f32 = 0.5;
/// Finest level step before the exact endgame takes over.
const MIN_LEVEL_GAP: f32 = 1e-3;

/// Non-positive or non-finite scales are treated as nominal (1).
#[inline]
fn sanitize_scale(s: f32) -> f32 {
    if s > 0.0 && s.is_finite() { s } else { 1.0 }
}

/// Candidates sorted into a dense 2D grid of columns over the two widest
/// bounding-box axes (`a`, `b`); each column sorted along the narrowest (`c`).
/// Struct of arrays in slot order.
struct Columns {
    na: usize,
    nb: usize,
    origin: [f32; 2],
    inv_h: f32,
    h: f32,
    /// `start[col]..start[col + 1]` are the slots of column `col = b * na + a`.
    start: Vec<u32>,
    /// Per slot coordinates.
    xa: Vec<f32>,
    xb: Vec<f32>,
    xc: Vec<f32>,
    /// Per slot scale (empty without a scale field).
    scale: Vec<f32>,
    /// Per slot: index of the candidate in the caller's order.
    order: Vec<u32>,
}

/// Columns of the 3 x 3 around a slot's that come after it in slot order (its own, the next in
/// its row, and the three of the next row).
const FORWARD_COLUMNS: usize = 5;

/// Column bounds of the previous query, reused by the next one.
struct Finger {
    center: usize,
    n: usize,
    runs: [(u32, u32); FORWARD_COLUMNS],
    /// Column of each run.
    col: [u32; FORWARD_COLUMNS],
}

impl Finger {
    fn new() -> Self {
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
    fn build(points: &[Vec3], scale: Option<&[f32]>, min_cell: f32, max_cols: usize) -> Self {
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
    fn point(&self, i: usize) -> [f32; 3] {
        [self.xa[i], self.xb[i], self.xc[i]]
    }

    /// The column slot `j` lies in.
    #[inline(always)]
    fn column_of(&self, j: usize) -> usize {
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
    fn forward_runs<'f>(&self, j: usize, range: f32, f: &'f mut Finger) -> &'f [(u32, u32)] {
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
    fn all_nearest(&self) -> Vec<f32> {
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
fn stats_grid(points: &[Vec3], scale: Option<&[f32]>) -> Columns {
    Columns::build(points, scale, 0.0, points.len() / 4 + 1)
}

/// Selects a blue-noise subset of `target` candidates by weighted sample
/// elimination (Yuksel 2015) and returns their indices, sorted ascending.
///
/// * `points`: candidates (finite coordinates), at most `u32::MAX` of them.
/// * `scale`: optional per-candidate spacing scale `s_i > 0` (1 = nominal, 0.5
///   = twice as dense); a pair uses `r_ij = r_max (s_i + s_j) / 2`. The caller
///   spreads candidates with density proportional to `1/s^2`. Non-positive or
///   non-finite scales count as 1. Panics if its length differs from `points`.
/// * `area`: surface area the candidates cover (with `scale`: the *effective*
///   area `sum(area / s^2)`), giving `r_max = sqrt(A / (2 sqrt(3) N))`. If it is
///   not positive and finite it is estimated from the candidates' nearest
///   neighbour distances (`A ~ pi * sum (nn_i / s_i)^2`, exact in expectation for
///   uniform random candidates); if that is zero too (all points coincide) the
///   first `target` indices are returned.
/// * `target >= points.len()` keeps everything, `target == 0` nothing.
///
/// The result is the greedy elimination's (largest weight first, equal weights
/// by smaller index), up to `f32` rounding, deterministic and independent of the
/// rayon thread count.
///
/// Timing (release, 2-core VM): 1M kept of 2.5M candidates on a 1.13M-triangle
/// head, 0.54-0.60 s with the grid (see the module notes for the history).
/// Quality on 5x candidates: relative radius ~0.69-0.70, mean nearest
/// neighbour ~0.79 `d_max`, the same as the exact greedy heap.
pub fn eliminate(points: &[Vec3], scale: Option<&[f32]>, area: f64, target: usize) -> Vec<u32> {
    let m = points.len();
    assert!(m <= u32::MAX as usize, "eliminate: too many candidates");
    if let Some(s) = scale {
        assert_eq!(s.len(), m, "eliminate: scale length differs from points");
    }
    if target >= m {
        return (0..m as u32).collect();
    }
    if target == 0 {
        return Vec::new();
    }
    let area = if area > 0.0 && area.is_finite() {
        area
    } else {
        estimate_area(points, scale)
    };
    if !(area > 0.0 && area.is_finite()) {
        return (0..target as u32).collect();
    }
    let r_max = (area / (2.0 * 3f64.sqrt() * target as f64)).sqrt();
    let frac = (BETA * (1.0 - (target as f64 / m as f64).powf(GAMMA))) as f32;
    let s_max = scale.map_or(1.0, |s| {
        s.par_iter().map(|&v| sanitize_scale(v)).reduce(|| 0.0f32, f32::max)
    });
    let range = (2.0 * r_max * s_max as f64) as f32;
    if !(range > 0.0 && range.is_finite()) {
        return (0..target as u32).collect();
    }
    let grid = Columns::build(points, scale, range, 2 * m + 16);
    run(&grid, r_max as f32, range, frac, target)
}

/// `A ~ pi * sum_i (nn_i / s_i)^2` (for a Poisson process E[nn^2] = 1/(pi rho)).
fn estimate_area(points: &[Vec3], scale: Option<&[f32]>) -> f64 {
    if points.len() < 2 {
        return 0.0;
    }
    let g = stats_grid(points, scale);
    let nn = g.all_nearest();
    let sum: f64 = nn
        .iter()
        .enumerate()
        .map(|(i, &d)| {
            let v = d as f64 / g.scale.get(i).map_or(1.0, |&s| s as f64);
            if v.is_finite() { v * v } else { 0.0 }
        })
        .sum();
    std::f64::consts::PI * sum
}

/// Per-pair geometry of one elimination run.
struct Pair<'a, const SCALED: bool> {
    grid: &'a Columns,
    r_max: f32,
    r2: f32,
    inv_range: f32,
    frac: f32,
}

impl<'a, const SCALED: bool> Pair<'a, SCALED> {
    fn new(grid: &'a Columns, r_max: f32, range: f32, frac: f32) -> Self {
        Pair {
            grid,
            r_max,
            r2: range * range,
            inv_range: 1.0 / range,
            frac,
        }
    }

    /// Evaluates `p` (of scale `sp`) against the run `s..e` in blocks of `LANES` slots, lanes
    /// past `e` masked out: `f(block start, inside, w)`, where `inside` says which slots interact
    /// with `p` and `w` is their pair weight (zero outside). The grid's arrays carry `LANES`
    /// padding slots, so every block reads whole registers. `glam::Vec4` is an SSE register on
    /// x86-64 (scalar elsewhere).
    #[inline(always)]
    fn blocks<F: FnMut(usize, BVec4A, Vec4)>(&self, p: &[f32; 3], sp: f32, s: usize, e: usize, mut f: F) {
        let g = self.grid;
        let (px, py, pz) = (Vec4::splat(p[0]), Vec4::splat(p[1]), Vec4::splat(p[2]));
        let lane_idx = Vec4::new(0.0, 1.0, 2.0, 3.0);
        let frac = Vec4::splat(self.frac);
        let mut n0 = s;
        while n0 < e {
            let dx = Vec4::from_slice(&g.xa[n0..n0 + LANES]) - px;
            let dy = Vec4::from_slice(&g.xb[n0..n0 + LANES]) - py;
            let dz = Vec4::from_slice(&g.xc[n0..n0 + LANES]) - pz;
            let d2 = dx * dx + dy * dy + dz * dz;
            let valid = lane_idx.cmplt(Vec4::splat((e - n0) as f32));
            let (inside, t) = if SCALED {
                let dmax = Vec4::splat(self.r_max) * (Vec4::splat(sp) + Vec4::from_slice(&g.scale[n0..n0 + LANES]));
                (d2.cmplt(dmax * dmax) & valid, d2.sqrt() / dmax)
            } else {
                (
                    d2.cmplt(Vec4::splat(self.r2)) & valid,
                    d2.sqrt() * Vec4::splat(self.inv_range),
                )
            };
            // (1 - max(d / d_max, d_min / d_max))^8 by three squarings.
            let u = Vec4::ONE - t.max(frac);
            let u2 = u * u;
            let u4 = u2 * u2;
            f(n0, inside, Vec4::select(inside, u4 * u4, Vec4::ZERO));
            n0 += LANES;
        }
    }
}

/// Slots per chunk of the interaction lists (a unit of parallel work).
const PAIR_CHUNK: usize = 2048;

/// Every slot's interacting neighbours, and optionally their pair weights, found once by grid
/// queries: the sweep never queries the grid again (a removal reads its own list only, in slot
/// order, which is also the order the sweep visits), nor does the relaxation. Each pair is
/// computed once, from its first slot, and written into the lists of both. Kept in chunks of
/// `PAIR_CHUNK` slots. About 9 pairs per slot for elimination at 2.5 candidates per point, about
/// 12 at the relaxation's reach.
struct Interactions {
    chunks: Vec<InteractionChunk>,
}

/// The pairs of a chunk's slots, in two lists: with the slots after each (as the grid query found
/// them) and with the slots before it.
struct InteractionChunk {
    after: PairList,
    before: PairList,
    /// Each slot's weight: the sum of its pair weights (in a fixed order); empty when not kept.
    weight: Vec<f32>,
}

struct PairList {
    /// `near[start[k]..start[k + 1]]` are the other slots of the chunk's `k`-th slot's pairs.
    start: Vec<u32>,
    near: Vec<u32>,
    /// The weights of those pairs, beside `near` (apart, so that a local-maximum test reads only
    /// `near`); empty when not kept.
    pair_weight: Vec<f32>,
}

impl PairList {
    #[inline(always)]
    fn span(&self, k: usize) -> std::ops::Range<usize> {
        self.start[k] as usize..self.start[k + 1] as usize
    }
}

impl Interactions {
    /// The pairs of every slot of `grid` within `range` that interact (closer than
    /// `r_max (s_j + s_k)`, or `range` without scales), with their weights (`frac` as for
    /// [`Pair`]) and each slot's weight if `keep_weights`.
    fn find(grid: &Columns, r_max: f32, range: f32, frac: f32, keep_weights: bool) -> Self {
        let after = if grid.scale.is_empty() {
            Self::after(grid, &Pair::<false>::new(grid, r_max, range, frac), range, keep_weights)
        } else {
            Self::after(grid, &Pair::<true>::new(grid, r_max, range, frac), range, keep_weights)
        };
        let before: Vec<(PairList, Vec<f32>)> = (0..after.len())
            .into_par_iter()
            .map(|c| Self::before(grid, &after, c, keep_weights))
            .collect();
        let chunks = before
            .into_par_iter()
            .zip(after)
            .map(|((before, weight_before), (after, weight_after))| InteractionChunk {
                after,
                before,
                weight: weight_after.iter().zip(&weight_before).map(|(a, b)| a + b).collect(),
            })
            .collect();
        Interactions { chunks }
    }

    /// Per chunk, each slot's pairs with the slots after it, and the sums of their weights.
    fn after<const SCALED: bool>(
        grid: &Columns,
        pair: &Pair<SCALED>,
        range: f32,
        keep_weights: bool,
    ) -> Vec<(PairList, Vec<f32>)> {
        let m = grid.order.len();
        (0..m.div_ceil(PAIR_CHUNK))
            .into_par_iter()
            .map(|c| {
                let slots = c * PAIR_CHUNK..((c + 1) * PAIR_CHUNK).min(m);
                let mut finger = Finger::new();
                let mut start = Vec::with_capacity(slots.len() + 1);
                // Blocks with a pair are written branch-free: every lane is stored, and the end
                // moves past the ones kept. Room for 5 pairs a slot (about 4.5 on average in the
                // elimination, 6 in the relaxation); more is made when needed.
                let room = slots.len() * 5 + LANES;
                let mut near = vec![0u32; room];
                let mut pair_weight = vec![0f32; if keep_weights { room } else { 0 }];
                let mut end = 0;
                let mut weight = Vec::with_capacity(if keep_weights { slots.len() } else { 0 });
                start.push(0);
                for i in slots {
                    let p = grid.point(i);
                    let s_i = if SCALED { grid.scale[i] } else { 1.0 };
                    let mut sum = Vec4::ZERO;
                    for &(s, e) in grid.forward_runs(i, range, &mut finger) {
                        pair.blocks(&p, s_i, s as usize, e as usize, |n0, inside, w| {
                            sum += w;
                            let inside = inside.bitmask();
                            if inside == 0 {
                                return;
                            }
                            if near.len() < end + LANES {
                                near.resize(2 * near.len(), 0);
                                if keep_weights {
                                    pair_weight.resize(near.len(), 0.0);
                                }
                            }
                            for (l, &wl) in w.to_array().iter().enumerate() {
                                near[end] = (n0 + l) as u32;
                                if keep_weights {
                                    pair_weight[end] = wl;
                                }
                                end += (inside >> l & 1) as usize;
                            }
                        });
                    }
                    if keep_weights {
                        weight.push(sum.element_sum());
                    }
                    start.push(end as u32);
                }
                near.truncate(end);
                pair_weight.truncate(end);
                (
                    PairList {
                        start,
                        near,
                        pair_weight,
                    },
                    weight,
                )
            })
            .collect()
    }

    /// Chunk `c`'s pairs with earlier slots: read off the `after` lists of the slots that can
    /// pair with its slots (those of the columns just before its own, in the same row and in the
    /// row before), in slot order, with the sums of their weights.
    fn before(grid: &Columns, after: &[(PairList, Vec<f32>)], c: usize, keep_weights: bool) -> (PairList, Vec<f32>) {
        let own = c * PAIR_CHUNK..((c + 1) * PAIR_CHUNK).min(grid.order.len());
        let (first, last) = (grid.column_of(own.start), grid.column_of(own.end - 1));
        let slot = |col: usize| grid.start[col.min(grid.na * grid.nb)] as usize;
        // The row before: columns first - na - 1 ..= last - na + 1; this row: first - 1 ..= last.
        let row_before = slot(first.saturating_sub(grid.na + 1))..slot((last + 2).saturating_sub(grid.na));
        let this_row = slot(first.saturating_sub(1))..own.end;
        let windows = if row_before.end >= this_row.start {
            [row_before.start..own.end, 0..0]
        } else {
            [row_before, this_row]
        };
        // (own slot, source slot, weight) of every pair with an earlier slot, in source order.
        // Written branch-free: every entry of a window is stored, and the end moves past those
        // whose other slot is in this chunk.
        let mut found: Vec<(u32, u32, f32)> = Vec::new();
        let mut end = 0;
        for window in windows.iter().filter(|w| !w.is_empty()) {
            let chunks = window.start / PAIR_CHUNK..=(window.end - 1) / PAIR_CHUNK;
            for (s, (list, _)) in after.iter().enumerate().take(*chunks.end() + 1).skip(*chunks.start()) {
                let base = s * PAIR_CHUNK;
                for k in window.start.max(base) - base..window.end.min(base + PAIR_CHUNK) - base {
                    let span = list.span(k);
                    if found.len() < end + span.len() {
                        found.resize(2 * (end + span.len()), (0, 0, 0.0));
                    }
                    for e in span {
                        let j = (list.near[e] as usize).wrapping_sub(own.start);
                        let w = if keep_weights { list.pair_weight[e] } else { 0.0 };
                        found[end] = (j as u32, (base + k) as u32, w);
                        end += (j < own.len()) as usize;
                    }
                }
            }
        }
        found.truncate(end);
        let mut start = vec![0u32; own.len() + 1];
        for &(k, _, _) in &found {
            start[k as usize + 1] += 1;
        }
        for k in 0..own.len() {
            start[k + 1] += start[k];
        }
        let mut near = vec![0u32; end];
        let mut pair_weight = vec![0f32; if keep_weights { end } else { 0 }];
        let mut weight = vec![0f32; if keep_weights { own.len() } else { 0 }];
        let mut cursor = start[..own.len()].to_vec();
        for &(k, i, w) in &found {
            let at = &mut cursor[k as usize];
            near[*at as usize] = i;
            if keep_weights {
                pair_weight[*at as usize] = w;
                weight[k as usize] += w;
            }
            *at += 1;
        }
        (
            PairList {
                start,
                near,
                pair_weight,
            },
            weight,
        )
    }

    /// The slots `j` pairs with and the weights of those pairs: those after it, then those before.
    #[inline(always)]
    fn of(&self, j: usize) -> [(&[u32], &[f32]); 2] {
        let (c, k) = (&self.chunks[j / PAIR_CHUNK], j % PAIR_CHUNK);
        let (after, before) = (c.after.span(k), c.before.span(k));
        [
            (&c.after.near[after.clone()], &c.after.pair_weight[after]),
            (&c.before.near[before.clone()], &c.before.pair_weight[before]),
        ]
    }
}

/// Each slot's neighbours in one list per chunk of `PAIR_CHUNK` slots: what the relaxation reads,
/// many times over (one list per slot is faster to read there than [`Interactions`]' two).
struct Neighbours {
    chunks: Vec<PairList>,
}

impl Neighbours {
    /// The pairs of `found` (their weights dropped), a slot's after then before.
    fn merge(found: Interactions) -> Self {
        let chunks = found
            .chunks
            .into_par_iter()
            .map(|c| {
                let slots = c.after.start.len() - 1;
                let mut start = Vec::with_capacity(slots + 1);
                let mut near = Vec::with_capacity(c.after.near.len() + c.before.near.len());
                start.push(0);
                for k in 0..slots {
                    near.extend_from_slice(&c.after.near[c.after.span(k)]);
                    near.extend_from_slice(&c.before.near[c.before.span(k)]);
                    start.push(near.len() as u32);
                }
                PairList {
                    start,
                    near,
                    pair_weight: Vec::new(),
                }
            })
            .collect();
        Neighbours { chunks }
    }

    /// The slots `j` pairs with.
    #[inline(always)]
    fn of(&self, j: usize) -> &[u32] {
        let c = &self.chunks[j / PAIR_CHUNK];
        &c.near[c.span(j % PAIR_CHUNK)]
    }
}

/// Weight of a removed slot (below every live one).
const REMOVED: f32 = f32::NEG_INFINITY;

/// The weights `base..base + w.len()` one stripe of the sweep may read and write.
struct Stripe<'a> {
    base: usize,
    w: &'a mut [f32],
}

/// Endgame heap entry: largest weight first, then smallest caller index.
#[derive(PartialEq)]
struct HeapEntry {
    w: f32,
    idx: u32,
    slot: u32,
}
impl Eq for HeapEntry {}
impl PartialOrd for HeapEntry {
    fn partial_cmp(&self, o: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(o))
    }
}
impl Ord for HeapEntry {
    fn cmp(&self, o: &Self) -> std::cmp::Ordering {
        self.w.total_cmp(&o.w).then(o.idx.cmp(&self.idx))
    }
}

/// The elimination proper (per-pair radii where the grid has scales).
///
/// Greedy elimination always removes the global maximum. Weights only
/// decrease and a removal only touches its neighbours, so removing *any*
/// local maximum (largest `(w, -index)` among its interacting live
/// neighbours) commutes with it: "remove local maxima with `w >= theta` until
/// none is left" reaches the same set as greedy elimination run down to
/// `theta`, whatever the order (up to `f32` rounding). So `theta` is lowered
/// geometrically and each level sweeps its candidates in slot (= spatial)
/// order, deferring non-maxima to another sweep of the level: coherent
/// memory access and no priority queue. A level runs only if it cannot
/// overshoot (no more candidates than removals left), else its step is
/// refined; the last few removals use an exact lazy binary heap. Both the
/// local-maximum test and the removal read the candidate's interaction list.
fn run(grid: &Columns, r_max: f32, range: f32, frac: f32, target: usize) -> Vec<u32> {
    let m = grid.order.len();
    let interactions = Interactions::find(grid, r_max, range, frac, true);
    let mut w: Vec<f32> = interactions
        .chunks
        .iter()
        .flat_map(|c| c.weight.iter().copied())
        .collect();
    let w_max = w.par_iter().copied().reduce(|| 0.0f32, f32::max);

    let order = &grid.order[..];
    let mut budget = m - target;
    let mut theta_prev = w_max;
    let mut step = LEVEL_STEP;
    let floor = w_max * (-30.0f32).exp2();
    let (mut pending, mut bound) = (Vec::new(), f32::INFINITY);
    // Examines live slot `j` (weight `wj`) of a stripe: removes it if it is a local maximum (or
    // unchecked), returning whether it did.
    let examine = |st: &mut Stripe, j: usize, wj: f32, check: bool| -> bool {
        let base = st.base;
        let lists = interactions.of(j);
        let beaten = |&n: &u32| {
            let wn = st.w[n as usize - base];
            // Equal weights: the smaller caller index goes first.
            wn > wj || (wn == wj && order[n as usize] < order[j])
        };
        if check && lists.iter().any(|(near, _)| near.iter().any(beaten)) {
            return false;
        }
        st.w[j - base] = REMOVED;
        for (near, weights) in lists {
            for (&n, &wn) in near.iter().zip(weights) {
                st.w[n as usize - base] -= wn;
            }
        }
        true
    };

    // Stripes of STRIPE_ROWS rows of columns. Examining a slot of stripe k reads and writes
    // slots of rows kS-1 ..= kS+S only, so stripes two apart never share a slot: the even
    // stripes run in parallel, then the odd ones. The stripes are fixed by the grid, and each
    // runs its slots in order, so the result does not depend on the thread count.
    let row_start = |row: usize| grid.start[row.min(grid.nb) * grid.na] as usize;
    let stripe_start: Vec<usize> = (0..=grid.nb.div_ceil(STRIPE_ROWS))
        .map(|k| row_start(k * STRIPE_ROWS))
        .collect();

    // A level's candidates when they were more than the removals left (its threshold is then
    // raised, and its candidates are among these).
    let mut too_many: Option<Vec<u32>> = None;
    while budget > 0 {
        let theta = theta_prev * step;
        if theta <= floor || theta.is_nan() || 1.0 - step < MIN_LEVEL_GAP {
            break;
        }
        // Candidates of this level, in slot order. Weights only decrease, so only the slots at or
        // above the last full scan's bound can be: later levels look at those alone.
        let mut list = if let Some(longer) = too_many.take() {
            at_least(&w, Some(&longer), theta, theta).0
        } else {
            let from = if theta < bound {
                bound = theta * LOOKAHEAD;
                None
            } else {
                Some(&pending[..])
            };
            let (above_bound, list) = at_least(&w, from, bound, theta);
            pending = above_bound;
            list
        };
        if list.len() > budget {
            step = step.sqrt();
            too_many = Some(list);
            continue;
        }
        // Few candidates for the removals left: take bigger steps.
        if list.len() * 4 < budget {
            step = (step * step).max(COARSE_STEP);
        } else if step > LEVEL_STEP {
            step = (step * step).max(LEVEL_STEP);
        } else {
            step = LEVEL_STEP;
        }
        // The level cannot overshoot: at most `list.len() <= budget` removals.
        while !list.is_empty() {
            // The list's runs per stripe: (stripe, range in `list`).
            let mut groups: Vec<(usize, usize, usize)> = Vec::new();
            let mut k = 0;
            for (i, &j) in list.iter().enumerate() {
                while stripe_start[k + 1] <= j as usize {
                    k += 1;
                }
                match groups.last_mut() {
                    Some(g) if g.0 == k => g.2 = i + 1,
                    _ => groups.push((k, i, i + 1)),
                }
            }
            let mut deferred: Vec<(usize, Vec<u32>)> = Vec::with_capacity(groups.len());
            for phase in 0..2 {
                // Each stripe of this phase gets its own slots (rows kS-1 ..= kS+S) of the
                // weights, split off in slot order.
                let mut jobs = Vec::new();
                let (mut w_rest, mut offset) = (&mut w[..], 0usize);
                for &(k, i0, i1) in groups.iter().filter(|g| g.0 % 2 == phase) {
                    let lo = row_start((k * STRIPE_ROWS).saturating_sub(1));
                    let hi = row_start((k + 1) * STRIPE_ROWS + 1);
                    let (_, w_tail) = std::mem::take(&mut w_rest).split_at_mut(lo - offset);
                    let (w_own, w_tail) = w_tail.split_at_mut(hi - lo);
                    (w_rest, offset) = (w_tail, hi);
                    jobs.push((k, &list[i0..i1], Stripe { base: lo, w: w_own }));
                }
                let done: Vec<(usize, usize, Vec<u32>)> = jobs
                    .into_par_iter()
                    .map(|(k, items, mut stripe)| {
                        let (mut removed, mut later) = (0, Vec::new());
                        for &j in items {
                            let wj = stripe.w[j as usize - stripe.base];
                            if wj < theta || wj.is_nan() {
                                continue;
                            }
                            if examine(&mut stripe, j as usize, wj, true) {
                                removed += 1;
                            } else {
                                later.push(j);
                            }
                        }
                        (k, removed, later)
                    })
                    .collect();
                for (k, removed, later) in done {
                    budget -= removed;
                    deferred.push((k, later));
                }
            }
            deferred.sort_unstable_by_key(|d| d.0);
            list = deferred.into_iter().flat_map(|d| d.1).collect();
        }
        theta_prev = theta;
    }

    // Endgame: exact greedy with a lazy max-heap. It holds the live slots down to `lo`, lowered
    // (the heap refilled with the slots between) whenever its top falls below it: every slot
    // outside is lighter than `lo`, so a top above it is the greedy's next removal.
    let mut heap = std::collections::BinaryHeap::new();
    let (mut lo, mut hi, mut all_queued) = (theta_prev * LOOKAHEAD, f32::INFINITY, false);
    while budget > 0 {
        if !all_queued && heap.peek().is_none_or(|e: &HeapEntry| e.w < lo) {
            // The live slots below those queued so far: down to `lo`, or all once it is past the floor.
            all_queued = lo <= floor;
            let between = |v: f32| v != REMOVED && (v < hi || (all_queued && v.is_nan())) && (all_queued || v >= lo);
            heap.extend(
                (0..m)
                    .into_par_iter()
                    .filter(|&j| between(w[j]))
                    .map(|j| HeapEntry {
                        w: w[j],
                        idx: order[j],
                        slot: j as u32,
                    })
                    .collect::<Vec<_>>(),
            );
            (hi, lo) = (lo, lo * LOOKAHEAD);
            continue;
        }
        let Some(e) = heap.pop() else { break };
        let j = e.slot as usize;
        // A slot may be queued twice (again when a refill found it below its first key).
        if w[j] == REMOVED {
            continue;
        }
        if w[j] != e.w {
            heap.push(HeapEntry { w: w[j], ..e });
            continue;
        }
        let wj = w[j];
        examine(&mut Stripe { base: 0, w: &mut w }, j, wj, false);
        budget -= 1;
    }
    // The kept candidates, in their own order.
    let keep: Vec<AtomicBool> = (0..m).map(|_| AtomicBool::new(false)).collect();
    (0..m).into_par_iter().filter(|&j| w[j] != REMOVED).for_each(|j| {
        keep[order[j] as usize].store(true, Ordering::Relaxed);
    });
    (0..m as u32)
        .into_par_iter()
        .filter(|&i| keep[i as usize].load(Ordering::Relaxed))
        .collect()
}

/// Slots scanned per parallel task when the sweep selects slots by weight.
const SCAN_CHUNK: usize = 16384;

/// The slots of `from` (every slot when `None`) weighing at least `bound`, and those of them
/// weighing at least `theta` (>= `bound`), in slot order.
fn at_least(w: &[f32], from: Option<&[u32]>, bound: f32, theta: f32) -> (Vec<u32>, Vec<u32>) {
    // Branch-free: every slot is written, and each end moves past those that qualify.
    fn sift(w: &[f32], slots: impl Iterator<Item = u32>, len: usize, bound: f32, theta: f32) -> (Vec<u32>, Vec<u32>) {
        let (mut above_bound, mut above_theta) = (vec![0u32; len], vec![0u32; len]);
        let (mut a, mut b) = (0, 0);
        for j in slots {
            let v = w[j as usize];
            above_bound[a] = j;
            above_theta[b] = j;
            a += (v >= bound) as usize;
            b += (v >= theta) as usize;
        }
        above_bound.truncate(a);
        above_theta.truncate(b);
        (above_bound, above_theta)
    }
    let parts: Vec<(Vec<u32>, Vec<u32>)> = match from {
        None => (0..w.len().div_ceil(SCAN_CHUNK))
            .into_par_iter()
            .map(|c| {
                let slots = c * SCAN_CHUNK..((c + 1) * SCAN_CHUNK).min(w.len());
                let len = slots.len();
                sift(w, slots.map(|j| j as u32), len, bound, theta)
            })
            .collect(),
        Some(from) => from
            .par_chunks(SCAN_CHUNK)
            .map(|slots| sift(w, slots.iter().copied(), slots.len(), bound, theta))
            .collect(),
    };
    let (above_bound, above_theta): (Vec<Vec<u32>>, Vec<Vec<u32>>) = parts.into_iter().unzip();
    (above_bound.concat(), above_theta.concat())
}

/// Relaxation schedule after elimination: pairs closer than `tau * d_max_ij` push each other
/// apart, for this many Jacobi iterations per `tau`, in the points' tangent planes. The relative
/// radius ends at the last `tau` (0.76 measured on planes, spheres and head scans); ending at 0.74
/// after (0.80, 1), (0.76, 3), (0.74, 6) is about 0.1 s faster per 1M points and leaves the mean
/// nearest neighbour at 0.79 `d_max` instead of 0.82.
const RELAX_SCHEDULE: [(f32, usize); 3] = [(0.85, 2), (0.80, 4), (0.76, 8)];
/// Iterations at the last `tau` on the surface itself, after the tangent-plane steps are carried
/// over to it (where the surface curves away from the plane, a few pairs end closer than planned;
/// 1 in 500 points moves here, for 4 iterations: relative radius 0.71, 12: 0.75, 30: 0.76). The
/// last few pairs, caught where a coarse scan folds, take longer: on the snowden bust at 30k the
/// worst of 8 seeds is 0.741 after 30, 0.759 after 80 (a few ms more per 1M points: late
/// iterations move a handful).
const REPAIR_ITERATIONS: usize = 80;
/// Farthest a point may drift from its eliminated position, in units of its own `d_max`: bounds
/// the neighbour lists, and keeps the density field where elimination put it. 0.15 stalls points
/// in the clumps that elimination from few candidates leaves; 0.35 leaves pairs
/// facing across thin plates stuck (the snowden bust at 30k particles: relative radius 0.63-0.75
/// over 8 seeds, against 0.74-0.76 with 0.5, which costs about 0.05 s per 1M points: wider lists).
const MAX_DRIFT: f32 = 0.5;
/// Over-relaxation of the Jacobi pushes (1 = each pair asks for exactly its overlap; 1.3 needed a
/// sixth fewer moves and gave a higher relative radius in a 2D test).
const OVER_RELAX: f32 = 1.3;

/// Whether a slide by `step` from `start` could have got to `reached`: a walk along the surface
/// moves no farther than its length (where the surface curves, less), so one that did went astray
/// in rounding (slivers) and is better not taken.
fn on_course(reached: Vec3, start: Vec3, step: Vec3) -> bool {
    let rounding = 8.0 * f32::EPSILON * start.abs().max_element();
    reached.distance(start) <= 1.05 * step.length() + rounding
}

/// Work chunk of the relaxation's parallel loops.
const CHUNK: usize = 1024;

/// One relaxation iteration's geometry: positions, tangent planes and pair ranges.
struct Push<'a> {
    neighbours: &'a Neighbours,
    current: &'a [Vec3],
    normal: &'a [Vec3],
    /// Per slot spacing scale: a pair's range is `unit * (scale_j + scale_k)`; empty when all are
    /// 1 (the common case, which then reads no scales).
    scale: &'a [f32],
    unit: f32,
}

impl<'a> Push<'a> {
    fn new(neighbours: &'a Neighbours, scale: &'a [f32], unit: f32, current: &'a [Vec3], normal: &'a [Vec3]) -> Self {
        Push {
            neighbours,
            current,
            normal,
            scale,
            unit,
        }
    }

    fn range(&self, j: usize, k: usize) -> f32 {
        if self.scale.is_empty() {
            2.0 * self.unit
        } else {
            self.unit * (self.scale[j] + self.scale[k])
        }
    }

    /// The push on `j` from the pairs closer than their range: for each, the step within `j`'s
    /// tangent plane that brings the pair to its range if both ends take it (on a flat patch,
    /// half the overlap along the line between them; across a thin sheet, where the two face
    /// each other, a sideways step, which pushing along that line could not give).
    fn on(&self, j: usize) -> Vec3 {
        let (p, nj) = (self.current[j], self.normal[j]);
        let mut push = Vec3::ZERO;
        for &k in self.neighbours.of(j) {
            let d = p - self.current[k as usize];
            let (d2, r) = (d.length_squared(), self.range(j, k as usize));
            if d2 < r * r {
                let t = d - nj * d.dot(nj);
                let a = t.length();
                if a > 1e-6 * r {
                    let s = 0.5 * ((a * a + r * r - d2).sqrt() - a);
                    push += t * (s / a);
                }
            }
        }
        OVER_RELAX * push
    }

    /// The moves of the `active` slots that push: `propose(slot, push)` gives the new position
    /// (and whatever goes with it), or `None` to stay.
    fn moves<T: Send>(
        &self,
        active: &[u32],
        propose: impl Fn(usize, Vec3) -> Option<(Vec3, T)> + Sync,
    ) -> Vec<(u32, Vec3, T)> {
        active
            .par_chunks(CHUNK)
            .flat_map_iter(|slots| {
                slots.iter().filter_map(|&j| {
                    let f = self.on(j as usize);
                    if f == Vec3::ZERO {
                        return None;
                    }
                    propose(j as usize, f).map(|(q, extra)| (j, q, extra))
                })
            })
            .collect()
    }

    /// Slots whose push may change after `moves` (slot, new position): the movers and their
    /// neighbours within range of the old or the new position. A pair closer than a level's
    /// `tau` is closer than the previous level's too, so the set stays valid as `tau` drops.
    fn touched<T: Sync>(&self, moves: &[(u32, Vec3, T)], marks: &Marks) -> Vec<u32> {
        let reached = |&(j, q, _): &(u32, Vec3, T)| {
            let j = j as usize;
            let near = self.neighbours.of(j).iter().map(|&k| k as usize).filter(move |&k| {
                let (r, c) = (self.range(j, k), self.current[k]);
                c.distance_squared(self.current[j]) < r * r || c.distance_squared(q) < r * r
            });
            std::iter::once(j).chain(near)
        };
        let n = marks.slot.len();
        // Most points moved (the first iterations): look at all of them again (a point no move
        // reached has the push it had, so it would not move: the result is the same).
        if moves.len() * 2 > n {
            return (0..n as u32).collect();
        }
        // Few moves (the late iterations): gather and sort what they reach rather than scan
        // every slot's mark.
        if moves.len() * 32 < n {
            let epoch = marks.next();
            let mut slots: Vec<u32> = moves
                .par_iter()
                .flat_map_iter(reached)
                .filter(|&k| marks.slot[k].swap(epoch, Ordering::Relaxed) != epoch)
                .map(|k| k as u32)
                .collect();
            slots.par_sort_unstable();
            return slots;
        }
        let epoch = marks.next();
        moves
            .par_iter()
            .for_each(|m| reached(m).for_each(|k| marks.slot[k].store(epoch, Ordering::Relaxed)));
        (0..n as u32)
            .into_par_iter()
            .filter(|&j| marks.slot[j as usize].load(Ordering::Relaxed) == epoch)
            .collect()
    }
}

/// Per slot marks of [`Push::touched`]: a slot is marked in a round when it holds that round's
/// number, so no round has to clear the marks of the one before.
struct Marks {
    slot: Vec<AtomicU32>,
    round: AtomicU32,
}

impl Marks {
    fn new(n: usize) -> Self {
        Marks {
            slot: (0..n).map(|_| AtomicU32::new(0)).collect(),
            round: AtomicU32::new(0),
        }
    }

    /// The number of a new round.
    fn next(&self) -> u32 {
        self.round.fetch_add(1, Ordering::Relaxed) + 1
    }
}

/// A point [`relax`] can move: where it is, and the normal of the plane it moves in.
pub trait OnSurface: Copy + Send + Sync {
    fn position(&self) -> Vec3;
    fn normal(&self) -> Vec3;
}

/// Spreads the closest pairs of a blue-noise set apart (raising its relative radius) by moving
/// points along their surface: `slide(state, delta)` is the state reached by carrying `state`
/// along its surface by the displacement `delta`, which lies in its tangent plane (the caller
/// may refuse by returning the state unchanged). `scale` and `area` mean what they mean for
/// [`eliminate`].
///
/// The iterations of `RELAX_SCHEDULE` move points within their tangent planes, which is cheap
/// (no walk on the mesh); each point then slides along the surface once, by its total step, and
/// `REPAIR_ITERATIONS` on the surface part the few pairs that came out closer than planned.
/// Neighbour lists are built once (drift is bounded), and after the first iteration only points
/// that moved or had a neighbour move are looked at. Deterministic and independent of the thread
/// count: each iteration reads only the previous one's positions, and every sum runs in a fixed
/// order.
pub fn relax<S, M>(states: &mut [S], slide: M, scale: Option<&[f32]>, area: f64)
where
    S: OnSurface,
    M: Fn(&S, Vec3) -> S + Sync,
{
    let n = states.len();
    if n < 2 || !(area > 0.0 && area.is_finite()) {
        return;
    }
    let r_max = (area / (2.0 * 3f64.sqrt() * n as f64)).sqrt() as f32;
    let s_max = scale.map_or(1.0, |s| {
        s.par_iter().map(|&v| sanitize_scale(v)).reduce(|| 0.0f32, f32::max)
    });
    // Pairs interact within tau * d_max_ij; each end may have drifted by MAX_DRIFT * d_max.
    let reach = RELAX_SCHEDULE[0].0 + 2.0 * MAX_DRIFT;
    let range = reach * 2.0 * r_max * s_max;
    if !(range > 0.0 && range.is_finite()) {
        return;
    }
    let start: Vec<Vec3> = states.par_iter().map(S::position).collect();
    let grid = Columns::build(&start, scale, range, 2 * n + 16);
    drop(start);
    // Per slot spacing scales, none when all are 1.
    let scales = &grid.scale[..grid.scale.len().min(n)];
    let mut slot_states: Vec<S> = grid.order.par_iter().map(|&i| states[i as usize]).collect();
    let origin: Vec<Vec3> = slot_states.par_iter().map(S::position).collect();
    let mut normals: Vec<Vec3> = slot_states.par_iter().map(S::normal).collect();
    // Pairs within `reach * r_max * (s_j + s_k)`, as elimination's within `r_max (s_j + s_k)`.
    let neighbours = Neighbours::merge(Interactions::find(&grid, reach * r_max, range, 0.0, false));
    let within_drift = |j: usize, q: Vec3| {
        let limit = MAX_DRIFT * 2.0 * r_max * scales.get(j).copied().unwrap_or(1.0);
        q.distance_squared(origin[j]) <= limit * limit
    };
    let marks = Marks::new(n);

    // In the tangent planes.
    let mut current = origin.clone();
    let mut active: Vec<u32> = (0..n as u32).collect();
    for (tau, iterations) in RELAX_SCHEDULE {
        for _ in 0..iterations {
            let push = Push::new(&neighbours, scales, tau * r_max, &current, &normals);
            let moves = push.moves(&active, |j, f| {
                let q = current[j] + f;
                within_drift(j, q).then_some((q, ()))
            });
            if moves.is_empty() {
                break;
            }
            active = push.touched(&moves, &marks);
            for &(j, q, _) in &moves {
                current[j as usize] = q;
            }
        }
    }

    // Onto the surface, then repairs there.
    slot_states.par_iter_mut().enumerate().for_each(|(k, state)| {
        let step = current[k] - origin[k];
        if step != Vec3::ZERO {
            let moved = slide(state, step);
            if on_course(moved.position(), origin[k], step) {
                *state = moved;
            }
        }
    });
    current
        .par_iter_mut()
        .zip(&slot_states)
        .for_each(|(p, s)| *p = s.position());
    normals
        .par_iter_mut()
        .zip(&slot_states)
        .for_each(|(v, s)| *v = s.normal());
    let tau = RELAX_SCHEDULE[RELAX_SCHEDULE.len() - 1].0;
    let mut active: Vec<u32> = (0..n as u32).collect();
    for _ in 0..REPAIR_ITERATIONS {
        let push = Push::new(&neighbours, scales, tau * r_max, &current, &normals);
        let moves = push.moves(&active, |j, f| {
            let moved = slide(&slot_states[j], f);
            let q = moved.position();
            (on_course(q, current[j], f) && within_drift(j, q)).then_some((q, moved))
        });
        if moves.is_empty() {
            break;
        }
        active = push.touched(&moves, &marks);
        for &(j, q, state) in &moves {
            current[j as usize] = q;
            normals[j as usize] = state.normal();
            slot_states[j as usize] = state;
        }
    }
    for (k, &i) in grid.order.iter().enumerate() {
        states[i as usize] = slot_states[k];
    }
}

/// Relative radius `rho = d_min / d_max` (Lagae and Dutre's measure used by
/// Yuksel): `d_min` is the smallest distance between two points, `d_max =
/// sqrt(2 A / (sqrt(3) N))` the spacing of the densest packing of `N` points in
/// area `A`. Returns 0 for fewer than two points or a non-positive area.
pub fn relative_radius(points: &[Vec3], area: f64) -> f32 {
    let n = points.len();
    if n < 2 || area.is_nan() || area <= 0.0 {
        return 0.0;
    }
    let g = stats_grid(points, None);
    let d_min = g.all_nearest().into_iter().fold(f32::INFINITY, f32::min);
    let d_max = (2.0 * area / (3f64.sqrt() * n as f64)).sqrt();
    (d_min as f64 / d_max) as f32
}

/// Mean over points of the distance to the nearest other point (0 for fewer
/// than two points).
pub fn mean_nearest_neighbour(points: &[Vec3]) -> f32 {
    if points.len() < 2 {
        return 0.0;
    }
    let g = stats_grid(points, None);
    let nn = g.all_nearest();
    (nn.iter().map(|&d| d as f64).sum::<f64>() / nn.len() as f64) as f32
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::cmp::Ordering;
    use std::collections::BinaryHeap;

    fn hash(mut x: u64) -> u64 {
        x = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
        x = (x ^ (x >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        x = (x ^ (x >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        x ^ (x >> 31)
    }

    /// Uniform in [0, 1) from (seed, i, channel).
    fn unit(seed: u64, i: u64, ch: u64) -> f32 {
        let h = hash(hash(seed ^ ch.wrapping_mul(0xA076_1D64_78BD_642F)) ^ i);
        (h >> 40) as f32 * (1.0 / (1u64 << 24) as f32)
    }

    fn plane(m: usize, seed: u64) -> Vec<Vec3> {
        (0..m as u64)
            .map(|i| Vec3::new(unit(seed, i, 0), unit(seed, i, 1), 0.0))
            .collect()
    }

    fn sphere(m: usize, seed: u64) -> Vec<Vec3> {
        (0..m as u64)
            .map(|i| {
                let z = 2.0 * unit(seed, i, 0) - 1.0;
                let phi = std::f32::consts::TAU * unit(seed, i, 1);
                let r = (1.0 - z * z).max(0.0).sqrt();
                Vec3::new(r * phi.cos(), r * phi.sin(), z)
            })
            .collect()
    }

    const SPHERE_AREA: f64 = 4.0 * std::f64::consts::PI;

    fn pick(points: &[Vec3], idx: &[u32]) -> Vec<Vec3> {
        idx.iter().map(|&i| points[i as usize]).collect()
    }

    fn d_max(area: f64, n: usize) -> f32 {
        (2.0 * area / (3f64.sqrt() * n as f64)).sqrt() as f32
    }

    fn is_sorted_unique(v: &[u32]) -> bool {
        v.windows(2).all(|w| w[0] < w[1])
    }

    #[derive(PartialEq)]
    struct Entry(f64, u32);
    impl Eq for Entry {}
    impl PartialOrd for Entry {
        fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
            Some(self.cmp(o))
        }
    }
    impl Ord for Entry {
        // Max weight first; equal weights: smaller index first.
        fn cmp(&self, o: &Self) -> Ordering {
            self.0.total_cmp(&o.0).then(o.1.cmp(&self.1))
        }
    }

    /// Exact reference: f64 weights, lazy binary max-heap, neighbours by a
    /// sweep along x, ties broken by index.
    fn reference(points: &[Vec3], scale: Option<&[f32]>, area: f64, target: usize) -> Vec<u32> {
        let m = points.len();
        if target >= m {
            return (0..m as u32).collect();
        }
        let r_max = (area / (2.0 * 3f64.sqrt() * target as f64)).sqrt();
        let frac = BETA * (1.0 - (target as f64 / m as f64).powf(GAMMA));
        let s = |i: usize| scale.map_or(1.0, |s| sanitize_scale(s[i]) as f64);
        let s_max = (0..m).map(s).fold(0.0, f64::max);
        let range = 2.0 * r_max * s_max;
        let mut by_x: Vec<usize> = (0..m).collect();
        by_x.sort_by(|&a, &b| points[a].x.total_cmp(&points[b].x));
        let mut nbrs: Vec<Vec<(usize, f64)>> = vec![Vec::new(); m];
        for (k, &i) in by_x.iter().enumerate() {
            for &j in &by_x[k + 1..] {
                let pi = points[i].as_dvec3();
                let pj = points[j].as_dvec3();
                if pj.x - pi.x >= range {
                    break;
                }
                let d = pi.distance(pj);
                let dmax = r_max * (s(i) + s(j));
                if d < dmax {
                    let wij = (1.0 - (d / dmax).max(frac)).powi(8);
                    nbrs[i].push((j, wij));
                    nbrs[j].push((i, wij));
                }
            }
        }
        let mut w: Vec<f64> = nbrs.iter().map(|l| l.iter().map(|x| x.1).sum()).collect();
        let mut heap: BinaryHeap<Entry> = (0..m).map(|i| Entry(w[i], i as u32)).collect();
        let mut alive = vec![true; m];
        let mut left = m;
        while left > target {
            let Entry(wi, i) = heap.pop().unwrap();
            let i = i as usize;
            if !alive[i] || wi != w[i] {
                continue;
            }
            alive[i] = false;
            left -= 1;
            for &(j, wij) in &nbrs[i] {
                if alive[j] {
                    w[j] -= wij;
                    heap.push(Entry(w[j], j as u32));
                }
            }
        }
        (0..m as u32).filter(|&i| alive[i as usize]).collect()
    }

    /// The paper's algorithm (confirmed by `reference`, the exact greedy
    /// elimination) gives rho ~0.69-0.70 and mean NN / d_max ~0.79-0.80 for
    /// 5x uniform candidates; thresholds sit just below.
    const RHO_5X: f32 = 0.68;
    const MNN_5X: f32 = 0.78;

    #[test]
    fn uniform_plane() {
        let n = 20_000;
        let pts = plane(5 * n, 11);
        let kept = eliminate(&pts, None, 1.0, n);
        assert_eq!(kept.len(), n);
        assert!(is_sorted_unique(&kept));
        let sel = pick(&pts, &kept);
        let rho = relative_radius(&sel, 1.0);
        let mnn = mean_nearest_neighbour(&sel) / d_max(1.0, n);
        println!("plane: rho {rho:.4} mnn/d_max {mnn:.4}");
        assert!(rho >= RHO_5X, "rho {rho}");
        assert!(mnn >= MNN_5X, "mnn {mnn}");
        // Density: 4x4 regions, each within 5% of the mean count.
        let mut counts = [0usize; 16];
        for p in &sel {
            let cx = ((p.x * 4.0) as usize).min(3);
            let cy = ((p.y * 4.0) as usize).min(3);
            counts[cy * 4 + cx] += 1;
        }
        let mean = n as f64 / 16.0;
        assert!(mean >= 400.0);
        for c in counts {
            assert!((c as f64 - mean).abs() <= 0.05 * mean, "counts {counts:?}");
        }
    }

    #[test]
    fn uniform_sphere() {
        let n = 20_000;
        let pts = sphere(5 * n, 12);
        let kept = eliminate(&pts, None, SPHERE_AREA, n);
        assert_eq!(kept.len(), n);
        assert!(is_sorted_unique(&kept));
        let sel = pick(&pts, &kept);
        let rho = relative_radius(&sel, SPHERE_AREA);
        let mnn = mean_nearest_neighbour(&sel) / d_max(SPHERE_AREA, n);
        println!("sphere: rho {rho:.4} mnn/d_max {mnn:.4}");
        assert!(rho >= RHO_5X, "rho {rho}");
        assert!(mnn >= MNN_5X, "mnn {mnn}");
        // Density: 16 equal-area regions (4 z bands x 4 longitude sectors).
        let mut counts = [0usize; 16];
        for p in &sel {
            let zb = (((p.z + 1.0) * 2.0) as usize).min(3);
            let phi = p.y.atan2(p.x) + std::f32::consts::PI;
            let sb = ((phi / std::f32::consts::TAU * 4.0) as usize).min(3);
            counts[zb * 4 + sb] += 1;
        }
        let mean = n as f64 / 16.0;
        for c in counts {
            assert!((c as f64 - mean).abs() <= 0.05 * mean, "counts {counts:?}");
        }
    }

    #[test]
    fn variable_density() {
        // Scale 0.5 on the left half (4x denser), 1 on the right; candidates
        // 4x denser on the left, effective area 0.5 / 0.25 + 0.5 = 2.5.
        let n = 20_000;
        let m = 5 * n;
        let ml = m * 4 / 5;
        let mut pts = Vec::with_capacity(m);
        let mut scale = Vec::with_capacity(m);
        for i in 0..m as u64 {
            let left = (i as usize) < ml;
            let x = 0.5 * unit(21, i, 0) + if left { 0.0 } else { 0.5 };
            pts.push(Vec3::new(x, unit(21, i, 1), 0.0));
            scale.push(if left { 0.5 } else { 1.0 });
        }
        let kept = eliminate(&pts, Some(&scale), 2.5, n);
        assert_eq!(kept.len(), n);
        let sel = pick(&pts, &kept);
        let (l, r): (Vec<Vec3>, Vec<Vec3>) = sel.iter().partition(|p| p.x < 0.5);
        let ratio = l.len() as f64 / r.len() as f64;
        let rho_l = relative_radius(&l, 0.5);
        let rho_r = relative_radius(&r, 0.5);
        println!(
            "variable: left {} right {} ratio {ratio:.3} rho {rho_l:.3} {rho_r:.3}",
            l.len(),
            r.len()
        );
        assert!((ratio - 4.0).abs() <= 0.4, "ratio {ratio}");
        assert!(rho_l >= 0.65 && rho_r >= 0.65, "rho {rho_l} {rho_r}");
    }

    #[test]
    fn deterministic_across_thread_counts() {
        let pts = sphere(60_000, 31);
        let scale: Vec<f32> = (0..pts.len() as u64).map(|i| 0.7 + 0.6 * unit(32, i, 0)).collect();
        let run = |threads: usize, s: Option<&[f32]>| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| eliminate(&pts, s, SPHERE_AREA, 15_000))
        };
        assert_eq!(run(1, None), run(2, None));
        assert_eq!(run(1, Some(&scale)), run(2, Some(&scale)));
        assert_eq!(run(2, None), run(2, None));
    }

    #[test]
    fn matches_exact_heap() {
        for seed in 1..4 {
            let pts = plane(20_000, seed);
            let n = 4_000;
            let fast = eliminate(&pts, None, 1.0, n);
            let exact = reference(&pts, None, 1.0, n);
            assert_eq!(exact.len(), n);
            let rf = relative_radius(&pick(&pts, &fast), 1.0);
            let re = relative_radius(&pick(&pts, &exact), 1.0);
            let same = fast.iter().filter(|i| exact.binary_search(i).is_ok()).count();
            println!("seed {seed}: rho fast {rf:.4} exact {re:.4}, {same} of {n} shared");
            assert!((rf - re).abs() <= 0.01, "rho {rf} vs {re}");
            // Same greedy process: nearly the same set (f32 vs f64 rounding).
            assert!(same as f64 >= 0.97 * n as f64, "{same} shared");
        }
        // And with a scale field.
        let pts = sphere(20_000, 5);
        let scale: Vec<f32> = pts.iter().map(|p| 0.75 + 0.25 * p.z).collect();
        let a: f64 = SPHERE_AREA / 0.75f64.powi(2); // rough; only agreement matters
        let fast = eliminate(&pts, Some(&scale), a, 4_000);
        let exact = reference(&pts, Some(&scale), a, 4_000);
        let same = fast.iter().filter(|i| exact.binary_search(i).is_ok()).count();
        assert!(same >= 3_880, "{same} shared (scaled)");
    }

    #[test]
    fn relaxation_parts_the_closest_pairs() {
        let pts = plane(80_000, 7);
        let n = 20_000;
        let kept = pick(&pts, &eliminate(&pts, None, 1.0, n));
        let before = relative_radius(&kept, 1.0);
        // The unit square z = 0: slide within it, clamped at its border.
        #[derive(Clone, Copy, Debug, PartialEq)]
        struct Flat(Vec3);
        impl OnSurface for Flat {
            fn position(&self) -> Vec3 {
                self.0
            }
            fn normal(&self) -> Vec3 {
                Vec3::Z
            }
        }
        let inside = |p: &Flat, step: Vec3| Flat((p.0 + step).clamp(Vec3::ZERO, Vec3::new(1.0, 1.0, 0.0)));
        let mut moved: Vec<Flat> = kept.iter().map(|&p| Flat(p)).collect();
        relax(&mut moved, inside, None, 1.0);
        let moved_points: Vec<Vec3> = moved.iter().map(|p| p.0).collect();
        let after = relative_radius(&moved_points, 1.0);
        assert!(before < 0.69 && after >= 0.72, "rho {before} -> {after}");
        assert!(moved_points.iter().all(|p| p.z == 0.0), "a point left the plane");
        let drift = kept
            .iter()
            .zip(&moved_points)
            .map(|(a, b)| a.distance(*b))
            .fold(0.0, f32::max);
        let d_max = (2.0 / (3f64.sqrt() * n as f64)).sqrt() as f32;
        assert!(drift <= MAX_DRIFT * d_max * 1.0001, "drift {drift} vs d_max {d_max}");
        // The same on one thread.
        let mut again: Vec<Flat> = kept.iter().map(|&p| Flat(p)).collect();
        rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap()
            .install(|| relax(&mut again, inside, None, 1.0));
        assert_eq!(moved, again);
    }

    #[test]
    fn degenerate_inputs() {
        let v = Vec3::new(0.3, -2.0, 5.0);
        // Coincident points, all identical.
        let same = vec![v; 1000];
        let k = eliminate(&same, None, 1.0, 10);
        assert_eq!(k.len(), 10);
        assert!(is_sorted_unique(&k));
        assert_eq!(eliminate(&same, None, 0.0, 10).len(), 10);
        // Duplicates within a normal set.
        let mut dup = plane(2000, 3);
        dup.extend_from_slice(&dup.clone()[..500]);
        let k = eliminate(&dup, None, 1.0, 400);
        assert_eq!(k.len(), 400);
        assert!(is_sorted_unique(&k));
        // Collinear.
        let line: Vec<Vec3> = (0..3000).map(|i| Vec3::new(i as f32 * 0.001, 0.0, 0.0)).collect();
        assert_eq!(eliminate(&line, None, 0.01, 300).len(), 300);
        assert_eq!(eliminate(&line, None, 0.0, 300).len(), 300);
        // Single point, empty, target bounds.
        assert_eq!(eliminate(&[v], None, 1.0, 1), vec![0]);
        assert_eq!(eliminate(&[v], None, 1.0, 0), Vec::<u32>::new());
        assert_eq!(eliminate(&[], None, 1.0, 5), Vec::<u32>::new());
        let pts = plane(100, 4);
        assert_eq!(eliminate(&pts, None, 1.0, 100).len(), 100);
        assert_eq!(eliminate(&pts, None, 1.0, 1000).len(), 100);
        assert!(eliminate(&pts, None, 1.0, 0).is_empty());
        assert_eq!(eliminate(&pts, None, 1.0, 1).len(), 1);
        // Zero, negative, NaN area: estimated from the candidates.
        for a in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            let k = eliminate(&pts, None, a, 30);
            assert_eq!(k.len(), 30);
        }
        // Area far too small or large for the points (tiny or huge radius).
        assert_eq!(eliminate(&pts, None, 1e-12, 30).len(), 30);
        assert_eq!(eliminate(&pts, None, 1e12, 30).len(), 30);
        // Odd scales.
        let sc: Vec<f32> = (0..100).map(|i| [0.0, -1.0, f32::NAN, 1e-6, 1e6][i % 5]).collect();
        assert_eq!(eliminate(&pts, Some(&sc), 1.0, 30).len(), 30);
        // Isolated points (no neighbours at all): all weights zero.
        let far: Vec<Vec3> = (0..50).map(|i| Vec3::new(i as f32 * 100.0, 0.0, 0.0)).collect();
        assert_eq!(eliminate(&far, None, 1.0, 20).len(), 20);
        // Statistics on degenerate sets.
        assert_eq!(relative_radius(&[v], 1.0), 0.0);
        assert_eq!(relative_radius(&same, 1.0), 0.0);
        assert_eq!(mean_nearest_neighbour(&same), 0.0);
        assert_eq!(mean_nearest_neighbour(&[v]), 0.0);
        assert!((mean_nearest_neighbour(&line) - 0.001).abs() < 1e-5);
    }

    /// Every pair within range is in both slots' lists, once, with its weight, and the slot weights
    /// are their sums: on a plane (one cell deep), a sphere (tall rim columns), with and without
    /// scales, and on a strip whose rows of columns span several chunks.
    #[test]
    fn interactions_match_brute_force() {
        // A long strip: 3 rows of 100 columns, each row about 6000 slots (three chunks).
        let strip: Vec<Vec3> = plane(18000, 6)
            .iter()
            .map(|p| Vec3::new(4.0 * p.x, 0.1 * p.y, 0.0))
            .collect();
        for (points, scaled) in [
            (plane(6000, 3), false),
            (sphere(9000, 4), false),
            (sphere(7000, 5), true),
            (strip, false),
        ] {
            let m = points.len();
            let scales: Vec<f32> = (0..m as u64).map(|i| 0.5 + unit(9, i, 2)).collect();
            let scale = scaled.then_some(&scales[..]);
            let r_max = 0.02f32;
            let frac = 0.3;
            let range = 2.0 * r_max * if scaled { 1.5 } else { 1.0 };
            let grid = Columns::build(&points, scale, range, 2 * m + 16);
            let found = Interactions::find(&grid, r_max, range, frac, true);
            let slot_of: Vec<usize> = {
                let mut v = vec![0; m];
                for (k, &i) in grid.order.iter().enumerate() {
                    v[i as usize] = k;
                }
                v
            };
            for i in 0..m {
                let j = slot_of[i];
                let mut listed: Vec<(u32, f32)> = found
                    .of(j)
                    .iter()
                    .flat_map(|(near, weights)| near.iter().zip(weights.iter()))
                    .map(|(&k, &w)| (grid.order[k as usize], w))
                    .collect();
                listed.sort_by_key(|e| e.0);
                let mut expected = Vec::new();
                for k in 0..m {
                    let d = points[i].distance(points[k]);
                    let d_max = r_max * scale.map_or(2.0, |s| s[i] + s[k]);
                    if k != i && d < d_max {
                        let w = (1.0 - (d / d_max).max(frac)).powi(8);
                        expected.push((k as u32, w));
                    }
                }
                assert_eq!(listed.len(), expected.len(), "point {i}: pairs listed");
                for (&(k, w), &(k_ref, w_ref)) in listed.iter().zip(&expected) {
                    assert_eq!(k, k_ref, "point {i}");
                    assert!(
                        (w - w_ref).abs() < 1e-5,
                        "point {i} with {k}: weight {w} against {w_ref}"
                    );
                }
                let sum: f32 = expected.iter().map(|e| e.1).sum();
                let weight = found.chunks[j / PAIR_CHUNK].weight[j % PAIR_CHUNK];
                assert!((weight - sum).abs() < 1e-4, "point {i}: weight {weight} against {sum}");
            }
        }
    }

    #[test]
    fn statistics_match_brute_force() {
        let pts = sphere(3000, 8);
        let mut dmin = f32::INFINITY;
        let mut sum = 0.0f64;
        for (i, p) in pts.iter().enumerate() {
            let mut best = f32::INFINITY;
            for (j, q) in pts.iter().enumerate() {
                if i != j {
                    best = best.min(p.distance(*q));
                }
            }
            dmin = dmin.min(best);
            sum += best as f64;
        }
        let mnn = mean_nearest_neighbour(&pts);
        assert!((mnn as f64 - sum / 3000.0).abs() < 1e-6, "{mnn}");
        let rho = relative_radius(&pts, SPHERE_AREA);
        assert!((rho - dmin / d_max(SPHERE_AREA, 3000)).abs() < 1e-5);
    }
}
