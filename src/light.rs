//! Portrait lighting and the reference shading: Meier's "reference picture" computed per particle in
//! 3D, with soft shadows from area lights and occlusion of the environment, both traced against the
//! BVH.
//!
//! A scene's lights live in the rig frame (`scene::lights`'s header: origin the camera's target, x
//! the broad side of the face, y up, z toward the camera, one unit the model's radius); each frame
//! places them in the world round its camera. Every intensity is an irradiance at the rig's origin,
//! so one number means the same for a sun, a bulb and a softbox, and `exposure` scales them all.
//!
//! Soft shadows come from 4 shadow rays per area light and particle, on a 2 × 2 stratified pattern
//! over the light (jittered within each stratum): 4 independent samples left a visibly speckled
//! penumbra where 2 × 2 strata leave a graded one. The jitter is a stream of the particle and the
//! light alone, so a particle's samples are the same in every frame, whichever other lights reach
//! it. Point, spot and hard directional lights take one ray: their four would be the same ray.
//!
//! The environment is kept as 9 spherical-harmonic coefficients of its radiance (Ramamoorthi and
//! Hanrahan, "An Efficient Representation for Irradiance Environment Maps", 2001): the irradiance
//! of any normal is then 9 multiply-adds, exact for a uniform sky and within 3% for any other,
//! and the same coefficients give the impasto pass its blurred reflection.

use glam::{Mat3, Vec3};

use crate::camera::Camera;
use crate::field::flow::any_tangent;
use crate::particles::seed::Particle;
use crate::rng::{Purpose, Stream, hash};
use crate::surface::trace::Tracer;

/// A scene's lighting in the rig frame, before a camera places it in the world. The default is
/// darkness.
#[derive(Debug, Clone)]
pub struct Rig {
    /// Flip x (the broad side) to the camera's other side. `prepare` sets it from the scene's
    /// camera and the model's front, once for a whole sequence, and the scene's `mirror` flips it
    /// again.
    pub mirror: bool,
    /// Scales every light, the environment included.
    pub exposure: f32,
    /// The lights, the preset's and the scene's.
    pub lights: Vec<RigLight>,
    /// The environment's radiance.
    pub environment: Environment,
}

impl Default for Rig {
    fn default() -> Self {
        Rig {
            mirror: false,
            exposure: 1.0,
            lights: Vec::new(),
            environment: Environment::uniform(Vec3::ZERO),
        }
    }
}

/// One light in the rig frame.
#[derive(Debug, Clone, Copy)]
pub struct RigLight {
    /// Its shape and place.
    pub shape: Shape,
    /// Linear RGB irradiance at the rig's origin (colour × intensity).
    pub color: Vec3,
}

/// Where a light is and what shape it has, rig frame (positions and sizes in model radii).
#[derive(Debug, Clone, Copy)]
pub enum Shape {
    /// Parallel light toward `direction` (from the subject to the light), an angular radius in
    /// radians (0 = hard shadows).
    Directional {
        /// From the subject toward the light, not necessarily unit.
        direction: Vec3,
        /// Angular radius, radians.
        radius: f32,
    },
    /// A point.
    Point {
        /// Where it is.
        position: Vec3,
    },
    /// A point lighting a cone round its aim: full within `inner`, nothing beyond `outer`.
    Spot {
        /// Where it is.
        position: Vec3,
        /// What it aims at.
        target: Vec3,
        /// Half-angle of the cone, radians.
        outer: f32,
        /// Half-angle within which it is at full strength, radians.
        inner: f32,
    },
    /// A one-sided rectangle facing its target, `width` along the rig's horizontal.
    Rect {
        /// Its centre.
        position: Vec3,
        /// What it faces.
        target: Vec3,
        /// Side along the horizontal, model radii.
        width: f32,
        /// The other side, model radii.
        height: f32,
    },
    /// A one-sided disc facing its target.
    Disk {
        /// Its centre.
        position: Vec3,
        /// What it faces.
        target: Vec3,
        /// Radius, model radii.
        radius: f32,
    },
}

/// An environment's radiance as 9 spherical-harmonic coefficients per channel (bands 0–2), in
/// the rig frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Environment {
    sh: [Vec3; 9],
}

/// Cells of the grid a non-uniform environment is projected from: 64 × 32 keeps a 2 K image's
/// projection under 10 ms and its irradiance within 1% of a 512 × 256 grid's.
const GRID: (usize, usize) = (64, 32);

impl Environment {
    /// The same irradiance `color` on every open surface (radiance `color / π` from every direction).
    pub fn uniform(color: Vec3) -> Environment {
        let mut sh = [Vec3::ZERO; 9];
        // L00 of a constant radiance L is L·√(4π); irradiance is π·L00·Y00 = π·L.
        sh[0] = color / std::f32::consts::PI * (4.0 * std::f32::consts::PI).sqrt();
        Environment { sh }
    }

    /// A sky: `zenith` straight up fading (as the square root of the height) to `horizon`, the
    /// `ground` below within 15° of the horizon. Colours are the irradiances each would give as a
    /// uniform environment.
    pub fn gradient(zenith: Vec3, horizon: Vec3, ground: Vec3) -> Environment {
        Environment::project(|d| {
            if d.y >= 0.0 {
                horizon.lerp(zenith, d.y.sqrt())
            } else {
                horizon.lerp(ground, (-d.y * 4.0).min(1.0))
            }
        })
    }

    /// An equirectangular image (`width` × `height` linear RGB, top row up), its centre column
    /// straight ahead of the camera (rig −z), turned `rotate` radians toward camera-right; a
    /// white image lights as a uniform white environment does.
    pub fn image(pixels: &[Vec3], width: usize, height: usize, rotate: f32) -> Environment {
        let (gw, gh) = GRID;
        let mut sums = vec![(Vec3::ZERO, 0u32); gw * gh];
        for (i, &c) in pixels.iter().enumerate() {
            let (x, y) = (i % width, i / width);
            let cell = (y * gh / height) * gw + x * gw / width;
            sums[cell].0 += c;
            sums[cell].1 += 1;
        }
        // A cell no pixel falls in (an image smaller than the grid) takes its nearest pixel.
        let cells: Vec<Vec3> = sums
            .iter()
            .enumerate()
            .map(|(k, &(sum, n))| {
                if n > 0 {
                    return sum / n as f32;
                }
                let (cx, cy) = (k % gw, k / gw);
                let (x, y) = ((cx * 2 + 1) * width / (2 * gw), (cy * 2 + 1) * height / (2 * gh));
                pixels[y.min(height - 1) * width + x.min(width - 1)]
            })
            .collect();
        Environment::project_cells(|cx, cy| cells[cy * gw + cx], rotate)
    }

    /// Projects the irradiance-scaled radiance `colour(direction)` on the grid's directions.
    fn project(colour: impl Fn(Vec3) -> Vec3) -> Environment {
        Environment::project_cells(|cx, cy| colour(grid_direction(cx, cy, 0.0)), 0.0)
    }

    fn project_cells(cell: impl Fn(usize, usize) -> Vec3, rotate: f32) -> Environment {
        let (gw, gh) = GRID;
        let mut sh = [Vec3::ZERO; 9];
        let mut total = 0.0;
        for cy in 0..gh {
            let theta = (cy as f32 + 0.5) / gh as f32 * std::f32::consts::PI;
            let weight = theta.sin();
            for cx in 0..gw {
                let d = grid_direction(cx, cy, rotate);
                let radiance = cell(cx, cy) / std::f32::consts::PI;
                for (c, y) in sh.iter_mut().zip(basis(d)) {
                    *c += radiance * (y * weight);
                }
                total += weight;
            }
        }
        // The weights, normalised to the sphere's 4π.
        let scale = 4.0 * std::f32::consts::PI / total;
        Environment {
            sh: sh.map(|c| c * scale),
        }
    }

    /// The irradiance on an open surface of unit normal `n` (rig frame).
    pub fn irradiance(&self, n: Vec3) -> Vec3 {
        // π, 2π/3, π/4 per band (the clamped cosine's coefficients).
        use std::f32::consts::{FRAC_PI_4, PI};
        const A: [f32; 9] = [
            PI,
            2.0 * PI / 3.0,
            2.0 * PI / 3.0,
            2.0 * PI / 3.0,
            FRAC_PI_4,
            FRAC_PI_4,
            FRAC_PI_4,
            FRAC_PI_4,
            FRAC_PI_4,
        ];
        let y = basis(n);
        (0..9).map(|i| self.sh[i] * (A[i] * y[i])).sum::<Vec3>().max(Vec3::ZERO)
    }

    /// The radiance seen toward unit `d` (rig frame), blurred to the 9 coefficients' detail.
    pub fn radiance(&self, d: Vec3) -> Vec3 {
        let y = basis(d);
        (0..9).map(|i| self.sh[i] * y[i]).sum::<Vec3>().max(Vec3::ZERO)
    }

    /// Every coefficient scaled by `k`.
    fn scaled(&self, k: f32) -> Environment {
        Environment {
            sh: self.sh.map(|c| c * k),
        }
    }
}

/// The unit direction of grid cell (`cx`, `cy`): rows from straight up, the middle column
/// straight ahead (rig −z), turned `rotate` toward +x.
fn grid_direction(cx: usize, cy: usize, rotate: f32) -> Vec3 {
    let (gw, gh) = GRID;
    let theta = (cy as f32 + 0.5) / gh as f32 * std::f32::consts::PI;
    let phi = ((cx as f32 + 0.5) / gw as f32 - 0.5) * std::f32::consts::TAU + rotate;
    Vec3::new(theta.sin() * phi.sin(), theta.cos(), -theta.sin() * phi.cos())
}

/// The real spherical harmonics of bands 0–2 at unit `d`.
fn basis(d: Vec3) -> [f32; 9] {
    let (x, y, z) = (d.x, d.y, d.z);
    [
        0.282_095,
        0.488_603 * y,
        0.488_603 * z,
        0.488_603 * x,
        1.092_548 * x * y,
        1.092_548 * y * z,
        0.315_392 * (3.0 * z * z - 1.0),
        1.092_548 * x * z,
        0.546_274 * (x * x - y * y),
    ]
}

/// A light placed in the world.
#[derive(Debug, Clone, Copy)]
pub struct Light {
    /// Its shape, in the world.
    pub emitter: Emitter,
    /// Linear RGB irradiance at the rig's origin, exposure applied.
    pub color: Vec3,
    /// Shadow rays per particle: 4 for a light with an extent and at least a fifth of the
    /// strongest light's irradiance; 1 otherwise (a weak fill's penumbra moves a value by under
    /// a fifth of what the key's does, and its 3 extra rays per particle cost the broad preset
    /// a quarter of its reference shading).
    pub rays: usize,
}

/// A light's shape in world space.
#[derive(Debug, Clone, Copy)]
pub enum Emitter {
    /// Parallel light: unit `direction` toward it, angular `radius` (radians).
    Distant {
        /// Unit world direction toward the light.
        direction: Vec3,
        /// Angular radius, radians.
        radius: f32,
    },
    /// A point, possibly confined to a cone.
    Point {
        /// World position.
        position: Vec3,
        /// Squared distance to the rig's origin: the irradiance there is the light's colour.
        reference: f32,
        /// The cone of a spot: unit axis (light → target), its outer and inner half-angles (radians).
        cone: Option<(Vec3, f32, f32)>,
    },
    /// A one-sided rectangle or disc.
    Area {
        /// World centre.
        centre: Vec3,
        /// Unit normal, toward what it faces.
        normal: Vec3,
        /// Half-extents (rect) or radius vectors (disc), world units.
        u: Vec3,
        /// See `u`.
        v: Vec3,
        /// A disc, not a rectangle.
        round: bool,
        /// Squared distance from the centre to the rig's origin.
        reference: f32,
    },
}

impl Light {
    /// Whether the light has an extent to sample for soft shadows.
    fn extended(&self) -> bool {
        match self.emitter {
            Emitter::Distant { radius, .. } => radius > 0.0,
            Emitter::Area { .. } => true,
            Emitter::Point { .. } => false,
        }
    }

    /// Sample `j` of `n` seen from `p`: the unit direction toward it, the distance a shadow ray
    /// runs, and its irradiance weight (1 for a distant light; the inverse-square falloff against
    /// the rig's origin, the cone and the emitter's own cosine for the others).
    fn sample(&self, p: Vec3, j: usize, n: usize, s: &mut Stream) -> (Vec3, f32, f32) {
        let (a, b) = stratum(j, n, s);
        match self.emitter {
            Emitter::Distant { direction, radius } => (cone_sample(direction, radius, a, b), f32::INFINITY, 1.0),
            Emitter::Point {
                position,
                reference,
                cone,
            } => {
                let (dir, d2) = unit_and_square(position - p);
                let spot = cone.map_or(1.0, |(axis, outer, inner)| cone_factor(-dir.dot(axis), outer, inner));
                (dir, d2.sqrt(), reference / d2 * spot)
            }
            Emitter::Area {
                centre,
                normal,
                u,
                v,
                round,
                reference,
            } => {
                let (x, y) = if round {
                    concentric(a, b)
                } else {
                    (2.0 * a - 1.0, 2.0 * b - 1.0)
                };
                let (dir, d2) = unit_and_square(centre + u * x + v * y - p);
                (dir, d2.sqrt(), reference / d2 * (-dir.dot(normal)).max(0.0))
            }
        }
    }

    /// The light as one point seen from `p`: unit direction toward its centre and its
    /// irradiance weight there, without shadows (the smooth pictures and the impasto pass).
    pub fn toward(&self, p: Vec3) -> (Vec3, f32) {
        match self.emitter {
            Emitter::Distant { direction, .. } => (direction, 1.0),
            // One sample of one is the centre of a rect's or disc's square.
            _ => {
                let (dir, _, w) = self.sample(p, 0, 1, &mut Stream::new(0));
                (dir, w)
            }
        }
    }
}

/// `to` as a unit direction and its squared length (kept off zero).
fn unit_and_square(to: Vec3) -> (Vec3, f32) {
    let d2 = to.length_squared().max(1e-12);
    (to / d2.sqrt(), d2)
}

/// Sample `j` of `n` in the unit square: its 2 × 2 stratum (when `n` is 4) jittered by `s`.
fn stratum(j: usize, n: usize, s: &mut Stream) -> (f32, f32) {
    if n == 1 {
        return (0.5, 0.5);
    }
    let (a, b) = (s.f32(), s.f32());
    (((j % 2) as f32 + a) * 0.5, ((j / 2) as f32 + b) * 0.5)
}

/// The unit square onto the unit disc, strata kept compact (Shirley and Chiu's concentric map).
fn concentric(a: f32, b: f32) -> (f32, f32) {
    let (x, y) = (2.0 * a - 1.0, 2.0 * b - 1.0);
    if x == 0.0 && y == 0.0 {
        return (0.0, 0.0);
    }
    let quarter = std::f32::consts::FRAC_PI_4;
    let (r, phi) = if x.abs() > y.abs() {
        (x, quarter * (y / x))
    } else {
        (y, 2.0 * quarter - quarter * (x / y))
    };
    (r * phi.cos(), r * phi.sin())
}

/// A spot's strength at `cos` (the cosine of the angle off its axis): 1 within the `inner`
/// half-angle, 0 beyond the `outer`, a smoothstep of the angle between (radians).
fn cone_factor(cos: f32, outer: f32, inner: f32) -> f32 {
    let angle = cos.clamp(-1.0, 1.0).acos();
    if outer - inner <= 1e-6 {
        return if angle <= outer { 1.0 } else { 0.0 };
    }
    let t = ((outer - angle) / (outer - inner)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

/// All the light of a frame, in world space.
#[derive(Debug, Clone)]
pub struct Lighting {
    /// The lights, in world space.
    pub lights: Vec<Light>,
    /// The rig's origin (the camera's target), where every intensity is measured.
    pub centre: Vec3,
    environment: Environment,
    /// World → rig frame, for the environment's directions.
    to_rig: Mat3,
}

impl Lighting {
    /// Places `rig` round `camera` (its target the origin) for a model of `bounds` (world).
    pub fn new(rig: &Rig, camera: &Camera, bounds: (Vec3, Vec3)) -> Lighting {
        let radius = 0.5 * (bounds.1 - bounds.0).length().max(1e-9);
        let (right, _, back) = camera.basis();
        let up = camera.up.normalize();
        let x = if rig.mirror { -right } else { right };
        // Level with the ground: the rig's z is the camera's backward direction made horizontal.
        let z = right.cross(up).normalize_or(back);
        let from_rig = Mat3::from_cols(x, up, z);
        let centre = camera.target;
        let place = |p: Vec3| centre + from_rig * p * radius;
        let lights = rig
            .lights
            .iter()
            .filter_map(|l| {
                let emitter = match l.shape {
                    Shape::Directional { direction, radius } => Emitter::Distant {
                        direction: (from_rig * direction).try_normalize()?,
                        radius,
                    },
                    Shape::Point { position } => point(place(position), centre, None)?,
                    Shape::Spot {
                        position,
                        target,
                        outer,
                        inner,
                    } => {
                        let (p, t) = (place(position), place(target));
                        point(p, centre, Some(((t - p).try_normalize()?, outer, inner)))?
                    }
                    Shape::Rect {
                        position,
                        target,
                        width,
                        height,
                    } => area(
                        place(position),
                        place(target),
                        up,
                        width * 0.5 * radius,
                        height * 0.5 * radius,
                        false,
                        centre,
                    )?,
                    Shape::Disk {
                        position,
                        target,
                        radius: r,
                    } => area(place(position), place(target), up, r * radius, r * radius, true, centre)?,
                };
                Some(Light {
                    emitter,
                    color: l.color * rig.exposure,
                    rays: 1,
                })
            })
            .collect::<Vec<Light>>();
        let strongest = lights.iter().map(|l| l.color.max_element()).fold(0.0, f32::max);
        let lights = lights
            .into_iter()
            .map(|l| Light {
                rays: if l.extended() && l.color.max_element() >= 0.2 * strongest {
                    4
                } else {
                    1
                },
                ..l
            })
            .collect();
        Lighting {
            lights,
            centre,
            environment: rig.environment.scaled(rig.exposure),
            to_rig: from_rig.transpose(),
        }
    }

    /// The environment's irradiance on an open surface of unit world normal `n`.
    pub fn environment(&self, n: Vec3) -> Vec3 {
        self.environment.irradiance(self.to_rig * n)
    }

    /// The environment's radiance toward unit world direction `d`, blurred.
    pub fn environment_radiance(&self, d: Vec3) -> Vec3 {
        self.environment.radiance(self.to_rig * d)
    }

    /// The lights behind the rig's centre as seen from `eye` (their direction from the centre
    /// turned away from it), in their places, the others and the environment dark: the light a
    /// surface gets from behind. The lights keep their indices, so a particle's shadow rays
    /// toward each are the ones its reference shading casts.
    pub fn behind(&self, eye: Vec3) -> Lighting {
        let view = (eye - self.centre).normalize_or_zero();
        let lights = self
            .lights
            .iter()
            .map(|l| {
                let from_behind = l.toward(self.centre).0.dot(view) < 0.0;
                Light {
                    color: if from_behind { l.color } else { Vec3::ZERO },
                    ..*l
                }
            })
            .collect();
        Lighting {
            lights,
            centre: self.centre,
            environment: self.environment.scaled(0.0),
            to_rig: self.to_rig,
        }
    }

    /// The irradiance of every light at `p` with unit normal `n`, each seen as a point and
    /// without shadows: the smooth pictures' direct light.
    pub fn unshadowed(&self, p: Vec3, n: Vec3) -> Vec3 {
        self.lights
            .iter()
            .map(|l| {
                let (dir, w) = l.toward(p);
                l.color * (w * n.dot(dir).max(0.0))
            })
            .sum()
    }
}

/// A point light at `position`, its colour measured at `centre`.
fn point(position: Vec3, centre: Vec3, cone: Option<(Vec3, f32, f32)>) -> Option<Emitter> {
    let reference = position.distance_squared(centre);
    (reference > 0.0).then_some(Emitter::Point {
        position,
        reference,
        cone,
    })
}

/// An area light at `position` facing `target`, half-extents `hu` (horizontal) and `hv`.
fn area(position: Vec3, target: Vec3, up: Vec3, hu: f32, hv: f32, round: bool, centre: Vec3) -> Option<Emitter> {
    let normal = (target - position).try_normalize()?;
    // Its width runs level (across `up`) unless it faces straight up or down.
    let across = up.cross(normal).try_normalize().unwrap_or_else(|| any_tangent(normal));
    let along = normal.cross(across);
    let reference = position.distance_squared(centre);
    (reference > 0.0).then_some(Emitter::Area {
        centre: position,
        normal,
        u: across * hu,
        v: along * hv,
        round,
        reference,
    })
}

/// Rays for environment occlusion.
const AO_RAYS: usize = 6;

/// The unoccluded share of a particle's hemisphere (0..1) within `reach`, the environment's
/// occlusion. It depends on neither the camera nor the lights, so a model traces it once per
/// particle.
pub fn openness(p: &Particle, tracer: &Tracer, seed: u64, reach: f32) -> f32 {
    let mut s = p.stream(seed, Purpose::Occlusion);
    let origin = p.position + p.normal * reach * 1e-3;
    (0..AO_RAYS)
        .filter(|_| tracer.unoccluded(origin, cosine_sample(p.normal, &mut s), 0.0, reach))
        .count() as f32
        / AO_RAYS as f32
}

/// The lit colour of a particle (linear RGB, not clamped): `albedo` × (every light's irradiance
/// through its shadow rays + the environment's, darkened by the particle's `openness`). `reach`
/// sets the ray offset.
pub fn shade(
    p: &Particle,
    albedo: Vec3,
    openness: f32,
    lighting: &Lighting,
    tracer: &Tracer,
    seed: u64,
    reach: f32,
) -> Vec3 {
    albedo
        * irradiance(
            p.position,
            p.normal,
            p.stream(seed, Purpose::LightSamples).next_u64(),
            openness,
            lighting,
            tracer,
            reach,
        )
}

/// The light reaching a point `p` of unit normal `n`: each light through its shadow rays (their
/// jitter from `key` and the light's index), a slightly wrapped Lambert term, plus the
/// environment darkened by `openness`.
fn irradiance(p: Vec3, n: Vec3, key: u64, openness: f32, lighting: &Lighting, tracer: &Tracer, reach: f32) -> Vec3 {
    let origin = p + n * reach * 1e-3;
    let mut light = Vec3::ZERO;
    for (k, l) in lighting.lights.iter().enumerate() {
        let count = l.rays;
        let mut s = Stream::new(hash(&[key, k as u64]));
        let mut sum = 0.0;
        for j in 0..count {
            let (dir, dist, weight) = l.sample(p, j, count, &mut s);
            // A slightly wrapped Lambert term keeps the terminator soft, as paint does.
            let wrap = ((n.dot(dir) + 0.1) / 1.1).max(0.0);
            if weight * wrap > 0.0 && tracer.unoccluded(origin, dir, 0.0, dist) {
                sum += weight * wrap;
            }
        }
        light += l.color * (sum / count as f32);
    }
    // Occlusion darkens the environment but never to black: painters keep colour in the shadows.
    light + lighting.environment(n) * (0.6 + 0.4 * openness)
}

/// A direction within `radius` radians of `axis`, uniform over the cap, at (`a`, `b`) of the unit square.
fn cone_sample(axis: Vec3, radius: f32, a: f32, b: f32) -> Vec3 {
    if radius <= 0.0 {
        return axis;
    }
    let z = 1.0 - a * (1.0 - radius.cos());
    let r = (1.0 - z * z).max(0.0).sqrt();
    let phi = b * std::f32::consts::TAU;
    let t = any_tangent(axis);
    let bt = axis.cross(t);
    (t * (r * phi.cos()) + bt * (r * phi.sin()) + axis * z).normalize()
}

/// A cosine-weighted direction in the hemisphere of `n`.
fn cosine_sample(n: Vec3, s: &mut Stream) -> Vec3 {
    let (u, v) = (s.f32(), s.f32());
    let r = u.sqrt();
    let phi = v * std::f32::consts::TAU;
    let t = any_tangent(n);
    let b = n.cross(t);
    (t * (r * phi.cos()) + b * (r * phi.sin()) + n * (1.0 - u).max(0.0).sqrt()).normalize()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::surface::geometry::{MeshData, Part, Surface, Vertices};
    use glam::Mat4;

    /// Quads (corner, edge, edge) as one surface and its tracer.
    fn quads(quads: &[(Vec3, Vec3, Vec3)]) -> (Surface, Tracer) {
        let mut m = MeshData::new(vec![Part {
            name: "q".into(),
            base_color: Vec3::ONE,
            texture: None,
        }]);
        for &(o, e1, e2) in quads {
            let p = [o, o + e1, o + e1 + e2, o + e2];
            m.append(0, Vertices::new(&p), [[0, 1, 2], [0, 2, 3]]);
        }
        let s = Surface::assemble(vec![("q".into(), Mat4::IDENTITY, m)]);
        let t = Tracer::new(&s);
        (s, t)
    }

    /// A tracer with nothing near the origin to block a ray.
    fn open() -> Tracer {
        quads(&[(Vec3::new(-1.0, -100.0, -1.0), Vec3::X, Vec3::Z)]).1
    }

    fn particle(position: Vec3, id: u32) -> Particle {
        Particle::at(position, Vec3::Y, id)
    }

    /// A camera looking at the origin down −z from +z, up +y: the rig frame is the world's.
    fn camera() -> Camera {
        Camera {
            eye: Vec3::new(0.0, 0.0, 10.0),
            target: Vec3::ZERO,
            up: Vec3::Y,
            fov_y: 0.5,
            width: 64,
            height: 64,
        }
    }

    /// Bounds of radius 1 (half the diagonal): rig units are world units.
    const UNIT: (Vec3, Vec3) = (
        Vec3::new(-0.57735, -0.57735, -0.57735),
        Vec3::new(0.57735, 0.57735, 0.57735),
    );

    fn rig(lights: Vec<RigLight>) -> Rig {
        Rig {
            mirror: false,
            exposure: 1.0,
            lights,
            environment: Environment::uniform(Vec3::ZERO),
        }
    }

    #[test]
    fn a_lit_plane_gets_its_albedo_times_the_irradiance_and_the_cosine() {
        // A floor facing +y under a hard directional light from straight above, then from 60°.
        let (_, tracer) = quads(&[(Vec3::new(-5.0, 0.0, 5.0), Vec3::X * 10.0, -Vec3::Z * 10.0)]);
        let albedo = Vec3::new(0.5, 0.4, 0.3);
        for (elevation, cos) in [(90f32, 1.0f32), (30.0, 0.5)] {
            let e = elevation.to_radians();
            let l = RigLight {
                shape: Shape::Directional {
                    direction: Vec3::new(e.cos(), e.sin(), 0.0),
                    radius: 0.0,
                },
                color: Vec3::splat(2.0),
            };
            let lighting = Lighting::new(&rig(vec![l]), &camera(), UNIT);
            let c = shade(&particle(Vec3::ZERO, 1), albedo, 1.0, &lighting, &tracer, 0, 1.0);
            let expected = albedo * 2.0 * (cos + 0.1) / 1.1;
            assert!((c - expected).length() < 1e-4, "{elevation}°: {c} against {expected}");
        }
        // A point light 2 units above a point whose intensity is measured 1 unit from the origin:
        // a quarter as bright there (inverse square).
        let l = RigLight {
            shape: Shape::Point {
                position: Vec3::new(0.0, 1.0, 0.0),
            },
            color: Vec3::ONE,
        };
        let lighting = Lighting::new(&rig(vec![l]), &camera(), UNIT);
        let p = particle(Vec3::new(0.0, -1.0, 0.0), 1);
        let c = shade(&p, Vec3::ONE, 1.0, &lighting, &open(), 0, 1.0);
        assert!((c.x - 0.25).abs() < 1e-4, "{c}");
        // A uniform environment lights an open surface to its colour.
        let mut r = rig(vec![]);
        r.environment = Environment::uniform(Vec3::new(0.3, 0.2, 0.1));
        let lighting = Lighting::new(&r, &camera(), UNIT);
        for n in [Vec3::Y, Vec3::X, Vec3::new(0.3, -0.8, 0.2).normalize()] {
            assert!((lighting.environment(n) - Vec3::new(0.3, 0.2, 0.1)).length() < 1e-5);
        }
    }

    #[test]
    fn environments_project_to_their_irradiance() {
        // A white image lights as a uniform white environment does.
        let white = Environment::image(&vec![Vec3::ONE; 200 * 100], 200, 100, 0.0);
        for n in [Vec3::Y, -Vec3::Y, Vec3::X, Vec3::Z] {
            assert!(
                (white.irradiance(n) - Vec3::ONE).abs().max_element() < 0.01,
                "{n}: {}",
                white.irradiance(n)
            );
        }
        // A sky brighter above than below lights an upward face more than a downward one.
        let sky = Environment::gradient(Vec3::ONE, Vec3::splat(0.5), Vec3::ZERO);
        assert!(sky.irradiance(Vec3::Y).x > 0.7 && sky.irradiance(-Vec3::Y).x < 0.3);
        // A bright patch in the image's centre column is ahead of the camera (rig −z), behind
        // the subject; turned a quarter toward camera-right, it is at +x.
        let (w, h) = (64usize, 32usize);
        let patch: Vec<Vec3> = (0..w * h)
            .map(|i| {
                if (i % w).abs_diff(w / 2) < 4 && (i / w).abs_diff(h / 2) < 4 {
                    Vec3::ONE
                } else {
                    Vec3::ZERO
                }
            })
            .collect();
        let ahead = Environment::image(&patch, w, h, 0.0);
        assert!(ahead.irradiance(-Vec3::Z).x > 5.0 * ahead.irradiance(Vec3::Z).x);
        let turned = Environment::image(&patch, w, h, std::f32::consts::FRAC_PI_2);
        assert!(turned.irradiance(Vec3::X).x > 5.0 * turned.irradiance(-Vec3::X).x);
    }

    #[test]
    fn a_spot_lights_within_its_cone_and_stops_at_its_edge() {
        // A spot 1 above the floor aimed straight down, half-angle 30°, no fade: its edge falls
        // tan 30° = 0.577 from the point under it.
        let l = RigLight {
            shape: Shape::Spot {
                position: Vec3::new(0.0, 1.0, 0.0),
                target: Vec3::ZERO,
                outer: 30f32.to_radians(),
                inner: 30f32.to_radians(),
            },
            color: Vec3::ONE,
        };
        let lighting = Lighting::new(&rig(vec![l]), &camera(), UNIT);
        let tracer = open();
        let at = |x: f32| {
            shade(
                &particle(Vec3::new(x, 0.0, 0.0), 1),
                Vec3::ONE,
                1.0,
                &lighting,
                &tracer,
                0,
                1.0,
            )
            .x
        };
        let edge = 30f32.to_radians().tan();
        assert!(
            at(0.0) > 0.9 && at(edge - 0.01) > 0.5,
            "{} {}",
            at(0.0),
            at(edge - 0.01)
        );
        assert_eq!(at(edge + 0.01), 0.0);
        // With a fade over half its angle it is at full strength within 15° and half-way at 22.5°.
        let fade = |deg: f32| cone_factor(deg.to_radians().cos(), 30f32.to_radians(), 15f32.to_radians());
        let (a, b, c) = (fade(10.0), fade(31.0), fade(22.5));
        assert!(
            (a - 1.0).abs() < 1e-6 && b == 0.0 && (c - 0.5).abs() < 0.05,
            "{a} {b} {c}"
        );
    }

    #[test]
    fn an_area_lights_penumbra_widens_with_its_size() {
        // A floor, a wide blocker 1 above it ending at x = 0, a disc light 4 above x = 0: the
        // shadow's edge is soft over a width that grows with the disc.
        let (_, tracer) = quads(&[(Vec3::new(-5.0, 1.0, -5.0), Vec3::X * 5.0, Vec3::Z * 10.0)]);
        let open = open();
        let penumbra = |r: f32| {
            let l = RigLight {
                shape: Shape::Disk {
                    position: Vec3::new(0.0, 4.0, 0.0),
                    target: Vec3::ZERO,
                    radius: r,
                },
                color: Vec3::ONE,
            };
            let lighting = Lighting::new(&rig(vec![l]), &camera(), UNIT);
            // Particles along x on the floor; penumbra = those neither fully lit nor fully dark,
            // each lit share averaged over 16 particles across z.
            (0..200)
                .filter(|&i| {
                    let x = -1.0 + i as f32 * 0.01;
                    let lit: f32 = (0..16)
                        .map(|k| {
                            let p = particle(Vec3::new(x, 0.0, -0.4 + k as f32 * 0.05), i * 16 + k);
                            let lit = |t: &Tracer| shade(&p, Vec3::ONE, 1.0, &lighting, t, 7, 1.0).x;
                            lit(&tracer) / lit(&open)
                        })
                        .sum::<f32>()
                        / 16.0;
                    lit > 0.05 && lit < 0.9
                })
                .count() as f32
                * 0.01
        };
        let (small, large) = (penumbra(0.3), penumbra(1.0));
        // Similar triangles: the penumbra is 2r/3 wide (blocker 1 above the floor, the light 3
        // above the blocker).
        assert!(small > 0.1 && small < 0.35, "small light's penumbra {small}");
        assert!(
            large > 2.0 * small,
            "penumbra {large} under a disc of radius 1, {small} under 0.3"
        );
    }

    #[test]
    fn strata_cover_the_square_and_samples_stay_in_their_cones() {
        let mut s = Stream::new(1);
        let axis = Vec3::new(0.3, 0.8, 0.1).normalize();
        for _ in 0..250 {
            for j in 0..4 {
                let (a, b) = stratum(j, 4, &mut s);
                assert!((a >= 0.5) == (j % 2 == 1) && (b >= 0.5) == (j / 2 == 1));
                assert!(cone_sample(axis, 0.2, a, b).dot(axis) >= 0.2f32.cos() - 1e-4);
                let (x, y) = concentric(a, b);
                assert!(x * x + y * y <= 1.0 + 1e-5);
            }
            assert!(cosine_sample(axis, &mut s).dot(axis) >= -1e-4);
        }
    }
}
