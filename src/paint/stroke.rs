//! Stroke paths: a short curve traced from each particle along the flow field, on the surface.
//!
//! The walk moves in barycentric coordinates inside a triangle and crosses edges into the
//! neighbouring triangle (found through welded vertices, so UV seams do not stop it), turning
//! its direction into the new triangle's plane. It stops at open boundaries, at sharp creases
//! and where the field turns sharply, so a stroke never jumps across a fold. A turned stroke
//! (`paint::direction`) reads the flow at every step and turns it by its own fixed angle, so it
//! still curves with the surface.

use glam::{Vec2, Vec3};

use crate::field::flow::FlowField;
use crate::paint::direction::Turn;
use crate::particles::seed::Particle;
use crate::surface::geometry::Surface;
use crate::surface::trace::Tracer;
use crate::surface::walk::{self, Adjacency, SlideEnd};

/// Most points a path holds (both halves and the centre).
pub const MAX_POINTS: usize = 9;

/// The surface as strokes walk on it: triangles, their neighbours, and the BVH for stepping
/// from the open edge of one part onto the surface of another right beside it.
pub struct Walk<'a> {
    /// The triangles walked on.
    pub surface: &'a Surface,
    /// Their neighbours across each edge.
    pub adjacency: &'a Adjacency,
    /// The BVH over them, for the hops between parts.
    pub tracer: &'a Tracer,
}

impl Walk<'_> {
    /// At an open edge, the nearest surface of another part within `reach` below or above the
    /// point (hair resting on skin, a beard over the chin): its triangle and barycentrics.
    fn hop(&self, pos: Vec3, n: Vec3, part: u32, reach: f32) -> Option<(usize, Vec2)> {
        let mut best: Option<(f32, usize, Vec2)> = None;
        for side in [1.0f32, -1.0] {
            let origin = pos + n * (side * reach);
            if let Some(hit) = self
                .tracer
                .closest(origin, -n * side, 0.0)
                .filter(|h| h.t <= 2.0 * reach)
            {
                let t = hit.triangle as usize;
                let gap = (hit.t - reach).abs();
                if self.surface.triangle_part[t] != part && best.is_none_or(|b| gap < b.0) {
                    best = Some((gap, t, hit.bary));
                }
            }
        }
        best.map(|(_, t, bary)| (t, bary))
    }
}

/// A traced path: world points with their normals, from one end to the other.
#[derive(Debug, Clone, Copy)]
pub struct Path {
    /// World positions on the surface; the first `len` are the path.
    pub points: [Vec3; MAX_POINTS],
    /// Unit shading normals at those points.
    pub normals: [Vec3; MAX_POINTS],
    /// How many points the path holds (at least 1: the particle's own).
    pub len: usize,
    /// Index of the particle's own point.
    pub centre: usize,
}

/// How far a walk may turn before it stops: the cosine of the largest angle between successive
/// directions (field turns or creases), here 50°.
const MIN_TURN_COS: f32 = 0.64;

/// How far the surface may turn under a stroke before it stops: the cosine of the largest angle
/// between the normal at the particle and at a point of its path, here 50°. A painter lays a
/// stroke on one plane of the form and starts another where the plane turns, so a long hatch
/// stops short where the form turns fast: on the default portrait the main skin layer's strokes
/// within 1.5 cm of the eyes and the nose's tip are half as long as the face's others
/// (tests/look.rs). At 40° the beard's strokes, wrapping the jaw, lost a sixth of their visible
/// length (37.1 to 30.9 px).
const MIN_PLANE_COS: f32 = 0.643;

/// Traces a path of world length `length` centred on the particle, following `dir` (a unit
/// tangent at the particle, choosing which way along the line field is "forward"), and after it
/// the flow turned by `turn` at each step.
pub fn trace(walk: &Walk, flow: &FlowField, p: &Particle, dir: Vec3, turn: Turn, length: f32) -> Path {
    let half_steps = (MAX_POINTS - 1) / 2;
    let step = 0.5 * length / half_steps as f32;
    let forward = walk_from(walk, flow, p, dir, turn, step, half_steps);
    let backward = walk_from(walk, flow, p, -dir, turn, step, half_steps);
    let mut path = Path {
        points: [Vec3::ZERO; MAX_POINTS],
        normals: [Vec3::ZERO; MAX_POINTS],
        len: 0,
        centre: backward.len(),
    };
    for (pt, n) in backward
        .iter()
        .rev()
        .chain(std::iter::once(&(p.position, p.normal)))
        .chain(forward.iter())
    {
        path.points[path.len] = *pt;
        path.normals[path.len] = *n;
        path.len += 1;
    }
    path
}

/// Walks up to `steps` steps of world length `step` from the particle; returns the points reached.
fn walk_from(
    walk: &Walk,
    flow: &FlowField,
    p: &Particle,
    dir: Vec3,
    turn: Turn,
    step: f32,
    steps: usize,
) -> Vec<(Vec3, Vec3)> {
    let surface = walk.surface;
    let mut out = Vec::with_capacity(steps);
    let (mut t, mut bary, mut d) = (p.triangle as usize, p.bary, dir);
    'steps: for _ in 0..steps {
        let mut remaining = step;
        // At most a few hops from one part onto another within a step.
        for _ in 0..4 {
            let s = walk::slide(surface, walk.adjacency, t, bary, d, remaining, MIN_TURN_COS);
            (t, bary, d) = (s.triangle, s.bary, s.dir);
            match s.end {
                SlideEnd::Arrived => break,
                SlideEnd::Crease => break 'steps,
                SlideEnd::OpenEdge { remaining: left } => {
                    // An open edge: carry on over the other part lying right there, if one does.
                    let n_old = surface.face_normal(t);
                    let (pos, _, _) = surface.point(t, bary);
                    let Some((t2, b2)) = walk.hop(pos, n_old, surface.triangle_part[t], step) else {
                        break 'steps;
                    };
                    let n_new = surface.face_normal(t2);
                    if n_old.dot(n_new) < MIN_TURN_COS {
                        break 'steps;
                    }
                    (t, bary) = (t2, b2);
                    d = (d - n_new * d.dot(n_new)).try_normalize().unwrap_or(d);
                    remaining = left;
                }
            }
        }
        let (pos, n, _) = surface.point(t, bary);
        if n.dot(p.normal) < MIN_PLANE_COS {
            break;
        }
        out.push((pos, n));
        let f = turn.apply(flow.at(surface, t, bary, n), n);
        let f = if f.dot(d) < 0.0 { -f } else { f };
        if f.dot(d) < MIN_TURN_COS {
            break;
        }
        d = f;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::field::flow::{self, FlowMode};
    use crate::surface::geometry::{MeshData, Part, Vertices};
    use glam::Mat4;

    /// A tube of radius 1 along y, finely triangulated, with a UV-style seam (duplicated column).
    fn tube() -> Surface {
        let (na, nh) = (96, 60);
        let mut p = Vec::new();
        for h in 0..=nh {
            for a in 0..=na {
                // The last column repeats the first exactly, as a UV seam does.
                let t = (a % na) as f32 / na as f32 * std::f32::consts::TAU;
                p.push(Vec3::new(t.cos(), h as f32 * 0.05 - 1.5, t.sin()));
            }
        }
        let row = na as u32 + 1;
        let mut tris = Vec::new();
        for h in 0..nh as u32 {
            for a in 0..na as u32 {
                let i = h * row + a;
                tris.push([i, i + row + 1, i + 1]);
                tris.push([i, i + row, i + row + 1]);
            }
        }
        let mut m = MeshData::new(vec![Part {
            name: "tube".into(),
            base_color: Vec3::ONE,
            texture: None,
        }]);
        m.append(0, Vertices::new(&p), tris);
        Surface::assemble(vec![("tube".into(), Mat4::IDENTITY, m)])
    }

    fn walk_on<'a>(s: &'a Surface, adj: &'a Adjacency, tracer: &'a Tracer) -> Walk<'a> {
        Walk {
            surface: s,
            adjacency: adj,
            tracer,
        }
    }

    fn particle_at(s: &Surface, t: usize) -> Particle {
        let bary = Vec2::splat(1.0 / 3.0);
        let (position, normal, _) = s.point(t, bary);
        Particle {
            position,
            normal,
            triangle: t as u32,
            bary,
            id: 0,
            layer: 0,
            part: 0,
            size: 1.0,
        }
    }

    /// The path of world length `length` traced round the tube's rings, turned by `turn`, from a
    /// particle on triangle `t`.
    fn ring_path_turned(t: usize, length: f32, turn: Turn) -> (Particle, Path) {
        let s = tube();
        let adj = Adjacency::new(&s);
        let tracer = Tracer::new(&s);
        let field = flow::compute(&flow::Topology::new(&s), FlowMode::CurvatureMax);
        let p = particle_at(&s, t);
        let d = turn.apply(field.at(&s, t, p.bary, p.normal), p.normal);
        let path = trace(&walk_on(&s, &adj, &tracer), &field, &p, d, turn, length);
        (p, path)
    }

    /// The path of world length `length` traced round the tube's rings from a particle on
    /// triangle `t`.
    fn ring_path(t: usize, length: f32) -> (Particle, Path) {
        ring_path_turned(t, length, Turn::NONE)
    }

    #[test]
    fn paths_follow_rings_around_a_cylinder_across_the_seam() {
        // A particle next to the seam column (angle 0), halfway up.
        let (p, path) = ring_path((30 * 96) * 2, 1.2);
        assert_eq!(path.len, MAX_POINTS, "the walk crossed the seam without stopping");
        for q in &path.points[..path.len] {
            // On the surface, on the same ring.
            assert!((Vec2::new(q.x, q.z).length() - 1.0).abs() < 2e-3, "{q}");
            assert!(
                (q.y - p.position.y).abs() < 0.02,
                "{q} drifted from y = {}",
                p.position.y
            );
        }
        // The ends are the requested arc length apart along the ring (chord of a 1.2 rad arc).
        let chord = (path.points[0] - path.points[path.len - 1]).length();
        assert!((chord - 2.0 * (0.6f32).sin()).abs() < 0.03, "{chord}");
    }

    #[test]
    fn a_turned_path_winds_round_the_cylinder_as_a_helix() {
        let (_, path) = ring_path_turned((30 * 96) * 2 + 7, 1.2, Turn::new(30f32.to_radians()));
        assert_eq!(path.len, MAX_POINTS);
        // Unrolled, a helix at 30° to the rings: 1.2 sin 30° up the axis, 1.2 cos 30° round it.
        let (a, b) = (path.points[0], path.points[path.len - 1]);
        let round = (Vec2::new(a.x, a.z).angle_to(Vec2::new(b.x, b.z))).abs();
        assert!(((b.y - a.y).abs() - 0.6).abs() < 0.03, "{a} {b}");
        assert!((round - 1.2 * 30f32.to_radians().cos()).abs() < 0.03, "{round}");
        for q in &path.points[..path.len] {
            assert!((Vec2::new(q.x, q.z).length() - 1.0).abs() < 2e-3, "{q}");
        }
    }

    #[test]
    fn paths_stop_where_the_form_turns_away_from_the_particles_plane() {
        // Asked for 2.8 rad round a unit ring: 80° a half, more than the plane allows.
        let (p, path) = ring_path((30 * 96) * 2 + 40, 2.8);
        assert!(path.len < MAX_POINTS, "{} points", path.len);
        for n in &path.normals[..path.len] {
            assert!(n.dot(p.normal) >= MIN_PLANE_COS, "a point's normal turned {n}");
        }
        // Both halves still run as far as 50° allows less a step (0.3 rad): at least 33° each.
        let (first, last) = (path.normals[0], path.normals[path.len - 1]);
        assert!(
            first.dot(p.normal) < 0.84 && last.dot(p.normal) < 0.84,
            "{first} {last}"
        );
    }

    #[test]
    fn paths_stop_at_open_boundaries() {
        let s = tube();
        let adj = Adjacency::new(&s);
        let tracer = Tracer::new(&s);
        let field = flow::compute(&flow::Topology::new(&s), FlowMode::CurvatureMin);
        // Near the bottom rim, walking along the axis: one half is cut short.
        let p = particle_at(&s, 2 * 10);
        let d = field.at(&s, 20, p.bary, p.normal);
        let path = trace(&walk_on(&s, &adj, &tracer), &field, &p, d, Turn::NONE, 0.8);
        assert!(path.len < MAX_POINTS);
        assert!(path.points[..path.len].iter().all(|q| q.y >= -1.5 - 1e-4));
    }

    #[test]
    fn paths_step_from_one_part_onto_another_lying_beside_it() {
        // Two tubes end to end along y with a 1 mm overlap: parts of their own, no shared vertices.
        let low = tube();
        let mut high = low.clone();
        for q in high.positions.iter_mut() {
            q.y += 2.999;
            q.x *= 1.0005;
            q.z *= 1.0005;
        }
        let mut m0 = MeshData::new(vec![Part {
            name: "low".into(),
            base_color: Vec3::ONE,
            texture: None,
        }]);
        m0.append(0, Vertices::new(&low.positions), low.triangles.iter().copied());
        let mut m1 = MeshData::new(vec![Part {
            name: "high".into(),
            base_color: Vec3::ONE,
            texture: None,
        }]);
        m1.append(0, Vertices::new(&high.positions), high.triangles.iter().copied());
        let s = Surface::assemble(vec![
            ("low".into(), Mat4::IDENTITY, m0),
            ("high".into(), Mat4::IDENTITY, m1),
        ]);
        let (adj, tracer) = (Adjacency::new(&s), Tracer::new(&s));
        let field = flow::compute(&flow::Topology::new(&s), FlowMode::CurvatureMin);
        // Start near the top rim of the lower tube and walk up the axis across the join.
        let t = (58 * 96) * 2 + 11;
        let p = particle_at(&s, t);
        let path = trace(&walk_on(&s, &adj, &tracer), &field, &p, Vec3::Y, Turn::NONE, 0.6);
        let top = path.points[..path.len].iter().map(|q| q.y).fold(f32::MIN, f32::max);
        assert!(top > 1.55, "the path crossed onto the upper tube: top at y = {top}");
    }
}
