//! glTF 2.0 / GLB through gltf: the default scene's node tree and transforms, and each
//! primitive's vertex data into `MeshData`.

use std::path::Path;
use std::sync::Arc;

use glam::{Mat4, Vec2, Vec3, Vec4};

use super::check_triangle_budget;
use super::gltf_accessor::{COLOR, INDICES, NORMAL, POSITION, TEXCOORD, check_accessor, semantic_name};
use super::gltf_data::{check_json, load_buffers, load_images, split_glb};
use crate::error::{Error, Result};
use crate::surface::geometry::{MeshData, Part, Texture, Vertices};

/// glTF 2.0: every node of the default scene with its world transform; each primitive is a part
/// named after its mesh (or `mesh/material` when a mesh has several primitives).
///
/// Everything the reader relies on is checked before it is used, as the gltf crate trusts the
/// file: the asset version, the GLB container, each buffer's data against its byteLength, each
/// view inside its buffer, each accessor read (type, component, count inside its view), the node
/// tree (a cycle would recurse forever) and each node's transform.
pub fn load_gltf(path: &Path) -> Result<Vec<(String, Mat4, MeshData)>> {
    let bytes = crate::input::read(path, u64::MAX).map_err(|e| Error::io(path, e))?;
    let (json, blob) = split_glb(path, &bytes)?;
    check_json(path, json)?;
    let doc = gltf::Gltf::from_slice(json)
        .map_err(|e| Error::mesh(path, format!("glTF: {e}")))?
        .document;
    let base = path.parent().unwrap_or(Path::new("."));
    let buffers = load_buffers(path, base, &doc, blob)?;
    for view in doc.views() {
        let buffer = view.buffer();
        let end = view.offset().checked_add(view.length());
        if end.is_none_or(|end| end > buffer.length()) {
            return Err(Error::mesh(
                path,
                format!(
                    "buffer view {} (bytes {} to {}) runs past the end of buffer {} ({} bytes)",
                    view.index(),
                    view.offset(),
                    end.map_or("beyond".to_string(), |e| e.to_string()),
                    buffer.index(),
                    buffer.length()
                ),
            ));
        }
    }
    let textures = load_images(path, base, &doc, &buffers)?;
    let scene = doc.default_scene().or_else(|| doc.scenes().next());
    let Some(scene) = scene else {
        return Err(Error::mesh(path, "glTF file has no scene"));
    };
    check_materials(path, &doc)?;
    let mut out = Vec::new();
    let nodes = scene_tree(path, &doc, &scene)?;
    count_scene_triangles(path, &nodes)?;
    let mut worlds: Vec<Mat4> = Vec::with_capacity(nodes.len());
    for (node, parent) in &nodes {
        let local = node_matrix(path, node)?;
        let world = parent.map_or(Mat4::IDENTITY, |p| worlds[p]) * local;
        worlds.push(world);
        let Some(mesh) = node.mesh() else { continue };
        check_world(path, node, local, world)?;
        let data = load_gltf_mesh(path, &mesh, &buffers, &textures)?;
        if data.positions.iter().any(|p| !world.transform_point3(*p).is_finite()) {
            return Err(Error::mesh(
                path,
                format!(
                    "{}: its transform takes {} beyond the f32 range",
                    node_label(node),
                    mesh_label(&mesh)
                ),
            ));
        }
        if !data.triangles.is_empty() {
            out.push((mesh_name(&mesh), world, data));
        }
    }
    Ok(out)
}

/// The triangles a primitive makes from its index (or vertex) count, by its mode; `None` for
/// points and lines, which are skipped.
fn primitive_triangles(prim: &gltf::Primitive) -> Option<u64> {
    use gltf::mesh::Mode;
    let count = prim
        .indices()
        .or_else(|| prim.get(&gltf::Semantic::Positions))
        .map_or(0, |a| a.count() as u64);
    match prim.mode() {
        Mode::Triangles => Some(count / 3),
        Mode::TriangleStrip | Mode::TriangleFan => Some(count.saturating_sub(2)),
        _ => None,
    }
}

fn mode_name(mode: gltf::mesh::Mode) -> &'static str {
    use gltf::mesh::Mode;
    match mode {
        Mode::Points => "POINTS",
        Mode::Lines => "LINES",
        Mode::LineLoop => "LINE_LOOP",
        Mode::LineStrip => "LINE_STRIP",
        Mode::Triangles => "TRIANGLES",
        Mode::TriangleStrip => "TRIANGLE_STRIP",
        Mode::TriangleFan => "TRIANGLE_FAN",
    }
}

/// Counts the triangles the scene's mesh nodes place, from the accessor counts alone, and refuses
/// over `MAX_TRIANGLES` before any primitive is read; a scene of points and lines only is refused
/// naming the modes it has.
fn count_scene_triangles(path: &Path, nodes: &[(gltf::Node, Option<usize>)]) -> Result<()> {
    let mut triangles = 0u64;
    let mut has_triangle_primitive = false;
    let mut skipped: Vec<&str> = Vec::new();
    for prim in nodes.iter().filter_map(|(n, _)| n.mesh()).flat_map(|m| m.primitives()) {
        match primitive_triangles(&prim) {
            Some(n) => {
                has_triangle_primitive = true;
                triangles = triangles.saturating_add(n);
            }
            None => {
                let name = mode_name(prim.mode());
                if !skipped.contains(&name) {
                    skipped.push(name);
                }
            }
        }
    }
    if !has_triangle_primitive && !skipped.is_empty() {
        return Err(Error::mesh(
            path,
            format!(
                "the scene has only {} primitives: expected TRIANGLES, TRIANGLE_STRIP or TRIANGLE_FAN",
                skipped.join(", ")
            ),
        ));
    }
    check_triangle_budget(path, triangles)
}

/// Every material's base colour factor is finite and not negative; above 1 is clamped where it
/// is used, as exporters write such factors.
fn check_materials(path: &Path, doc: &gltf::Document) -> Result<()> {
    for material in doc.materials() {
        let f = material.pbr_metallic_roughness().base_color_factor();
        if f.iter().any(|x| !x.is_finite() || *x < 0.0) {
            let label = format!(
                "material {}{}",
                material.index().map_or("(default)".to_string(), |i| i.to_string()),
                quoted_name(material.name())
            );
            return Err(Error::mesh(
                path,
                format!(
                    "{label}: baseColorFactor is {f:?}: expected finite values, 0..1 per channel (f32 reaches about 3.4e38)"
                ),
            ));
        }
    }
    Ok(())
}

/// The nodes of `scene` depth first, each with the position of its parent in the list. glTF nodes
/// form strict trees: a node met twice (its own ancestor, or the child of two parents) is refused,
/// as following it would recurse without end or paint the subtree twice.
fn scene_tree<'a>(
    path: &Path,
    doc: &'a gltf::Document,
    scene: &gltf::Scene<'a>,
) -> Result<Vec<(gltf::Node<'a>, Option<usize>)>> {
    // Where each node sits in the output once visited.
    let mut slot: Vec<Option<usize>> = vec![None; doc.nodes().len()];
    let mut out: Vec<(gltf::Node, Option<usize>)> = Vec::new();
    let mut stack: Vec<(gltf::Node, Option<usize>)> = scene.nodes().map(|n| (n, None)).collect();
    stack.reverse();
    while let Some((node, parent)) = stack.pop() {
        if let Some(first) = slot[node.index()] {
            let ancestors = std::iter::successors(parent, |&p| out[p].1).map(|p| out[p].0.index());
            let chain: Vec<usize> = ancestors.collect();
            let message = match chain.iter().position(|&a| a == node.index()) {
                Some(k) => {
                    let mut cycle: Vec<String> = chain[..=k]
                        .iter()
                        .rev()
                        .chain([&node.index()])
                        .map(usize::to_string)
                        .collect();
                    // A long cycle keeps its ends, so the message stays one readable line.
                    if cycle.len() > 8 {
                        let hidden = cycle.len() - 6;
                        cycle.splice(3..cycle.len() - 3, [format!("({hidden} more)")]);
                    }
                    format!(
                        "{} is its own ancestor (nodes {}): node children must form trees",
                        node_label(&node),
                        cycle.join(" → ")
                    )
                }
                None => {
                    let parent_of = |p: Option<usize>| p.map_or("the scene".to_string(), |p| node_label(&out[p].0));
                    format!(
                        "{} is reached twice, from {} and from {}: a glTF node has one parent",
                        node_label(&node),
                        parent_of(out[first].1),
                        parent_of(parent)
                    )
                }
            };
            return Err(Error::mesh(path, message));
        }
        slot[node.index()] = Some(out.len());
        let here = Some(out.len());
        let children: Vec<_> = node.children().collect();
        stack.extend(children.into_iter().rev().map(|c| (c, here)));
        out.push((node, parent));
    }
    Ok(out)
}

/// How far from 1 a node rotation's length may be. Exporters write unit quaternions to about 1e-7;
/// a zero or scaled quaternion would make the crate's rotation matrix a shear or identity.
const MAX_QUATERNION_ERROR: f32 = 1e-3;

/// A node's own transform, finite and affine (1e39 in the file is infinite as an f32).
fn node_matrix(path: &Path, node: &gltf::Node) -> Result<Mat4> {
    let transform = node.transform();
    let finite = match &transform {
        gltf::scene::Transform::Matrix { matrix } => matrix.iter().flatten().all(|x| x.is_finite()),
        gltf::scene::Transform::Decomposed {
            translation,
            rotation,
            scale,
        } => translation.iter().chain(rotation).chain(scale).all(|x| x.is_finite()),
    };
    if !finite {
        return Err(Error::mesh(
            path,
            format!(
                "{}: its transform has a non-finite value (f32 reaches about 3.4e38)",
                node_label(node)
            ),
        ));
    }
    if let gltf::scene::Transform::Decomposed { rotation, .. } = &transform {
        let length = Vec4::from(*rotation).length();
        if (length - 1.0).abs() > MAX_QUATERNION_ERROR {
            return Err(Error::mesh(
                path,
                format!(
                    "{}: its rotation {rotation:?} has length {length}: expected a unit quaternion",
                    node_label(node)
                ),
            ));
        }
    }
    let m = Mat4::from_cols_array_2d(&transform.matrix());
    if m.row(3) != Vec4::W {
        return Err(Error::mesh(
            path,
            format!(
                "{}: its matrix's last row is {}, expected [0, 0, 0, 1]",
                node_label(node),
                m.row(3)
            ),
        ));
    }
    Ok(m)
}

/// Flatness below which a world transform counts as singular: the determinant relative to the
/// cube of the longest axis. f32 positions keep about 7 digits, so 1e-9 is flat to any mesh.
const MIN_FLATNESS: f64 = 1e-9;

/// A mesh node's world transform must be finite and keep three dimensions.
fn check_world(path: &Path, node: &gltf::Node, local: Mat4, world: Mat4) -> Result<()> {
    let whose = |m: Mat4| {
        let m = m.as_dmat4();
        let axes = [m.x_axis, m.y_axis, m.z_axis].map(|a| a.truncate().length());
        let longest = axes.into_iter().fold(0.0, f64::max);
        (glam::DMat3::from_mat4(m).determinant().abs() / longest.powi(3), longest)
    };
    let own = if whose(local).0 >= MIN_FLATNESS {
        "through its ancestors, "
    } else {
        ""
    };
    let (flatness, longest) = whose(world);
    if !world.is_finite() {
        return Err(Error::mesh(
            path,
            format!("{}: {own}its world transform overflows f32", node_label(node)),
        ));
    }
    if flatness.is_nan() || flatness < MIN_FLATNESS {
        let what = if longest == 0.0 {
            "scales to zero".to_string()
        } else {
            format!("is singular (flatness {flatness:.1e})")
        };
        return Err(Error::mesh(
            path,
            format!(
                "{}: {own}its world transform {what}: expected a transform that keeps three dimensions",
                node_label(node)
            ),
        ));
    }
    Ok(())
}

/// One glTF mesh as a `MeshData`, every accessor checked before the reader touches it.
fn load_gltf_mesh(
    path: &Path,
    mesh: &gltf::Mesh,
    buffers: &[gltf::buffer::Data],
    textures: &[Option<Arc<Texture>>],
) -> Result<MeshData> {
    let mesh_name = mesh_name(mesh);
    let several = mesh.primitives().len() > 1;
    let mut data = MeshData::new(Vec::new());
    for (k, prim) in mesh.primitives().enumerate() {
        if primitive_triangles(&prim).is_none() {
            continue;
        }
        let at = format!("{} primitive {k}", mesh_label(mesh));
        let Some(position) = prim.get(&gltf::Semantic::Positions) else {
            return Err(Error::mesh(path, format!("{at} has no POSITION")));
        };
        let vertices = position.count();
        check_accessor(path, &position, &format!("the POSITION of {at}"), &POSITION)?;
        let optional = [
            (gltf::Semantic::Normals, &NORMAL),
            (gltf::Semantic::TexCoords(0), &TEXCOORD),
            (gltf::Semantic::Colors(0), &COLOR),
        ];
        for (semantic, rule) in optional {
            let Some(a) = prim.get(&semantic) else { continue };
            let what = format!("the {} of {at}", semantic_name(&semantic));
            check_accessor(path, &a, &what, rule)?;
            if a.count() != vertices {
                return Err(Error::mesh(
                    path,
                    format!(
                        "{}, {what}, has {} elements, but POSITION has {vertices}",
                        accessor_label(&a),
                        a.count()
                    ),
                ));
            }
        }
        let index_count = match prim.indices() {
            Some(a) => {
                check_accessor(path, &a, &format!("the indices of {at}"), &INDICES)?;
                a.count()
            }
            None => vertices,
        };
        let mode = prim.mode();
        if mode == gltf::mesh::Mode::Triangles && index_count % 3 != 0 {
            return Err(Error::mesh(
                path,
                format!("{at} has {index_count} vertex indices: triangles need a multiple of 3"),
            ));
        }
        if index_count < 3 {
            return Err(Error::mesh(
                path,
                format!(
                    "{at} has {index_count} vertex indices: a {} needs at least 3",
                    mode_name(mode)
                ),
            ));
        }
        // The accessors are checked, so the reader finds every one the primitive has.
        let reader = prim.reader(|b| buffers.get(b.index()).map(|d| &d.0[..]));
        let missing = |what: &str| Error::mesh(path, format!("{at}: its {what} cannot be read"));
        let positions: Vec<Vec3> = reader
            .read_positions()
            .ok_or_else(|| missing("POSITION"))?
            .map(Vec3::from)
            .collect();
        let normals: Option<Vec<Vec3>> = reader.read_normals().map(|n| n.map(Vec3::from).collect());
        let uvs: Option<Vec<Vec2>> = reader
            .read_tex_coords(0)
            .map(|t| t.into_f32().map(Vec2::from).collect());
        let colors: Option<Vec<Vec3>> = reader
            .read_colors(0)
            .map(|c| c.into_rgb_f32().map(Vec3::from).collect());
        let finite = [
            ("POSITION", positions.iter().all(|p| p.is_finite())),
            ("NORMAL", normals.iter().flatten().all(|n| n.is_finite())),
            ("TEXCOORD_0", uvs.iter().flatten().all(|t| t.is_finite())),
            ("COLOR_0", colors.iter().flatten().all(|c| c.is_finite())),
        ];
        if let Some((what, _)) = finite.iter().find(|(_, ok)| !ok) {
            return Err(Error::mesh(path, format!("{at}: its {what} has non-finite values")));
        }
        let indices: Vec<u32> = match prim.indices() {
            Some(_) => reader
                .read_indices()
                .ok_or_else(|| missing("indices"))?
                .into_u32()
                .collect(),
            None => (0..vertices as u32).collect(),
        };
        if let Some(bad) = indices.iter().find(|&&i| i as usize >= vertices) {
            return Err(Error::mesh(
                path,
                format!("{at}: index {bad} is out of range ({vertices} vertices)"),
            ));
        }
        let material = prim.material();
        let pbr = material.pbr_metallic_roughness();
        let f = pbr.base_color_factor();
        let texture = pbr
            .base_color_texture()
            .and_then(|info| textures.get(info.texture().source().index()).cloned().flatten());
        let name = if several {
            let m = material.name().map(str::to_string).unwrap_or_else(|| k.to_string());
            format!("{mesh_name}/{m}")
        } else {
            mesh_name.clone()
        };
        data.parts.push(Part {
            name,
            base_color: Vec3::new(f[0], f[1], f[2]).min(Vec3::ONE),
            texture,
        });
        let part = (data.parts.len() - 1) as u32;
        let tris: Vec<[u32; 3]> = match mode {
            // Strip triangle i is (i, i+1, i+2), odd ones flipped to keep the winding.
            gltf::mesh::Mode::TriangleStrip => indices
                .windows(3)
                .enumerate()
                .map(|(i, w)| {
                    if i % 2 == 0 {
                        [w[0], w[1], w[2]]
                    } else {
                        [w[1], w[0], w[2]]
                    }
                })
                .collect(),
            gltf::mesh::Mode::TriangleFan => indices.windows(2).skip(1).map(|w| [indices[0], w[0], w[1]]).collect(),
            _ => indices.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect(),
        };
        let vertices = Vertices {
            positions: &positions,
            normals: normals.as_deref(),
            uvs: uvs.as_deref(),
            colors: colors.as_deref(),
        };
        data.append(part, vertices, tris);
    }
    data.orient_outward();
    Ok(data)
}

pub(super) fn quoted_name(name: Option<&str>) -> String {
    name.map_or(String::new(), |n| format!(" (`{n}`)"))
}

pub(super) fn accessor_label(a: &gltf::Accessor) -> String {
    format!("accessor {}{}", a.index(), quoted_name(a.name()))
}

fn node_label(n: &gltf::Node) -> String {
    format!("node {}{}", n.index(), quoted_name(n.name()))
}

fn mesh_label(m: &gltf::Mesh) -> String {
    format!("mesh {}{}", m.index(), quoted_name(m.name()))
}

fn mesh_name(m: &gltf::Mesh) -> String {
    m.name()
        .map(str::to_string)
        .unwrap_or_else(|| format!("mesh{}", m.index()))
}
