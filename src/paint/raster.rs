//! Primary visibility by rasterising the surface: for each pixel centre, the triangle its camera
//! ray meets first and how far away. The raster only proposes candidates (every triangle whose
//! projection comes within [`EDGE_MARGIN`] of the centre); the tracer's own ray–triangle test
//! decides each one, so the hits are the ones `Tracer::closest` finds, in a fraction of the
//! time: a 1280 × 720 frame of the default portrait's 549k triangles casts 0.9 M rays through the
//! BVH, at 3.5–4 M rays/s per thread, where the raster touches each triangle once.

use glam::{DVec2, Vec2};
use rayon::prelude::*;

use crate::camera::Lens;
use crate::surface::geometry::Surface;
use crate::surface::trace::TriangleTest;

/// Rows per band: bands are rasterised in parallel, each triangle in every band it reaches.
const BAND: usize = 16;
/// How far outside a projected edge, in pixels, a centre still makes the triangle a candidate:
/// far more than the rounding of the projection (about 10⁻⁴ px at 10⁴ px from the centre) so the
/// ray test, not the raster, decides at every edge.
const EDGE_MARGIN: f64 = 0.01;
/// Projected coordinates beyond this many pixels mean a vertex all but on the eye plane: such a
/// frame is left to the ray tracer.
const FAR_PX: f32 = 1e6;

/// The raster's buffers, kept between frames.
#[derive(Debug, Default)]
pub struct Raster {
    /// Each vertex projected: pixel position and depth along the view axis.
    projected: Vec<(Vec2, f32)>,
    /// Per band, the triangles that reach it.
    bins: Vec<Vec<u32>>,
}

/// No triangle: the value of a pixel that sees none.
pub const NO_HIT: (f32, u32) = (f32::INFINITY, u32::MAX);

impl Raster {
    /// Fills `first` (row-major, `width × height`) with each pixel centre's first hit as
    /// (distance along the ray, triangle), [`NO_HIT`] where the ray meets nothing. Ties in
    /// distance go to the lower triangle index, so the result does not depend on the thread
    /// count. Returns false, leaving `first` unspecified, when a triangle crosses the eye plane:
    /// its projection is no triangle, and the caller traces rays instead.
    pub fn first_hits(
        &mut self,
        surface: &Surface,
        lens: &Lens,
        (width, height): (usize, usize),
        first: &mut Vec<(f32, u32)>,
    ) -> bool {
        self.projected.clear();
        self.projected
            .par_extend(surface.positions.par_iter().map(|p| lens.project(*p)));
        let bands = height.div_ceil(BAND);
        let projected = &self.projected;
        // Binned in parallel chunks, each into bins of its own, joined in chunk order.
        let chunk = surface
            .triangles
            .len()
            .div_ceil(4 * rayon::current_num_threads())
            .max(4096);
        let chunks: Option<Vec<Vec<Vec<u32>>>> = surface
            .triangles
            .par_chunks(chunk)
            .enumerate()
            .map(|(c, triangles)| {
                let mut bins = vec![Vec::new(); bands];
                for (j, t) in triangles.iter().enumerate() {
                    let corners = t.map(|i| projected[i as usize]);
                    if corners.iter().all(|c| c.1 <= 0.0) {
                        continue;
                    }
                    if corners
                        .iter()
                        .any(|(px, d)| *d <= 0.0 || !(px.abs().cmplt(Vec2::splat(FAR_PX)).all()))
                    {
                        return None;
                    }
                    let Some((_, rows)) = pixel_box(&corners, width, height) else {
                        continue;
                    };
                    for bin in &mut bins[rows.0 / BAND..=rows.1 / BAND] {
                        bin.push((c * chunk + j) as u32);
                    }
                }
                Some(bins)
            })
            .collect();
        let Some(chunks) = chunks else {
            return false;
        };
        self.bins.resize_with(bands, Vec::new);
        self.bins.truncate(bands);
        self.bins.par_iter_mut().enumerate().for_each(|(band, bin)| {
            bin.clear();
            for c in &chunks {
                bin.extend_from_slice(&c[band]);
            }
        });
        first.clear();
        first.resize(width * height, NO_HIT);
        let bins = &self.bins;
        first
            .par_chunks_mut(width * BAND)
            .zip(bins.par_iter())
            .enumerate()
            .for_each(|(band, (out, triangles))| {
                let band_rows = (band * BAND, band * BAND + out.len() / width - 1);
                for &k in triangles {
                    let corners = surface.triangles[k as usize].map(|i| projected[i as usize]);
                    let Some((cols, rows)) = pixel_box(&corners, width, height) else {
                        continue;
                    };
                    let inside = Inside::new(corners.map(|c| c.0.as_dvec2()));
                    let test = TriangleTest::new(surface, k);
                    for y in rows.0.max(band_rows.0)..=rows.1.min(band_rows.1) {
                        for x in cols.0..=cols.1 {
                            let centre = Vec2::new(x as f32 + 0.5, y as f32 + 0.5);
                            if !inside.near(centre.as_dvec2()) {
                                continue;
                            }
                            let t = test.distance(lens.eye, lens.ray(centre));
                            let best = &mut out[(y - band_rows.0) * width + x];
                            if t < best.0 || (t == best.0 && t.is_finite() && k < best.1) {
                                *best = (t, k);
                            }
                        }
                    }
                }
            });
        true
    }
}

/// The pixels (columns, rows; inclusive) whose centres come within [`EDGE_MARGIN`] of the
/// projected triangle's box, inside the image; `None` when there are none.
fn pixel_box(corners: &[(Vec2, f32); 3], width: usize, height: usize) -> Option<((usize, usize), (usize, usize))> {
    let (lo, hi) = corners
        .iter()
        .fold((Vec2::splat(f32::MAX), Vec2::splat(f32::MIN)), |(lo, hi), c| {
            (lo.min(c.0), hi.max(c.0))
        });
    let margin = EDGE_MARGIN as f32;
    let first = (lo - margin - 0.5).ceil().max(Vec2::ZERO);
    let last = (hi + margin - 0.5)
        .floor()
        .min(Vec2::new(width as f32 - 1.0, height as f32 - 1.0));
    if first.x > last.x || first.y > last.y {
        return None;
    }
    Some(((first.x as usize, last.x as usize), (first.y as usize, last.y as usize)))
}

/// A projected triangle's edges, as the signed distance of a point inside each (in pixels, in
/// f64 so that far-off vertices keep the test exact to well within the margin).
struct Inside {
    corners: [DVec2; 3],
    /// +1 or −1: the winding on screen, so the inside of either winding is positive.
    sign: f64,
    /// Length of each edge (from corner i to i + 1), 0 for a triangle seen edge-on.
    lengths: [f64; 3],
}

impl Inside {
    fn new(corners: [DVec2; 3]) -> Inside {
        let [a, b, c] = corners;
        let area = (b - a).perp_dot(c - a);
        Inside {
            corners,
            sign: if area < 0.0 { -1.0 } else { 1.0 },
            lengths: [a.distance(b), b.distance(c), c.distance(a)],
        }
    }

    /// Whether `p` lies inside the triangle or within [`EDGE_MARGIN`] of it. A triangle seen
    /// edge-on (no area) proposes every pixel of its box: the ray test decides.
    fn near(&self, p: DVec2) -> bool {
        if self.lengths.contains(&0.0) {
            return true;
        }
        (0..3).all(|i| {
            let (a, b) = (self.corners[i], self.corners[(i + 1) % 3]);
            self.sign * (b - a).perp_dot(p - a) >= -EDGE_MARGIN * self.lengths[i]
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::Camera;
    use crate::surface::geometry::{MeshData, Part, Vertices};
    use crate::surface::trace::Tracer;
    use glam::{Mat4, Vec3};

    /// A unit cube and a tilted quad in front of it, 3,072 small triangles in all, so that edges,
    /// shared vertices and occlusion all occur.
    fn scene() -> Surface {
        let mut m = MeshData::new(vec![Part {
            name: "p".into(),
            base_color: Vec3::ONE,
            texture: None,
        }]);
        let n = 16;
        let grid = |origin: Vec3, u: Vec3, v: Vec3, m: &mut MeshData| {
            let mut points = Vec::new();
            for j in 0..=n {
                for i in 0..=n {
                    points.push(origin + u * (i as f32 / n as f32) + v * (j as f32 / n as f32));
                }
            }
            let mut faces = Vec::new();
            for j in 0..n {
                for i in 0..n {
                    let k = (j * (n + 1) + i) as u32;
                    let s = (n + 1) as u32;
                    faces.push([k, k + 1, k + s + 1]);
                    faces.push([k, k + s + 1, k + s]);
                }
            }
            m.append(0, Vertices::new(&points), faces);
        };
        let (x, y, z) = (Vec3::X, Vec3::Y, Vec3::Z);
        let o = Vec3::splat(-0.5);
        grid(o, x, y, &mut m);
        grid(o + z, y, x, &mut m);
        grid(o, y, z, &mut m);
        grid(o + x, z, y, &mut m);
        grid(o, z, x, &mut m);
        grid(o + y, x, z, &mut m);
        grid(
            Vec3::new(-0.3, -0.6, 0.8),
            Vec3::new(0.5, 0.3, 0.1),
            Vec3::new(-0.1, 0.6, 0.2),
            &mut m,
        );
        Surface::assemble(vec![("p".into(), Mat4::IDENTITY, m)])
    }

    #[test]
    fn the_raster_finds_the_hits_the_ray_tracer_finds() {
        let surface = scene();
        let tracer = Tracer::new(&surface);
        let camera = Camera {
            eye: Vec3::new(1.3, 0.9, 2.6),
            target: Vec3::ZERO,
            up: Vec3::Y,
            fov_y: 0.7,
            width: 96,
            height: 80,
        };
        let lens = camera.lens();
        let mut first = Vec::new();
        assert!(Raster::default().first_hits(&surface, &lens, (96, 80), &mut first));
        let (mut seen, mut same) = (0, 0);
        for y in 0..80 {
            for x in 0..96 {
                let dir = lens.ray(Vec2::new(x as f32 + 0.5, y as f32 + 0.5));
                let (t, k) = first[y * 96 + x];
                match tracer.closest(lens.eye, dir, 0.0) {
                    None => assert_eq!(k, u32::MAX, "pixel {x},{y}: the raster saw what no ray hits"),
                    Some(hit) => {
                        seen += 1;
                        assert_eq!(t, hit.t, "pixel {x},{y}");
                        same += usize::from(hit.triangle == k);
                    }
                }
            }
        }
        assert!(seen > 2000, "{seen} pixels see the model");
        // Where two triangles meet the ray at the very same distance (on a shared edge), either
        // may be reported: a handful of pixels at most.
        assert!(
            seen - same <= seen / 100,
            "{} of {seen} pixels saw another triangle",
            seen - same
        );
    }

    #[test]
    fn a_triangle_across_the_eye_plane_leaves_the_frame_to_the_ray_tracer() {
        let surface = scene();
        let camera = Camera {
            eye: Vec3::new(0.1, 0.05, 0.2),
            target: Vec3::new(0.1, 0.05, -1.0),
            up: Vec3::Y,
            fov_y: 0.7,
            width: 32,
            height: 24,
        };
        let mut first = Vec::new();
        assert!(!Raster::default().first_hits(&surface, &camera.lens(), (32, 24), &mut first));
    }
}
