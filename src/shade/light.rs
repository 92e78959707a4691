//! Portrait lighting and the reference shading: Meier's "reference picture" computed per particle in 3D,
//! with soft shadows from area lights and occlusion of the environment, both traced against the BVH.

use glam::Vec3;

use crate::field::flow::any_tangent;
use crate::paint::camera::Camera;
use crate::particles::seed::Particle;
use crate::rng::{Purpose, Stream, hash};
use crate::surface::trace::Tracer;
use crate::vocab::Preset;

/// A scene's lighting relative to the camera: a preset and explicit lights, before a camera
/// places them in the world.
#[derive(Debug, Clone)]
pub struct Rig {
    /// The preset's lights.
    pub preset: Preset,
    /// Mirror the preset left ↔ right (for a face turned the other way).
    pub mirror: bool,
    /// Scales every light, the environment included.
    pub exposure: f32,
    /// Explicit lights besides the preset's.
    pub lights: Vec<RigLight>,
}

/// A distant light in the camera frame (x right, y up, z toward the camera), so a light set up
/// for a portrait stays put when the camera moves.
#[derive(Debug, Clone, Copy)]
pub struct RigLight {
    /// Direction from the subject toward the light, camera frame (not necessarily unit).
    pub direction: Vec3,
    /// Linear RGB radiance scale (colour × intensity).
    pub color: Vec3,
    /// Angular radius in degrees (0 = hard shadows).
    pub size: f32,
}

/// A distant area light: a disc of directions around `direction`.
#[derive(Debug, Clone, Copy)]
pub struct Light {
    /// Unit world direction from the subject toward the light.
    pub direction: Vec3,
    /// Linear RGB radiance scale.
    pub color: Vec3,
    /// Angular radius in radians (0 = hard shadows).
    pub radius: f32,
}

/// All the light of a scene, in world space.
#[derive(Debug, Clone)]
pub struct Lighting {
    /// Distant area lights, in world space.
    pub lights: Vec<Light>,
    /// Sky colour reaching upward-facing surfaces, and bounce from below.
    pub sky: Vec3,
    /// Bounce from below, reaching downward-facing surfaces.
    pub ground: Vec3,
    /// World up, for the environment's gradient.
    pub up: Vec3,
}

/// (direction in camera frame: x right, y up, z toward camera; colour; angular radius in degrees).
type PresetLight = ([f32; 3], [f32; 3], f32);

/// Lights of a preset, for a face turned toward camera-left (the default three-quarter view):
/// its broad side, toward the camera, is on camera-right.
fn preset(preset: Preset) -> (Vec<PresetLight>, Vec3) {
    let warm = [1.0, 0.9, 0.75];
    let cool = [0.55, 0.65, 0.85];
    match preset {
        // Key on the side facing the camera, a soft cool fill opposite.
        Preset::Broad => (
            vec![
                ([0.8, 0.55, 0.6], [1.5, 1.35, 1.1], 14.0),
                ([-0.9, 0.1, 0.5], [0.25, 0.3, 0.4], 25.0),
            ],
            Vec3::new(0.22, 0.26, 0.32),
        ),
        // Key on the side turned away, a second lower key, a weak fill.
        Preset::Short => (
            vec![
                ([-0.85, 0.5, 0.35], [1.5, 1.33, 1.1], 12.0),
                ([-0.6, -0.2, 0.7], [0.35, 0.3, 0.25], 20.0),
                ([0.9, 0.0, 0.5], warm.map(|c| c * 0.15), 30.0),
            ],
            Vec3::new(0.2, 0.24, 0.3),
        ),
        // Two large lights behind, a low fill in front.
        Preset::Back => (
            vec![
                ([0.8, 0.5, -0.6], [1.1, 1.0, 0.85], 25.0),
                ([-0.8, 0.5, -0.6], [1.0, 0.95, 0.85], 25.0),
                ([0.1, -0.1, 1.0], cool.map(|c| c * 0.4), 30.0),
            ],
            Vec3::new(0.25, 0.28, 0.34),
        ),
        // Key high above the camera: a small shadow under the nose.
        Preset::Butterfly => (
            vec![
                ([0.0, 0.85, 0.55], [1.5, 1.38, 1.15], 12.0),
                ([0.0, -0.3, 1.0], [0.2, 0.22, 0.26], 30.0),
            ],
            Vec3::new(0.2, 0.23, 0.28),
        ),
        // Key, fill, hair light from behind above.
        Preset::Studio => (
            vec![
                ([-0.6, 0.5, 0.65], [1.4, 1.3, 1.1], 12.0),
                ([0.8, 0.05, 0.6], [0.4, 0.42, 0.48], 25.0),
                ([0.2, 0.9, -0.5], [0.8, 0.75, 0.65], 10.0),
            ],
            Vec3::new(0.18, 0.2, 0.24),
        ),
        Preset::Bare => (Vec::new(), Vec3::new(0.3, 0.32, 0.36)),
    }
}

impl Lighting {
    /// Places a rig's preset and explicit lights (camera frame) in the world of `camera`.
    pub fn new(spec: &Rig, camera: &Camera) -> Lighting {
        let (right, up, back) = camera.basis();
        let (mut list, sky) = preset(spec.preset);
        list.extend(
            spec.lights
                .iter()
                .map(|l| (l.direction.to_array(), l.color.to_array(), l.size)),
        );
        let mirror = if spec.mirror { -1.0 } else { 1.0 };
        let lights = list
            .into_iter()
            .filter_map(|(d, c, size)| {
                let dir = (right * d[0] * mirror + up * d[1] + back * d[2]).try_normalize()?;
                Some(Light {
                    direction: dir,
                    color: Vec3::from(c) * spec.exposure,
                    radius: size.to_radians(),
                })
            })
            .collect();
        Lighting {
            lights,
            sky: sky * spec.exposure,
            ground: sky * 0.5 * Vec3::new(1.0, 0.85, 0.7) * spec.exposure,
            up: camera.up,
        }
    }
}

/// Rays per light for soft shadows, and for environment occlusion.
const SHADOW_RAYS: usize = 4;
const AO_RAYS: usize = 6;

/// The unoccluded share of a particle's hemisphere (0..1) within `reach`, the environment's
/// occlusion. It depends on neither the camera nor the lights, so a model traces it once per
/// particle: 6 of the 14 rays a particle of the default portrait takes.
pub fn openness(p: &Particle, tracer: &Tracer, seed: u64, reach: f32) -> f32 {
    let mut s = p.stream(seed, Purpose::Occlusion);
    let origin = p.position + p.normal * reach * 1e-3;
    (0..AO_RAYS)
        .filter(|_| tracer.unoccluded(origin, cosine_sample(p.normal, &mut s), 0.0, reach))
        .count() as f32
        / AO_RAYS as f32
}

/// The lit colour of a particle (linear RGB, not clamped): `albedo` × (direct light with soft
/// shadows + environment darkened by its `openness`). `reach` sets the ray offset. Each light's
/// shadow rays come from a stream of the particle and that light alone, so a particle's samples
/// are the same in every frame, whichever other lights reach it.
pub fn shade(
    p: &Particle,
    albedo: Vec3,
    openness: f32,
    lighting: &Lighting,
    tracer: &Tracer,
    seed: u64,
    reach: f32,
) -> Vec3 {
    let key = p.stream(seed, Purpose::LightSamples).next_u64();
    let n = p.normal;
    let origin = p.position + n * reach * 1e-3;
    let mut light = Vec3::ZERO;
    for (k, l) in lighting.lights.iter().enumerate() {
        let cos = n.dot(l.direction);
        if cos <= -0.2 {
            continue;
        }
        let mut s = Stream::new(hash(&[key, k as u64]));
        let visible = (0..SHADOW_RAYS)
            .filter(|_| tracer.unoccluded(origin, cone_sample(l.direction, l.radius, &mut s), 0.0, f32::INFINITY))
            .count() as f32
            / SHADOW_RAYS as f32;
        // A slightly wrapped Lambert term keeps the terminator soft, as paint does.
        let wrap = ((cos + 0.1) / 1.1).max(0.0);
        light += l.color * wrap * visible;
    }
    let h = 0.5 + 0.5 * n.dot(lighting.up);
    // Occlusion darkens the environment but never to black: painters keep colour in the shadows.
    light += (lighting.sky * h + lighting.ground * (1.0 - h)) * (0.6 + 0.4 * openness);
    albedo * light
}

/// A direction within `radius` radians of `axis`, uniform over the cap.
fn cone_sample(axis: Vec3, radius: f32, s: &mut Stream) -> Vec3 {
    if radius <= 0.0 {
        return axis;
    }
    let cos_max = radius.cos();
    let z = 1.0 - s.f32() * (1.0 - cos_max);
    let r = (1.0 - z * z).max(0.0).sqrt();
    let phi = s.f32() * std::f32::consts::TAU;
    let t = any_tangent(axis);
    let b = axis.cross(t);
    (t * (r * phi.cos()) + b * (r * phi.sin()) + axis * z).normalize()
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

    #[test]
    fn samples_stay_in_their_cones() {
        let mut s = Stream::new(1);
        let axis = Vec3::new(0.3, 0.8, 0.1).normalize();
        for _ in 0..1000 {
            let d = cone_sample(axis, 0.2, &mut s);
            assert!(d.dot(axis) >= 0.2f32.cos() - 1e-4);
            assert!(cosine_sample(axis, &mut s).dot(axis) >= -1e-4);
        }
    }
}
