//! The scene's flow guides: directions, curves, points and features that steer the field where
//! they apply, and the borrowing that carries a guided part's field onto the unguided parts
//! beside it.

use glam::Vec3;
use rayon::prelude::*;

use super::topology::Topology;
use super::{DataTerms, line_mean};
use crate::noise::smoothstep;
use crate::surface::geometry::Surface;

/// Weight of a guide at full strength: twice the most confident curvature.
const GUIDE_WEIGHT: f32 = 8.0;

/// How far (in mean edge lengths, at least) an unguided part looks for a guided part's field.
const BORROW_REACH_EDGES: f32 = 12.0;

/// Parts no guide covers take the field of the nearest guided surface within reach, so separate
/// meshes (eyebrows on skin, a collar under a beard) flow into each other at their borders.
/// Returns the data terms with the borrowed directions blended in.
pub(super) fn borrow_across_parts(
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
    pub(super) fn steer(&self, part: u32) -> bool {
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
    pub(super) fn at(&self, p: Vec3, n: Vec3, part: u32) -> Option<(Vec3, f32)> {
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::field::flow::tests::tube;
    use crate::field::flow::{FlowField, FlowMode, compute, compute_guided};
    use crate::surface::geometry::{MeshData, Part};
    use glam::Mat4;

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
}
