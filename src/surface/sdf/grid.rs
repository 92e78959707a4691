//! The sampling grid of the polygoniser, and the meshing of each block's cube loops into one
//! welded, thread-independent mesh.

use glam::Vec3;
use rayon::prelude::*;

use super::TriMesh;
use super::table::CubeLoop;

/// Cells per block side: blocks are the unit of sparse evaluation and of parallel work.
pub(super) const BLOCK: usize = 8;
/// Points per block side (the block's cells share their outer points with neighbours).
pub(super) const BP: usize = BLOCK + 1;
/// The least slope bound a block's distance test takes, to tolerate SDFs that are only
/// approximately 1-Lipschitz (approximate ellipsoids).
pub(super) const BOUND_SLACK: f32 = 1.1;
/// Grid points a block owns: its cells' low corners.
pub(super) const OWNED: usize = BLOCK * BLOCK * BLOCK;
/// Sub-blocks per block side (each 2 cells wide) and their centres per block.
pub(super) const SUB: usize = BLOCK / 2;
pub(super) const CENTRES: usize = SUB * SUB * SUB;
/// Key bit marking an extra centre vertex (not on a grid edge).
const CENTRE_BIT: u64 = 1 << 63;

/// Geometry of the sampling grid.
pub(super) struct Grid {
    pub(super) min: Vec3,
    pub(super) cell: f32,
    /// Cells per axis (a multiple of `BLOCK`).
    pub(super) n: [usize; 3],
    /// Blocks per axis.
    pub(super) nb: [usize; 3],
}

impl Grid {
    /// The grid of spacing `cell` from `min` covering `max`, a whole number of blocks per axis.
    pub(super) fn new(min: Vec3, max: Vec3, cell: f32) -> Grid {
        let ext = (max - min).max(Vec3::splat(cell));
        let cells = |e: f32| (((e / cell).ceil() as usize).div_ceil(BLOCK)).max(1) * BLOCK;
        let n = [cells(ext.x), cells(ext.y), cells(ext.z)];
        Grid {
            min,
            cell,
            n,
            nb: [n[0] / BLOCK, n[1] / BLOCK, n[2] / BLOCK],
        }
    }
    pub(super) fn blocks(&self) -> usize {
        self.nb[0] * self.nb[1] * self.nb[2]
    }
    pub(super) fn block_of(&self, bi: usize) -> [usize; 3] {
        [
            bi % self.nb[0],
            (bi / self.nb[0]) % self.nb[1],
            bi / (self.nb[0] * self.nb[1]),
        ]
    }
    /// The field's value at grid point `i` as the mesh reads it: walls forced outside, so every
    /// surface closes.
    pub(super) fn walled(&self, i: [usize; 3], v: f32) -> f32 {
        if self.on_boundary(i) {
            v.max(self.cell * 1e-3)
        } else {
            v
        }
    }
    pub(super) fn point(&self, i: [usize; 3]) -> Vec3 {
        self.min + Vec3::new(i[0] as f32, i[1] as f32, i[2] as f32) * self.cell
    }
    pub(super) fn point_index(&self, i: [usize; 3]) -> u64 {
        let s = [self.n[0] as u64 + 1, self.n[1] as u64 + 1];
        (i[2] as u64 * s[1] + i[1] as u64) * s[0] + i[0] as u64
    }
    pub(super) fn block_index(&self, b: [usize; 3]) -> usize {
        (b[2] * self.nb[1] + b[1]) * self.nb[0] + b[0]
    }
    pub(super) fn on_boundary(&self, i: [usize; 3]) -> bool {
        (0..3).any(|a| i[a] == 0 || i[a] == self.n[a])
    }
}

/// Loops found in one block, with their vertices keyed by grid edge.
#[derive(Default)]
pub(super) struct BlockOut {
    pub(super) verts: Vec<(u64, Vec3)>,
    pub(super) keys: Vec<u64>,
    /// (start in `keys`, length, centre key or 0).
    pub(super) loops: Vec<(u32, u8, u64)>,
    /// A bit per cell of the block (x fastest) that the surface crosses.
    pub(super) crossed: CellMask,
}

/// A bit per cell of a block, x fastest: bit `k % 64` of word `k / 64` for cell `k`.
pub(super) type CellMask = [u64; OWNED / 64];

/// Index into a block's `BP`³ points of corner `c` (bits x = 1, y = 2, z = 4) of its cell `k`.
pub(super) fn local_point(k: usize, c: u8) -> usize {
    let (x, y, z) = (k % BLOCK, (k / BLOCK) % BLOCK, k / (BLOCK * BLOCK));
    let (cx, cy, cz) = ((c & 1) as usize, ((c >> 1) & 1) as usize, ((c >> 2) & 1) as usize);
    ((z + cz) * BP + y + cy) * BP + x + cx
}

/// Adds the loops of cell `k` of the block at grid point `base` to `out`, `loops` being its
/// case's, with the crossings placed by linear interpolation of the corner values.
pub(super) fn cell_loops(
    out: &mut BlockOut,
    grid: &Grid,
    (edges, loops): (&[(u8, u8); 12], &[CubeLoop]),
    base: [usize; 3],
    k: usize,
    corner: impl Fn(u8) -> f32,
) {
    let cell_pt = [
        base[0] + k % BLOCK,
        base[1] + (k / BLOCK) % BLOCK,
        base[2] + k / (BLOCK * BLOCK),
    ];
    for (li, lp) in loops.iter().enumerate() {
        let start = out.keys.len() as u32;
        let mut sum = Vec3::ZERO;
        for &e in &lp.edges {
            let (c, axis) = edges[e as usize];
            let lo = [
                cell_pt[0] + (c & 1) as usize,
                cell_pt[1] + ((c >> 1) & 1) as usize,
                cell_pt[2] + ((c >> 2) & 1) as usize,
            ];
            let v0 = corner(c);
            let v1 = corner(c | (1 << axis));
            let t = (v0 / (v0 - v1)).clamp(0.01, 0.99);
            let pos = grid.point(lo) + Vec3::AXES[axis as usize] * (t * grid.cell);
            let key = grid.point_index(lo) * 3 + axis as u64;
            out.verts.push((key, pos));
            out.keys.push(key);
            sum += pos;
        }
        let centre = if lp.needs_centre {
            let key = CENTRE_BIT | (grid.point_index(cell_pt) * 4 + li as u64);
            out.verts.push((key, sum / lp.edges.len() as f32));
            key
        } else {
            0
        };
        out.loops.push((start, lp.edges.len() as u8, centre));
    }
}

/// The mesh of the blocks' loops: one vertex per grid edge (or loop centre), numbered in key
/// order so the numbering is thread-independent, moved onto the surface of `sdf`.
pub(super) fn weld(sdf: &(dyn Fn(Vec3) -> f32 + Sync), grid: &Grid, outs: &[BlockOut]) -> TriMesh {
    let cell = grid.cell;
    let mut verts: Vec<(u64, Vec3)> = outs.iter().flat_map(|o| o.verts.iter().copied()).collect();
    verts.par_sort_unstable_by_key(|v| v.0);
    verts.dedup_by_key(|v| v.0);
    let keys: Vec<u64> = verts.iter().map(|v| v.0).collect();

    // Newton step along the central-difference gradient; the six samples also give
    // the value at the vertex (their mean, accurate to O(h^2)), and since an SDF's
    // gradient barely turns along it, the same gradient serves as the normal.
    let h = cell * 0.1;
    let projected: Vec<(Vec3, Vec3)> = verts
        .par_iter()
        .map(|&(_, p)| {
            let s = [
                sdf(p + Vec3::X * h),
                sdf(p - Vec3::X * h),
                sdf(p + Vec3::Y * h),
                sdf(p - Vec3::Y * h),
                sdf(p + Vec3::Z * h),
                sdf(p - Vec3::Z * h),
            ];
            let g = Vec3::new(s[0] - s[1], s[2] - s[3], s[4] - s[5]) / (2.0 * h);
            let value = s.iter().sum::<f32>() / 6.0;
            let g2 = g.length_squared();
            if g2 > 1e-12 {
                let step = g * (value / g2);
                (p - step.clamp_length_max(cell), g / g2.sqrt())
            } else {
                (p, Vec3::Y)
            }
        })
        .collect();
    let positions: Vec<Vec3> = projected.iter().map(|v| v.0).collect();
    let normals: Vec<Vec3> = projected.iter().map(|v| v.1).collect();

    let index_of = |key: u64| keys.binary_search(&key).map_or(0, |i| i as u32);
    let triangles: Vec<[u32; 3]> = outs
        .par_iter()
        .flat_map_iter(|o| {
            let mut tris = Vec::new();
            for &(start, len, centre) in &o.loops {
                let ring: Vec<u32> = o.keys[start as usize..start as usize + len as usize]
                    .iter()
                    .map(|&k| index_of(k))
                    .collect();
                triangulate(&ring, (centre != 0).then(|| index_of(centre)), &positions, &mut tris);
            }
            tris
        })
        .collect();
    TriMesh {
        positions,
        normals,
        triangles,
    }
}

/// Triangulate one CCW loop: a fan from `centre` if given, else by repeatedly cutting
/// the ear with the shortest non-degenerate diagonal (a quad splits along its shorter
/// diagonal).
fn triangulate(ring: &[u32], centre: Option<u32>, pos: &[Vec3], tris: &mut Vec<[u32; 3]>) {
    if let Some(c) = centre {
        for i in 0..ring.len() {
            tris.push([c, ring[i], ring[(i + 1) % ring.len()]]);
        }
        return;
    }
    let mut poly = ring.to_vec();
    while poly.len() > 3 {
        let m = poly.len();
        let ear = |i: usize| {
            let (a, b, c) = (poly[(i + m - 1) % m], poly[i], poly[(i + 1) % m]);
            let (pa, pb, pc) = (pos[a as usize], pos[b as usize], pos[c as usize]);
            let flat = (pb - pa).cross(pc - pa).length_squared() <= 0.0;
            (flat, pa.distance_squared(pc))
        };
        let mut best = 0;
        let mut best_score = ear(0);
        for i in 1..m {
            let s = ear(i);
            if (s.0, s.1) < (best_score.0, best_score.1) {
                best = i;
                best_score = s;
            }
        }
        tris.push([poly[(best + m - 1) % m], poly[best], poly[(best + 1) % m]]);
        poly.remove(best);
    }
    tris.push([poly[0], poly[1], poly[2]]);
}
