//! How coherent a rendered sequence is: each pair of consecutive frames compared through the
//! known motion, so that what moves with the surface counts as still and only boiling,
//! flicker, sliding and popping count.
//!
//! Every surface pixel of frame t (finite `depth`) is unprojected through t's `view` and
//! `projection`, carried with the object (`objects[0].model` of t+1 times the inverse of t's: the
//! point is stuck to the object) and projected into t+1. It is *co-visible* when it lands in the
//! image and t+1's depth at the pixel it lands in agrees within [`DEPTH_TOLERANCE`] (1%). Over
//! the co-visible pixels the metric takes:
//!
//! - `painting`: the mean absolute difference of Rec. 709 luma (0.2126 R' + 0.7152 G' +
//!   0.0722 B') on the PNGs' sRGB values in 0..1, frame t's pixel against frame t+1 sampled at
//!   the warped position. Display values, because flicker is seen on the screen, not in linear light.
//!   The sample is bilinear over the neighbours on the same surface: nearest-pixel sampling
//!   adds the painting's half-pixel texture to the difference (0.037 against 0.032 bilinear on
//!   a 5°-a-frame turn of the default portrait at 480 × 600), which the smooth `base` barely has.
//! - `base`: the same for the `base` AOV, the smooth lit surface: the floor set by the light
//!   moving over the surface, which a coherent painting follows.
//! - `ratio`: painting / base (none when the base does not change, below
//!   [`MIN_BASE_FOR_RATIO`]).
//! - `same stroke`: of the co-visible pixels with a stroke in t, the share showing the same
//!   stroke id in t+1 (nearest pixel: ids are labels, not values).
//! - `strokes kept`: of the strokes covering at least [`MIN_STROKE_PIXELS`] (20) surface pixels
//!   in t, the share visible anywhere in t+1.
//!
//! The warped positions fall between pixel centres, so a painting that only moves by a fraction
//! of a pixel reads as changing: on the default portrait's 5° turntable at 480 × 600 (frames 5
//! and 6) 83.1% of the pixels keep their stroke, 12.6% find it within one pixel (an edge the
//! rounding moved across) and 4.2% lose it. The near misses are the floor of `same stroke` at
//! that size, and they fall as the visible pieces of stroke grow.

mod compare;
mod read;
pub mod warp;

use std::fmt::Write;
use std::path::{Path, PathBuf};

use serde::Serialize;

use crate::output::FramePattern;
pub use compare::{DEPTH_TOLERANCE, MIN_BASE_FOR_RATIO, MIN_STROKE_PIXELS, PairMeasures, compare};
pub use read::RenderedFrame;

use crate::error::{Error, Result};

/// The frames of a sequence, as the command line gives them.
#[derive(Debug, Clone)]
pub enum Frames {
    /// `DIR/NAME.####.png`: every frame of the pattern on disk, by number.
    Pattern(PathBuf),
    /// These frame PNGs, in this order.
    List(Vec<PathBuf>),
}

impl Frames {
    /// One argument is a pattern, two or more a list.
    pub fn from_args(args: &[PathBuf]) -> Frames {
        match args {
            [pattern] => Frames::Pattern(pattern.clone()),
            list => Frames::List(list.to_vec()),
        }
    }

    /// The frame files in order, each with the name the report gives it: its frame number for a
    /// pattern, its file name for a list. At least two.
    pub fn files(&self) -> Result<Vec<(String, PathBuf)>> {
        let files: Vec<(String, PathBuf)> = match self {
            Frames::Pattern(pattern) => {
                let parsed = FramePattern::parse(pattern)?;
                let digits = parsed.digits;
                parsed
                    .on_disk()?
                    .into_iter()
                    .map(|(n, path)| (format!("{n:0digits$}"), path))
                    .collect()
            }
            Frames::List(list) => list.iter().map(|p| (file_name(p), p.clone())).collect(),
        };
        if files.len() < 2 {
            let found = match (self, files.first()) {
                (Frames::Pattern(_), None) => "no frame on disk matches it".to_string(),
                (_, Some((_, one))) => format!("only one frame ({})", one.display()),
                (Frames::List(_), None) => "no frames".to_string(),
            };
            let what = match self {
                Frames::Pattern(p) => p.display().to_string(),
                Frames::List(_) => "coherence".to_string(),
            };
            return Err(Error::Usage(format!(
                "{what}: {found}; coherence compares consecutive frames and needs at least two"
            )));
        }
        Ok(files)
    }
}

/// The file name of `path`, for the report.
fn file_name(path: &Path) -> String {
    path.file_name()
        .map_or_else(|| path.display().to_string(), |n| n.to_string_lossy().into_owned())
}

/// The six measures of one pair, or the median, mean or worst pair of each over the pairs where
/// it is defined.
#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    /// The share of surface pixels seen in both frames.
    pub covisible: Option<f64>,
    /// The painting's motion-compensated luma difference.
    pub painting: Option<f64>,
    /// The base render's.
    pub base: Option<f64>,
    /// painting / base, per pair.
    pub ratio: Option<f64>,
    /// The share of co-visible stroke pixels that keep their stroke.
    pub same_stroke: Option<f64>,
    /// The share of strokes of 20 pixels or more that stay visible.
    pub strokes_kept: Option<f64>,
}

impl Summary {
    /// The measures of the pair `p`.
    pub fn of_pair(p: &PairMeasures) -> Summary {
        Summary {
            covisible: p.covisible,
            painting: p.painting,
            base: p.base,
            ratio: p.ratio,
            same_stroke: p.same_stroke,
            strokes_kept: p.strokes_kept,
        }
    }
}

/// The measures of every pair of consecutive frames and their summaries.
#[derive(Debug, Clone, Serialize)]
pub struct Report {
    /// One entry per pair, in frame order.
    pub pairs: Vec<PairMeasures>,
    /// The median of each measure over the pairs.
    pub median: Summary,
    /// The mean.
    pub mean: Summary,
    /// The worst pair's: the least share, the largest difference and ratio.
    pub worst: Summary,
}

/// Reads the sequence and measures every pair of consecutive frames. Each frame is read once.
pub fn measure(frames: &Frames) -> Result<Report> {
    let files = frames.files()?;
    let mut pairs = Vec::with_capacity(files.len() - 1);
    let mut previous = RenderedFrame::read(&files[0].1)?;
    for pair in files.windows(2) {
        let ((from, _), (to, path)) = (&pair[0], &pair[1]);
        let next = RenderedFrame::read(path)?;
        if next.objects != previous.objects {
            return Err(Error::sequence(
                &crate::output::beside(path, "json"),
                format!(
                    "`objects` are [{}], but {} has [{}]: not frames of one sequence",
                    next.objects.join(", "),
                    previous.path.display(),
                    previous.objects.join(", ")
                ),
            ));
        }
        pairs.push(compare(&previous, &next, from.clone(), to.clone()));
        previous = next;
    }
    Ok(Report::of(pairs))
}

/// How a summary combines one measure's values over the pairs.
#[derive(Clone, Copy)]
enum Combine {
    Median,
    Mean,
    /// The least (`true`: a share, where less is worse) or the largest.
    Worst(bool),
}

impl Combine {
    fn of(self, mut values: Vec<f64>) -> Option<f64> {
        if values.is_empty() {
            return None;
        }
        values.sort_by(f64::total_cmp);
        let n = values.len();
        Some(match self {
            Combine::Median if n % 2 == 1 => values[n / 2],
            Combine::Median => 0.5 * (values[n / 2 - 1] + values[n / 2]),
            Combine::Mean => values.iter().sum::<f64>() / n as f64,
            Combine::Worst(true) => values[0],
            Combine::Worst(false) => values[n - 1],
        })
    }
}

impl Report {
    /// The report of `pairs`, with their summaries.
    pub fn of(pairs: Vec<PairMeasures>) -> Report {
        let summary = |how: fn(bool) -> Combine| {
            let over = |measure: fn(&PairMeasures) -> Option<f64>, is_share: bool| {
                how(is_share).of(pairs.iter().filter_map(measure).collect())
            };
            Summary {
                covisible: over(|p| p.covisible, true),
                painting: over(|p| p.painting, false),
                base: over(|p| p.base, false),
                ratio: over(|p| p.ratio, false),
                same_stroke: over(|p| p.same_stroke, true),
                strokes_kept: over(|p| p.strokes_kept, true),
            }
        };
        Report {
            median: summary(|_| Combine::Median),
            mean: summary(|_| Combine::Mean),
            worst: summary(Combine::Worst),
            pairs,
        }
    }

    /// The report as pretty JSON (an undefined measure is `null`).
    pub fn json(&self) -> String {
        let mut text = serde_json::to_string_pretty(self).expect("the report is plain data");
        text.push('\n');
        text
    }

    /// The report as a table: a row per pair, then the median, mean and worst pair, then the
    /// targets a coherent turntable meets.
    pub fn table(&self) -> String {
        let percent = |v: Option<f64>| v.map_or("—".into(), |v| format!("{:.1}%", 100.0 * v));
        let fixed = |v: Option<f64>, places: usize| v.map_or("—".into(), |v| format!("{v:.places$}"));
        let names: Vec<String> = self.pairs.iter().map(|p| format!("{} → {}", p.from, p.to)).collect();
        let first = names.iter().map(|n| n.chars().count()).max().unwrap_or(0).max(6);
        let mut out = String::new();
        let mut row = |name: &str, cells: [String; 7]| {
            let pad = first - name.chars().count();
            let _ = write!(out, "{name}{:pad$}", "");
            for (cell, width) in cells.iter().zip([11, 10, 8, 7, 12, 9, 8]) {
                let _ = write!(out, "{cell:>width$}");
            }
            out.push('\n');
        };
        row(
            "frames",
            [
                "co-visible",
                "painting",
                "base",
                "ratio",
                "same stroke",
                "strokes",
                "kept",
            ]
            .map(String::from),
        );
        let cells = |s: &Summary, strokes: String| {
            [
                percent(s.covisible),
                fixed(s.painting, 4),
                fixed(s.base, 4),
                fixed(s.ratio, 2),
                percent(s.same_stroke),
                strokes,
                percent(s.strokes_kept),
            ]
        };
        for (name, p) in names.iter().zip(&self.pairs) {
            row(name, cells(&Summary::of_pair(p), p.strokes.to_string()));
        }
        for (name, s) in [("median", &self.median), ("mean", &self.mean), ("worst", &self.worst)] {
            row(name, cells(s, String::new()));
        }
        let m = &self.median;
        let verdict = |ok: Option<bool>| match ok {
            Some(true) => "met",
            Some(false) => "not met",
            None => "—",
        };
        let floor = m.base.map(|b| 2.0 * b + 0.01);
        let _ = write!(
            out,
            "targets, on the medians:\n  painting ≤ 2 × base + 0.01 = {}: {}\n  same stroke ≥ 80%: {}\n  strokes kept ≥ 90%: {}\n",
            fixed(floor, 4),
            verdict(m.painting.zip(floor).map(|(p, f)| p <= f)),
            verdict(m.same_stroke.map(|s| s >= 0.8)),
            verdict(m.strokes_kept.map(|s| s >= 0.9)),
        );
        out
    }
}
