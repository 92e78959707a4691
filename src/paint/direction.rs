//! Direction as a painter sets it: each stroke follows the flow turned about the surface normal by
//! a fixed angle of its own, the sum of its layer's `angle` (a second hatch across the first), its
//! group's turn and its own jitter.
//!
//! A group is a patch of neighbouring strokes turned together: the turn is a field over the
//! surface in object space, a value per cell of a warped lattice `group_size` stroke widths
//! across, constant over the middle of a cell and blended smoothly across its faces. So strokes
//! in a patch lie parallel and patches differ, as Van Gogh hatched in short parallel groups whose
//! direction changes group to group; and since the turn is a function of the surface point and
//! the jitter a draw from the particle's own stream, a stroke's direction never depends on the
//! frame.

use glam::{Quat, Vec3};

use crate::noise;
use crate::particles::seed::Particle;
use crate::rng::{self, Purpose};

/// How a layer's strokes turn from the flow, in radians and world units.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Direction {
    /// The layer's angle to the flow, radians (counter-clockwise about the normal).
    pub angle: f32,
    /// The largest turn of a group, radians: each group turns by up to this either way.
    pub group_turn: f32,
    /// The groups' cell size, world units.
    pub group_size: f32,
    /// The largest turn of a stroke from its group's direction, radians (uniform either way).
    pub jitter: f32,
}

/// Half the width of the band across a cell face over which two groups' turns blend, as a share
/// of the cell. The cells are cubes cut by the surface, so a point keeps its own cell's turn only
/// where all three coordinates are in the middle: at 0.1 half the surface (0.8³), at 0.2 a fifth
/// (0.6³), and the groups smear into one another.
const BLEND: f32 = 0.1;

/// How far the lattice is warped, in cells: enough that the cells' faces do not run in straight
/// lines across the head.
const WARP: f32 = 0.35;

impl Direction {
    /// Whether every stroke follows the flow as it is.
    pub fn is_none(&self) -> bool {
        self.angle == 0.0 && self.group_turn == 0.0 && self.jitter == 0.0
    }

    /// The turn of the group at object-space point `pos`, radians, for the layer keyed `key`
    /// (a hash of the scene's seed and the layer).
    pub fn group_turn_at(&self, pos: Vec3, key: u64) -> f32 {
        if self.group_turn == 0.0 {
            return 0.0;
        }
        let seed = key as u32;
        // A fixed rotation keeps the cells' faces off the model's own axes.
        let q = Quat::from_xyzw(0.27, -0.41, 0.19, 0.85).normalize() * (pos / self.group_size);
        let warp = Vec3::new(
            noise::gradient_noise(q * 0.5, seed ^ 0x1),
            noise::gradient_noise(q * 0.5, seed ^ 0x2),
            noise::gradient_noise(q * 0.5, seed ^ 0x3),
        );
        // Cell values sit at the cells' centres: shifted by half a cell, the lattice's corners.
        let q = q + warp * WARP - Vec3::splat(0.5);
        let cell = q.floor();
        let f = q - cell;
        let w = [f.x, f.y, f.z].map(|t| noise::smoothstep(0.5 - BLEND, 0.5 + BLEND, t));
        let (ix, iy, iz) = (cell.x as i32, cell.y as i32, cell.z as i32);
        let value = |dx: i32, dy: i32, dz: i32| {
            let h = rng::hash(&[
                key,
                ix.wrapping_add(dx) as u32 as u64,
                iy.wrapping_add(dy) as u32 as u64,
                iz.wrapping_add(dz) as u32 as u64,
            ]);
            (h >> 40) as f32 * (2.0 / (1u64 << 24) as f32) - 1.0
        };
        let along_x = |dy, dz| noise::lerp(value(0, dy, dz), value(1, dy, dz), w[0]);
        let along_y = |dz| noise::lerp(along_x(0, dz), along_x(1, dz), w[1]);
        self.group_turn * noise::lerp(along_y(0), along_y(1), w[2])
    }

    /// Particle `p`'s fixed angle to the flow, radians: its layer's angle, its group's turn and
    /// its own jitter, drawn from its [`Purpose::StrokeAngle`] stream.
    pub fn stroke_angle(&self, p: &Particle, seed: u64) -> f32 {
        let group = self.group_turn_at(
            p.position,
            rng::hash(&[seed, p.layer as u64, Purpose::StrokeAngle.key()]),
        );
        let jitter = if self.jitter == 0.0 {
            0.0
        } else {
            self.jitter * p.stream(seed, Purpose::StrokeAngle).signed()
        };
        self.angle + group + jitter
    }
}

/// A fixed rotation about the surface normal, applied to the flow at every step of a walk.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Turn {
    cos: f32,
    sin: f32,
}

impl Turn {
    /// No turn: the flow as it is.
    pub const NONE: Turn = Turn { cos: 1.0, sin: 0.0 };

    /// A turn of `angle` radians, counter-clockwise about the normal.
    pub fn new(angle: f32) -> Turn {
        let (sin, cos) = angle.sin_cos();
        Turn { cos, sin }
    }

    /// `dir` (a unit tangent) turned about the unit normal `n`: still a unit tangent.
    #[inline]
    pub fn apply(&self, dir: Vec3, n: Vec3) -> Vec3 {
        if *self == Turn::NONE {
            return dir;
        }
        dir * self.cos + n.cross(dir) * self.sin
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_turn_keeps_the_tangent_unit_and_turns_it_by_its_angle() {
        let (d, n) = (Vec3::X, Vec3::Z);
        let t = Turn::new(60f32.to_radians()).apply(d, n);
        assert!((t.length() - 1.0).abs() < 1e-6 && t.dot(n).abs() < 1e-6);
        assert!((t.dot(d).acos().to_degrees() - 60.0).abs() < 1e-3, "{t}");
        assert!(t.y > 0.0, "counter-clockwise about +z: {t}");
        assert_eq!(Turn::NONE.apply(d, n), d);
    }

    #[test]
    fn groups_keep_their_turn_inside_a_cell_and_stay_within_the_amplitude() {
        let dir = Direction {
            group_turn: 0.5,
            group_size: 1.0,
            ..Direction::default()
        };
        let mut values = Vec::new();
        for i in 0..4000 {
            let p = Vec3::new(i as f32 * 0.173, (i % 37) as f32 * 0.29, (i % 11) as f32 * 0.61);
            let a = dir.group_turn_at(p, 7);
            assert!(a.abs() <= 0.5, "{a}");
            // A step of a hundredth of a cell turns the group by little: the field is smooth.
            let b = dir.group_turn_at(p + Vec3::splat(0.01), 7);
            assert!((a - b).abs() < 0.2, "{a} {b} at {p}");
            values.push(a);
        }
        // Spread over the amplitude: the groups differ.
        let mean_abs = values.iter().map(|v| v.abs()).sum::<f32>() / values.len() as f32;
        assert!(mean_abs > 0.15, "{mean_abs}");
    }
}
