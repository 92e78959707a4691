//! The polygoniser: the zero set of a field on a sparse grid, evaluated only near its surface.

use glam::Vec3;
use rayon::prelude::*;

use super::TriMesh;
use super::grid::{
    BLOCK, BOUND_SLACK, BP, BlockOut, CENTRES, CellMask, Grid, OWNED, SUB, cell_loops, local_point, weld,
};
use super::table::{FACE_CORNERS, build_table, cube_case, cube_edges};

/// What sparse evaluation decided about a block.
#[derive(Clone, Copy, Debug)]
enum BlockState {
    /// Near the surface: every point is evaluated.
    Active,
    /// Far from the surface: its points take this value (the SDF at its centre).
    Far(f32),
}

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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::noise::fbm;
    use crate::surface::sdf::sphere;
    use crate::surface::sdf::tests::{assert_no_degenerate, assert_watertight, volume};
    use std::sync::atomic::{AtomicUsize, Ordering};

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
}
