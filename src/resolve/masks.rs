//! A layer's seeding placement: its parts, its count, its density regions and its masks.

use glam::Vec3;

use super::part_indices;
use crate::error::{Error, Result};
use crate::particles::seed::{Count, Density, Mask, Placement, Region, Shape};
use crate::scene::{LayerSpec, MaskSelector, RegionShape, Scene, Seg};
use crate::surface::geometry::{Surface, Texture};
use crate::vocab::{Bulge, Channel};

/// A density or mask region in world space, soft over `falloff`.
fn region(region: &RegionShape, falloff: Option<f32>, invert: bool) -> Region {
    let shape = match region {
        RegionShape::Sphere(s) => Shape::Sphere {
            centre: s.centre.into(),
            radius: s.radius,
        },
        RegionShape::Box(b) => Shape::Box {
            centre: b.centre.into(),
            half: Vec3::from(b.size) * 0.5,
        },
        RegionShape::Plane(p) => Shape::Plane {
            point: p.point.into(),
            normal: Vec3::from(p.normal).normalize_or(Vec3::Y),
        },
    };
    Region {
        shape,
        falloff: falloff.unwrap_or(0.0),
        invert,
    }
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
    let density = spec
        .density
        .iter()
        .map(|d| Density {
            region: region(&d.region, d.falloff, d.invert),
            scale: d.scale,
        })
        .collect();
    let mut masks = Vec::new();
    for (k, m) in spec.masks.iter().enumerate() {
        let mask = match &m.selector {
            MaskSelector::Region(r) => Mask::Region(region(r, m.falloff, m.invert)),
            MaskSelector::VertexColor(c) => Mask::VertexColor(match c {
                Channel::R => 0,
                Channel::G => 1,
                Channel::B => 2,
            }),
            MaskSelector::Texture(t) => {
                let path = scene.resolve(t);
                let at = [Seg::Key("layer"), Seg::Index(i), Seg::Key("mask"), Seg::Index(k)];
                if surface.uvs.is_empty() {
                    return Err(scene.error(
                        &at,
                        "a texture mask is looked up with the mesh's UVs, and the model has none (the built-in head has none); use a region, `facing` or `curvature` mask",
                    ));
                }
                let texture = Texture::read(&path)
                    .map_err(|e| scene.error(&at, format!("mask texture {}: {e}", path.display())))?;
                Mask::Texture(std::sync::Arc::new(texture))
            }
            MaskSelector::Facing(d) => Mask::Facing {
                direction: Vec3::from(*d).normalize_or(Vec3::Y),
                falloff: m.falloff.unwrap_or(0.5),
            },
            MaskSelector::Curvature { bulge, radius } => Mask::Curvature {
                convex: *bulge == Bulge::Convex,
                scale: 1.0 / radius,
            },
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
