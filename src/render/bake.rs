//! `impasto bake`: a prepared model's surface painting baked into its UV space as colour, height
//! and normal maps, and written as a glTF 2.0 that any viewer opens with the painted look.
//!
//! Every paint layer's strokes are those a render traces (the same particles, paths along the
//! flow, brushes, loads and painting order), composited per texel from their 3D geometry
//! (`uvmaps::texels`), so the maps have no seams and no UV-density dependence. Contour layers are
//! left out: their strokes follow one camera's silhouettes, which a model turned in a viewer does
//! not have; so is the backdrop.
//!
//! The colour is [`BakeColor::Albedo`] by default: a glTF viewer lights the model itself, and a
//! texture with the scene's shading in it would be lit twice, its shadows staying put while the
//! viewer's lights move. The paint keeps what makes it paint: the painter's mix (its lights'
//! members), the colour jitter and the palette's grade. `reference` bakes the render's lit colours
//! instead, for a viewer used unlit (an emissive or "shadeless" preview).

use std::path::Path;

use rayon::prelude::*;

use super::Model;
use super::frame::paint_color;
use crate::error::{Error, Result};
use crate::output::{self, BitDepth, alias, gltf};
use crate::shade::light::Lighting;
use crate::surface::geometry::Surface;
use crate::surface::load;
use crate::uvmaps::displace::Displacement;
use crate::uvmaps::texels::{self, TexelMaps, TexelStroke, TexelSurface};
use crate::vocab::{BakeColor, LayerKind};

/// What a bake makes.
#[derive(Debug, Clone, Copy)]
pub struct BakeSpec {
    /// Side of the square maps, texels.
    pub size: u32,
    /// Texels each chart is grown by past its border.
    pub padding: u32,
    /// Which colour the strokes take.
    pub color: BakeColor,
}

/// Texture sides `impasto bake` accepts: at 8192² a bake holds about 5 GB at its peak (the
/// texels' surface points, their paint twice while the charts are padded, the maps), 75 bytes a
/// texel, which the budget's 120 bytes a pixel covers.
pub const SIZES: std::ops::RangeInclusive<u32> = 16..=8192;

/// Texels of padding by default: enough for the trilinear filtering of a 2048² map three mip
/// levels down (8 texels there are 1 at the fourth level).
pub const DEFAULT_PADDING: u32 = 8;

/// The underpainting's share of the surface colour, where no stroke covers a texel: a little
/// darker than the strokes, as the render's underpainting (direct light × 0.6 plus 0.15 of the
/// colour) is.
const UNDERPAINTING: f32 = 0.7;

/// Checks that `surface` has a texture space to bake into: UVs, and on every part some triangle
/// with UV area (a part of a mesh without UVs is given zero UVs when another mesh has some).
/// Errors name `input` and the part.
pub fn check_uvs(surface: &Surface, input: &Path) -> Result<()> {
    if surface.uvs.is_empty() {
        return Err(Error::mesh(
            input,
            "has no UVs (texture coordinates), so there is no texture space to bake its painting into",
        ));
    }
    let mut has_area = vec![false; surface.parts.len()];
    for (tri, &part) in surface.triangles.iter().zip(&surface.triangle_part) {
        let [a, b, c] = tri.map(|i| surface.uvs[i as usize]);
        if (b - a).perp_dot(c - a).abs() > 1e-12 {
            has_area[part as usize] = true;
        }
    }
    let painted: Vec<bool> = {
        let mut used = vec![false; surface.parts.len()];
        surface.triangle_part.iter().for_each(|&p| used[p as usize] = true);
        used
    };
    match (0..surface.parts.len()).find(|&p| painted[p] && !has_area[p]) {
        Some(p) => Err(Error::mesh(
            input,
            format!(
                "part `{}` has no UVs (texture coordinates), so there is no texture space to bake its painting into",
                surface.parts[p].name
            ),
        )),
        None => Ok(()),
    }
}

/// The strokes of `model`'s paint layers, in painting order (layer, rank, id), ready for the texel
/// compositor, coloured as `color` says.
pub fn texel_strokes(model: &Model, color: BakeColor) -> Vec<TexelStroke> {
    let lighting = Lighting::new(&model.lighting, &model.camera(), model.bounds);
    let reach = super::occlusion_reach(model.bounds);
    let light = match color {
        BakeColor::Albedo => None,
        BakeColor::Reference => Some((&lighting, reach)),
    };
    let mut strokes: Vec<(usize, u32, TexelStroke)> = Vec::new();
    for (i, layer) in model.layers.iter().enumerate() {
        if layer.spec.kind != LayerKind::Paint {
            continue;
        }
        let style = &layer.spec.style;
        let laid = (0..layer.particles.len()).into_par_iter().map(|k| {
            let p = &layer.particles[k];
            let surface = model.stroke(i, k);
            let width = style.size * p.size;
            let stroke = TexelStroke {
                path: TexelStroke::at_least_a_dab(surface.path, surface.tangent, width),
                half_width: 0.5 * width,
                color: paint_color(model, i, k, light),
                opacity: style.opacity,
                thickness: style.thickness * surface.load,
                dry: surface.dry,
                brush: surface.brush,
                part: p.part,
                triangle: p.triangle,
                id: p.id + 1,
            };
            (i, surface.rank, stroke)
        });
        strokes.par_extend(laid);
    }
    strokes.par_sort_unstable_by(|a, b| (a.0, a.1, a.2.id).cmp(&(b.0, b.1, b.2.id)));
    strokes.into_iter().map(|(_, _, s)| s).collect()
}

/// Bakes `model` (whose surface has UVs) as `spec` says; `progress(rows_done)` as texel rows
/// finish, out of `spec.size`.
pub fn bake(model: &Model, spec: &BakeSpec, progress: &(dyn Fn(usize) + Sync)) -> TexelMaps {
    let surface = &model.surface;
    let texel_surface = TexelSurface::new(surface, spec.size, spec.size);
    let strokes = texel_strokes(model, spec.color);
    let under = |t: u32, bary: glam::Vec2| surface.albedo(t as usize, bary) * UNDERPAINTING;
    texels::composite(
        surface,
        &texel_surface,
        &strokes,
        &model.brushes,
        &under,
        spec.padding,
        progress,
    )
}

/// The files of a bake named `name`: `NAME.gltf`, `NAME.bin`, `NAME.color.png` (8-bit sRGB),
/// `NAME.height.png` (16-bit: the paint height through the scene's shader levels, 0..1) and
/// `NAME.normal.png` (the tangent-space normal map of that height, at the shader's relief per
/// texel), in that order.
pub fn bake_files(model: &Model, maps: &TexelMaps, name: &str) -> Vec<(String, Vec<u8>)> {
    let (w, h) = (maps.width, maps.height);
    let shader = &model.shader;
    let [low, high] = shader.levels;
    let heights = maps
        .height_map
        .iter()
        .map(|&v| {
            ((v - low) / (high - low))
                .clamp(0.0, 1.0)
                .powf(1.0 / shader.levels_gamma)
        })
        .collect();
    let relief = Displacement {
        width: w,
        height: h,
        heights,
    };
    let file = |suffix: &str| format!("{name}.{suffix}");
    let maps_uri = gltf::MaterialMaps {
        base_color: &file("color.png"),
        normal: &file("normal.png"),
    };
    let (json, bin) = gltf::encode_gltf(&model.surface, name, &file("bin"), &maps_uri);
    vec![
        (file("gltf"), json.into_bytes()),
        (file("bin"), bin),
        (
            file("color.png"),
            output::encode_png(&maps.color, w, h, BitDepth::Eight),
        ),
        (file("height.png"), relief.encode_png()),
        (
            file("normal.png"),
            output::encode_rgb_png(&relief.normal_map(shader.relief), w, h),
        ),
    ]
}

/// The names of the files [`bake_files`] writes for `name`, so they can be checked before the work.
pub fn bake_file_names(name: &str) -> Vec<String> {
    ["gltf", "bin", "color.png", "height.png", "normal.png"]
        .map(|suffix| format!("{name}.{suffix}"))
        .to_vec()
}

/// `files` as outputs of `-o dir`, for the aliasing check.
pub fn bake_outputs<'a>(dir: &Path, names: impl IntoIterator<Item = &'a String>) -> Vec<alias::Output> {
    names
        .into_iter()
        .map(|n| alias::Output::new("-o", dir.join(n)))
        .collect()
}

/// Writes `files` (of [`bake_files`] for `name`) into `dir` all together, after loading the glTF
/// back with the project's own loader: it must give the model's triangles and its base colour
/// texture at the maps' size, or nothing is written. A file that would replace one the bake read
/// (its mesh, a texture, the scene) is refused first.
pub fn write_bake(model: &Model, files: &[(String, Vec<u8>)], dir: &Path, name: &str, size: u32) -> Result<()> {
    alias::refuse_aliases(&bake_outputs(dir, files.iter().map(|(n, _)| n)))?;
    gltf::write_folder(dir, files, |staged| {
        let path = staged.join(format!("{name}.gltf"));
        let meshes = load::load_gltf(&path)?;
        let triangles: usize = meshes.iter().map(|(_, _, m)| m.triangles.len()).sum();
        let texture = meshes
            .iter()
            .flat_map(|(_, _, m)| &m.parts)
            .find_map(|p| p.texture.as_ref());
        let expected = model.surface.triangles.len();
        match texture {
            Some(t) if triangles == expected && (t.width, t.height) == (size, size) => Ok(()),
            _ => Err(Error::mesh(
                &dir.join(format!("{name}.gltf")),
                format!(
                    "the glTF written does not load back as baked: {triangles} triangles for {expected}, texture {:?} for {size}x{size}",
                    texture.map(|t| (t.width, t.height))
                ),
            )),
        }
    })
}

/// The file name stem of a bake of `input`: its own stem, with every character but ASCII letters,
/// digits, `-`, `_` and `.` made `_`, so the glTF's URIs need no escaping.
pub fn bake_name(input: &Path) -> String {
    let stem = input
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let name: String = stem
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || "-_.".contains(c) {
                c
            } else {
                '_'
            }
        })
        .collect();
    if name.is_empty() { "bake".into() } else { name }
}
