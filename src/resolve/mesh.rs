//! The scene's meshes loaded and placed into one surface, with the world up axis.

use glam::{EulerRot, Mat4, Quat, Vec3};

use crate::error::Result;
use crate::scene::{MeshSource, Scene, Seg};
use crate::surface::geometry::{self, MeshData, Surface};
use crate::surface::{head, load};
use crate::vocab::{Builtin, UpAxis};

/// Grid cell of the built-in head in metres (~1.6 mm: 100k+ triangles).
pub const HEAD_CELL: f32 = head::DEFAULT_CELL;

/// How far from the origin a placed model may reach, in world units: a triangle area is the norm
/// of a cross product of edges, whose square (up to 1.6e37 for edges of 2e9) must stay inside
/// f32; at 1e30 the BVH builder runs for minutes.
const MAX_COORDINATE: f32 = 1e9;

/// Parts a model may have: each costs a few hundred bytes per layer and frame, and no real head
/// has more than a few hundred.
const MAX_PARTS: usize = 1 << 20;

/// Loads and places every mesh of a scene into one surface; also returns the world up axis.
pub fn load_surface(scene: &Scene) -> Result<(Surface, Vec3)> {
    let f = &scene.file;
    let mut loaded = Vec::new();
    // The cap on one file holds for the whole scene: counted as each mesh loads, so at most one
    // file's worth past it is ever held.
    let mut triangles = 0u64;
    for (i, m) in f.meshes.iter().enumerate() {
        let items: Vec<(String, Mat4, MeshData)> = match &m.source {
            MeshSource::Path(p) => load::load_mesh_file(&scene.resolve(p))?,
            MeshSource::Builtin(Builtin::Head) => vec![("head".into(), Mat4::IDENTITY, load::builtin_head(HEAD_CELL))],
        };
        triangles += items.iter().map(|(_, _, d)| d.triangles.len() as u64).sum::<u64>();
        if triangles > load::MAX_TRIANGLES {
            return Err(scene.error(
                &[Seg::Key("mesh"), Seg::Index(i)],
                format!(
                    "the scene's meshes place {} triangles up to this one, of {} meshes: the limit is {} in all",
                    crate::budget::count(triangles as f64),
                    f.meshes.len(),
                    crate::budget::count(load::MAX_TRIANGLES as f64)
                ),
            ));
        }
        loaded.push(items);
    }
    let up = match f.camera.up {
        UpAxis::Z => Vec3::Z,
        UpAxis::Y => Vec3::Y,
        UpAxis::Auto => detect_up(loaded.iter().flatten()),
    };
    let mut placed = Vec::new();
    for (i, (m, items)) in f.meshes.iter().zip(loaded).enumerate() {
        let transform = Mat4::from_scale_rotation_translation(
            Vec3::splat(m.scale),
            Quat::from_euler(
                EulerRot::XYZ,
                m.rotate[0].to_radians(),
                m.rotate[1].to_radians(),
                m.rotate[2].to_radians(),
            ),
            Vec3::from(m.translate),
        );
        let fit = match m.fit {
            Some(height) => fit_matrix(&items, up, height).ok_or_else(|| {
                scene.error(
                    &[Seg::Key("mesh"), Seg::Index(i), Seg::Key("fit")],
                    format!("the mesh is flat along the up axis {up}, so it has no height to fit; choose another up axis (`--up`, `camera.up`) or drop `fit`"),
                )
            })?,
            None => Mat4::IDENTITY,
        };
        let original: Vec<String> = items
            .iter()
            .flat_map(|(_, _, d)| d.parts.iter().map(|p| p.name.clone()))
            .collect();
        for old in m.parts.keys() {
            if !original.contains(old) {
                return Err(scene.error(
                    &[Seg::Key("mesh"), Seg::Index(i), Seg::Key("parts")],
                    format!(
                        "the mesh has no part `{old}` to rename; its parts are: {}",
                        original.join(", ")
                    ),
                ));
            }
        }
        for (name, local, mut data) in items {
            for part in &mut data.parts {
                if let Some(new) = m.parts.get(&part.name) {
                    part.name = new.clone();
                }
            }
            let name = m.name.clone().unwrap_or(name);
            let model = transform * fit * local;
            check_placement(scene, i, &name, &model, &data)?;
            placed.push((name, model, data));
        }
    }
    let surface = Surface::assemble(placed);
    if surface.parts.len() > MAX_PARTS {
        return Err(scene.error(
            &[Seg::Key("mesh")],
            format!(
                "the model has {} parts, more than the {MAX_PARTS} a scene can paint; merge groups in the mesh file",
                surface.parts.len()
            ),
        ));
    }
    let (lo, hi) = surface.bounds();
    if (hi - lo).max_element() <= 0.0 {
        return Err(scene.error(
            &[Seg::Key("mesh")],
            "the placed model has no size: all its vertices are at one point",
        ));
    }
    Ok((surface, up))
}

/// Refuses a placement that makes a mesh non-finite, flat or lost in f32 rounding. The map is
/// affine, so the images of the bounding box's corners bound those of all vertices.
fn check_placement(scene: &Scene, i: usize, name: &str, model: &Mat4, data: &MeshData) -> Result<()> {
    let at = [Seg::Key("mesh"), Seg::Index(i)];
    let (lo, hi) = geometry::bounds(&data.positions);
    let corners: Vec<Vec3> = (0..8)
        .map(|k| {
            let pick = |bit: usize, a: f32, b: f32| if k & bit == 0 { a } else { b };
            model.transform_point3(Vec3::new(pick(1, lo.x, hi.x), pick(2, lo.y, hi.y), pick(4, lo.z, hi.z)))
        })
        .collect();
    let (plo, phi) = geometry::bounds(&corners);
    if !model.is_finite() || !plo.is_finite() || !phi.is_finite() {
        return Err(scene.error(
            &at,
            format!("placing mesh `{name}` (its translate, rotate, scale and fit) gives non-finite coordinates"),
        ));
    }
    let extent = (phi - plo).max_element();
    let reach = plo.abs().max(phi.abs()).max_element();
    if reach > MAX_COORDINATE {
        return Err(scene.error(
            &at,
            format!(
                "placing mesh `{name}` puts it {reach:.3e} from the origin, beyond the {MAX_COORDINATE:.0e} units the renderer works in (areas and the BVH overflow f32); check its scale, fit and translate"
            ),
        ));
    }
    // f32 resolves about 1e-7 of a coordinate: below 1e-5 of it a mesh collapses to a few points.
    if (hi - lo).max_element() > 0.0 && !(extent > 1e-5 * reach && extent > 1e-30) {
        return Err(scene.error(
            &at,
            format!(
                "placing mesh `{name}` leaves it {extent:.3e} across at {reach:.3e} from the origin, too small for f32 coordinates to hold its shape; check its scale, fit and translate"
            ),
        ));
    }
    if model.determinant().abs() <= f32::MIN_POSITIVE {
        return Err(scene.error(
            &at,
            format!("placing mesh `{name}` flattens it: its transform is singular (scale 0 along some axis)"),
        ));
    }
    Ok(())
}

/// Guesses the up axis of meshes that do not say: +Y (glTF's rule and most OBJ exporters') unless
/// the model is clearly tallest along Z.
fn detect_up<'a>(items: impl Iterator<Item = &'a (String, Mat4, MeshData)>) -> Vec3 {
    let points: Vec<Vec3> = items
        .flat_map(|(_, m, d)| d.positions.iter().map(move |p| m.transform_point3(*p)))
        .collect();
    let (lo, hi) = geometry::bounds(&points);
    let e = hi - lo;
    if e.z > 1.25 * e.y && e.z >= e.x {
        Vec3::Z
    } else {
        Vec3::Y
    }
}

/// Scales and centres a mesh so its extent along `up` is `height`, its centre at the origin;
/// `None` when the mesh is flat along `up` (under 1e-9 of its largest extent: zero but for rounding).
fn fit_matrix(items: &[(String, Mat4, MeshData)], up: Vec3, height: f32) -> Option<Mat4> {
    let points: Vec<Vec3> = items
        .iter()
        .flat_map(|(_, m, d)| d.positions.iter().map(move |p| m.transform_point3(*p)))
        .collect();
    let (lo, hi) = geometry::bounds(&points);
    let extent = (hi - lo).dot(up).abs();
    (extent > 1e-9 * (hi - lo).max_element() && extent > 0.0)
        .then(|| Mat4::from_scale(Vec3::splat(height / extent)) * Mat4::from_translation(-0.5 * (lo + hi)))
}
