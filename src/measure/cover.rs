//! Coverage: the share of the figure's pixels that no stroke covers, per part.
//!
//! A pixel is bare where the stroke-id buffer holds 0 (no stroke more than half opaque there) but
//! the view sees a surface, so the frame shows the smooth underpainting rather than paint. Issue 24
//! found 27% of the default portrait's figure bare (its coat 42%) and 18–25% of bare real heads'.

use crate::render::{Frame, Model};

/// A part's pixels in a frame and how many of them are bare.
#[derive(Debug, Clone, PartialEq)]
pub struct PartCover {
    /// The part's name.
    pub part: String,
    /// Pixels where the view sees the part.
    pub pixels: usize,
    /// Those that no stroke covers.
    pub bare: usize,
}

impl PartCover {
    /// The bare share of the part's pixels (0 for a part not seen).
    pub fn share(&self) -> f32 {
        self.bare as f32 / self.pixels.max(1) as f32
    }
}

/// Every part of `model` with its pixels and bare pixels in `frame`, in the model's part order.
pub fn by_part(model: &Model, frame: &Frame) -> Vec<PartCover> {
    let mut cover: Vec<PartCover> = model
        .geometry()
        .surface
        .parts
        .iter()
        .map(|p| PartCover {
            part: p.name.clone(),
            pixels: 0,
            bare: 0,
        })
        .collect();
    for (&part, &id) in frame.view.part.iter().zip(&frame.canvas.stroke_id) {
        if part == 0 {
            continue;
        }
        let c = &mut cover[part as usize - 1];
        c.pixels += 1;
        c.bare += usize::from(id == 0);
    }
    cover
}

/// The bare share of the whole figure: bare pixels over the pixels where a surface is seen.
pub fn bare_share(parts: &[PartCover]) -> f32 {
    let (bare, pixels) = parts.iter().fold((0, 0), |(b, n), c| (b + c.bare, n + c.pixels));
    bare as f32 / pixels.max(1) as f32
}
