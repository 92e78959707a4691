//! A `[[layer]]` resolved: its placement, stroke style, brushes, colours and painter's mix.

use std::sync::Arc;

use glam::Vec3;

use crate::color::{self, FleshPreset, Mix};
use crate::error::Result;
use crate::paint::brush::Brush;
use crate::paint::direction::Direction;
use crate::paint::pattern::PatternTexture;
use crate::paint::view::PathStyle;
use crate::particles::seed::Placement;
use crate::scene::{LayerSpec, Scene, Seg};
use crate::surface::geometry::Surface;
use crate::vocab::{FlowMode, LayerColor, LayerKind, LayerPlacement};

use super::{masks, pattern};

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

/// Layer `i` of the scene resolved: its placement, its uv pattern, its stroke style with its
/// brushes (added to `brushes`), its colours and its mix.
pub(super) fn paint_layer(
    scene: &Scene,
    surface: &Surface,
    i: usize,
    flesh: Option<&FleshPreset>,
    brushes: &mut Vec<Brush>,
) -> Result<PaintLayer> {
    let spec = &scene.file.layers[i];
    let placement = masks::placement(scene, surface, i, spec)?;
    let pattern = match spec.placement {
        LayerPlacement::Uv => Some(Arc::new(pattern::uv_pattern(
            scene,
            surface,
            i,
            spec,
            &placement.parts,
        )?)),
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
        brushes: resolve_brush(scene, i, &spec.brush, brushes)?,
        direction: Direction {
            angle: spec.angle.to_radians(),
            group_turn: spec.group_turn.to_radians(),
            group_size: spec.group_size * size,
            jitter: spec.angle_jitter.to_radians(),
        },
    };
    Ok(PaintLayer {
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
        mix: layer_mix(spec, flesh),
    })
}

/// Where layer `i`'s particle count is set, for budget errors: its `spacing` or `amount` key (for
/// a bare mesh's default layers, the mesh file).
fn count_source(scene: &Scene, i: usize) -> String {
    let spec = &scene.file.layers[i];
    let key = if spec.amount.is_some() { "amount" } else { "spacing" };
    let at = scene.locate(&[Seg::Key("layer"), Seg::Index(i), Seg::Key(key)]);
    format!("{at}: layer `{}`", spec.name)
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

/// Brush names: a catalogue kind (`general`: its three variants), one profile (`long-2`), or a PNG path.
pub(super) fn resolve_brush(scene: &Scene, layer: usize, name: &str, brushes: &mut Vec<Brush>) -> Result<Vec<u16>> {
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
