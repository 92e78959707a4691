//! Principal curvature per welded vertex after Rusinkiewicz 2004 ("Estimating curvatures and
//! their derivatives on triangle meshes"): the directions the field follows, and the mean
//! curvature the curvature masks read.

use glam::{Mat3, Vec3};
use rayon::prelude::*;

use super::FlowMode;
use super::topology::{Topology, any_tangent};

/// Mean curvature (k1 + k2) / 2 per surface vertex, in 1 / world units; positive where convex
/// (with outward normals). For curvature masks.
pub fn mean_curvature(topo: &Topology) -> Vec<f32> {
    let h = welded_mean_curvature(topo);
    topo.welded.iter().map(|&w| h[w as usize]).collect()
}

/// The mean curvature per surface vertex as [`mean_curvature`] gives it, averaged over about
/// `radius` (world units) round each vertex: the form's broad swellings and hollows (a nose, a
/// cheek, an eye socket) without a scan's pores and wrinkles. Ring averages spread by about an
/// edge per square root of a round, so it takes (radius / mean edge)² rounds, at most 400.
pub fn broad_mean_curvature(topo: &Topology, radius: f32) -> Vec<f32> {
    let (sum, count) = topo
        .triangles
        .iter()
        .flat_map(|t| [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])])
        .fold((0.0f64, 0usize), |(s, n), (a, b)| {
            (
                s + topo.positions[a as usize].distance(topo.positions[b as usize]) as f64,
                n + 1,
            )
        });
    let edge = (sum / count.max(1) as f64) as f32;
    let rounds = ((radius / edge.max(1e-9)).powi(2).ceil() as usize).min(400);
    let mut h = welded_mean_curvature(topo);
    for _ in 0..rounds {
        h = (0..h.len())
            .into_par_iter()
            .map(|v| {
                let ring = topo.ring(v);
                ring.iter().fold(h[v], |acc, &j| acc + h[j as usize]) / (ring.len() + 1) as f32
            })
            .collect();
    }
    topo.welded.iter().map(|&w| h[w as usize]).collect()
}

/// Mean curvature per welded vertex.
fn welded_mean_curvature(topo: &Topology) -> Vec<f32> {
    curvature_tensors(topo)
        .iter()
        .zip(&topo.normals)
        .map(|(m, n)| {
            let t1 = any_tangent(*n);
            let t2 = n.cross(t1);
            0.5 * (t1.dot(*m * t1) + t2.dot(*m * t2))
        })
        .collect()
}

/// Per welded vertex, the area-weighted mean of its faces' second fundamental forms (world-space
/// tensors), smoothed over two rings.
pub(super) fn curvature_tensors(topo: &Topology) -> Vec<Mat3> {
    let n = topo.positions.len();
    let face_tensors: Vec<(Mat3, f32)> = topo
        .triangles
        .par_iter()
        .map(|t| face_tensor(t.map(|i| i as usize), topo))
        .collect();
    let mut tensors = vec![Mat3::ZERO; n];
    let mut weights = vec![0.0f32; n];
    for (t, (m, area)) in topo.triangles.iter().zip(&face_tensors) {
        for &v in t {
            tensors[v as usize] += *m * *area;
            weights[v as usize] += area;
        }
    }
    for (m, w) in tensors.iter_mut().zip(&weights) {
        if *w > 0.0 {
            *m *= 1.0 / w;
        }
    }
    smooth_tensors(topo, tensors, 2)
}

/// The second fundamental form of one face as a world-space tensor, and the face's area:
/// least squares for II · e = Δn over its three edges, in the face's own frame.
fn face_tensor(t: [usize; 3], topo: &Topology) -> (Mat3, f32) {
    let p = t.map(|i| topo.positions[i]);
    let nv = t.map(|i| topo.normals[i]);
    let cross = (p[1] - p[0]).cross(p[2] - p[0]);
    let area = 0.5 * cross.length();
    let (Some(w), Some(u)) = (cross.try_normalize(), (p[1] - p[0]).try_normalize()) else {
        return (Mat3::ZERO, 0.0);
    };
    let v = w.cross(u);
    // Normal equations of the 6 × 3 system in (a, b, c), II = [[a, b], [b, c]].
    let mut ata = Mat3::ZERO;
    let mut atb = Vec3::ZERO;
    for k in 0..3 {
        let (i, j) = ((k + 1) % 3, (k + 2) % 3);
        let e = p[j] - p[i];
        let dn = nv[j] - nv[i];
        let (eu, ev) = (e.dot(u), e.dot(v));
        for (row, rhs) in [(Vec3::new(eu, ev, 0.0), dn.dot(u)), (Vec3::new(0.0, eu, ev), dn.dot(v))] {
            ata += outer(row, row);
            atb += row * rhs;
        }
    }
    if ata.determinant().abs() < 1e-30 {
        return (Mat3::ZERO, 0.0);
    }
    let [a, b, c] = (ata.inverse() * atb).to_array();
    let m = outer(u, u) * a + (outer(u, v) + outer(v, u)) * b + outer(v, v) * c;
    (m, area)
}

fn outer(a: Vec3, b: Vec3) -> Mat3 {
    Mat3::from_cols(a * b.x, a * b.y, a * b.z)
}

fn smooth_tensors(topo: &Topology, mut t: Vec<Mat3>, rounds: usize) -> Vec<Mat3> {
    for _ in 0..rounds {
        t = (0..t.len())
            .into_par_iter()
            .map(|v| {
                let ring = topo.ring(v);
                let sum = ring.iter().fold(t[v], |acc, &j| acc + t[j as usize]);
                sum * (1.0 / (ring.len() + 1) as f32)
            })
            .collect();
    }
    t
}

/// The chosen principal direction of a tensor in the tangent plane of `n`, and its confidence.
pub(super) fn principal(n: Vec3, m: Mat3, mode: FlowMode, mean_edge: f32) -> (Vec3, f32) {
    let t1 = any_tangent(n);
    let t2 = n.cross(t1);
    let (a, b, c) = (t1.dot(m * t1), t1.dot(m * t2), t2.dot(m * t2));
    // Eigen-decomposition of [[a, b], [b, c]]: θ is the direction of the larger eigenvalue m1.
    let theta = 0.5 * (2.0 * b).atan2(a - c);
    let half = 0.5 * (a + c);
    let r = (0.25 * (a - c) * (a - c) + b * b).sqrt();
    // The eigenvalues of the second fundamental form are the principal curvatures.
    let (k1, k2) = (half + r, half - r);
    let d1 = t1 * theta.cos() + t2 * theta.sin();
    let d2 = n.cross(d1);
    let (dmax, dmin) = if k1.abs() >= k2.abs() { (d1, d2) } else { (d2, d1) };
    let dir = match mode {
        FlowMode::CurvatureMax => dmax,
        FlowMode::CurvatureMin => dmin,
    };
    (dir, (k1 - k2).abs() * mean_edge)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::field::flow::tests::tube;
    use crate::field::flow::{FlowField, compute};

    #[test]
    fn cylinder_directions_follow_axis_and_rings() {
        let s = tube();
        let topo = Topology::new(&s);
        let fmin = compute(&topo, FlowMode::CurvatureMin);
        let fmax = compute(&topo, FlowMode::CurvatureMax);
        // Interior rows only: the open rims bias the estimate.
        let inner: Vec<usize> = (0..s.positions.len())
            .filter(|&v| s.positions[v].y.abs() < 1.0)
            .collect();
        let mean_err = |f: &FlowField, truth: &dyn Fn(Vec3) -> Vec3| {
            inner
                .iter()
                .map(|&v| {
                    f.tangent[v]
                        .dot(truth(s.positions[v]))
                        .abs()
                        .min(1.0)
                        .acos()
                        .to_degrees()
                })
                .sum::<f32>()
                / inner.len() as f32
        };
        let axis_err = mean_err(&fmin, &|_| Vec3::Y);
        let ring_err = mean_err(&fmax, &|p| Vec3::new(-p.z, 0.0, p.x).normalize());
        assert!(axis_err < 5.0, "curvature-min off the axis by {axis_err}°");
        assert!(ring_err < 5.0, "curvature-max off the rings by {ring_err}°");
        // Mean curvature of a unit cylinder is 1/2.
        let h = mean_curvature(&topo);
        let mean_h = inner.iter().map(|&v| h[v].abs()).sum::<f32>() / inner.len() as f32;
        assert!((mean_h - 0.5).abs() < 0.03, "mean curvature {mean_h}");
        for (v, t) in fmin.tangent.iter().enumerate() {
            assert!((t.length() - 1.0).abs() < 1e-4);
            assert!(t.dot(topo.normals[topo.welded[v] as usize]).abs() < 1e-3);
        }
    }
}
