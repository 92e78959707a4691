//! Writing images: linear RGB → display-referred sRGB PNG (8 or 16 bit), atomically (temporary file, then rename).

use std::io::Write;
use std::path::{Path, PathBuf};

use glam::Vec3;
use image::ImageEncoder;
use image::codecs::png::PngEncoder;

use crate::error::{Error, Result};
use crate::flow::FlowField;
use crate::geometry::Surface;

/// Bits per channel of PNG output.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BitDepth {
    Eight,
    Sixteen,
}

/// Colour correction: a soft shoulder above 0.8 so lights roll off like paint instead of clipping.
pub fn tone(x: f32) -> f32 {
    let x = x.max(0.0);
    if x < 0.8 {
        x
    } else {
        0.8 + 0.2 * (1.0 - (-(x - 0.8) / 0.2).exp())
    }
}

pub fn linear_to_srgb(c: f32) -> f32 {
    let c = c.clamp(0.0, 1.0);
    if c <= 0.003_130_8 {
        c * 12.92
    } else {
        1.055 * c.powf(1.0 / 2.4) - 0.055
    }
}

/// Encodes linear RGB pixels (row-major, top row first) as PNG bytes.
pub fn encode_png(pixels: &[Vec3], width: u32, height: u32, depth: BitDepth) -> Vec<u8> {
    let mut bytes = Vec::new();
    let encoder = PngEncoder::new(&mut bytes);
    let result = match depth {
        BitDepth::Eight => {
            let data: Vec<u8> = pixels
                .iter()
                .flat_map(|c| c.to_array().map(|v| (linear_to_srgb(tone(v)) * 255.0 + 0.5) as u8))
                .collect();
            encoder.write_image(&data, width, height, image::ExtendedColorType::Rgb8)
        }
        BitDepth::Sixteen => {
            let data: Vec<u8> = pixels
                .iter()
                .flat_map(|c| c.to_array().map(|v| (linear_to_srgb(tone(v)) * 65535.0 + 0.5) as u16))
                .flat_map(u16::to_be_bytes)
                .collect();
            encoder.write_image(&data, width, height, image::ExtendedColorType::Rgb16)
        }
    };
    // Encoding into memory cannot fail for a well-formed buffer; the sizes are ours.
    debug_assert!(result.is_ok(), "{result:?}");
    bytes
}

/// A binary little-endian PLY header: per element its name, count and properties, comma-separated
/// (`"float x, float y"`, `"list uchar uint vertex_indices"`).
fn ply_header(comment: &str, elements: &[(&str, usize, &str)]) -> String {
    let mut h = format!("ply\nformat binary_little_endian 1.0\ncomment {comment}\n");
    for (name, count, properties) in elements {
        h += &format!("element {name} {count}\n");
        for p in properties.split(", ") {
            h += &format!("property {p}\n");
        }
    }
    h + "end_header\n"
}

/// Particles as a binary little-endian PLY point cloud: `x y z nx ny nz` (float), `id layer part`
/// (uint) and `size` (float) per vertex.
pub fn encode_ply(particles: &[crate::seed::Particle]) -> Vec<u8> {
    let properties =
        "float x, float y, float z, float nx, float ny, float nz, uint id, uint layer, uint part, float size";
    let header = ply_header("impasto stroke particles", &[("vertex", particles.len(), properties)]);
    let mut out = Vec::with_capacity(header.len() + particles.len() * 40);
    out.extend_from_slice(header.as_bytes());
    for p in particles {
        for v in p.position.to_array().into_iter().chain(p.normal.to_array()) {
            out.extend_from_slice(&v.to_le_bytes());
        }
        for v in [p.id, p.layer as u32, p.part] {
            out.extend_from_slice(&v.to_le_bytes());
        }
        out.extend_from_slice(&p.size.to_le_bytes());
    }
    out
}

/// A flow field on its surface as a binary little-endian PLY mesh, so a viewer shows the field
/// where it was computed: per surface vertex `x y z`, the unit tangent `tx ty tz` and `confidence`
/// (float); the triangles as faces (`list uchar uint vertex_indices`).
pub fn encode_flow_ply(surface: &Surface, field: &FlowField) -> Vec<u8> {
    let properties = "float x, float y, float z, float tx, float ty, float tz, float confidence";
    let header = ply_header(
        "impasto flow field",
        &[
            ("vertex", surface.positions.len(), properties),
            ("face", surface.triangles.len(), "list uchar uint vertex_indices"),
        ],
    );
    let mut out = Vec::with_capacity(header.len() + surface.positions.len() * 28 + surface.triangles.len() * 13);
    out.extend_from_slice(header.as_bytes());
    for ((p, t), c) in surface.positions.iter().zip(&field.tangent).zip(&field.confidence) {
        for v in p.to_array().into_iter().chain(t.to_array()).chain([*c]) {
            out.extend_from_slice(&v.to_le_bytes());
        }
    }
    for t in &surface.triangles {
        out.push(3);
        for i in t {
            out.extend_from_slice(&i.to_le_bytes());
        }
    }
    out
}

/// One channel of an AOV image: float samples, or 32-bit unsigned ones (stroke ids).
pub enum Channel<'a> {
    F32(&'static str, Vec<f32>),
    U32(&'static str, &'a [u32]),
}

/// Encodes channels (row-major, top row first) as an uncompressed-per-default OpenEXR image.
pub fn encode_exr(width: u32, height: u32, channels: Vec<Channel>) -> Vec<u8> {
    use exr::prelude::{AnyChannel, AnyChannels, Encoding, FlatSamples, Image, Layer, LayerAttributes, WritableImage};
    let list = channels
        .into_iter()
        .map(|c| match c {
            Channel::F32(name, v) => AnyChannel::new(name, FlatSamples::F32(v)),
            Channel::U32(name, v) => AnyChannel::new(name, FlatSamples::U32(v.to_vec())),
        })
        .collect();
    let layer = Layer::new(
        (width as usize, height as usize),
        LayerAttributes::named("impasto"),
        Encoding::FAST_LOSSLESS,
        AnyChannels::sort(list),
    );
    let mut bytes = std::io::Cursor::new(Vec::new());
    let result = Image::from_layer(layer).write().to_buffered(&mut bytes);
    // Writing into memory fails only for malformed images; ours are built right here.
    debug_assert!(result.is_ok(), "{result:?}");
    bytes.into_inner()
}

/// Splits RGB-like vectors into three named float channels.
pub fn vec3_channels(pixels: &[Vec3], names: [&'static str; 3]) -> Vec<Channel<'static>> {
    (0..3)
        .map(|k| Channel::F32(names[k], pixels.iter().map(|p| p[k]).collect()))
        .collect()
}

/// `dir/stem.png` → `dir/stem.<suffix>`: where a render's AOVs and metadata go.
pub fn beside(out: &Path, suffix: &str) -> PathBuf {
    let stem = out
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "render".into());
    out.with_file_name(format!("{stem}.{suffix}"))
}

/// A JSON string literal.
pub fn json_string(s: &str) -> String {
    let mut out = String::with_capacity(s.len() + 2);
    out.push('"');
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            c if (c as u32) < 0x20 => out.push_str(&format!("\\u{:04x}", c as u32)),
            c => out.push(c),
        }
    }
    out.push('"');
    out
}

/// A 4×4 matrix as a row-major JSON array of 16 numbers.
pub fn json_matrix(m: &glam::Mat4) -> String {
    let rows: Vec<String> = (0..4)
        .flat_map(|r| (0..4).map(move |c| m.col(c)[r]))
        .map(|v| format!("{v}"))
        .collect();
    format!("[{}]", rows.join(", "))
}

/// Writes `bytes` to `path` via a temporary file in the same folder, so a failed or interrupted
/// write never leaves a partial file under the final name.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let tmp = temporary_name(path);
    let result = std::fs::File::create(&tmp)
        .and_then(|mut f| f.write_all(bytes).and_then(|_| f.sync_all()))
        .and_then(|_| std::fs::rename(&tmp, path));
    result.map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        Error::io(path, e)
    })
}

fn temporary_name(path: &Path) -> PathBuf {
    let mut name = path.file_name().map(|n| n.to_os_string()).unwrap_or_default();
    name.push(format!(".{}.tmp", std::process::id()));
    path.with_file_name(name)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn srgb_round_trip_and_tone_is_monotonic() {
        assert!((linear_to_srgb(0.5) - 0.7354).abs() < 1e-3);
        let mut last = 0.0;
        for i in 0..200 {
            let t = tone(i as f32 * 0.02);
            assert!(t >= last && t <= 1.0);
            last = t;
        }
    }

    #[test]
    fn json_helpers_escape_and_order_rows() {
        assert_eq!(json_string("a\"b\\c\n"), r#""a\"b\\c\u000a""#);
        let m = glam::Mat4::from_translation(glam::Vec3::new(1.0, 2.0, 3.0));
        assert_eq!(json_matrix(&m), "[1, 0, 0, 1, 0, 1, 0, 2, 0, 0, 1, 3, 0, 0, 0, 1]");
        assert_eq!(
            beside(Path::new("out/p.png"), "depth.exr"),
            Path::new("out/p.depth.exr")
        );
    }

    #[test]
    fn exr_holds_float_and_integer_channels() {
        let ids = [0u32, 7, 1 << 30, u32::MAX];
        let bytes = encode_exr(
            2,
            2,
            vec![
                Channel::F32("Z", vec![1.0, f32::INFINITY, 0.5, 2.0]),
                Channel::U32("id", &ids),
            ],
        );
        use exr::prelude::ReadChannels;
        use exr::prelude::ReadLayers;
        let image = exr::prelude::read()
            .no_deep_data()
            .largest_resolution_level()
            .all_channels()
            .all_layers()
            .all_attributes()
            .from_buffered(std::io::Cursor::new(bytes))
            .unwrap();
        let layer = &image.layer_data[0];
        let id = layer.channel_data.list.iter().find(|c| c.name == *"id").unwrap();
        match &id.sample_data {
            exr::prelude::FlatSamples::U32(v) => assert_eq!(v, &ids),
            other => panic!("id channel is not u32: {other:?}"),
        }
    }

    #[test]
    fn atomic_write_leaves_no_temporary_file() {
        let dir = std::env::temp_dir().join(format!("impasto-out-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("x.png");
        let png = encode_png(&[Vec3::splat(0.2); 4], 2, 2, BitDepth::Sixteen);
        write_atomic(&path, &png).unwrap();
        let img = image::open(&path).unwrap();
        assert_eq!(img.color(), image::ColorType::Rgb16);
        let names: Vec<_> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names.len(), 1);
        assert!(write_atomic(&dir.join("missing").join("y.png"), &png).is_err());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
