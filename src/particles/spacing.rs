//! How evenly a point set is spread: the relative radius and the mean nearest-neighbour distance,
//! the two measures Yuksel's paper reports, from the grid's nearest-neighbour search.
//!
//! In: points (and the area they cover). Out: the measures, for the seeding statistics
//! (`impasto particles --stats`) and the tests.

use glam::Vec3;

use super::grid::stats_grid;

/// Relative radius `rho = d_min / d_max` (Lagae and Dutre's measure used by
/// Yuksel): `d_min` is the smallest distance between two points, `d_max =
/// sqrt(2 A / (sqrt(3) N))` the spacing of the densest packing of `N` points in
/// area `A`. Returns 0 for fewer than two points or a non-positive area.
pub fn relative_radius(points: &[Vec3], area: f64) -> f32 {
    let n = points.len();
    if n < 2 || area.is_nan() || area <= 0.0 {
        return 0.0;
    }
    let g = stats_grid(points, None);
    let d_min = g.all_nearest().into_iter().fold(f32::INFINITY, f32::min);
    let d_max = (2.0 * area / (3f64.sqrt() * n as f64)).sqrt();
    (d_min as f64 / d_max) as f32
}

/// Mean over points of the distance to the nearest other point (0 for fewer
/// than two points).
pub fn mean_nearest_neighbour(points: &[Vec3]) -> f32 {
    if points.len() < 2 {
        return 0.0;
    }
    let g = stats_grid(points, None);
    let nn = g.all_nearest();
    (nn.iter().map(|&d| d as f64).sum::<f64>() / nn.len() as f64) as f32
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::particles::fixtures::*;

    #[test]
    fn statistics_match_brute_force() {
        let pts = sphere(3000, 8);
        let mut dmin = f32::INFINITY;
        let mut sum = 0.0f64;
        for (i, p) in pts.iter().enumerate() {
            let mut best = f32::INFINITY;
            for (j, q) in pts.iter().enumerate() {
                if i != j {
                    best = best.min(p.distance(*q));
                }
            }
            dmin = dmin.min(best);
            sum += best as f64;
        }
        let mnn = mean_nearest_neighbour(&pts);
        assert!((mnn as f64 - sum / 3000.0).abs() < 1e-6, "{mnn}");
        let rho = relative_radius(&pts, SPHERE_AREA);
        assert!((rho - dmin / d_max(SPHERE_AREA, 3000)).abs() < 1e-5);
    }

    #[test]
    fn degenerate_sets() {
        let v = Vec3::new(0.3, -2.0, 5.0);
        let same = vec![v; 1000];
        let line: Vec<Vec3> = (0..3000).map(|i| Vec3::new(i as f32 * 0.001, 0.0, 0.0)).collect();
        assert_eq!(relative_radius(&[v], 1.0), 0.0);
        assert_eq!(relative_radius(&same, 1.0), 0.0);
        assert_eq!(mean_nearest_neighbour(&same), 0.0);
        assert_eq!(mean_nearest_neighbour(&[v]), 0.0);
        assert!((mean_nearest_neighbour(&line) - 0.001).abs() < 1e-5);
    }
}
