//! The tangent flow field: a unit line field per vertex from principal curvature, smoothed on the mesh.
//!
//! It never reads UVs: vertices split at UV seams are welded by position first, so the field is
//! continuous across seams. The field is the minimiser of Knöppel et al.'s smoothness energy with
//! parallel transport plus a data term (see `LineSystem`), found by conjugate gradients.
//!
//! Why conjugate gradients: `benches/flow.rs`, one criterion run on two shared cores (medians;
//! the whole field, topology included; smoothness = mean angle between neighbouring lines,
//! alignment = mean angle to the confident curvature directions). The exact solve is better than
//! the Jacobi rounds the field used before (which had converged: 100 or 1000 rounds change
//! nothing), but its factor grows faster than the mesh; gradients reach its field in 16–20 rounds,
//! faster than the Jacobi rounds, in linear memory and without a dependency.
//!
//! | head scan, smoothing | time | smoothness | alignment | from the exact solve |
//! |---|---|---|---|---|
//! | 54.6k vertices, conjugate gradients | 97.6 ms | 8.18° | 2.30° | 0.09° |
//! | 54.6k, 30 Jacobi rounds with sign alignment | 130 ms | 8.86° | 3.57° | 6.3° |
//! | 54.6k, sparse Cholesky (faer) | 215 ms | 8.19° | 2.30° | 0 |
//! | 3.5M, conjugate gradients | 7.97 s | 7.00° | 2.80° | 0.17° |
//! | 3.5M, Jacobi | 11.3 s | 8.79° | 4.59° | 7.7° |
//! | 3.5M, sparse Cholesky | 47.5 s (one solve), 8 GB | 6.99° | 2.80° | 0 |

use glam::{DVec2, Mat3, Vec2, Vec3};
use rayon::prelude::*;

use crate::noise::smoothstep;
use crate::surface::geometry::Surface;
/// Which principal direction a field follows: the scene file's `flow` vocabulary.
pub use crate::vocab::FlowMode;

/// Vertices welded by position, with one-ring neighbours: the mesh as the flow sees it.
/// Welded normals are area-weighted face normals, so a mesh's own split normals do not matter.
pub struct Topology {
    /// Surface vertex → welded vertex.
    pub welded: Vec<u32>,
    /// Welded vertex positions.
    pub positions: Vec<Vec3>,
    /// Welded vertex normals, unit.
    pub normals: Vec<Vec3>,
    /// CSR adjacency: neighbours of welded vertex v are `neighbours[offsets[v]..offsets[v + 1]]`.
    pub offsets: Vec<u32>,
    /// The neighbours of every welded vertex, in CSR order (see `offsets`).
    pub neighbours: Vec<u32>,
    /// Triangles in welded indices (degenerate after welding dropped).
    pub triangles: Vec<[u32; 3]>,
}

impl Topology {
    /// Welds `surface` by position bits (welded vertices numbered in order of first
    /// occurrence) and gathers each welded vertex's sorted one-ring.
    pub fn new(surface: &Surface) -> Topology {
        // Sorting (position bits, index) pairs groups each position's vertices, its first
        // vertex leading: 15 ms on the head's 264k vertices where a hash map took 90.
        let mut keyed: Vec<([u32; 3], u32)> = surface
            .positions
            .par_iter()
            .enumerate()
            .map(|(i, p)| (p.to_array().map(f32::to_bits), i as u32))
            .collect();
        keyed.par_sort_unstable();
        let mut first = vec![0u32; surface.positions.len()];
        for (k, &(key, i)) in keyed.iter().enumerate() {
            first[i as usize] = if k > 0 && keyed[k - 1].0 == key {
                first[keyed[k - 1].1 as usize]
            } else {
                i
            };
        }
        let mut positions = Vec::new();
        let mut welded = vec![0u32; first.len()];
        for v in 0..first.len() {
            welded[v] = if first[v] as usize == v {
                positions.push(surface.positions[v]);
                (positions.len() - 1) as u32
            } else {
                welded[first[v] as usize]
            };
        }
        let n = positions.len();
        let mut normals = vec![Vec3::ZERO; n];
        let mut triangles = Vec::with_capacity(surface.triangles.len());
        let mut degree = vec![0u32; n + 1];
        for t in &surface.triangles {
            let w = t.map(|i| welded[i as usize]);
            if w[0] != w[1] && w[1] != w[2] && w[0] != w[2] {
                triangles.push(w);
            }
            let [a, b, c] = w.map(|i| positions[i as usize]);
            let f = (b - a).cross(c - a);
            for k in 0..3 {
                normals[w[k] as usize] += f;
                let (i, j) = (w[k], w[(k + 1) % 3]);
                if i != j {
                    degree[i as usize + 1] += 1;
                    degree[j as usize + 1] += 1;
                }
            }
        }
        // Each vertex's edges in a row of its own, then each row sorted and deduplicated: the
        // sort of all 3.2M directed edges at once took 120 ms.
        for v in 0..n {
            degree[v + 1] += degree[v];
        }
        let mut fill = degree.clone();
        let mut rows = vec![0u32; degree[n] as usize];
        for t in &surface.triangles {
            let w = t.map(|i| welded[i as usize]);
            for k in 0..3 {
                let (i, j) = (w[k], w[(k + 1) % 3]);
                if i != j {
                    rows[fill[i as usize] as usize] = j;
                    fill[i as usize] += 1;
                    rows[fill[j as usize] as usize] = i;
                    fill[j as usize] += 1;
                }
            }
        }
        let mut offsets = vec![0u32; n + 1];
        let mut neighbours = Vec::with_capacity(rows.len() / 2);
        for v in 0..n {
            let row = &mut rows[degree[v] as usize..degree[v + 1] as usize];
            row.sort_unstable();
            let mut last = None;
            for &j in row.iter() {
                if last != Some(j) {
                    neighbours.push(j);
                    last = Some(j);
                }
            }
            offsets[v + 1] = neighbours.len() as u32;
        }
        let normals = normals
            .into_iter()
            .map(|v| v.try_normalize().unwrap_or(Vec3::Y))
            .collect();
        Topology {
            welded,
            positions,
            normals,
            offsets,
            neighbours,
            triangles,
        }
    }

    /// The one-ring of welded vertex `v`, ascending.
    pub fn ring(&self, v: usize) -> &[u32] {
        &self.neighbours[self.offsets[v] as usize..self.offsets[v + 1] as usize]
    }
}

/// A unit tangent line field per surface vertex (object-independent, world space).
///
/// Invariant: `tangent[v]` is unit and perpendicular to the welded vertex normal; `t` and `−t` mean the same.
pub struct FlowField {
    /// Unit tangent per vertex, perpendicular to its normal.
    pub tangent: Vec<Vec3>,
    /// |k1 − k2| times the mean edge length: how strongly the curvature picks a direction (0 = umbilic).
    pub confidence: Vec<f32>,
}

/// Principal curvature directions after Rusinkiewicz 2004 ("Estimating curvatures and their
/// derivatives on triangle meshes"): a second fundamental form fitted per face to the change of
/// the vertex normals along its edges, averaged to the vertices by area, smoothed over neighbours
/// to tame scan noise; then the smoothest line field that follows them where they are confident.
pub fn compute(topo: &Topology, mode: FlowMode) -> FlowField {
    compute_guided(topo, mode, &Guides::default())
}

/// The curvature field steered by guides: each guide adds its direction as data with a weight
/// that beats the curvature's where it applies, then the smoothing blends guided and free
/// regions into one line field.
///
/// The line system falls apart into one system per connected piece of the mesh (the head's
/// parts), each solved to its own tolerance. The pieces a guide steers are solved first; the
/// others then borrow their neighbours' field (`borrow_across_parts`) and are solved with that
/// data, so each piece is solved once: on the portrait 0.50 s where two solves of the whole
/// mesh took 1.0 s.
pub fn compute_guided(topo: &Topology, mode: FlowMode, guides: &Guides) -> FlowField {
    let terms = DataTerms::new(topo, mode, guides);
    let pieces = Pieces::new(topo);
    let mut field = vec![Vec3::ZERO; topo.positions.len()];
    match &guides.vertex_parts {
        None => pieces.solve(topo, |_| true, (&terms.direction, &terms.weight), &mut field),
        Some(parts) => {
            let steered: Vec<bool> = pieces
                .members
                .iter()
                .map(|m| m.iter().any(|&v| guides.steer(parts[v as usize])))
                .collect();
            pieces.solve(topo, |c| steered[c], (&terms.direction, &terms.weight), &mut field);
            let (data, weight) = borrow_across_parts(topo, parts, guides, &field, &terms, mean_edge(topo));
            let same = |v: usize| {
                data[v].to_array().map(f32::to_bits) == terms.direction[v].to_array().map(f32::to_bits)
                    && weight[v].to_bits() == terms.weight[v].to_bits()
            };
            let unsolved = |c: usize| !steered[c] || !pieces.members[c].iter().all(|&v| same(v as usize));
            pieces.solve(topo, unsolved, (&data, &weight), &mut field);
        }
    }
    let tangent = topo.welded.iter().map(|&w| field[w as usize]).collect();
    let confidence = topo.welded.iter().map(|&w| terms.confidence[w as usize]).collect();
    FlowField { tangent, confidence }
}

/// The connected pieces of the welded mesh.
struct Pieces {
    /// The welded vertices of each piece, ascending; pieces in the order of their first vertex.
    members: Vec<Vec<u32>>,
    /// Per welded vertex: its place in its piece's `members`.
    local: Vec<u32>,
}

impl Pieces {
    fn new(topo: &Topology) -> Pieces {
        let n = topo.positions.len();
        let mut piece = vec![u32::MAX; n];
        let mut count = 0;
        let mut stack = Vec::new();
        for start in 0..n {
            if piece[start] != u32::MAX {
                continue;
            }
            piece[start] = count;
            stack.push(start as u32);
            while let Some(v) = stack.pop() {
                for &j in topo.ring(v as usize) {
                    if piece[j as usize] == u32::MAX {
                        piece[j as usize] = count;
                        stack.push(j);
                    }
                }
            }
            count += 1;
        }
        let mut members = vec![Vec::new(); count as usize];
        let local = piece
            .iter()
            .enumerate()
            .map(|(v, &c)| {
                let m: &mut Vec<u32> = &mut members[c as usize];
                m.push(v as u32);
                (m.len() - 1) as u32
            })
            .collect();
        Pieces { members, local }
    }

    /// Solves the pieces `which` picks for data lines pulling with their weights (both per
    /// welded vertex), writing their unit lines into `field`.
    fn solve(
        &self,
        topo: &Topology,
        which: impl Fn(usize) -> bool + Sync,
        (data, weight): (&[Vec3], &[f32]),
        field: &mut [Vec3],
    ) {
        let solved: Vec<(usize, Vec<Vec3>)> = (0..self.members.len())
            .into_par_iter()
            .filter(|&c| which(c))
            .map(|c| {
                let system = LineSystem::over(topo, self.members[c].clone(), &self.local, data, weight);
                (c, system.lines(topo, &system.solve()))
            })
            .collect();
        for (c, lines) in solved {
            for (&v, line) in self.members[c].iter().zip(lines) {
                field[v as usize] = line;
            }
        }
    }
}

/// What the field follows at each welded vertex, and how strongly: the chosen principal
/// direction (weight up to `CURVATURE_WEIGHT` where the curvature is confident) and any guides,
/// averaged as lines.
pub struct DataTerms {
    /// A unit tangent line per welded vertex.
    pub direction: Vec<Vec3>,
    /// Its pull, against one neighbour's (0: the neighbours alone decide).
    pub weight: Vec<f32>,
    /// The curvature's confidence per welded vertex, as in `FlowField::confidence`.
    pub confidence: Vec<f32>,
}

impl DataTerms {
    /// The data term of every welded vertex: its principal direction along `mode`, blended with the guides that reach it.
    pub fn new(topo: &Topology, mode: FlowMode, guides: &Guides) -> DataTerms {
        let mean_edge = mean_edge(topo);
        let tensors = curvature_tensors(topo);
        let (dir, confidence): (Vec<Vec3>, Vec<f32>) = (0..topo.positions.len())
            .into_par_iter()
            .map(|v| principal(topo.normals[v], tensors[v], mode, mean_edge))
            .unzip();
        let scale = {
            let mut c: Vec<f32> = confidence.to_vec();
            c.sort_by(f32::total_cmp);
            c.get(c.len() / 2).copied().unwrap_or(0.0).max(1e-12)
        };
        let (direction, weight) = (0..topo.positions.len())
            .into_par_iter()
            .map_init(Vec::new, |terms, v| {
                let nv = topo.normals[v];
                terms.clear();
                terms.push((dir[v], (confidence[v] / scale).min(CURVATURE_WEIGHT)));
                if let Some(parts) = &guides.vertex_parts {
                    terms.extend(guides.list.iter().filter_map(|g| g.at(topo.positions[v], nv, parts[v])));
                }
                line_mean(nv, terms)
            })
            .unzip();
        DataTerms {
            direction,
            weight,
            confidence,
        }
    }
}

/// The mean length of the welded edges.
fn mean_edge(topo: &Topology) -> f32 {
    let (sum, count) = (0..topo.positions.len()).fold((0.0f64, 0usize), |(s, c), v| {
        let p = topo.positions[v];
        let ring = topo.ring(v);
        (
            s + ring
                .iter()
                .map(|&j| (topo.positions[j as usize] - p).length() as f64)
                .sum::<f64>(),
            c + ring.len(),
        )
    });
    (sum / count.max(1) as f64) as f32
}

/// How far (in mean edge lengths, at least) an unguided part looks for a guided part's field.
const BORROW_REACH_EDGES: f32 = 12.0;

/// Parts no guide covers take the field of the nearest guided surface within reach, so separate
/// meshes (eyebrows on skin, a collar under a beard) flow into each other at their borders.
/// Returns the data terms with the borrowed directions blended in.
fn borrow_across_parts(
    topo: &Topology,
    parts: &[u32],
    guides: &Guides,
    field: &[Vec3],
    terms: &DataTerms,
    mean_edge: f32,
) -> (Vec<Vec3>, Vec<f32>) {
    let (data, weight) = (&terms.direction, &terms.weight);
    let guided = |p: u32| guides.steer(p);
    let reach = mean_edge * BORROW_REACH_EDGES;
    let steered: Vec<u32> = (0..topo.positions.len() as u32)
        .filter(|&v| guided(parts[v as usize]))
        .collect();
    let grid = NearestGrid::new(&topo.positions, steered, reach);
    (0..topo.positions.len())
        .into_par_iter()
        .map(|v| {
            if guided(parts[v]) {
                return (data[v], weight[v]);
            }
            let Some(best) = grid.nearest(&topo.positions, topo.positions[v]) else {
                return (data[v], weight[v]);
            };
            if best.0 >= reach {
                return (data[v], weight[v]);
            }
            let fade = 1.0 - best.0 / reach;
            line_mean(
                topo.normals[v],
                &[(data[v], weight[v]), (field[best.1], GUIDE_WEIGHT * fade * fade)],
            )
        })
        .unzip()
}

/// Points in a dense grid of cells a quarter of `reach` wide, for the nearest point within
/// `reach`: the search goes ring by ring outward and stops where a ring (or a cell) is farther
/// than the nearest found. 20 ms for the portrait's borrowing where 27 reach-wide cells searched
/// whole took 250 ms.
struct NearestGrid {
    origin: Vec3,
    cell: f32,
    reach: f32,
    dims: glam::IVec3,
    /// CSR over the cells (x fastest): the points of cell c are `points[start[c]..start[c + 1]]`,
    /// ascending.
    start: Vec<u32>,
    points: Vec<u32>,
    /// Per block of 4³ cells (a reach wide): whether it holds a point.
    occupied: Vec<bool>,
    blocks: glam::IVec3,
}

/// Cells per occupancy block side: a block is `reach` wide.
const NEAREST_BLOCK: i32 = 4;

impl NearestGrid {
    fn new(positions: &[Vec3], points: Vec<u32>, reach: f32) -> NearestGrid {
        let (lo, hi) = points.iter().fold((Vec3::MAX, Vec3::MIN), |(lo, hi), &v| {
            (lo.min(positions[v as usize]), hi.max(positions[v as usize]))
        });
        // At most 2^24 cells: a mesh with a tiny part far from a huge one gets coarser cells.
        let extent = (hi - lo).max(Vec3::ZERO);
        let cell = (reach / NEAREST_BLOCK as f32)
            .max(extent.max_element() / 256.0)
            .max(1e-12);
        let dims = if points.is_empty() {
            glam::IVec3::ZERO
        } else {
            (extent / cell).floor().as_ivec3() + 1
        };
        let index = |c: glam::IVec3| ((c.z * dims.y + c.y) * dims.x + c.x) as usize;
        let cell_of = |p: Vec3| ((p - lo) / cell).floor().as_ivec3().clamp(glam::IVec3::ZERO, dims - 1);
        let cells = (dims.x * dims.y * dims.z).max(0) as usize;
        let mut start = vec![0u32; cells + 1];
        for &v in &points {
            start[index(cell_of(positions[v as usize])) + 1] += 1;
        }
        for c in 0..cells {
            start[c + 1] += start[c];
        }
        let mut fill = start.clone();
        let mut sorted = vec![0u32; points.len()];
        for &v in &points {
            let c = index(cell_of(positions[v as usize]));
            sorted[fill[c] as usize] = v;
            fill[c] += 1;
        }
        let blocks = (dims + NEAREST_BLOCK - 1) / NEAREST_BLOCK;
        let mut occupied = vec![false; (blocks.x * blocks.y * blocks.z).max(0) as usize];
        for &v in &points {
            let b = cell_of(positions[v as usize]) / NEAREST_BLOCK;
            occupied[((b.z * blocks.y + b.y) * blocks.x + b.x) as usize] = true;
        }
        NearestGrid {
            origin: lo,
            cell,
            reach: reach.max(cell * NEAREST_BLOCK as f32),
            dims,
            start,
            points: sorted,
            occupied,
            blocks,
        }
    }

    /// The point nearest to `p` closer than `reach`, ties to the lower index, with its distance.
    fn nearest(&self, positions: &[Vec3], p: Vec3) -> Option<(f32, usize)> {
        let c = ((p - self.origin) / self.cell).floor().as_ivec3();
        // A point within reach lies in one of the 27 blocks round p's.
        let b = c.div_euclid(glam::IVec3::splat(NEAREST_BLOCK));
        let near = (-1..=1).any(|dz| {
            (-1..=1).any(|dy| {
                (-1..=1).any(|dx| {
                    let k = b + glam::IVec3::new(dx, dy, dz);
                    k.cmpge(glam::IVec3::ZERO).all()
                        && k.cmplt(self.blocks).all()
                        && self.occupied[((k.z * self.blocks.y + k.y) * self.blocks.x + k.x) as usize]
                })
            })
        });
        if !near {
            return None;
        }
        let mut best = (f32::INFINITY, usize::MAX);
        // The bounds below are short of the true ones by this much, for rounding in the cells.
        let slack = self.cell * 1e-3;
        for r in 0i32.. {
            // Cells r rings out lie at least r − 1 cells away.
            let ring_bound = (r - 1).max(0) as f32 * self.cell - slack;
            if ring_bound > best.0 || ring_bound >= self.reach {
                break;
            }
            for dz in -r..=r {
                for dy in -r..=r {
                    let step = if dz.abs() == r || dy.abs() == r {
                        1
                    } else {
                        2 * r.max(1)
                    };
                    for dx in (-r..=r).step_by(step as usize) {
                        let k = c + glam::IVec3::new(dx, dy, dz);
                        if k.cmplt(glam::IVec3::ZERO).any() || k.cmpge(self.dims).any() {
                            continue;
                        }
                        let box_lo = self.origin + k.as_vec3() * self.cell;
                        let gap = (box_lo - p).max(p - box_lo - self.cell).max(Vec3::ZERO).length() - slack;
                        if gap > best.0 || gap >= self.reach {
                            continue;
                        }
                        let cell = ((k.z * self.dims.y + k.y) * self.dims.x + k.x) as usize;
                        for &j in &self.points[self.start[cell] as usize..self.start[cell + 1] as usize] {
                            let d = positions[j as usize].distance(p);
                            if d < best.0 || (d == best.0 && (j as usize) < best.1) {
                                best = (d, j as usize);
                            }
                        }
                    }
                }
            }
        }
        (best.0 < self.reach).then_some(best)
    }
}

/// Weight of a confident curvature direction in the smoothing (relative to one neighbour).
const CURVATURE_WEIGHT: f32 = 4.0;
/// Weight of a guide at full strength: twice the most confident curvature.
const GUIDE_WEIGHT: f32 = 8.0;

/// The weighted mean of line directions in the tangent plane of `n` (θ ≡ θ + π, so the angles
/// are doubled before averaging), and the strength of the agreement.
fn line_mean(n: Vec3, terms: &[(Vec3, f32)]) -> (Vec3, f32) {
    let t1 = any_tangent(n);
    let t2 = n.cross(t1);
    let (mut c, mut s, mut total) = (0.0f32, 0.0f32, 0.0f32);
    for &(d, w) in terms {
        let theta = d.dot(t2).atan2(d.dot(t1));
        c += w * (2.0 * theta).cos();
        s += w * (2.0 * theta).sin();
        total += w;
    }
    if total <= 0.0 {
        return (t1, 0.0);
    }
    let half = 0.5 * s.atan2(c);
    // The agreement |Σ w e^{2iθ}| is the weight left after opposing terms cancel.
    (t1 * half.cos() + t2 * half.sin(), c.hypot(s))
}

/// What a guide steers toward.
#[derive(Debug, Clone, PartialEq)]
pub enum GuideShape {
    /// A world direction, projected on the surface.
    Direction(Vec3),
    /// A 3D polyline: strokes near it follow it (the isolines of the distance to it).
    Curve(Vec<Vec3>),
    /// Concentric around a point (the isolines of the distance to it): round the eyes.
    Around(Vec3),
    /// Radial from a point: a hair whorl, hair swept back from the brow.
    From(Vec3),
    /// Along the isolines of the distance to a feature's surface (points of another part, e.g.
    /// the eyes): strokes ring the feature at every distance within reach.
    Isolines(FeaturePoints),
}

/// A feature's points in a grid, for nearest-point queries within `reach`.
#[derive(Debug, Clone, PartialEq)]
pub struct FeaturePoints {
    points: Vec<Vec3>,
    cell: f32,
    /// Sorted (cell key, point index) pairs.
    index: Vec<([i32; 3], u32)>,
    /// The least and greatest cell key on each axis.
    keys: (glam::IVec3, glam::IVec3),
}

impl FeaturePoints {
    /// The points of a feature, gridded for queries within `reach` of them.
    pub fn new(points: Vec<Vec3>, reach: f32) -> FeaturePoints {
        let cell = reach.max(1e-9);
        let mut index: Vec<([i32; 3], u32)> = points
            .iter()
            .enumerate()
            .map(|(i, p)| ((*p / cell).floor().as_ivec3().to_array(), i as u32))
            .collect();
        index.sort_unstable();
        let keys = index
            .iter()
            .fold((glam::IVec3::MAX, glam::IVec3::MIN), |(lo, hi), (k, _)| {
                let k = glam::IVec3::from_array(*k);
                (lo.min(k), hi.max(k))
            });
        FeaturePoints {
            points,
            cell,
            index,
            keys,
        }
    }

    /// The nearest feature point within one cell's reach, if any.
    fn nearest(&self, p: Vec3) -> Option<Vec3> {
        let c = (p / self.cell).floor().as_ivec3();
        // Most of a part lies more than a cell from the feature's cells: no search there (on
        // the portrait, 200k of the 27-cell searches round the eyes).
        if c.cmplt(self.keys.0 - 1).any() || c.cmpgt(self.keys.1 + 1).any() {
            return None;
        }
        let mut best: Option<(f32, Vec3)> = None;
        for dz in -1..=1 {
            for dy in -1..=1 {
                for dx in -1..=1 {
                    let k = (c + glam::IVec3::new(dx, dy, dz)).to_array();
                    let start = self.index.partition_point(|(key, _)| *key < k);
                    for (key, i) in &self.index[start..] {
                        if *key != k {
                            break;
                        }
                        let q = self.points[*i as usize];
                        let d = q.distance_squared(p);
                        if best.is_none_or(|(b, _)| d < b) {
                            best = Some((d, q));
                        }
                    }
                }
            }
        }
        best.map(|(_, q)| q)
    }
}

/// A guide and where it applies: its parts (empty = all), full strength within `radius` of its
/// feature, fading to nothing over `falloff` beyond (a `Direction` has no feature: everywhere).
#[derive(Debug, Clone, PartialEq)]
pub struct Guide {
    /// What the strokes follow.
    pub shape: GuideShape,
    /// Parts it steers (indices; empty = all).
    pub parts: Vec<u32>,
    /// Full strength within this distance of its feature (infinite for a direction).
    pub radius: f32,
    /// Fades to nothing over this distance beyond `radius`.
    pub falloff: f32,
    /// Strength relative to the other guides and the curvature.
    pub weight: f32,
}

/// The guides of a scene and the part of each welded vertex they need.
#[derive(Debug, Clone, Default)]
pub struct Guides {
    /// The guides, in scene order.
    pub list: Vec<Guide>,
    /// Part of each welded vertex (`None` when there are no guides).
    pub vertex_parts: Option<Vec<u32>>,
}

impl Guides {
    /// Whether some guide applies to part `part`.
    fn steer(&self, part: u32) -> bool {
        self.list.iter().any(|g| g.parts.is_empty() || g.parts.contains(&part))
    }

    /// Guides for a model: `list` with the part of each welded vertex they need.
    pub fn new(list: Vec<Guide>, surface: &Surface, topo: &Topology) -> Guides {
        if list.is_empty() {
            return Guides::default();
        }
        let mut parts = vec![0u32; topo.positions.len()];
        for (t, tri) in surface.triangles.iter().enumerate() {
            for &v in tri {
                parts[topo.welded[v as usize] as usize] = surface.triangle_part[t];
            }
        }
        Guides {
            list,
            vertex_parts: Some(parts),
        }
    }
}

impl Guide {
    /// The guide's direction at a surface point of part `part`, and its weight there.
    fn at(&self, p: Vec3, n: Vec3, part: u32) -> Option<(Vec3, f32)> {
        if !self.parts.is_empty() && !self.parts.contains(&part) {
            return None;
        }
        let (dir, distance) = match &self.shape {
            GuideShape::Direction(d) => (*d, 0.0),
            GuideShape::Around(c) => (n.cross(p - *c), (p - *c).length()),
            GuideShape::From(c) => (p - *c, (p - *c).length()),
            GuideShape::Isolines(feature) => {
                let q = feature.nearest(p)?;
                (n.cross(p - q), (p - q).length())
            }
            GuideShape::Curve(points) => {
                let mut best = (f32::INFINITY, Vec3::ZERO);
                for w in points.windows(2) {
                    let seg = w[1] - w[0];
                    let t = ((p - w[0]).dot(seg) / seg.length_squared().max(1e-30)).clamp(0.0, 1.0);
                    let d = (p - (w[0] + seg * t)).length();
                    if d < best.0 {
                        best = (d, seg);
                    }
                }
                (best.1, best.0)
            }
        };
        let fade = if distance <= self.radius {
            1.0
        } else if self.falloff > 0.0 {
            1.0 - smoothstep(0.0, 1.0, (distance - self.radius) / self.falloff)
        } else {
            0.0
        };
        let tangent = (dir - n * dir.dot(n)).try_normalize()?;
        (fade > 0.0).then_some((tangent, fade * self.weight * GUIDE_WEIGHT))
    }
}

/// Mean curvature (k1 + k2) / 2 per surface vertex, in 1 / world units; positive where convex
/// (with outward normals). For curvature masks.
pub fn mean_curvature(topo: &Topology) -> Vec<f32> {
    let h = welded_mean_curvature(topo);
    topo.welded.iter().map(|&w| h[w as usize]).collect()
}

/// The mean curvature per surface vertex as [`mean_curvature`] gives it, averaged over about
/// `radius` (world units) round each vertex: the form's broad swellings and hollows (a nose, a
/// cheek, an eye socket) without a scan's pores and wrinkles. Ring averages spread by about an
/// edge per square root of a round, so it takes (radius / mean edge)² rounds, at most 400.
pub fn broad_mean_curvature(topo: &Topology, radius: f32) -> Vec<f32> {
    let (sum, count) = topo
        .triangles
        .iter()
        .flat_map(|t| [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])])
        .fold((0.0f64, 0usize), |(s, n), (a, b)| {
            (
                s + topo.positions[a as usize].distance(topo.positions[b as usize]) as f64,
                n + 1,
            )
        });
    let edge = (sum / count.max(1) as f64) as f32;
    let rounds = ((radius / edge.max(1e-9)).powi(2).ceil() as usize).min(400);
    let mut h = welded_mean_curvature(topo);
    for _ in 0..rounds {
        h = (0..h.len())
            .into_par_iter()
            .map(|v| {
                let ring = topo.ring(v);
                ring.iter().fold(h[v], |acc, &j| acc + h[j as usize]) / (ring.len() + 1) as f32
            })
            .collect();
    }
    topo.welded.iter().map(|&w| h[w as usize]).collect()
}

/// Mean curvature per welded vertex.
fn welded_mean_curvature(topo: &Topology) -> Vec<f32> {
    curvature_tensors(topo)
        .iter()
        .zip(&topo.normals)
        .map(|(m, n)| {
            let t1 = any_tangent(*n);
            let t2 = n.cross(t1);
            0.5 * (t1.dot(*m * t1) + t2.dot(*m * t2))
        })
        .collect()
}

/// Per welded vertex, the area-weighted mean of its faces' second fundamental forms (world-space
/// tensors), smoothed over two rings.
fn curvature_tensors(topo: &Topology) -> Vec<Mat3> {
    let n = topo.positions.len();
    let face_tensors: Vec<(Mat3, f32)> = topo
        .triangles
        .par_iter()
        .map(|t| face_tensor(t.map(|i| i as usize), topo))
        .collect();
    let mut tensors = vec![Mat3::ZERO; n];
    let mut weights = vec![0.0f32; n];
    for (t, (m, area)) in topo.triangles.iter().zip(&face_tensors) {
        for &v in t {
            tensors[v as usize] += *m * *area;
            weights[v as usize] += area;
        }
    }
    for (m, w) in tensors.iter_mut().zip(&weights) {
        if *w > 0.0 {
            *m *= 1.0 / w;
        }
    }
    smooth_tensors(topo, tensors, 2)
}

/// The second fundamental form of one face as a world-space tensor, and the face's area:
/// least squares for II · e = Δn over its three edges, in the face's own frame.
fn face_tensor(t: [usize; 3], topo: &Topology) -> (Mat3, f32) {
    let p = t.map(|i| topo.positions[i]);
    let nv = t.map(|i| topo.normals[i]);
    let cross = (p[1] - p[0]).cross(p[2] - p[0]);
    let area = 0.5 * cross.length();
    let (Some(w), Some(u)) = (cross.try_normalize(), (p[1] - p[0]).try_normalize()) else {
        return (Mat3::ZERO, 0.0);
    };
    let v = w.cross(u);
    // Normal equations of the 6 × 3 system in (a, b, c), II = [[a, b], [b, c]].
    let mut ata = Mat3::ZERO;
    let mut atb = Vec3::ZERO;
    for k in 0..3 {
        let (i, j) = ((k + 1) % 3, (k + 2) % 3);
        let e = p[j] - p[i];
        let dn = nv[j] - nv[i];
        let (eu, ev) = (e.dot(u), e.dot(v));
        for (row, rhs) in [(Vec3::new(eu, ev, 0.0), dn.dot(u)), (Vec3::new(0.0, eu, ev), dn.dot(v))] {
            ata += outer(row, row);
            atb += row * rhs;
        }
    }
    if ata.determinant().abs() < 1e-30 {
        return (Mat3::ZERO, 0.0);
    }
    let [a, b, c] = (ata.inverse() * atb).to_array();
    let m = outer(u, u) * a + (outer(u, v) + outer(v, u)) * b + outer(v, v) * c;
    (m, area)
}

fn outer(a: Vec3, b: Vec3) -> Mat3 {
    Mat3::from_cols(a * b.x, a * b.y, a * b.z)
}

/// Any unit vector perpendicular to `n`.
pub fn any_tangent(n: Vec3) -> Vec3 {
    let a = if n.x.abs() < 0.9 { Vec3::X } else { Vec3::Y };
    n.cross(a).normalize()
}

fn smooth_tensors(topo: &Topology, mut t: Vec<Mat3>, rounds: usize) -> Vec<Mat3> {
    for _ in 0..rounds {
        t = (0..t.len())
            .into_par_iter()
            .map(|v| {
                let ring = topo.ring(v);
                let sum = ring.iter().fold(t[v], |acc, &j| acc + t[j as usize]);
                sum * (1.0 / (ring.len() + 1) as f32)
            })
            .collect();
    }
    t
}

/// The chosen principal direction of a tensor in the tangent plane of `n`, and its confidence.
fn principal(n: Vec3, m: Mat3, mode: FlowMode, mean_edge: f32) -> (Vec3, f32) {
    let t1 = any_tangent(n);
    let t2 = n.cross(t1);
    let (a, b, c) = (t1.dot(m * t1), t1.dot(m * t2), t2.dot(m * t2));
    // Eigen-decomposition of [[a, b], [b, c]]: θ is the direction of the larger eigenvalue m1.
    let theta = 0.5 * (2.0 * b).atan2(a - c);
    let half = 0.5 * (a + c);
    let r = (0.25 * (a - c) * (a - c) + b * b).sqrt();
    // The eigenvalues of the second fundamental form are the principal curvatures.
    let (k1, k2) = (half + r, half - r);
    let d1 = t1 * theta.cos() + t2 * theta.sin();
    let d2 = n.cross(d1);
    let (dmax, dmin) = if k1.abs() >= k2.abs() { (d1, d2) } else { (d2, d1) };
    let dir = match mode {
        FlowMode::CurvatureMax => dmax,
        FlowMode::CurvatureMin => dmin,
    };
    (dir, (k1 - k2).abs() * mean_edge)
}

/// The normal equations (L + W) z = W q of the line field's energy, after Knöppel et al. 2013
/// ("Globally Optimal Direction Fields", with a data term in place of their eigenproblem): each
/// welded vertex's line is the complex number z = e^{2iθ} in its own tangent frame, and the field
/// minimises Σ_edges |z_i − r_ij z_j|² + Σ_v w_v |z_v − q_v|², where r_ij carries a line from j's
/// frame to i's (the difference of the angles the two frames make with their shared edge,
/// doubled) and q_v is the data line. L + W is Hermitian, and positive definite where data pulls.
/// Where lines disagree the minimiser shrinks |z|, so uncertain vertices pull their neighbours less.
pub struct LineSystem {
    /// The welded vertices the system is over, ascending: the whole mesh, or some of its
    /// connected components. Vertex `i` of the system is welded vertex `vertices[i]`.
    pub vertices: Vec<u32>,
    /// The one-rings in the system's numbering (CSR, as `Topology::offsets` and `neighbours`;
    /// over the whole mesh, those very arrays).
    pub offsets: Vec<u32>,
    /// See `offsets`.
    pub neighbours: Vec<u32>,
    /// Per vertex: the diagonal of L + W, its valence plus its data weight (plus 1e-9,
    /// which keeps a part without any data definite).
    pub diagonal: Vec<f64>,
    /// Per entry k of `neighbours`, of vertex v and neighbour j: r_vj as (re, im); the
    /// matrix holds −r_vj there.
    pub transport: Vec<DVec2>,
    /// W q per vertex.
    pub target: Vec<DVec2>,
    /// q per vertex, where the descent starts.
    data: Vec<DVec2>,
}

/// Conjugate gradients stop when the preconditioned residual has shrunk by this factor: on the
/// head scan that takes 16 rounds and lands a mean 0.09° from the exact solve.
const GRADIENT_TOLERANCE: f64 = 1e-3;
/// At most this many rounds, a bound for parts with almost no data (3.5M vertices take 20).
const GRADIENT_ROUNDS: usize = 500;
/// Vertices per partial sum: fixed, so sums do not depend on the thread count.
const SUM_CHUNK: usize = 4096;

fn complex_mul(a: DVec2, b: DVec2) -> DVec2 {
    DVec2::new(a.x * b.x - a.y * b.y, a.x * b.y + a.y * b.x)
}

/// Vertex `v`'s tangent frame, in which its line is measured.
fn frame(topo: &Topology, v: usize) -> (Vec3, Vec3) {
    let t1 = any_tangent(topo.normals[v]);
    (t1, topo.normals[v].cross(t1))
}

/// e^{iα} for the angle α of `d` in `frame` (1 where `d` has no tangent part).
fn unit_in(frame: (Vec3, Vec3), d: Vec3) -> DVec2 {
    DVec2::new(d.dot(frame.0) as f64, d.dot(frame.1) as f64).normalize_or(DVec2::X)
}

/// e^{2iα}: the line of angle α, doubled.
fn doubled(u: DVec2) -> DVec2 {
    complex_mul(u, u)
}

impl LineSystem {
    /// The system over the whole mesh for data lines `data` (unit tangents per welded vertex)
    /// pulling with `weight`.
    pub fn new(topo: &Topology, data: &[Vec3], weight: &[f32]) -> LineSystem {
        let all: Vec<u32> = (0..topo.positions.len() as u32).collect();
        LineSystem::over(topo, all.clone(), &all, data, weight)
    }

    /// The system over `vertices` (ascending, closed under the one-rings), where `local[v]` is
    /// welded vertex v's place in `vertices`; `data` and `weight` are per welded vertex.
    fn over(topo: &Topology, vertices: Vec<u32>, local: &[u32], data: &[Vec3], weight: &[f32]) -> LineSystem {
        let frames: Vec<(Vec3, Vec3)> = vertices.par_iter().map(|&v| frame(topo, v as usize)).collect();
        let mut offsets = Vec::with_capacity(vertices.len() + 1);
        offsets.push(0u32);
        for &v in &vertices {
            offsets.push(offsets[offsets.len() - 1] + topo.ring(v as usize).len() as u32);
        }
        let neighbours: Vec<u32> = vertices
            .iter()
            .flat_map(|&v| topo.ring(v as usize).iter().map(|&j| local[j as usize]))
            .collect();
        let transport = (0..vertices.len())
            .into_par_iter()
            .flat_map_iter(|i| {
                let p = topo.positions[vertices[i] as usize];
                let (frames, neighbours, vertices) = (&frames, &neighbours, &vertices);
                (offsets[i]..offsets[i + 1]).map(move |k| {
                    let j = neighbours[k as usize] as usize;
                    let edge = topo.positions[vertices[j] as usize] - p;
                    // e^{i(α_v − α_j)}: the edge's angle in v's frame less its angle in j's.
                    let turn = complex_mul(
                        unit_in(frames[i], edge),
                        unit_in(frames[j], edge) * DVec2::new(1.0, -1.0),
                    );
                    doubled(turn)
                })
            })
            .collect();
        let diagonal = vertices
            .iter()
            .map(|&v| topo.ring(v as usize).len() as f64 + weight[v as usize] as f64 + 1e-9)
            .collect();
        let data: Vec<DVec2> = (0..vertices.len())
            .into_par_iter()
            .map(|i| doubled(unit_in(frames[i], data[vertices[i] as usize])))
            .collect();
        let target = data
            .iter()
            .zip(&vertices)
            .map(|(q, &v)| *q * weight[v as usize] as f64)
            .collect();
        LineSystem {
            vertices,
            offsets,
            neighbours,
            diagonal,
            transport,
            target,
            data,
        }
    }

    /// `out = (L + W) x`, and Σ re(conj(x) out), summed in fixed chunks.
    fn apply(&self, x: &[DVec2], out: &mut [DVec2]) -> f64 {
        let partial: Vec<f64> = out
            .par_chunks_mut(SUM_CHUNK)
            .zip(x.par_chunks(SUM_CHUNK))
            .enumerate()
            .map(|(c, (out, xs))| {
                for (i, out) in out.iter_mut().enumerate() {
                    let v = c * SUM_CHUNK + i;
                    let entries = self.offsets[v] as usize..self.offsets[v + 1] as usize;
                    *out = entries.fold(x[v] * self.diagonal[v], |sum, k| {
                        sum - complex_mul(self.transport[k], x[self.neighbours[k] as usize])
                    });
                }
                xs.iter().zip(out.iter()).map(|(x, y)| x.dot(*y)).sum::<f64>()
            })
            .collect();
        partial.iter().sum()
    }

    /// The minimiser z by conjugate gradients from the data, preconditioned by the diagonal,
    /// in the system's numbering. Each round makes three passes over the vectors: the product
    /// with its dot, the steps of z and r with the next dot, and the new direction.
    pub fn solve(&self) -> Vec<DVec2> {
        let n = self.data.len();
        let mut z = self.data.clone();
        let mut ap = vec![DVec2::ZERO; n];
        self.apply(&z, &mut ap);
        let mut r: Vec<DVec2> = self.target.iter().zip(&ap).map(|(b, a)| *b - *a).collect();
        let mut p: Vec<DVec2> = r.iter().zip(&self.diagonal).map(|(r, d)| *r / *d).collect();
        let preconditioned_dot = |r: &[DVec2], d: &[f64]| r.iter().zip(d).map(|(r, d)| r.dot(*r / *d)).sum::<f64>();
        let mut rho = r
            .par_chunks(SUM_CHUNK)
            .zip(self.diagonal.par_chunks(SUM_CHUNK))
            .map(|(r, d)| preconditioned_dot(r, d))
            .collect::<Vec<f64>>()
            .iter()
            .sum::<f64>();
        let stop = rho * GRADIENT_TOLERANCE * GRADIENT_TOLERANCE;
        for _ in 0..GRADIENT_ROUNDS {
            if rho <= stop || rho <= 0.0 {
                break;
            }
            let alpha = rho / self.apply(&p, &mut ap);
            let next = z
                .par_chunks_mut(SUM_CHUNK)
                .zip(r.par_chunks_mut(SUM_CHUNK))
                .zip(p.par_chunks(SUM_CHUNK).zip(ap.par_chunks(SUM_CHUNK)))
                .zip(self.diagonal.par_chunks(SUM_CHUNK))
                .map(|(((z, r), (p, ap)), d)| {
                    for ((z, r), (p, ap)) in z.iter_mut().zip(r.iter_mut()).zip(p.iter().zip(ap)) {
                        *z += *p * alpha;
                        *r -= *ap * alpha;
                    }
                    preconditioned_dot(r, d)
                })
                .collect::<Vec<f64>>()
                .iter()
                .sum::<f64>();
            let beta = next / rho;
            rho = next;
            p.par_iter_mut()
                .zip(&r)
                .zip(&self.diagonal)
                .for_each(|((p, r), d)| *p = *r / *d + *p * beta);
        }
        z
    }

    /// The unit tangent of each vertex's line z (its data line where z vanishes), in the
    /// system's numbering.
    pub fn lines(&self, topo: &Topology, z: &[DVec2]) -> Vec<Vec3> {
        (0..z.len())
            .into_par_iter()
            .map(|i| {
                let z = if z[i].length() > 1e-12 { z[i] } else { self.data[i] };
                let (t1, t2) = frame(topo, self.vertices[i] as usize);
                let half = 0.5 * z.to_angle();
                (t1 * half.cos() as f32 + t2 * half.sin() as f32).normalize()
            })
            .collect()
    }
}

impl FlowField {
    /// The field inside triangle `t` at barycentric `bary`, projected onto the plane of normal `n`.
    pub fn at(&self, surface: &Surface, t: usize, bary: Vec2, n: Vec3) -> Vec3 {
        let [i, j, k] = surface.triangles[t].map(|i| i as usize);
        let a = self.tangent[i];
        let align = |d: Vec3| if d.dot(a) < 0.0 { -d } else { d };
        let d = a * (1.0 - bary.x - bary.y) + align(self.tangent[j]) * bary.x + align(self.tangent[k]) * bary.y;
        (d - n * d.dot(n)).try_normalize().unwrap_or_else(|| any_tangent(n))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::surface::geometry::{MeshData, Part};
    use glam::Mat4;

    /// A closed cylinder-like tube along y (radius 1), finely triangulated.
    fn tube() -> Surface {
        let (na, nh) = (64, 40);
        let mut p = Vec::new();
        for h in 0..=nh {
            for a in 0..na {
                let t = a as f32 / na as f32 * std::f32::consts::TAU;
                p.push(Vec3::new(t.cos(), h as f32 * 0.1 - 2.0, t.sin()));
            }
        }
        let mut tris = Vec::new();
        for h in 0..nh {
            for a in 0..na {
                let i = (h * na + a) as u32;
                let j = (h * na + (a + 1) % na) as u32;
                tris.push([i, j + na as u32, j]);
                tris.push([i, i + na as u32, j + na as u32]);
            }
        }
        let mut m = MeshData::new(vec![Part {
            name: "tube".into(),
            base_color: Vec3::ONE,
            texture: None,
        }]);
        m.append(0, crate::surface::geometry::Vertices::new(&p), tris);
        Surface::assemble(vec![("tube".into(), Mat4::IDENTITY, m)])
    }

    #[test]
    fn a_guide_curve_bends_the_field_near_it_and_not_far_away() {
        let s = tube();
        let topo = Topology::new(&s);
        let free = compute(&topo, FlowMode::CurvatureMin);
        // A ring-shaped guide curve around the tube at y = 0: nearby the field turns from the
        // axis to the ring; a metre away it stays on the axis.
        let ring: Vec<Vec3> = (0..=48)
            .map(|i| {
                let t = i as f32 / 48.0 * std::f32::consts::TAU;
                Vec3::new(t.cos(), 0.0, t.sin())
            })
            .collect();
        let guide = Guide {
            shape: GuideShape::Curve(ring),
            parts: vec![],
            radius: 0.15,
            falloff: 0.1,
            weight: 1.0,
        };
        let guides = Guides::new(vec![guide], &s, &topo);
        let steered = compute_guided(&topo, FlowMode::CurvatureMin, &guides);
        let mean_axis = |f: &FlowField, near: bool| {
            let vs: Vec<usize> = (0..s.positions.len())
                .filter(|&v| {
                    if near {
                        s.positions[v].y.abs() < 0.1
                    } else {
                        (s.positions[v].y - 1.0).abs() < 0.1
                    }
                })
                .collect();
            vs.iter().map(|&v| f.tangent[v].dot(Vec3::Y).abs()).sum::<f32>() / vs.len() as f32
        };
        assert!(mean_axis(&free, true) > 0.95);
        assert!(
            mean_axis(&steered, true) < 0.2,
            "near the guide: |t·axis| = {}",
            mean_axis(&steered, true)
        );
        assert!(
            mean_axis(&steered, false) > 0.95,
            "far from the guide: |t·axis| = {}",
            mean_axis(&steered, false)
        );
    }

    #[test]
    fn an_unguided_part_takes_the_field_of_the_guided_part_beside_it() {
        // Two coaxial tubes: the inner one guided along its axis, the outer one (a separate part,
        // 2 mm outside) has no guide and on its own would follow its rings (curvature-max).
        let inner = tube();
        let mut outer_mesh = MeshData::new(vec![Part {
            name: "outer".into(),
            base_color: Vec3::ONE,
            texture: None,
        }]);
        let p: Vec<Vec3> = inner
            .positions
            .iter()
            .map(|q| Vec3::new(q.x * 1.002, q.y, q.z * 1.002))
            .collect();
        outer_mesh.append(
            0,
            crate::surface::geometry::Vertices::new(&p),
            inner.triangles.iter().copied(),
        );
        let mut inner_mesh = MeshData::new(vec![Part {
            name: "inner".into(),
            base_color: Vec3::ONE,
            texture: None,
        }]);
        inner_mesh.append(
            0,
            crate::surface::geometry::Vertices::new(&inner.positions),
            inner.triangles.iter().copied(),
        );
        let s = Surface::assemble(vec![
            ("inner".into(), Mat4::IDENTITY, inner_mesh),
            ("outer".into(), Mat4::IDENTITY, outer_mesh),
        ]);
        let topo = Topology::new(&s);
        let along = Guide {
            shape: GuideShape::Direction(Vec3::Y),
            parts: vec![0],
            radius: f32::INFINITY,
            falloff: 0.0,
            weight: 1.0,
        };
        let alone = compute(&topo, FlowMode::CurvatureMax);
        let f = compute_guided(&topo, FlowMode::CurvatureMax, &Guides::new(vec![along], &s, &topo));
        let n_inner = inner.positions.len();
        let outer_axis = (n_inner..s.positions.len())
            .map(|v| f.tangent[v].dot(Vec3::Y).abs())
            .sum::<f32>()
            / (s.positions.len() - n_inner) as f32;
        let inner_axis = (0..n_inner).map(|v| f.tangent[v].dot(Vec3::Y).abs()).sum::<f32>() / n_inner as f32;
        let outer_alone = (n_inner..s.positions.len())
            .map(|v| alone.tangent[v].dot(Vec3::Y).abs())
            .sum::<f32>()
            / (s.positions.len() - n_inner) as f32;
        assert!(
            outer_alone < 0.1,
            "unguided, the outer tube follows its rings: {outer_alone}"
        );
        assert!(
            inner_axis > 0.95,
            "the guide along the axis holds the inner tube: {inner_axis}"
        );
        assert!(
            outer_axis > 0.9,
            "the outer tube takes its guided neighbour's field: {outer_axis}"
        );
    }

    #[test]
    fn isolines_of_a_feature_run_parallel_to_it() {
        // A feature beside the tube: points on a vertical line just outside it at +x. Near it the
        // isolines of the distance run vertically, where curvature-max alone would run round.
        let s = tube();
        let topo = Topology::new(&s);
        let line: Vec<Vec3> = (0..=80).map(|i| Vec3::new(1.05, -2.0 + i as f32 * 0.05, 0.0)).collect();
        let guide = Guide {
            shape: GuideShape::Isolines(FeaturePoints::new(line, 0.3)),
            parts: vec![],
            radius: 0.15,
            falloff: 0.15,
            weight: 1.0,
        };
        let f = compute_guided(&topo, FlowMode::CurvatureMax, &Guides::new(vec![guide], &s, &topo));
        let near: Vec<usize> = (0..s.positions.len())
            .filter(|&v| s.positions[v].x > 0.99 && s.positions[v].y.abs() < 1.5)
            .collect();
        let far: Vec<usize> = (0..s.positions.len()).filter(|&v| s.positions[v].x < -0.9).collect();
        let axis = |vs: &[usize]| vs.iter().map(|&v| f.tangent[v].dot(Vec3::Y).abs()).sum::<f32>() / vs.len() as f32;
        assert!(axis(&near) > 0.9, "near the feature: {}", axis(&near));
        assert!(axis(&far) < 0.1, "far from it: {}", axis(&far));
    }

    #[test]
    fn lines_pulled_at_one_rim_fill_the_whole_tube() {
        // Axis lines pull at the bottom rim only; everywhere else the data says "round the tube"
        // with no weight. The smoothest field carries the axis over all 40 rows.
        let s = tube();
        let topo = Topology::new(&s);
        let rim = |v: usize| topo.positions[v].y < -1.95;
        let data: Vec<Vec3> = (0..topo.positions.len())
            .map(|v| {
                if rim(v) {
                    Vec3::Y
                } else {
                    topo.normals[v].cross(Vec3::Y)
                }
            })
            .collect();
        let weight: Vec<f32> = (0..data.len()).map(|v| if rim(v) { 1.0 } else { 0.0 }).collect();
        let system = LineSystem::new(&topo, &data, &weight);
        let lines = system.lines(&topo, &system.solve());
        let worst = lines.iter().map(|t| t.dot(Vec3::Y).abs()).fold(1.0f32, f32::min);
        assert!(worst > 0.999, "a line strays from the axis: |t·axis| = {worst}");
    }

    #[test]
    fn line_mean_treats_opposite_directions_as_one() {
        let (d, w) = line_mean(Vec3::Z, &[(Vec3::X, 1.0), (-Vec3::X, 1.0)]);
        assert!(d.dot(Vec3::X).abs() > 0.999 && (w - 2.0).abs() < 1e-5);
        let (_, w) = line_mean(Vec3::Z, &[(Vec3::X, 1.0), (Vec3::Y, 1.0)]);
        assert!(w < 1e-5, "perpendicular lines cancel");
    }

    #[test]
    fn cylinder_directions_follow_axis_and_rings() {
        let s = tube();
        let topo = Topology::new(&s);
        let fmin = compute(&topo, FlowMode::CurvatureMin);
        let fmax = compute(&topo, FlowMode::CurvatureMax);
        // Interior rows only: the open rims bias the estimate.
        let inner: Vec<usize> = (0..s.positions.len())
            .filter(|&v| s.positions[v].y.abs() < 1.0)
            .collect();
        let mean_err = |f: &FlowField, truth: &dyn Fn(Vec3) -> Vec3| {
            inner
                .iter()
                .map(|&v| {
                    f.tangent[v]
                        .dot(truth(s.positions[v]))
                        .abs()
                        .min(1.0)
                        .acos()
                        .to_degrees()
                })
                .sum::<f32>()
                / inner.len() as f32
        };
        let axis_err = mean_err(&fmin, &|_| Vec3::Y);
        let ring_err = mean_err(&fmax, &|p| Vec3::new(-p.z, 0.0, p.x).normalize());
        assert!(axis_err < 5.0, "curvature-min off the axis by {axis_err}°");
        assert!(ring_err < 5.0, "curvature-max off the rings by {ring_err}°");
        // Mean curvature of a unit cylinder is 1/2.
        let h = mean_curvature(&topo);
        let mean_h = inner.iter().map(|&v| h[v].abs()).sum::<f32>() / inner.len() as f32;
        assert!((mean_h - 0.5).abs() < 0.03, "mean curvature {mean_h}");
        for (v, t) in fmin.tangent.iter().enumerate() {
            assert!((t.length() - 1.0).abs() < 1e-4);
            assert!(t.dot(topo.normals[topo.welded[v] as usize]).abs() < 1e-3);
        }
    }
}
