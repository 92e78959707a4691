//! The files of a glTF: the GLB container, the JSON checks the crate does not make, and the
//! buffers and images it names.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use super::gltf_scene::quoted_name;
use crate::error::{Error, Result};
use crate::surface::geometry::Texture;

/// Splits a GLB into its JSON and binary chunk after checking the container; any other file is
/// all JSON. The crate would read a truncated GLB as "failed to fill whole buffer".
pub(super) fn split_glb<'a>(path: &Path, bytes: &'a [u8]) -> Result<(&'a [u8], Option<Vec<u8>>)> {
    if !bytes.starts_with(b"glTF") {
        return Ok((bytes, None));
    }
    let word = |at: usize| {
        bytes
            .get(at..at + 4)
            .map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as usize)
    };
    let (Some(version), Some(length)) = (word(4), word(8)) else {
        return Err(Error::mesh(
            path,
            format!("truncated GLB: {} bytes, less than the 12-byte header", bytes.len()),
        ));
    };
    if version != 2 {
        return Err(Error::mesh(
            path,
            format!("GLB container version {version}: expected glTF 2.0 (version 2)"),
        ));
    }
    if length > bytes.len() {
        return Err(Error::mesh(
            path,
            format!(
                "truncated GLB: the header says {length} bytes, the file has {}",
                bytes.len()
            ),
        ));
    }
    let (mut json, mut bin, mut at) = (None, None, 12);
    while at < length {
        let (Some(size), Some(kind)) = (word(at), word(at + 4)) else {
            return Err(Error::mesh(
                path,
                format!("truncated GLB: a chunk header at byte {at} runs past the {length} bytes"),
            ));
        };
        let body = at + 8..at + 8 + size;
        if body.end > length {
            return Err(Error::mesh(
                path,
                format!(
                    "truncated GLB: the chunk at byte {at} says {size} bytes, {} remain",
                    length.saturating_sub(at + 8)
                ),
            ));
        }
        match kind {
            GLB_JSON if json.is_none() => json = Some(&bytes[body.clone()]),
            GLB_BIN if json.is_some() && bin.is_none() => bin = Some(bytes[body.clone()].to_vec()),
            _ if json.is_none() => {
                return Err(Error::mesh(path, "the first GLB chunk is not the JSON chunk"));
            }
            // Chunks of other types are for extensions; the spec says to skip them.
            _ => {}
        }
        at = body.end;
    }
    match json {
        Some(json) => Ok((json, bin)),
        None => Err(Error::mesh(path, "the GLB has no JSON chunk")),
    }
}

const GLB_JSON: usize = 0x4E4F_534A;
const GLB_BIN: usize = 0x004E_4942;

/// What the gltf crate needs before it parses and validates the JSON: glTF 2.0 (1.0 and assets
/// that need a newer glTF would fail the 2.0 schema with a less useful message), POSITION
/// accessor indices in range (its validation indexes the accessors with them and panics), an
/// image source for every image (the crate unwraps it) and nodes with a matrix or TRS, not both
/// (the crate silently uses the matrix).
pub(super) fn check_json(path: &Path, json: &[u8]) -> Result<()> {
    let root: gltf::json::Value =
        gltf::json::deserialize::from_slice(json).map_err(|e| Error::mesh(path, format!("glTF JSON: {e}")))?;
    let asset = &root["asset"];
    let version = asset["version"].as_str();
    if version.is_none_or(|v| v.split('.').next() != Some("2")) {
        let found = match (version, &asset["version"]) {
            (Some(v), _) => format!("`{v}`"),
            (None, gltf::json::Value::Null) => "missing".to_string(),
            (None, other) => format!("{other}, not a string"),
        };
        return Err(Error::mesh(
            path,
            format!("asset.version is {found}: expected glTF 2.0"),
        ));
    }
    if let Some(min) = asset["minVersion"].as_str().filter(|&m| m != "2.0") {
        return Err(Error::mesh(
            path,
            format!("asset.minVersion is `{min}`: expected glTF 2.0"),
        ));
    }
    let accessors = root["accessors"].as_array().map_or(0, Vec::len);
    let meshes = root["meshes"].as_array().into_iter().flatten().enumerate();
    for (m, mesh) in meshes {
        let primitives = mesh["primitives"].as_array().into_iter().flatten().enumerate();
        for (k, prim) in primitives {
            let position = prim["attributes"]["POSITION"].as_u64();
            if let Some(a) = position.filter(|&a| a >= accessors as u64) {
                return Err(Error::mesh(
                    path,
                    format!("mesh {m} primitive {k}: POSITION is accessor {a}, but there are {accessors} accessors"),
                ));
            }
        }
    }
    let images = root["images"].as_array().into_iter().flatten().enumerate();
    for (i, image) in images {
        if image.get("uri").is_none() && image.get("bufferView").is_none() {
            return Err(Error::mesh(
                path,
                format!(
                    "image {i}{} has neither `uri` nor `bufferView`: expected one of them",
                    quoted_name(image["name"].as_str())
                ),
            ));
        }
    }
    let nodes = root["nodes"].as_array().into_iter().flatten().enumerate();
    for (i, node) in nodes {
        let trs = ["translation", "rotation", "scale"]
            .into_iter()
            .find(|k| node.get(k).is_some());
        if let Some(trs) = trs.filter(|_| node.get("matrix").is_some()) {
            return Err(Error::mesh(
                path,
                format!(
                    "node {i}{} has both `matrix` and `{trs}`: glTF allows one or the other",
                    quoted_name(node["name"].as_str())
                ),
            ));
        }
    }
    Ok(())
}

/// Each buffer's bytes: the GLB binary chunk, a base64 `data:` URI or a file beside the glTF
/// (a regular file, read up to its byteLength: a URI can name anything, `/dev/zero` too).
pub(super) fn load_buffers(
    path: &Path,
    base: &Path,
    doc: &gltf::Document,
    mut blob: Option<Vec<u8>>,
) -> Result<Vec<gltf::buffer::Data>> {
    let mut out = Vec::new();
    for buffer in doc.buffers() {
        let label = format!("buffer {}{}", buffer.index(), quoted_name(buffer.name()));
        let data = match buffer.source() {
            gltf::buffer::Source::Bin => blob.take().ok_or_else(|| {
                Error::mesh(
                    path,
                    format!("{label} has no URI and there is no GLB binary chunk for it"),
                )
            })?,
            gltf::buffer::Source::Uri(uri) if uri.starts_with("data:") => {
                gltf::buffer::Data::from_source(buffer.source(), None)
                    .map_err(|e| Error::mesh(path, format!("{label}: its data URI does not decode: {e}")))?
                    .0
            }
            gltf::buffer::Source::Uri(uri) => {
                let file = uri_file(path, base, &label, uri)?;
                // The first byteLength bytes: a file may run on past its buffer.
                crate::input::read_prefix(&file, buffer.length() as u64)
                    .map_err(|e| Error::mesh(path, format!("{label} refers to {}: {e}", file.display())))?
            }
        };
        if data.len() < buffer.length() {
            return Err(Error::mesh(
                path,
                format!(
                    "{label} has {} bytes, but its byteLength says {}",
                    data.len(),
                    buffer.length()
                ),
            ));
        }
        out.push(gltf::buffer::Data(data));
    }
    Ok(out)
}

/// Every image decoded (a missing or broken one is an error even when unused, as it is in
/// every other glTF reader): files and buffer views through the checked, budgeted reader; data
/// URIs by the gltf crate, those in a format we cannot sample becoming `None`.
pub(super) fn load_images(
    path: &Path,
    base: &Path,
    doc: &gltf::Document,
    buffers: &[gltf::buffer::Data],
) -> Result<Vec<Option<Arc<Texture>>>> {
    let mut out = Vec::new();
    for image in doc.images() {
        let label = format!("image {}{}", image.index(), quoted_name(image.name()));
        let source = image.source();
        if let gltf::image::Source::Uri { uri, .. } = source
            && !uri.starts_with("data:")
        {
            let file = uri_file(path, base, &label, uri)?;
            let texture = Texture::read(&file)
                .map_err(|e| Error::mesh(path, format!("{label} refers to {}: {e}", file.display())))?;
            out.push(Some(Arc::new(texture)));
            continue;
        }
        if let gltf::image::Source::View { view, .. } = source {
            // Every view lies inside its buffer, which holds its byteLength (checked on load).
            let bytes = &buffers[view.buffer().index()][view.offset()..view.offset() + view.length()];
            let texture = Texture::decode(bytes).map_err(|e| Error::mesh(path, format!("{label}: {e}")))?;
            out.push(Some(Arc::new(texture)));
            continue;
        }
        // Only a `data:` URI is left: its bytes are in the glTF, read already.
        let data = gltf::image::Data::from_source(source, Some(base), buffers)
            .map_err(|e| Error::mesh(path, format!("{label}: {e}")))?;
        out.push(texture_from_gltf(&data));
    }
    Ok(out)
}

/// The file a buffer or image URI names: relative to the glTF's folder, or a `file:` URI.
fn uri_file(path: &Path, base: &Path, label: &str, uri: &str) -> Result<PathBuf> {
    if let Some(rest) = uri.strip_prefix("file://").or_else(|| uri.strip_prefix("file:")) {
        return Ok(PathBuf::from(percent_decode(rest)));
    }
    if uri.contains(':') {
        return Err(Error::mesh(
            path,
            format!("{label} refers to `{uri}`: only files and base64 data URIs are supported"),
        ));
    }
    Ok(base.join(percent_decode(uri)))
}

fn percent_decode(s: &str) -> String {
    let b = s.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        let hex = b.get(i + 1..i + 3).filter(|h| h.iter().all(u8::is_ascii_hexdigit));
        match hex {
            Some(h) if b[i] == b'%' => {
                let digit = |c: u8| (c as char).to_digit(16).unwrap_or(0) as u8;
                out.push(digit(h[0]) * 16 + digit(h[1]));
                i += 3;
            }
            _ => {
                out.push(b[i]);
                i += 1;
            }
        }
    }
    String::from_utf8_lossy(&out).into_owned()
}

fn texture_from_gltf(img: &gltf::image::Data) -> Option<Arc<Texture>> {
    use gltf::image::Format;
    let px = &img.pixels;
    let rgba: Vec<u8> = match img.format {
        Format::R8G8B8A8 => px.clone(),
        Format::R8G8B8 => px.chunks_exact(3).flat_map(|c| [c[0], c[1], c[2], 255]).collect(),
        Format::R8 => px.iter().flat_map(|&g| [g, g, g, 255]).collect(),
        Format::R8G8 => px.chunks_exact(2).flat_map(|c| [c[0], c[0], c[0], c[1]]).collect(),
        _ => return None,
    };
    (img.width > 0 && img.height > 0).then(|| {
        Arc::new(Texture {
            width: img.width,
            height: img.height,
            rgba,
        })
    })
}
