//! Signed distance toolkit and a deterministic, watertight polygoniser for the built-in head.
//!
//! The distance functions of the head's parts and their smooth blends live here; `polygonise`
//! meshes a field's zero set on a sparse grid (`grid`) with the watertight cube table of `table`.

mod grid;
mod polygonise;
mod table;

use glam::Vec3;

pub use polygonise::{SurfaceCells, polygonise, polygonise_cells, polygonise_traced};

/// Distance to a sphere of radius `r` centred at the origin.
pub fn sphere(p: Vec3, r: f32) -> f32 {
    p.length() - r
}

/// Approximate distance to an origin-centred ellipsoid with semi-axes `r`
/// (the usual `k0 * (k0 - 1) / k1` bound: exact on the surface, close nearby).
pub fn ellipsoid(p: Vec3, r: Vec3) -> f32 {
    let k0 = (p / r).length();
    let k1 = (p / (r * r)).length();
    if k1 > 0.0 {
        k0 * (k0 - 1.0) / k1
    } else {
        -r.min_element()
    }
}

/// Distance to an origin-centred box with half extents `half`, edges rounded by `r`
/// (the rounding is taken out of `half`, so the overall size stays `half`).
pub fn round_box(p: Vec3, half: Vec3, r: f32) -> f32 {
    let q = p.abs() - half + Vec3::splat(r);
    q.max(Vec3::ZERO).length() + q.max_element().min(0.0) - r
}

/// Distance to a capsule: the segment `a`-`b` thickened by `r`.
pub fn capsule(p: Vec3, a: Vec3, b: Vec3, r: f32) -> f32 {
    let pa = p - a;
    let ba = b - a;
    let h = (pa.dot(ba) / ba.length_squared().max(f32::MIN_POSITIVE)).clamp(0.0, 1.0);
    (pa - ba * h).length() - r
}

/// Polynomial smooth minimum; `k` is the blend width. Its gradient is a convex
/// combination of the inputs', so it keeps the distance bound.
pub fn smooth_union(a: f32, b: f32, k: f32) -> f32 {
    if k <= 0.0 {
        return a.min(b);
    }
    let h = (k - (a - b).abs()).max(0.0) / k;
    a.min(b) - h * h * k * 0.25
}

/// Carve `cut` out of `base` with a blend of width `k`.
pub fn smooth_subtraction(base: f32, cut: f32, k: f32) -> f32 {
    -smooth_union(-base, cut, k)
}

/// Smooth intersection of `a` and `b` with a blend of width `k`.
pub fn smooth_intersection(a: f32, b: f32, k: f32) -> f32 {
    -smooth_union(-a, -b, k)
}

/// An indexed triangle mesh; triangles wind counter-clockwise seen from outside.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TriMesh {
    /// Vertex positions.
    pub positions: Vec<Vec3>,
    /// Unit vertex normals.
    pub normals: Vec<Vec3>,
    /// Triangles as vertex indices, counter-clockwise from outside.
    pub triangles: Vec<[u32; 3]>,
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::noise::{fbm, gradient_noise};
    use std::collections::HashMap;

    /// Panics unless every directed edge is matched by exactly one reverse edge.
    pub(crate) fn assert_watertight(mesh: &TriMesh) {
        let mut count: HashMap<(u32, u32), i32> = HashMap::new();
        for t in &mesh.triangles {
            assert!(t[0] != t[1] && t[1] != t[2] && t[0] != t[2], "repeated vertex {t:?}");
            for k in 0..3 {
                *count.entry((t[k], t[(k + 1) % 3])).or_default() += 1;
            }
        }
        for (&(a, b), &c) in &count {
            assert_eq!(c, 1, "directed edge ({a},{b}) used {c} times");
            assert_eq!(count.get(&(b, a)), Some(&1), "edge ({a},{b}) has no twin");
        }
    }

    /// Volume by the divergence theorem (positive for outward winding).
    pub(crate) fn volume(mesh: &TriMesh) -> f64 {
        mesh.triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| mesh.positions[i as usize].as_dvec3());
                a.dot(b.cross(c)) / 6.0
            })
            .sum()
    }

    pub(crate) fn assert_no_degenerate(mesh: &TriMesh) {
        for t in &mesh.triangles {
            let [a, b, c] = t.map(|i| mesh.positions[i as usize].as_dvec3());
            assert!((b - a).cross(c - a).length() > 0.0, "zero-area triangle {t:?}");
        }
    }

    #[test]
    fn smooth_ops_bracket_min_max() {
        let (a, b) = (0.3f32, 0.35f32);
        assert!(smooth_union(a, b, 0.1) <= a.min(b));
        assert!(smooth_intersection(a, b, 0.1) >= a.max(b));
        assert!(smooth_subtraction(a, -b, 0.1) >= a.max(b));
        assert_eq!(
            fbm(Vec3::new(0.3, 1.7, -2.2), 3, 5),
            fbm(Vec3::new(0.3, 1.7, -2.2), 3, 5)
        );
        assert!((-1.5..=1.5).contains(&gradient_noise(Vec3::new(0.37, 0.51, 0.77), 1)));
    }
}
