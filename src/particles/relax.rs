//! Relaxation: the closest pairs of an eliminated set pushed apart, along the surface.
//!
//! In: the kept points as the caller's states ([`OnSurface`]: a position and the normal of the
//! plane it moves in), a `slide` that carries a state along the surface, and the spacing scales
//! and area the elimination used. Out: the states, moved in place.
//!
//! Elimination only removes points, so the closest pairs it keeps stay as close as the candidates
//! happened to fall: at 2.5 candidates per point it leaves a relative radius of 0.6-0.67, and the
//! relaxation lifts it to 0.76 (the schedule's last `tau`). Most of its iterations are cheap
//! Jacobi steps within the tangent planes (no walk on the mesh), on neighbour lists built once
//! (`pairs::Neighbours`: `MAX_DRIFT` bounds the drift), and after the first they look only at
//! points that moved or had a neighbour move. Each point then slides along the surface once, by its total step, and
//! `REPAIR_ITERATIONS` on the surface part the few pairs that came out closer than planned.

use std::sync::atomic::{AtomicU32, Ordering};

use glam::Vec3;
use rayon::prelude::*;

use super::grid::{Columns, sanitize_scale};
use super::pairs::{Interactions, Neighbours};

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
    /// Where the point is, in the units of the area given to [`relax`].
    fn position(&self) -> Vec3;
    /// The unit normal of the plane it moves in (its triangle's).
    fn normal(&self) -> Vec3;
}

/// Spreads the closest pairs of a blue-noise set apart (raising its relative radius) by moving
/// points along their surface: `slide(state, delta)` is the state reached by carrying `state`
/// along its surface by the displacement `delta`, which lies in its tangent plane (the caller
/// may refuse by returning the state unchanged). `scale` and `area` mean what they mean for
/// [`eliminate`](crate::particles::eliminate()).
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::particles::fixtures::*;
    use crate::particles::{eliminate, relative_radius};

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
}
