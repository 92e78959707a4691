//! Known answers for the flow field: on a cylinder, a torus and a triaxial ellipsoid, each a
//! finely triangulated UV-style grid with a seam of duplicated vertices, the fields must follow
//! the true principal directions, stay tangent and unit, and run smoothly across the seam.

use std::collections::HashMap;

use glam::{Mat4, Quat, Vec3};
use impasto::field::flow::{self, FlowField, FlowMode, Topology};
use impasto::surface::geometry::{MeshData, Part, Surface, Vertices};

/// The true differential geometry at a point: unit normal and the two principal directions
/// with their curvatures (any order, any sign convention).
struct Frame {
    normal: Vec3,
    principal: [(Vec3, f32); 2],
}

/// How the grid's v ends close up (u always wraps round with a seam).
#[derive(Clone, Copy, PartialEq)]
enum Ends {
    /// Open rims (a tube).
    Open,
    /// The last row repeats the first (a torus: a second seam).
    Seam,
    /// Each end row collapses to one pole point.
    Poles,
}

/// An analytic surface as a mesh. The grid vertices are welded here by their grid identity, not
/// by the library's rule, so the test does not trust the code it checks.
struct Analytic {
    name: &'static str,
    surface: Surface,
    /// Surface vertex → grid-welded vertex.
    id: Vec<u32>,
    /// Per grid-welded vertex: one surface vertex, whether it lies on a seam, and its true frame.
    rep: Vec<usize>,
    seam: Vec<bool>,
    truth: Vec<Frame>,
    edges: Vec<(u32, u32)>,
}

/// A (nu + 1) × (nv + 1) grid of `f(u, v)` over [0, 1]². Seam copies are computed from the same
/// canonical parameters as the vertices they repeat, so their positions are bit-identical.
fn grid(
    name: &'static str,
    (nu, nv): (usize, usize),
    ends: Ends,
    f: impl Fn(f32, f32) -> Vec3,
    truth: impl Fn(Vec3) -> Frame,
) -> Analytic {
    let canonical = |i: usize, j: usize| match ends {
        Ends::Poles if j == 0 || j == nv => (0, j),
        Ends::Seam => (i % nu, j % nv),
        _ => (i % nu, j),
    };
    let mut index: HashMap<(usize, usize), u32> = HashMap::new();
    let (mut positions, mut id, mut rep, mut seam) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for j in 0..=nv {
        for i in 0..=nu {
            let (ci, cj) = canonical(i, j);
            let p = f(ci as f32 / nu as f32, cj as f32 / nv as f32);
            let next = index.len() as u32;
            let w = *index.entry((ci, cj)).or_insert(next);
            if w == next {
                rep.push(positions.len());
                let pole = ends == Ends::Poles && (cj == 0 || cj == nv);
                seam.push(!pole && (ci == 0 || (ends == Ends::Seam && cj == 0)));
            }
            positions.push(p);
            id.push(w);
        }
    }
    let at = |i: usize, j: usize| (j * (nu + 1) + i) as u32;
    let mut triangles = Vec::new();
    for j in 0..nv {
        for i in 0..nu {
            for t in [
                [at(i, j), at(i + 1, j), at(i + 1, j + 1)],
                [at(i, j), at(i + 1, j + 1), at(i, j + 1)],
            ] {
                let w = t.map(|v| id[v as usize]);
                if w[0] != w[1] && w[1] != w[2] && w[0] != w[2] {
                    triangles.push(t);
                }
            }
        }
    }
    let mut edges: Vec<(u32, u32)> = triangles
        .iter()
        .flat_map(|t| (0..3).map(move |k| (t[k], t[(k + 1) % 3])))
        .map(|(a, b)| {
            let (a, b) = (id[a as usize], id[b as usize]);
            (a.min(b), a.max(b))
        })
        .collect();
    edges.sort_unstable();
    edges.dedup();
    let mut m = MeshData::new(vec![Part {
        name: name.into(),
        base_color: Vec3::ONE,
        texture: None,
    }]);
    m.append(0, Vertices::new(&positions), triangles);
    let surface = Surface::assemble(vec![(name.into(), Mat4::IDENTITY, m)]);
    let truth = rep.iter().map(|&v| truth(positions[v])).collect();
    Analytic {
        name,
        surface,
        id,
        rep,
        seam,
        truth,
        edges,
    }
}

/// Radius 1 around the y axis, y in [-2, 2], rims included (they cost about 0.15°).
fn cylinder() -> Analytic {
    grid(
        "cylinder",
        (128, 96),
        Ends::Open,
        |u, v| {
            let a = u * std::f32::consts::TAU;
            Vec3::new(a.cos(), 4.0 * v - 2.0, a.sin())
        },
        |p| {
            let normal = Vec3::new(p.x, 0.0, p.z).normalize();
            let ring = Vec3::Y.cross(normal);
            Frame {
                normal,
                principal: [(ring, 1.0), (Vec3::Y, 0.0)],
            }
        },
    )
}

/// R = 1, r = 0.35 around the z axis. Principal directions: the meridians (the tube's small
/// circles, curvature 1/r) and the parallels (curvature cos v / (R + r cos v)).
fn torus() -> Analytic {
    let (big, small) = (1.0f32, 0.35f32);
    grid(
        "torus",
        (256, 96),
        Ends::Seam,
        move |u, v| {
            let (a, b) = (u * std::f32::consts::TAU, v * std::f32::consts::TAU);
            let rho = big + small * b.cos();
            Vec3::new(rho * a.cos(), rho * a.sin(), small * b.sin())
        },
        move |p| {
            let radial = Vec3::new(p.x, p.y, 0.0).normalize();
            let normal = (p - radial * big).normalize();
            let parallel = Vec3::Z.cross(radial);
            let meridian = normal.cross(parallel);
            let cos_v = normal.dot(radial);
            Frame {
                normal,
                principal: [(meridian, 1.0 / small), (parallel, cos_v / (big + small * cos_v))],
            }
        },
    )
}

/// Radii 1, 0.7, 0.5 along x, y, z, as a latitude-longitude grid with poles on z. The truth comes
/// from the implicit form F = x²/a² + y²/b² + z²/c²: the shape operator is the Hessian of F
/// restricted to the tangent plane over |∇F|, so its eigenvectors there are the lines of
/// curvature. Its four umbilics lie in the xz plane.
fn ellipsoid() -> Analytic {
    let radii = Vec3::new(1.0, 0.7, 0.5);
    grid(
        "ellipsoid",
        (192, 128),
        Ends::Poles,
        move |u, v| {
            let (a, b) = (u * std::f32::consts::TAU, v * std::f32::consts::PI);
            radii * Vec3::new(b.sin() * a.cos(), b.sin() * a.sin(), b.cos())
        },
        move |p| {
            let hessian = (radii * radii).recip();
            let grad = p * hessian;
            let normal = grad.normalize();
            let t1 = flow::any_tangent(normal);
            let t2 = normal.cross(t1);
            let form = |x: Vec3, y: Vec3| (x * hessian).dot(y) / grad.length();
            let (a, b, c) = (form(t1, t1), form(t1, t2), form(t2, t2));
            let theta = 0.5 * (2.0 * b).atan2(a - c);
            let d1 = t1 * theta.cos() + t2 * theta.sin();
            let r = (0.25 * (a - c) * (a - c) + b * b).sqrt();
            let half = 0.5 * (a + c);
            Frame {
                normal,
                principal: [(d1, half + r), (normal.cross(d1), half - r)],
            }
        },
    )
}

impl Frame {
    /// The true direction of the field `mode` asks for: the larger or smaller |k|.
    fn direction(&self, mode: FlowMode) -> Vec3 {
        let [(d1, k1), (d2, k2)] = self.principal;
        let first_is_max = k1.abs() >= k2.abs();
        match (mode, first_is_max) {
            (FlowMode::CurvatureMax, true) | (FlowMode::CurvatureMin, false) => d1,
            _ => d2,
        }
    }

    /// Where the curvature clearly picks a direction: |k1 − k2| ≥ 20% of |k1| + |k2|.
    fn confident(&self) -> bool {
        let [(_, k1), (_, k2)] = self.principal;
        (k1 - k2).abs() >= 0.2 * (k1.abs() + k2.abs())
    }
}

/// The angle between two line directions (t ≡ −t), in degrees; atan2 stays exact near 0°, where acos does not.
fn line_angle(a: Vec3, b: Vec3) -> f32 {
    a.cross(b).length().atan2(a.dot(b).abs()).to_degrees()
}

fn mean(values: impl Iterator<Item = f32>) -> f32 {
    let (sum, n) = values.fold((0.0f64, 0usize), |(s, n), v| (s + v as f64, n + 1));
    (sum / n.max(1) as f64) as f32
}

fn field(s: &Analytic, mode: FlowMode) -> (Topology, FlowField) {
    let topo = Topology::new(&s.surface);
    let f = flow::compute(&topo, mode);
    (topo, f)
}

/// Mean angular error against the truth on confident vertices, after
/// checking that every tangent is unit and perpendicular to the welded vertex normal.
fn angular_error(s: &Analytic, mode: FlowMode) -> f32 {
    let (topo, f) = field(s, mode);
    assert_eq!(topo.positions.len(), s.rep.len(), "{}: the seam must weld", s.name);
    assert_eq!(f.tangent.len(), s.surface.positions.len());
    for (v, t) in f.tangent.iter().enumerate() {
        let n = topo.normals[topo.welded[v] as usize];
        assert!(
            (t.length() - 1.0).abs() < 1e-4,
            "{}: |t| = {} at {v}",
            s.name,
            t.length()
        );
        assert!(t.dot(n).abs() < 1e-3, "{}: t·n = {} at {v}", s.name, t.dot(n));
    }
    let err = mean(
        (0..s.rep.len())
            .filter(|&w| s.truth[w].confident())
            .map(|w| line_angle(f.tangent[s.rep[w]], s.truth[w].direction(mode))),
    );
    eprintln!("{} {mode:?}: mean angular error {err:.3}°", s.name);
    err
}

fn assert_follows_principal_directions(s: &Analytic) {
    for mode in [FlowMode::CurvatureMax, FlowMode::CurvatureMin] {
        let err = angular_error(s, mode);
        assert!(
            err < 5.0,
            "{} {mode:?}: mean angular error {err:.2}° (limit 5°)",
            s.name
        );
    }
}

#[test]
fn cylinder_follows_its_axis_and_rings() {
    assert_follows_principal_directions(&cylinder());
}

#[test]
fn torus_follows_its_meridians_and_parallels() {
    assert_follows_principal_directions(&torus());
}

#[test]
fn ellipsoid_follows_its_lines_of_curvature() {
    assert_follows_principal_directions(&ellipsoid());
}

/// Mean angle between the fields at the two ends of each edge: over all edges, then over the
/// confident edges touching a seam and the other confident ones (the ellipsoid's seam runs through
/// two umbilics, where any line field turns fast). The neighbour's direction is first carried into
/// the vertex's tangent plane by the rotation between their true normals, so a field that turns
/// only because the surface does (the rings of a cylinder) counts as smooth.
fn smoothness(s: &Analytic, f: &FlowField) -> (f32, f32, f32) {
    let angle = |&(a, b): &(u32, u32)| {
        let (a, b) = (a as usize, b as usize);
        let carry = Quat::from_rotation_arc(s.truth[b].normal, s.truth[a].normal);
        line_angle(f.tangent[s.rep[a]], carry * f.tangent[s.rep[b]])
    };
    let on_seam = |e: &&(u32, u32)| s.seam[e.0 as usize] || s.seam[e.1 as usize];
    let confident = |e: &&(u32, u32)| s.truth[e.0 as usize].confident() && s.truth[e.1 as usize].confident();
    (
        mean(s.edges.iter().map(angle)),
        mean(s.edges.iter().filter(on_seam).filter(confident).map(angle)),
        mean(s.edges.iter().filter(|e| !on_seam(e)).filter(confident).map(angle)),
    )
}

#[test]
fn fields_are_smooth_and_continuous_across_seams() {
    for s in [cylinder(), torus(), ellipsoid()] {
        for mode in [FlowMode::CurvatureMax, FlowMode::CurvatureMin] {
            let (_, f) = field(&s, mode);
            // Welded copies carry the same direction.
            for (v, &w) in s.id.iter().enumerate() {
                assert_eq!(
                    f.tangent[v], f.tangent[s.rep[w as usize]],
                    "{}: copies of {v} disagree",
                    s.name
                );
            }
            let (all, seam, rest) = smoothness(&s, &f);
            eprintln!(
                "{} {mode:?}: neighbour angle {all:.2}° (seam {seam:.2}°, elsewhere {rest:.2}°)",
                s.name
            );
            assert!(all < 3.0, "{} {mode:?}: mean neighbour angle {all:.2}°", s.name);
            assert!(
                seam <= 1.5 * rest + 0.5,
                "{} {mode:?}: the seam shows: {seam:.2}° across it, {rest:.2}° elsewhere",
                s.name
            );
        }
    }
}

#[test]
fn the_field_does_not_depend_on_the_thread_count() {
    // The torus has 24.6k welded vertices: several chunks of the solver's sums.
    let s = torus();
    let topo = Topology::new(&s.surface);
    let on = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| flow::compute(&topo, FlowMode::CurvatureMin).tangent)
    };
    assert!(on(1) == on(3), "1 and 3 threads must give the same field");
}
