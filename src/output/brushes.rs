//! The brush catalogue written out as PNG files, each profile beside its height.

use image::{GrayImage, ImageEncoder};
use std::path::{Path, PathBuf};

use crate::output::write_atomic;
use crate::paint::brush::{BrushImages, height_path};

/// Write the brushes of `catalogue` (named profiles, as [`crate::paint::brush::catalogue`]
/// makes them) into `dir` (created if needed): `<name>.png` and, beside it, `<name>.height.png`.
///
/// Each file goes through [`write_atomic`], so a reader never sees a half-written brush. Returns
/// the final paths in catalogue order, each opacity profile before its height.
pub fn write_catalogue(dir: &Path, catalogue: &[(String, BrushImages)]) -> crate::Result<Vec<PathBuf>> {
    std::fs::create_dir_all(dir).map_err(|e| crate::Error::io(dir, e))?;
    let mut paths = Vec::with_capacity(2 * catalogue.len());
    for (name, images) in catalogue {
        let path = dir.join(format!("{name}.png"));
        let height = height_path(&path);
        write_atomic(&path, &encode_png(&images.opacity))?;
        write_atomic(&height, &encode_png(&images.height))?;
        paths.extend([path, height]);
    }
    Ok(paths)
}

/// An 8-bit greyscale PNG in memory.
fn encode_png(img: &GrayImage) -> Vec<u8> {
    let mut bytes = Vec::new();
    let result = image::codecs::png::PngEncoder::new(&mut bytes).write_image(
        img.as_raw(),
        img.width(),
        img.height(),
        image::ExtendedColorType::L8,
    );
    // Encoding into memory cannot fail for a well-formed buffer; the sizes are the image's own.
    debug_assert!(result.is_ok(), "{result:?}");
    bytes
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::paint::brush::{Brush, BrushKind, catalogue};

    /// A fresh folder under the system temp dir, unique to the test.
    fn scratch(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("impasto-brushes-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }
    #[test]
    fn write_catalogue_round_trips_without_temp_files() {
        let d = scratch("cat").join("nested/brushes");
        let cat = catalogue();
        let paths = write_catalogue(&d, &cat).unwrap();
        assert_eq!(paths.len(), 18);
        for (pair, (name, images)) in paths.chunks_exact(2).zip(&cat) {
            assert_eq!(
                pair,
                [d.join(format!("{name}.png")), d.join(format!("{name}.height.png"))]
            );
            let back = |p: &Path| image::open(p).unwrap().into_luma8();
            assert!(back(&pair[0]) == images.opacity, "{name} did not read back identical");
            assert!(
                back(&pair[1]) == images.height,
                "{name} height did not read back identical"
            );
        }
        // Loading a catalogue file picks up its height profile beside it.
        let b = Brush::from_png_file(&paths[0]).unwrap();
        assert_eq!(b, Brush::generated(BrushKind::General, 1));
        let mut files: Vec<String> = std::fs::read_dir(&d)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        files.sort();
        assert_eq!(files.len(), 18, "{files:?}");
        assert!(files.iter().all(|f| f.ends_with(".png")), "{files:?}");
        // Writing again over existing files works too.
        write_catalogue(&d, &cat).unwrap();
        std::fs::remove_dir_all(d.parent().unwrap().parent().unwrap()).unwrap();
    }
}
