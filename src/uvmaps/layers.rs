//! What a pattern is made of, as the user gives it (one layer by flags, or a TOML file of layers),
//! checked once into a [`PatternSpec`]: every file read, every value in range, every map of the
//! pattern's shape. Errors name the flag or `file:line:column` and the key.

use std::path::{Path, PathBuf};

use glam::Vec2;
use serde::Deserialize;
use tiny_skia::Mask;
use toml::Spanned;

use super::displace::Levels;
use super::maps::{self, ColourMap, FlowMap, Grid};
use super::stamp::{PatternLayer, PatternSpec, StampBrush};
use crate::error::{Error, Result};
use crate::paint::brush::Brush;

/// A value and where it was given: a flag (`--amount`) or `file:line:column`.
#[derive(Clone, Debug, PartialEq)]
pub struct Given<T> {
    /// The value.
    pub value: T,
    /// Where it came from, for errors.
    pub at: String,
}

impl<T> Given<T> {
    /// `value` given by `at`.
    pub fn new(value: T, at: impl Into<String>) -> Self {
        Given { value, at: at.into() }
    }

    fn error(&self, message: impl Into<String>) -> Error {
        Error::Scene {
            location: self.at.clone(),
            message: message.into(),
        }
    }
}

/// A map as written: a text (a file path, or `#rrggbb` for a colour) or numbers (a flow vector).
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(untagged)]
pub enum MapValue {
    /// A path, or a `#rrggbb` colour.
    Text(String),
    /// A uniform flow vector `[x, y]`.
    Numbers(Vec<f32>),
}

/// One layer as given.
#[derive(Clone, Debug, PartialEq)]
pub struct LayerInput {
    /// Its name.
    pub name: String,
    /// The colour map: an image path or `#rrggbb`.
    pub color: Given<MapValue>,
    /// The flow map: an image path or a vector `[x, y]` (x right, y up).
    pub flow: Given<MapValue>,
    /// A catalogue brush (`general`, `long-2`) or a greyscale image path.
    pub brush: Given<String>,
    /// The mask image, used unless `use_mask` is false.
    pub mask: Option<Given<String>>,
    /// Whether the mask is applied.
    pub use_mask: bool,
    /// The number of strokes.
    pub amount: Given<i64>,
    /// Stroke length, fraction of the pattern's width.
    pub stroke_size: Given<f64>,
    /// The other end of the stroke lengths (default: `stroke_size`, no variation).
    pub stroke_size_variation: Option<Given<f64>>,
}

/// A whole pattern as given.
#[derive(Clone, Debug, PartialEq)]
pub struct PatternInput {
    /// The folder relative paths are read from.
    pub base: PathBuf,
    /// `[width, height]` in pixels (default: the first layer's first image map's size).
    pub size: Option<Given<Vec<i64>>>,
    /// The seed.
    pub seed: u64,
    /// The layers, bottom first.
    pub layers: Vec<LayerInput>,
    /// Displacement levels `[black, white, gamma]`.
    pub levels: Option<Given<Vec<f32>>>,
    /// Displacement output range `[low, high]`.
    pub output_range: Option<Given<Vec<f32>>>,
    /// The normal map's slope of a unit height step across one pixel.
    pub normal_strength: Option<Given<f32>>,
}

/// What turns a pattern into its displacement and normal maps, checked.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ReliefSpec {
    /// The levels from luminance to height.
    pub levels: Levels,
    /// The normal map's slope of a unit height step across one pixel.
    pub normal_strength: f32,
}

/// The normal map's default strength: a full black-to-white step between neighbouring pixels
/// tilts the normal by 76° (atan 4), and a stroke's edge ramp of a few pixels by 40-60°.
pub const DEFAULT_NORMAL_STRENGTH: f32 = 4.0;

/// Most strokes in a layer: 10 M stamps take about ten minutes at the ~15k stamps/s tiny-skia
/// manages here.
const MAX_AMOUNT: i64 = 10_000_000;

/// Sides of a pattern, pixels: a 16k × 16k RGBA pattern is 1 GiB.
const MAX_SIDE: i64 = 16384;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FileKeys {
    size: Option<Spanned<Vec<i64>>>,
    seed: Option<u64>,
    displacement: Option<ReliefKeys>,
    #[serde(default)]
    layer: Vec<LayerKeys>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ReliefKeys {
    levels: Option<Spanned<Vec<f32>>>,
    output: Option<Spanned<Vec<f32>>>,
    normal_strength: Option<Spanned<f32>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct LayerKeys {
    name: Option<String>,
    color: Spanned<MapValue>,
    flow: Spanned<MapValue>,
    brush: Spanned<String>,
    mask: Option<Spanned<String>>,
    use_mask: Option<bool>,
    amount: Spanned<i64>,
    stroke_size: Spanned<f64>,
    stroke_size_variation: Option<Spanned<f64>>,
}

/// Reads a TOML file of layers (docs/uv-workflow.md, "Layers files"); paths in it are relative to it.
pub fn read_layers_file(path: &Path) -> Result<PatternInput> {
    let source = crate::input::read_text(path, crate::input::MAX_TEXT_BYTES).map_err(|e| Error::io(path, e))?;
    let at = |offset: usize| crate::error::location(Some(path), &source, offset);
    let keys: FileKeys = toml::from_str(&source).map_err(|e| Error::Scene {
        location: at(e.span().map_or(0, |s| s.start)),
        message: e.message().trim().to_string(),
    })?;
    let spanned = Spanning { path, source: &source };
    if keys.layer.is_empty() {
        return Err(Error::Scene {
            location: path.display().to_string(),
            message: "no [[layer]]: a pattern needs at least one".into(),
        });
    }
    let layers = keys
        .layer
        .into_iter()
        .enumerate()
        .map(|(i, l)| LayerInput {
            name: l.name.unwrap_or_else(|| format!("layer {}", i + 1)),
            color: spanned.of(l.color),
            flow: spanned.of(l.flow),
            brush: spanned.of(l.brush),
            mask: l.mask.map(|m| spanned.of(m)),
            use_mask: l.use_mask.unwrap_or(true),
            amount: spanned.of(l.amount),
            stroke_size: spanned.of(l.stroke_size),
            stroke_size_variation: l.stroke_size_variation.map(|v| spanned.of(v)),
        })
        .collect();
    let relief = keys.displacement;
    let (levels, output_range, normal_strength) = match relief {
        Some(r) => (
            r.levels.map(|v| spanned.of(v)),
            r.output.map(|v| spanned.of(v)),
            r.normal_strength.map(|v| spanned.of(v)),
        ),
        None => (None, None, None),
    };
    Ok(PatternInput {
        base: path.parent().map(Path::to_path_buf).unwrap_or_default(),
        size: keys.size.map(|v| spanned.of(v)),
        seed: keys.seed.unwrap_or(0),
        layers,
        levels,
        output_range,
        normal_strength,
    })
}

/// Turns the spans of a file's values into `file:line:column`.
struct Spanning<'a> {
    path: &'a Path,
    source: &'a str,
}

impl Spanning<'_> {
    fn of<T>(&self, s: Spanned<T>) -> Given<T> {
        let at = crate::error::location(Some(self.path), self.source, s.span().start);
        Given::new(s.into_inner(), at)
    }
}

/// The maps of a layer, read but not yet checked against the pattern's size.
struct LoadedLayer<'a> {
    input: &'a LayerInput,
    colour: ColourMap,
    flow: FlowMap,
    mask: Option<(PathBuf, Grid<1>)>,
    brushes: Vec<StampBrush>,
    amount: u32,
    sizes: (f32, f32),
}

/// Checks `input` and reads everything it names: after this, making the pattern cannot fail.
pub fn check(input: &PatternInput) -> Result<(PatternSpec, ReliefSpec)> {
    let relief = relief(input)?;
    let loaded: Vec<LoadedLayer> = input
        .layers
        .iter()
        .map(|l| load_layer(l, &input.base))
        .collect::<Result<_>>()?;
    let (width, height) = pattern_size(input, &loaded)?;
    check_work(&loaded, width, height)?;
    let mut layers = Vec::with_capacity(loaded.len());
    for l in loaded {
        let shape = |path: &Path, what: &str, size: Option<(u32, u32)>| match size {
            Some(s) => maps::check_shape(path, what, s, (width, height)),
            None => Ok(()),
        };
        if let MapValue::Text(p) = &l.input.color.value {
            shape(&input.base.join(p), "colour map", l.colour.size())?;
        }
        if let MapValue::Text(p) = &l.input.flow.value {
            shape(&input.base.join(p), "flow map", l.flow.size())?;
        }
        let mask = match &l.mask {
            Some((path, grid)) => {
                shape(path, "mask", Some((grid.width, grid.height)))?;
                Some(mask_at_size(grid, width, height))
            }
            None => None,
        };
        layers.push(PatternLayer {
            name: l.input.name.clone(),
            colour: l.colour,
            flow: l.flow,
            brushes: l.brushes,
            mask,
            amount: l.amount,
            stroke_size: l.sizes.0,
            stroke_size_variation: l.sizes.1,
        });
    }
    let spec = PatternSpec {
        width,
        height,
        seed: input.seed,
        layers,
    };
    Ok((spec, relief))
}

/// The most pixels a pattern may stamp, over all its layers' strokes: about a minute at the
/// 10-30 M stamped pixels a second tiny-skia manages here (20,000 strokes 51 px long on a 1024²
/// pattern take 1.8 s, 200 the pattern's width long 2.4 s).
const MAX_STAMPED_PIXELS: f64 = 1.5e9;

/// What a stroke costs beyond the pixels it covers, in pixels: its tint and set-up (a million
/// strokes 5 px long take 3.7 s).
const STROKE_OVERHEAD_PIXELS: f64 = 100.0;

/// Refuses layers whose strokes would stamp more than [`MAX_STAMPED_PIXELS`] in all, as the
/// render's particle budget bounds its strokes: each stroke covers its length squared over its
/// brush's aspect (the mean over its random length), at most the whole pattern. The error is at
/// the amount of the layer with the most work.
fn check_work(loaded: &[LoadedLayer], width: u32, height: u32) -> Result<()> {
    let (w, area) = (width as f64, width as f64 * height as f64);
    let work: Vec<(f64, f64)> = loaded
        .iter()
        .map(|l| {
            let (a, b) = (l.sizes.0 as f64 * w, l.sizes.1 as f64 * w);
            let aspect = l
                .brushes
                .iter()
                .map(|b| b.aspect() as f64)
                .fold(f64::MAX, f64::min)
                .max(1e-3);
            let stroke = ((a * a + a * b + b * b) / 3.0 / aspect).min(area);
            (stroke, l.amount as f64 * (STROKE_OVERHEAD_PIXELS + stroke))
        })
        .collect();
    let total: f64 = work.iter().map(|(_, w)| w).sum();
    if total <= MAX_STAMPED_PIXELS {
        return Ok(());
    }
    let (worst, (stroke, _)) = work
        .iter()
        .enumerate()
        .max_by(|a, b| a.1.1.total_cmp(&b.1.1))
        .expect("a pattern has a layer");
    let layer = &loaded[worst];
    Err(layer.input.amount.error(format!(
        "{}: {} strokes of about {} pixels each stamp about {} pixels in all layers, over the limit of {}; use fewer or shorter strokes, or a smaller pattern",
        layer.input.name,
        crate::budget::count(layer.amount as f64),
        crate::budget::count(*stroke),
        crate::budget::count(total),
        crate::budget::count(MAX_STAMPED_PIXELS)
    )))
}

fn relief(input: &PatternInput) -> Result<ReliefSpec> {
    let mut levels = Levels::default();
    let mut at = "the default levels".to_string();
    if let Some(l) = &input.levels {
        let [black, white, gamma] = l.value[..] else {
            return Err(l.error(format!(
                "levels: expected 3 numbers [black, white, gamma], found {}",
                l.value.len()
            )));
        };
        (levels.black, levels.white, levels.gamma) = (black, white, gamma);
        at = l.at.clone();
    }
    if let Some(r) = &input.output_range {
        let [low, high] = r.value[..] else {
            return Err(r.error(format!(
                "output range: expected 2 numbers [low, high], found {}",
                r.value.len()
            )));
        };
        (levels.out_low, levels.out_high) = (low, high);
        at = r.at.clone();
    }
    let levels = levels.checked(&at)?;
    let normal_strength = match &input.normal_strength {
        Some(s) if !(s.value.is_finite() && s.value > 0.0 && s.value <= 1000.0) => {
            return Err(s.error(format!(
                "normal strength {}: expected a number above 0, at most 1000",
                s.value
            )));
        }
        Some(s) => s.value,
        None => DEFAULT_NORMAL_STRENGTH,
    };
    Ok(ReliefSpec {
        levels,
        normal_strength,
    })
}

fn load_layer<'a>(input: &'a LayerInput, base: &Path) -> Result<LoadedLayer<'a>> {
    let colour = match &input.color.value {
        MapValue::Text(t) if t.starts_with('#') => ColourMap::Flat(maps::parse_hex_colour(t).ok_or_else(|| {
            input
                .color
                .error(format!("color `{t}`: expected #rrggbb or an image path"))
        })?),
        MapValue::Text(p) => maps::read_colour_map(&existing(base, p, &input.color, "colour map")?)?,
        MapValue::Numbers(_) => {
            return Err(input
                .color
                .error("color: expected an image path or #rrggbb, not numbers"));
        }
    };
    let flow = match &input.flow.value {
        MapValue::Text(p) => maps::read_flow_map(&existing(base, p, &input.flow, "flow map")?)?,
        MapValue::Numbers(v) => match v[..] {
            [x, y] if x.is_finite() && y.is_finite() && (x != 0.0 || y != 0.0) => FlowMap::Uniform(Vec2::new(x, y)),
            _ => {
                return Err(input
                    .flow
                    .error(format!("flow {v:?}: expected a vector [x, y], not zero")));
            }
        },
    };
    let mask = match (&input.mask, input.use_mask) {
        (Some(m), true) => {
            let path = existing(base, &m.value, m, "mask")?;
            let grid = maps::read_mask(&path)?;
            Some((path, grid))
        }
        _ => None,
    };
    let brushes = match Brush::catalogue_named(&input.brush.value) {
        Some(list) => list,
        None => {
            let path = existing(base, &input.brush.value, &input.brush, "brush")?;
            vec![Brush::from_png_file(&path).map_err(|m| input.brush.error(m))?]
        }
    };
    let amount = &input.amount;
    if !(1..=MAX_AMOUNT).contains(&amount.value) {
        return Err(amount.error(format!("amount {}: expected 1 to {MAX_AMOUNT} strokes", amount.value)));
    }
    let size = |s: &Given<f64>, key: &str| {
        if s.value.is_finite() && s.value > 0.0 && s.value <= 4.0 {
            Ok(s.value as f32)
        } else {
            Err(s.error(format!(
                "{key} {}: expected a fraction of the pattern's width above 0, at most 4",
                s.value
            )))
        }
    };
    let low = size(&input.stroke_size, "stroke_size")?;
    let high = match &input.stroke_size_variation {
        Some(v) => size(v, "stroke_size_variation")?,
        None => low,
    };
    Ok(LoadedLayer {
        input,
        colour,
        flow,
        mask,
        brushes: brushes.iter().map(StampBrush::new).collect(),
        amount: amount.value as u32,
        sizes: (low, high),
    })
}

/// `base/relative` when something is there (what is not a file is refused as it is read); else
/// an error at `given` naming the file.
fn existing<T>(base: &Path, relative: &str, given: &Given<T>, what: &str) -> Result<PathBuf> {
    let path = base.join(relative);
    if path.exists() {
        return Ok(path);
    }
    let extra = if what == "brush" {
        " and is not a catalogue brush (general, long, short, or e.g. long-2)"
    } else {
        ""
    };
    Err(given.error(format!("{what} {}: no such file{extra}", path.display())))
}

/// The pattern's size: as given, else the first image map of the first layer that has one.
fn pattern_size(input: &PatternInput, loaded: &[LoadedLayer]) -> Result<(u32, u32)> {
    if let Some(s) = &input.size {
        return match s.value[..] {
            [w, h] if (1..=MAX_SIDE).contains(&w) && (1..=MAX_SIDE).contains(&h) => Ok((w as u32, h as u32)),
            _ => Err(s.error(format!(
                "size {:?}: expected [width, height], each 1 to {MAX_SIDE} pixels",
                s.value
            ))),
        };
    }
    loaded
        .iter()
        .find_map(|l| {
            l.colour
                .size()
                .or(l.flow.size())
                .or(l.mask.as_ref().map(|(_, g)| (g.width, g.height)))
        })
        .ok_or_else(|| {
            Error::Usage("no image map gives the pattern's size (every colour and flow is uniform and there is no mask): give --size WxH or `size = [W, H]`".into())
        })
}

/// A mask grid resampled to the pattern's pixels, as the per-pixel alpha tiny-skia applies.
fn mask_at_size(grid: &Grid<1>, width: u32, height: u32) -> Mask {
    let mut mask = Mask::new(width, height).expect("the pattern's size is checked");
    let size = Vec2::new(width as f32, height as f32);
    for (i, m) in mask.data_mut().iter_mut().enumerate() {
        let (x, y) = ((i as u32 % width) as f32, (i as u32 / width) as f32);
        let uv = (Vec2::new(x, y) + 0.5) / size;
        *m = (grid.sample(uv)[0] * 255.0 + 0.5) as u8;
    }
    mask
}
