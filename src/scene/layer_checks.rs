//! The checks of a `[[layer]]`: a surface layer's counts, sizes and mix, a uv layer's pattern, and
//! the numbers of its density and mask entries.

use super::checks::{RELIEF_LIMIT, Range, WORLD_LIMIT};
use super::layer::MAX_MIX_MEMBERS;
use super::{DensitySpec, MaskSelector, MaskSpec, RegionShape, Scene, Seg};
use crate::error::Result;
use crate::vocab::{LayerColor, LayerKind, LayerPlacement};

impl Scene {
    pub(super) fn check_layer(&self, i: usize) -> Result<()> {
        let layers = &self.file.layers;
        let l = &layers[i];
        let at = |k: &'static str| [Seg::Key("layer"), Seg::Index(i), Seg::Key(k)];
        // `--set layer.NAME.KEY` and `--layer NAME` could not reach a blank name.
        if l.name.trim().is_empty() {
            return Err(self.error(
                &at("name"),
                "layer name is empty: expected a name (--set and --layer use it)",
            ));
        }
        if l.placement == LayerPlacement::Uv {
            return self.check_uv_layer(i);
        }
        if l.pattern.is_some() {
            return Err(self.error(&at("pattern"), "`pattern` needs `placement = \"uv\"`"));
        }
        if l.underpainting && l.kind != LayerKind::Paint {
            return Err(self.error(
                &at("underpainting"),
                "an underpainting lays strokes: kind must be \"paint\"",
            ));
        }
        if l.underpainting && !l.masks.is_empty() {
            return Err(self.error(
                &at("underpainting"),
                "an underpainting covers its parts: it takes no `[[layer.mask]]`",
            ));
        }
        match (l.amount, l.spacing) {
            (Some(0), _) => return Err(self.error(&at("amount"), "amount must be at least 1")),
            (Some(_), None) => {}
            (None, Some(s)) => self.number(&at("spacing"), s, Range::Positive(WORLD_LIMIT))?,
            _ => {
                return Err(self.error(
                    &[Seg::Key("layer"), Seg::Index(i)],
                    format!("layer `{}` needs exactly one of `amount` or `spacing`", l.name),
                ));
            }
        }
        // Stripes thin a blue-noise layer: 20 spacings apart along the flow keeps one stroke in 20.
        self.number(&at("spacing_along"), l.spacing_along, Range::Within(1.0, 20.0))?;
        if l.spacing_along > 1.0 && l.spacing.is_none() {
            return Err(self.error(&at("spacing_along"), "spacing_along needs `spacing`, not `amount`"));
        }
        let Some(size) = l.size else {
            return Err(self.error(
                &[Seg::Key("layer"), Seg::Index(i)],
                format!(
                    "missing key `size` in [[layer]] `{}`: a surface layer needs its stroke width",
                    l.name
                ),
            ));
        };
        self.number(&at("size"), size, Range::Positive(WORLD_LIMIT))?;
        // Longer strokes than 100 widths are lines, and their walk's cost grows with the length.
        self.number(&at("length"), l.length, Range::Within(0.5, 100.0))?;
        for (k, v) in [
            ("size_variation", l.size_variation),
            ("color_jitter", l.color_jitter),
            ("accents", l.accents),
            ("dryness", l.dryness),
            ("runout", l.runout),
            ("pickup", l.pickup),
            ("opacity", l.opacity),
        ] {
            self.number(&at(k), v, Range::Within(0.0, 1.0))?;
        }
        self.number(&at("thickness"), l.thickness, Range::Within(0.0, RELIEF_LIMIT))?;
        // A line field turns by at most a quarter turn either way: 100° is -80°.
        self.number(&at("angle"), l.angle, Range::Within(-90.0, 90.0))?;
        self.number(&at("group_turn"), l.group_turn, Range::Within(0.0, 90.0))?;
        self.number(&at("angle_jitter"), l.angle_jitter, Range::Within(0.0, 90.0))?;
        // A group narrower than a stroke turns strokes one by one, as `angle_jitter` does.
        self.number(&at("group_size"), l.group_size, Range::Within(1.0, 1000.0))?;
        if l.color == LayerColor::Field && l.field_colors.is_empty() {
            return Err(self.error(&at("field_colors"), "color = \"field\" needs `field_colors`"));
        }
        self.number(&at("field_scale"), l.field_scale, Range::Positive(WORLD_LIMIT))?;
        if let Some(mix) = &l.mix {
            let key = |k: &'static str| [Seg::Key("layer"), Seg::Index(i), Seg::Key("mix"), Seg::Key(k)];
            self.number(&key("amount"), mix.amount, Range::Within(0.0, 1.0))?;
            let bands = [
                ("light", &mix.light),
                ("halftone", &mix.halftone),
                ("shadow", &mix.shadow),
            ];
            let given = bands.iter().filter(|(_, b)| !b.is_empty()).count();
            for (name, band) in bands {
                if band.is_empty() && given > 0 {
                    return Err(self.error(
                        &key(name),
                        format!("a mix needs members in each of light, halftone and shadow: `{name}` has none"),
                    ));
                }
                if band.len() > MAX_MIX_MEMBERS {
                    return Err(self.error(
                        &key(name),
                        format!("{} members: a band holds at most {MAX_MIX_MEMBERS}", band.len()),
                    ));
                }
            }
        }
        let entry = |kind: &'static str, k: usize| [Seg::Key("layer"), Seg::Index(i), Seg::Key(kind), Seg::Index(k)];
        for (k, d) in l.density.iter().enumerate() {
            self.check_density(&entry("density", k), d)?;
        }
        for (k, m) in l.masks.iter().enumerate() {
            self.check_mask(&entry("mask", k), m)?;
        }
        if layers[..i].iter().any(|o| o.name == l.name) {
            return Err(self.error(&at("name"), format!("two layers are named `{}`", l.name)));
        }
        Ok(())
    }

    /// A `placement = "uv"` layer: its pattern file, its opacity and thickness, and none of the
    /// keys that only surface particles use (each would be silently ignored).
    fn check_uv_layer(&self, i: usize) -> Result<()> {
        let layers = &self.file.layers;
        let l = &layers[i];
        let at = |k: &'static str| [Seg::Key("layer"), Seg::Index(i), Seg::Key(k)];
        let Some(pattern) = &l.pattern else {
            return Err(self.error(
                &at("placement"),
                format!(
                    "layer `{}` has placement = \"uv\" and needs `pattern`, a pattern layers file (impasto pattern --layers)",
                    l.name
                ),
            ));
        };
        if !pattern.ends_with(".toml") {
            return Err(self.error(
                &at("pattern"),
                "expected a pattern layers file (.toml, as `impasto pattern --layers` reads), stamped when the scene loads",
            ));
        }
        if l.kind != LayerKind::Paint {
            return Err(self.error(&at("kind"), "a uv layer paints its pattern: kind must be \"paint\""));
        }
        let surface_only = [
            ("amount", l.amount.is_some()),
            ("spacing", l.spacing.is_some()),
            ("size", l.size.is_some()),
            ("mix", l.mix.is_some()),
            ("density", !l.density.is_empty()),
            ("mask", !l.masks.is_empty()),
            ("field_colors", !l.field_colors.is_empty()),
            ("underpainting", l.underpainting),
        ];
        if let Some((key, _)) = surface_only.iter().find(|(_, given)| *given) {
            return Err(self.error(
                &at(key),
                format!("`{key}` is a surface layer's: a uv layer's strokes, colours and mask are its pattern's"),
            ));
        }
        if !matches!(l.color, LayerColor::Reference | LayerColor::Base) {
            return Err(self.error(
                &at("color"),
                "a uv layer paints its pattern's colours: color must be \"reference\" (lit) or \"base\" (unlit)",
            ));
        }
        self.number(&at("opacity"), l.opacity, Range::Within(0.0, 1.0))?;
        self.number(&at("thickness"), l.thickness, Range::Within(0.0, RELIEF_LIMIT))?;
        if layers[..i].iter().any(|o| o.name == l.name) {
            return Err(self.error(&at("name"), format!("two layers are named `{}`", l.name)));
        }
        Ok(())
    }

    /// The numbers of a `[[layer.density]]` at `at`.
    fn check_density(&self, at: &[Seg], d: &DensitySpec) -> Result<()> {
        self.check_region(at, &d.region)?;
        self.check_falloff(at, d.falloff)?;
        // A hundredth of the spacing is ten thousand times the strokes there.
        self.number(&under(at, &["scale"]), d.scale, Range::Within(0.01, 100.0))
    }

    /// The numbers of a `[[layer.mask]]` at `at`.
    fn check_mask(&self, at: &[Seg], m: &MaskSpec) -> Result<()> {
        match &m.selector {
            MaskSelector::Region(region) => self.check_region(at, region)?,
            MaskSelector::Facing(d) => self.direction(&under(at, &["facing"]), *d)?,
            MaskSelector::VertexColor(_) | MaskSelector::Texture(_) | MaskSelector::Curvature { .. } => {}
        }
        self.check_falloff(at, m.falloff)?;
        if let MaskSelector::Curvature { radius, .. } = m.selector {
            self.number(&under(at, &["radius"]), radius, Range::Positive(WORLD_LIMIT))?;
        }
        Ok(())
    }

    /// A region's centre, sizes and normal, world units.
    fn check_region(&self, at: &[Seg], region: &RegionShape) -> Result<()> {
        let key = |keys: &[&'static str]| under(at, keys);
        match region {
            RegionShape::Sphere(sphere) => {
                self.point(&key(&["sphere", "centre"]), sphere.centre)?;
                self.number(
                    &key(&["sphere", "radius"]),
                    sphere.radius,
                    Range::Within(0.0, WORLD_LIMIT),
                )
            }
            RegionShape::Box(cuboid) => {
                self.point(&key(&["box", "centre"]), cuboid.centre)?;
                for edge in cuboid.size {
                    self.number(&key(&["box", "size"]), edge, Range::Within(0.0, WORLD_LIMIT))?;
                }
                Ok(())
            }
            RegionShape::Plane(plane) => {
                self.point(&key(&["plane", "point"]), plane.point)?;
                self.direction(&key(&["plane", "normal"]), plane.normal)
            }
        }
    }

    /// A soft edge's width, world units.
    fn check_falloff(&self, at: &[Seg], falloff: Option<f32>) -> Result<()> {
        match falloff {
            Some(f) => self.number(&under(at, &["falloff"]), f, Range::Within(0.0, WORLD_LIMIT)),
            None => Ok(()),
        }
    }
}

/// The key path `keys` below `at`.
fn under(at: &[Seg], keys: &[&'static str]) -> Vec<Seg> {
    at.iter().copied().chain(keys.iter().map(|k| Seg::Key(k))).collect()
}
