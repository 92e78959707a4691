//! The impasto pass: the thesis's oil-paint shader, per pixel on the composited canvas, lit by the
//! scene's own lights (each placed in camera space with its colour) and its environment; then the
//! grade (exposure, white balance, contrast, saturation, a filmic tone map).
//!
//! - **Relief.** The paint height goes through a levels adjustment (the original's: black and
//!   white points and a gamma; a narrower range is more contrast between neighbouring strokes,
//!   thicker paint), and its gradient, times `relief`, tilts the surface's own normal.
//! - **Diffuse relief.** The canvas already holds the lit colour of each stroke (the reference
//!   shading), so the pass multiplies it by the light the tilted normal receives over the light
//!   the untilted one does: flat paint keeps its value exactly, and only the relief is lit.
//! - **Subsurface.** Part of that diffuse light (`subsurface`) is a wrapped Lambert term tinted
//!   warm: the shadowed flank of a ridge glows the colour of translucent oil, not grey.
//! - **Specular.** GGX with Schlick's Fresnel (F0 = ((n − 1)/(n + 1))² = 0.04 for IOR 1.5) and
//!   Smith's shadowing. The original's roughness 0.01 is a near-mirror; a pixel's normal stands for
//!   every normal the relief turns through across the pixel, so the lobe is widened by that turn
//!   (the height's second differences × relief) and by the light's own angular size: sharp, but
//!   never a lobe narrower than the pixel can hold.
//! - **Reflection.** The environment's (blurred) radiance in the mirror direction × Fresnel ×
//!   `reflection`.

use glam::Vec3;
use rayon::prelude::*;

use crate::camera::Camera;
use crate::light::{Emitter, Lighting};
use crate::paint::canvas::Canvas;
use crate::paint::view::SurfaceView;

/// The shader's settings (`[shader]`), every one with the thesis's default where it gives one.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Shader {
    /// Slope of the paint surface per unit of levelled height difference between neighbouring
    /// pixels.
    pub relief: f32,
    /// Paint heights (paint units) that become 0 and 1 of the levelled height.
    pub levels: [f32; 2],
    /// Gamma of the levels: above 1 deepens the valleys between strokes.
    pub levels_gamma: f32,
    /// How much of the relief's diffuse modelling shows, 0..1.
    pub diffuse: f32,
    /// Specular strength (0.5 in the original).
    pub specular: f32,
    /// GGX roughness (0.01 in the original).
    pub roughness: f32,
    /// Index of refraction of the oil (1.5).
    pub ior: f32,
    /// Environment reflection strength (0.3 in the original).
    pub reflection: f32,
    /// Share of the diffuse light that is scattered under the surface, 0..1.
    pub subsurface: f32,
    /// How far round the terminator the scattered light wraps (0 = Lambert).
    pub subsurface_wrap: f32,
    /// The scattered light's tint, linear RGB.
    pub subsurface_tint: Vec3,
    /// Exposure in stops.
    pub exposure: f32,
    /// Contrast about mid-grey (0.18), a power of the ratio to it: 1 leaves it.
    pub contrast: f32,
    /// Saturation: 0 grey, 1 as painted.
    pub saturation: f32,
    /// The linear colour that becomes neutral (its luminance kept).
    pub white_balance: Vec3,
    /// The filmic curve's toe: values below it darken quadratically (0 = none).
    pub toe: f32,
    /// Where its shoulder starts: above, values roll off toward 1 instead of clipping.
    pub shoulder: f32,
}

impl Default for Shader {
    fn default() -> Self {
        Shader {
            relief: 6.4,
            levels: [0.0, 4.0],
            levels_gamma: 1.0,
            diffuse: 0.55,
            specular: 0.5,
            roughness: 0.01,
            ior: 1.5,
            reflection: 0.3,
            subsurface: 0.3,
            subsurface_wrap: 0.5,
            subsurface_tint: Vec3::new(1.0, 0.55, 0.35),
            exposure: 0.0,
            contrast: 1.0,
            saturation: 1.0,
            white_balance: Vec3::ONE,
            toe: 0.01,
            shoulder: 0.8,
        }
    }
}

/// Schlick's Fresnel for a dielectric of `ior` at `cos` from the normal.
pub fn fresnel(ior: f32, cos: f32) -> f32 {
    let f0 = ((ior - 1.0) / (ior + 1.0)).powi(2);
    f0 + (1.0 - f0) * (1.0 - cos.clamp(0.0, 1.0)).powi(5)
}

/// A light as the pass sees it: camera-space unit direction toward it from the rig's centre,
/// its colour there, and its angular radius.
#[derive(Debug, Clone, Copy)]
struct PaintLight {
    direction: Vec3,
    color: Vec3,
    spread: f32,
}

/// What the pass reads beside the canvas: the frame's view of the surface and its camera (in the
/// model's frame, as the view was traced), and the frame's lights.
pub struct Scene<'a> {
    /// The surface under the paint (its normals; part 0 is the bare backdrop).
    pub view: &'a SurfaceView,
    /// The camera the view was traced with.
    pub camera: &'a Camera,
    /// The frame's lights and environment, in the same frame as the camera.
    pub lighting: &'a Lighting,
}

/// Per-pixel inputs the pass derives once per frame.
struct Setup {
    lights: Vec<PaintLight>,
    basis: (Vec3, Vec3, Vec3),
    focal: f32,
    /// The environment's irradiance and radiance over camera-space directions.
    sky: SkyTable,
}

/// Cells a side of the octahedral table of the environment: 32 × 32 cells under bilinear lookup
/// hold its 9 coefficients' light within 0.5% (a test), and a lookup replaces two evaluations of
/// them per pixel.
const SKY_CELLS: usize = 32;

/// The environment's irradiance and radiance tabulated over unit camera-space directions
/// (octahedral map, Engelhardt and Dachsbacher 2008), built once per frame.
struct SkyTable {
    irradiance: Vec<Vec3>,
    radiance: Vec<Vec3>,
}

impl SkyTable {
    fn new(lighting: &Lighting, basis: (Vec3, Vec3, Vec3)) -> SkyTable {
        let (r, u, b) = basis;
        let n = SKY_CELLS;
        let dirs: Vec<Vec3> = (0..n * n)
            .map(|k| {
                let (x, y) = ((k % n) as f32 / (n - 1) as f32, (k / n) as f32 / (n - 1) as f32);
                let d = from_octahedral(2.0 * x - 1.0, 2.0 * y - 1.0);
                r * d.x + u * d.y + b * d.z
            })
            .collect();
        SkyTable {
            irradiance: dirs.iter().map(|&d| lighting.environment(d)).collect(),
            radiance: dirs.iter().map(|&d| lighting.environment_radiance(d)).collect(),
        }
    }

    /// Bilinear lookup of `table` toward unit camera-space `d`.
    fn at(&self, table: &[Vec3], d: Vec3) -> Vec3 {
        let n = SKY_CELLS;
        let (ox, oy) = to_octahedral(d);
        let (fx, fy) = ((ox * 0.5 + 0.5) * (n - 1) as f32, (oy * 0.5 + 0.5) * (n - 1) as f32);
        let (x0, y0) = ((fx as usize).min(n - 2), (fy as usize).min(n - 2));
        let (tx, ty) = (fx - x0 as f32, fy - y0 as f32);
        let c = |x: usize, y: usize| table[y * n + x];
        let top = c(x0, y0).lerp(c(x0 + 1, y0), tx);
        let bottom = c(x0, y0 + 1).lerp(c(x0 + 1, y0 + 1), tx);
        top.lerp(bottom, ty)
    }
}

/// A unit direction onto the octahedral square [-1, 1]².
fn to_octahedral(d: Vec3) -> (f32, f32) {
    let p = d / (d.x.abs() + d.y.abs() + d.z.abs()).max(1e-12);
    if p.z >= 0.0 {
        (p.x, p.y)
    } else {
        ((1.0 - p.y.abs()) * p.x.signum(), (1.0 - p.x.abs()) * p.y.signum())
    }
}

/// A point of the octahedral square back to its unit direction.
fn from_octahedral(x: f32, y: f32) -> Vec3 {
    let z = 1.0 - x.abs() - y.abs();
    let (x, y) = if z >= 0.0 {
        (x, y)
    } else {
        ((1.0 - y.abs()) * x.signum(), (1.0 - x.abs()) * y.signum())
    };
    Vec3::new(x, y, z).normalize()
}

impl Setup {
    fn new(scene: &Scene) -> Setup {
        let basis = scene.camera.basis();
        let (r, u, b) = basis;
        let centre = scene.lighting.centre;
        let lights = scene
            .lighting
            .lights
            .iter()
            .map(|l| {
                let (dir, w) = l.toward(centre);
                let spread = match l.emitter {
                    Emitter::Distant { radius, .. } => radius,
                    Emitter::Point { .. } => 0.0,
                    Emitter::Area { u, reference, .. } => u.length() / reference.sqrt(),
                };
                PaintLight {
                    direction: Vec3::new(dir.dot(r), dir.dot(u), dir.dot(b)),
                    color: l.color * w,
                    spread,
                }
            })
            .collect();
        Setup {
            lights,
            basis,
            focal: scene.camera.focal(),
            sky: SkyTable::new(scene.lighting, basis),
        }
    }
}

/// The canvas's heights through the levels, into `levelled` (kept from frame to frame).
fn level(canvas: &Canvas, shader: &Shader, levelled: &mut Vec<f32>) {
    let [black, white] = shader.levels;
    let scale = 1.0 / (white - black).max(1e-6);
    let gamma = shader.levels_gamma;
    levelled.resize(canvas.height_map.len(), 0.0);
    levelled.par_iter_mut().zip(&canvas.height_map).for_each(|(l, &h)| {
        let t = ((h - black) * scale).clamp(0.0, 1.0);
        *l = if gamma == 1.0 { t } else { t.powf(gamma) };
    });
}

/// The untilted normal at pixel `i`, camera space, facing the viewer: the surface's, or the
/// canvas plane's off the figure. At a silhouette the surface is seen edge-on and the relief's
/// tilt leaves the normal's z alone, so z is kept at least 0.05 (the normal at most 87° from the
/// view; the default portrait at 200 × 250 has silhouette pixels at z = 0, whose paint normal
/// would not face the viewer); where the interpolated normal vanishes the canvas plane's stands in.
fn surface_normal(scene: &Scene, setup: &Setup, i: usize) -> Vec3 {
    if scene.view.part[i] == 0 {
        return Vec3::Z;
    }
    let n = scene.view.normal[i];
    let (r, u, b) = setup.basis;
    let c = Vec3::new(n.dot(r), n.dot(u), n.dot(b));
    let c = if c.z < 0.0 { -c } else { c }.normalize_or(Vec3::Z);
    Vec3::new(c.x, c.y, c.z.max(0.05)).normalize()
}

/// The tilted normal at pixel `i` (camera space, unit) and how far the normal turns across the
/// pixel (radians, from the levelled height's second differences).
fn relief_normal(levelled: &[f32], w: usize, relief: f32, n0: Vec3, i: usize) -> (Vec3, f32) {
    let h = levelled.len() / w;
    let (x, y) = (i % w, i / w);
    let at = |xx: usize, yy: usize| levelled[yy * w + xx];
    let c = at(x, y);
    let (l, r) = (at(x.saturating_sub(1), y), at((x + 1).min(w - 1), y));
    let (up, down) = (at(x, y.saturating_sub(1)), at(x, (y + 1).min(h - 1)));
    let (gx, gy) = (0.5 * (r - l), 0.5 * (down - up));
    let turn = relief * ((l + r - 2.0 * c).abs() + (up + down - 2.0 * c).abs());
    // Pixel y runs down, camera y up.
    let n = (n0 + Vec3::new(-relief * gx, relief * gy, 0.0)).normalize();
    (n, turn)
}

/// The paint surface's normals (camera space, unit), for the `normal` AOV.
pub fn normals(canvas: &Canvas, scene: &Scene, shader: &Shader) -> Vec<Vec3> {
    let setup = Setup::new(scene);
    let mut levelled = Vec::new();
    level(canvas, shader, &mut levelled);
    let w = canvas.width as usize;
    (0..canvas.color.len())
        .into_par_iter()
        .map(|i| relief_normal(&levelled, w, shader.relief, surface_normal(scene, &setup, i), i).0)
        .collect()
}

/// Lights the canvas into `image` (linear RGB per pixel, before the grade); `image` and
/// `levelled` (the heights through the levels) keep their allocations when the size does not
/// change.
pub fn shade(canvas: &Canvas, scene: &Scene, shader: &Shader, levelled: &mut Vec<f32>, image: &mut Vec<Vec3>) {
    let (w, h) = (canvas.width as usize, canvas.height as usize);
    image.resize(w * h, Vec3::ZERO);
    level(canvas, shader, levelled);
    let levelled = &levelled[..];
    let setup = Setup::new(scene);
    let s = shader.subsurface;
    let wrap = shader.subsurface_wrap;
    let tint = shader.subsurface_tint;
    // The diffuse light a normal receives: lights (part wrapped and tinted) and the environment.
    let received = |n: Vec3| -> Vec3 {
        let direct: Vec3 = setup
            .lights
            .iter()
            .map(|l| {
                let cos = n.dot(l.direction);
                let wrapped = ((cos + wrap) / (1.0 + wrap)).max(0.0);
                l.color * (Vec3::splat((1.0 - s) * cos.max(0.0)) + tint * (s * wrapped))
            })
            .sum();
        direct + setup.sky.at(&setup.sky.irradiance, n)
    };
    let alpha0 = shader.roughness * shader.roughness;
    // Off the figure the untilted normal is the canvas's: its light is the same at every pixel.
    let backdrop = received(Vec3::Z);
    image.par_chunks_mut(w).enumerate().for_each(|(y, row)| {
        for (x, out) in row.iter_mut().enumerate() {
            let i = y * w + x;
            let n0 = surface_normal(scene, &setup, i);
            let (n, turn) = relief_normal(levelled, w, shader.relief, n0, i);
            let v = -Vec3::new(
                (x as f32 + 0.5 - 0.5 * w as f32) / setup.focal,
                (0.5 * h as f32 - y as f32 - 0.5) / setup.focal,
                -1.0,
            )
            .normalize();
            let flat = if scene.view.part[i] == 0 {
                backdrop
            } else {
                received(n0)
            };
            let tilted = received(n);
            let ratio = tilted / flat.max(Vec3::splat(1e-3));
            let diffuse = canvas.color[i] * (Vec3::splat(1.0 - shader.diffuse) + ratio * shader.diffuse);
            let nv = n.dot(v).max(1e-4);
            let mut specular = Vec3::ZERO;
            if shader.specular > 0.0 {
                for l in &setup.lights {
                    let nl = n.dot(l.direction);
                    if nl <= 0.0 {
                        continue;
                    }
                    let half = (l.direction + v).normalize();
                    let a2 = alpha0 + l.spread * l.spread + turn * turn;
                    let nh = n.dot(half).max(0.0);
                    let d = a2 / (std::f32::consts::PI * (nh * nh * (a2 - 1.0) + 1.0).powi(2));
                    let k = 0.5 * a2.sqrt();
                    let g = nl / (nl * (1.0 - k) + k) * nv / (nv * (1.0 - k) + k);
                    let f = fresnel(shader.ior, v.dot(half));
                    specular += l.color * (shader.specular * d * g * f / (4.0 * nv));
                }
            }
            let mirror = (2.0 * n.dot(v) * n - v).normalize();
            let reflection = setup.sky.at(&setup.sky.radiance, mirror) * (shader.reflection * fresnel(shader.ior, nv));
            *out = diffuse + specular + reflection;
        }
    });
}

/// The grade, in place: exposure, white balance, contrast about mid-grey, saturation, then the
/// filmic curve (a quadratic toe, linear, an exponential shoulder toward 1, continuous in slope).
/// The result is display-linear, 0..1.
pub fn grade(image: &mut [Vec3], shader: &Shader) {
    let lum = |c: Vec3| c.dot(Vec3::new(0.2126, 0.7152, 0.0722));
    let gain = 2f32.powf(shader.exposure);
    let balance = lum(shader.white_balance).max(1e-6) / shader.white_balance.max(Vec3::splat(1e-6));
    let identity = shader.contrast == 1.0;
    image.par_iter_mut().for_each(|c| {
        let mut v = (*c * gain * balance).max(Vec3::ZERO);
        if !identity {
            v = (v / 0.18).powf(shader.contrast) * 0.18;
        }
        let l = lum(v);
        v = (Vec3::splat(l) + (v - l) * shader.saturation).max(Vec3::ZERO);
        *c = v.to_array().map(|x| filmic(x, shader.toe, shader.shoulder)).into();
    });
}

/// The filmic curve: x²/(2·toe) below the toe, then x − toe/2, then from `shoulder` an
/// exponential approach to 1 with the same slope where it starts.
pub fn filmic(x: f32, toe: f32, shoulder: f32) -> f32 {
    let x = x.max(0.0);
    if x < toe {
        return x * x / (2.0 * toe);
    }
    let knee = shoulder.max(toe);
    if x < knee {
        return x - 0.5 * toe;
    }
    let base = knee - 0.5 * toe;
    let room = (1.0 - base).max(1e-6);
    base + room * (1.0 - (-(x - knee) / room).exp())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::light::{Environment, Rig, RigLight, Shape};

    fn canvas(w: u32, h: u32) -> Canvas {
        Canvas::blank(w, h, Vec3::splat(0.5))
    }

    /// A backdrop-only view (the untilted normal faces the viewer) and a camera down −z.
    fn scene_parts(w: u32, h: u32) -> (SurfaceView, Camera) {
        let n = (w * h) as usize;
        let mut view = SurfaceView::default();
        (view.width, view.height) = (w, h);
        view.depth = vec![f32::INFINITY; n];
        view.normal = vec![Vec3::ZERO; n];
        view.part = vec![0; n];
        view.albedo = vec![Vec3::ZERO; n];
        view.triangle = vec![u32::MAX; n];
        view.bary = vec![glam::Vec2::ZERO; n];
        let camera = Camera {
            eye: Vec3::new(0.0, 0.0, 10.0),
            target: Vec3::ZERO,
            up: Vec3::Y,
            fov_y: 0.01,
            width: w,
            height: h,
        };
        (view, camera)
    }

    /// One white directional light above left, toward the viewer, and a grey sky.
    fn lighting(camera: &Camera) -> Lighting {
        let rig = Rig {
            mirror: false,
            exposure: 1.0,
            lights: vec![RigLight {
                shape: Shape::Directional {
                    direction: Vec3::new(-0.45, 0.6, 0.66),
                    radius: 0.0,
                },
                color: Vec3::ONE,
            }],
            environment: Environment::uniform(Vec3::splat(0.2)),
        };
        Lighting::new(&rig, camera, (Vec3::splat(-1.0), Vec3::splat(1.0)))
    }

    fn shaded(canvas: &Canvas, shader: &Shader) -> Vec<Vec3> {
        let (view, camera) = scene_parts(canvas.width, canvas.height);
        let lighting = lighting(&camera);
        let scene = Scene {
            view: &view,
            camera: &camera,
            lighting: &lighting,
        };
        let mut image = Vec::new();
        shade(canvas, &scene, shader, &mut Vec::new(), &mut image);
        image
    }

    #[test]
    fn flat_paint_keeps_its_values_apart_from_the_specular_and_ridges_are_modelled() {
        let (w, h) = (16u32, 8u32);
        let mut c = canvas(w, h);
        let matte = Shader {
            specular: 0.0,
            reflection: 0.0,
            ..Default::default()
        };
        assert!(
            shaded(&c, &matte)
                .iter()
                .all(|p| (*p - Vec3::splat(0.5)).abs().max_element() < 1e-5)
        );
        // A constant height is flat too, whatever the levels.
        c.height_map.iter_mut().for_each(|x| *x = 1.7);
        assert!(
            shaded(&c, &matte)
                .iter()
                .all(|p| (*p - Vec3::splat(0.5)).abs().max_element() < 1e-5)
        );
        // A ramp rising to the right turns its normal toward the light on the left: lighter;
        // falling to the right, darker, and warmer than it is darker (the subsurface tint).
        for (i, hgt) in c.height_map.iter_mut().enumerate() {
            *hgt = (i % w as usize) as f32 * 0.1;
        }
        let centre = (3 * w + 8) as usize;
        assert!(shaded(&c, &matte)[centre].x > 0.51);
        for hgt in c.height_map.iter_mut() {
            *hgt = 4.0 - *hgt;
        }
        let fall = shaded(&c, &matte)[centre];
        assert!(fall.y < 0.49 && fall.x > fall.y && fall.y > fall.z, "{fall}");
        // The default shader adds only its specular and its reflection to flat paint: at least
        // the sky's radiance (0.2 / π) × 0.3 × F0 everywhere.
        c.height_map.iter_mut().for_each(|x| *x = 0.0);
        let least = 0.2 / std::f32::consts::PI * 0.3 * fresnel(1.5, 1.0);
        for p in shaded(&c, &Shader::default()) {
            let extra = p - Vec3::splat(0.5);
            assert!(extra.min_element() >= 0.99 * least && extra.max_element() < 0.5, "{p}");
        }
    }

    #[test]
    fn the_sky_table_holds_the_environment_and_the_octahedral_map_round_trips() {
        for k in 0..500 {
            let (a, b) = ((k as f32 * 0.37).sin(), (k as f32 * 0.61).cos());
            let d = Vec3::new(a, b, (k as f32 * 0.13).sin()).normalize();
            let (x, y) = to_octahedral(d);
            assert!((from_octahedral(x, y) - d).length() < 1e-4, "{d}");
        }
        let camera = scene_parts(4, 4).1;
        let rig = Rig {
            environment: Environment::gradient(Vec3::ONE, Vec3::splat(0.4), Vec3::splat(0.1)),
            ..Default::default()
        };
        let lighting = Lighting::new(&rig, &camera, (Vec3::splat(-1.0), Vec3::splat(1.0)));
        let table = SkyTable::new(&lighting, camera.basis());
        for k in 0..200 {
            let d = Vec3::new((k as f32 * 0.7).sin(), (k as f32 * 0.3).cos(), (k as f32 * 1.1).sin()).normalize();
            let (want, got) = (lighting.environment(d), table.at(&table.irradiance, d));
            assert!(
                (want - got).abs().max_element() < 0.005 * want.max_element().max(1.0),
                "{d}: {want} {got}"
            );
        }
    }

    #[test]
    fn fresnel_is_f0_at_normal_incidence_and_one_at_grazing() {
        assert!((fresnel(1.5, 1.0) - 0.04).abs() < 1e-6);
        assert!((fresnel(1.5, 0.0) - 1.0).abs() < 1e-6);
    }

    #[test]
    fn thicker_paint_catches_more_highlights() {
        // Bumps of strokes: a height field of crossing ridges.
        let (w, h) = (64u32, 64u32);
        let mut c = canvas(w, h);
        for (i, hgt) in c.height_map.iter_mut().enumerate() {
            let (x, y) = ((i % 64) as f32, (i / 64) as f32);
            *hgt = 1.0 + 0.6 * (x * 0.7).sin() * (y * 0.45).cos();
        }
        let count = |levels: [f32; 2]| {
            let lit = Shader {
                levels,
                ..Default::default()
            };
            let matte = Shader { specular: 0.0, ..lit };
            let (a, b) = (shaded(&c, &lit), shaded(&c, &matte));
            a.iter()
                .zip(&b)
                .filter(|(a, b)| (**a - **b).max_element() > 0.02)
                .count()
        };
        let (thin, thick) = (count([0.0, 4.0]), count([0.4, 1.6]));
        assert!(
            thick >= thin + 10 && thick > 2 * thin,
            "{thin} highlight pixels on thin paint, {thick} on thick"
        );
    }

    #[test]
    fn the_grade_is_neutral_by_default_below_the_shoulder_and_rolls_off_above() {
        let shader = Shader {
            toe: 0.0,
            ..Default::default()
        };
        let mut img = vec![Vec3::new(0.1, 0.4, 0.7), Vec3::splat(3.0)];
        grade(&mut img, &shader);
        assert!((img[0] - Vec3::new(0.1, 0.4, 0.7)).abs().max_element() < 1e-6);
        assert!(img[1].x > 0.95 && img[1].x < 1.0);
        // The curve is continuous and never falls.
        let mut last = 0.0;
        for k in 0..400 {
            let y = filmic(k as f32 * 0.01, 0.05, 0.8);
            assert!(y >= last && y < 1.0);
            last = y;
        }
        // One stop of exposure doubles a dark value; saturation 0 is grey; a warm white balance
        // cools the picture.
        let stop = Shader {
            exposure: 1.0,
            ..shader
        };
        let grey = Shader {
            saturation: 0.0,
            ..shader
        };
        let warm = Shader {
            white_balance: Vec3::new(1.2, 1.0, 0.8),
            ..shader
        };
        let mut a = vec![Vec3::splat(0.2)];
        grade(&mut a, &stop);
        assert!((a[0].x - 0.4).abs() < 1e-5);
        let mut b = vec![Vec3::new(0.6, 0.2, 0.1)];
        grade(&mut b, &grey);
        assert!((b[0].x - b[0].z).abs() < 1e-6);
        let mut c = vec![Vec3::splat(0.4)];
        grade(&mut c, &warm);
        assert!(c[0].z > c[0].x);
    }
}
