//! Point sets for the unit tests of the grid, the pair lists, the elimination, the relaxation and
//! the spacing measures: uniform random points on the unit square and on the unit sphere, each a
//! pure function of (seed, index).

use glam::Vec3;

use crate::rng::mix64;

/// Uniform in [0, 1) from (seed, i, channel).
pub(super) fn unit(seed: u64, i: u64, ch: u64) -> f32 {
    let h = mix64(mix64(seed ^ ch.wrapping_mul(0xA076_1D64_78BD_642F)) ^ i);
    (h >> 40) as f32 * (1.0 / (1u64 << 24) as f32)
}

pub(super) fn plane(m: usize, seed: u64) -> Vec<Vec3> {
    (0..m as u64)
        .map(|i| Vec3::new(unit(seed, i, 0), unit(seed, i, 1), 0.0))
        .collect()
}

pub(super) fn sphere(m: usize, seed: u64) -> Vec<Vec3> {
    (0..m as u64)
        .map(|i| {
            let z = 2.0 * unit(seed, i, 0) - 1.0;
            let phi = std::f32::consts::TAU * unit(seed, i, 1);
            let r = (1.0 - z * z).max(0.0).sqrt();
            Vec3::new(r * phi.cos(), r * phi.sin(), z)
        })
        .collect()
}

pub(super) const SPHERE_AREA: f64 = 4.0 * std::f64::consts::PI;

pub(super) fn pick(points: &[Vec3], idx: &[u32]) -> Vec<Vec3> {
    idx.iter().map(|&i| points[i as usize]).collect()
}

pub(super) fn d_max(area: f64, n: usize) -> f32 {
    (2.0 * area / (3f64.sqrt() * n as f64)).sqrt() as f32
}

pub(super) fn is_sorted_unique(v: &[u32]) -> bool {
    v.windows(2).all(|w| w[0] < w[1])
}
