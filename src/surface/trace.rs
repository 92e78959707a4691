//! Ray queries against the surface (obvhs BVH2): primary hits for the depth buffer, shadow and occlusion rays.
//!
//! BVH2 rather than CWBVH: on this machine it traced 3.5–4.1 M closest-hit rays/s per thread
//! against CWBVH's 2.4–2.6 M, and built 100k triangles in 32–37 ms against 56–66 ms (NOTES-crates.md).

use std::time::Duration;

use glam::{Vec2, Vec3, Vec3A};
use obvhs::BvhBuildParams;
use obvhs::bvh2::Bvh2;
use obvhs::ray::{Ray, RayHit};
use obvhs::rt_triangle::RtTriangle;
use obvhs::triangle::Triangle;

use crate::surface::geometry::Surface;

/// The BVH and its triangles, reordered to the BVH's primitive order.
pub struct Tracer {
    bvh: Bvh2,
    triangles: Vec<RtTriangle>,
    /// BVH primitive slot → index in `Surface::triangles`.
    original: Vec<u32>,
}

/// A closest hit: the triangle (index into `Surface::triangles`), barycentrics (u, v) and distance.
#[derive(Clone, Copy, Debug)]
pub struct Hit {
    /// The triangle hit (index into `Surface::triangles`).
    pub triangle: u32,
    /// Barycentric (u, v) of the hit in it.
    pub bary: Vec2,
    /// Distance along the ray.
    pub t: f32,
}

impl Tracer {
    /// Builds the BVH over every triangle of `surface`.
    pub fn new(surface: &Surface) -> Tracer {
        let tris: Vec<Triangle> = (0..surface.triangles.len()).map(|k| corners(surface, k)).collect();
        let bvh =
            obvhs::bvh2::builder::build_bvh2_from_tris(&tris, BvhBuildParams::medium_build(), &mut Duration::default());
        let original = bvh.primitive_indices.clone();
        let triangles = original.iter().map(|&i| RtTriangle::from(&tris[i as usize])).collect();
        Tracer {
            bvh,
            triangles,
            original,
        }
    }

    /// Closest hit along `dir` (unit) from `origin`, ignoring hits nearer than `t_min`.
    pub fn closest(&self, origin: Vec3, dir: Vec3, t_min: f32) -> Option<Hit> {
        let ray = Ray::new(origin.into(), dir.into(), t_min, f32::INFINITY);
        let mut hit = RayHit::none();
        if !self
            .bvh
            .ray_traverse(ray, &mut hit, |r, i| self.triangles[i].intersect(r))
        {
            return None;
        }
        let slot = hit.primitive_id as usize;
        Some(hit_at(&self.triangles[slot], self.original[slot], origin, dir, hit.t))
    }

    /// True when nothing blocks the segment from `origin` along `dir` (unit) up to `t_max`.
    pub fn unoccluded(&self, origin: Vec3, dir: Vec3, t_min: f32, t_max: f32) -> bool {
        let ray = Ray::new(origin.into(), dir.into(), t_min, t_max);
        self.bvh.ray_traverse_miss(ray, |r, i| self.triangles[i].intersect(r))
    }
}

/// Triangle `k` of `surface` as the tracer builds it.
fn corners(surface: &Surface, k: usize) -> Triangle {
    let [v0, v1, v2] = surface.triangles[k].map(|i| Vec3A::from(surface.positions[i as usize]));
    Triangle { v0, v1, v2 }
}

/// One triangle of a surface as the tracer tests it, for work that meets the triangles one at a
/// time (the raster): the same test as [`Tracer::closest`] makes, so the same bits.
pub struct TriangleTest {
    tri: RtTriangle,
    k: u32,
}

impl TriangleTest {
    /// Triangle `k` of `surface`.
    pub fn new(surface: &Surface, k: u32) -> TriangleTest {
        TriangleTest {
            tri: RtTriangle::from(&corners(surface, k as usize)),
            k,
        }
    }

    /// Distance along `dir` (unit) from `origin` to the triangle; infinite when the ray misses it.
    pub fn distance(&self, origin: Vec3, dir: Vec3) -> f32 {
        self.tri
            .intersect(&Ray::new(origin.into(), dir.into(), 0.0, f32::INFINITY))
    }

    /// The hit at distance `t` along `dir` from `origin`, as [`Tracer::closest`] reports it.
    pub fn hit(&self, origin: Vec3, dir: Vec3, t: f32) -> Hit {
        hit_at(&self.tri, self.k, origin, dir, t)
    }
}

/// The hit on `tri` (triangle `k`) at distance `t` along `dir` from `origin`.
fn hit_at(tri: &RtTriangle, k: u32, origin: Vec3, dir: Vec3, t: f32) -> Hit {
    // RtTriangle stores e1 = v0 - v1 and e2 = v2 - v0; solve for the weights of v1 and v2.
    let p = Vec3A::from(origin) + Vec3A::from(dir) * t - tri.v0;
    let (e1, e2) = (-tri.e1, tri.e2);
    let (d00, d01, d11) = (e1.dot(e1), e1.dot(e2), e2.dot(e2));
    let (d20, d21) = (p.dot(e1), p.dot(e2));
    let denom = d00 * d11 - d01 * d01;
    let bary = if denom.abs() > 0.0 {
        Vec2::new((d11 * d20 - d01 * d21) / denom, (d00 * d21 - d01 * d20) / denom)
    } else {
        Vec2::splat(1.0 / 3.0)
    };
    Hit { triangle: k, bary, t }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::surface::geometry::{MeshData, Part};
    use glam::Mat4;

    #[test]
    fn hits_a_quad_with_correct_barycentrics() {
        let mut m = MeshData::new(vec![Part {
            name: "q".into(),
            base_color: Vec3::ONE,
            texture: None,
        }]);
        let p = [Vec3::ZERO, Vec3::X, Vec3::new(1.0, 1.0, 0.0), Vec3::Y];
        m.append(0, crate::surface::geometry::Vertices::new(&p), [[0, 1, 2], [0, 2, 3]]);
        let s = Surface::assemble(vec![("q".into(), Mat4::IDENTITY, m)]);
        let tracer = Tracer::new(&s);
        let hit = tracer.closest(Vec3::new(0.7, 0.2, 2.0), -Vec3::Z, 0.0).unwrap();
        assert!((hit.t - 2.0).abs() < 1e-5);
        let (pos, _, _) = s.point(hit.triangle as usize, hit.bary);
        assert!((pos - Vec3::new(0.7, 0.2, 0.0)).length() < 1e-5, "{pos}");
        assert!(tracer.closest(Vec3::new(2.0, 0.2, 2.0), -Vec3::Z, 0.0).is_none());
        assert!(!tracer.unoccluded(Vec3::new(0.5, 0.5, 1.0), -Vec3::Z, 0.0, 5.0));
        assert!(tracer.unoccluded(Vec3::new(0.5, 0.5, 1.0), -Vec3::Z, 0.0, 0.5));
    }
}
