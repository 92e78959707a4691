//! Moving a point along the surface: triangle neighbours across edges, and sliding from one
//! triangle into the next.
//!
//! Edges are matched through vertices welded by exact position, so UV seams (split vertices)
//! do not stop a walk; open edges and non-manifold edges (three or more triangles) do. Stroke
//! tracing and particle relaxation both slide this way.

use glam::{Vec2, Vec3};
use rayon::prelude::*;

use crate::surface::geometry::Surface;

/// Triangle neighbours across each edge (edge k runs from corner k to corner k + 1).
pub struct Adjacency {
    across: Vec<[u32; 3]>,
}

/// An `across` entry for an edge without exactly one neighbour (open or non-manifold).
const NONE: u32 = u32::MAX;

impl Adjacency {
    /// Links triangles sharing an edge of welded vertices, where exactly two triangles share it.
    /// Built by sorting (welding, then edges) rather than hashing: ~0.15 s per million triangles.
    pub fn new(surface: &Surface) -> Adjacency {
        Adjacency::from_welded(surface, &weld(&surface.positions))
    }

    /// The same, from a welding already made (`welded[v]` equal for vertices at one position,
    /// as `flow::Topology` has it), so the render does not weld twice.
    pub fn from_welded(surface: &Surface, welded: &[u32]) -> Adjacency {
        let mut edges: Vec<(u64, u32)> = surface
            .triangles
            .par_iter()
            .enumerate()
            .flat_map_iter(|(t, tri)| {
                let w = tri.map(|i| welded[i as usize]);
                (0..3).filter_map(move |k| {
                    let (a, b) = (w[k], w[(k + 1) % 3]);
                    (a != b).then(|| ((a.min(b) as u64) << 32 | a.max(b) as u64, (t as u32) << 2 | k as u32))
                })
            })
            .collect();
        edges.par_sort_unstable();
        let mut across = vec![[NONE; 3]; surface.triangles.len()];
        let mut i = 0;
        while i < edges.len() {
            let mut j = i + 1;
            while j < edges.len() && edges[j].0 == edges[i].0 {
                j += 1;
            }
            if j - i == 2 {
                let (h0, h1) = (edges[i].1, edges[i + 1].1);
                across[(h0 >> 2) as usize][(h0 & 3) as usize] = h1 >> 2;
                across[(h1 >> 2) as usize][(h1 & 3) as usize] = h0 >> 2;
            }
            i = j;
        }
        Adjacency { across }
    }

    /// The triangle across edge `edge` of `t`, if exactly one other triangle shares it.
    pub fn across(&self, t: usize, edge: usize) -> Option<usize> {
        let n = self.across[t][edge];
        (n != NONE).then_some(n as usize)
    }
}

/// Welded vertex index per vertex: the smallest index holding the same position bits.
fn weld(positions: &[Vec3]) -> Vec<u32> {
    let mut keyed: Vec<([u32; 3], u32)> = positions
        .par_iter()
        .enumerate()
        .map(|(i, p)| (p.to_array().map(f32::to_bits), i as u32))
        .collect();
    keyed.par_sort_unstable();
    let mut welded = vec![0u32; positions.len()];
    let mut first = 0;
    for (k, &(key, i)) in keyed.iter().enumerate() {
        if k == 0 || key != keyed[k - 1].0 {
            first = i;
        }
        welded[i as usize] = first;
    }
    welded
}

/// How a slide ended.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SlideEnd {
    /// The whole length was travelled.
    Arrived,
    /// An open edge was reached with `remaining` length left.
    OpenEdge {
        /// The length not travelled, world units.
        remaining: f32,
    },
    /// The next triangle turns by more than the allowed angle (or is degenerate).
    Crease,
}

/// A point on the surface with the direction it travels in (a unit tangent of its triangle).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Slide {
    /// The triangle the point is on.
    pub triangle: usize,
    /// Its barycentric (u, v) there.
    pub bary: Vec2,
    /// The direction it travels in, turned into that triangle's plane.
    pub dir: Vec3,
    /// Why the slide stopped.
    pub end: SlideEnd,
}

/// Slides `length` from barycentric `bary` of triangle `t` along the unit tangent `dir`,
/// crossing edges into neighbouring triangles (at most 64) and turning the direction into each
/// new triangle's plane. Stops before a triangle whose face normal turns from the last one by
/// more than `acos(min_turn_cos)`. Where a fold turns the direction back over the edge it came in
/// by, it follows that edge; at a vertex where no face holds the direction (a spike), it leaves
/// along the edge nearest it; triangles too thin for f32 are passed through; a crossing that would
/// land off the next triangle (rounding in slivers) stops the walk rather than jumping.
pub fn slide(
    surface: &Surface,
    adjacency: &Adjacency,
    t: usize,
    bary: Vec2,
    dir: Vec3,
    length: f32,
    min_turn_cos: f32,
) -> Slide {
    let (mut t, mut bary, mut d) = (t, bary, dir);
    let mut remaining = length;
    // The edge of `t` the walk came in by, and how many edges in a row it crossed without moving
    // (by less than `still`).
    let (mut entry, mut stuck): (Option<usize>, u32) = (None, 0);
    let still = 1e-4 * length;
    for _ in 0..64 {
        let tri = surface.corners(t);
        if stuck >= 4 {
            // Caught at a vertex, going round its fan: no face there holds the direction (a spike
            // in a scan). Leave by this face, along its edge from that corner nearest the
            // direction, a hair inside.
            let w = [1.0 - bary.x - bary.y, bary.x, bary.y];
            let k = (0..3).max_by(|&i, &j| w[i].total_cmp(&w[j])).unwrap_or(0);
            let edges = [tri[(k + 1) % 3] - tri[k], tri[(k + 2) % 3] - tri[k]].map(Vec3::normalize_or_zero);
            d = if d.dot(edges[0]) >= d.dot(edges[1]) {
                edges[0]
            } else {
                edges[1]
            };
            bary = bary.lerp(Vec2::splat(1.0 / 3.0), 1e-3);
            (entry, stuck) = (None, 0);
        }
        let [a, b, _] = tri;
        let (e1, e2) = (b - a, tri[2] - a);
        // Barycentric velocity (du, dv) of direction d within the triangle's plane.
        let (g11, g12, g22, det) = gram(tri);
        if det <= 0.0 {
            return Slide {
                triangle: t,
                bary,
                dir: d,
                end: SlideEnd::Crease,
            };
        }
        let velocity = |d: Vec3| {
            let (r1, r2) = (d.dot(e1), d.dot(e2));
            Vec2::new(g22 * r1 - g12 * r2, g11 * r2 - g12 * r1) / det
        };
        // Distance along d to each edge but `skip`: where a barycentric weight reaches zero.
        let exit_of = |vel: Vec2, skip: Option<usize>| {
            let w0 = 1.0 - bary.x - bary.y;
            let mut exit = (f32::INFINITY, 3usize);
            for (weight, rate, edge) in [(w0, -(vel.x + vel.y), 1usize), (bary.x, vel.x, 2), (bary.y, vel.y, 0)] {
                if rate < 0.0 && skip != Some(edge) {
                    let s = -weight / rate;
                    if s < exit.0 {
                        exit = (s.max(0.0), edge);
                    }
                }
            }
            exit
        };
        let mut vel = velocity(d);
        let mut exit = exit_of(vel, None);
        if let Some(e) = entry
            && exit.1 == e
            && exit.0 <= still
        {
            // Across a fold the direction, turned into this plane, can point straight back over
            // the edge it came in by (and would turn back again on the other side): follow the
            // edge instead.
            let along = (tri[(e + 1) % 3] - tri[e]).normalize_or_zero();
            let toward = d.dot(along);
            if along == Vec3::ZERO || toward == 0.0 {
                return Slide {
                    triangle: t,
                    bary,
                    dir: d,
                    end: SlideEnd::Crease,
                };
            }
            d = along * toward.signum();
            vel = velocity(d);
            exit = exit_of(vel, Some(e));
        }
        if exit.0 >= remaining {
            return Slide {
                triangle: t,
                bary: clamp_bary(bary + vel * remaining),
                dir: d,
                end: SlideEnd::Arrived,
            };
        }
        bary = clamp_bary(bary + vel * exit.0);
        remaining -= exit.0;
        stuck = if exit.0 > still { 0 } else { stuck + 1 };
        let Some(next) = adjacency.across(t, exit.1) else {
            return Slide {
                triangle: t,
                bary,
                dir: d,
                end: SlideEnd::OpenEdge { remaining },
            };
        };
        let pos = a + e1 * bary.x + e2 * bary.y;
        // Slivers too thin for f32 barycentrics have no plane to walk in, and no width: pass
        // through them to the first proper triangle ahead.
        let (mut from, mut next) = (t, next);
        for hop in 0.. {
            if gram(surface.corners(next)).3 > 0.0 {
                break;
            }
            let ahead = |m: usize| (surface.corners(m).iter().sum::<Vec3>() / 3.0 - pos).dot(d);
            let beyond = (0..3)
                .filter_map(|e| adjacency.across(next, e))
                .filter(|&m| m != from)
                .max_by(|&m, &k| ahead(m).total_cmp(&ahead(k)));
            match beyond {
                Some(m) if hop < 8 => (from, next) = (next, m),
                _ => {
                    return Slide {
                        triangle: t,
                        bary,
                        dir: d,
                        end: SlideEnd::Crease,
                    };
                }
            }
        }
        let n_new = surface.face_normal(next);
        if surface.face_normal(t).dot(n_new) < min_turn_cos {
            return Slide {
                triangle: t,
                bary,
                dir: d,
                end: SlideEnd::Crease,
            };
        }
        entry = (0..3).find(|&e| adjacency.across(next, e) == Some(from));
        let arrival = match entry {
            Some(e) if from == t => across_edge(surface, t, bary, exit.1, next, e),
            _ => barycentric(surface, next, pos),
        };
        if surface.position(next, arrival).distance(pos) > 1e-3 * longest_edge(surface, next) {
            // The point does not lie on the triangle across (rounding in a sliver): stop here.
            return Slide {
                triangle: t,
                bary,
                dir: d,
                end: SlideEnd::Crease,
            };
        }
        (t, bary) = (next, arrival);
        d = (d - n_new * d.dot(n_new)).try_normalize().unwrap_or(d);
    }
    Slide {
        triangle: t,
        bary,
        dir: d,
        end: SlideEnd::Arrived,
    }
}

/// Carries on a [`slide`] that stopped at an open edge (a border of the mesh) along that edge, by
/// the part of the rest that runs along it: the relaxation presses points along a border instead
/// of stopping them there. Any other slide is returned as it is.
pub fn along_border(surface: &Surface, adjacency: &Adjacency, first: Slide, min_turn_cos: f32) -> Slide {
    let SlideEnd::OpenEdge { remaining } = first.end else {
        return first;
    };
    let tri = surface.corners(first.triangle);
    let w = [1.0 - first.bary.x - first.bary.y, first.bary.x, first.bary.y];
    // The edge the walk stopped on: the one whose opposite corner has the least weight.
    let edge = (0..3)
        .min_by(|&i, &k| w[(i + 2) % 3].total_cmp(&w[(k + 2) % 3]))
        .unwrap_or(0);
    let along = (tri[(edge + 1) % 3] - tri[edge]).normalize_or_zero();
    let toward = first.dir.dot(along);
    if along == Vec3::ZERO || toward == 0.0 {
        return first;
    }
    // A hair inside, so that running along the edge does not read as leaving by it.
    let inside = first.bary.lerp(Vec2::splat(1.0 / 3.0), 1e-4);
    let length = remaining * toward.abs();
    slide(
        surface,
        adjacency,
        first.triangle,
        inside,
        along * toward.signum(),
        length,
        min_turn_cos,
    )
}

/// The Gram matrix (e1·e1, e1·e2, e2·e2) of a triangle's edges from its first corner, and its
/// determinant (not positive for a triangle too thin to hold barycentrics in f32).
fn gram([a, b, c]: [Vec3; 3]) -> (f32, f32, f32, f32) {
    let (e1, e2) = (b - a, c - a);
    let (g11, g12, g22) = (e1.dot(e1), e1.dot(e2), e2.dot(e2));
    (g11, g12, g22, g11 * g22 - g12 * g12)
}

fn longest_edge(surface: &Surface, t: usize) -> f32 {
    let [a, b, c] = surface.corners(t);
    a.distance(b).max(b.distance(c)).max(c.distance(a))
}

/// Barycentrics pulled back inside the triangle (rounding at an edge can step just outside).
fn clamp_bary(uv: Vec2) -> Vec2 {
    let uv = uv.max(Vec2::ZERO);
    let s = uv.x + uv.y;
    if s > 1.0 { uv / s } else { uv }
}

/// Barycentric (u, v) of `p` projected into triangle `t`, clamped inside it.
fn barycentric(surface: &Surface, t: usize, p: Vec3) -> Vec2 {
    let [a, b, c] = surface.corners(t);
    let (e1, e2, q) = (b - a, c - a, p - a);
    // By cross products rather than the Gram matrix, whose condition number is the square of the
    // triangle's: slivers keep their precision.
    let n = e1.cross(e2);
    let nn = n.dot(n).max(1e-30);
    clamp_bary(Vec2::new(q.cross(e2).dot(n), e1.cross(q).dot(n)) / nn)
}

/// Barycentrics in triangle `to` of the point at barycentrics `bary` on edge `edge` of triangle
/// `from`, which `to` shares: the same fraction along the shared edge, exactly.
fn across_edge(surface: &Surface, from: usize, bary: Vec2, edge: usize, to: usize, to_edge: usize) -> Vec2 {
    let w = [1.0 - bary.x - bary.y, bary.x, bary.y];
    let (w_start, w_end) = (w[edge], w[(edge + 1) % 3]);
    let sum = w_start + w_end;
    let along = if sum > 0.0 { w_end / sum } else { 0.5 };
    let start = surface.positions[surface.triangles[from][edge] as usize];
    let corner = |k: usize| surface.positions[surface.triangles[to][k] as usize];
    let (k0, k1) = (to_edge, (to_edge + 1) % 3);
    let mut v = [0.0f32; 3];
    // The shared edge may run either way round in `to`.
    if corner(k0).distance_squared(start) <= corner(k1).distance_squared(start) {
        (v[k0], v[k1]) = (1.0 - along, along);
    } else {
        (v[k0], v[k1]) = (along, 1.0 - along);
    }
    Vec2::new(v[1], v[2])
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::surface::geometry::{MeshData, Part, Vertices};
    use glam::Mat4;

    /// The unit square z = 0 as an n×n grid, its right half a separate vertex block whose left
    /// column repeats the left half's right column exactly (a UV seam at x = 0.5).
    fn seamed_square(n: u32) -> Surface {
        let mut m = MeshData::new(vec![Part {
            name: "sq".into(),
            base_color: Vec3::ONE,
            texture: None,
        }]);
        for half in 0..2 {
            let cols = n / 2;
            let mut p = Vec::new();
            for j in 0..=n {
                for i in 0..=cols {
                    p.push(Vec3::new((half * cols + i) as f32 / n as f32, j as f32 / n as f32, 0.0));
                }
            }
            let row = cols + 1;
            let mut tris = Vec::new();
            for j in 0..n {
                for i in 0..cols {
                    let a = j * row + i;
                    tris.push([a, a + 1, a + row + 1]);
                    tris.push([a, a + row + 1, a + row]);
                }
            }
            m.append(0, Vertices::new(&p), tris);
        }
        Surface::assemble(vec![("sq".into(), Mat4::IDENTITY, m)])
    }

    fn locate(s: &Surface, p: Vec3) -> (usize, Vec2) {
        (0..s.triangles.len())
            .map(|t| (t, barycentric(s, t, p)))
            .min_by(|a, b| {
                let d = |x: &(usize, Vec2)| s.position(x.0, x.1).distance(p);
                d(a).total_cmp(&d(b))
            })
            .unwrap()
    }

    /// Vertical strips of the unit square's right half, each half as wide as the last, down to
    /// widths at f32 resolution near x = 1 (slivers of aspect ratio up to 10^7).
    fn strips() -> Surface {
        let mut m = MeshData::new(vec![Part {
            name: "strips".into(),
            base_color: Vec3::ONE,
            texture: None,
        }]);
        let mut xs = vec![0.5f32];
        let mut w = 0.25f32;
        while xs[xs.len() - 1] + w < 1.0 - 1e-7 {
            xs.push(xs[xs.len() - 1] + w);
            w *= 0.5;
        }
        xs.push(1.0);
        let p: Vec<Vec3> = xs
            .iter()
            .flat_map(|&x| [Vec3::new(x, 0.0, 0.0), Vec3::new(x, 1.0, 0.0)])
            .collect();
        let tris: Vec<[u32; 3]> = (1..xs.len() as u32)
            .flat_map(|k| {
                let (a, b, c, d) = (2 * k - 2, 2 * k - 1, 2 * k, 2 * k + 1);
                [[a, c, d], [a, d, b]]
            })
            .collect();
        m.append(0, Vertices::new(&p), tris);
        Surface::assemble(vec![("strips".into(), Mat4::IDENTITY, m)])
    }

    #[test]
    fn walks_straight_through_slivers() {
        // A walk in a plane ends near the straight line it set out along, not much farther than
        // its length, however thin the triangles it crosses. Strips narrower than about 1e-6 are
        // degenerate in f32 and passed through, which costs up to ~1e-4 of accuracy; a walk that
        // stepped into them as into any triangle would jump by up to 0.6.
        let s = strips();
        let adj = Adjacency::new(&s);
        for k in 0..40 {
            let start = Vec3::new(0.998 + 1e-5 * k as f32, 0.1 + 0.02 * k as f32, 0.0);
            let angle = -1.2 + 0.06 * k as f32;
            let dir = Vec3::new(angle.cos(), angle.sin(), 0.0);
            let (t, bary) = locate(&s, start);
            let from = s.position(t, bary);
            let end = slide(&s, &adj, t, bary, dir, 0.0015, -1.0);
            let off = s.position(end.triangle, end.bary) - from;
            let across = off.cross(dir).length();
            assert!(across < 5e-4, "walk {k} left its line by {across}: {end:?}");
            assert!(off.length() <= 0.0015 + 5e-4, "walk {k} went {}", off.length());
        }
    }

    #[test]
    fn never_arrives_without_moving_off_a_spike() {
        // From the corner of a thin tetrahedron (a spike in a scan: 3 faces meeting at sharp
        // angles), in every direction in each face. Turned into each face in turn, some
        // directions keep leaving by the next edge at the tip, round the fan; the walk must then
        // say it stopped, not that it arrived where it started.
        let mut m = MeshData::new(vec![Part {
            name: "spike".into(),
            base_color: Vec3::ONE,
            texture: None,
        }]);
        let p = [
            Vec3::new(0.0, 0.0, 3.0),
            Vec3::new(1.0, 0.0, 0.0),
            Vec3::new(-0.5, 0.8, 0.0),
            Vec3::new(-0.4, -0.9, 0.0),
        ];
        m.append(0, Vertices::new(&p), vec![[0, 1, 2], [0, 2, 3], [0, 3, 1], [1, 3, 2]]);
        let s = Surface::assemble(vec![("spike".into(), Mat4::IDENTITY, m)]);
        let adj = Adjacency::new(&s);
        for t in 0..3 {
            let [apex, b, _] = s.corners(t);
            let (u, n) = ((b - apex).normalize(), s.face_normal(t));
            let v = n.cross(u);
            for k in 0..16 {
                let a = k as f32 / 16.0 * std::f32::consts::TAU;
                let dir = u * a.cos() + v * a.sin();
                let end = slide(&s, &adj, t, Vec2::ZERO, dir, 0.3, -1.0);
                let moved = s.position(end.triangle, end.bary).distance(apex);
                assert!(
                    end.end != SlideEnd::Arrived || moved > 0.15,
                    "arrived {moved} from the tip: {end:?}"
                );
            }
        }
    }

    #[test]
    fn presses_along_a_border() {
        // Into the bottom border at 0.8 down per unit: it meets it after 0.0625 of the 0.2, then
        // runs along it by the along-border part of the rest, 0.6 * 0.1375.
        let s = seamed_square(8);
        let adj = Adjacency::new(&s);
        let (t, bary) = locate(&s, Vec3::new(0.5, 0.05, 0.0));
        let dir = Vec3::new(0.6, -0.8, 0.0);
        let stop = slide(&s, &adj, t, bary, dir, 0.2, -1.0);
        assert!(matches!(stop.end, SlideEnd::OpenEdge { .. }), "{stop:?}");
        let end = along_border(&s, &adj, stop, -1.0);
        let at = s.position(end.triangle, end.bary);
        assert!(at.distance(Vec3::new(0.62, 0.0, 0.0)) < 1e-4, "ended at {at}");
    }

    #[test]
    fn seams_link_and_borders_stay_open() {
        let s = seamed_square(8);
        let adj = Adjacency::new(&s);
        let open = (0..s.triangles.len())
            .flat_map(|t| (0..3).map(move |e| (t, e)))
            .filter(|&(t, e)| adj.across(t, e).is_none())
            .count();
        // Only the square's outline is open: 4 sides of 8 edges each.
        assert_eq!(open, 32);
        // The flow's welding links the same triangles.
        let topo = crate::field::flow::Topology::new(&s);
        let shared = Adjacency::from_welded(&s, &topo.welded);
        for t in 0..s.triangles.len() {
            for e in 0..3 {
                assert_eq!(adj.across(t, e), shared.across(t, e));
            }
        }
    }

    #[test]
    fn slides_the_exact_length_across_a_seam_and_stops_at_the_border() {
        let s = seamed_square(8);
        let adj = Adjacency::new(&s);
        let (t, bary) = locate(&s, Vec3::new(0.2, 0.33, 0.0));
        let dir = Vec3::new(1.0, 0.5, 0.0).normalize();
        let end = slide(&s, &adj, t, bary, dir, 0.5, 0.9);
        assert_eq!(end.end, SlideEnd::Arrived);
        let reached = s.position(end.triangle, end.bary);
        assert!(
            reached.distance(Vec3::new(0.2, 0.33, 0.0) + dir * 0.5) < 1e-5,
            "{reached}"
        );
        assert!(reached.x > 0.5, "the slide crossed the seam");

        let end = slide(&s, &adj, t, bary, Vec3::X, 1.0, 0.9);
        let SlideEnd::OpenEdge { remaining } = end.end else {
            panic!("{:?}", end.end)
        };
        assert!((remaining - 0.2).abs() < 1e-5, "{remaining}");
        assert!((s.position(end.triangle, end.bary).x - 1.0).abs() < 1e-5);
    }
}
