//! Interaction lists: every pair of points closer than its interaction range, found once.
//!
//! In: a [`Columns`] grid and the pair geometry of a pass (the elimination's `r_max` and weight
//! floor, or the relaxation's reach). Out: [`Interactions`], each slot's pairs with their Yuksel
//! weights and each slot's summed weight, for the elimination's sweep; [`Neighbours`], each slot's
//! pairs in one list, for the relaxation.
//!
//! The lists are built once, and neither the sweep nor the relaxation queries the grid again: a
//! removal and a local-maximum test each read one short list (about 9 pairs a candidate at 2.5
//! candidates per point, 8 bytes each). On the 1.75M-triangle head (2.5M candidates, 1M kept) the
//! lists take the sweep to 0.25-0.29 s from 0.68-0.71 s with grid queries, for 0.37-0.41 s
//! against 0.28 s in the weights pass that builds them.
//!
//! Each pair is computed once, from its first slot in slot order, whose query reads only the 5
//! columns after its own ([`Columns::forward_runs`]); the later slot's copy is read off the
//! earlier slots' lists, branch-free ([`Interactions::before`]). On the 1.13M-triangle head (2.5M
//! candidates, 1M kept, medians of interleaved runs) the weights pass takes 0.22-0.23 s this way,
//! 0.29-0.32 s computing every pair from both ends. Blocks of 4 slots with a pair are written
//! whole, every lane stored and the end moved past those kept: packing pairs through a small
//! buffer instead is 10-20% slower. The relaxation reads one merged list per slot
//! ([`Neighbours`]): reading a slot's two lists as two slices costs it 10%.
//!
//! The kernel ([`Pair::blocks`]) evaluates 4 slots at once in one SSE register (`glam::Vec4`),
//! with the lanes past a run masked off: written as 8-lane scalar loops the same kernel does not
//! vectorise, and on 1M kept of 4M candidates on a unit sphere the elimination takes 3.6 s with
//! `Vec4` against 4.2-5 s.

use glam::{BVec4A, Vec4};
use rayon::prelude::*;

use super::grid::{Columns, Finger, LANES};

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
pub(super) const PAIR_CHUNK: usize = 2048;

/// Every slot's interacting neighbours, and optionally their pair weights, found once by grid
/// queries: the sweep never queries the grid again (a removal reads its own list only, in slot
/// order, which is also the order the sweep visits), nor does the relaxation. Each pair is
/// computed once, from its first slot, and written into the lists of both. Kept in chunks of
/// `PAIR_CHUNK` slots. About 9 pairs per slot for elimination at 2.5 candidates per point, about
/// 12 at the relaxation's reach.
pub(super) struct Interactions {
    pub(super) chunks: Vec<InteractionChunk>,
}

/// The pairs of a chunk's slots, in two lists: with the slots after each (as the grid query found
/// them) and with the slots before it.
pub(super) struct InteractionChunk {
    after: PairList,
    before: PairList,
    /// Each slot's weight: the sum of its pair weights (in a fixed order); empty when not kept.
    pub(super) weight: Vec<f32>,
}

/// Pairs of a chunk's slots: one run of other slots per slot.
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
    pub(super) fn find(grid: &Columns, r_max: f32, range: f32, frac: f32, keep_weights: bool) -> Self {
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
    pub(super) fn of(&self, j: usize) -> [(&[u32], &[f32]); 2] {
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
pub(super) struct Neighbours {
    chunks: Vec<PairList>,
}

impl Neighbours {
    /// The pairs of `found` (their weights dropped), a slot's after then before.
    pub(super) fn merge(found: Interactions) -> Self {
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
    pub(super) fn of(&self, j: usize) -> &[u32] {
        let c = &self.chunks[j / PAIR_CHUNK];
        &c.near[c.span(j % PAIR_CHUNK)]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::particles::fixtures::*;
    use glam::Vec3;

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
}
