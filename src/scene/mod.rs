//! Scene files: TOML → `SceneFile`, checked key by key, with `--set` overrides; every error names file, line and key.

use std::path::{Path, PathBuf};

mod bare;
mod checks;
mod guide;
mod layer;
mod layer_checks;
mod lights;
mod location;
mod mesh;
mod overrides;
mod schema;
mod select;
mod shader;
mod spans;

pub use bare::{MESH_FIT_HEIGHT, default_layers};
pub use checks::{FPS, IMAGE_SIDES, MAX_FRAMES};
pub use guide::{GuideShapeSpec, GuideSpec};
pub use layer::{LayerSpec, MixSpec};
pub use lights::{EnvironmentSpec, LightSpec, preset, preset_toml};
pub use mesh::{MeshSource, MeshSpec};
pub use overrides::Overrides;
pub use schema::{CameraSpec, CanvasSpec, LightingSpec, SceneFile, TurntableSpec};
pub use select::{BoxSpec, DensitySpec, MaskSelector, MaskSpec, PlaneSpec, RegionShape, SphereSpec};
pub use shader::ShaderSpec;

use serde::Deserialize;

use crate::error::{Error, Result};

/// A scene as loaded: its file (for resolving relative paths and locating errors), its text, and
/// which keys the command line overrode.
#[derive(Debug, Clone)]
pub struct Scene {
    /// The scene as read, with the command line's overrides applied.
    pub file: SceneFile,
    /// The scene file's path (`None` for a scene built in code, e.g. for a bare mesh).
    pub path: Option<PathBuf>,
    source: String,
    /// Where each key of `source` is, for errors.
    spans: spans::Spans,
    /// Key paths the command line set (`layer.2.size`), each with the `--set` or flag that did,
    /// in the order applied: errors at these keys name the option, not a line of the file.
    origins: Vec<(String, String)>,
}

/// What the CLI's INPUT is, by its extension (any case).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Input {
    /// A scene file (`.toml`).
    Scene,
    /// A bare mesh (`.obj`, `.gltf`, `.glb`).
    Mesh,
}

impl Input {
    /// The kind of `path`; any other extension (or none) is refused by name, never parsed as TOML.
    pub fn of(path: &Path) -> Result<Input> {
        let ext = path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
        match ext.as_deref() {
            Some("toml") => Ok(Input::Scene),
            Some("obj" | "gltf" | "glb") => Ok(Input::Mesh),
            other => Err(Error::Usage(format!(
                "{}: {}: expected a scene file (.toml) or a mesh (.obj, .gltf, .glb)",
                path.display(),
                match other {
                    Some(e) => format!("unsupported format `.{e}`"),
                    None => "no extension to tell its format".into(),
                }
            ))),
        }
    }
}

impl Scene {
    /// Reads, parses and checks a scene file, then applies `--set KEY=VALUE` overrides.
    pub fn load(path: &Path, sets: &[String]) -> Result<Scene> {
        Scene::load_with(path, &Overrides::sets(sets))
    }

    /// Reads and parses a scene file, applies the command line's overrides, and checks the result.
    pub fn load_with(path: &Path, overrides: &Overrides) -> Result<Scene> {
        let source = crate::input::read_text(path, crate::input::MAX_TEXT_BYTES).map_err(|e| Error::io(path, e))?;
        let mut scene = Scene::parse(&source, Some(path))?;
        scene.apply(overrides)?;
        scene.check()?;
        Ok(scene)
    }

    /// Parses scene text; `path` names the file in errors.
    pub fn parse(source: &str, path: Option<&Path>) -> Result<Scene> {
        let (doc, errors) = toml::de::DeTable::parse_recoverable(source);
        // A syntax error is placed in the document as far as it parsed.
        let spans = spans::Spans::of(doc.get_ref(), source);
        if let Some(e) = errors.first() {
            return Err(location::parse_error(e, source, path, &spans));
        }
        let file = SceneFile::deserialize(toml::de::Deserializer::from(doc))
            .map_err(|e| location::parse_error(&e, source, path, &spans))?;
        Ok(Scene {
            file,
            path: path.map(Path::to_path_buf),
            source: source.to_string(),
            spans,
            origins: Vec::new(),
        })
    }

    /// The scene file's text as read (empty for a scene built in code).
    pub fn source(&self) -> &str {
        &self.source
    }

    /// Directory relative paths are resolved against.
    pub fn base_dir(&self) -> PathBuf {
        self.path
            .as_ref()
            .and_then(|p| p.parent())
            .map(Path::to_path_buf)
            .unwrap_or_else(|| PathBuf::from("."))
    }

    /// Resolves a path written in the scene.
    pub fn resolve(&self, relative: &str) -> PathBuf {
        self.base_dir().join(relative)
    }

    /// An error at a key of this scene.
    pub fn error(&self, at: &[Seg], message: impl Into<String>) -> Error {
        Error::Scene {
            location: self.locate(at),
            message: message.into(),
        }
    }
}

/// A step in a key path, for locating errors.
#[derive(Debug, Clone, Copy)]
pub enum Seg {
    /// A table key.
    Key(&'static str),
    /// An entry of an array of tables.
    Index(usize),
}

/// `layer.2.size` for `[Key("layer"), Index(2), Key("size")]`: how overridden keys are remembered.
fn key_path(at: &[Seg]) -> String {
    let segs: Vec<String> = at
        .iter()
        .map(|s| match s {
            Seg::Key(k) => k.to_string(),
            Seg::Index(i) => i.to_string(),
        })
        .collect();
    segs.join(".")
}

/// The key an error is about, as its message names it: `size`, or `curve[2]` for an element.
fn key_name(at: &[Seg]) -> String {
    match at {
        [.., Seg::Key(k), Seg::Index(i)] => format!("{k}[{i}]"),
        [.., Seg::Key(k)] => k.to_string(),
        _ => "value".into(),
    }
}
