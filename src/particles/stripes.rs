//! Stripes: a layer's particles thinned along the flow, so that its strokes lie side by side
//! across the flow, each a stroke's length from the next along it, as Van Gogh hatched a cheek.
//!
//! In: a seeded layer (blue noise at the `across` spacing), each particle's flow direction, the
//! spacing `along` the flow and the strokes' footprint. Out: the particles that keep their
//! distance, and then those no kept stroke covers, in their order.
//!
//! Keeping distance alone leaves holes: random sequential adsorption jams with gaps up to twice
//! the spacing between neighbours, and the brushes paint only part of a stroke's rectangle, so
//! on the default portrait 42% of the coat (one layer, three spacings along) showed the smooth
//! base. A second pass over the same order puts back every seeded particle that lies outside
//! every kept stroke's [`Footprint`], so the layer covers its part wherever it was seeded.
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

/// The share of a stroke's length and of its width that its brush paints more than half opaque
/// (the stroke-id buffer's test): the built-in brushes' rows and columns at least 30% such run
/// 63–89% and 62–80% of theirs. At 0.75 and 0.6 the default portrait's skin layers took twice
/// their strokes and covered all but 0.1% of the skin, the more strokes stacking in each cell
/// and flattening the face's value steps (0.048 to 0.045).
pub const CORE_ALONG: f32 = 0.85;
/// See [`CORE_ALONG`].
pub const CORE_ACROSS: f32 = 0.75;

/// The part of the surface a stroke surely paints, at size factor 1: an ellipse of half-axes
/// `along` (on its flow direction) and `across` (beside it), world units, scaled by the particle's
/// size.
#[derive(Debug, Clone, Copy)]
pub struct Footprint {
    /// Half-axis along the flow.
    pub along: f32,
    /// Half-axis across it.
    pub across: f32,
}

impl Footprint {
    /// The footprint of strokes `width` wide and `length` long (world units, size factor 1): the
    /// brush's opaque core, [`CORE_ALONG`] and [`CORE_ACROSS`] of them.
    pub fn of_stroke(width: f32, length: f32) -> Footprint {
        Footprint {
            along: 0.5 * CORE_ALONG * length,
            across: 0.5 * CORE_ACROSS * width,
        }
    }
}

/// Keeps the particles no kept particle crowds, visited in an order drawn from their ids (random
/// sequential adsorption): `q` is crowded by `p` when it lies inside the ellipse of half-axes
/// `along` (on `p`'s flow direction) and `across` (beside it), both scaled by the pair's mean
/// size, on the same sheet of the surface. Then, with a `footprint`, keeps in the same order each
/// particle that lies outside every kept particle's, so no seeded place is left unpainted (a
/// masked layer takes none: its mask's thinning is what it paints).
/// `directions[i]` is particle `i`'s unit flow direction, perpendicular to its normal. The result
/// does not depend on the thread count.
pub fn thin_along_flow(
    particles: Vec<Particle>,
    directions: &[Vec3],
    across: f32,
    along: f32,
    footprint: Option<Footprint>,
    seed: u64,
) -> Vec<Particle> {
    assert_eq!(particles.len(), directions.len(), "a direction per particle");
    if particles.is_empty() || along <= across {
        return particles;
    }
    let largest = particles.iter().map(|p| p.size).fold(0.0f32, f32::max);
    let reach = footprint.map_or(along, |f| along.max(f.along));
    let cell = (reach * largest).max(f32::MIN_POSITIVE);
    let cell_of = |p: Vec3| (p / cell).floor().as_ivec3();
    let mut order: Vec<u32> = (0..particles.len() as u32).collect();
    order.sort_by_key(|&i| hash(&[seed, particles[i as usize].id as u64, Purpose::Stripes.key()]));
    let mut kept_in: HashMap<glam::IVec3, Vec<u32>> = HashMap::new();
    let mut keep = vec![false; particles.len()];
    // Whether a kept particle near particle `i` meets `test(kept, i)`.
    let any_kept = |kept_in: &HashMap<glam::IVec3, Vec<u32>>, i: u32, test: &dyn Fn(usize, usize) -> bool| {
        let home = cell_of(particles[i as usize].position);
        (-1..=1).any(|dx| {
            (-1..=1).any(|dy| {
                (-1..=1).any(|dz| {
                    kept_in
                        .get(&(home + glam::IVec3::new(dx, dy, dz)))
                        .is_some_and(|near| near.iter().any(|&j| test(j as usize, i as usize)))
                })
            })
        })
    };
    let crowded = |j: usize, i: usize| {
        let (p, q) = (&particles[i], &particles[j]);
        let scale = 0.5 * (p.size + q.size);
        let (a, b) = (along * scale, across * scale);
        within(q, directions[j], p, a, b) || within(p, directions[i], q, a, b)
    };
    let covered = |j: usize, i: usize| {
        let q = &particles[j];
        footprint.is_none_or(|f| within(q, directions[j], &particles[i], f.along * q.size, f.across * q.size))
    };
    let passes: &[&dyn Fn(usize, usize) -> bool] = match footprint {
        Some(_) => &[&crowded, &covered],
        None => &[&crowded],
    };
    for pass in passes {
        for &i in &order {
            if !keep[i as usize] && !any_kept(&kept_in, i, pass) {
                keep[i as usize] = true;
                kept_in
                    .entry(cell_of(particles[i as usize].position))
                    .or_default()
                    .push(i);
            }
        }
    }
    particles
        .into_iter()
        .zip(keep)
        .filter_map(|(p, k)| k.then_some(p))
        .collect()
}

/// Whether `q` lies inside the ellipse of half-axes `a` along `p`'s flow direction `f` and `b`
/// beside it, on `p`'s sheet.
fn within(p: &Particle, f: Vec3, q: &Particle, a: f32, b: f32) -> bool {
    if p.normal.dot(q.normal) < SAME_SHEET {
        return false;
    }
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
        let kept = thin_along_flow(seeded.clone(), &flow, 1.0, 4.0, None, 7);
        // About one in four kept (the ellipse is four spacings long), none crowding another.
        let share = kept.len() as f32 / seeded.len() as f32;
        assert!((0.15..0.35).contains(&share), "kept {share}");
        for (i, p) in kept.iter().enumerate() {
            for q in &kept[i + 1..] {
                assert!(!within(p, Vec3::X, q, 4.0, 1.0), "{:?} {:?}", p.position, q.position);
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
        let foot = Some(Footprint::of_stroke(1.0, 3.0));
        assert_eq!(
            thin_along_flow(seeded.clone(), &flow, 1.0, 1.0, foot, 7).len(),
            seeded.len()
        );
        let mut back = particle(9999, 5.0, 5.0);
        back.normal = -Vec3::Z;
        assert!(!within(&seeded[105], Vec3::X, &back, 4.0, 1.0));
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
        let small = Some(Footprint::of_stroke(1.0, 3.0));
        let forward = ids(thin_along_flow(seeded.clone(), &flow, 1.0, 3.0, small, 1));
        let reversed: Vec<Particle> = seeded.into_iter().rev().collect();
        assert_eq!(forward, ids(thin_along_flow(reversed, &flow, 1.0, 3.0, small, 1)));
    }

    #[test]
    fn every_seeded_place_lies_in_a_kept_strokes_footprint() {
        // Strokes a spacing wide and three long, thinned to four spacings along: their opaque
        // cores are shorter than the stripes' spacing, so distance alone leaves places bare.
        let seeded = plane(60);
        let flow = vec![Vec3::X; seeded.len()];
        let foot = Footprint::of_stroke(1.0, 3.0);
        let covered_by =
            |kept: &[Particle], p: &Particle| kept.iter().any(|q| within(q, Vec3::X, p, foot.along, foot.across));
        let spaced = thin_along_flow(seeded.clone(), &flow, 1.0, 4.0, None, 7);
        let bare = seeded.iter().filter(|p| !covered_by(&spaced, p)).count();
        assert!(
            bare > seeded.len() / 5,
            "{bare} of {} bare by distance alone",
            seeded.len()
        );
        let kept = thin_along_flow(seeded.clone(), &flow, 1.0, 4.0, Some(foot), 7);
        assert!(seeded.iter().all(|p| covered_by(&kept, p)));
        // The spaced strokes stay, and some seeded particles are still thinned out.
        assert!(spaced.iter().all(|p| kept.iter().any(|q| q.id == p.id)));
        assert!(kept.len() < seeded.len(), "kept all {}", kept.len());
    }
}
