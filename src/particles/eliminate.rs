//! Blue-noise (Poisson-disk) subsets of surface samples by weighted sample elimination.
//!
//! In: candidate points spread by area over a surface, optional per-candidate spacing scales,
//! the area they cover and the number to keep. Out: the indices of the kept candidates.
//!
//! Implements Cem Yuksel, "Sample Elimination for Generating Poisson Disk Sample Sets", Computer
//! Graphics Forum 34(2), Eurographics 2015. From `M` candidates (several times the target, spread
//! by area over a mesh) the candidate of largest weight `w_i = sum_j (1 - d^_ij / d_max)^alpha` is
//! removed while more than `N = target` remain, with `alpha = 8`, `d_max = 2 r_max`,
//! `r_max = sqrt(A / (2 sqrt(3) N))` (the 2D disk radius: the samples lie on a surface of area
//! `A`) and the paper's weight limiting `d^_ij = max(d_ij, d_min)`,
//! `d_min = d_max * beta * (1 - (N/M)^gamma)`, `beta = 0.65`, `gamma = 1.5` (the formula of
//! Yuksel's cySampleElim.h). Distances are Euclidean in 3D, so thin or touching parts keep their
//! spacing. With per-candidate scales `s_i`, a pair uses `d_max_ij = r_max (s_i + s_j)`. The
//! relaxation (`relax`) then pushes the closest pairs of the result apart, which elimination
//! alone cannot do (it only removes points).
//!
//! The greedy order comes without a priority queue ([`run`]): removing any local maximum commutes
//! with removing the global one, so a threshold is lowered level by level and each level sweeps
//! its candidates in slot (spatial) order, with the same output as the exact heap. On 1M kept of
//! 4M candidates on a unit sphere (release build, 2-core VM, medians) a lazy bucket queue over the
//! same grid takes 11.2 s (13.9M pops), the plainest form of the sweep 5.5 s. The level
//! step is 2^-1/4, coarsened up to 1/2 while candidates are few: on that sphere the best of those
//! tried (2^-1/2: 3.1 s, 2^-1/8: 2.6 s, no coarsening: 2.5 s), and with the interaction lists
//! (`pairs`) neither 2^-1/8 nor 2^-1/2 gains. Levels after a full scan look only at the slots that
//! scan found above `LOOKAHEAD` times its threshold (weights only fall): on the 1.75M-triangle
//! head (2.5M candidates, 1M kept) the sweep takes 0.25 s against 0.30 s rescanning (best of 6).
//! On the 1.13M-triangle head, picking a level's slots and refreshing the pending set in one
//! branch-free pass ([`at_least`]), and re-filtering its own list when a level's threshold is
//! raised, take the sweep to 0.20-0.21 s from 0.27-0.30 s with rayon filter-collects, which cost
//! a third of it.
//!
//! Not kept, for want of a gain: software prefetch along the candidate list (2.25 s against 2.12 s
//! without, on the sphere); sweeping each stripe to a standstill before the next round (within the
//! noise); sorting each stripe's level list heaviest first (28% fewer examinations, but slower, as
//! the lists are then read out of order).
//!
//! The sweep runs stripes of `STRIPE_ROWS` rows of columns in parallel, the even stripes and then
//! the odd ones, as stripes two apart never touch the same slot: on the 1.75M-triangle head at 4
//! candidates per point, with the VM's second core mostly taken by other jobs, the elimination
//! takes 4.5 s on 2 threads against 5.6 s on 1. The initial weights are fixed-order sums computed
//! in parallel, and the stripes are fixed by the grid, so the result does not depend on the
//! thread count.

use std::sync::atomic::{AtomicBool, Ordering};

use glam::Vec3;
use rayon::prelude::*;

use super::grid::{Columns, sanitize_scale, stats_grid};
use super::pairs::Interactions;

/// Yuksel's weight-limiting parameters (paper §3.2).
const BETA: f64 = 0.65;
const GAMMA: f64 = 1.5;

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
/// head, 0.54-0.60 s (the module notes give the figures behind its design).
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
/// neighbours) commutes with it: "remove local maxima with `w >= theta` while
/// any is left" reaches the same set as greedy elimination run down to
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

    // A level's candidates when they outnumber the removals left (its threshold is then raised,
    // and its candidates are among these).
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::particles::fixtures::*;
    use crate::particles::{mean_nearest_neighbour, relative_radius};
    use std::cmp::Ordering;
    use std::collections::BinaryHeap;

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
    }
}
