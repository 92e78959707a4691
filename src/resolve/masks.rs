//! A layer's seeding placement: its parts, its count, its density regions and its masks.

use glam::Vec3;

use super::part_indices;
use crate::error::{Error, Result};
use crate::particles::seed::{Count, Density, Mask, Placement, Region, Shape};
use crate::scene::{LayerSpec, Scene, Seg, SelectSpec};
use crate::surface::geometry::{Surface, Texture};
use crate::vocab::{Bulge, Channel};

/// A density or mask region in world space.
fn region(s: &SelectSpec) -> Option<Region> {
    let shape = if let Some(s) = &s.sphere {
        Shape::Sphere {
            centre: s.centre.into(),
            radius: s.radius,
        }
    } else if let Some(b) = &s.cuboid {
        Shape::Box {
            centre: b.centre.into(),
            half: Vec3::from(b.size) * 0.5,
        }
    } else if let Some(p) = &s.plane {
        Shape::Plane {
            point: p.point.into(),
            normal: Vec3::from(p.normal).normalize_or(Vec3::Y),
        }
    } else {
        return None;
    };
    Some(Region {
        shape,
        falloff: s.falloff.unwrap_or(0.0),
        invert: s.invert,
    })
}

/// Resolves a layer's parts, count, density regions and masks into a seeding placement.
pub(super) fn placement(scene: &Scene, surface: &Surface, i: usize, spec: &LayerSpec) -> Result<Placement> {
    let at = [Seg::Key("layer"), Seg::Index(i), Seg::Key("parts")];
    let parts = part_indices(scene, surface, &spec.parts, &at).map_err(|e| match e {
        Error::Scene { location, message } => Error::Scene {
            location,
            message: format!("layer `{}`: {message}", spec.name),
        },
        other => other,
    })?;
    let count = match (spec.amount, spec.spacing) {
        (Some(n), _) => Count::Amount(n),
        (None, Some(d)) => Count::Spacing(d),
        (None, None) => Count::Amount(0),
    };
    // The scene's check made each density entry exactly one region with a scale.
    let density = spec
        .density
        .iter()
        .filter_map(|d| {
            Some(Density {
                region: region(d)?,
                scale: d.scale?,
            })
        })
        .collect();
    let mut masks = Vec::new();
    for (k, m) in spec.masks.iter().enumerate() {
        let mask = if let Some(region) = region(m) {
            Mask::Region(region)
        } else if let Some(c) = m.vertex_color {
            Mask::VertexColor(match c {
                Channel::R => 0,
                Channel::G => 1,
                Channel::B => 2,
            })
        } else if let Some(t) = &m.texture {
            let path = scene.resolve(t);
            let at = [Seg::Key("layer"), Seg::Index(i), Seg::Key("mask"), Seg::Index(k)];
            if surface.uvs.is_empty() {
                return Err(scene.error(
                    &at,
                    "a texture mask is looked up with the mesh's UVs, and the model has none (the built-in head has none); use a region, `facing` or `curvature` mask",
                ));
            }
            let texture =
                Texture::read(&path).map_err(|e| scene.error(&at, format!("mask texture {}: {e}", path.display())))?;
            Mask::Texture(std::sync::Arc::new(texture))
        } else if let Some(d) = m.facing {
            Mask::Facing {
                direction: Vec3::from(d).normalize_or(Vec3::Y),
                falloff: m.falloff.unwrap_or(0.5),
            }
        } else if let (Some(bulge), Some(radius)) = (m.curvature, m.radius) {
            Mask::Curvature {
                convex: bulge == Bulge::Convex,
                scale: 1.0 / radius,
            }
        } else {
            unreachable!("the scene's check gives every mask exactly one selector and a curvature mask its radius")
        };
        masks.push(mask);
    }
    Ok(Placement {
        layer: i as u16,
        parts,
        count,
        density,
        masks,
        size_variation: spec.size_variation,
    })
}
