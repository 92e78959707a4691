//! The scene's flow guides resolved against the model: part names to indices, isolines to the
//! named part's points.

use glam::Vec3;

use super::part_indices;
use crate::error::Result;
use crate::field::flow::{FeaturePoints, Guide, GuideShape};
use crate::scene::{GuideShapeSpec, Scene, Seg};
use crate::surface::geometry::Surface;

/// The scene's flow guides, their part names resolved.
pub(super) fn guides(scene: &Scene, surface: &Surface) -> Result<Vec<Guide>> {
    let mut out = Vec::new();
    for (i, g) in scene.file.guides.iter().enumerate() {
        let at = [Seg::Key("guide"), Seg::Index(i), Seg::Key("parts")];
        let parts = part_indices(scene, surface, &g.parts, &at)?;
        let shape = match &g.shape {
            GuideShapeSpec::Direction(d) => GuideShape::Direction(Vec3::from(*d)),
            GuideShapeSpec::Curve(c) => GuideShape::Curve(c.iter().map(|p| Vec3::from(*p)).collect()),
            GuideShapeSpec::Around(c) => GuideShape::Around(Vec3::from(*c)),
            GuideShapeSpec::Isolines(name) => {
                let at = [Seg::Key("guide"), Seg::Index(i), Seg::Key("isolines")];
                let part = part_indices(scene, surface, std::slice::from_ref(name), &at)?[0];
                let mut points: Vec<Vec3> = (0..surface.triangles.len())
                    .filter(|&t| surface.triangle_part[t] == part)
                    .flat_map(|t| surface.triangles[t].map(|v| surface.positions[v as usize]))
                    .collect();
                points.sort_by(|a, b| {
                    a.to_array()
                        .partial_cmp(&b.to_array())
                        .unwrap_or(std::cmp::Ordering::Equal)
                });
                points.dedup();
                GuideShape::Isolines(FeaturePoints::new(points, g.radius + g.falloff))
            }
            GuideShapeSpec::From(p) => GuideShape::From(Vec3::from(*p)),
        };
        let radius = if matches!(shape, GuideShape::Direction(_)) {
            f32::INFINITY
        } else {
            g.radius
        };
        out.push(Guide {
            shape,
            parts,
            radius,
            falloff: g.falloff,
            weight: g.weight,
        });
    }
    Ok(out)
}
