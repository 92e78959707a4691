//! Stripes: a layer's particles thinned along the flow, so that its strokes lie side by side
//! across the flow, each a stroke's length from the next along it, as Van Gogh hatched a cheek.
//!
//! In: a seeded layer (blue noise at the `across` spacing), each particle's flow direction, and
//! the spacing `along` the flow. Out: the particles that keep their distance, in their order.
//!
//! Blue noise at one spacing lays strokes longer than the spacing over one another at random
//! sideways offsets, so each shows as a sliver of its width: on the default portrait at 480 × 600
//! the stroke-id AOV changes every 1.4 pixels on average. Stripes keep most of each stroke in
//! view, and fewer, longer visible pieces also hold still through a turntable's sub-pixel warps.

use std::collections::HashMap;

use glam::Vec3;

use super::seed::Particle;
use crate::rng::{Purpose, hash};

/// Neighbours whose normals differ by more than this (cosine) lie on another sheet of the
/// surface (the far side of an ear or a lip) and do not crowd each other.
const SAME_SHEET: f32 = 0.3;

/// Keeps the particles no kept particle crowds, visited in an order drawn from their ids (random
/// sequential adsorption): `q` is crowded by `p` when it lies inside the ellipse of half-axes
/// `along` (on `p`'s flow direction) and `across` (beside it), both scaled by the pair's mean
/// size, on the same sheet of the surface. `directions[i]` is particle `i`'s unit flow
/// direction, perpendicular to its normal. The result does not depend on the thread count.
pub fn thin_along_flow(
    particles: Vec<Particle>,
    directions: &[Vec3],
    across: f32,
    along: f32,
    seed: u64,
) -> Vec<Particle> {
    assert_eq!(particles.len(), directions.len(), "a direction per particle");
    if particles.is_empty() || along <= across {
        return particles;
    }
    let largest = particles.iter().map(|p| p.size).fold(0.0f32, f32::max);
    let cell = (along * largest).max(f32::MIN_POSITIVE);
    let cell_of = |p: Vec3| (p / cell).floor().as_ivec3();
    let mut order: Vec<u32> = (0..particles.len() as u32).collect();
    order.sort_by_key(|&i| hash(&[seed, particles[i as usize].id as u64, Purpose::Stripes.key()]));
    let mut kept_in: HashMap<glam::IVec3, Vec<u32>> = HashMap::new();
    let mut keep = vec![false; particles.len()];
    for &i in &order {
        let p = &particles[i as usize];
        let home = cell_of(p.position);
        let crowded = (-1..=1).any(|dx| {
            (-1..=1).any(|dy| {
                (-1..=1).any(|dz| {
                    kept_in.get(&(home + glam::IVec3::new(dx, dy, dz))).is_some_and(|near| {
                        near.iter().any(|&j| {
                            let q = &particles[j as usize];
                            crowds(q, directions[j as usize], p, across, along)
                                || crowds(p, directions[i as usize], q, across, along)
                        })
                    })
                })
            })
        });
        if !crowded {
            keep[i as usize] = true;
            kept_in.entry(home).or_default().push(i);
        }
    }
    particles
        .into_iter()
        .zip(keep)
        .filter_map(|(p, k)| k.then_some(p))
        .collect()
}

/// Whether `q` lies inside `p`'s ellipse (flow direction `f` at `p`), on `p`'s sheet.
fn crowds(p: &Particle, f: Vec3, q: &Particle, across: f32, along: f32) -> bool {
    if p.normal.dot(q.normal) < SAME_SHEET {
        return false;
    }
    let scale = 0.5 * (p.size + q.size);
    let (a, b) = (along * scale, across * scale);
    let d = q.position - p.position;
    let side = p.normal.cross(f);
    let (x, y, z) = (d.dot(f) / a, d.dot(side) / b, d.dot(p.normal) / b);
    x * x + y * y < 1.0 && z.abs() < 1.0
}

#[cfg(test)]
mod tests {
    use super::*;

    fn particle(id: u32, x: f32, y: f32) -> Particle {
        Particle::at(Vec3::new(x, y, 0.0), Vec3::Z, id)
    }

    /// A jittered grid at spacing 1 on the plane z = 0.
    fn plane(n: u32) -> Vec<Particle> {
        (0..n * n)
            .map(|k| {
                let h = hash(&[k as u64]);
                let jx = (h & 0xffff) as f32 / 65536.0 - 0.5;
                let jy = ((h >> 16) & 0xffff) as f32 / 65536.0 - 0.5;
                particle(k, (k % n) as f32 + 0.3 * jx, (k / n) as f32 + 0.3 * jy)
            })
            .collect()
    }

    #[test]
    fn strokes_keep_a_length_apart_along_the_flow_and_a_width_beside_it() {
        let seeded = plane(60);
        let flow = vec![Vec3::X; seeded.len()];
        let kept = thin_along_flow(seeded.clone(), &flow, 1.0, 4.0, 7);
        // About one in four kept (the ellipse is four spacings long), none crowding another.
        let share = kept.len() as f32 / seeded.len() as f32;
        assert!((0.15..0.35).contains(&share), "kept {share}");
        for (i, p) in kept.iter().enumerate() {
            for q in &kept[i + 1..] {
                assert!(!crowds(p, Vec3::X, q, 1.0, 4.0), "{:?} {:?}", p.position, q.position);
            }
        }
        // Nearest neighbours lie beside each other (across the flow), not end to end.
        let (mut beside, mut behind) = (0, 0);
        for p in &kept {
            let nearest = kept
                .iter()
                .filter(|q| q.id != p.id)
                .min_by(|a, b| {
                    a.position
                        .distance(p.position)
                        .total_cmp(&b.position.distance(p.position))
                })
                .unwrap();
            let d = nearest.position - p.position;
            if d.y.abs() > d.x.abs() {
                beside += 1
            } else {
                behind += 1
            }
        }
        assert!(beside > 2 * behind, "beside {beside} behind {behind}");
    }

    #[test]
    fn the_other_sheet_and_isotropic_spacing_leave_particles_alone() {
        let seeded = plane(20);
        let flow = vec![Vec3::X; seeded.len()];
        assert_eq!(thin_along_flow(seeded.clone(), &flow, 1.0, 1.0, 7).len(), seeded.len());
        let mut back = particle(9999, 5.0, 5.0);
        back.normal = -Vec3::Z;
        assert!(!crowds(&seeded[105], Vec3::X, &back, 1.0, 4.0));
    }

    #[test]
    fn the_same_particles_whatever_their_input_order() {
        let seeded = plane(30);
        let flow = vec![Vec3::Y; seeded.len()];
        let ids = |ps: Vec<Particle>| {
            let mut v: Vec<u32> = ps.iter().map(|p| p.id).collect();
            v.sort();
            v
        };
        let forward = ids(thin_along_flow(seeded.clone(), &flow, 1.0, 3.0, 1));
        let reversed: Vec<Particle> = seeded.into_iter().rev().collect();
        assert_eq!(forward, ids(thin_along_flow(reversed, &flow, 1.0, 3.0, 1)));
    }
}
