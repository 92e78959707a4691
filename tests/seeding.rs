//! Stroke particles on meshes built to be hard: triangle areas spread over a factor of 10⁶, UVs
//! crowded into a corner, seams, re-triangulation. Density must follow area only.

mod common;

use glam::{Mat4, Vec2, Vec3};
use impasto::particles::seed::{self, Count, Density, Mask, Placement, Region, Shape};
use impasto::surface::geometry::{MeshData, Part, Surface, Vertices};
use impasto::surface::walk::Adjacency;

fn part() -> Part {
    Part {
        name: "p".into(),
        base_color: Vec3::ONE,
        texture: None,
    }
}

/// Positions, triangles and optional UVs of one piece of a test mesh.
type Piece = (Vec<Vec3>, Vec<[u32; 3]>, Option<Vec<Vec2>>);

fn surface(pieces: Vec<Piece>) -> Surface {
    let mut m = MeshData::new(vec![part()]);
    for (p, t, uv) in &pieces {
        m.append(
            0,
            Vertices {
                uvs: uv.as_deref(),
                ..Vertices::new(p)
            },
            t.iter().copied(),
        );
    }
    Surface::assemble(vec![("m".into(), Mat4::IDENTITY, m)])
}

/// The unit square, left half two big triangles, right half columns whose widths shrink
/// geometrically, so triangle areas span more than six orders of magnitude.
fn graded_square(uvs: bool) -> Surface {
    let left = vec![Vec3::ZERO, Vec3::new(0.5, 0.0, 0.0), Vec3::new(0.5, 1.0, 0.0), Vec3::Y];
    let mut xs = vec![0.5f32];
    let mut w = 0.25f32;
    while xs.last().copied().unwrap_or(1.0) + w < 1.0 - 1e-7 && w > 1e-7 {
        xs.push(xs.last().copied().unwrap_or(0.5) + w);
        w *= 0.5;
    }
    xs.push(1.0);
    let mut right = Vec::new();
    let mut tris = Vec::new();
    for (k, &x) in xs.iter().enumerate() {
        right.push(Vec3::new(x, 0.0, 0.0));
        right.push(Vec3::new(x, 1.0, 0.0));
        if k > 0 {
            let (a, b, c, d) = (2 * k as u32 - 2, 2 * k as u32 - 1, 2 * k as u32, 2 * k as u32 + 1);
            tris.push([a, c, d]);
            tris.push([a, d, b]);
        }
    }
    // UVs crowded into one corner, nothing like the 3D layout.
    let uv = |n: usize| uvs.then(|| (0..n).map(|i| Vec2::splat(1e-4 * i as f32)).collect());
    let (nl, nr) = (left.len(), right.len());
    surface(vec![(left, vec![[0, 1, 2], [0, 2, 3]], uv(nl)), (right, tris, uv(nr))])
}

fn areas_spread(s: &Surface) -> f32 {
    let a: Vec<f32> = (0..s.triangles.len()).map(|t| s.triangle_area(t)).collect();
    a.iter().cloned().fold(0.0, f32::max) / a.iter().cloned().fold(f32::MAX, f32::min)
}

/// Counts in a 4 × 4 grid of square regions: each must be within ±5% of the mean.
fn assert_even(ps: &[seed::Particle]) {
    let mut counts = [0usize; 16];
    for p in ps {
        let (i, j) = (
            ((p.position.x * 4.0) as usize).min(3),
            ((p.position.y * 4.0) as usize).min(3),
        );
        counts[j * 4 + i] += 1;
    }
    let mean = ps.len() as f32 / 16.0;
    assert!(mean >= 400.0);
    for (r, &c) in counts.iter().enumerate() {
        assert!(
            (c as f32 / mean - 1.0).abs() <= 0.05,
            "region {r}: {c} particles, mean {mean}: {counts:?}"
        );
    }
}

#[test]
fn density_ignores_triangle_sizes_and_uvs() {
    let s = graded_square(false);
    assert!(
        areas_spread(&s) > 1e6,
        "the test mesh must be hard: spread {}",
        areas_spread(&s)
    );
    let place = Placement::uniform(0, vec![], Count::Amount(12_000));
    let ps = seed::seed_layer(&s, &Adjacency::new(&s), None, 11, &place);
    assert!((ps.len() as f32 - 12_000.0).abs() <= 120.0, "{}", ps.len());
    assert_even(&ps);
    assert!(
        ps.iter()
            .all(|p| p.position.z == 0.0 && (0.0..=1.0).contains(&p.position.x))
    );
    let st = seed::stats(&s, &[], &ps);
    // The issue asks 0.70; the relaxation reaches its last level's 0.76 (a margin for regressions).
    assert!(st.relative_radius >= 0.74, "relative radius {}", st.relative_radius);
    eprintln!("graded square: {st:?}");
    assert!(
        st.density_cv < 0.03,
        "density CV across triangle sizes {}",
        st.density_cv
    );
    // UVs are never read: crowding them into a corner changes nothing at all.
    let crowded = graded_square(true);
    let with_uvs = seed::seed_layer(&crowded, &Adjacency::new(&crowded), None, 11, &place);
    assert_eq!(ps, with_uvs);
}

/// A UV sphere of radius 1 (latitude-longitude, seam at longitude 0 with duplicated vertices).
fn uv_sphere(n_lat: usize, n_lon: usize) -> Surface {
    let mut p = Vec::new();
    for i in 0..=n_lat {
        let th = std::f32::consts::PI * i as f32 / n_lat as f32;
        for j in 0..=n_lon {
            let ph = std::f32::consts::TAU * j as f32 / n_lon as f32;
            p.push(Vec3::new(th.sin() * ph.cos(), th.cos(), th.sin() * ph.sin()));
        }
    }
    let mut t = Vec::new();
    let row = n_lon as u32 + 1;
    for i in 0..n_lat as u32 {
        for j in 0..n_lon as u32 {
            let (a, b, c, d) = (i * row + j, i * row + j + 1, (i + 1) * row + j, (i + 1) * row + j + 1);
            if i > 0 {
                t.push([a, b, c]);
            }
            if i + 1 < n_lat as u32 {
                t.push([b, d, c]);
            }
        }
    }
    surface(vec![(p, t, None)])
}

/// An icosphere of radius 1: the same surface, triangulated the other way.
fn icosphere(levels: usize) -> Surface {
    let g = (1.0 + 5f32.sqrt()) / 2.0;
    let mut p: Vec<Vec3> = [
        [-1.0, g, 0.0],
        [1.0, g, 0.0],
        [-1.0, -g, 0.0],
        [1.0, -g, 0.0],
        [0.0, -1.0, g],
        [0.0, 1.0, g],
        [0.0, -1.0, -g],
        [0.0, 1.0, -g],
        [g, 0.0, -1.0],
        [g, 0.0, 1.0],
        [-g, 0.0, -1.0],
        [-g, 0.0, 1.0],
    ]
    .iter()
    .map(|v| Vec3::from(*v).normalize())
    .collect();
    let t: Vec<[u32; 3]> = vec![
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ];
    let mut s = surface(vec![(p.clone(), t, None)]);
    for _ in 0..levels {
        s = s.subdivided();
    }
    for v in s.positions.iter_mut() {
        *v = v.normalize();
    }
    p.clear();
    s
}

#[test]
fn retriangulating_the_surface_keeps_density_and_spacing() {
    let place = Placement::uniform(0, vec![], Count::Spacing(0.05));
    let a = uv_sphere(90, 180);
    let b = icosphere(5);
    let pa = seed::seed_layer(&a, &Adjacency::new(&a), None, 5, &place);
    let pb = seed::seed_layer(&b, &Adjacency::new(&b), None, 5, &place);
    let (sa, sb) = (seed::stats(&a, &[], &pa), seed::stats(&b, &[], &pb));
    let density = |s: &seed::SeedStats| s.count as f64 / s.area;
    assert!((density(&sa) / density(&sb) - 1.0).abs() < 0.01, "{sa:?} {sb:?}");
    assert!((sa.relative_radius - sb.relative_radius).abs() < 0.08, "{sa:?} {sb:?}");
    assert!(
        sa.relative_radius >= 0.74 && sb.relative_radius >= 0.74,
        "{sa:?} {sb:?}"
    );
    assert!((sa.mean_nearest - sb.mean_nearest).abs() < 0.02, "{sa:?} {sb:?}");
    eprintln!("uv sphere: {sa:?}\nicosphere: {sb:?}");
    // Every particle is on the surface (the flat triangles sit within their sagitta of the sphere).
    for p in pa.iter().chain(&pb) {
        assert!((p.position.length() - 1.0).abs() < 2e-3, "{}", p.position.length());
    }
    // Poles (tiny UV-sphere triangles) are as dense as the equator.
    let polar = pa.iter().filter(|p| p.position.y.abs() > 0.8).count() as f64;
    let cap_area = 2.0 * std::f64::consts::PI * 0.2 * 2.0;
    assert!((polar / cap_area / (pa.len() as f64 / sa.area) - 1.0).abs() < 0.05);
}

#[test]
fn same_particles_whatever_the_thread_count() {
    let s = uv_sphere(40, 80);
    let place = Placement::uniform(2, vec![], Count::Amount(5000));
    let run = |n| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .unwrap()
            .install(|| seed::seed_layer(&s, &Adjacency::new(&s), None, 9, &place))
    };
    assert_eq!(run(1), run(2));
}

#[test]
fn density_regions_and_soft_masks() {
    let s = graded_square(false);
    // Half the spacing inside a disc: four times the density, half the stroke size.
    let disc = Region {
        shape: Shape::Sphere {
            centre: Vec3::new(0.3, 0.5, 0.0),
            radius: 0.15,
        },
        falloff: 0.0,
        invert: false,
    };
    let place = Placement {
        density: vec![Density {
            region: disc,
            scale: 0.5,
        }],
        ..Placement::uniform(0, vec![], Count::Spacing(0.02))
    };
    let ps = seed::seed_layer(&s, &Adjacency::new(&s), None, 1, &place);
    let inside = |p: &&seed::Particle| (p.position - Vec3::new(0.3, 0.5, 0.0)).length() < 0.13;
    let far = |p: &&seed::Particle| p.position.x > 0.6;
    let din = ps.iter().filter(inside).count() as f32 / (std::f32::consts::PI * 0.13 * 0.13);
    let dout = ps.iter().filter(far).count() as f32 / 0.4;
    assert!((din / dout - 4.0).abs() < 0.4, "density ratio {}", din / dout);
    assert!(ps.iter().filter(inside).all(|p| p.size < 0.6));

    // A soft mask falling from 1 at x = 0.25 to 0 at x = 0.75 thins the strokes; none beyond.
    let ramp = Region {
        shape: Shape::Plane {
            point: Vec3::new(0.25, 0.0, 0.0),
            normal: -Vec3::X,
        },
        falloff: 0.5,
        invert: false,
    };
    let masked = Placement {
        masks: vec![Mask::Region(ramp)],
        ..Placement::uniform(0, vec![], Count::Spacing(0.01))
    };
    let ps = seed::seed_layer(&s, &Adjacency::new(&s), None, 1, &masked);
    let band =
        |lo: f32, hi: f32| ps.iter().filter(|p| p.position.x >= lo && p.position.x < hi).count() as f32 / (hi - lo);
    let full = band(0.0, 0.25);
    let mid = band(0.45, 0.55);
    assert!(
        (mid / full - 0.5).abs() < 0.08,
        "half-mask density ratio {}",
        mid / full
    );
    assert_eq!(band(0.76, 1.0), 0.0);
    // The thinned set stays blue noise: its neighbours spread out as the density drops
    // (random thinning of blue noise would leave many close pairs).
    let nn = |lo: f32, hi: f32| {
        let pts: Vec<Vec3> = ps
            .iter()
            .filter(|p| p.position.x >= lo && p.position.x < hi)
            .map(|p| p.position)
            .collect();
        impasto::particles::mean_nearest_neighbour(&pts)
    };
    let expected = nn(0.0, 0.25) * (full / mid).sqrt();
    assert!(
        nn(0.4, 0.6) > 0.9 * expected,
        "mean nearest neighbour {} in the half band, {expected} expected",
        nn(0.4, 0.6)
    );
}

#[test]
fn one_layer_changing_leaves_others_identical() {
    let s = uv_sphere(30, 60);
    let a = Placement::uniform(0, vec![], Count::Amount(3000));
    let before = seed::seed_layer(&s, &Adjacency::new(&s), None, 4, &a);
    let _other = seed::seed_layer(
        &s,
        &Adjacency::new(&s),
        None,
        4,
        &Placement::uniform(1, vec![], Count::Amount(777)),
    );
    assert_eq!(before, seed::seed_layer(&s, &Adjacency::new(&s), None, 4, &a));
    assert!(before.iter().all(|p| p.id >> seed::ID_RANK_BITS == 0));
}

#[test]
fn real_head_scan_is_seeded_evenly() {
    let Some(path) = common::mesh("snowden.obj") else {
        return;
    };
    let s = Surface::assemble(impasto::surface::load::load_mesh_file(&path).unwrap());
    let adjacency = Adjacency::new(&s);
    let seeded = |amount: u32, seed: u64| {
        let ps = seed::seed_layer(
            &s,
            &adjacency,
            None,
            seed,
            &Placement::uniform(0, vec![], Count::Amount(amount)),
        );
        assert_eq!(ps.len(), amount as usize);
        seed::stats(&s, &[], &ps)
    };
    let st = seeded(50_000, 3);
    // Euclidean spacing thins folds a little (hair curls), so small triangles hold slightly fewer.
    assert!(st.density_cv < 0.05, "{st:?}");
    assert!(st.mean_nearest > 0.80, "{st:?}");
    // Pairs facing each other across thin parts (ears) part sideways, so the scan's closest pair
    // is no closer than a plane's.
    assert!(st.relative_radius >= 0.74, "{st:?}");

    // Sparser, the bust's thin plates are about 0.6 d_max thick: a pair facing across one has to
    // move about half d_max sideways to part (it stayed at 0.63 d_max when a point could drift
    // only 0.35 d_max from where elimination put it; seed 7 stayed at 0.74 with 30 repair
    // iterations instead of 80).
    for seed in [1, 7] {
        let st = seeded(30_000, seed);
        assert!(st.relative_radius >= 0.75, "seed {seed}: {st:?}");
    }
}

#[test]
fn vertex_colour_and_curvature_masks() {
    // A strip whose vertex colour is red on the left edge and black on the right: density follows red.
    let p = vec![Vec3::ZERO, Vec3::X, Vec3::new(1.0, 1.0, 0.0), Vec3::Y];
    let colors = vec![Vec3::X, Vec3::ZERO, Vec3::ZERO, Vec3::X];
    let mut m = MeshData::new(vec![part()]);
    m.append(
        0,
        Vertices {
            colors: Some(&colors),
            ..Vertices::new(&p)
        },
        [[0, 1, 2], [0, 2, 3]],
    );
    let s = Surface::assemble(vec![("m".into(), Mat4::IDENTITY, m)]);
    let place = Placement {
        masks: vec![Mask::VertexColor(0)],
        ..Placement::uniform(0, vec![], Count::Spacing(0.01))
    };
    let ps = seed::seed_layer(&s, &Adjacency::new(&s), None, 2, &place);
    let left = ps.iter().filter(|p| p.position.x < 0.25).count();
    let right = ps.iter().filter(|p| p.position.x > 0.75).count();
    assert!(left > 5 * right.max(1), "left {left}, right {right}");

    // On a unit sphere (mean curvature 1) a convex mask with radius 2 keeps everything, a concave none.
    let sphere = icosphere(3);
    let topo = impasto::field::flow::Topology::new(&sphere);
    let h = impasto::field::flow::mean_curvature(&topo);
    let with = |convex| Placement {
        masks: vec![Mask::Curvature { convex, scale: 0.5 }],
        ..Placement::uniform(0, vec![], Count::Amount(2000))
    };
    assert_eq!(
        seed::seed_layer(&sphere, &Adjacency::new(&sphere), Some(&h), 2, &with(true)).len(),
        2000
    );
    assert!(seed::seed_layer(&sphere, &Adjacency::new(&sphere), Some(&h), 2, &with(false)).is_empty());
}

/// Relaxation slides particles along the surface, but never off the layer's parts or into a
/// hard mask's zero: here the two parts share the seam's vertices, so the walk could cross.
#[test]
fn relaxation_keeps_to_the_layer_parts_and_masks() {
    let named = |name: &str| Part {
        name: name.into(),
        ..part()
    };
    let mut m = MeshData::new(vec![named("left"), named("right")]);
    for (k, x0) in [0.0f32, 0.5].into_iter().enumerate() {
        let p = [
            Vec3::new(x0, 0.0, 0.0),
            Vec3::new(x0 + 0.5, 0.0, 0.0),
            Vec3::new(x0 + 0.5, 1.0, 0.0),
            Vec3::new(x0, 1.0, 0.0),
        ];
        m.append(k as u32, Vertices::new(&p), [[0, 1, 2], [0, 2, 3]]);
    }
    let s = Surface::assemble(vec![("m".into(), Mat4::IDENTITY, m)]);
    let adjacency = Adjacency::new(&s);
    let left = Placement::uniform(0, vec![0], Count::Amount(20_000));
    let ps = seed::seed_layer(&s, &adjacency, None, 3, &left);
    assert_eq!(ps.len(), 20_000);
    let bad: Vec<_> = ps
        .iter()
        .filter(|p| !(p.part == 0 && p.position.x <= 0.5))
        .take(3)
        .collect();
    assert!(bad.is_empty(), "a particle left part 0: {bad:?}");
    // A hard-edged region mask over both parts: nothing may slide out of it.
    let disc = Region {
        shape: Shape::Sphere {
            centre: Vec3::new(0.5, 0.5, 0.0),
            radius: 0.3,
        },
        falloff: 0.0,
        invert: false,
    };
    let masked = Placement {
        masks: vec![Mask::Region(disc)],
        ..Placement::uniform(1, vec![], Count::Amount(2000))
    };
    let ps = seed::seed_layer(&s, &adjacency, None, 3, &masked);
    assert_eq!(ps.len(), 2000);
    assert!(
        ps.iter().all(|p| disc.weight(p.position) > 0.0),
        "a particle left the mask"
    );
}
