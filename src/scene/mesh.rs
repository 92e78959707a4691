//! A `[[mesh]]`: a mesh file or a built-in model, typed, with its placement; read from the keys as
//! written and refused, at its table, unless it names exactly one model.

use std::collections::BTreeMap;

use serde::{Deserialize, Deserializer, Serialize};

use super::schema::{one, table_via, vec3};
use crate::vocab::Builtin;

/// Where a mesh's triangles come from.
#[derive(Debug, Clone)]
pub enum MeshSource {
    /// A mesh file (.obj, .gltf, .glb), relative to the scene file (`path`).
    Path(String),
    /// A model built into the program (`builtin = "head"`).
    Builtin(Builtin),
}

/// One mesh placed in the scene.
#[derive(Debug, Clone, Serialize)]
#[serde(into = "MeshFields")]
pub struct MeshSpec {
    /// The mesh file or the built-in model.
    pub source: MeshSource,
    /// Object name (default: the file stem or the built-in's name).
    pub name: Option<String>,
    /// Translation, applied after the scale and the rotation.
    pub translate: [f32; 3],
    /// Rotation in degrees about x, then y, then z.
    pub rotate: [f32; 3],
    /// Uniform scale, applied first.
    pub scale: f32,
    /// Scale the mesh so its height along the up axis is this many world units, centred at the
    /// origin, before the transform above (bare meshes are fitted to a head's 0.25 m).
    pub fit: Option<f32>,
    /// Renames parts: `{ "Hose_low" = "hose" }`. Parts with the same name are painted as one.
    pub parts: BTreeMap<String, String>,
}

impl MeshSpec {
    /// The mesh file, when the mesh is one.
    pub fn path(&self) -> Option<&str> {
        match &self.source {
            MeshSource::Path(path) => Some(path),
            MeshSource::Builtin(_) => None,
        }
    }
}

/// A `[[mesh]]`'s keys as written: `path` or `builtin`, exactly one given.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct MeshFields {
    path: Option<String>,
    builtin: Option<Builtin>,
    name: Option<String>,
    #[serde(default, deserialize_with = "vec3::exact")]
    translate: [f32; 3],
    #[serde(default, deserialize_with = "vec3::exact")]
    rotate: [f32; 3],
    #[serde(default = "one")]
    scale: f32,
    fit: Option<f32>,
    #[serde(default)]
    parts: BTreeMap<String, String>,
}

impl TryFrom<MeshFields> for MeshSpec {
    type Error = String;

    fn try_from(m: MeshFields) -> Result<Self, String> {
        let source = match (m.path, m.builtin) {
            (Some(path), None) => MeshSource::Path(path),
            (None, Some(builtin)) => MeshSource::Builtin(builtin),
            _ => return Err("a [[mesh]] needs exactly one of `path` or `builtin`".into()),
        };
        Ok(MeshSpec {
            source,
            name: m.name,
            translate: m.translate,
            rotate: m.rotate,
            scale: m.scale,
            fit: m.fit,
            parts: m.parts,
        })
    }
}

impl From<MeshSpec> for MeshFields {
    fn from(m: MeshSpec) -> Self {
        let (path, builtin) = match m.source {
            MeshSource::Path(path) => (Some(path), None),
            MeshSource::Builtin(builtin) => (None, Some(builtin)),
        };
        MeshFields {
            path,
            builtin,
            name: m.name,
            translate: m.translate,
            rotate: m.rotate,
            scale: m.scale,
            fit: m.fit,
            parts: m.parts,
        }
    }
}

impl<'de> Deserialize<'de> for MeshSpec {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        table_via::<D, MeshFields, _>(d, "a [[mesh]] table")
    }
}
