//! The impasto pass: the canvas's height field lit as oil paint. Normals come from the height
//! gradient; diffuse keeps the painted colour on flat paint and models the ridges, a sharp Blinn
//! specular with Schlick Fresnel (IOR 1.5, F0 = 0.04) gives the wet glints, a weak reflection of the
//! environment the sheen.

use glam::Vec3;
use rayon::prelude::*;

use crate::paint::compositor::Canvas;

/// How the paint surface is lit, in camera space (x right, y up, z toward the viewer).
#[derive(Debug, Clone, Copy)]
pub struct PaintLight {
    /// Unit direction toward the light.
    pub direction: Vec3,
    /// Relief: pixels of slope per unit of paint height difference.
    pub relief: f32,
    /// Diffuse modelling strength 0..1.
    pub diffuse: f32,
    /// Specular strength (0.5 in the original shader).
    pub specular: f32,
    /// Blinn exponent (roughness 0.01 in the original ≈ a very sharp lobe).
    pub shininess: f32,
    /// Environment reflection strength (0.3 in the original) and its colour.
    pub reflection: f32,
    /// The environment's colour in the reflection.
    pub environment: Vec3,
}

impl Default for PaintLight {
    fn default() -> Self {
        PaintLight {
            direction: Vec3::new(-0.45, 0.6, 0.66).normalize(),
            relief: 1.6,
            diffuse: 0.55,
            specular: 0.5,
            shininess: 90.0,
            reflection: 0.3,
            environment: Vec3::new(0.8, 0.82, 0.85),
        }
    }
}

/// Schlick's Fresnel with F0 for IOR 1.5.
fn fresnel(cos: f32) -> f32 {
    const F0: f32 = 0.04;
    F0 + (1.0 - F0) * (1.0 - cos.clamp(0.0, 1.0)).powi(5)
}

/// The paint surface's normal at pixel `i`, camera space, from the height gradient scaled by `relief`.
fn normal_at(canvas: &Canvas, i: usize, relief: f32) -> Vec3 {
    let (w, h) = (canvas.width as usize, canvas.height as usize);
    let hm = &canvas.height_map;
    let (x, y) = (i % w, i / w);
    let at = |xx: usize, yy: usize| hm[yy * w + xx];
    let gx = 0.5 * (at((x + 1).min(w - 1), y) - at(x.saturating_sub(1), y));
    let gy = 0.5 * (at(x, (y + 1).min(h - 1)) - at(x, y.saturating_sub(1)));
    // Pixel y runs down, camera y up.
    Vec3::new(-relief * gx, relief * gy, 1.0).normalize()
}

/// The paint surface's normals (camera space, unit), for the `normal` AOV.
pub fn normals(canvas: &Canvas, light: &PaintLight) -> Vec<Vec3> {
    (0..canvas.color.len())
        .into_par_iter()
        .map(|i| normal_at(canvas, i, light.relief))
        .collect()
}

/// Lights the canvas into `image` (linear RGB per pixel), which keeps its allocation when the
/// size does not change.
pub fn shade(canvas: &Canvas, light: &PaintLight, image: &mut Vec<Vec3>) {
    let (w, h) = (canvas.width as usize, canvas.height as usize);
    image.resize(w * h, Vec3::ZERO);
    let l = light.direction;
    let v = Vec3::Z;
    let half = (l + v).normalize();
    let flat = l.z.max(0.2);
    let norm = (light.shininess + 8.0) / (8.0 * std::f32::consts::PI);
    image.par_iter_mut().enumerate().for_each(|(i, out)| {
        let n = normal_at(canvas, i, light.relief);
        let c = canvas.color[i];
        let lambert = n.dot(l).max(0.0) / flat;
        let diffuse = c * ((1.0 - light.diffuse) + light.diffuse * lambert);
        let nh = n.dot(half).max(0.0);
        let f = fresnel(n.dot(v));
        let spec = light.specular * f * norm * nh.powf(light.shininess);
        let refl = light.reflection * f * light.environment;
        *out = diffuse + Vec3::splat(spec) + refl;
    });
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::paint::compositor::OFF_FIGURE;

    #[test]
    fn flat_paint_keeps_its_colour_and_ridges_are_modelled() {
        let (w, h) = (16u32, 8u32);
        let n = (w * h) as usize;
        let mut canvas = Canvas {
            width: w,
            height: h,
            color: vec![Vec3::splat(0.5); n],
            height_map: vec![0.0; n],
            stroke_id: vec![0; n],
            surface_depth: vec![OFF_FIGURE; n],
            surface_part: vec![0.0; n],
            paint_depth: vec![OFF_FIGURE; n],
            paint_part: vec![0.0; n],
        };
        let light = PaintLight {
            specular: 0.0,
            reflection: 0.0,
            ..Default::default()
        };
        let shaded = |canvas: &Canvas| {
            let mut image = Vec::new();
            shade(canvas, &light, &mut image);
            image
        };
        let flat = shaded(&canvas);
        assert!(flat.iter().all(|c| (c.x - 0.5).abs() < 1e-4));
        // A ramp rising to the right turns its normal toward the light on the left: lighter;
        // falling to the right, darker.
        for (i, hgt) in canvas.height_map.iter_mut().enumerate() {
            *hgt = (i % w as usize) as f32 * 0.3;
        }
        let ramp = shaded(&canvas);
        assert!(ramp[(3 * w + 8) as usize].x > 0.51);
        for hgt in canvas.height_map.iter_mut() {
            *hgt = -*hgt;
        }
        let fall = shaded(&canvas);
        assert!(fall[(3 * w + 8) as usize].x < 0.49);
    }

    #[test]
    fn fresnel_is_f0_at_normal_incidence_and_one_at_grazing() {
        assert!((fresnel(1.0) - 0.04).abs() < 1e-6);
        assert!((fresnel(0.0) - 1.0).abs() < 1e-6);
    }
}
