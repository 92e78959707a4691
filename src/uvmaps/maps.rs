//! The input maps of the pattern mode (colour, flow, mask), read and checked once and sampled by
//! UV afterwards without failing.
//!
//! UV follows the image, as a mesh's UVs do here (glTF's convention; OBJ's `vt` are flipped on
//! load): `(0, 0)` is the top-left corner of the top-left texel, u runs right and v down, and
//! texel centres sit at `((x + 0.5) / width, (y + 0.5) / height)`. A flow map's green channel is
//! the vector's y **up** the image (the vector's angle is measured counter-clockwise from +x, as a
//! painter reads it), so its direction in UV is `(x, -y)`.

use std::path::Path;

use glam::Vec2;

use crate::error::{Error, Result};

/// A grid of texels with `C` float channels, sampled bilinearly by UV with edge texels held.
#[derive(Clone, Debug, PartialEq)]
pub struct Grid<const C: usize> {
    /// Texels across.
    pub width: u32,
    /// Texels down.
    pub height: u32,
    /// Row-major texels, top row first.
    pub texels: Vec<[f32; C]>,
}

impl<const C: usize> Grid<C> {
    /// The bilinear mix of the four texels round `uv`; outside [0, 1]² the edge texels hold.
    pub fn sample(&self, uv: Vec2) -> [f32; C] {
        let (w, h) = (self.width as usize, self.height as usize);
        debug_assert_eq!(self.texels.len(), w * h);
        let x = (uv.x * w as f32 - 0.5).clamp(0.0, (w - 1) as f32);
        let y = (uv.y * h as f32 - 0.5).clamp(0.0, (h - 1) as f32);
        let (x0, y0) = (x as usize, y as usize);
        let (x1, y1) = ((x0 + 1).min(w - 1), (y0 + 1).min(h - 1));
        let (fx, fy) = (x - x0 as f32, y - y0 as f32);
        let t = |x: usize, y: usize| self.texels[y * w + x];
        let (a, b, c, d) = (t(x0, y0), t(x1, y0), t(x0, y1), t(x1, y1));
        std::array::from_fn(|k| {
            let top = a[k] + (b[k] - a[k]) * fx;
            let bottom = c[k] + (d[k] - c[k]) * fx;
            top + (bottom - top) * fy
        })
    }
}

/// Where a layer's stroke colours come from, sRGB-encoded 0..255 as the images hold them (the
/// pattern is composited in those values, as an image editor composites).
#[derive(Clone, Debug, PartialEq)]
pub enum ColourMap {
    /// One colour everywhere (`#rrggbb`).
    Flat([u8; 3]),
    /// An image's RGB (its alpha is not used).
    Image(Grid<3>),
}

impl ColourMap {
    /// The colour at `uv`, each channel 0..=255.
    pub fn sample(&self, uv: Vec2) -> [u8; 3] {
        match self {
            ColourMap::Flat(c) => *c,
            ColourMap::Image(grid) => grid.sample(uv).map(|v| (v + 0.5) as u8),
        }
    }

    /// The image's size, if the map is one.
    pub fn size(&self) -> Option<(u32, u32)> {
        match self {
            ColourMap::Flat(_) => None,
            ColourMap::Image(g) => Some((g.width, g.height)),
        }
    }
}

/// Where a layer's stroke directions come from: vectors in the flow map's encoding (x right, y up).
#[derive(Clone, Debug, PartialEq)]
pub enum FlowMap {
    /// One vector everywhere.
    Uniform(Vec2),
    /// An image's red and green, each decoded as `2c - 1`.
    Image(Grid<2>),
}

/// Vectors shorter than this have no direction: a flow map's neutral grey 128 decodes to 1/255 off
/// zero, and its neighbour 127 to the opposite sign.
const MIN_FLOW: f32 = 0.02;

impl FlowMap {
    /// The stroke direction at `uv` as a unit vector in image space (x right, y down), `+x` where
    /// the map has no direction.
    pub fn direction(&self, uv: Vec2) -> Vec2 {
        let v = match self {
            FlowMap::Uniform(v) => *v,
            FlowMap::Image(grid) => Vec2::from(grid.sample(uv)),
        };
        let image = Vec2::new(v.x, -v.y);
        if image.length() < MIN_FLOW {
            Vec2::X
        } else {
            image.normalize()
        }
    }

    /// The image's size, if the map is one.
    pub fn size(&self) -> Option<(u32, u32)> {
        match self {
            FlowMap::Uniform(_) => None,
            FlowMap::Image(g) => Some((g.width, g.height)),
        }
    }
}

/// Reads a colour map image.
pub fn read_colour_map(path: &Path) -> Result<ColourMap> {
    let img = read(path, "colour map", 15)?.into_rgb8();
    let (width, height) = img.dimensions();
    let texels = img.pixels().map(|p| p.0.map(f32::from)).collect();
    Ok(ColourMap::Image(Grid { width, height, texels }))
}

/// Reads a flow map image (8 or 16 bits a channel).
pub fn read_flow_map(path: &Path) -> Result<FlowMap> {
    let img = read(path, "flow map", 20)?.into_rgb32f();
    let (width, height) = img.dimensions();
    let texels = img.pixels().map(|p| [2.0 * p[0] - 1.0, 2.0 * p[1] - 1.0]).collect();
    Ok(FlowMap::Image(Grid { width, height, texels }))
}

/// Reads a mask image as luma 0..1 (white paints, black does not; an alpha channel multiplies in).
pub fn read_mask(path: &Path) -> Result<Grid<1>> {
    let img = read(path, "mask", 12)?.to_luma_alpha32f();
    let (width, height) = img.dimensions();
    let texels = img.pixels().map(|p| [(p[0] * p[1]).clamp(0.0, 1.0)]).collect();
    Ok(Grid { width, height, texels })
}

/// The image at `path`, budgeted with the `extra` bytes a pixel its map is made of.
fn read(path: &Path, what: &str, extra: u64) -> Result<image::DynamicImage> {
    crate::input::image(path, crate::surface::geometry::MAX_TEXTURE_SIDE, extra)
        .map_err(|e| Error::image(path, format!("cannot read the {what}: {e}")))
}

/// Refuses a map whose shape is not the pattern's: maps are read in UV space, so a map of another
/// aspect ratio would be stretched over it. Sizes may differ (a 256² flow map steers a 2048²
/// pattern); aspect ratios within 1% pass, which any rounding of a halved or doubled size meets.
pub fn check_shape(path: &Path, what: &str, map: (u32, u32), pattern: (u32, u32)) -> Result<()> {
    let (mw, mh) = (map.0 as f64, map.1 as f64);
    let (pw, ph) = (pattern.0 as f64, pattern.1 as f64);
    if ((mw / mh) / (pw / ph) - 1.0).abs() > 0.01 {
        return Err(Error::image(
            path,
            format!(
                "the {what} is {}×{} pixels, not the shape of the {}×{} pattern: maps are read in UV space and must have its aspect ratio",
                map.0, map.1, pattern.0, pattern.1
            ),
        ));
    }
    Ok(())
}

/// A `#rrggbb` colour.
pub fn parse_hex_colour(text: &str) -> Option<[u8; 3]> {
    let hex = text.strip_prefix('#')?;
    if hex.len() != 6 || !hex.chars().all(|c| c.is_ascii_hexdigit()) {
        return None;
    }
    let channel = |i: usize| u8::from_str_radix(&hex[i..i + 2], 16).ok();
    Some([channel(0)?, channel(2)?, channel(4)?])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grid_samples_texel_centres_and_mixes_between() {
        let g = Grid {
            width: 2,
            height: 1,
            texels: vec![[0.0], [1.0]],
        };
        assert_eq!(g.sample(Vec2::new(0.25, 0.5)), [0.0]);
        assert_eq!(g.sample(Vec2::new(0.75, 0.5)), [1.0]);
        assert_eq!(g.sample(Vec2::new(0.5, 0.5)), [0.5]);
        assert_eq!(g.sample(Vec2::new(-3.0, 9.0)), [0.0]);
    }

    #[test]
    fn flow_green_points_up_the_image() {
        assert_eq!(FlowMap::Uniform(Vec2::new(0.0, 1.0)).direction(Vec2::ZERO), Vec2::NEG_Y);
        assert_eq!(
            FlowMap::Uniform(Vec2::new(-2.0, 0.0)).direction(Vec2::ZERO),
            Vec2::NEG_X
        );
        // Neutral grey has no direction: +x.
        let grey = 128.0 / 255.0 * 2.0 - 1.0;
        assert_eq!(FlowMap::Uniform(Vec2::splat(grey)).direction(Vec2::ZERO), Vec2::X);
    }

    #[test]
    fn hex_colours() {
        assert_eq!(parse_hex_colour("#c08040"), Some([0xc0, 0x80, 0x40]));
        assert_eq!(parse_hex_colour("c08040"), None);
        assert_eq!(parse_hex_colour("#c0804"), None);
        assert_eq!(parse_hex_colour("#g08040"), None);
    }

    #[test]
    fn shapes_must_match_in_aspect_only() {
        let p = Path::new("m.png");
        assert!(check_shape(p, "mask", (256, 256), (2048, 2048)).is_ok());
        assert!(check_shape(p, "mask", (513, 256), (1024, 512)).is_ok());
        let e = check_shape(p, "mask", (256, 128), (512, 512)).unwrap_err().to_string();
        assert!(e.starts_with("m.png: the mask is 256×128"), "{e}");
    }
}
