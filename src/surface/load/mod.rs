//! Mesh loaders: OBJ (tobj), glTF 2.0 / GLB (gltf) and the built-in procedural head, all into `MeshData`.
//!
//! `obj` and the `gltf_*` modules read the two formats; this module picks one by the file's
//! extension and holds the checks both share.

mod gltf_accessor;
mod gltf_data;
mod gltf_scene;
mod obj;

use std::path::Path;

use glam::{Mat4, Vec3};

use crate::error::{Error, Result};
use crate::surface::geometry::{MeshData, Part, Vertices};
use crate::surface::head;
pub use gltf_scene::load_gltf;
pub use obj::load_obj;

/// Neutral clay for meshes that bring no colour of their own.
pub(crate) const CLAY: Vec3 = Vec3::new(0.55, 0.42, 0.33);

/// The most triangles one mesh file may place, counted before any is read: the largest real head
/// we test has 1.75M, and a 200x repeated primitive on 100 nodes (79M) aborted allocating.
pub const MAX_TRIANGLES: u64 = 20_000_000;

/// Refuses `count` triangles when they are over `MAX_TRIANGLES`.
fn check_triangle_budget(path: &Path, count: u64) -> Result<()> {
    if count > MAX_TRIANGLES {
        return Err(Error::mesh(
            path,
            format!("the file places {count} triangles: the limit is {MAX_TRIANGLES}"),
        ));
    }
    Ok(())
}

/// A text file's content without the UTF-8 byte order mark that Windows exporters write.
fn strip_bom(text: &str) -> &str {
    text.strip_prefix('\u{FEFF}').unwrap_or(text)
}

/// Loads a mesh file by its extension. Each returned item is one placed object: its name,
/// its model matrix within the file (glTF node transforms; identity for OBJ) and its data.
pub fn load_mesh_file(path: &Path) -> Result<Vec<(String, Mat4, MeshData)>> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase();
    let items = match ext.as_str() {
        "obj" => vec![(stem(path), Mat4::IDENTITY, load_obj(path)?)],
        "gltf" | "glb" => load_gltf(path)?,
        _ => {
            let found = match ext.as_str() {
                "" => "a file without an extension".to_string(),
                ext => format!("`.{ext}`"),
            };
            return Err(Error::mesh(
                path,
                format!("unsupported mesh format {found}: supported formats are .obj, .gltf and .glb"),
            ));
        }
    };
    let triangles: usize = items.iter().map(|(_, _, m)| m.triangles.len()).sum();
    if triangles == 0 {
        return Err(Error::mesh(path, "the mesh has no (non-degenerate) triangles"));
    }
    Ok(items)
}

fn stem(path: &Path) -> String {
    path.file_stem().and_then(|s| s.to_str()).unwrap_or("mesh").to_string()
}

/// The built-in head: one object, one part per SDF piece (skin, eyes, hair, beard, eyebrows).
pub fn builtin_head(cell: f32) -> MeshData {
    let pieces = head::build_head(cell);
    let parts = pieces
        .iter()
        .map(|p| Part {
            name: p.name.to_string(),
            base_color: p.base_color,
            texture: None,
        })
        .collect();
    let mut data = MeshData::new(parts);
    for (i, piece) in pieces.iter().enumerate() {
        let m = &piece.mesh;
        let vertices = Vertices {
            normals: Some(&m.normals),
            colors: piece.colors.as_deref(),
            ..Vertices::new(&m.positions)
        };
        data.append(i as u32, vertices, m.triangles.iter().copied());
    }
    data
}
