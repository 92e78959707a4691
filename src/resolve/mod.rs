//! The resolve stage: a checked `Scene` in, a `Spec` out: every mesh loaded and placed into one
//! `Surface`, part and guide names turned into indices, brushes loaded, colours linear, every
//! choice a typed value. Everything that can still fail because of the scene fails here, naming
//! the scene key; the stages after it read no scene text and cannot fail. It is the only stage
//! that sees `crate::scene`.

use std::sync::Arc;

use glam::{EulerRot, Mat4, Quat, Vec3};

use crate::budget::{Budget, LayerDemand};
use crate::color::{self, FleshPreset, Grade, Mix};
use crate::error::{Error, Result};
use crate::field::flow::{self, FeaturePoints, Guide, GuideShape, Guides, Topology};
use crate::impasto::Shader;
use crate::input::Inputs;
use crate::light::{Environment, Rig, RigLight, Shape as LightShape};
use crate::paint::brush::Brush;
use crate::paint::direction::Direction;
use crate::paint::pattern::PatternTexture;
use crate::paint::view::PathStyle;
use crate::particles::seed::{self, Count, Density, ID_RANK_BITS, LayerPlan, Mask, Placement, Region, Shape};
use crate::scene::{EnvironmentSpec, LayerSpec, LightSpec, Scene, Seg, SelectSpec};
use crate::surface::geometry::{self, MAX_TEXTURE_SIDE, MeshData, Surface, Texture};
use crate::surface::walk::Adjacency;
use crate::surface::{head, load};
use crate::uvmaps;
use crate::vocab::{
    Bulge, Channel, EnvironmentKind, Flesh, FlowMode, LayerColor, LayerKind, LayerPlacement, LightKind, Palette, UpAxis,
};

/// Grid cell of the built-in head in metres (~1.6 mm: 100k+ triangles).
pub const HEAD_CELL: f32 = head::DEFAULT_CELL;

/// How far from the origin a placed model may reach, in world units: a triangle area is the norm
/// of a cross product of edges, whose square (up to 1.6e37 for edges of 2e9) must stay inside
/// f32; at 1e30 the BVH builder runs for minutes.
const MAX_COORDINATE: f32 = 1e9;

/// Parts a model may have: each costs a few hundred bytes per layer and frame, and no real head
/// has more than a few hundred.
const MAX_PARTS: usize = 1 << 20;

/// A scene resolved against its model: typed, indexed and loaded, ready for `render::prepare`.
pub struct Spec {
    /// Seed of every random choice.
    pub seed: u64,
    /// The model, every mesh placed in world units.
    pub surface: Surface,
    /// The welded mesh the flow field and the walks work on.
    pub topology: Topology,
    /// Triangle neighbours across welded edges, for tracing stroke paths.
    pub adjacency: Adjacency,
    /// Per-vertex mean curvature, when some layer's mask needs it.
    pub curvature: Option<Vec<f32>>,
    /// World up, and the direction the model faces.
    pub up: Vec3,
    /// The direction the model faces (its front), for automatic framing.
    pub front: Vec3,
    /// How the scene's camera is placed.
    pub camera: CameraRig,
    /// The lighting, relative to the camera.
    pub lighting: Rig,
    /// The impasto pass's settings.
    pub shader: Shader,
    /// The bare canvas and the painted backdrop.
    pub canvas: CanvasLook,
    /// The palette's colour grade (or none).
    pub grade: Grade,
    /// Flow guides, resolved against the model.
    pub guides: Guides,
    /// The flesh the model is painted in ([`color::flesh`]), when it brought no colour of its own
    /// and the scene's `flesh` is not "off".
    pub flesh: Option<FleshPreset>,
    /// With `flesh`: the per-vertex broad mean curvature its zones are read from
    /// ([`flow::broad_mean_curvature`], [`color::Zones`]).
    pub zone_curvature: Option<Vec<f32>>,
    /// The layers of paint, in painting order.
    pub layers: Vec<PaintLayer>,
    /// Every brush the layers and the backdrop use; layers refer to them by index.
    pub brushes: Vec<Brush>,
    /// Brushes the backdrop's strokes pick from.
    pub background_brushes: Vec<u16>,
    /// A fully opaque brush, for flow streaks.
    pub solid_brush: Vec<u16>,
    /// Where the camera is set, for errors about the view.
    pub camera_source: String,
    /// Every file resolving read (the scene file, meshes, material libraries, textures, brushes
    /// and their height maps, masks, uv layers' pattern files and their maps, the environment
    /// image), each with the checksum of its bytes.
    pub inputs: Inputs,
}

/// The scene's camera: framed automatically around some parts, or placed.
#[derive(Debug, Clone)]
pub enum CameraRig {
    /// Frames the given points from an angle around the model.
    Framed {
        /// The points to fit (the vertices of the framed parts, or all).
        points: Vec<Vec3>,
        /// Degrees around the up axis from the front, and above the centre.
        azimuth: f32,
        /// Degrees above the model's centre.
        elevation: f32,
        /// Fraction of the frame height the points fill.
        fill: f32,
        /// Vertical field of view, degrees.
        fov: f32,
    },
    /// An eye looking at a target.
    Placed {
        /// World position of the eye.
        eye: Vec3,
        /// World point looked at.
        target: Vec3,
        /// Vertical field of view, degrees.
        fov: f32,
    },
}

/// The canvas: its bare ground and weave, and the backdrop painted around the figure.
#[derive(Debug, Clone)]
pub struct CanvasLook {
    /// Linear colour of the bare canvas.
    pub ground: Vec3,
    /// Backdrop stroke colours, linear; empty = bare canvas.
    pub background: Vec<Vec3>,
    /// Backdrop stroke width in pixels at 1024 px image height.
    pub background_size: f32,
    /// Height of the weave relief.
    pub weave: f32,
}

/// Where a layer's stroke colours come from, resolved.
#[derive(Debug, Clone)]
pub enum ColorSource {
    /// The lit part colour (Meier's reference picture).
    Reference,
    /// The unlit part colour.
    Base,
    /// A fixed linear colour, lit.
    Fixed(Vec3),
    /// Linear colours laid over the model in noise-shaped regions of `scale` world units, lit.
    Field {
        /// The field's colours, linear.
        colors: Vec<Vec3>,
        /// Size of the regions, world units.
        scale: f32,
    },
}

/// How a layer's strokes look: sizes, paint and brushes.
#[derive(Debug, Clone)]
pub struct StrokeStyle {
    /// Stroke width in world units at size factor 1.
    pub size: f32,
    /// Length as a multiple of width.
    pub length: f32,
    /// Opacity 0..1.
    pub opacity: f32,
    /// Height an opaque stroke adds.
    pub thickness: f32,
    /// 0..1: the driest a stroke can be.
    pub dryness: f32,
    /// 0..1: how far the paint runs out towards a stroke's end.
    pub runout: f32,
    /// 0..1: how far a stroke takes up the wet paint beneath.
    pub pickup: f32,
    /// Brush indices a stroke picks from.
    pub brushes: Vec<u16>,
    /// How its strokes turn from the flow.
    pub direction: Direction,
}

impl StrokeStyle {
    /// How the strokes lie on the surface.
    pub fn path_style(&self) -> PathStyle<'_> {
        PathStyle {
            size: self.size,
            length: self.length,
            brushes: &self.brushes,
            dryness: self.dryness,
            direction: self.direction,
        }
    }
}

/// One layer of paint, resolved.
#[derive(Debug, Clone)]
pub struct PaintLayer {
    /// The layer's name.
    pub name: String,
    /// Strokes along the flow, or contour lines along the silhouettes.
    pub kind: LayerKind,
    /// Where its particles go and how many.
    pub placement: Placement,
    /// Where its particle count is set (its `spacing` or `amount` key), for budget errors.
    pub count_source: String,
    /// Where its stroke `size` is set, for errors about the view.
    pub size_source: String,
    /// The flow its strokes follow.
    pub flow: FlowMode,
    /// How its strokes look.
    pub style: StrokeStyle,
    /// Where its colours come from.
    pub color: ColorSource,
    /// 0..1: how far each stroke's colour is jittered.
    pub color_jitter: f32,
    /// 0..1: the share of shadowed strokes that take the complementary hue.
    pub accents: f32,
    /// The spacing along the flow as a multiple of the spacing (1: blue noise, no stripes).
    pub spacing_along: f32,
    /// An underpainting: the broad ground the hatching is laid on.
    pub underpainting: bool,
    /// The painter's mix its strokes are broken in, if any.
    pub mix: Option<Mix>,
    /// A `placement = "uv"` layer's pattern map, stamped when the scene loads (its `placement`
    /// then seeds no particles).
    pub pattern: Option<Arc<PatternTexture>>,
}

/// The largest side of a uv layer's pattern: its lookup pyramid (five f32 a texel, a third more
/// for the levels, and the stroke indices) takes 450 MB at 4096², 1.8 GB at 8192².
const MAX_UV_PATTERN_SIDE: u32 = 4096;

/// Layer `i`'s pattern (`spec.pattern`, a layers file), stamped with its displacement and stroke
/// indices, after checking that every part it covers (`parts`, empty for all) has UVs to look it
/// up with: a part whose triangles span no UV area (a mesh without UVs gets zero UVs) is refused.
fn uv_pattern(scene: &Scene, surface: &Surface, i: usize, spec: &LayerSpec, parts: &[u32]) -> Result<PatternTexture> {
    let mut uv_area = vec![0.0f32; surface.parts.len()];
    if !surface.uvs.is_empty() {
        for (tri, &part) in surface.triangles.iter().zip(&surface.triangle_part) {
            let [a, b, c] = tri.map(|v| surface.uvs[v as usize]);
            uv_area[part as usize] += (b - a).perp_dot(c - a).abs();
        }
    }
    let covered: Vec<u32> = if parts.is_empty() {
        (0..surface.parts.len() as u32).collect()
    } else {
        parts.to_vec()
    };
    let at = |k: &'static str| [Seg::Key("layer"), Seg::Index(i), Seg::Key(k)];
    if let Some(&bare) = covered
        .iter()
        .find(|&&p| uv_area[p as usize] <= 0.0 || uv_area[p as usize].is_nan())
    {
        return Err(scene.error(
            &at(if spec.parts.is_empty() { "placement" } else { "parts" }),
            format!(
                "layer `{}` has placement = \"uv\", and part `{}` has no UVs to look its pattern up with; paint that part with a surface layer, or leave it out of `parts`",
                spec.name, surface.parts[bare as usize].name
            ),
        ));
    }
    let path = scene.resolve(spec.pattern.as_deref().unwrap_or_default());
    let input = uvmaps::layers::read_layers_file(&path).map_err(|e| match e {
        Error::Io { source, .. } => scene.error(
            &at("pattern"),
            format!("cannot read the pattern layers file {}: {source}", path.display()),
        ),
        other => other,
    })?;
    let (pattern_spec, relief) = uvmaps::layers::check(&input)?;
    if pattern_spec.width.max(pattern_spec.height) > MAX_UV_PATTERN_SIDE {
        return Err(scene.error(
            &at("pattern"),
            format!(
                "the pattern is {} × {}: a uv layer's pattern may be at most {MAX_UV_PATTERN_SIDE} pixels a side (its lookup pyramid takes 27 bytes a pixel)",
                pattern_spec.width, pattern_spec.height
            ),
        ));
    }
    let strokes: u64 = pattern_spec.layers.iter().map(|l| l.amount as u64).sum();
    if strokes >= 1 << ID_RANK_BITS {
        return Err(scene.error(
            &at("pattern"),
            format!(
                "the pattern has {strokes} strokes; a layer's stroke ids hold at most {}",
                (1u64 << ID_RANK_BITS) - 1
            ),
        ));
    }
    let pattern = uvmaps::generate(&pattern_spec);
    let displacement = uvmaps::displace::displacement(&pattern, &relief.levels);
    Ok(PatternTexture::new(
        pattern.width(),
        pattern.height(),
        pattern.premultiplied(),
        &displacement.heights,
        uvmaps::stroke_indices(&pattern_spec),
    ))
}

/// When the model brings no colour of its own (every part a plain grey or white base colour or
/// the loaders' clay for a missing material, no texture, no vertex colours) and `flesh` is not
/// off, gives its parts the flesh's underpainting colour and returns true, so its strokes are
/// painted in the flesh. A model with some colour keeps it all: the default portrait's white
/// shirt stays white.
fn paint_plain_parts_as_flesh(surface: &mut Surface, flesh: Option<FleshPreset>) -> bool {
    let plain = flesh.is_some()
        && surface.colors.is_empty()
        && surface
            .parts
            .iter()
            .all(|part| part.texture.is_none() && (color::is_plain(part.base_color) || part.base_color == load::CLAY));
    if plain {
        surface
            .parts
            .iter_mut()
            .for_each(|part| part.base_color = color::flesh_base());
    }
    plain
}

/// Resolves a checked scene: loads and places its meshes, resolves every name against the model,
/// loads brushes and mask textures, and types every value. Every file it reads goes into the
/// spec's `inputs`.
pub fn resolve(scene: &Scene) -> Result<Spec> {
    let (spec, inputs) = crate::input::record(|| {
        if let Some(path) = &scene.path {
            crate::input::note_bytes(path, scene.source().as_bytes());
        }
        resolve_unrecorded(scene)
    });
    spec.map(|spec| Spec { inputs, ..spec })
}

/// `resolve`'s work, whose file reads `resolve` records.
fn resolve_unrecorded(scene: &Scene) -> Result<Spec> {
    let f = &scene.file;
    let (mut surface, up) = load_surface(scene)?;
    let flesh = color::flesh(flesh_preset(f.flesh, f.palette));
    let flesh = paint_plain_parts_as_flesh(&mut surface, flesh)
        .then_some(flesh)
        .flatten();
    let front = if up == Vec3::Z { -Vec3::Y } else { Vec3::Z };
    let camera = camera_rig(scene, &surface)?;
    let topology = Topology::new(&surface);
    let adjacency = Adjacency::from_welded(&surface, &topology.welded);
    let needs_curvature = f.layers.iter().any(|l| l.masks.iter().any(|m| m.curvature.is_some()));
    let curvature = needs_curvature.then(|| flow::mean_curvature(&topology));
    let zone_curvature = flesh.map(|_| flow::broad_mean_curvature(&topology, color::ZONE_RADIUS));
    let mut brushes: Vec<Brush> = Vec::new();
    let mut layers = Vec::new();
    for (i, spec) in f.layers.iter().enumerate() {
        let placement = placement(scene, &surface, i, spec)?;
        let pattern = match spec.placement {
            LayerPlacement::Uv => Some(Arc::new(uv_pattern(scene, &surface, i, spec, &placement.parts)?)),
            LayerPlacement::Surface => None,
        };
        let size = spec.size.unwrap_or(0.0);
        let style = StrokeStyle {
            size,
            length: spec.length,
            opacity: spec.opacity,
            thickness: spec.thickness,
            // Underpainting is laid loaded: a dry stroke breaks and leaves the base bare.
            dryness: if spec.underpainting { 0.0 } else { spec.dryness },
            runout: spec.runout,
            pickup: spec.pickup,
            brushes: resolve_brush(scene, i, &spec.brush, &mut brushes)?,
            direction: Direction {
                angle: spec.angle.to_radians(),
                group_turn: spec.group_turn.to_radians(),
                group_size: spec.group_size * size,
                jitter: spec.angle_jitter.to_radians(),
            },
        };
        layers.push(PaintLayer {
            name: spec.name.clone(),
            kind: spec.kind,
            placement,
            pattern,
            count_source: count_source(scene, i),
            size_source: scene.locate(&[Seg::Key("layer"), Seg::Index(i), Seg::Key("size")]),
            flow: spec.flow,
            style,
            color: color_source(spec),
            color_jitter: spec.color_jitter,
            accents: spec.accents,
            spacing_along: spec.spacing_along,
            underpainting: spec.underpainting,
            mix: layer_mix(spec, flesh.as_ref()),
        });
    }
    // The backdrop is always painted with the general brushes of the catalogue.
    let background_brushes = resolve_brush(scene, 0, "general", &mut brushes)?;
    brushes.push(Brush::from_opacity("solid", 2, 2, vec![1.0; 4]));
    let solid_brush = vec![(brushes.len() - 1) as u16];
    let palette = f.palette.map(color::palette);
    let c = &f.canvas;
    // A palette's backdrop applies unless the scene names its own colours.
    let background = match palette {
        Some((_, colors)) if c.background == crate::scene::CanvasSpec::default().background => colors.to_vec(),
        _ => c.background.clone(),
    };
    let guides = Guides::new(guides(scene, &surface)?, &surface, &topology);
    Ok(Spec {
        seed: f.seed,
        camera,
        lighting: lighting(scene)?,
        shader: f.shader.shader(),
        canvas: CanvasLook {
            ground: c.ground.linear(),
            background: background.iter().map(|c| c.linear()).collect(),
            background_size: c.background_size,
            weave: c.weave,
        },
        grade: palette.map_or(Grade::NONE, |(g, _)| g),
        guides,
        flesh,
        layers,
        brushes,
        background_brushes,
        solid_brush,
        camera_source: scene.locate(&[Seg::Key("camera")]),
        inputs: Inputs::default(),
        surface,
        topology,
        adjacency,
        curvature,
        zone_curvature,
        up,
        front,
    })
}

impl Spec {
    /// Plans every layer's seeding and checks the whole, with an image of `pixels`, against
    /// `budget`, before anything of the layers' size is allocated.
    pub fn plan(&self, budget: &Budget, pixels: u64, image_source: &str) -> Result<Vec<LayerPlan>> {
        let layers: Vec<(String, &Placement)> = self
            .layers
            .iter()
            .map(|l| (l.count_source.clone(), &l.placement))
            .collect();
        plan_seeding(
            &self.surface,
            self.curvature.as_deref(),
            self.seed,
            &layers,
            budget,
            pixels,
            image_source,
        )
    }

    /// Seeds the layers as planned.
    pub fn seed(&self, plans: Vec<LayerPlan>) -> Vec<Vec<seed::Particle>> {
        self.layers
            .iter()
            .zip(plans)
            .map(|(l, plan)| {
                seed::seed_planned(
                    &self.surface,
                    &self.adjacency,
                    self.curvature.as_deref(),
                    self.seed,
                    &l.placement,
                    plan,
                )
            })
            .collect()
    }
}

/// The scene's lighting in the rig frame: its preset's lights and its own, the scene's
/// environment (an image loaded here) or the preset's. `mirror` is the scene's; `prepare` flips
/// it when the face turns the other way.
pub fn lighting(scene: &Scene) -> Result<Rig> {
    let spec = &scene.file.lighting;
    let (preset_lights, preset_environment) = crate::scene::preset(spec.preset);
    let lights = preset_lights.iter().chain(&spec.lights).map(rig_light).collect();
    let env = spec.environment.as_ref().unwrap_or(&preset_environment);
    let scaled = |c: Option<[f32; 3]>, default: [f32; 3]| Vec3::from(c.unwrap_or(default)) * env.intensity;
    let environment = match env.kind {
        EnvironmentKind::Uniform => Environment::uniform(scaled(env.color, EnvironmentSpec::COLOR)),
        EnvironmentKind::Gradient => Environment::gradient(
            scaled(env.zenith, EnvironmentSpec::ZENITH),
            scaled(env.horizon, EnvironmentSpec::HORIZON),
            scaled(env.ground, EnvironmentSpec::GROUND),
        ),
        EnvironmentKind::Image => {
            let at = [Seg::Key("lighting"), Seg::Key("environment"), Seg::Key("image")];
            let path = scene.resolve(env.image.as_deref().unwrap_or_default());
            let (pixels, w, h) = environment_image(&path).map_err(|why| scene.error(&at, why))?;
            let pixels: Vec<Vec3> = pixels.into_iter().map(|c| c * env.intensity).collect();
            Environment::image(&pixels, w, h, env.rotate.unwrap_or(0.0).to_radians())
        }
    };
    Ok(Rig {
        mirror: spec.mirror,
        exposure: spec.exposure,
        lights,
        environment,
    })
}

/// One `[[lighting.light]]` (checked: its kind's keys and only those), defaults filled in.
fn rig_light(l: &LightSpec) -> RigLight {
    let v = |p: Option<[f32; 3]>| Vec3::from(p.unwrap_or_default());
    let position = v(l.position);
    let target = v(l.target);
    let shape = match l.kind {
        LightKind::Directional => LightShape::Directional {
            direction: v(l.direction),
            radius: l.size.unwrap_or(LightSpec::SIZE).to_radians(),
        },
        LightKind::Point => LightShape::Point { position },
        LightKind::Spot => {
            let outer = l.angle.unwrap_or(LightSpec::ANGLE).to_radians();
            LightShape::Spot {
                position,
                target,
                outer,
                inner: outer * (1.0 - l.falloff.unwrap_or(LightSpec::FALLOFF)),
            }
        }
        LightKind::Rect => LightShape::Rect {
            position,
            target,
            width: l.width.unwrap_or(LightSpec::SIDE),
            height: l.height.unwrap_or(LightSpec::SIDE),
        },
        LightKind::Disk => LightShape::Disk {
            position,
            target,
            radius: l.radius.unwrap_or(LightSpec::RADIUS),
        },
    };
    RigLight {
        shape,
        color: Vec3::from(l.color) * l.intensity,
    }
}

/// Bytes a pixel an environment image takes beyond its decoded samples: its RGB conversion (12
/// as floats), its linear pixels and their scaled copy (12 each).
const ENVIRONMENT_BYTES_PER_PIXEL: u64 = 36;

/// An environment image's pixels in linear RGB with its size: an EXR as it is, any other
/// format (PNG) decoded from sRGB.
fn environment_image(path: &std::path::Path) -> std::result::Result<(Vec<Vec3>, usize, usize), String> {
    let img = crate::input::image(path, MAX_TEXTURE_SIDE, ENVIRONMENT_BYTES_PER_PIXEL)
        .map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    let (w, h) = (img.width(), img.height());
    if w == 0 || h == 0 {
        return Err(format!(
            "{} is {w} × {h} pixels: an environment image must be 1..{MAX_TEXTURE_SIDE} pixels a side",
            path.display()
        ));
    }
    // Float samples (an EXR) are scene-linear already.
    let linear = matches!(
        img,
        image::DynamicImage::ImageRgb32F(_) | image::DynamicImage::ImageRgba32F(_)
    );
    let pixels = if linear {
        img.to_rgb32f()
            .pixels()
            .map(|p| Vec3::from(p.0).max(Vec3::ZERO))
            .collect()
    } else {
        img.to_rgb8()
            .pixels()
            .map(|p| Vec3::from(p.0.map(crate::srgb::to_linear)))
            .collect()
    };
    Ok((pixels, w as usize, h as usize))
}

/// Plans the seeding of `layers` (each with where its count is set) on `surface` and checks their
/// particles and memory, with an image of `pixels`, against `budget`.
pub fn plan_seeding(
    surface: &Surface,
    curvature: seed::Curvature,
    seed_value: u64,
    layers: &[(String, &Placement)],
    budget: &Budget,
    pixels: u64,
    image_source: &str,
) -> Result<Vec<LayerPlan>> {
    let plans: Vec<LayerPlan> = layers
        .iter()
        .map(|(_, place)| seed::plan_layer(surface, curvature, seed_value, place))
        .collect();
    let demands: Vec<LayerDemand> = layers
        .iter()
        .zip(&plans)
        .map(|((source, _), plan)| LayerDemand {
            source: source.clone(),
            particles: plan.particles(),
            candidates: plan.candidates(),
        })
        .collect();
    budget.check(&demands, pixels, image_source)?;
    Ok(plans)
}

/// Where layer `i`'s particle count is set, for budget errors: its `spacing` or `amount` key (for
/// a bare mesh's default layers, the mesh file).
fn count_source(scene: &Scene, i: usize) -> String {
    let spec = &scene.file.layers[i];
    let key = if spec.amount.is_some() { "amount" } else { "spacing" };
    let at = scene.locate(&[Seg::Key("layer"), Seg::Index(i), Seg::Key(key)]);
    format!("{at}: layer `{}`", spec.name)
}

/// The flesh a scene asks for: its `flesh`, else its palette's, else 1887's.
fn flesh_preset(flesh: Option<Flesh>, palette: Option<Palette>) -> Flesh {
    flesh.unwrap_or(match palette {
        Some(Palette::Orsay1889) => Flesh::Orsay1889,
        Some(Palette::Paris1887) | None => Flesh::Paris1887,
    })
}

/// A layer's painter's mix: its own `mix` (none when its bands are empty), or, unset, the flesh's
/// when the model is painted in flesh and the layer paints the model's colour.
fn layer_mix(spec: &LayerSpec, flesh: Option<&FleshPreset>) -> Option<Mix> {
    match &spec.mix {
        Some(m) if m.light.is_empty() => None,
        Some(m) => Some(Mix {
            bands: [&m.light, &m.halftone, &m.shadow]
                .map(|band| band.iter().map(|c| color::to_oklab(c.linear())).collect()),
            amount: m.amount,
            value_gain: 1.0,
        }),
        None => match spec.color {
            LayerColor::Reference | LayerColor::Base => flesh.map(|f| f.mix(color::FLESH_MIX_AMOUNT)),
            LayerColor::Field | LayerColor::Fixed(_) => None,
        },
    }
}

fn color_source(spec: &LayerSpec) -> ColorSource {
    match spec.color {
        LayerColor::Reference => ColorSource::Reference,
        LayerColor::Base => ColorSource::Base,
        LayerColor::Fixed(c) => ColorSource::Fixed(c.linear()),
        LayerColor::Field => ColorSource::Field {
            colors: spec.field_colors.iter().map(|c| c.linear()).collect(),
            scale: spec.field_scale,
        },
    }
}

/// The camera the scene asks for: placed, or framing the named parts (or all of the model).
fn camera_rig(scene: &Scene, surface: &Surface) -> Result<CameraRig> {
    let c = &scene.file.camera;
    Ok(match c.position {
        Some(p) => CameraRig::Placed {
            eye: Vec3::from(p),
            target: c.target.map(Vec3::from).unwrap_or_else(|| {
                let (lo, hi) = surface.bounds();
                0.5 * (lo + hi)
            }),
            fov: c.fov,
        },
        None => {
            let at = [Seg::Key("camera"), Seg::Key("frame")];
            let parts = part_indices(scene, surface, &c.frame, &at)?;
            CameraRig::Framed {
                points: framed_points(surface, &parts),
                azimuth: c.azimuth,
                elevation: c.elevation,
                fill: c.fill,
                fov: c.fov,
            }
        }
    })
}

/// The vertices automatic framing fits: those of `parts`, or all.
fn framed_points(surface: &Surface, parts: &[u32]) -> Vec<Vec3> {
    if parts.is_empty() {
        return surface.positions.clone();
    }
    let mut used = vec![false; surface.positions.len()];
    for (tri, part) in surface.triangles.iter().zip(&surface.triangle_part) {
        if parts.contains(part) {
            for &v in tri {
                used[v as usize] = true;
            }
        }
    }
    surface
        .positions
        .iter()
        .zip(&used)
        .filter(|(_, u)| **u)
        .map(|(p, _)| *p)
        .collect()
}

/// Loads and places every mesh of a scene into one surface; also returns the world up axis.
pub fn load_surface(scene: &Scene) -> Result<(Surface, Vec3)> {
    let f = &scene.file;
    let mut loaded = Vec::new();
    // The cap on one file holds for the whole scene: counted as each mesh loads, so at most one
    // file's worth past it is ever held.
    let mut triangles = 0u64;
    for (i, m) in f.meshes.iter().enumerate() {
        let items: Vec<(String, Mat4, MeshData)> = match &m.path {
            Some(p) => load::load_mesh_file(&scene.resolve(p))?,
            None => vec![("head".into(), Mat4::IDENTITY, load::builtin_head(HEAD_CELL))],
        };
        triangles += items.iter().map(|(_, _, d)| d.triangles.len() as u64).sum::<u64>();
        if triangles > load::MAX_TRIANGLES {
            return Err(scene.error(
                &[Seg::Key("mesh"), Seg::Index(i)],
                format!(
                    "the scene's meshes place {} triangles up to this one, of {} meshes: the limit is {} in all",
                    crate::budget::count(triangles as f64),
                    f.meshes.len(),
                    crate::budget::count(load::MAX_TRIANGLES as f64)
                ),
            ));
        }
        loaded.push(items);
    }
    let up = match f.camera.up {
        UpAxis::Z => Vec3::Z,
        UpAxis::Y => Vec3::Y,
        UpAxis::Auto => detect_up(loaded.iter().flatten()),
    };
    let mut placed = Vec::new();
    for (i, (m, items)) in f.meshes.iter().zip(loaded).enumerate() {
        let transform = Mat4::from_scale_rotation_translation(
            Vec3::splat(m.scale),
            Quat::from_euler(
                EulerRot::XYZ,
                m.rotate[0].to_radians(),
                m.rotate[1].to_radians(),
                m.rotate[2].to_radians(),
            ),
            Vec3::from(m.translate),
        );
        let fit = match m.fit {
            Some(height) => fit_matrix(&items, up, height).ok_or_else(|| {
                scene.error(
                    &[Seg::Key("mesh"), Seg::Index(i), Seg::Key("fit")],
                    format!("the mesh is flat along the up axis {up}, so it has no height to fit; choose another up axis (`--up`, `camera.up`) or drop `fit`"),
                )
            })?,
            None => Mat4::IDENTITY,
        };
        let original: Vec<String> = items
            .iter()
            .flat_map(|(_, _, d)| d.parts.iter().map(|p| p.name.clone()))
            .collect();
        for old in m.parts.keys() {
            if !original.contains(old) {
                return Err(scene.error(
                    &[Seg::Key("mesh"), Seg::Index(i), Seg::Key("parts")],
                    format!(
                        "the mesh has no part `{old}` to rename; its parts are: {}",
                        original.join(", ")
                    ),
                ));
            }
        }
        for (name, local, mut data) in items {
            for part in &mut data.parts {
                if let Some(new) = m.parts.get(&part.name) {
                    part.name = new.clone();
                }
            }
            let name = m.name.clone().unwrap_or(name);
            let model = transform * fit * local;
            check_placement(scene, i, &name, &model, &data)?;
            placed.push((name, model, data));
        }
    }
    let surface = Surface::assemble(placed);
    if surface.parts.len() > MAX_PARTS {
        return Err(scene.error(
            &[Seg::Key("mesh")],
            format!(
                "the model has {} parts, more than the {MAX_PARTS} a scene can paint; merge groups in the mesh file",
                surface.parts.len()
            ),
        ));
    }
    let (lo, hi) = surface.bounds();
    if (hi - lo).max_element() <= 0.0 {
        return Err(scene.error(
            &[Seg::Key("mesh")],
            "the placed model has no size: all its vertices are at one point",
        ));
    }
    Ok((surface, up))
}

/// Refuses a placement that makes a mesh non-finite, flat or lost in f32 rounding. The map is
/// affine, so the images of the bounding box's corners bound those of all vertices.
fn check_placement(scene: &Scene, i: usize, name: &str, model: &Mat4, data: &MeshData) -> Result<()> {
    let at = [Seg::Key("mesh"), Seg::Index(i)];
    let (lo, hi) = geometry::bounds(&data.positions);
    let corners: Vec<Vec3> = (0..8)
        .map(|k| {
            let pick = |bit: usize, a: f32, b: f32| if k & bit == 0 { a } else { b };
            model.transform_point3(Vec3::new(pick(1, lo.x, hi.x), pick(2, lo.y, hi.y), pick(4, lo.z, hi.z)))
        })
        .collect();
    let (plo, phi) = geometry::bounds(&corners);
    if !model.is_finite() || !plo.is_finite() || !phi.is_finite() {
        return Err(scene.error(
            &at,
            format!("placing mesh `{name}` (its translate, rotate, scale and fit) gives non-finite coordinates"),
        ));
    }
    let extent = (phi - plo).max_element();
    let reach = plo.abs().max(phi.abs()).max_element();
    if reach > MAX_COORDINATE {
        return Err(scene.error(
            &at,
            format!(
                "placing mesh `{name}` puts it {reach:.3e} from the origin, beyond the {MAX_COORDINATE:.0e} units the renderer works in (areas and the BVH overflow f32); check its scale, fit and translate"
            ),
        ));
    }
    // f32 resolves about 1e-7 of a coordinate: below 1e-5 of it a mesh collapses to a few points.
    if (hi - lo).max_element() > 0.0 && !(extent > 1e-5 * reach && extent > 1e-30) {
        return Err(scene.error(
            &at,
            format!(
                "placing mesh `{name}` leaves it {extent:.3e} across at {reach:.3e} from the origin, too small for f32 coordinates to hold its shape; check its scale, fit and translate"
            ),
        ));
    }
    if model.determinant().abs() <= f32::MIN_POSITIVE {
        return Err(scene.error(
            &at,
            format!("placing mesh `{name}` flattens it: its transform is singular (scale 0 along some axis)"),
        ));
    }
    Ok(())
}

/// The scene's flow guides, their part names resolved.
fn guides(scene: &Scene, surface: &Surface) -> Result<Vec<Guide>> {
    let mut out = Vec::new();
    for (i, g) in scene.file.guides.iter().enumerate() {
        let at = [Seg::Key("guide"), Seg::Index(i), Seg::Key("parts")];
        let parts = part_indices(scene, surface, &g.parts, &at)?;
        let shape = if let Some(d) = g.direction {
            GuideShape::Direction(Vec3::from(d))
        } else if let Some(c) = &g.curve {
            GuideShape::Curve(c.iter().map(|p| Vec3::from(*p)).collect())
        } else if let Some(c) = g.around {
            GuideShape::Around(Vec3::from(c))
        } else if let Some(name) = &g.isolines {
            let at = [Seg::Key("guide"), Seg::Index(i), Seg::Key("isolines")];
            let part = part_indices(scene, surface, std::slice::from_ref(name), &at)?[0];
            let mut points: Vec<Vec3> = (0..surface.triangles.len())
                .filter(|&t| surface.triangle_part[t] == part)
                .flat_map(|t| surface.triangles[t].map(|v| surface.positions[v as usize]))
                .collect();
            points.sort_by(|a, b| {
                a.to_array()
                    .partial_cmp(&b.to_array())
                    .unwrap_or(std::cmp::Ordering::Equal)
            });
            points.dedup();
            GuideShape::Isolines(FeaturePoints::new(points, g.radius + g.falloff))
        } else {
            GuideShape::From(Vec3::from(g.from.unwrap_or_default()))
        };
        let radius = if matches!(shape, GuideShape::Direction(_)) {
            f32::INFINITY
        } else {
            g.radius
        };
        out.push(Guide {
            shape,
            parts,
            radius,
            falloff: g.falloff,
            weight: g.weight,
        });
    }
    Ok(out)
}

/// Part names → indices; an unknown name is an error at `at` listing the model's parts.
fn part_indices(scene: &Scene, surface: &Surface, names: &[String], at: &[Seg]) -> Result<Vec<u32>> {
    let mut parts = Vec::new();
    for (k, name) in names.iter().enumerate() {
        match surface.part_index(name) {
            Some(p) => parts.push(p as u32),
            None => {
                let known: Vec<&str> = surface.parts.iter().map(|p| p.name.as_str()).collect();
                let mut at = at.to_vec();
                at.push(Seg::Index(k));
                return Err(scene.error(
                    &at,
                    format!("no part named `{name}`; the model's parts are: {}", known.join(", ")),
                ));
            }
        }
    }
    Ok(parts)
}

/// A density or mask region in world space.
fn region(s: &SelectSpec) -> Option<Region> {
    let shape = if let Some(s) = &s.sphere {
        Shape::Sphere {
            centre: s.centre.into(),
            radius: s.radius,
        }
    } else if let Some(b) = &s.cuboid {
        Shape::Box {
            centre: b.centre.into(),
            half: Vec3::from(b.size) * 0.5,
        }
    } else if let Some(p) = &s.plane {
        Shape::Plane {
            point: p.point.into(),
            normal: Vec3::from(p.normal).normalize_or(Vec3::Y),
        }
    } else {
        return None;
    };
    Some(Region {
        shape,
        falloff: s.falloff.unwrap_or(0.0),
        invert: s.invert,
    })
}

/// Resolves a layer's parts, count, density regions and masks into a seeding placement.
fn placement(scene: &Scene, surface: &Surface, i: usize, spec: &LayerSpec) -> Result<Placement> {
    let at = [Seg::Key("layer"), Seg::Index(i), Seg::Key("parts")];
    let parts = part_indices(scene, surface, &spec.parts, &at).map_err(|e| match e {
        Error::Scene { location, message } => Error::Scene {
            location,
            message: format!("layer `{}`: {message}", spec.name),
        },
        other => other,
    })?;
    let count = match (spec.amount, spec.spacing) {
        (Some(n), _) => Count::Amount(n),
        (None, Some(d)) => Count::Spacing(d),
        (None, None) => Count::Amount(0),
    };
    // The scene's check made each density entry exactly one region with a scale.
    let density = spec
        .density
        .iter()
        .filter_map(|d| {
            Some(Density {
                region: region(d)?,
                scale: d.scale?,
            })
        })
        .collect();
    let mut masks = Vec::new();
    for (k, m) in spec.masks.iter().enumerate() {
        let mask = if let Some(region) = region(m) {
            Mask::Region(region)
        } else if let Some(c) = m.vertex_color {
            Mask::VertexColor(match c {
                Channel::R => 0,
                Channel::G => 1,
                Channel::B => 2,
            })
        } else if let Some(t) = &m.texture {
            let path = scene.resolve(t);
            let at = [Seg::Key("layer"), Seg::Index(i), Seg::Key("mask"), Seg::Index(k)];
            if surface.uvs.is_empty() {
                return Err(scene.error(
                    &at,
                    "a texture mask is looked up with the mesh's UVs, and the model has none (the built-in head has none); use a region, `facing` or `curvature` mask",
                ));
            }
            let texture =
                Texture::read(&path).map_err(|e| scene.error(&at, format!("mask texture {}: {e}", path.display())))?;
            Mask::Texture(std::sync::Arc::new(texture))
        } else if let Some(d) = m.facing {
            Mask::Facing {
                direction: Vec3::from(d).normalize_or(Vec3::Y),
                falloff: m.falloff.unwrap_or(0.5),
            }
        } else if let (Some(bulge), Some(radius)) = (m.curvature, m.radius) {
            Mask::Curvature {
                convex: bulge == Bulge::Convex,
                scale: 1.0 / radius,
            }
        } else {
            unreachable!("the scene's check gives every mask exactly one selector and a curvature mask its radius")
        };
        masks.push(mask);
    }
    Ok(Placement {
        layer: i as u16,
        parts,
        count,
        density,
        masks,
        size_variation: spec.size_variation,
    })
}

/// Brush names: a catalogue kind (`general`: its three variants), one profile (`long-2`), or a PNG path.
fn resolve_brush(scene: &Scene, layer: usize, name: &str, brushes: &mut Vec<Brush>) -> Result<Vec<u16>> {
    let add = |b: Brush, brushes: &mut Vec<Brush>| {
        if let Some(i) = brushes.iter().position(|o| o.name == b.name) {
            return i as u16;
        }
        brushes.push(b);
        (brushes.len() - 1) as u16
    };
    if let Some(named) = Brush::catalogue_named(name) {
        return Ok(named.into_iter().map(|b| add(b, brushes)).collect());
    }
    let path = scene.resolve(name);
    let at = [Seg::Key("layer"), Seg::Index(layer), Seg::Key("brush")];
    if !path.exists() {
        return Err(scene.error(
            &at,
            format!("brush `{name}` is neither a catalogue brush (general, long, short, or e.g. long-2) nor a file: {} does not exist", path.display()),
        ));
    }
    let brush = Brush::from_png_file(&path).map_err(|m| scene.error(&at, format!("brush: {m}")))?;
    Ok(vec![add(brush, brushes)])
}

/// Guesses the up axis of meshes that do not say: +Y (glTF's rule and most OBJ exporters') unless
/// the model is clearly tallest along Z.
fn detect_up<'a>(items: impl Iterator<Item = &'a (String, Mat4, MeshData)>) -> Vec3 {
    let points: Vec<Vec3> = items
        .flat_map(|(_, m, d)| d.positions.iter().map(move |p| m.transform_point3(*p)))
        .collect();
    let (lo, hi) = geometry::bounds(&points);
    let e = hi - lo;
    if e.z > 1.25 * e.y && e.z >= e.x {
        Vec3::Z
    } else {
        Vec3::Y
    }
}

/// Scales and centres a mesh so its extent along `up` is `height`, its centre at the origin;
/// `None` when the mesh is flat along `up` (under 1e-9 of its largest extent: zero but for rounding).
fn fit_matrix(items: &[(String, Mat4, MeshData)], up: Vec3, height: f32) -> Option<Mat4> {
    let points: Vec<Vec3> = items
        .iter()
        .flat_map(|(_, m, d)| d.positions.iter().map(move |p| m.transform_point3(*p)))
        .collect();
    let (lo, hi) = geometry::bounds(&points);
    let extent = (hi - lo).dot(up).abs();
    (extent > 1e-9 * (hi - lo).max_element() && extent > 0.0)
        .then(|| Mat4::from_scale(Vec3::splat(height / extent)) * Mat4::from_translation(-0.5 * (lo + hi)))
}
