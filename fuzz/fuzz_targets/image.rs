//! Bytes as a brush PNG through `Brush::from_png_file`. Bytes after the first PNG's `IEND` chunk
//! become its height profile (`NAME.height.png`), so both images and their size check are reached.
//! The same bytes also go through the mask-texture loader (`Texture::read`).
#![no_main]

mod common;

/// `IEND` chunk type plus its fixed CRC: the end of a PNG stream.
const IEND: &[u8] = b"IEND\xae\x42\x60\x82";

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let (opacity, height) = match data.windows(IEND.len()).position(|w| w == IEND) {
        Some(i) => data.split_at(i + IEND.len()),
        None => (data, &[][..]),
    };
    let path = common::file("brush.png", opacity);
    let height_path = impasto::paint::brush::height_path(&path);
    if height.is_empty() {
        let _ = std::fs::remove_file(&height_path);
    } else {
        std::fs::write(&height_path, height).expect("write the height profile");
    }
    let _ = impasto::paint::brush::Brush::from_png_file(&path);
    let _ = impasto::surface::geometry::Texture::read(&path);
});
