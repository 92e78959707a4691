//! The scene's lighting resolved into the rig: the preset's lights and the scene's, and the
//! environment (an image loaded here).

use glam::Vec3;

use crate::error::Result;
use crate::light::{Environment, Rig, RigLight, Shape as LightShape};
use crate::scene::{EnvironmentSpec, LightSpec, Scene, Seg};
use crate::surface::geometry::MAX_TEXTURE_SIDE;
use crate::vocab::{EnvironmentKind, LightKind};

/// The scene's lighting in the rig frame: its preset's lights and its own, the scene's
/// environment (an image loaded here) or the preset's. `mirror` is the scene's; `prepare` flips
/// it when the face turns the other way.
pub fn lighting(scene: &Scene) -> Result<Rig> {
    let spec = &scene.file.lighting;
    let (preset_lights, preset_environment) = crate::scene::preset(spec.preset);
    let lights = preset_lights.iter().chain(&spec.lights).map(rig_light).collect();
    let env = spec.environment.as_ref().unwrap_or(&preset_environment);
    let scaled = |c: Option<[f32; 3]>, default: [f32; 3]| Vec3::from(c.unwrap_or(default)) * env.intensity;
    let environment = match env.kind {
        EnvironmentKind::Uniform => Environment::uniform(scaled(env.color, EnvironmentSpec::COLOR)),
        EnvironmentKind::Gradient => Environment::gradient(
            scaled(env.zenith, EnvironmentSpec::ZENITH),
            scaled(env.horizon, EnvironmentSpec::HORIZON),
            scaled(env.ground, EnvironmentSpec::GROUND),
        ),
        EnvironmentKind::Image => {
            let at = [Seg::Key("lighting"), Seg::Key("environment"), Seg::Key("image")];
            let path = scene.resolve(env.image.as_deref().unwrap_or_default());
            let (pixels, w, h) = environment_image(&path).map_err(|why| scene.error(&at, why))?;
            let pixels: Vec<Vec3> = pixels.into_iter().map(|c| c * env.intensity).collect();
            Environment::image(&pixels, w, h, env.rotate.unwrap_or(0.0).to_radians())
        }
    };
    Ok(Rig {
        mirror: spec.mirror,
        exposure: spec.exposure,
        lights,
        environment,
    })
}

/// One `[[lighting.light]]` (checked: its kind's keys and only those), defaults filled in.
fn rig_light(l: &LightSpec) -> RigLight {
    let v = |p: Option<[f32; 3]>| Vec3::from(p.unwrap_or_default());
    let position = v(l.position);
    let target = v(l.target);
    let shape = match l.kind {
        LightKind::Directional => LightShape::Directional {
            direction: v(l.direction),
            radius: l.size.unwrap_or(LightSpec::SIZE).to_radians(),
        },
        LightKind::Point => LightShape::Point { position },
        LightKind::Spot => {
            let outer = l.angle.unwrap_or(LightSpec::ANGLE).to_radians();
            LightShape::Spot {
                position,
                target,
                outer,
                inner: outer * (1.0 - l.falloff.unwrap_or(LightSpec::FALLOFF)),
            }
        }
        LightKind::Rect => LightShape::Rect {
            position,
            target,
            width: l.width.unwrap_or(LightSpec::SIDE),
            height: l.height.unwrap_or(LightSpec::SIDE),
        },
        LightKind::Disk => LightShape::Disk {
            position,
            target,
            radius: l.radius.unwrap_or(LightSpec::RADIUS),
        },
    };
    RigLight {
        shape,
        color: Vec3::from(l.color) * l.intensity,
    }
}

/// Bytes a pixel an environment image takes beyond its decoded samples: its RGB conversion (12
/// as floats), its linear pixels and their scaled copy (12 each).
const ENVIRONMENT_BYTES_PER_PIXEL: u64 = 36;

/// An environment image's pixels in linear RGB with its size: an EXR as it is, any other
/// format (PNG) decoded from sRGB.
fn environment_image(path: &std::path::Path) -> std::result::Result<(Vec<Vec3>, usize, usize), String> {
    let img = crate::input::image(path, MAX_TEXTURE_SIDE, ENVIRONMENT_BYTES_PER_PIXEL)
        .map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    let (w, h) = (img.width(), img.height());
    if w == 0 || h == 0 {
        return Err(format!(
            "{} is {w} × {h} pixels: an environment image must be 1..{MAX_TEXTURE_SIDE} pixels a side",
            path.display()
        ));
    }
    // Float samples (an EXR) are scene-linear already.
    let linear = matches!(
        img,
        image::DynamicImage::ImageRgb32F(_) | image::DynamicImage::ImageRgba32F(_)
    );
    let pixels = if linear {
        img.to_rgb32f()
            .pixels()
            .map(|p| Vec3::from(p.0).max(Vec3::ZERO))
            .collect()
    } else {
        img.to_rgb8()
            .pixels()
            .map(|p| Vec3::from(p.0.map(crate::srgb::to_linear)))
            .collect()
    };
    Ok((pixels, w as usize, h as usize))
}
