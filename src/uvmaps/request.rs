//! `impasto pattern`'s request: a layers file or the one layer its flags give, with the flags
//! that override the file, each value remembering the flag it came from; and the run that checks
//! every input and output, makes the pattern and its relief maps, then writes them.

use std::path::{Path, PathBuf};

use super::layers::{self, Given, LayerInput, MapValue, PatternInput};
use crate::error::{Error, Result};
use crate::output::{self, alias::Output};

/// What `impasto pattern` is given.
#[derive(Debug, Clone, Default)]
pub struct PatternFlags {
    /// A TOML file of layers (instead of the one layer the flags below give).
    pub layers: Option<PathBuf>,
    /// The colour map: an image, or `#rrggbb`.
    pub color: Option<String>,
    /// The flow map: an image, or one vector `X,Y`.
    pub flow: Option<String>,
    /// A catalogue brush or a greyscale image.
    pub brush: Option<String>,
    /// A greyscale mask image.
    pub mask: Option<String>,
    /// Number of strokes.
    pub amount: Option<i64>,
    /// Stroke length, a fraction of the pattern's width.
    pub stroke_size: Option<f64>,
    /// The other end of the stroke lengths.
    pub stroke_size_variation: Option<f64>,
    /// The random seed.
    pub seed: Option<u64>,
    /// Output size `WxH`.
    pub size: Option<String>,
    /// The displacement's levels `BLACK,WHITE,GAMMA`.
    pub levels: Option<String>,
    /// The displacement's output range `LOW,HIGH`.
    pub output_range: Option<String>,
    /// The normal map's slope.
    pub normal_strength: Option<f32>,
}

/// Where `impasto pattern` writes: the pattern, and its relief maps if asked for.
#[derive(Debug, Clone, Copy)]
pub struct PatternOutputs<'a> {
    /// The RGBA pattern map.
    pub pattern: &'a Path,
    /// The 16-bit displacement map.
    pub displacement: Option<&'a Path>,
    /// The tangent-space normal map.
    pub normal: Option<&'a Path>,
}

/// Numbers separated by `separator` (`512x256`, `0.1,0.9,1.2`), or an error naming `flag`.
fn numbers<T: std::str::FromStr>(text: &str, separator: char, flag: &str) -> Result<Vec<T>> {
    text.split(separator)
        .map(|t| t.trim().parse::<T>())
        .collect::<std::result::Result<Vec<T>, _>>()
        .map_err(|_| Error::Usage(format!("{flag} {text}: expected numbers separated by `{separator}`")))
}

impl PatternFlags {
    /// The pattern as given: the layers file read (or the flags' one layer), with the flags
    /// that override it; `outputs` says whether relief maps are asked for, which the relief
    /// flags need.
    pub fn input(&self, outputs: &PatternOutputs) -> Result<PatternInput> {
        let mut input = match &self.layers {
            Some(file) => layers::read_layers_file(file)?,
            None => self.one_layer()?,
        };
        if let Some(s) = self.seed {
            input.seed = s;
        }
        if let Some(s) = &self.size {
            input.size = Some(Given::new(numbers(s, 'x', "--size")?, "--size"));
        }
        if outputs.displacement.is_none() && outputs.normal.is_none() {
            let unused = [
                ("--levels", self.levels.is_some()),
                ("--output-range", self.output_range.is_some()),
                ("--normal-strength", self.normal_strength.is_some()),
            ]
            .into_iter()
            .find(|(_, given)| *given);
            if let Some((flag, _)) = unused {
                return Err(Error::Usage(format!(
                    "{flag} shapes the relief maps, and none is asked for: add --displacement PATH.png or --normal PATH.png"
                )));
            }
        }
        if let Some(l) = &self.levels {
            input.levels = Some(Given::new(numbers(l, ',', "--levels")?, "--levels"));
        }
        if let Some(r) = &self.output_range {
            input.output_range = Some(Given::new(numbers(r, ',', "--output-range")?, "--output-range"));
        }
        if let Some(n) = self.normal_strength {
            input.normal_strength = Some(Given::new(n, "--normal-strength"));
        }
        Ok(input)
    }

    /// The one layer the flags give.
    fn one_layer(&self) -> Result<PatternInput> {
        fn needed<T: Clone>(value: &Option<T>, flag: &str) -> Result<Given<T>> {
            value.clone().map(|v| Given::new(v, flag)).ok_or_else(|| {
                Error::Usage(format!(
                    "impasto pattern needs {flag} (or --layers FILE.toml); it takes --color, --flow, --brush, --amount and --stroke-size"
                ))
            })
        }
        let flow = needed(&self.flow, "--flow")?;
        let vector = numbers::<f32>(&flow.value, ',', "--flow").ok().filter(|v| v.len() == 2);
        let flow = Given::new(
            vector.map_or_else(|| MapValue::Text(flow.value.clone()), MapValue::Numbers),
            "--flow",
        );
        Ok(PatternInput {
            base: PathBuf::new(),
            size: None,
            seed: 0,
            layers: vec![LayerInput {
                name: "the layer".into(),
                color: needed(&self.color.clone().map(MapValue::Text), "--color")?,
                flow,
                brush: needed(&self.brush, "--brush")?,
                mask: self.mask.clone().map(|m| Given::new(m, "--mask")),
                use_mask: true,
                amount: needed(&self.amount, "--amount")?,
                stroke_size: needed(&self.stroke_size, "--stroke-size")?,
                stroke_size_variation: self
                    .stroke_size_variation
                    .map(|v| Given::new(v, "--stroke-size-variation")),
            }],
            levels: None,
            output_range: None,
            normal_strength: None,
        })
    }
}

/// `impasto pattern`: checks every input and output first, makes the pattern (and its relief
/// maps), then writes each file atomically, so bad input leaves nothing behind. Returns the
/// pattern's size in pixels.
pub fn write_pattern(input: &PatternInput, outputs: &PatternOutputs) -> Result<(u32, u32)> {
    let files: Vec<Output> = [
        ("-o", Some(outputs.pattern)),
        ("--displacement", outputs.displacement),
        ("--normal", outputs.normal),
    ]
    .into_iter()
    .filter_map(|(flag, path)| path.map(|p| Output::new(flag, p)))
    .collect();
    for file in &files {
        output::destination(&file.path, &[output::Format::Png])?;
    }
    let (spec, relief) = layers::check(input)?;
    // The maps and brushes are read now: no output may replace one of them, or another output.
    output::alias::refuse_aliases(&files)?;
    let pattern = super::generate(&spec);
    let mut written = vec![(outputs.pattern, pattern.encode_png())];
    if outputs.displacement.is_some() || outputs.normal.is_some() {
        let height = super::displace::displacement(&pattern, &relief.levels);
        if let Some(path) = outputs.displacement {
            written.push((path, height.encode_png()));
        }
        if let Some(path) = outputs.normal {
            let rgb = height.normal_map(relief.normal_strength);
            written.push((path, output::encode_rgb_png(&rgb, height.width, height.height)));
        }
    }
    for (path, bytes) in written {
        output::write_atomic(path, &bytes)?;
    }
    Ok((pattern.width(), pattern.height()))
}
