//! Reading a painted frame back, as a viewer of the painting would: the shape of each visible
//! stroke (from the stroke-id buffer, the `stroke-id` AOV), the width of a region of the picture
//! (the face), and the colour of a region (its median chroma in OKLab, and its hue and value
//! steps between stroke-sized cells, [`colour_steps`]); and, on any image and mask, a
//! photograph's or a render's, the brushwork's coherence, length scale and bare surface
//! ([`brushwork`]).
//!
//! A stroke's visible shape is the set of pixels it tops; its length and width are those of the
//! rectangle with the same second moments along its principal axes (√(12 λ + 1) px for each
//! eigenvalue λ of the pixel centres' covariance, exact for a straight rectangle of pixels and
//! robust to a stray pixel at an end). A stroke counts as visible when it tops at least
//! [`VISIBLE_PIXELS`]. These are the figures of issue 15's table (its 1,723 skin-mid strokes of
//! median 10.4 × 4.3 px are measured here as 1,722 of 10.3 × 4.3), which the tests that hold the
//! look to the paintings read from here.

pub mod brushwork;
pub mod cover;
pub mod request;

use std::collections::HashMap;

use glam::Vec3;

use crate::color::to_oklab;
use crate::output;
use crate::particles::seed::Particle;
use crate::render::{Frame, Model};
use crate::srgb;
use crate::vocab::LayerKind;

/// The visible shape of one stroke, in pixels.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StrokeShape {
    /// The stroke-id buffer's value: 1 + the particle's id.
    pub id: u32,
    /// Pixels it tops.
    pub pixels: u32,
    /// Extent along its principal axis, pixels.
    pub length: f32,
    /// Extent across it, along the minor axis, pixels.
    pub width: f32,
}

impl StrokeShape {
    /// Length over width.
    pub fn ratio(&self) -> f32 {
        self.length / self.width
    }
}

/// Running sums of one stroke's pixel centres.
#[derive(Default, Clone, Copy)]
struct Moments {
    n: f64,
    x: f64,
    y: f64,
    xx: f64,
    yy: f64,
    xy: f64,
}

/// The visible shape of every stroke in a stroke-id buffer (row-major, `width` pixels a row,
/// 0 where no stroke), in id order.
pub fn stroke_shapes(ids: &[u32], width: usize) -> Vec<StrokeShape> {
    let mut sums: HashMap<u32, Moments> = HashMap::new();
    for (i, &id) in ids.iter().enumerate() {
        if id == 0 {
            continue;
        }
        let (x, y) = ((i % width) as f64, (i / width) as f64);
        let m = sums.entry(id).or_default();
        m.n += 1.0;
        m.x += x;
        m.y += y;
        m.xx += x * x;
        m.yy += y * y;
        m.xy += x * y;
    }
    let mut shapes: Vec<StrokeShape> = sums
        .into_iter()
        .map(|(id, m)| {
            let (mx, my) = (m.x / m.n, m.y / m.n);
            let (cxx, cyy, cxy) = (m.xx / m.n - mx * mx, m.yy / m.n - my * my, m.xy / m.n - mx * my);
            // The eigenvalues of the 2×2 covariance.
            let spread = (0.25 * (cxx - cyy).powi(2) + cxy * cxy).sqrt();
            let extent = |lambda: f64| (12.0 * lambda.max(0.0) + 1.0).sqrt() as f32;
            StrokeShape {
                id,
                pixels: m.n as u32,
                length: extent(0.5 * (cxx + cyy) + spread),
                width: extent(0.5 * (cxx + cyy) - spread),
            }
        })
        .collect();
    shapes.sort_unstable_by_key(|s| s.id);
    shapes
}

/// The fewest pixels a stroke must top to count as visible: smaller pieces are slivers left
/// between the strokes laid over them, whose shape says nothing of the stroke (on the default
/// portrait, 54% of skin-mid's 3,729 pieces are under 20 px; `impasto coherence` counts strokes
/// from the same size).
pub const VISIBLE_PIXELS: u32 = 20;

/// Medians over a set of visible strokes.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ShapeSummary {
    /// Strokes counted.
    pub count: usize,
    /// Median length, pixels.
    pub length: f32,
    /// Median width, pixels.
    pub width: f32,
    /// Median of each stroke's length / width.
    pub ratio: f32,
}

/// The medians of the visible strokes among `shapes` (zeros when there are none).
pub fn summarise<'a>(shapes: impl IntoIterator<Item = &'a StrokeShape>) -> ShapeSummary {
    let shapes: Vec<&StrokeShape> = shapes.into_iter().filter(|s| s.pixels >= VISIBLE_PIXELS).collect();
    ShapeSummary {
        count: shapes.len(),
        length: median(shapes.iter().map(|s| s.length)),
        width: median(shapes.iter().map(|s| s.width)),
        ratio: median(shapes.iter().map(|s| s.ratio())),
    }
}

/// The median of some values (the mean of the middle two for an even count; 0 for none).
pub fn median(values: impl IntoIterator<Item = f32>) -> f32 {
    let mut v: Vec<f32> = values.into_iter().collect();
    if v.is_empty() {
        return 0.0;
    }
    v.sort_unstable_by(f32::total_cmp);
    let m = v.len() / 2;
    if v.len() % 2 == 1 {
        v[m]
    } else {
        0.5 * (v[m - 1] + v[m])
    }
}

/// The width of a region of the picture (`inside`, row-major, `width` pixels a row) at its
/// widest, in pixels: the 90th percentile of its rows' extents (first to last pixel inside), so
/// a stray row does not widen it and a long neck does not narrow it (the default portrait's face
/// measures 356 px, its median row 243 px).
pub fn region_width(inside: &[bool], width: usize) -> f32 {
    let mut rows: Vec<f32> = inside
        .chunks(width)
        .filter_map(|row| {
            let first = row.iter().position(|&b| b)?;
            let last = row.iter().rposition(|&b| b)?;
            Some((last - first + 1) as f32)
        })
        .collect();
    if rows.is_empty() {
        return 0.0;
    }
    rows.sort_unstable_by(f32::total_cmp);
    rows[(rows.len() * 9 / 10).min(rows.len() - 1)]
}

/// OKLab chroma (√(a² + b²)) of a linear RGB colour.
pub fn chroma(c: Vec3) -> f32 {
    let lab = to_oklab(c);
    lab.y.hypot(lab.z)
}

/// The median OKLab chroma of the pixels of `image` (linear RGB) inside a region.
pub fn median_chroma(image: &[Vec3], inside: &[bool]) -> f32 {
    median(image.iter().zip(inside).filter(|(_, b)| **b).map(|(c, _)| chroma(*c)))
}

/// How broken a region's colour is, between neighbouring stroke-sized cells ([`colour_steps`]).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ColourSteps {
    /// Median circular difference of hue (the OKLab hue angle atan2(b, a) of each cell's mean
    /// colour) between neighbouring cells, in degrees.
    pub hue: f32,
    /// Median |ΔV| between neighbouring cells, V being HSV value: the largest of a pixel's
    /// sRGB-encoded channels, 0..1, averaged over the cell.
    pub value: f32,
    /// Cells measured.
    pub cells: usize,
}

/// The paintings' faces' cells are this fraction of the face's width on a side: the width of
/// one of their hatches, the superpixel their broken colour is laid in (14 px on the 1887 grey
/// felt hat's face, 540 px wide at full size, whose strokes are 10–14 px wide). A rendered face's
/// cells are its own visible strokes' median width instead (the stroke-id buffer gives it). The
/// paintings' figures hardly depend on the choice: at 1/20 of the face the 1887 hue step reads
/// 6.9°, at 1/80 5.9°, its value step 0.050 at both.
pub const CELLS_PER_FACE: f32 = 40.0;

/// The hue and value steps of the region `inside` of `image` (linear RGB as displayed, after any
/// tone curve; row-major, `width` pixels a row), on a grid of square cells `cell` pixels a side:
/// each cell at least 90% inside the region is one superpixel, its colour the mean of its
/// pixels (OKLab for the hue, HSV V for the value); the steps are the medians over every pair of
/// such cells side by side or one above the other.
///
/// HSV V rather than OKLab L is the value because it is the one that puts the 1887 portrait's
/// face inside issue 15's range (0.046–0.083): on cells of 1/40 of the face it reads 0.048 in V
/// and 0.044 in L (a saturated yellow stroke is light in V, middling in L). Measured on the
/// reference photographs' faces at full size: 1887 grey felt hat hue 6.4°, value 0.048; Orsay
/// 1889 hue 3.0°, value 0.028, a calmer face than the range.
pub fn colour_steps(image: &[Vec3], width: usize, inside: &[bool], cell: usize) -> ColourSteps {
    let cell = cell.max(1);
    let height = image.len() / width.max(1);
    let (cols, rows) = (width / cell, height / cell);
    // Per cell: the mean OKLab colour (its a, b give the hue) and the mean HSV value.
    let mut means: Vec<Option<(Vec3, f32)>> = vec![None; cols * rows];
    for (r, row) in means.chunks_mut(cols.max(1)).enumerate().take(rows) {
        for (c, mean) in row.iter_mut().enumerate() {
            let (mut lab, mut value, mut n) = (Vec3::ZERO, 0.0, 0usize);
            for y in r * cell..(r + 1) * cell {
                for x in c * cell..(c + 1) * cell {
                    let i = y * width + x;
                    if inside[i] {
                        lab += to_oklab(image[i]);
                        value += srgb::from_linear(image[i].max_element());
                        n += 1;
                    }
                }
            }
            if n * 10 >= cell * cell * 9 {
                *mean = Some((lab / n as f32, value / n as f32));
            }
        }
    }
    let (mut hues, mut values) = (Vec::new(), Vec::new());
    let mut pair = |(a, va): (Vec3, f32), (b, vb): (Vec3, f32)| {
        let turn = (b.z.atan2(b.y) - a.z.atan2(a.y)).to_degrees().rem_euclid(360.0);
        hues.push(turn.min(360.0 - turn));
        values.push((vb - va).abs());
    };
    for r in 0..rows {
        for c in 0..cols {
            let Some(a) = means[r * cols + c] else { continue };
            if let Some(Some(b)) = (c + 1 < cols).then(|| means[r * cols + c + 1]) {
                pair(a, b);
            }
            if let Some(Some(b)) = (r + 1 < rows).then(|| means[(r + 1) * cols + c]) {
                pair(a, b);
            }
        }
    }
    ColourSteps {
        hue: median(hues),
        value: median(values),
        cells: means.iter().flatten().count(),
    }
}

/// A frame's look, by the figures the paintings are compared with.
#[derive(Debug, Clone)]
pub struct Look {
    /// Each layer's name and its visible strokes' medians, in painting order.
    pub layers: Vec<(String, ShapeSummary)>,
    /// The visible strokes laid on the face by its hatching layers (neither contours nor
    /// underpainting).
    pub skin: ShapeSummary,
    /// The visible strokes laid on the hair and beard (zeros when the model has neither).
    pub hair: ShapeSummary,
    /// The face's width in pixels ([`region_width`]).
    pub face_width: f32,
    /// The face's median OKLab chroma in the final image.
    pub face_chroma: f32,
    /// The face's hue and value steps in the final image as the PNG shows it (after the tone
    /// curve), on cells as wide as its visible strokes' median width.
    pub face_steps: ColourSteps,
}

/// Parts that are the face: the one named `skin`, or every part of a model without one (a bare
/// head is all face).
fn face_parts(model: &Model) -> Vec<bool> {
    let parts = &model.geometry().surface.parts;
    let named = |names: &[&str]| -> Vec<bool> { parts.iter().map(|p| names.contains(&p.name.as_str())).collect() };
    let skin = named(&["skin"]);
    if skin.contains(&true) {
        skin
    } else {
        vec![true; parts.len()]
    }
}

/// Measures a painted frame of `model`: the visible strokes per layer, those on the face and
/// those on the hair and beard, the face's width and its chroma.
pub fn look(model: &Model, frame: &Frame) -> Look {
    let width = frame.canvas.width as usize;
    let shapes = stroke_shapes(&frame.canvas.stroke_id, width);
    let face = face_parts(model);
    let hair: Vec<bool> = model
        .geometry()
        .surface
        .parts
        .iter()
        .map(|p| matches!(p.name.as_str(), "hair" | "beard"))
        .collect();
    let with_particle: Vec<(&StrokeShape, &Particle)> = shapes
        .iter()
        .filter_map(|s| model.particle(s.id - 1).map(|p| (s, p)))
        .collect();
    let layers = model
        .paint()
        .layers
        .iter()
        .enumerate()
        .map(|(i, l)| {
            let own = with_particle
                .iter()
                .filter(|(_, p)| p.layer as usize == i)
                .map(|(s, _)| *s);
            (l.spec.name.clone(), summarise(own))
        })
        .collect();
    // The regions' figures are of their hatching: contour lines are lines, and an underpainting
    // is the broad ground under the hatches, showing in slivers between them.
    let hatching = |layer: u16| {
        let spec = &model.paint().layers[layer as usize].spec;
        spec.kind == LayerKind::Paint && !spec.underpainting
    };
    let on = |parts: &[bool]| {
        summarise(
            with_particle
                .iter()
                .filter(|(_, p)| parts[p.part as usize] && hatching(p.layer))
                .map(|(s, _)| *s),
        )
    };
    let inside: Vec<bool> = frame.view.part.iter().map(|&p| p > 0 && face[p as usize - 1]).collect();
    let face_width = region_width(&inside, width);
    let skin = on(&face);
    let cell = skin.width.round().max(1.0) as usize;
    let displayed: Vec<Vec3> = frame.image.iter().map(|c| c.map(output::display)).collect();
    Look {
        layers,
        skin,
        hair: on(&hair),
        face_width,
        face_chroma: median_chroma(frame.image, &inside),
        face_steps: colour_steps(&displayed, width, &inside, cell),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::color::from_oklab;

    /// A buffer `w` × `h` with a rectangle of id `id` drawn at (x0, y0) of size (rw, rh).
    fn rect(ids: &mut [u32], w: usize, id: u32, (x0, y0, rw, rh): (usize, usize, usize, usize)) {
        for y in y0..y0 + rh {
            for x in x0..x0 + rw {
                ids[y * w + x] = id;
            }
        }
    }

    #[test]
    fn a_rectangle_measures_its_sides_at_any_orientation() {
        let (w, h) = (64, 64);
        let mut ids = vec![0; w * h];
        rect(&mut ids, w, 7, (10, 20, 30, 4));
        rect(&mut ids, w, 9, (50, 5, 5, 40));
        let shapes = stroke_shapes(&ids, w);
        assert_eq!(shapes.len(), 2);
        let (a, b) = (shapes[0], shapes[1]);
        assert_eq!((a.id, a.pixels), (7, 120));
        assert!((a.length - 30.0).abs() < 1e-3 && (a.width - 4.0).abs() < 1e-3, "{a:?}");
        assert!((b.length - 40.0).abs() < 1e-3 && (b.width - 5.0).abs() < 1e-3, "{b:?}");
        assert!((a.ratio() - 7.5).abs() < 1e-3);
    }

    #[test]
    fn a_diagonal_line_is_long_and_one_pixel_wide() {
        let w = 100;
        let mut ids = vec![0; w * w];
        for k in 0..60 {
            ids[(20 + k) * w + 10 + k] = 3;
        }
        let s = stroke_shapes(&ids, w)[0];
        // 60 pixels along a diagonal span 60·√2 px, one pixel across.
        assert!((s.length - 60.0 * 2f32.sqrt()).abs() < 1.0, "{s:?}");
        assert!((s.width - 1.0).abs() < 1e-3, "{s:?}");
    }

    #[test]
    fn medians_and_region_widths() {
        assert_eq!(median([3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median([4.0, 1.0, 2.0, 3.0]), 2.5);
        assert_eq!(median(std::iter::empty()), 0.0);
        // A region 40 wide over 18 rows, 20 wide over 10 (a neck), with one stray row 70 wide:
        // its width is the wide rows'.
        let w = 80;
        let mut inside = vec![false; w * 29];
        let mut fill = |rows: std::ops::Range<usize>, cols: std::ops::Range<usize>| {
            for y in rows {
                inside[y * w + cols.start..y * w + cols.end]
                    .iter_mut()
                    .for_each(|b| *b = true);
            }
        };
        fill(0..18, 20..60);
        fill(18..28, 30..50);
        fill(28..29, 5..75);
        assert_eq!(region_width(&inside, w), 40.0);
        let shape = |id, pixels, length, width| StrokeShape {
            id,
            pixels,
            length,
            width,
        };
        // The 5-pixel sliver is not a visible stroke.
        let shapes = [
            shape(1, 32, 16.0, 2.0),
            shape(2, 32, 8.0, 4.0),
            shape(3, 36, 6.0, 6.0),
            shape(4, 5, 5.0, 1.0),
        ];
        let s = summarise(&shapes);
        assert_eq!((s.count, s.length, s.width, s.ratio), (3, 8.0, 4.0, 2.0));
    }

    #[test]
    fn colour_steps_read_stripes_of_known_hue_and_value() {
        // Vertical stripes 4 px wide alternating two colours of known OKLab hue and lightness,
        // measured on 4-px cells: every pair side by side differs by the full step, every pair
        // one above the other by none, so the medians are over equal counts of each.
        let lab = |l: f32, h: f32| from_oklab(Vec3::new(l, 0.1 * h.to_radians().cos(), 0.1 * h.to_radians().sin()));
        let (a, b) = (lab(0.6, 40.0), lab(0.7, 60.0));
        let v = |c: Vec3| srgb::from_linear(c.max_element());
        let step = (v(b) - v(a)).abs();
        let (w, h) = (32, 33);
        let image: Vec<Vec3> = (0..w * h).map(|i| if (i % w) / 4 % 2 == 0 { a } else { b }).collect();
        let inside = vec![true; w * h];
        let s = colour_steps(&image, w, &inside, 4);
        assert_eq!(s.cells, 64);
        // 56 pairs side by side differ, 56 one above the other do not: the median is their mean.
        assert!((s.hue - 10.0).abs() < 0.05, "{s:?}");
        assert!((s.value - 0.5 * step).abs() < 1e-4 && step > 0.05, "{s:?} {step}");
        // Stripes twice as narrow as the cells average out.
        let fine: Vec<Vec3> = (0..w * h).map(|i| if (i % w) % 2 == 0 { a } else { b }).collect();
        let s = colour_steps(&fine, w, &inside, 4);
        assert!(s.hue < 0.05 && s.value < 1e-3, "{s:?}");
        // Cells mostly outside the region are not measured.
        let none = colour_steps(&image, w, &vec![false; w * h], 4);
        assert_eq!((none.cells, none.hue), (0, 0.0));
    }

    #[test]
    fn grey_has_no_chroma_and_flesh_has_some() {
        assert!(chroma(Vec3::splat(0.5)) < 1e-4);
        let flesh = Vec3::new(0.8, 0.45, 0.3);
        assert!(chroma(flesh) > 0.05, "{}", chroma(flesh));
        let img = [Vec3::splat(0.5), flesh, flesh, Vec3::ZERO];
        assert_eq!(median_chroma(&img, &[true, true, true, false]), chroma(flesh));
    }
}

/// How the light falls on a frame's face, in mean 8-bit luminance (Rec. 709 weights on the PNG's
/// sRGB values) of the final image over four regions of the face crop ([`face_crop`]).
#[derive(Debug, Clone, Copy)]
pub struct FaceLight {
    /// The crop's half on camera-left of its centroid.
    pub left: f32,
    /// The half on camera-right.
    pub right: f32,
    /// The crop within a quarter of its width of its centroid.
    pub centre: f32,
    /// The figure's silhouette rim beside the face: figure pixels of the crop's rows within 2% of
    /// the image height of the bare background.
    pub rim: f32,
    /// The head's silhouette ring: the same within 0.6% of the image height (3 px at 500), the
    /// edge itself, where a back light catches the form and contour lines are drawn.
    pub ring: f32,
}

impl FaceLight {
    /// Left over right: below 1 when the light falls on camera-right.
    pub fn ratio(&self) -> f32 {
        self.left / self.right.max(1e-6)
    }
}

/// The face as a viewer would crop it, on any model: pixels of its face parts ([`face_parts`])
/// whose normal turns toward the model's front (cosine above 0.25) and that lie in the top 45% of
/// the figure's rows (the head above the neck, on the default portrait and on a bare bust).
pub fn face_crop(model: &Model, frame: &Frame) -> Vec<bool> {
    let face = face_parts(model);
    let view = frame.view;
    let w = view.width as usize;
    let rows: Vec<usize> = (0..view.height as usize)
        .filter(|y| view.part[y * w..(y + 1) * w].iter().any(|&p| p > 0))
        .collect();
    let (top, bottom) = (rows.first().copied().unwrap_or(0), rows.last().copied().unwrap_or(0));
    let last_row = top + (bottom - top) * 45 / 100;
    (0..view.part.len())
        .map(|i| {
            let p = view.part[i];
            p > 0 && face[p as usize - 1] && i / w <= last_row && view.normal[i].dot(model.geometry().front) > 0.25
        })
        .collect()
}

/// Measures [`FaceLight`] on a frame of `model` painted with its own scene's object placement.
pub fn face_light(model: &Model, frame: &Frame) -> FaceLight {
    let crop = face_crop(model, frame);
    let view = frame.view;
    let (w, h) = (view.width as usize, view.height as usize);
    let luma: Vec<f32> = frame
        .image
        .iter()
        .map(|c| {
            let s = c
                .to_array()
                .map(|v| (srgb::from_linear(output::display(v)) * 255.0 + 0.5).floor());
            0.2126 * s[0] + 0.7152 * s[1] + 0.0722 * s[2]
        })
        .collect();
    let mean = |inside: &dyn Fn(usize) -> bool| {
        let (sum, n) = (0..luma.len())
            .filter(|&i| inside(i))
            .fold((0.0, 0usize), |(s, n), i| (s + luma[i], n + 1));
        sum / n.max(1) as f32
    };
    let n = crop.iter().filter(|&&b| b).count().max(1) as f32;
    let cx = crop
        .iter()
        .enumerate()
        .filter(|(_, b)| **b)
        .map(|(i, _)| (i % w) as f32)
        .sum::<f32>()
        / n;
    let cy = crop
        .iter()
        .enumerate()
        .filter(|(_, b)| **b)
        .map(|(i, _)| (i / w) as f32)
        .sum::<f32>()
        / n;
    let radius = 0.25 * region_width(&crop, w);
    let rows = crop
        .chunks(w)
        .enumerate()
        .filter(|(_, r)| r.contains(&true))
        .map(|(y, _)| y);
    let (first, last) = rows.fold((usize::MAX, 0), |(a, b), y| (a.min(y), b.max(y)));
    // Within `share` of the image height of the bare background (a chessboard distance).
    let near_background = |i: usize, share: f32| {
        let reach = (share * h as f32).ceil().max(2.0) as usize;
        let (x, y) = (i % w, i / w);
        let (x0, x1) = (x.saturating_sub(reach), (x + reach).min(w - 1));
        let (y0, y1) = (y.saturating_sub(reach), (y + reach).min(h - 1));
        (y0..=y1).any(|yy| view.part[yy * w + x0] == 0 || view.part[yy * w + x1] == 0)
            || (x0..=x1).any(|xx| view.part[y0 * w + xx] == 0 || view.part[y1 * w + xx] == 0)
    };
    FaceLight {
        left: mean(&|i| crop[i] && ((i % w) as f32) < cx),
        right: mean(&|i| crop[i] && ((i % w) as f32) >= cx),
        centre: mean(&|i| crop[i] && ((i % w) as f32 - cx).hypot((i / w) as f32 - cy) < radius),
        rim: mean(&|i| view.part[i] > 0 && (first..=last).contains(&(i / w)) && near_background(i, 0.02)),
        ring: mean(&|i| view.part[i] > 0 && (first..=last).contains(&(i / w)) && near_background(i, 0.006)),
    }
}
