//! The smoothing: the line field's normal equations per connected piece of the mesh, solved by
//! conjugate gradients.
//!
//! Why conjugate gradients: `benches/flow.rs`, one criterion run on two shared cores (medians;
//! the whole field, topology included; smoothness = mean angle between neighbouring lines,
//! alignment = mean angle to the confident curvature directions). The exact solve is better than
//! Jacobi rounds (converged: 100 or 1000 rounds change nothing), but its factor grows faster than the mesh; gradients reach its field in 16–20 rounds,
//! faster than the Jacobi rounds, in linear memory and without a dependency.
//!
//! | head scan, smoothing | time | smoothness | alignment | from the exact solve |
//! |---|---|---|---|---|
//! | 54.6k vertices, conjugate gradients | 97.6 ms | 8.18° | 2.30° | 0.09° |
//! | 54.6k, 30 Jacobi rounds with sign alignment | 130 ms | 8.86° | 3.57° | 6.3° |
//! | 54.6k, sparse Cholesky (faer) | 215 ms | 8.19° | 2.30° | 0 |
//! | 3.5M, conjugate gradients | 7.97 s | 7.00° | 2.80° | 0.17° |
//! | 3.5M, Jacobi | 11.3 s | 8.79° | 4.59° | 7.7° |
//! | 3.5M, sparse Cholesky | 47.5 s (one solve), 8 GB | 6.99° | 2.80° | 0 |

use glam::{DVec2, Vec3};
use rayon::prelude::*;

use super::topology::{Topology, frame};

/// The connected pieces of the welded mesh.
pub(super) struct Pieces {
    /// The welded vertices of each piece, ascending; pieces in the order of their first vertex.
    pub(super) members: Vec<Vec<u32>>,
    /// Per welded vertex: its place in its piece's `members`.
    local: Vec<u32>,
}

impl Pieces {
    pub(super) fn new(topo: &Topology) -> Pieces {
        let n = topo.positions.len();
        let mut piece = vec![u32::MAX; n];
        let mut count = 0;
        let mut stack = Vec::new();
        for start in 0..n {
            if piece[start] != u32::MAX {
                continue;
            }
            piece[start] = count;
            stack.push(start as u32);
            while let Some(v) = stack.pop() {
                for &j in topo.ring(v as usize) {
                    if piece[j as usize] == u32::MAX {
                        piece[j as usize] = count;
                        stack.push(j);
                    }
                }
            }
            count += 1;
        }
        let mut members = vec![Vec::new(); count as usize];
        let local = piece
            .iter()
            .enumerate()
            .map(|(v, &c)| {
                let m: &mut Vec<u32> = &mut members[c as usize];
                m.push(v as u32);
                (m.len() - 1) as u32
            })
            .collect();
        Pieces { members, local }
    }

    /// Solves the pieces `which` picks for data lines pulling with their weights (both per
    /// welded vertex), writing their unit lines into `field`.
    pub(super) fn solve(
        &self,
        topo: &Topology,
        which: impl Fn(usize) -> bool + Sync,
        (data, weight): (&[Vec3], &[f32]),
        field: &mut [Vec3],
    ) {
        let solved: Vec<(usize, Vec<Vec3>)> = (0..self.members.len())
            .into_par_iter()
            .filter(|&c| which(c))
            .map(|c| {
                let system = LineSystem::over(topo, self.members[c].clone(), &self.local, data, weight);
                (c, system.lines(topo, &system.solve()))
            })
            .collect();
        for (c, lines) in solved {
            for (&v, line) in self.members[c].iter().zip(lines) {
                field[v as usize] = line;
            }
        }
    }
}

/// The normal equations (L + W) z = W q of the line field's energy, after Knöppel et al. 2013
/// ("Globally Optimal Direction Fields", with a data term in place of their eigenproblem): each
/// welded vertex's line is the complex number z = e^{2iθ} in its own tangent frame, and the field
/// minimises Σ_edges |z_i − r_ij z_j|² + Σ_v w_v |z_v − q_v|², where r_ij carries a line from j's
/// frame to i's (the difference of the angles the two frames make with their shared edge,
/// doubled) and q_v is the data line. L + W is Hermitian, and positive definite where data pulls.
/// Where lines disagree the minimiser shrinks |z|, so uncertain vertices pull their neighbours less.
pub struct LineSystem {
    /// The welded vertices the system is over, ascending: the whole mesh, or some of its
    /// connected components. Vertex `i` of the system is welded vertex `vertices[i]`.
    pub vertices: Vec<u32>,
    /// The one-rings in the system's numbering (CSR, as `Topology::offsets` and `neighbours`;
    /// over the whole mesh, those very arrays).
    pub offsets: Vec<u32>,
    /// See `offsets`.
    pub neighbours: Vec<u32>,
    /// Per vertex: the diagonal of L + W, its valence plus its data weight (plus 1e-9,
    /// which keeps a part without any data definite).
    pub diagonal: Vec<f64>,
    /// Per entry k of `neighbours`, of vertex v and neighbour j: r_vj as (re, im); the
    /// matrix holds −r_vj there.
    pub transport: Vec<DVec2>,
    /// W q per vertex.
    pub target: Vec<DVec2>,
    /// q per vertex, where the descent starts.
    data: Vec<DVec2>,
}

/// Conjugate gradients stop when the preconditioned residual has shrunk by this factor: on the
/// head scan that takes 16 rounds and lands a mean 0.09° from the exact solve.
const GRADIENT_TOLERANCE: f64 = 1e-3;
/// At most this many rounds, a bound for parts with almost no data (3.5M vertices take 20).
const GRADIENT_ROUNDS: usize = 500;
/// Vertices per partial sum: fixed, so sums do not depend on the thread count.
const SUM_CHUNK: usize = 4096;

fn complex_mul(a: DVec2, b: DVec2) -> DVec2 {
    DVec2::new(a.x * b.x - a.y * b.y, a.x * b.y + a.y * b.x)
}

/// e^{iα} for the angle α of `d` in `frame` (1 where `d` has no tangent part).
fn unit_in(frame: (Vec3, Vec3), d: Vec3) -> DVec2 {
    DVec2::new(d.dot(frame.0) as f64, d.dot(frame.1) as f64).normalize_or(DVec2::X)
}

/// e^{2iα}: the line of angle α, doubled.
fn doubled(u: DVec2) -> DVec2 {
    complex_mul(u, u)
}

impl LineSystem {
    /// The system over the whole mesh for data lines `data` (unit tangents per welded vertex)
    /// pulling with `weight`.
    pub fn new(topo: &Topology, data: &[Vec3], weight: &[f32]) -> LineSystem {
        let all: Vec<u32> = (0..topo.positions.len() as u32).collect();
        LineSystem::over(topo, all.clone(), &all, data, weight)
    }

    /// The system over `vertices` (ascending, closed under the one-rings), where `local[v]` is
    /// welded vertex v's place in `vertices`; `data` and `weight` are per welded vertex.
    fn over(topo: &Topology, vertices: Vec<u32>, local: &[u32], data: &[Vec3], weight: &[f32]) -> LineSystem {
        let frames: Vec<(Vec3, Vec3)> = vertices.par_iter().map(|&v| frame(topo, v as usize)).collect();
        let mut offsets = Vec::with_capacity(vertices.len() + 1);
        offsets.push(0u32);
        for &v in &vertices {
            offsets.push(offsets[offsets.len() - 1] + topo.ring(v as usize).len() as u32);
        }
        let neighbours: Vec<u32> = vertices
            .iter()
            .flat_map(|&v| topo.ring(v as usize).iter().map(|&j| local[j as usize]))
            .collect();
        let transport = (0..vertices.len())
            .into_par_iter()
            .flat_map_iter(|i| {
                let p = topo.positions[vertices[i] as usize];
                let (frames, neighbours, vertices) = (&frames, &neighbours, &vertices);
                (offsets[i]..offsets[i + 1]).map(move |k| {
                    let j = neighbours[k as usize] as usize;
                    let edge = topo.positions[vertices[j] as usize] - p;
                    // e^{i(α_v − α_j)}: the edge's angle in v's frame less its angle in j's.
                    let turn = complex_mul(
                        unit_in(frames[i], edge),
                        unit_in(frames[j], edge) * DVec2::new(1.0, -1.0),
                    );
                    doubled(turn)
                })
            })
            .collect();
        let diagonal = vertices
            .iter()
            .map(|&v| topo.ring(v as usize).len() as f64 + weight[v as usize] as f64 + 1e-9)
            .collect();
        let data: Vec<DVec2> = (0..vertices.len())
            .into_par_iter()
            .map(|i| doubled(unit_in(frames[i], data[vertices[i] as usize])))
            .collect();
        let target = data
            .iter()
            .zip(&vertices)
            .map(|(q, &v)| *q * weight[v as usize] as f64)
            .collect();
        LineSystem {
            vertices,
            offsets,
            neighbours,
            diagonal,
            transport,
            target,
            data,
        }
    }

    /// `out = (L + W) x`, and Σ re(conj(x) out), summed in fixed chunks.
    fn apply(&self, x: &[DVec2], out: &mut [DVec2]) -> f64 {
        let partial: Vec<f64> = out
            .par_chunks_mut(SUM_CHUNK)
            .zip(x.par_chunks(SUM_CHUNK))
            .enumerate()
            .map(|(c, (out, xs))| {
                for (i, out) in out.iter_mut().enumerate() {
                    let v = c * SUM_CHUNK + i;
                    let entries = self.offsets[v] as usize..self.offsets[v + 1] as usize;
                    *out = entries.fold(x[v] * self.diagonal[v], |sum, k| {
                        sum - complex_mul(self.transport[k], x[self.neighbours[k] as usize])
                    });
                }
                xs.iter().zip(out.iter()).map(|(x, y)| x.dot(*y)).sum::<f64>()
            })
            .collect();
        partial.iter().sum()
    }

    /// The minimiser z by conjugate gradients from the data, preconditioned by the diagonal,
    /// in the system's numbering. Each round makes three passes over the vectors: the product
    /// with its dot, the steps of z and r with the next dot, and the new direction.
    pub fn solve(&self) -> Vec<DVec2> {
        let n = self.data.len();
        let mut z = self.data.clone();
        let mut ap = vec![DVec2::ZERO; n];
        self.apply(&z, &mut ap);
        let mut r: Vec<DVec2> = self.target.iter().zip(&ap).map(|(b, a)| *b - *a).collect();
        let mut p: Vec<DVec2> = r.iter().zip(&self.diagonal).map(|(r, d)| *r / *d).collect();
        let preconditioned_dot = |r: &[DVec2], d: &[f64]| r.iter().zip(d).map(|(r, d)| r.dot(*r / *d)).sum::<f64>();
        let mut rho = r
            .par_chunks(SUM_CHUNK)
            .zip(self.diagonal.par_chunks(SUM_CHUNK))
            .map(|(r, d)| preconditioned_dot(r, d))
            .collect::<Vec<f64>>()
            .iter()
            .sum::<f64>();
        let stop = rho * GRADIENT_TOLERANCE * GRADIENT_TOLERANCE;
        for _ in 0..GRADIENT_ROUNDS {
            if rho <= stop || rho <= 0.0 {
                break;
            }
            let alpha = rho / self.apply(&p, &mut ap);
            let next = z
                .par_chunks_mut(SUM_CHUNK)
                .zip(r.par_chunks_mut(SUM_CHUNK))
                .zip(p.par_chunks(SUM_CHUNK).zip(ap.par_chunks(SUM_CHUNK)))
                .zip(self.diagonal.par_chunks(SUM_CHUNK))
                .map(|(((z, r), (p, ap)), d)| {
                    for ((z, r), (p, ap)) in z.iter_mut().zip(r.iter_mut()).zip(p.iter().zip(ap)) {
                        *z += *p * alpha;
                        *r -= *ap * alpha;
                    }
                    preconditioned_dot(r, d)
                })
                .collect::<Vec<f64>>()
                .iter()
                .sum::<f64>();
            let beta = next / rho;
            rho = next;
            p.par_iter_mut()
                .zip(&r)
                .zip(&self.diagonal)
                .for_each(|((p, r), d)| *p = *r / *d + *p * beta);
        }
        z
    }

    /// The unit tangent of each vertex's line z (its data line where z vanishes), in the
    /// system's numbering.
    pub fn lines(&self, topo: &Topology, z: &[DVec2]) -> Vec<Vec3> {
        (0..z.len())
            .into_par_iter()
            .map(|i| {
                let z = if z[i].length() > 1e-12 { z[i] } else { self.data[i] };
                let (t1, t2) = frame(topo, self.vertices[i] as usize);
                let half = 0.5 * z.to_angle();
                (t1 * half.cos() as f32 + t2 * half.sin() as f32).normalize()
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::field::flow::tests::tube;

    #[test]
    fn lines_pulled_at_one_rim_fill_the_whole_tube() {
        // Axis lines pull at the bottom rim only; everywhere else the data says "round the tube"
        // with no weight. The smoothest field carries the axis over all 40 rows.
        let s = tube();
        let topo = Topology::new(&s);
        let rim = |v: usize| topo.positions[v].y < -1.95;
        let data: Vec<Vec3> = (0..topo.positions.len())
            .map(|v| {
                if rim(v) {
                    Vec3::Y
                } else {
                    topo.normals[v].cross(Vec3::Y)
                }
            })
            .collect();
        let weight: Vec<f32> = (0..data.len()).map(|v| if rim(v) { 1.0 } else { 0.0 }).collect();
        let system = LineSystem::new(&topo, &data, &weight);
        let lines = system.lines(&topo, &system.solve());
        let worst = lines.iter().map(|t| t.dot(Vec3::Y).abs()).fold(1.0f32, f32::min);
        assert!(worst > 0.999, "a line strays from the axis: |t·axis| = {worst}");
    }
}
