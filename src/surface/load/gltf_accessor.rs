//! The accessors a glTF primitive's vertex data comes through, checked against what the
//! loader reads from them.

use std::path::Path;

use gltf::accessor::{DataType, Dimensions};

use super::gltf_scene::accessor_label;
use crate::error::{Error, Result};

/// What an accessor the loader reads must be: its element shapes and component types, and
/// whether integer components must be normalized (UVs and colours in [0, 1]).
pub(super) struct Rule {
    dimensions: &'static [Dimensions],
    components: &'static [DataType],
    normalized_integers: bool,
}

pub(super) const POSITION: Rule = Rule {
    dimensions: &[Dimensions::Vec3],
    components: &[DataType::F32],
    normalized_integers: false,
};
pub(super) const NORMAL: Rule = POSITION;
pub(super) const TEXCOORD: Rule = Rule {
    dimensions: &[Dimensions::Vec2],
    components: &[DataType::F32, DataType::U8, DataType::U16],
    normalized_integers: true,
};
pub(super) const COLOR: Rule = Rule {
    dimensions: &[Dimensions::Vec3, Dimensions::Vec4],
    components: &[DataType::F32, DataType::U8, DataType::U16],
    normalized_integers: true,
};
pub(super) const INDICES: Rule = Rule {
    dimensions: &[Dimensions::Scalar],
    components: &[DataType::U8, DataType::U16, DataType::U32],
    normalized_integers: false,
};

/// Refuses an accessor the reader would misread or panic on (float indices hit an
/// `unreachable!` in the crate) or read past its view (the crate then silently returns nothing).
pub(super) fn check_accessor(path: &Path, a: &gltf::Accessor, what: &str, rule: &Rule) -> Result<()> {
    let label = format!("{}, {what},", accessor_label(a));
    let fail = |message: String| Err(Error::mesh(path, format!("{label} {message}")));
    if a.sparse().is_some() {
        return fail("is sparse: sparse accessors are not supported".into());
    }
    let names = |d: &[Dimensions]| d.iter().map(|d| dimensions_name(*d)).collect::<Vec<_>>().join(" or ");
    if !rule.dimensions.contains(&a.dimensions()) {
        return fail(format!(
            "is {}: expected {}",
            dimensions_name(a.dimensions()),
            names(rule.dimensions)
        ));
    }
    if !rule.components.contains(&a.data_type()) {
        let list: Vec<String> = rule.components.iter().map(|c| component_name(*c)).collect();
        return fail(format!(
            "has {} components: expected {}",
            component_name(a.data_type()),
            list.join(", ")
        ));
    }
    if rule.normalized_integers && a.data_type() != DataType::F32 && !a.normalized() {
        return fail(format!(
            "has {} components that are not normalized: expected normalized",
            component_name(a.data_type())
        ));
    }
    if a.count() == 0 {
        return fail("has count 0: expected at least 1".into());
    }
    let Some(view) = a.view() else {
        return fail("has no bufferView".into());
    };
    let size = a.size();
    let stride = view.stride().unwrap_or(size);
    if stride < size {
        return fail(format!(
            "has {size}-byte elements, but buffer view {} strides {stride} bytes",
            view.index()
        ));
    }
    let end = (a.count() - 1)
        .checked_mul(stride)
        .and_then(|n| n.checked_add(a.offset()))
        .and_then(|n| n.checked_add(size));
    if end.is_none_or(|end| end > view.length()) {
        return fail(format!(
            "has {} elements of {size} bytes (stride {stride}) from byte {}, beyond the {} bytes of buffer view {}",
            a.count(),
            a.offset(),
            view.length(),
            view.index()
        ));
    }
    Ok(())
}

fn dimensions_name(d: Dimensions) -> &'static str {
    match d {
        Dimensions::Scalar => "SCALAR",
        Dimensions::Vec2 => "VEC2",
        Dimensions::Vec3 => "VEC3",
        Dimensions::Vec4 => "VEC4",
        Dimensions::Mat2 => "MAT2",
        Dimensions::Mat3 => "MAT3",
        Dimensions::Mat4 => "MAT4",
    }
}

fn component_name(c: DataType) -> String {
    match c {
        DataType::F32 => "float".to_string(),
        other => format!("{other:?}").to_lowercase(),
    }
}

pub(super) fn semantic_name(s: &gltf::Semantic) -> String {
    match s {
        gltf::Semantic::Normals => "NORMAL".into(),
        gltf::Semantic::TexCoords(i) => format!("TEXCOORD_{i}"),
        gltf::Semantic::Colors(i) => format!("COLOR_{i}"),
        other => format!("{other:?}"),
    }
}
