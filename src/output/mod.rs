//! Writing outputs: linear RGB → display-referred sRGB PNG (8 or 16 bit) or linear OpenEXR, PLY and
//! JSON, each through one writer that never leaves a partial file and never replaces what it must not
//! (a device, a FIFO, a read-only file, a symlink); and the numbered file names of a sequence.

pub mod alias;
pub mod brushes;
pub mod gltf;
mod pattern;

use std::io::{ErrorKind, Write};
use std::os::unix::fs::{FileTypeExt, PermissionsExt};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU32, Ordering};
use std::sync::{Mutex, PoisonError};

use glam::Vec3;

use crate::error::{Error, Result};
use crate::field::flow::FlowField;
use crate::srgb;

use crate::surface::geometry::Surface;
pub use pattern::FramePattern;

/// Bits per channel of PNG output.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BitDepth {
    /// 8 bits per channel.
    Eight,
    /// 16 bits per channel.
    Sixteen,
}

/// A display-linear value as the display takes it, 0..1: the frame's grade
/// (`impasto::grade`) has already rolled its highlights off, so this only clamps.
pub fn display(x: f32) -> f32 {
    x.clamp(0.0, 1.0)
}

/// Sides of a GIF frame, pixels: the format's limit.
const MAX_GIF_SIDE: u32 = 65535;

/// Reads the PNG frames at `paths`, in order, into an animated GIF at `fps` frames a second that
/// loops forever; each frame's 256 colours are chosen by the `image` crate's NeuQuant quantiser.
pub fn encode_gif(paths: &[PathBuf], fps: u32) -> Result<Vec<u8>> {
    use image::codecs::gif::{GifEncoder, Repeat};
    let mut bytes = Vec::new();
    {
        let mut encoder = GifEncoder::new_with_speed(&mut bytes, 10);
        encoder
            .set_repeat(Repeat::Infinite)
            .map_err(|e| Error::Usage(format!("gif: {e}")))?;
        let delay = image::Delay::from_numer_denom_ms(1000, fps.max(1));
        for path in paths {
            let rgba = crate::input::image(path, MAX_GIF_SIDE, 4)
                .map_err(|e| Error::mesh(path, format!("cannot read the frame for the GIF: {e}")))?
                .to_rgba8();
            encoder
                .encode_frame(image::Frame::from_parts(rgba, 0, 0, delay))
                .map_err(|e| Error::mesh(path, format!("cannot add the frame to the GIF: {e}")))?;
        }
    }
    Ok(bytes)
}

/// Linear RGB pixels as the 8-bit sRGB samples an 8-bit PNG holds (R, G, B per pixel), so a
/// frame measured in memory reads as its PNG does.
pub fn rgb8(pixels: &[Vec3]) -> Vec<u8> {
    pixels
        .iter()
        .flat_map(|c| {
            c.to_array()
                .map(|v| (srgb::from_linear(display(v)) * 255.0 + 0.5) as u8)
        })
        .collect()
}

/// Encodes linear RGB pixels (row-major, top row first) as sRGB PNG bytes, tagged as sRGB.
pub fn encode_png(pixels: &[Vec3], width: u32, height: u32, depth: BitDepth) -> Vec<u8> {
    let encoded = |v: f32| srgb::from_linear(display(v));
    match depth {
        BitDepth::Eight => encode_raw_png(
            &rgb8(pixels),
            (width, height),
            png::ColorType::Rgb,
            EIGHT,
            Samples::Srgb,
        ),
        BitDepth::Sixteen => {
            let data: Vec<u8> = pixels
                .iter()
                .flat_map(|c| c.to_array().map(|v| (encoded(v) * 65535.0 + 0.5) as u16))
                .flat_map(u16::to_be_bytes)
                .collect();
            encode_raw_png(&data, (width, height), png::ColorType::Rgb, SIXTEEN, Samples::Srgb)
        }
    }
}

/// Encodes 8-bit straight-alpha sRGB RGBA pixels (row-major, top row first) as PNG bytes, as they
/// are, tagged as sRGB.
pub fn encode_rgba_png(rgba: &[u8], width: u32, height: u32) -> Vec<u8> {
    encode_raw_png(rgba, (width, height), png::ColorType::Rgba, EIGHT, Samples::Srgb)
}

/// Encodes 8-bit RGB data (normal and flow maps, masks: row-major, top row first) as PNG bytes, as
/// they are, untagged: no colour-managed tool should convert them.
pub fn encode_rgb_png(rgb: &[u8], width: u32, height: u32) -> Vec<u8> {
    encode_raw_png(rgb, (width, height), png::ColorType::Rgb, EIGHT, Samples::Data)
}

/// Encodes 16-bit greyscale data (row-major, top row first) as PNG bytes, untagged.
pub fn encode_grey16_png(samples: &[u16], width: u32, height: u32) -> Vec<u8> {
    let data: Vec<u8> = samples.iter().copied().flat_map(u16::to_be_bytes).collect();
    encode_raw_png(
        &data,
        (width, height),
        png::ColorType::Grayscale,
        SIXTEEN,
        Samples::Data,
    )
}

const EIGHT: png::BitDepth = png::BitDepth::Eight;
const SIXTEEN: png::BitDepth = png::BitDepth::Sixteen;

/// What a PNG's samples are. Colour is tagged sRGB (the `sRGB` chunk, with the
/// `gAMA` and `cHRM` the PNG specification pairs with it for older readers), so a compositor or
/// browser that manages colour reads it as the display image it is; data is left untagged.
#[derive(Clone, Copy, PartialEq)]
enum Samples {
    Srgb,
    Data,
}

/// Encodes big-endian samples (row-major, top row first) as PNG bytes.
fn encode_raw_png(
    data: &[u8],
    (width, height): (u32, u32),
    colour: png::ColorType,
    depth: png::BitDepth,
    samples: Samples,
) -> Vec<u8> {
    let mut bytes = Vec::new();
    let mut encoder = png::Encoder::new(&mut bytes, width, height);
    encoder.set_color(colour);
    encoder.set_depth(depth);
    // The `image` crate's defaults, which wrote every PNG before.
    encoder.set_compression(png::Compression::Fast);
    encoder.set_filter(png::Filter::Adaptive);
    if samples == Samples::Srgb {
        encoder.set_source_srgb(png::SrgbRenderingIntent::Perceptual);
        encoder.set_source_gamma(png::ScaledFloat::from_scaled(45455));
        let at = |x: u32, y: u32| (png::ScaledFloat::from_scaled(x), png::ScaledFloat::from_scaled(y));
        encoder.set_source_chromaticities(png::SourceChromaticities {
            white: at(31270, 32900),
            red: at(64000, 33000),
            green: at(30000, 60000),
            blue: at(15000, 6000),
        });
    }
    let result = encoder
        .write_header()
        .and_then(|mut writer| writer.write_image_data(data).and_then(|()| writer.finish()));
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
pub fn encode_ply(particles: &[crate::particles::seed::Particle]) -> Vec<u8> {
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
    /// A float channel: its name and one value per pixel.
    F32(&'static str, Vec<f32>),
    /// A 32-bit unsigned channel: its name and one value per pixel.
    U32(&'static str, &'a [u32]),
}

/// One part of an OpenEXR file: its name and its channels.
pub struct ExrPart<'a> {
    /// The part's name (an AOV's word, or `beauty`).
    pub name: &'static str,
    /// Its channels, each one value per pixel.
    pub channels: Vec<Channel<'a>>,
}

/// Encodes channels (row-major, top row first) as a one-part OpenEXR image.
pub fn encode_exr(width: u32, height: u32, channels: Vec<Channel>) -> Vec<u8> {
    encode_exr_parts(
        width,
        height,
        vec![ExrPart {
            name: "impasto",
            channels,
        }],
    )
}

/// Encodes `parts` (row-major, top row first, each `width × height`) as one OpenEXR file, a
/// multi-part file when there are several. Each part is ZIP compressed in blocks of 16 scan lines,
/// the compression compositors read fastest and that every OpenEXR reader knows; the blocks are
/// compressed in parallel but written in increasing line order, so the bytes do not depend on
/// which thread finishes first (in the crate's default unspecified order, encoding a 300 × 200
/// image of 20 tiles twice gave different bytes).
pub fn encode_exr_parts(width: u32, height: u32, parts: Vec<ExrPart>) -> Vec<u8> {
    use exr::prelude::{
        AnyChannel, AnyChannels, Encoding, FlatSamples, Image, ImageAttributes, IntegerBounds, Layer, LayerAttributes,
        WritableImage,
    };
    let size = (width as usize, height as usize);
    let layers: Vec<_> = parts
        .into_iter()
        .map(|part| {
            let list = part
                .channels
                .into_iter()
                .map(|c| match c {
                    Channel::F32(name, v) => AnyChannel::new(name, FlatSamples::F32(v)),
                    Channel::U32(name, v) => AnyChannel::new(name, FlatSamples::U32(v.to_vec())),
                })
                .collect();
            Layer::new(
                size,
                LayerAttributes::named(part.name),
                Encoding::SMALL_LOSSLESS,
                AnyChannels::sort(list),
            )
        })
        .collect();
    let image = Image::from_layers(ImageAttributes::new(IntegerBounds::from_dimensions(size)), layers);
    let mut bytes = std::io::Cursor::new(Vec::new());
    let result = image.write().to_buffered(&mut bytes);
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

/// The file formats impasto writes; the output's extension chooses one.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    /// Display-referred sRGB, 8 or 16 bits per channel.
    Png,
    /// The graded, display-linear image as 32-bit float `R G B`, before sRGB.
    Exr,
    /// Binary little-endian PLY (particles, flow fields).
    Ply,
    /// An animated GIF (a sequence's preview).
    Gif,
}

impl Format {
    fn extension(self) -> &'static str {
        match self {
            Format::Png => "png",
            Format::Exr => "exr",
            Format::Ply => "ply",
            Format::Gif => "gif",
        }
    }
}

/// An output path checked before any work is done: its format, and whether it is (or will be) a
/// regular file. Sidecars (`OUT.json`, AOVs) go beside a regular file only: beside a device or
/// FIFO they would land in `/dev`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Destination {
    /// Where the file goes.
    pub path: PathBuf,
    /// Its format, from the extension.
    pub format: Format,
    /// Whether it is a regular file (or will be), beside which sidecars can go; not a device or FIFO.
    pub is_file: bool,
}

/// Checks `path` as an output of one of `formats` before any rendering: the extension (any case)
/// names the format; a device or FIFO, which has none, takes the first. Refuses a directory, a
/// read-only file and a path through a file, naming the path; missing folders are made when the
/// file is written.
pub fn destination(path: &Path, formats: &[Format]) -> Result<Destination> {
    let is_file = !matches!(existing(path)?, Existing::Special);
    let extension = path.extension().map(|e| e.to_string_lossy().to_lowercase());
    let format = match &extension {
        Some(ext) => formats.iter().copied().find(|f| f.extension() == ext),
        None if !is_file => formats.first().copied(),
        None => None,
    };
    let Some(format) = format else {
        let names: Vec<String> = formats.iter().map(|f| format!(".{}", f.extension())).collect();
        let expected = match names.split_last() {
            Some((last, [])) => last.clone(),
            Some((last, rest)) => format!("{} or {last}", rest.join(", ")),
            None => String::new(),
        };
        let found = match &extension {
            Some(_) => format!(
                "unsupported output format `.{}`",
                path.extension().unwrap_or_default().to_string_lossy()
            ),
            None => "no extension to choose the output format by".to_string(),
        };
        return Err(Error::Usage(format!(
            "{}: {found}: expected {expected}",
            path.display()
        )));
    };
    Ok(Destination {
        path: path.to_path_buf(),
        format,
        is_file,
    })
}

/// Refuses an output path the writer would not write (a directory, a read-only file, a path
/// through a file), before any work is done.
pub fn check_writable(path: &Path) -> Result<()> {
    existing(path).map(drop)
}

/// As [`check_writable`], for a file written beside an output (an AOV, the sidecar): those are
/// replaced together with it, so a FIFO or device there is refused, not written in place, where
/// it would block for as long as nothing reads it.
pub fn check_replaceable(path: &Path) -> Result<()> {
    match existing(path)? {
        Existing::Special => Err(Error::io(
            path,
            std::io::Error::new(
                ErrorKind::InvalidInput,
                "is a FIFO or device, not a file: what is written beside an output replaces a file there",
            ),
        )),
        _ => Ok(()),
    }
}

/// What an output path holds once its symbolic links are followed.
enum Existing {
    /// Nothing yet (in an existing folder): the target path to create.
    Nothing(PathBuf),
    /// A writable regular file: the target path and its permissions, which the replacement keeps.
    File(PathBuf, std::fs::Permissions),
    /// A device or FIFO: written in place, never replaced.
    Special,
}

/// Looks at `path` (following every level of symbolic link, a dangling one to the file it names)
/// and refuses what the writer must not touch.
fn existing(path: &Path) -> Result<Existing> {
    let fail = |kind: ErrorKind, message: String| Err(Error::io(path, std::io::Error::new(kind, message)));
    let target = follow_links(path)?;
    let named = if target == path {
        String::new()
    } else {
        format!("its link target {} ", target.display())
    };
    match std::fs::metadata(&target) {
        Ok(m) if m.is_dir() => fail(
            ErrorKind::IsADirectory,
            format!("{named}is a directory: expected a file path"),
        ),
        // Root may write any file, so the permission bits are what say "keep this".
        Ok(m) if m.is_file() && m.permissions().mode() & 0o222 == 0 => fail(
            ErrorKind::PermissionDenied,
            format!("{named}is read-only (no write permission): not replacing it"),
        ),
        Ok(m) if m.is_file() => Ok(Existing::File(target, m.permissions())),
        // A socket cannot be opened for writing: refuse it now rather than after the render.
        Ok(m) if m.file_type().is_socket() => fail(
            ErrorKind::InvalidInput,
            format!("{named}is a socket: expected a file, a device or a FIFO"),
        ),
        Ok(_) => Ok(Existing::Special),
        Err(e) if matches!(e.kind(), ErrorKind::NotFound | ErrorKind::NotADirectory) => {
            let folder = match target.parent() {
                Some(p) if !p.as_os_str().is_empty() => p,
                _ => Path::new("."),
            };
            // Missing folders are made when the file is written: the nearest folder that is
            // there must be one, not a file.
            let there = folder
                .ancestors()
                .find(|a| a.as_os_str().is_empty() || std::fs::metadata(a).is_ok());
            match there {
                Some(a) if !a.as_os_str().is_empty() && !a.is_dir() => fail(
                    ErrorKind::NotADirectory,
                    format!("{named}cannot be created: {} is not a folder", a.display()),
                ),
                _ => Ok(Existing::Nothing(target)),
            }
        }
        Err(e) => Err(Error::io(path, e)),
    }
}

/// The path a chain of symbolic links ends at (the path itself when it is not a link); relative
/// targets are taken from the link's folder, as the OS does. 40 levels, Linux's limit.
fn follow_links(path: &Path) -> Result<PathBuf> {
    let mut current = path.to_path_buf();
    for _ in 0..40 {
        match std::fs::symlink_metadata(&current) {
            Ok(m) if m.file_type().is_symlink() => {
                let target = std::fs::read_link(&current).map_err(|e| Error::io(path, e))?;
                current = current.parent().unwrap_or(Path::new("")).join(target);
            }
            _ => return Ok(current),
        }
    }
    Err(Error::io(
        path,
        std::io::Error::other("more than 40 levels of symbolic links (a loop?)"),
    ))
}

/// Writes `bytes` to `path` without ever leaving a partial file or replacing what must stay:
/// a new or regular file is written to a temporary file beside it, synced and renamed over it
/// (keeping its permissions); a symbolic link is followed and its target replaced that way, so the
/// link stays a link; a device or FIFO is opened without creating or truncating and written in
/// place (`/dev/null` is a sink, `/dev/full` reports no space). Missing folders are made (and
/// removed again if the write fails); a directory, a read-only file and a path through a file
/// are refused, naming the path.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    match existing(path)? {
        Existing::Special => write_in_place(path, bytes),
        Existing::File(target, permissions) => replace(path, &target, bytes, Some(permissions)),
        Existing::Nothing(target) => {
            let made = create_folders(folder_of(&target))?;
            let written = replace(path, &target, bytes, None);
            if written.is_err() {
                remove_empty_folders(&made);
            }
            written
        }
    }
}

/// Writes several files as one set: each `(path, bytes)` through a temporary file beside it, as
/// `write_atomic` does, then every rename while holding an exclusive advisory lock (`flock`) on
/// the files' folders. Two runs writing the same set (a frame, its AOVs and its sidecar) thus
/// leave all the files of one run, never an image of one beside the sidecar of the other. A
/// device or FIFO in the set is written in place first. On failure no temporary is left.
pub fn write_atomic_set(files: &[(&Path, &[u8])]) -> Result<()> {
    let mut staged: Vec<Staged> = Vec::new();
    let mut made = Vec::new();
    let result = stage_and_rename(files, &mut staged, &mut made);
    if result.is_err() {
        for s in &staged {
            // Those already renamed are gone from their temporary name.
            let _ = std::fs::remove_file(&s.tmp);
        }
        remove_empty_folders(&made);
    }
    result
}

/// A file of a set written to its temporary, waiting for its rename.
struct Staged {
    tmp: PathBuf,
    target: PathBuf,
    /// The path the user gave, for errors.
    path: PathBuf,
}

/// Stages each file of a set and renames them all; the folders it makes go into `made`.
fn stage_and_rename(files: &[(&Path, &[u8])], staged: &mut Vec<Staged>, made: &mut Vec<PathBuf>) -> Result<()> {
    for &(path, bytes) in files {
        let (target, permissions) = match existing(path)? {
            Existing::Special => {
                write_in_place(path, bytes)?;
                continue;
            }
            Existing::File(target, permissions) => (target, Some(permissions)),
            Existing::Nothing(target) => {
                made.extend(create_folders(folder_of(&target))?);
                (target, None)
            }
        };
        let tmp = stage(path, &target, bytes, permissions)?;
        staged.push(Staged {
            tmp,
            target,
            path: path.to_path_buf(),
        });
    }
    let mut folders: Vec<PathBuf> = staged.iter().map(|s| folder_of(&s.target).to_path_buf()).collect();
    // Locked in one order by every run, so two runs never wait on each other's folders.
    folders.sort();
    folders.dedup();
    let mut locks = Vec::with_capacity(folders.len());
    for folder in &folders {
        let lock = std::fs::File::open(folder).and_then(|f| f.lock().map(|()| f));
        locks.push(lock.map_err(|e| Error::io(folder, e))?);
    }
    for s in staged.iter() {
        std::fs::rename(&s.tmp, &s.target).map_err(|e| Error::io(&s.path, e))?;
    }
    drop(locks);
    Ok(())
}

/// The folder a file is in (`.` for a bare name).
fn folder_of(file: &Path) -> &Path {
    match file.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    }
}

/// Writes into a device or FIFO without creating or truncating it.
fn write_in_place(path: &Path, bytes: &[u8]) -> Result<()> {
    std::fs::OpenOptions::new()
        .write(true)
        .open(path)
        .and_then(|mut f| f.write_all(bytes).and_then(|()| f.flush()))
        .map_err(|e| Error::io(path, e))
}

/// Writes `target` through a fresh temporary file in its folder and a rename; errors name `path`,
/// the name the user gave.
fn replace(path: &Path, target: &Path, bytes: &[u8], permissions: Option<std::fs::Permissions>) -> Result<()> {
    let tmp = stage(path, target, bytes, permissions)?;
    std::fs::rename(&tmp, target).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        Error::io(path, e)
    })
}

/// `bytes` in a fresh temporary file beside `target`, synced, with `permissions`: its path.
fn stage(path: &Path, target: &Path, bytes: &[u8], permissions: Option<std::fs::Permissions>) -> Result<PathBuf> {
    let (tmp, mut file) = create_temporary(target).map_err(|e| Error::io(path, e))?;
    let result = permissions
        .map_or(Ok(()), |p| file.set_permissions(p))
        .and_then(|()| file.write_all(bytes))
        .and_then(|()| file.sync_all());
    match result {
        Ok(()) => Ok(tmp),
        Err(e) => {
            let _ = std::fs::remove_file(&tmp);
            Err(Error::io(path, e))
        }
    }
}

/// A new file `.impasto.<pid>.<n>.tmp` beside `target`, never one that exists already. The name
/// does not repeat the target's, so any name the folder allows (up to 255 bytes) can be written.
/// The first in a folder clears the folder of what killed runs left (`remove_stale_temporaries`).
fn create_temporary(target: &Path) -> std::io::Result<(PathBuf, std::fs::File)> {
    static COUNTER: AtomicU32 = AtomicU32::new(0);
    remove_stale_temporaries(folder_of(target));
    loop {
        let name = format!(
            ".impasto.{}.{}.tmp",
            std::process::id(),
            COUNTER.fetch_add(1, Ordering::Relaxed)
        );
        let tmp = target.with_file_name(name);
        match std::fs::OpenOptions::new().write(true).create_new(true).open(&tmp) {
            Err(e) if e.kind() == ErrorKind::AlreadyExists => continue,
            other => return other.map(|f| (tmp, f)),
        }
    }
}

/// Removes the temporary files (`.impasto.<pid>.<n>.tmp`) in `folder` of runs that are gone
/// (killed before their rename), once per folder and run. A run is gone when `/proc/<pid>` is;
/// without `/proc` nothing can be told and nothing is removed.
fn remove_stale_temporaries(folder: &Path) {
    static CLEARED: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());
    {
        let mut cleared = CLEARED.lock().unwrap_or_else(PoisonError::into_inner);
        if cleared.iter().any(|f| f == folder) {
            return;
        }
        cleared.push(folder.to_path_buf());
    }
    if !Path::new("/proc/self").exists() {
        return;
    }
    let Ok(entries) = std::fs::read_dir(folder) else {
        return;
    };
    for entry in entries.flatten() {
        let Some(pid) = entry.file_name().to_str().and_then(temporary_pid) else {
            continue;
        };
        let gone = pid != std::process::id() && !Path::new("/proc").join(pid.to_string()).exists();
        if gone && entry.file_type().is_ok_and(|t| t.is_file()) {
            let _ = std::fs::remove_file(entry.path());
        }
    }
}

/// Makes folder `dir` and any missing folders above it, returning those it made, outermost
/// first, so that a run failing before it writes can take them away again
/// ([`remove_empty_folders`]).
pub fn create_folders(dir: &Path) -> Result<Vec<PathBuf>> {
    let mut missing = Vec::new();
    let mut at = Some(dir);
    while let Some(folder) = at.filter(|f| !f.as_os_str().is_empty() && std::fs::symlink_metadata(f).is_err()) {
        missing.push(folder.to_path_buf());
        at = folder.parent();
    }
    missing.reverse();
    for (i, folder) in missing.iter().enumerate() {
        if let Err(e) = std::fs::create_dir(folder) {
            remove_empty_folders(&missing[..i]);
            return Err(Error::io(folder, e));
        }
    }
    Ok(missing)
}

/// Removes the folders of `made` (outermost first, as [`create_folders`] gives them), innermost
/// first, each only while it is empty (one already gone is passed over): what a run wrote into
/// them stays.
pub fn remove_empty_folders(made: &[PathBuf]) {
    for folder in made.iter().rev() {
        match std::fs::remove_dir(folder) {
            Err(e) if e.kind() != ErrorKind::NotFound => return,
            _ => {}
        }
    }
}

/// The process id in a temporary file's name, `.impasto.<pid>.<n>.tmp`; `None` for any other name.
fn temporary_pid(name: &str) -> Option<u32> {
    let (pid, rest) = name.strip_prefix(".impasto.")?.split_once('.')?;
    let n = rest.strip_suffix(".tmp")?;
    let digits = |s: &str| !s.is_empty() && s.bytes().all(|b| b.is_ascii_digit());
    if !digits(pid) || !digits(n) {
        return None;
    }
    pid.parse().ok()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn srgb_round_trip_and_the_display_clamps() {
        assert!((srgb::from_linear(0.5) - 0.7354).abs() < 1e-3);
        assert_eq!((display(-0.5), display(0.3), display(1.7)), (0.0, 0.3, 1.0));
    }

    #[test]
    fn sidecars_go_beside_the_output() {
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

    /// A fresh folder under the system temp dir, unique to the test.
    fn scratch(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("impasto-output-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    fn mkfifo(path: &Path) {
        let status = std::process::Command::new("mkfifo").arg(path).status().unwrap();
        assert!(status.success(), "mkfifo {}", path.display());
    }

    fn names(dir: &Path) -> Vec<String> {
        let mut names: Vec<String> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        names.sort();
        names
    }

    #[test]
    fn png_samples_are_the_toned_srgb_values_at_both_depths() {
        let pixels = [Vec3::new(0.0, 0.2, 0.5), Vec3::new(1.0, 0.05, 3.0)];
        let expected = |scale: f32| -> Vec<u32> {
            pixels
                .iter()
                .flat_map(|c| c.to_array())
                .map(|v| (srgb::from_linear(display(v)) * scale + 0.5) as u32)
                .collect()
        };
        let eight = image::load_from_memory(&encode_png(&pixels, 2, 1, BitDepth::Eight)).unwrap();
        let eight: Vec<u32> = eight.to_rgb8().into_raw().into_iter().map(u32::from).collect();
        assert_eq!(eight, expected(255.0));
        let sixteen = image::load_from_memory(&encode_png(&pixels, 2, 1, BitDepth::Sixteen)).unwrap();
        assert_eq!(sixteen.color(), image::ColorType::Rgb16);
        let sixteen: Vec<u32> = sixteen.to_rgb16().into_raw().into_iter().map(u32::from).collect();
        // linear 0.5 is sRGB 0.7354: 48192 = 0xBC40, which a byte swap would turn into 0x40BC.
        assert_eq!(sixteen[2], 48192);
        assert_eq!(sixteen, expected(65535.0));
    }

    #[test]
    fn exr_blocks_are_zip_compressed_and_written_in_increasing_order_whatever_the_threads() {
        // 300 × 200 is 13 blocks of 16 lines: enough for parallel compression to finish out of order.
        let (w, h) = (300u32, 200u32);
        let noise: Vec<f32> = (0..w * h)
            .map(|i| (i.wrapping_mul(2_654_435_761) >> 8) as f32 / 16_777_216.0)
            .collect();
        let encode = || encode_exr(w, h, vec![Channel::F32("Y", noise.clone())]);
        let first = encode();
        let meta = exr::meta::MetaData::read_from_buffered(std::io::Cursor::new(&first), false).unwrap();
        assert_eq!(meta.headers[0].line_order, exr::meta::attribute::LineOrder::Increasing);
        assert_eq!(meta.headers[0].compression, exr::compression::Compression::ZIP16);
        for threads in [1, 2, 4] {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            for _ in 0..4 {
                assert!(
                    pool.install(encode) == first,
                    "EXR bytes changed with {threads} threads"
                );
            }
        }
    }

    #[test]
    fn destination_takes_the_format_from_the_extension_in_any_case() {
        let dir = scratch("destination");
        let both = [Format::Png, Format::Exr];
        assert_eq!(destination(&dir.join("a.PNG"), &both).unwrap().format, Format::Png);
        let exr = destination(&dir.join("a.Exr"), &both).unwrap();
        assert_eq!((exr.format, exr.is_file), (Format::Exr, true));
        let jpg = dir.join("x.jpg");
        assert_eq!(
            destination(&jpg, &both).unwrap_err().to_string(),
            format!(
                "{}: unsupported output format `.jpg`: expected .png or .exr",
                jpg.display()
            )
        );
        let bare = dir.join("x");
        assert!(
            destination(&bare, &[Format::Ply])
                .unwrap_err()
                .to_string()
                .ends_with("x: no extension to choose the output format by: expected .ply")
        );
        // A FIFO has no extension to go by: it takes the command's first format.
        let fifo = dir.join("pipe");
        mkfifo(&fifo);
        let d = destination(&fifo, &both).unwrap();
        assert_eq!((d.format, d.is_file), (Format::Png, false));
        assert_eq!(names(&dir), ["pipe"]);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_regular_file_is_replaced_keeping_its_permissions_and_no_temporary_file() {
        let dir = scratch("regular");
        let path = dir.join("x.png");
        write_atomic(&path, b"first").unwrap();
        std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o600)).unwrap();
        write_atomic(&path, b"second").unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"second");
        assert_eq!(std::fs::metadata(&path).unwrap().permissions().mode() & 0o777, 0o600);
        assert_eq!(names(&dir), ["x.png"]);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn symlinks_are_followed_to_their_target_which_is_replaced() {
        let dir = scratch("symlink");
        std::fs::create_dir(dir.join("real")).unwrap();
        std::fs::write(dir.join("real/target.png"), b"old").unwrap();
        std::os::unix::fs::symlink("real/target.png", dir.join("one.png")).unwrap();
        std::os::unix::fs::symlink("one.png", dir.join("two.png")).unwrap();
        write_atomic(&dir.join("two.png"), b"new").unwrap();
        assert_eq!(std::fs::read(dir.join("real/target.png")).unwrap(), b"new");
        for link in ["one.png", "two.png"] {
            assert!(
                std::fs::symlink_metadata(dir.join(link))
                    .unwrap()
                    .file_type()
                    .is_symlink()
            );
        }
        assert_eq!(names(&dir.join("real")), ["target.png"]);
        // A dangling link gets its target created, and stays a link.
        std::os::unix::fs::symlink("real/later.png", dir.join("dangling.png")).unwrap();
        write_atomic(&dir.join("dangling.png"), b"made").unwrap();
        assert_eq!(std::fs::read(dir.join("real/later.png")).unwrap(), b"made");
        assert!(
            std::fs::symlink_metadata(dir.join("dangling.png"))
                .unwrap()
                .file_type()
                .is_symlink()
        );
        // A loop is an error naming the link, not a hang.
        std::os::unix::fs::symlink("loop-b", dir.join("loop-a")).unwrap();
        std::os::unix::fs::symlink("loop-a", dir.join("loop-b")).unwrap();
        let err = write_atomic(&dir.join("loop-a"), b"x").unwrap_err().to_string();
        assert!(err.contains("loop-a") && err.contains("symbolic links"), "{err}");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn read_only_files_directories_and_missing_folders_are_refused_by_name() {
        let dir = scratch("refused");
        let ro = dir.join("ro.png");
        std::fs::write(&ro, b"keep").unwrap();
        std::fs::set_permissions(&ro, std::fs::Permissions::from_mode(0o444)).unwrap();
        let err = write_atomic(&ro, b"lost").unwrap_err().to_string();
        assert_eq!(
            err,
            format!("{}: is read-only (no write permission): not replacing it", ro.display())
        );
        assert_eq!(std::fs::read(&ro).unwrap(), b"keep");
        // Through a link, the message names both.
        std::os::unix::fs::symlink("ro.png", dir.join("link.png")).unwrap();
        let err = write_atomic(&dir.join("link.png"), b"lost").unwrap_err().to_string();
        assert!(
            err.contains("link.png: its link target") && err.contains("is read-only"),
            "{err}"
        );
        assert_eq!(std::fs::read(&ro).unwrap(), b"keep");
        let sub = dir.join("sub.png");
        std::fs::create_dir(&sub).unwrap();
        let err = write_atomic(&sub, b"x").unwrap_err().to_string();
        assert_eq!(err, format!("{}: is a directory: expected a file path", sub.display()));
        let through = dir.join("ro.png").join("y.png");
        let err = write_atomic(&through, b"x").unwrap_err().to_string();
        assert!(
            err.starts_with(&format!("{}: cannot be created: ", through.display()))
                && err.ends_with("ro.png is not a folder"),
            "{err}"
        );
        assert_eq!(names(&dir), ["link.png", "ro.png", "sub.png"]);
        let nested = dir.join("made").join("deeper").join("y.png");
        write_atomic(&nested, b"y").unwrap();
        assert_eq!(std::fs::read(&nested).unwrap(), b"y");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn folders_made_for_a_run_are_removed_again_only_while_empty() {
        let dir = scratch("folders");
        let made = create_folders(&dir.join("a/b/c")).unwrap();
        assert_eq!(made, [dir.join("a"), dir.join("a/b"), dir.join("a/b/c")]);
        assert!(create_folders(&dir.join("a/b")).unwrap().is_empty());
        std::fs::write(dir.join("a/b/kept.png"), b"x").unwrap();
        remove_empty_folders(&made);
        assert_eq!(names(&dir.join("a/b")), ["kept.png"]);
        std::fs::remove_file(dir.join("a/b/kept.png")).unwrap();
        remove_empty_folders(&made);
        assert!(names(&dir).is_empty());
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_fifo_is_written_in_place_and_stays_a_fifo() {
        use std::io::Read;
        use std::os::unix::fs::FileTypeExt;
        let dir = scratch("fifo");
        let fifo = dir.join("pipe.png");
        mkfifo(&fifo);
        let reader = {
            let fifo = fifo.clone();
            std::thread::spawn(move || {
                let mut bytes = Vec::new();
                std::fs::File::open(fifo).unwrap().read_to_end(&mut bytes).unwrap();
                bytes
            })
        };
        write_atomic(&fifo, b"through the pipe").unwrap();
        assert_eq!(reader.join().unwrap(), b"through the pipe");
        assert!(std::fs::symlink_metadata(&fifo).unwrap().file_type().is_fifo());
        assert_eq!(names(&dir), ["pipe.png"]);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
