//! Reading a rendered frame back: the PNG, its `depth`, `stroke-id` and `base` AOVs and its
//! sidecar, each checked against the others once, into planes the metric indexes freely.

use std::path::{Path, PathBuf};

use glam::DMat4;
use serde::Deserialize;

use super::warp::{FrameCamera, invert};
use crate::error::{Error, Result};
use crate::output;
use crate::render::aov_suffix;
use crate::vocab::Aov;

/// The AOVs the metric reads beside every frame, as `--aov` spells them.
const NEEDED_AOVS: &str = "depth,stroke-id,base";

/// One frame of a sequence, every plane row-major, top row first, `width × height` long.
pub struct RenderedFrame {
    /// The frame's PNG.
    pub path: PathBuf,
    /// Its camera, from the sidecar.
    pub camera: FrameCamera,
    /// The first object's object → world matrix.
    pub object: DMat4,
    /// The objects' names, in sidecar order.
    pub objects: Vec<String>,
    /// Rec. 709 luma of the painting's sRGB values, 0..1.
    pub luma: Vec<f32>,
    /// The same of the `base` AOV, the smooth lit surface.
    pub base: Vec<f32>,
    /// Depth along the view axis, world units; +inf where no surface.
    pub depth: Vec<f32>,
    /// Stroke ids, 0 where no stroke.
    pub ids: Vec<u32>,
}

/// The sidecar fields the metric reads; the rest are ignored.
#[derive(Deserialize)]
struct Sidecar {
    width: u32,
    height: u32,
    /// World → camera, row-major.
    view: [f32; 16],
    /// Camera → clip, OpenGL convention, row-major.
    projection: [f32; 16],
    objects: Vec<SidecarObject>,
}

#[derive(Deserialize)]
struct SidecarObject {
    name: String,
    /// Object → world, row-major.
    model: [f32; 16],
}

impl RenderedFrame {
    /// Reads the frame at `path` (a PNG) and the files beside it.
    pub fn read(path: &Path) -> Result<RenderedFrame> {
        if !path.extension().is_some_and(|e| e.eq_ignore_ascii_case("png")) {
            return Err(Error::sequence(
                path,
                "expected a .png frame (coherence compares the images as displayed); render the sequence to NAME.####.png",
            ));
        }
        let bytes = crate::input::read(path, crate::input::MAX_IMAGE_BYTES).map_err(|e| Error::io(path, e))?;
        let (width, height, luma) = read_luma(path, &bytes)?;
        let sidecar_path = output::beside(path, "json");
        let sidecar = read_sidecar(&sidecar_path)?;
        if (sidecar.width, sidecar.height) != (width, height) {
            return Err(Error::sequence(
                &sidecar_path,
                format!(
                    "the sidecar says {}×{} pixels, but {} is {width}×{height}",
                    sidecar.width,
                    sidecar.height,
                    path.display()
                ),
            ));
        }
        let located = |key: &str, what: &str| Error::sequence(&sidecar_path, format!("`{key}`: {what}"));
        let camera = FrameCamera::new(matrix(&sidecar.view), matrix(&sidecar.projection), width, height)
            .map_err(|what| Error::sequence(&sidecar_path, what))?;
        let Some(first) = sidecar.objects.first() else {
            return Err(located(
                "objects",
                "empty; expected the objects with their `model` matrices",
            ));
        };
        let object = matrix(&first.model);
        if invert(object).is_none() {
            return Err(located(
                "objects[0].model",
                "cannot be inverted; expected an object → world placement",
            ));
        }
        let aov = |aov: Aov| {
            let file = output::beside(path, aov_suffix(aov));
            let bytes = read_aov(&file, aov)?;
            Ok::<_, Error>((file, bytes))
        };
        let (base_path, bytes) = aov(Aov::Base)?;
        let base = same_size(&base_path, read_luma(&base_path, &bytes)?, path, (width, height))?;
        let (depth_path, bytes) = aov(Aov::Depth)?;
        let depth = read_exr(
            &depth_path,
            &bytes,
            ("Z", "float depths"),
            (width, height),
            path,
            |samples| match samples {
                exr::prelude::FlatSamples::U32(_) => None,
                floats => Some(floats.values_as_f32().collect()),
            },
        )?;
        let (ids_path, bytes) = aov(Aov::StrokeId)?;
        let ids = read_exr(
            &ids_path,
            &bytes,
            ("id", "32-bit unsigned stroke ids"),
            (width, height),
            path,
            |samples| match samples {
                exr::prelude::FlatSamples::U32(ids) => Some(ids.clone()),
                _ => None,
            },
        )?;
        Ok(RenderedFrame {
            path: path.to_path_buf(),
            camera,
            object,
            objects: sidecar.objects.into_iter().map(|o| o.name).collect(),
            luma,
            base,
            depth,
            ids,
        })
    }
}

/// A row-major matrix from a sidecar.
fn matrix(rows: &[f32; 16]) -> DMat4 {
    DMat4::from_cols_array(&rows.map(f64::from)).transpose()
}

/// Sides of a frame, pixels: a render's largest.
const MAX_FRAME_SIDE: u32 = 16384;

/// Bytes a pixel of a frame held while two frames are compared: this frame's RGB as floats while
/// it converts, and per frame its luma, base, depth and ids (4 each), twice for the pair.
const FRAME_BYTES_PER_PIXEL: u64 = 12 + 2 * 16;

/// The PNG's size and the Rec. 709 luma (0.2126 R' + 0.7152 G' + 0.0722 B') of its sRGB values
/// scaled to 0..1, from 8 or 16 bits.
fn read_luma(path: &Path, bytes: &[u8]) -> Result<(u32, u32, Vec<f32>)> {
    if image::guess_format(bytes).ok() != Some(image::ImageFormat::Png) {
        return Err(Error::sequence(path, "not a readable PNG: it does not start as one"));
    }
    let image = crate::input::decode_image(bytes, MAX_FRAME_SIDE, FRAME_BYTES_PER_PIXEL)
        .map_err(|e| Error::sequence(path, format!("not a readable PNG: {e}")))?
        .into_rgb32f();
    let luma = image
        .pixels()
        .map(|p| 0.2126 * p[0] + 0.7152 * p[1] + 0.0722 * p[2])
        .collect();
    Ok((image.width(), image.height(), luma))
}

/// `plane` of `file` when its size is the frame's.
fn same_size<T>(file: &Path, (w, h, plane): (u32, u32, Vec<T>), frame: &Path, size: (u32, u32)) -> Result<Vec<T>> {
    if (w, h) != size {
        return Err(Error::sequence(
            file,
            format!("{w}×{h} pixels, but {} is {}×{}", frame.display(), size.0, size.1),
        ));
    }
    Ok(plane)
}

/// An AOV's bytes; a missing one says how to render it.
fn read_aov(file: &Path, aov: Aov) -> Result<Vec<u8>> {
    crate::input::read(file, crate::input::MAX_IMAGE_BYTES).map_err(|e| match e.kind() {
        std::io::ErrorKind::NotFound => Error::sequence(
            file,
            format!(
                "missing: coherence needs every frame's `{}` AOV; render the frames with --aov {NEEDED_AOVS}",
                aov.word()
            ),
        ),
        _ => Error::io(file, e),
    })
}

/// The sidecar beside a frame, parsed.
fn read_sidecar(file: &Path) -> Result<Sidecar> {
    let text = crate::input::read(file, crate::input::MAX_TEXT_BYTES).map_err(|e| match e.kind() {
        std::io::ErrorKind::NotFound => Error::sequence(
            file,
            "missing: coherence needs every frame's sidecar (its camera and object matrices), which a render writes beside each frame",
        ),
        _ => Error::io(file, e),
    })?;
    let sidecar: Sidecar = serde_json::from_slice(&text)
        .map_err(|e| Error::sequence(file, format!("{e}; expected a render's sidecar")))?;
    let bad = [("view", &sidecar.view), ("projection", &sidecar.projection)]
        .into_iter()
        .chain(sidecar.objects.iter().map(|o| ("objects[].model", &o.model)))
        .find(|(_, m)| !m.iter().all(|v| v.is_finite()));
    if let Some((key, _)) = bad {
        return Err(Error::sequence(file, format!("`{key}`: expected 16 finite numbers")));
    }
    Ok(sidecar)
}

/// The samples of `channel` (holding `kind`) in the OpenEXR `bytes`, as `take` converts them
/// (`None`: the wrong sample type), when the image is the frame's size.
fn read_exr<T>(
    file: &Path,
    bytes: &[u8],
    (channel, kind): (&str, &str),
    size: (u32, u32),
    frame: &Path,
    take: impl Fn(&exr::prelude::FlatSamples) -> Option<Vec<T>>,
) -> Result<Vec<T>> {
    use exr::prelude::{ReadChannels, ReadLayers};
    // Every layer's size, from the headers, before its samples are allocated.
    let meta = exr::meta::MetaData::read_from_buffered(std::io::Cursor::new(bytes), false)
        .map_err(|e| Error::sequence(file, format!("not a readable OpenEXR image: {e}")))?;
    for header in meta.headers.iter() {
        let (w, h) = (header.layer_size.width(), header.layer_size.height());
        if (w, h) != (size.0 as usize, size.1 as usize) {
            return Err(Error::sequence(
                file,
                format!(
                    "its header says {w}×{h} pixels, but {} is {}×{}",
                    frame.display(),
                    size.0,
                    size.1
                ),
            ));
        }
    }
    let image = exr::prelude::read()
        .no_deep_data()
        .largest_resolution_level()
        .all_channels()
        .first_valid_layer()
        .all_attributes()
        .from_buffered(std::io::Cursor::new(bytes))
        .map_err(|e| Error::sequence(file, format!("not a readable OpenEXR image: {e}")))?;
    let layer = &image.layer_data;
    let channels = &layer.channel_data.list;
    let Some(found) = channels.iter().find(|c| c.name.eq(channel)) else {
        let names: Vec<String> = channels.iter().map(|c| c.name.to_string()).collect();
        return Err(Error::sequence(
            file,
            format!(
                "no channel `{channel}` (it has: {}); expected a render's AOV",
                names.join(", ")
            ),
        ));
    };
    let Some(samples) = take(&found.sample_data) else {
        return Err(Error::sequence(
            file,
            format!("channel `{channel}` holds the wrong kind of samples; expected {kind}"),
        ));
    };
    let (w, h) = (layer.size.width() as u32, layer.size.height() as u32);
    same_size(file, (w, h, samples), frame, size)
}
