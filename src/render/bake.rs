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

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use rayon::prelude::*;

use super::frame::paint_color;
use super::{Model, Progress};
use crate::budget::Budget;
use crate::error::{Error, Result};
use crate::light::Lighting;
use crate::output::{self, BitDepth, alias, gltf};
use crate::scene::Scene;
use crate::surface::geometry::Surface;
use crate::surface::load;
use crate::uvmaps;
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

/// Most texels of padding a bake or a flow map takes round each UV chart.
pub const MAX_PADDING: u32 = 256;

/// The underpainting's share of the surface colour, where no stroke covers a texel: a little
/// darker than the strokes, as the render's underpainting (direct light × 0.6 plus 0.15 of the
/// colour) is.
const UNDERPAINTING: f32 = 0.7;

/// Checks that `surface` has a texture space to bake into: UVs, and on every part some triangle
/// with UV area (a part of a mesh without UVs is given zero UVs when another mesh has some).
/// Errors name `input` and the part, and say what is baked: `what` ("its painting", "its flow").
pub fn check_uvs(surface: &Surface, input: &Path, what: &str) -> Result<()> {
    if surface.uvs.is_empty() {
        return Err(Error::mesh(
            input,
            format!("has no UVs (texture coordinates), so there is no texture space to bake {what} into"),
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
                "part `{}` has no UVs (texture coordinates, or all of them at one point), so there is no texture space to bake {what} into",
                surface.parts[p].name
            ),
        )),
        None => Ok(()),
    }
}

/// The strokes of `model`'s paint layers, in painting order (layer, rank, id), ready for the texel
/// compositor, coloured as `color` says.
pub fn texel_strokes(model: &Model, color: BakeColor) -> Vec<TexelStroke> {
    let lighting = Lighting::new(&model.look.lighting, &model.camera(), model.geometry.bounds);
    let reach = super::occlusion_reach(model.geometry.bounds);
    let light = match color {
        BakeColor::Albedo => None,
        BakeColor::Reference => Some((&lighting, reach)),
    };
    let mut strokes: Vec<(usize, u32, TexelStroke)> = Vec::new();
    for (i, layer) in model.paint.layers.iter().enumerate() {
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
    let surface = &model.geometry.surface;
    let texel_surface = TexelSurface::new(surface, spec.size, spec.size);
    let strokes = texel_strokes(model, spec.color);
    let under = |t: u32, bary: glam::Vec2| surface.albedo(t as usize, bary) * UNDERPAINTING;
    texels::composite(
        surface,
        &texel_surface,
        &strokes,
        &model.paint.brushes,
        &under,
        spec.padding,
        progress,
    )
}

/// How a bake's glTF is written.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Container {
    /// `NAME.gltf` with `NAME.bin` and the textures beside it.
    Gltf,
    /// One binary `NAME.glb` holding the geometry and the colour and normal textures.
    Glb,
}

/// The files of a bake named `name`, the glTF first: `NAME.gltf` and `NAME.bin` (or one
/// `NAME.glb` holding them and the two textures), `NAME.color.png` (8-bit sRGB), `NAME.height.png`
/// (16-bit: the paint height through the scene's shader levels, 0..1) and `NAME.normal.png` (the
/// tangent-space normal map of that height, at the shader's relief per texel). A `.glb` keeps only
/// the height map beside it: no glTF material takes one.
pub fn bake_files(model: &Model, maps: &TexelMaps, name: &str, container: Container) -> Vec<(String, Vec<u8>)> {
    let (w, h) = (maps.width, maps.height);
    let shader = &model.look.shader;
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
    let color = output::encode_png(&maps.color, w, h, BitDepth::Eight);
    let normal = output::encode_rgb_png(&relief.normal_map(shader.relief), w, h);
    let height = (file("height.png"), relief.encode_png());
    match container {
        Container::Gltf => {
            let maps_uri = gltf::MaterialMaps {
                base_color: &file("color.png"),
                normal: &file("normal.png"),
            };
            let (json, bin) = gltf::encode_gltf(&model.geometry.surface, name, &file("bin"), &maps_uri);
            vec![
                (file("gltf"), json.into_bytes()),
                (file("bin"), bin),
                (file("color.png"), color),
                height,
                (file("normal.png"), normal),
            ]
        }
        Container::Glb => {
            let embedded = gltf::EmbeddedMaps {
                base_color: &color,
                normal: &normal,
            };
            vec![
                (file("glb"), gltf::encode_glb(&model.geometry.surface, name, &embedded)),
                height,
            ]
        }
    }
}

/// The names of the files [`bake_files`] writes for `name` in `container`, so they can be checked
/// before the work.
pub fn bake_file_names(name: &str, container: Container) -> Vec<String> {
    let suffixes: &[&str] = match container {
        Container::Gltf => &["gltf", "bin", "color.png", "height.png", "normal.png"],
        Container::Glb => &["glb", "height.png"],
    };
    suffixes.iter().map(|suffix| format!("{name}.{suffix}")).collect()
}

/// `files` as outputs of `-o dir`, for the aliasing check.
pub fn bake_outputs<'a>(dir: &Path, names: impl IntoIterator<Item = &'a String>) -> Vec<alias::Output> {
    names
        .into_iter()
        .map(|n| alias::Output::new("-o", dir.join(n)))
        .collect()
}

/// Writes `files` (of [`bake_files`], the glTF first) into `dir` all together, after loading the
/// glTF back with the project's own loader: it must give the model's triangles and its base
/// colour texture at the maps' size, or nothing is written. A file that would replace one the
/// bake read (its mesh, a texture, the scene) is refused first.
pub fn write_bake(model: &Model, files: &[(String, Vec<u8>)], dir: &Path, size: u32) -> Result<()> {
    alias::refuse_aliases(&bake_outputs(dir, files.iter().map(|(n, _)| n)))?;
    let gltf_name = &files[0].0;
    gltf::write_folder(dir, files, |staged| {
        let meshes = load::load_gltf(&staged.join(gltf_name))?;
        let triangles: usize = meshes.iter().map(|(_, _, m)| m.triangles.len()).sum();
        let texture = meshes
            .iter()
            .flat_map(|(_, _, m)| &m.parts)
            .find_map(|p| p.texture.as_ref());
        let expected = model.geometry.surface.triangles.len();
        match texture {
            Some(t) if triangles == expected && (t.width, t.height) == (size, size) => Ok(()),
            _ => Err(Error::mesh(
                &dir.join(gltf_name),
                format!(
                    "the glTF written does not load back as baked: {triangles} triangles for {expected}, texture {:?} for {size}x{size}",
                    texture.map(|t| (t.width, t.height))
                ),
            )),
        }
    })
}

/// Pairs of parts whose UVs cover the same texels of the `size`² maps, by name, with how many
/// texels (those of the part rasterised first, once per covering triangle of the other), most
/// first. The maps hold one paint per texel, so there one part's paint is lost to
/// the other's. A texel counts when its centre lies inside a triangle of each part by more than a
/// hundredth of a texel, so charts that only share an edge do not overlap.
pub fn uv_overlaps(surface: &Surface, size: u32) -> Vec<(String, String, usize)> {
    const NONE: u32 = u32::MAX;
    let n = size as usize;
    let mut owner = vec![NONE; n * n];
    let mut shared: std::collections::BTreeMap<(u32, u32), usize> = Default::default();
    for (tri, &part) in surface.triangles.iter().zip(&surface.triangle_part) {
        let uv = tri.map(|i| surface.uvs[i as usize] * size as f32);
        let area = (uv[1] - uv[0]).perp_dot(uv[2] - uv[0]).abs();
        // Barycentric k times twice the area is the distance to the edge opposite corner k times
        // that edge's length.
        let edges = [
            (uv[2] - uv[1]).length(),
            (uv[0] - uv[2]).length(),
            (uv[1] - uv[0]).length(),
        ];
        uvmaps::bake::raster(uv, n, n, |x, y, bary| {
            if (0..3).any(|k| bary[k] * area <= 0.01 * edges[k]) {
                return;
            }
            let slot = &mut owner[y * n + x];
            if *slot == NONE {
                *slot = part;
            } else if *slot != part {
                *shared.entry(((*slot).min(part), (*slot).max(part))).or_default() += 1;
            }
        });
    }
    let mut pairs: Vec<(String, String, usize)> = shared
        .into_iter()
        .map(|((a, b), texels)| {
            let name = |p: u32| surface.parts[p as usize].name.clone();
            (name(a), name(b), texels)
        })
        .collect();
    pairs.sort_by_key(|p| std::cmp::Reverse(p.2));
    pairs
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

/// What a bake wrote, for its summary line.
#[derive(Debug, Clone)]
pub struct BakeReport {
    /// The glTF or GLB written.
    pub file: PathBuf,
    /// Side of the square maps, texels.
    pub size: u32,
    /// Texels under a stroke.
    pub painted: usize,
    /// Texels inside a UV chart.
    pub inside: usize,
    /// Triangles of the model.
    pub triangles: usize,
    /// Wall time of preparing the model, then of baking its maps.
    pub times: (Duration, Duration),
}

/// What a bake reports as it goes.
#[derive(Clone, Copy)]
pub struct BakeHooks<'a> {
    /// The one-time stages, as they start.
    pub stage: Progress<'a>,
    /// The texel rows baked so far, of the map's side.
    pub rows: &'a (dyn Fn(usize) + Sync),
    /// What the bake does that its user may not expect (parts whose UVs overlap).
    pub warn: &'a (dyn Fn(&str) + Sync),
}

/// `impasto bake`: the model of `scene` (made from `input`) prepared, its paint layers
/// composited in its texture space and written into the folder `out` as `NAME.gltf` with its
/// files, or as `out` itself when it ends in `.glb`. Every file is checked before the work: none
/// may be a folder, read-only or one of the bake's inputs.
pub fn bake_scene(
    scene: &Scene,
    budget: &Budget,
    (input, out): (&Path, &Path),
    spec: &BakeSpec,
    hooks: BakeHooks,
) -> Result<BakeReport> {
    let BakeHooks { stage, rows, warn } = hooks;
    if !SIZES.contains(&spec.size) {
        return Err(Error::Usage(format!(
            "--size {}: expected {} to {} texels a side",
            spec.size,
            SIZES.start(),
            SIZES.end()
        )));
    }
    if spec.padding > MAX_PADDING {
        return Err(Error::Usage(format!(
            "--padding {}: expected 0 to {MAX_PADDING} texels",
            spec.padding
        )));
    }
    let glb = out.extension().is_some_and(|e| e.eq_ignore_ascii_case("glb"));
    // A `.glb` goes into its own folder, named as -o says; a folder takes the input's name.
    let (dir, name, container) = match glb {
        true => {
            let dir = out
                .parent()
                .filter(|p| !p.as_os_str().is_empty())
                .unwrap_or(Path::new("."));
            (dir, bake_name(out), Container::Glb)
        }
        false => (out, bake_name(input), Container::Gltf),
    };
    if glb && out.is_dir() {
        return Err(Error::Usage(format!(
            "-o {}: is a folder; a .glb output is a file (give a folder without .glb for NAME.gltf and its files)",
            out.display()
        )));
    }
    if dir.exists() && !dir.is_dir() {
        return Err(Error::Usage(format!(
            "-o {}: is not a folder; bake writes NAME.gltf, NAME.bin and three PNGs into a folder, or NAME.glb and its height map with -o NAME.glb",
            dir.display()
        )));
    }
    let names = bake_file_names(&name, container);
    gltf::check_folder(dir, &names)?;
    crate::input::note_read(input);
    alias::refuse_aliases(&bake_outputs(dir, &names))?;
    let texels = spec.size as u64 * spec.size as u64;
    budget.check(&[], texels, &format!("--size {}", spec.size))?;
    let start = Instant::now();
    let resolved = super::resolve_within(scene, budget, stage)?;
    // The textures are read now too, before the one-time work.
    alias::refuse_aliases(&bake_outputs(dir, &names))?;
    for text in resolved.inputs().warnings() {
        warn(text);
    }
    let model = resolved.build(stage);
    check_uvs(&model.geometry.surface, input, "its painting")?;
    let overlaps = uv_overlaps(&model.geometry.surface, spec.size);
    if !overlaps.is_empty() {
        let pairs: Vec<String> = overlaps
            .iter()
            .map(|(a, b, texels)| format!("`{a}` and `{b}` ({texels} texels)"))
            .collect();
        warn(&format!(
            "{}: the UVs of parts {} overlap at --size {}, so the baked maps there hold one part's paint over the other's",
            input.display(),
            pairs.join(", "),
            spec.size
        ));
    }
    let prepared = start.elapsed();
    let maps = bake(&model, spec, rows);
    let baked = start.elapsed() - prepared;
    let files = bake_files(&model, &maps, &name, container);
    write_bake(&model, &files, dir, spec.size)?;
    Ok(BakeReport {
        file: dir.join(&files[0].0),
        size: spec.size,
        painted: maps.stroke_id.iter().filter(|&&i| i != 0).count(),
        inside: maps.inside.iter().filter(|&&i| i).count(),
        triangles: model.geometry.surface.triangles.len(),
        times: (prepared, baked),
    })
}
