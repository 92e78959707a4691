//! Signed distance toolkit and a deterministic, watertight polygoniser for the built-in head.

use glam::Vec3;
use rayon::prelude::*;

/// Distance to a sphere of radius `r` centred at the origin.
pub fn sphere(p: Vec3, r: f32) -> f32 {
    p.length() - r
}

/// Approximate distance to an origin-centred ellipsoid with semi-axes `r`
/// (the usual `k0 * (k0 - 1) / k1` bound: exact on the surface, close nearby).
pub fn ellipsoid(p: Vec3, r: Vec3) -> f32 {
    let k0 = (p / r).length();
    let k1 = (p / (r * r)).length();
    if k1 > 0.0 {
        k0 * (k0 - 1.0) / k1
    } else {
        -r.min_element()
    }
}

/// Distance to an origin-centred box with half extents `half`, edges rounded by `r`
/// (the rounding is taken out of `half`, so the overall size stays `half`).
pub fn round_box(p: Vec3, half: Vec3, r: f32) -> f32 {
    let q = p.abs() - half + Vec3::splat(r);
    q.max(Vec3::ZERO).length() + q.max_element().min(0.0) - r
}

/// Distance to a capsule: the segment `a`-`b` thickened by `r`.
pub fn capsule(p: Vec3, a: Vec3, b: Vec3, r: f32) -> f32 {
    let pa = p - a;
    let ba = b - a;
    let h = (pa.dot(ba) / ba.length_squared().max(f32::MIN_POSITIVE)).clamp(0.0, 1.0);
    (pa - ba * h).length() - r
}

/// Polynomial smooth minimum; `k` is the blend width. Its gradient is a convex
/// combination of the inputs', so it keeps the distance bound.
pub fn smooth_union(a: f32, b: f32, k: f32) -> f32 {
    if k <= 0.0 {
        return a.min(b);
    }
    let h = (k - (a - b).abs()).max(0.0) / k;
    a.min(b) - h * h * k * 0.25
}

/// Carve `cut` out of `base` with a blend of width `k`.
pub fn smooth_subtraction(base: f32, cut: f32, k: f32) -> f32 {
    -smooth_union(-base, cut, k)
}

/// Smooth intersection of `a` and `b` with a blend of width `k`.
pub fn smooth_intersection(a: f32, b: f32, k: f32) -> f32 {
    -smooth_union(-a, -b, k)
}

/// An indexed triangle mesh; triangles wind counter-clockwise seen from outside.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TriMesh {
    /// Vertex positions.
    pub positions: Vec<Vec3>,
    /// Unit vertex normals.
    pub normals: Vec<Vec3>,
    /// Triangles as vertex indices, counter-clockwise from outside.
    pub triangles: Vec<[u32; 3]>,
}

/// Cells per block side: blocks are the unit of sparse evaluation and of parallel work.
const BLOCK: usize = 8;
/// Points per block side (the block's cells share their outer points with neighbours).
const BP: usize = BLOCK + 1;
/// The least slope bound a block's distance test takes, to tolerate SDFs that are only
/// approximately 1-Lipschitz (approximate ellipsoids).
const BOUND_SLACK: f32 = 1.1;
/// Grid points a block owns: its cells' low corners.
const OWNED: usize = BLOCK * BLOCK * BLOCK;
/// Sub-blocks per block side (each 2 cells wide) and their centres per block.
const SUB: usize = BLOCK / 2;
const CENTRES: usize = SUB * SUB * SUB;
/// Key bit marking an extra centre vertex (not on a grid edge).
const CENTRE_BIT: u64 = 1 << 63;

/// One surface loop inside a cube, as cube-edge indices in outward (CCW) order.
#[derive(Clone, Debug)]
struct CubeLoop {
    edges: Vec<u8>,
    /// The loop crosses one face twice, so a diagonal between its points could also
    /// be a diagonal in the neighbouring cube; such loops are fanned from a centre.
    needs_centre: bool,
}

/// The 12 cube edges as (low corner, axis); corner bits are x = 1, y = 2, z = 4.
fn cube_edges() -> [(u8, u8); 12] {
    let mut out = [(0u8, 0u8); 12];
    let mut n = 0;
    for axis in 0..3u8 {
        for c in 0..8u8 {
            if c & (1 << axis) == 0 {
                out[n] = (c, axis);
                n += 1;
            }
        }
    }
    out
}

fn corner_pos(c: u8) -> Vec3 {
    Vec3::new((c & 1) as f32, ((c >> 1) & 1) as f32, ((c >> 2) & 1) as f32)
}

/// Marching-cubes table built by tracing loops across faces. Every face pairs its
/// crossing edges from its corner signs alone (ambiguous faces keep inside corners
/// apart), so neighbouring cubes always agree and the result is watertight.
fn build_table() -> Vec<Vec<CubeLoop>> {
    let edges = cube_edges();
    let edge_mid = |e: usize| {
        let (c, a) = edges[e];
        corner_pos(c) + Vec3::AXES[a as usize] * 0.5
    };
    // Faces as (axis, side): the four edges lying in each face.
    let faces: Vec<(usize, u8, Vec<usize>)> = (0..3)
        .flat_map(|axis| (0..2u8).map(move |side| (axis, side)))
        .map(|(axis, side)| {
            let on = (0..12)
                .filter(|&e| {
                    let (c, a) = edges[e];
                    a as usize != axis && ((c >> axis) & 1) == side
                })
                .collect();
            (axis, side, on)
        })
        .collect();
    let mut table = Vec::with_capacity(256);
    for case in 0..256usize {
        let inside = |c: u8| (case >> c) & 1 == 1;
        let crosses = |e: usize| {
            let (c, a) = edges[e];
            inside(c) != inside(c | (1 << a))
        };
        // partner[face][edge] = paired edge on that face.
        let mut partner = vec![[usize::MAX; 12]; 6];
        let mut ambiguous = [false; 6];
        for (fi, (_, _, on)) in faces.iter().enumerate() {
            let cross: Vec<usize> = on.iter().copied().filter(|&e| crosses(e)).collect();
            if cross.len() == 2 {
                partner[fi][cross[0]] = cross[1];
                partner[fi][cross[1]] = cross[0];
            } else if cross.len() == 4 {
                ambiguous[fi] = true;
                // Pair the two edges meeting at each inside corner of the face.
                for &e in &cross {
                    let (c, a) = edges[e];
                    let c_in = if inside(c) { c } else { c | (1 << a) };
                    let other = cross.iter().copied().find(|&o| {
                        let (oc, oa) = edges[o];
                        o != e && (oc == c_in || (oc | (1 << oa)) == c_in)
                    });
                    if let Some(o) = other {
                        partner[fi][e] = o;
                    }
                }
            }
        }
        // Direction ea -> eb across face fi is outward-CCW when the inside corner of ea
        // lies on the side of (eb - ea) x n.
        let valid = |fi: usize, ea: usize, eb: usize| {
            let (axis, side, _) = &faces[fi];
            let n = Vec3::AXES[*axis] * if *side == 1 { 1.0 } else { -1.0 };
            let (c, a) = edges[ea];
            let c_in = if inside(c) { c } else { c | (1 << a) };
            let t = edge_mid(eb) - edge_mid(ea);
            t.cross(n).dot(corner_pos(c_in) - edge_mid(ea)) > 0.0
        };
        let faces_of = |e: usize| {
            let mut fs = [0usize; 2];
            let mut k = 0;
            for (fi, (_, _, on)) in faces.iter().enumerate() {
                if on.contains(&e) {
                    fs[k] = fi;
                    k += 1;
                }
            }
            fs
        };
        let mut used = [false; 12];
        let mut loops = Vec::new();
        for start in 0..12 {
            if used[start] || !crosses(start) {
                continue;
            }
            let mut lp = Vec::new();
            let mut faces_used = Vec::new();
            let mut cur = start;
            loop {
                used[cur] = true;
                lp.push(cur as u8);
                let next = faces_of(cur)
                    .into_iter()
                    .map(|fi| (fi, partner[fi][cur]))
                    .find(|&(fi, p)| p != usize::MAX && valid(fi, cur, p));
                let Some((fi, p)) = next else { break };
                faces_used.push(fi);
                cur = p;
                if cur == start || used[cur] {
                    break;
                }
            }
            faces_used.sort_unstable();
            let needs_centre = faces_used.windows(2).any(|w| w[0] == w[1] && ambiguous[w[0]]);
            loops.push(CubeLoop {
                edges: lp,
                needs_centre,
            });
        }
        table.push(loops);
    }
    table
}

/// What sparse evaluation decided about a block.
#[derive(Clone, Copy, Debug)]
enum BlockState {
    /// Near the surface: every point is evaluated.
    Active,
    /// Far from the surface: its points take this value (the SDF at its centre).
    Far(f32),
}

/// Geometry of the sampling grid.
struct Grid {
    min: Vec3,
    cell: f32,
    /// Cells per axis (a multiple of `BLOCK`).
    n: [usize; 3],
    /// Blocks per axis.
    nb: [usize; 3],
}

impl Grid {
    /// The grid of spacing `cell` from `min` covering `max`, a whole number of blocks per axis.
    fn new(min: Vec3, max: Vec3, cell: f32) -> Grid {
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
    fn blocks(&self) -> usize {
        self.nb[0] * self.nb[1] * self.nb[2]
    }
    fn block_of(&self, bi: usize) -> [usize; 3] {
        [
            bi % self.nb[0],
            (bi / self.nb[0]) % self.nb[1],
            bi / (self.nb[0] * self.nb[1]),
        ]
    }
    /// The field's value at grid point `i` as the mesh reads it: walls forced outside, so every
    /// surface closes.
    fn walled(&self, i: [usize; 3], v: f32) -> f32 {
        if self.on_boundary(i) {
            v.max(self.cell * 1e-3)
        } else {
            v
        }
    }
    fn point(&self, i: [usize; 3]) -> Vec3 {
        self.min + Vec3::new(i[0] as f32, i[1] as f32, i[2] as f32) * self.cell
    }
    fn point_index(&self, i: [usize; 3]) -> u64 {
        let s = [self.n[0] as u64 + 1, self.n[1] as u64 + 1];
        (i[2] as u64 * s[1] + i[1] as u64) * s[0] + i[0] as u64
    }
    fn block_index(&self, b: [usize; 3]) -> usize {
        (b[2] * self.nb[1] + b[1]) * self.nb[0] + b[0]
    }
    fn on_boundary(&self, i: [usize; 3]) -> bool {
        (0..3).any(|a| i[a] == 0 || i[a] == self.n[a])
    }
}

/// Loops found in one block, with their vertices keyed by grid edge.
#[derive(Default)]
struct BlockOut {
    verts: Vec<(u64, Vec3)>,
    keys: Vec<u64>,
    /// (start in `keys`, length, centre key or 0).
    loops: Vec<(u32, u8, u64)>,
    /// A bit per cell of the block (x fastest) that the surface crosses.
    crossed: CellMask,
}

/// A bit per cell of a block, x fastest: bit `k % 64` of word `k / 64` for cell `k`.
type CellMask = [u64; OWNED / 64];

/// The cells of a polygonising grid that the surface crosses (corners of both signs), block by
/// block: what `polygonise_cells` needs to mesh the same surface again without looking for it.
#[derive(Clone, Debug, PartialEq)]
pub struct SurfaceCells {
    /// Cells per axis of the grid they lie in.
    pub cells: [u32; 3],
    /// Each block holding crossed cells, in ascending order of block index: the index and a bit
    /// per cell (x fastest).
    pub blocks: Vec<(u32, CellMask)>,
}

impl SurfaceCells {
    /// Appends the cells as bytes (little-endian: the three cell counts, the number of blocks, then
    /// each block's index and its eight mask words).
    pub fn write(&self, out: &mut Vec<u8>) {
        for v in self.cells.into_iter().chain([self.blocks.len() as u32]) {
            out.extend(v.to_le_bytes());
        }
        for (index, mask) in &self.blocks {
            out.extend(index.to_le_bytes());
            for word in mask {
                out.extend(word.to_le_bytes());
            }
        }
    }

    /// Reads cells that `write` wrote from the front of `bytes`, advancing it; `None` if they are
    /// cut short.
    pub fn read(bytes: &mut &[u8]) -> Option<SurfaceCells> {
        fn take<const N: usize>(bytes: &mut &[u8]) -> Option<[u8; N]> {
            let (head, rest) = bytes.split_first_chunk::<N>()?;
            *bytes = rest;
            Some(*head)
        }
        let mut word = || take::<4>(bytes).map(u32::from_le_bytes);
        let cells = [word()?, word()?, word()?];
        let count = word()? as usize;
        let mut blocks = Vec::with_capacity(count.min(bytes.len() / 68));
        for _ in 0..count {
            let index = u32::from_le_bytes(take(bytes)?);
            let mut mask = [0u64; OWNED / 64];
            for w in &mut mask {
                *w = u64::from_le_bytes(take(bytes)?);
            }
            blocks.push((index, mask));
        }
        Some(SurfaceCells { cells, blocks })
    }
}

/// Polygonise the zero set of `sdf` inside the box `min`..`max` on a grid of spacing
/// `cell`, returning a watertight, outward-wound mesh (the surface is closed off at
/// the box walls). Output is identical for any thread count.
///
/// The field is evaluated only near its surface, at two levels, with `lipschitz` bounding its
/// slope (taken as at least 1.1, for approximate distances). Blocks of 8³ cells whose centre is
/// far by that bound take the centre's value. Inside the remaining blocks, a point next to the
/// centre of a 2×2×2-cell sub-block that is far enough takes the centre's value too: on the head
/// this leaves 2.6M grid evaluations. Whatever the bounds, every point has one value whichever
/// block reads it, so the mesh stays watertight; where they hold, the mesh is the one evaluating
/// every point gives (`f32::INFINITY` evaluates every point).
pub fn polygonise(sdf: &(dyn Fn(Vec3) -> f32 + Sync), min: Vec3, max: Vec3, cell: f32, lipschitz: f32) -> TriMesh {
    polygonise_traced(sdf, min, max, cell, lipschitz).0
}

/// `polygonise`, also giving the cells the surface crosses.
pub fn polygonise_traced(
    sdf: &(dyn Fn(Vec3) -> f32 + Sync),
    min: Vec3,
    max: Vec3,
    cell: f32,
    lipschitz: f32,
) -> (TriMesh, SurfaceCells) {
    let grid = Grid::new(min, max, cell);
    let nblocks = grid.blocks();
    let block_of = |bi: usize| grid.block_of(bi);
    let reach = BOUND_SLACK.max(lipschitz) * cell * BLOCK as f32 * 0.5 * 3f32.sqrt() + cell;
    let states: Vec<BlockState> = (0..nblocks)
        .into_par_iter()
        .map(|bi| {
            let b = block_of(bi);
            let c = grid.point([b[0] * BLOCK, b[1] * BLOCK, b[2] * BLOCK]) + Vec3::splat(cell * BLOCK as f32 * 0.5);
            let d = sdf(c);
            if d.abs() <= reach {
                BlockState::Active
            } else {
                BlockState::Far(d)
            }
        })
        .collect();

    // Inside an active block the field is sampled first at the centres of its 2×2×2-cell
    // sub-blocks (the points with odd coordinates, 4³ per block); a point whose distance bound
    // from one of those centres puts it and its axis neighbours on the centre's side of the
    // surface takes the centre's value, since no edge it ends can cross.
    let mut slots = vec![u32::MAX; nblocks];
    let active: Vec<usize> = (0..nblocks)
        .filter(|&bi| matches!(states[bi], BlockState::Active))
        .collect();
    for (k, &bi) in active.iter().enumerate() {
        slots[bi] = k as u32;
    }
    let centres: Vec<[f32; CENTRES]> = active
        .par_iter()
        .map(|&bi| {
            let b = block_of(bi);
            std::array::from_fn(|k| {
                let (x, y, z) = (k % SUB, (k / SUB) % SUB, k / (SUB * SUB));
                sdf(grid.point([
                    b[0] * BLOCK + 2 * x + 1,
                    b[1] * BLOCK + 2 * y + 1,
                    b[2] * BLOCK + 2 * z + 1,
                ]))
            })
        })
        .collect();
    // A centre's value, if its block is active; `c` has odd coordinates, so it lies inside
    // exactly one block.
    let centre = |c: [usize; 3]| -> Option<f32> {
        let slot = slots[grid.block_index([c[0] / BLOCK, c[1] / BLOCK, c[2] / BLOCK])];
        let k = ((c[2] % BLOCK) / 2 * SUB + (c[1] % BLOCK) / 2) * SUB + (c[0] % BLOCK) / 2;
        (slot != u32::MAX).then(|| centres[slot as usize][k])
    };
    // The distance a centre must clear for a point `√m` cells from it (m = 1, 2, 3 of its
    // coordinates even) and that point's axis neighbours, one cell further; a centre itself
    // takes its own value.
    let clear = [0.0, 1.0, 2f32.sqrt(), 3f32.sqrt()].map(|r| lipschitz * cell * (r + 1.0));

    // The field as one function of the grid point, whichever block asks: evaluated
    // if any block holding the point is active (unless a centre settles it), else the far
    // value of its own block; walls are forced outside so every surface closes.
    let near_value = |i: [usize; 3]| -> f32 {
        // Next to a wall the forced value can change a sign: always evaluated there.
        if (0..3).any(|a| i[a] <= 1 || i[a] + 1 >= grid.n[a]) {
            return sdf(grid.point(i));
        }
        // The centres around the point: its own coordinate where that is odd, the two either
        // side where it is even.
        let even = i.map(|v| v.is_multiple_of(2));
        let sides = i.map(|v| [v - 1, v + 1]);
        let own = i.map(|v| [v]);
        let around = |a: usize| if even[a] { &sides[a][..] } else { &own[a][..] };
        let clearance = clear[even.iter().filter(|&&e| e).count()];
        for &cz in around(2) {
            for &cy in around(1) {
                for &cx in around(0) {
                    if let Some(d) = centre([cx, cy, cz])
                        && (d.abs() > clearance || [cx, cy, cz] == i)
                    {
                        return d;
                    }
                }
            }
        }
        sdf(grid.point(i))
    };
    let value_at = |i: [usize; 3]| -> f32 {
        let mut evaluated = false;
        let mut ranges = [[0usize; 2]; 3];
        for a in 0..3 {
            let hi = (i[a] / BLOCK).min(grid.nb[a] - 1);
            let lo = if i[a].is_multiple_of(BLOCK) && i[a] > 0 {
                i[a] / BLOCK - 1
            } else {
                hi
            };
            ranges[a] = [lo, hi];
        }
        'search: for bz in ranges[2][0]..=ranges[2][1] {
            for by in ranges[1][0]..=ranges[1][1] {
                for bx in ranges[0][0]..=ranges[0][1] {
                    if matches!(states[grid.block_index([bx, by, bz])], BlockState::Active) {
                        evaluated = true;
                        break 'search;
                    }
                }
            }
        }
        let v = if evaluated {
            near_value(i)
        } else {
            match states[grid.block_index([ranges[0][1], ranges[1][1], ranges[2][1]])] {
                BlockState::Far(d) => d,
                BlockState::Active => sdf(grid.point(i)),
            }
        };
        grid.walled(i, v)
    };

    // A far block needs work only if something around it could differ in sign.
    let needs_work = |bi: usize| -> bool {
        let BlockState::Far(d) = states[bi] else {
            return true;
        };
        let b = block_of(bi);
        if d < 0.0 && (0..3).any(|a| b[a] == 0 || b[a] + 1 == grid.nb[a]) {
            return true;
        }
        for dz in -1i64..=1 {
            for dy in -1i64..=1 {
                for dx in -1i64..=1 {
                    let nbk = [b[0] as i64 + dx, b[1] as i64 + dy, b[2] as i64 + dz];
                    if (0..3).any(|a| nbk[a] < 0 || nbk[a] >= grid.nb[a] as i64) {
                        continue;
                    }
                    let j = grid.block_index([nbk[0] as usize, nbk[1] as usize, nbk[2] as usize]);
                    match states[j] {
                        BlockState::Active => return true,
                        BlockState::Far(e) if (e < 0.0) != (d < 0.0) => return true,
                        BlockState::Far(_) => {}
                    }
                }
            }
        }
        false
    };

    // Each grid point is evaluated once, by the block that owns it (the one whose cells it is
    // the low corner of); a block reads the points on its upper faces from its neighbours. Points
    // on the grid's upper walls, which no block owns, are evaluated where they are read.
    let work: Vec<bool> = (0..nblocks).into_par_iter().map(needs_work).collect();
    let mut owner = vec![u32::MAX; nblocks];
    for bi in (0..nblocks).filter(|&bi| work[bi]) {
        let b = block_of(bi);
        for o in 0..8 {
            let nb = [b[0] + (o & 1), b[1] + ((o >> 1) & 1), b[2] + ((o >> 2) & 1)];
            if (0..3).all(|a| nb[a] < grid.nb[a]) {
                owner[grid.block_index(nb)] = 0;
            }
        }
    }
    let owners: Vec<usize> = (0..nblocks).filter(|&bi| owner[bi] == 0).collect();
    for (k, &bi) in owners.iter().enumerate() {
        owner[bi] = k as u32;
    }
    let mut owned = vec![0f32; owners.len() * OWNED];
    owned.par_chunks_mut(OWNED).zip(&owners).for_each(|(vals, &bi)| {
        let b = block_of(bi);
        for (k, v) in vals.iter_mut().enumerate() {
            let (x, y, z) = (k % BLOCK, (k / BLOCK) % BLOCK, k / (BLOCK * BLOCK));
            let i = [b[0] * BLOCK + x, b[1] * BLOCK + y, b[2] * BLOCK + z];
            // Off its low faces a point of a far block lies in no other block: it takes the
            // block's value without the search.
            *v = match states[bi] {
                BlockState::Far(d) if x > 0 && y > 0 && z > 0 && !grid.on_boundary(i) => d,
                _ => value_at(i),
            };
        }
    });
    let read = |i: [usize; 3]| -> f32 {
        if (0..3).any(|a| i[a] == grid.n[a]) {
            return value_at(i);
        }
        let slot = owner[grid.block_index([i[0] / BLOCK, i[1] / BLOCK, i[2] / BLOCK])] as usize;
        owned[slot * OWNED + ((i[2] % BLOCK) * BLOCK + i[1] % BLOCK) * BLOCK + i[0] % BLOCK]
    };

    let (table, edges) = (build_table(), cube_edges());
    let outs: Vec<BlockOut> = (0..nblocks)
        .into_par_iter()
        .map(|bi| {
            if !work[bi] {
                return BlockOut::default();
            }
            let b = block_of(bi);
            let base = [b[0] * BLOCK, b[1] * BLOCK, b[2] * BLOCK];
            let mut vals = [0f32; BP * BP * BP];
            for z in 0..BP {
                for y in 0..BP {
                    for x in 0..BP {
                        vals[(z * BP + y) * BP + x] = read([base[0] + x, base[1] + y, base[2] + z]);
                    }
                }
            }
            let mut out = BlockOut::default();
            // Most blocks next to the surface do not reach it.
            let inside = vals.iter().filter(|v| **v < 0.0).count();
            if inside == 0 || inside == vals.len() {
                return out;
            }
            for k in 0..OWNED {
                let corner = |c: u8| vals[local_point(k, c)];
                let case = cube_case(corner);
                if case != 0 && case != 255 {
                    out.crossed[k / 64] |= 1 << (k % 64);
                    cell_loops(&mut out, &grid, (&edges, &table[case]), base, k, corner);
                }
            }
            out
        })
        .collect();
    let crossed = SurfaceCells {
        cells: grid.n.map(|n| n as u32),
        blocks: outs
            .iter()
            .enumerate()
            .filter(|(_, o)| o.crossed.iter().any(|&w| w != 0))
            .map(|(bi, o)| (bi as u32, o.crossed))
            .collect(),
    };
    (weld(sdf, &grid, &outs), crossed)
}

/// Polygonises the zero set of `sdf` in the box `min`..`max` on a grid of spacing `cell` again,
/// evaluating it only at the corners of the cells `crossed` lists (as `polygonise_traced` gave
/// them for the same box and cell): the mesh `polygonise` makes wherever its bounds hold, at a
/// quarter of the grid's evaluations on the head. `None` when the cells are not those of this
/// field: they belong to another grid, one of them is not crossed, or the surface leaves them
/// (a face with corners of both signs opens onto a cell not listed).
pub fn polygonise_cells(
    sdf: &(dyn Fn(Vec3) -> f32 + Sync),
    min: Vec3,
    max: Vec3,
    cell: f32,
    crossed: &SurfaceCells,
) -> Option<TriMesh> {
    let grid = Grid::new(min, max, cell);
    let nblocks = grid.blocks();
    let fits = crossed.cells == grid.n.map(|n| n as u32)
        && crossed.blocks.windows(2).all(|w| w[0].0 < w[1].0)
        && crossed.blocks.last().is_none_or(|b| (b.0 as usize) < nblocks);
    if !fits {
        return None;
    }
    let mut slot = vec![u32::MAX; nblocks];
    for (k, (bi, _)) in crossed.blocks.iter().enumerate() {
        slot[*bi as usize] = k as u32;
    }
    // Whether the cell at global coordinates `c` is listed (false off the grid).
    let listed = |c: [i64; 3]| {
        if (0..3).any(|a| c[a] < 0 || c[a] >= grid.n[a] as i64) {
            return false;
        }
        let c = c.map(|v| v as usize);
        let s = slot[grid.block_index([c[0] / BLOCK, c[1] / BLOCK, c[2] / BLOCK])];
        let k = ((c[2] % BLOCK) * BLOCK + c[1] % BLOCK) * BLOCK + c[0] % BLOCK;
        s != u32::MAX && crossed.blocks[s as usize].1[k / 64] >> (k % 64) & 1 == 1
    };
    let (table, edges) = (build_table(), cube_edges());
    let outs: Option<Vec<BlockOut>> = crossed
        .blocks
        .par_iter()
        .map(|&(bi, mask)| {
            let b = grid.block_of(bi as usize);
            let base = [b[0] * BLOCK, b[1] * BLOCK, b[2] * BLOCK];
            let cells = (0..OWNED).filter(|k| mask[k / 64] >> (k % 64) & 1 == 1);
            // The field at the corners of the block's crossed cells, each evaluated once.
            let mut vals = [f32::NAN; BP * BP * BP];
            for k in cells.clone() {
                for c in 0..8u8 {
                    let l = local_point(k, c);
                    if vals[l].is_nan() {
                        let i = [base[0] + l % BP, base[1] + (l / BP) % BP, base[2] + l / (BP * BP)];
                        vals[l] = grid.walled(i, sdf(grid.point(i)));
                    }
                }
            }
            let mut out = BlockOut {
                crossed: mask,
                ..BlockOut::default()
            };
            for k in cells {
                let corner = |c: u8| vals[local_point(k, c)];
                let case = cube_case(corner);
                let g = [
                    (base[0] + k % BLOCK) as i64,
                    (base[1] + (k / BLOCK) % BLOCK) as i64,
                    (base[2] + k / (BLOCK * BLOCK)) as i64,
                ];
                // Each face whose corners differ in sign is crossed, and so is the cell beyond it.
                let open = (0..6).any(|f| {
                    let (axis, side) = (f / 2, f % 2);
                    let on = case as u8 & FACE_CORNERS[f];
                    let mut beyond = g;
                    beyond[axis] += if side == 1 { 1 } else { -1 };
                    on != 0 && on != FACE_CORNERS[f] && !listed(beyond)
                });
                if case == 0 || case == 255 || open {
                    return None;
                }
                cell_loops(&mut out, &grid, (&edges, &table[case]), base, k, corner);
            }
            Some(out)
        })
        .collect();
    Some(weld(sdf, &grid, &outs?))
}

/// The corners (bits x = 1, y = 2, z = 4) on each face of a cube, faces in the order (axis,
/// side): low x, high x, low y, high y, low z, high z.
const FACE_CORNERS: [u8; 6] = [0x55, 0xaa, 0x33, 0xcc, 0x0f, 0xf0];

/// Index into a block's `BP`³ points of corner `c` (bits x = 1, y = 2, z = 4) of its cell `k`.
fn local_point(k: usize, c: u8) -> usize {
    let (x, y, z) = (k % BLOCK, (k / BLOCK) % BLOCK, k / (BLOCK * BLOCK));
    let (cx, cy, cz) = ((c & 1) as usize, ((c >> 1) & 1) as usize, ((c >> 2) & 1) as usize);
    ((z + cz) * BP + y + cy) * BP + x + cx
}

/// The marching-cubes case of a cell: bit `c` set where corner `c` is inside.
fn cube_case(corner: impl Fn(u8) -> f32) -> usize {
    (0..8u8).fold(0usize, |acc, c| acc | (((corner(c) < 0.0) as usize) << c))
}

/// Adds the loops of cell `k` of the block at grid point `base` to `out`, `loops` being its
/// case's, with the crossings placed by linear interpolation of the corner values.
fn cell_loops(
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
fn weld(sdf: &(dyn Fn(Vec3) -> f32 + Sync), grid: &Grid, outs: &[BlockOut]) -> TriMesh {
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

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::noise::{fbm, gradient_noise};
    use std::collections::HashMap;
    use std::sync::atomic::{AtomicUsize, Ordering};

    /// Panics unless every directed edge is matched by exactly one reverse edge.
    pub(crate) fn assert_watertight(mesh: &TriMesh) {
        let mut count: HashMap<(u32, u32), i32> = HashMap::new();
        for t in &mesh.triangles {
            assert!(t[0] != t[1] && t[1] != t[2] && t[0] != t[2], "repeated vertex {t:?}");
            for k in 0..3 {
                *count.entry((t[k], t[(k + 1) % 3])).or_default() += 1;
            }
        }
        for (&(a, b), &c) in &count {
            assert_eq!(c, 1, "directed edge ({a},{b}) used {c} times");
            assert_eq!(count.get(&(b, a)), Some(&1), "edge ({a},{b}) has no twin");
        }
    }

    /// Volume by the divergence theorem (positive for outward winding).
    pub(crate) fn volume(mesh: &TriMesh) -> f64 {
        mesh.triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| mesh.positions[i as usize].as_dvec3());
                a.dot(b.cross(c)) / 6.0
            })
            .sum()
    }

    pub(crate) fn assert_no_degenerate(mesh: &TriMesh) {
        for t in &mesh.triangles {
            let [a, b, c] = t.map(|i| mesh.positions[i as usize].as_dvec3());
            assert!((b - a).cross(c - a).length() > 0.0, "zero-area triangle {t:?}");
        }
    }

    #[test]
    fn table_loops_close_and_cover_every_crossing() {
        let edges = cube_edges();
        for (case, loops) in build_table().iter().enumerate() {
            let mut seen = [0; 12];
            for lp in loops {
                assert!(lp.edges.len() >= 3, "case {case}");
                for &e in &lp.edges {
                    seen[e as usize] += 1;
                }
            }
            for (e, &(c, a)) in edges.iter().enumerate() {
                let crosses = ((case >> c) & 1) != ((case >> (c | (1 << a))) & 1);
                assert_eq!(seen[e], crosses as i32, "case {case} edge {e}");
            }
        }
    }

    #[test]
    fn sphere_is_accurate_watertight_and_outward() {
        let r = 0.1;
        let cell = 0.006;
        let c = Vec3::new(0.013, -0.007, 0.004);
        let f = move |p: Vec3| sphere(p - c, r);
        let mesh = polygonise(&f, Vec3::splat(-0.15), Vec3::splat(0.15), cell, 1.0);
        assert!(mesh.triangles.len() > 1000);
        for (p, n) in mesh.positions.iter().zip(&mesh.normals) {
            let d = *p - c;
            assert!((d.length() - r).abs() < cell / 10.0, "off surface: {}", d.length());
            assert!(n.angle_between(d.normalize()).to_degrees() < 2.0);
        }
        assert_watertight(&mesh);
        assert_no_degenerate(&mesh);
        let exact = 4.0 / 3.0 * std::f64::consts::PI * (r as f64).powi(3);
        let v = volume(&mesh);
        assert!((v - exact).abs() / exact < 0.01, "volume {v} vs {exact}");
        for t in &mesh.triangles {
            let [a, b, cc] = t.map(|i| mesh.positions[i as usize]);
            let nrm = (b - a).cross(cc - a);
            assert!(nrm.dot((a + b + cc) / 3.0 - c) > 0.0, "inward triangle");
        }
    }

    /// A lumpy sphere with bumps a few cells wide, about 1.2-Lipschitz, counting its calls.
    fn counted_lumps(evaluations: &AtomicUsize) -> impl Fn(Vec3) -> f32 + Sync + '_ {
        |p: Vec3| {
            evaluations.fetch_add(1, Ordering::Relaxed);
            (sphere(p - Vec3::new(0.01, 0.0, -0.02), 0.07) + 0.004 * fbm(p * 60.0, 2, 3)) / 1.2
        }
    }

    #[test]
    fn the_band_gives_the_mesh_of_evaluating_every_point() {
        let evaluations = AtomicUsize::new(0);
        let f = counted_lumps(&evaluations);
        let every = polygonise(&f, Vec3::splat(-0.1), Vec3::splat(0.1), 0.002, f32::INFINITY);
        let all = evaluations.swap(0, Ordering::Relaxed);
        let banded = polygonise(&f, Vec3::splat(-0.1), Vec3::splat(0.1), 0.002, 1.1);
        let some = evaluations.load(Ordering::Relaxed);
        assert!(banded == every, "the band moved the surface");
        assert!(some * 2 < all, "{some} evaluations with the band, {all} without");
    }

    #[test]
    fn meshing_the_traced_cells_again_gives_the_same_mesh_and_refuses_another_field() {
        let evaluations = AtomicUsize::new(0);
        let f = counted_lumps(&evaluations);
        let (lo, hi) = (Vec3::splat(-0.1), Vec3::splat(0.1));
        let (mesh, cells) = polygonise_traced(&f, lo, hi, 0.002, 1.1);
        let searched = evaluations.swap(0, Ordering::Relaxed);
        assert!(polygonise_cells(&f, lo, hi, 0.002, &cells) == Some(mesh));
        let again = evaluations.swap(0, Ordering::Relaxed);
        assert!(
            again < searched,
            "{again} evaluations from the cells, {searched} searching"
        );
        let mut bytes = Vec::new();
        cells.write(&mut bytes);
        assert_eq!(SurfaceCells::read(&mut bytes.as_slice()), Some(cells.clone()));
        assert_eq!(SurfaceCells::read(&mut &bytes[..bytes.len() - 1]), None);
        // A surface moved by more than a cell leaves the cells; another grid does not fit them.
        let grown = |p: Vec3| f(p) - 0.003;
        assert!(polygonise_cells(&grown, lo, hi, 0.002, &cells).is_none());
        assert!(polygonise_cells(&f, lo, hi, 0.0025, &cells).is_none());
    }

    #[test]
    fn surface_cut_by_the_box_is_closed() {
        let f = |p: Vec3| sphere(p, 0.1);
        let mesh = polygonise(&f, Vec3::splat(-0.05), Vec3::splat(0.05), 0.005, 1.0);
        assert_watertight(&mesh);
        assert!(volume(&mesh) > 0.0);
    }

    #[test]
    fn noisy_thin_shell_is_watertight() {
        // Thin, lumpy shells create ambiguous faces; they must still close.
        let f = |p: Vec3| {
            let shell = sphere(p, 0.08).abs() - 0.004;
            (shell - 0.006 * fbm(p * 40.0, 3, 7)) / 1.5
        };
        let mesh = polygonise(&f, Vec3::splat(-0.1), Vec3::splat(0.1), 0.004, 1.5);
        assert_watertight(&mesh);
        assert_no_degenerate(&mesh);
    }

    #[test]
    fn gyroid_at_grid_scale_is_watertight() {
        // Features about one cell wide hit every ambiguous case, tunnels included.
        let f = |p: Vec3| {
            let q = p * 90.0;
            let g = q.x.sin() * q.y.cos() + q.y.sin() * q.z.cos() + q.z.sin() * q.x.cos();
            (g / 150.0).max(sphere(p, 0.06))
        };
        let mesh = polygonise(&f, Vec3::splat(-0.07), Vec3::splat(0.07), 0.011, 1.1);
        assert!(!mesh.triangles.is_empty());
        assert_watertight(&mesh);
        assert_no_degenerate(&mesh);
        // A slope bound far too small culls points whose sign it gets wrong: the mesh
        // changes, but it still closes.
        let culled = polygonise(&f, Vec3::splat(-0.07), Vec3::splat(0.07), 0.011, 0.2);
        assert!(culled != mesh);
        assert_watertight(&culled);
    }

    #[test]
    fn smooth_ops_bracket_min_max() {
        let (a, b) = (0.3f32, 0.35f32);
        assert!(smooth_union(a, b, 0.1) <= a.min(b));
        assert!(smooth_intersection(a, b, 0.1) >= a.max(b));
        assert!(smooth_subtraction(a, -b, 0.1) >= a.max(b));
        assert_eq!(
            fbm(Vec3::new(0.3, 1.7, -2.2), 3, 5),
            fbm(Vec3::new(0.3, 1.7, -2.2), 3, 5)
        );
        assert!((-1.5..=1.5).contains(&gradient_noise(Vec3::new(0.37, 0.51, 0.77), 1)));
    }
}
