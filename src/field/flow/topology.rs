//! The mesh as the flow sees it: vertices welded by position, their one-rings, normals and
//! the tangent frame each vertex measures its line in.

use glam::Vec3;
use rayon::prelude::*;

use crate::surface::geometry::Surface;

/// Vertices welded by position, with one-ring neighbours: the mesh as the flow sees it.
/// Welded normals are area-weighted face normals, so a mesh's own split normals do not matter.
pub struct Topology {
    /// Surface vertex → welded vertex.
    pub welded: Vec<u32>,
    /// Welded vertex positions.
    pub positions: Vec<Vec3>,
    /// Welded vertex normals, unit.
    pub normals: Vec<Vec3>,
    /// CSR adjacency: neighbours of welded vertex v are `neighbours[offsets[v]..offsets[v + 1]]`.
    pub offsets: Vec<u32>,
    /// The neighbours of every welded vertex, in CSR order (see `offsets`).
    pub neighbours: Vec<u32>,
    /// Triangles in welded indices (degenerate after welding dropped).
    pub triangles: Vec<[u32; 3]>,
}

impl Topology {
    /// Welds `surface` by position bits (welded vertices numbered in order of first
    /// occurrence) and gathers each welded vertex's sorted one-ring.
    pub fn new(surface: &Surface) -> Topology {
        // Sorting (position bits, index) pairs groups each position's vertices, its first
        // vertex leading: 15 ms on the head's 264k vertices where a hash map took 90.
        let mut keyed: Vec<([u32; 3], u32)> = surface
            .positions
            .par_iter()
            .enumerate()
            .map(|(i, p)| (p.to_array().map(f32::to_bits), i as u32))
            .collect();
        keyed.par_sort_unstable();
        let mut first = vec![0u32; surface.positions.len()];
        for (k, &(key, i)) in keyed.iter().enumerate() {
            first[i as usize] = if k > 0 && keyed[k - 1].0 == key {
                first[keyed[k - 1].1 as usize]
            } else {
                i
            };
        }
        let mut positions = Vec::new();
        let mut welded = vec![0u32; first.len()];
        for v in 0..first.len() {
            welded[v] = if first[v] as usize == v {
                positions.push(surface.positions[v]);
                (positions.len() - 1) as u32
            } else {
                welded[first[v] as usize]
            };
        }
        let n = positions.len();
        let mut normals = vec![Vec3::ZERO; n];
        let mut triangles = Vec::with_capacity(surface.triangles.len());
        let mut degree = vec![0u32; n + 1];
        for t in &surface.triangles {
            let w = t.map(|i| welded[i as usize]);
            if w[0] != w[1] && w[1] != w[2] && w[0] != w[2] {
                triangles.push(w);
            }
            let [a, b, c] = w.map(|i| positions[i as usize]);
            let f = (b - a).cross(c - a);
            for k in 0..3 {
                normals[w[k] as usize] += f;
                let (i, j) = (w[k], w[(k + 1) % 3]);
                if i != j {
                    degree[i as usize + 1] += 1;
                    degree[j as usize + 1] += 1;
                }
            }
        }
        // Each vertex's edges in a row of its own, then each row sorted and deduplicated: the
        // sort of all 3.2M directed edges at once took 120 ms.
        for v in 0..n {
            degree[v + 1] += degree[v];
        }
        let mut fill = degree.clone();
        let mut rows = vec![0u32; degree[n] as usize];
        for t in &surface.triangles {
            let w = t.map(|i| welded[i as usize]);
            for k in 0..3 {
                let (i, j) = (w[k], w[(k + 1) % 3]);
                if i != j {
                    rows[fill[i as usize] as usize] = j;
                    fill[i as usize] += 1;
                    rows[fill[j as usize] as usize] = i;
                    fill[j as usize] += 1;
                }
            }
        }
        let mut offsets = vec![0u32; n + 1];
        let mut neighbours = Vec::with_capacity(rows.len() / 2);
        for v in 0..n {
            let row = &mut rows[degree[v] as usize..degree[v + 1] as usize];
            row.sort_unstable();
            let mut last = None;
            for &j in row.iter() {
                if last != Some(j) {
                    neighbours.push(j);
                    last = Some(j);
                }
            }
            offsets[v + 1] = neighbours.len() as u32;
        }
        let normals = normals
            .into_iter()
            .map(|v| v.try_normalize().unwrap_or(Vec3::Y))
            .collect();
        Topology {
            welded,
            positions,
            normals,
            offsets,
            neighbours,
            triangles,
        }
    }

    /// The one-ring of welded vertex `v`, ascending.
    pub fn ring(&self, v: usize) -> &[u32] {
        &self.neighbours[self.offsets[v] as usize..self.offsets[v + 1] as usize]
    }
}

/// The mean length of the welded edges.
pub(super) fn mean_edge(topo: &Topology) -> f32 {
    let (sum, count) = (0..topo.positions.len()).fold((0.0f64, 0usize), |(s, c), v| {
        let p = topo.positions[v];
        let ring = topo.ring(v);
        (
            s + ring
                .iter()
                .map(|&j| (topo.positions[j as usize] - p).length() as f64)
                .sum::<f64>(),
            c + ring.len(),
        )
    });
    (sum / count.max(1) as f64) as f32
}

/// Any unit vector perpendicular to `n`.
pub fn any_tangent(n: Vec3) -> Vec3 {
    let a = if n.x.abs() < 0.9 { Vec3::X } else { Vec3::Y };
    n.cross(a).normalize()
}

/// Vertex `v`'s tangent frame, in which its line is measured.
pub(super) fn frame(topo: &Topology, v: usize) -> (Vec3, Vec3) {
    let t1 = any_tangent(topo.normals[v]);
    (t1, topo.normals[v].cross(t1))
}
