//! The tangent flow field: a unit line field per vertex from principal curvature, smoothed on the mesh.
//!
//! It never reads UVs: vertices split at UV seams are welded by position first, so the field is
//! continuous across seams. The field is the minimiser of Knöppel et al.'s smoothness energy with
//! parallel transport plus a data term (see `LineSystem`), found by conjugate gradients.
//!
//! `topology` welds the mesh, `curvature` finds the principal directions, `guides` steers them
//! and `solve` smooths them into one line field.

mod curvature;
mod guides;
mod solve;
mod topology;

use glam::{Vec2, Vec3};
use rayon::prelude::*;

use crate::surface::geometry::Surface;
/// Which principal direction a field follows: the scene file's `flow` vocabulary.
pub use crate::vocab::FlowMode;
pub use curvature::{broad_mean_curvature, mean_curvature};
use curvature::{curvature_tensors, principal};
use guides::borrow_across_parts;
pub use guides::{FeaturePoints, Guide, GuideShape, Guides};
pub use solve::LineSystem;
use solve::Pieces;
use topology::mean_edge;
pub use topology::{Topology, any_tangent};

/// A unit tangent line field per surface vertex (object-independent, world space).
///
/// Invariant: `tangent[v]` is unit and perpendicular to the welded vertex normal; `t` and `−t` mean the same.
pub struct FlowField {
    /// Unit tangent per vertex, perpendicular to its normal.
    pub tangent: Vec<Vec3>,
    /// |k1 − k2| times the mean edge length: how strongly the curvature picks a direction (0 = umbilic).
    pub confidence: Vec<f32>,
}

/// Principal curvature directions after Rusinkiewicz 2004 ("Estimating curvatures and their
/// derivatives on triangle meshes"): a second fundamental form fitted per face to the change of
/// the vertex normals along its edges, averaged to the vertices by area, smoothed over neighbours
/// to tame scan noise; then the smoothest line field that follows them where they are confident.
pub fn compute(topo: &Topology, mode: FlowMode) -> FlowField {
    compute_guided(topo, mode, &Guides::default())
}

/// The curvature field steered by guides: each guide adds its direction as data with a weight
/// that beats the curvature's where it applies, then the smoothing blends guided and free
/// regions into one line field.
///
/// The line system falls apart into one system per connected piece of the mesh (the head's
/// parts), each solved to its own tolerance. The pieces a guide steers are solved first; the
/// others then borrow their neighbours' field (`borrow_across_parts`) and are solved with that
/// data, so each piece is solved once: on the portrait 0.50 s where two solves of the whole
/// mesh took 1.0 s.
pub fn compute_guided(topo: &Topology, mode: FlowMode, guides: &Guides) -> FlowField {
    let terms = DataTerms::new(topo, mode, guides);
    let pieces = Pieces::new(topo);
    let mut field = vec![Vec3::ZERO; topo.positions.len()];
    match &guides.vertex_parts {
        None => pieces.solve(topo, |_| true, (&terms.direction, &terms.weight), &mut field),
        Some(parts) => {
            let steered: Vec<bool> = pieces
                .members
                .iter()
                .map(|m| m.iter().any(|&v| guides.steer(parts[v as usize])))
                .collect();
            pieces.solve(topo, |c| steered[c], (&terms.direction, &terms.weight), &mut field);
            let (data, weight) = borrow_across_parts(topo, parts, guides, &field, &terms, mean_edge(topo));
            let same = |v: usize| {
                data[v].to_array().map(f32::to_bits) == terms.direction[v].to_array().map(f32::to_bits)
                    && weight[v].to_bits() == terms.weight[v].to_bits()
            };
            let unsolved = |c: usize| !steered[c] || !pieces.members[c].iter().all(|&v| same(v as usize));
            pieces.solve(topo, unsolved, (&data, &weight), &mut field);
        }
    }
    let tangent = topo.welded.iter().map(|&w| field[w as usize]).collect();
    let confidence = topo.welded.iter().map(|&w| terms.confidence[w as usize]).collect();
    FlowField { tangent, confidence }
}

/// What the field follows at each welded vertex, and how strongly: the chosen principal
/// direction (weight up to `CURVATURE_WEIGHT` where the curvature is confident) and any guides,
/// averaged as lines.
pub struct DataTerms {
    /// A unit tangent line per welded vertex.
    pub direction: Vec<Vec3>,
    /// Its pull, against one neighbour's (0: the neighbours alone decide).
    pub weight: Vec<f32>,
    /// The curvature's confidence per welded vertex, as in `FlowField::confidence`.
    pub confidence: Vec<f32>,
}

impl DataTerms {
    /// The data term of every welded vertex: its principal direction along `mode`, blended with the guides that reach it.
    pub fn new(topo: &Topology, mode: FlowMode, guides: &Guides) -> DataTerms {
        let mean_edge = mean_edge(topo);
        let tensors = curvature_tensors(topo);
        let (dir, confidence): (Vec<Vec3>, Vec<f32>) = (0..topo.positions.len())
            .into_par_iter()
            .map(|v| principal(topo.normals[v], tensors[v], mode, mean_edge))
            .unzip();
        let scale = {
            let mut c: Vec<f32> = confidence.to_vec();
            c.sort_by(f32::total_cmp);
            c.get(c.len() / 2).copied().unwrap_or(0.0).max(1e-12)
        };
        let (direction, weight) = (0..topo.positions.len())
            .into_par_iter()
            .map_init(Vec::new, |terms, v| {
                let nv = topo.normals[v];
                terms.clear();
                terms.push((dir[v], (confidence[v] / scale).min(CURVATURE_WEIGHT)));
                if let Some(parts) = &guides.vertex_parts {
                    terms.extend(guides.list.iter().filter_map(|g| g.at(topo.positions[v], nv, parts[v])));
                }
                line_mean(nv, terms)
            })
            .unzip();
        DataTerms {
            direction,
            weight,
            confidence,
        }
    }
}

/// Weight of a confident curvature direction in the smoothing (relative to one neighbour).
const CURVATURE_WEIGHT: f32 = 4.0;

/// The weighted mean of line directions in the tangent plane of `n` (θ ≡ θ + π, so the angles
/// are doubled before averaging), and the strength of the agreement.
fn line_mean(n: Vec3, terms: &[(Vec3, f32)]) -> (Vec3, f32) {
    let t1 = any_tangent(n);
    let t2 = n.cross(t1);
    let (mut c, mut s, mut total) = (0.0f32, 0.0f32, 0.0f32);
    for &(d, w) in terms {
        let theta = d.dot(t2).atan2(d.dot(t1));
        c += w * (2.0 * theta).cos();
        s += w * (2.0 * theta).sin();
        total += w;
    }
    if total <= 0.0 {
        return (t1, 0.0);
    }
    let half = 0.5 * s.atan2(c);
    // The agreement |Σ w e^{2iθ}| is the weight left after opposing terms cancel.
    (t1 * half.cos() + t2 * half.sin(), c.hypot(s))
}

impl FlowField {
    /// The field inside triangle `t` at barycentric `bary`, projected onto the plane of normal `n`.
    pub fn at(&self, surface: &Surface, t: usize, bary: Vec2, n: Vec3) -> Vec3 {
        let [i, j, k] = surface.triangles[t].map(|i| i as usize);
        let a = self.tangent[i];
        let align = |d: Vec3| if d.dot(a) < 0.0 { -d } else { d };
        let d = a * (1.0 - bary.x - bary.y) + align(self.tangent[j]) * bary.x + align(self.tangent[k]) * bary.y;
        (d - n * d.dot(n)).try_normalize().unwrap_or_else(|| any_tangent(n))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::surface::geometry::{MeshData, Part};
    use glam::Mat4;

    /// A closed cylinder-like tube along y (radius 1), finely triangulated.
    pub(super) fn tube() -> Surface {
        let (na, nh) = (64, 40);
        let mut p = Vec::new();
        for h in 0..=nh {
            for a in 0..na {
                let t = a as f32 / na as f32 * std::f32::consts::TAU;
                p.push(Vec3::new(t.cos(), h as f32 * 0.1 - 2.0, t.sin()));
            }
        }
        let mut tris = Vec::new();
        for h in 0..nh {
            for a in 0..na {
                let i = (h * na + a) as u32;
                let j = (h * na + (a + 1) % na) as u32;
                tris.push([i, j + na as u32, j]);
                tris.push([i, i + na as u32, j + na as u32]);
            }
        }
        let mut m = MeshData::new(vec![Part {
            name: "tube".into(),
            base_color: Vec3::ONE,
            texture: None,
        }]);
        m.append(0, crate::surface::geometry::Vertices::new(&p), tris);
        Surface::assemble(vec![("tube".into(), Mat4::IDENTITY, m)])
    }

    #[test]
    fn line_mean_treats_opposite_directions_as_one() {
        let (d, w) = line_mean(Vec3::Z, &[(Vec3::X, 1.0), (-Vec3::X, 1.0)]);
        assert!(d.dot(Vec3::X).abs() > 0.999 && (w - 2.0).abs() < 1e-5);
        let (_, w) = line_mean(Vec3::Z, &[(Vec3::X, 1.0), (Vec3::Y, 1.0)]);
        assert!(w < 1e-5, "perpendicular lines cancel");
    }
}
