//! Brush images: the committed catalogue embedded in the binary, and brush PNGs read from disk.

use image::{DynamicImage, GrayImage};
use std::path::{Path, PathBuf};

use super::{Brush, BrushImages, BrushKind, generate};

/// The committed catalogue, embedded: (kind, variant, opacity PNG, height PNG).
const EMBEDDED: [(BrushKind, u32, &[u8], &[u8]); 9] = {
    macro_rules! brush {
        ($kind:expr, $variant:literal, $name:literal) => {
            (
                $kind,
                $variant,
                include_bytes!(concat!("../../../brushes/", $name, ".png")),
                include_bytes!(concat!("../../../brushes/", $name, ".height.png")),
            )
        };
    }
    [
        brush!(BrushKind::General, 1, "general-1"),
        brush!(BrushKind::General, 2, "general-2"),
        brush!(BrushKind::General, 3, "general-3"),
        brush!(BrushKind::Long, 1, "long-1"),
        brush!(BrushKind::Long, 2, "long-2"),
        brush!(BrushKind::Long, 3, "long-3"),
        brush!(BrushKind::Short, 1, "short-1"),
        brush!(BrushKind::Short, 2, "short-2"),
        brush!(BrushKind::Short, 3, "short-3"),
    ]
};

/// The profiles of a catalogue brush decoded from the embedded PNGs (`None` for a variant the
/// catalogue does not hold).
fn embedded(kind: BrushKind, variant: u32) -> Option<BrushImages> {
    let &(_, _, opacity, height) = EMBEDDED.iter().find(|e| e.0 == kind && e.1 == variant)?;
    let decode = |png: &[u8]| {
        image::load_from_memory_with_format(png, image::ImageFormat::Png)
            .ok()
            .map(|img| img.into_luma8())
    };
    Some(BrushImages {
        opacity: decode(opacity)?,
        height: decode(height)?,
    })
}

/// Where the height profile of the brush image `path` lives: `NAME.height.EXT` beside `NAME.EXT`.
pub fn height_path(path: &Path) -> PathBuf {
    let ext = path
        .extension()
        .map(|e| e.to_string_lossy().into_owned())
        .unwrap_or_default();
    path.with_extension(format!("height.{ext}"))
}

impl Brush {
    /// The brush [`generate`] makes for `kind` and `variant`, named `<kind>-<variant>`, with its
    /// height profile.
    ///
    /// The nine catalogue brushes (variants 1 to 3) are decoded from the PNGs committed in
    /// `brushes/`, embedded in the binary: 0.2 ms for all nine against 0.7 s to generate them.
    /// `tests/brushes.rs` holds those files equal to the generator's output, byte for byte, so the
    /// two cannot drift apart; other variants are generated.
    pub fn generated(kind: BrushKind, variant: u32) -> Brush {
        let images = embedded(kind, variant).unwrap_or_else(|| generate(kind, variant));
        let plane = |img: &GrayImage| img.as_raw().iter().map(|&p| p as f32 / 255.0).collect();
        Brush {
            name: format!("{}-{variant}", kind.name()),
            width: images.opacity.width(),
            height: images.opacity.height(),
            opacity: plane(&images.opacity),
            relief: plane(&images.height),
        }
    }

    /// The catalogue brushes `name` stands for: a kind (`general`, `long`, `short`: its three
    /// variants) or one profile (`long-2`); `None` for any other name (a file path).
    pub fn catalogue_named(name: &str) -> Option<Vec<Brush>> {
        let kinds = BrushKind::ALL;
        if let Some(kind) = kinds.iter().find(|k| k.name() == name) {
            return Some((1..=3).map(|v| Brush::generated(*kind, v)).collect());
        }
        let (kind, variant) = name.split_once('-')?;
        let kind = kinds.into_iter().find(|k| k.name() == kind)?;
        let variant = ["1", "2", "3"].iter().position(|v| *v == variant)? as u32 + 1;
        Some(vec![Brush::generated(kind, variant)])
    }

    /// Load a user-supplied brush PNG (any colour type or bit depth), with its height profile
    /// from [`height_path`] when that file exists, else derived ([`Brush::from_opacity`]).
    ///
    /// Colour is reduced to luma. If the image has a meaningful alpha channel (not all
    /// opaque) it is multiplied in; if moreover the visible pixels are all one shade (a
    /// plain silhouette, e.g. black paint on transparency), alpha alone is the opacity,
    /// since the shade carries no shape. A height file is read as luma (any bit depth; alpha
    /// ignored) and must have the brush's size. The brush is named after the file stem.
    pub fn from_png_file(path: &Path) -> Result<Brush, String> {
        let img = crate::input::image(path, MAX_BRUSH_SIDE, BRUSH_BYTES_PER_PIXEL)
            .map_err(|e| format!("cannot load brush {}: {e}", path.display()))?;
        let name = path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        let mut brush = Self::from_dynamic(&name, &img);
        if brush.width == 0 || brush.height == 0 || brush.opacity.iter().all(|&o| o < 0.5 / 255.0) {
            return Err(format!("cannot load brush {}: brush image is empty", path.display()));
        }
        let height_file = height_path(path);
        if height_file.exists() {
            let fail = |what: String| format!("cannot load height profile {}: {what}", height_file.display());
            let img = crate::input::image(&height_file, MAX_BRUSH_SIDE, BRUSH_BYTES_PER_PIXEL).map_err(fail)?;
            if (img.width(), img.height()) != (brush.width, brush.height) {
                return Err(fail(format!(
                    "it is {}×{} pixels, its brush {} is {}×{}",
                    img.width(),
                    img.height(),
                    path.display(),
                    brush.width,
                    brush.height
                )));
            }
            brush.relief = img.to_luma32f().into_raw().iter().map(|h| h.clamp(0.0, 1.0)).collect();
        } else {
            crate::input::note_absent(&height_file);
        }
        Ok(brush)
    }

    fn from_dynamic(name: &str, img: &DynamicImage) -> Brush {
        let la = img.to_luma_alpha32f();
        let (width, height) = la.dimensions();
        let px = la.as_raw();
        let has_alpha = img.color().has_alpha() && px.chunks_exact(2).any(|p| p[1] < 0.999);
        let opacity = if has_alpha {
            // Range of luma over the pixels that are actually visible.
            let (lo, hi) = px
                .chunks_exact(2)
                .filter(|p| p[1] > 0.05)
                .fold((f32::MAX, f32::MIN), |(lo, hi), p| (lo.min(p[0]), hi.max(p[0])));
            let silhouette = hi - lo < 0.02;
            px.chunks_exact(2)
                .map(|p| {
                    let a = p[1].clamp(0.0, 1.0);
                    if silhouette { a } else { p[0].clamp(0.0, 1.0) * a }
                })
                .collect()
        } else {
            px.chunks_exact(2).map(|p| p[0].clamp(0.0, 1.0)).collect()
        };
        Brush::from_opacity(name, width, height, opacity)
    }
}

/// Sides of a brush profile, in pixels: the catalogue's are 64 × 160, and a stroke is rarely
/// drawn more than a few hundred pixels long.
const MAX_BRUSH_SIDE: u32 = 4096;

/// Bytes a pixel a brush keeps beyond its decoded image: its opacity and height as f32, and luma.
const BRUSH_BYTES_PER_PIXEL: u64 = 16;

#[cfg(test)]
mod tests {
    use super::*;
    use image::Luma;

    #[test]
    fn embedded_catalogue_is_the_generators_output() {
        for kind in BrushKind::ALL {
            for v in 1..=3 {
                assert!(embedded(kind, v) == Some(generate(kind, v)), "{}-{v}", kind.name());
            }
        }
        assert_eq!(embedded(BrushKind::Long, 4), None);
        assert_eq!(Brush::generated(BrushKind::Long, 4).name, "long-4");
    }

    /// A fresh scratch directory per test.
    fn scratch(tag: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("impasto-brush-{}-{tag}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn from_png_file_reports_bad_files() {
        let d = scratch("bad");
        let missing = d.join("nope.png");
        let e = Brush::from_png_file(&missing).unwrap_err();
        assert!(e.contains(&missing.display().to_string()), "{e}");
        let text = d.join("notes.png");
        std::fs::write(&text, "this is not a png at all").unwrap();
        let e = Brush::from_png_file(&text).unwrap_err();
        assert!(e.contains(&text.display().to_string()), "{e}");
        let black = d.join("black.png");
        GrayImage::new(8, 8).save(&black).unwrap();
        let e = Brush::from_png_file(&black).unwrap_err();
        assert!(e.contains("brush image is empty") && e.contains("black.png"), "{e}");
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn from_png_file_uses_alpha_and_luma() {
        let d = scratch("alpha");
        // White paint whose shape is in alpha: opacity = alpha.
        let path = d.join("rgba.png");
        let img = image::RgbaImage::from_fn(4, 3, |x, y| image::Rgba([255, 255, 255, (x * 60 + y * 5) as u8]));
        img.save(&path).unwrap();
        let b = Brush::from_png_file(&path).unwrap();
        assert_eq!((b.width, b.height, b.name.as_str()), (4, 3, "rgba"));
        for y in 0..3 {
            for x in 0..4 {
                let want = (x * 60 + y * 5) as f32 / 255.0;
                assert!((b.opacity[(y * 4 + x) as usize] - want).abs() < 1e-3);
            }
        }
        // Luma and alpha both vary: they multiply.
        let path = d.join("mixed.png");
        let img = image::RgbaImage::from_fn(2, 1, |x, _| {
            if x == 0 {
                image::Rgba([255, 255, 255, 128])
            } else {
                image::Rgba([51, 51, 51, 255])
            }
        });
        img.save(&path).unwrap();
        let b = Brush::from_png_file(&path).unwrap();
        assert!((b.opacity[0] - 128.0 / 255.0).abs() < 1e-3, "{:?}", b.opacity);
        assert!((b.opacity[1] - 0.2).abs() < 1e-3, "{:?}", b.opacity);
        // Black silhouette on transparency: alpha alone carries the shape.
        let path = d.join("silhouette.png");
        let img = image::RgbaImage::from_fn(2, 1, |x, _| image::Rgba([0, 0, 0, (x * 200) as u8]));
        img.save(&path).unwrap();
        let b = Brush::from_png_file(&path).unwrap();
        assert!(b.opacity[0].abs() < 1e-5 && (b.opacity[1] - 200.0 / 255.0).abs() < 1e-3);
        // Colour without alpha: luma.
        let path = d.join("rgb.png");
        image::RgbImage::from_pixel(2, 2, image::Rgb([200, 200, 200]))
            .save(&path)
            .unwrap();
        let b = Brush::from_png_file(&path).unwrap();
        assert!(b.opacity.iter().all(|&o| (o - 200.0 / 255.0).abs() < 1e-3));
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn from_png_file_reads_the_height_beside_it_or_derives_one() {
        let d = scratch("height");
        let path = d.join("dab.png");
        GrayImage::from_fn(4, 3, |x, _| Luma([60 * x as u8 + 10]))
            .save(&path)
            .unwrap();
        let derived = Brush::from_png_file(&path).unwrap();
        assert_eq!(derived, Brush::from_opacity("dab", 4, 3, derived.opacity.clone()));
        // A 16-bit height file beside it is used as it is.
        let height = d.join("dab.height.png");
        assert_eq!(height_path(&path), height);
        image::ImageBuffer::<Luma<u16>, _>::from_fn(4, 3, |_, y| Luma([20_000 * y as u16]))
            .save(&height)
            .unwrap();
        let b = Brush::from_png_file(&path).unwrap();
        assert_eq!(b.opacity, derived.opacity);
        for (i, z) in b.relief.iter().enumerate() {
            let want = 20_000.0 * (i / 4) as f32 / 65_535.0;
            assert!((z - want).abs() < 1e-4, "pixel {i}: {z} vs {want}");
        }
        // A height file of another size, or not an image: an error that names it.
        GrayImage::new(4, 4).save(&height).unwrap();
        let e = Brush::from_png_file(&path).unwrap_err();
        assert!(e.contains(&height.display().to_string()) && e.contains("4×4"), "{e}");
        std::fs::write(&height, "not a png").unwrap();
        let e = Brush::from_png_file(&path).unwrap_err();
        assert!(e.contains(&height.display().to_string()), "{e}");
        std::fs::remove_dir_all(&d).unwrap();
    }
}
