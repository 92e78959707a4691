//! The marching-cubes table: each corner-sign case's surface loops, traced face by face so
//! neighbouring cubes always agree.

use glam::Vec3;

/// One surface loop inside a cube, as cube-edge indices in outward (CCW) order.
#[derive(Clone, Debug)]
pub(super) struct CubeLoop {
    pub(super) edges: Vec<u8>,
    /// The loop crosses one face twice, so a diagonal between its points could also
    /// be a diagonal in the neighbouring cube; such loops are fanned from a centre.
    pub(super) needs_centre: bool,
}

/// The 12 cube edges as (low corner, axis); corner bits are x = 1, y = 2, z = 4.
pub(super) fn cube_edges() -> [(u8, u8); 12] {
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
pub(super) fn build_table() -> Vec<Vec<CubeLoop>> {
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

/// The corners (bits x = 1, y = 2, z = 4) on each face of a cube, faces in the order (axis,
/// side): low x, high x, low y, high y, low z, high z.
pub(super) const FACE_CORNERS: [u8; 6] = [0x55, 0xaa, 0x33, 0xcc, 0x0f, 0xf0];

/// The marching-cubes case of a cell: bit `c` set where corner `c` is inside.
pub(super) fn cube_case(corner: impl Fn(u8) -> f32) -> usize {
    (0..8u8).fold(0usize, |acc, c| acc | (((corner(c) < 0.0) as usize) << c))
}

#[cfg(test)]
mod tests {
    use super::*;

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
}
