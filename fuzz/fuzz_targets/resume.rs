//! Bytes as a frame on disk that `--resume` looks at: byte 0 is the frame number, bytes 1 and 2
//! the expected width and height, byte 3 says which files are there (bit 0 the sidecar
//! `frame.json`, bit 1 the image, bit 2 the depth AOV `frame.depth.exr`, bit 3 the image is
//! `frame.exr` rather than `frame.png`). Then the sidecar and the image, each after a 16-bit
//! little-endian length, and the AOV is the rest. In the sidecar, `$IMAGE`, `$DEPTH` and `$DIGEST`
//! become the image's and the AOV's checksums and the sequence digest, so that a current frame
//! is within the fuzzer's reach. Runs `frame_on_disk` and asserts what it promises: a frame it
//! keeps has a sidecar with the digest, number and size asked for, and the checksums it records
//! are those of the image and AOV on disk (a PNG image decoding at that size); a frame whose
//! image is missing is Missing, and one whose image is there is not.
#![no_main]

mod common;

use impasto::input::checksum_hex;
use impasto::render::{FrameOnDisk, frame_on_disk};
use impasto::vocab::Aov;

/// The sequence digest the frame must carry to be current.
const DIGEST: &str = "0123456789abcdef";

/// The next piece of `data`: a 16-bit little-endian length, then that many bytes (fewer at the end).
fn piece<'a>(data: &mut &'a [u8]) -> &'a [u8] {
    let len = match data {
        [a, b, rest @ ..] => {
            *data = rest;
            usize::from(u16::from_le_bytes([*a, *b]))
        }
        _ => 0,
    };
    let (piece, rest) = data.split_at(len.min(data.len()));
    *data = rest;
    piece
}

/// Writes `bytes` as `name` when `present`, else makes sure no `name` is left from before.
fn place(name: &str, present: bool, bytes: &[u8]) -> std::path::PathBuf {
    let path = common::dir().join(name);
    if present {
        common::file(name, bytes)
    } else {
        let _ = std::fs::remove_file(&path);
        path
    }
}

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let [frame, width, height, present, rest @ ..] = data else {
        return;
    };
    let mut rest = rest;
    let (frame, size) = (u32::from(*frame), (u32::from(*width), u32::from(*height)));
    let has = |bit: u8| present & (1 << bit) != 0;
    let sidecar = piece(&mut rest);
    let image = piece(&mut rest);
    let depth = rest;
    let image_name = if has(3) { "frame.exr" } else { "frame.png" };
    let (image_sum, depth_sum) = (checksum_hex(image), checksum_hex(depth));
    let sidecar = String::from_utf8_lossy(sidecar)
        .replace("$IMAGE", &image_sum)
        .replace("$DEPTH", &depth_sum)
        .replace("$DIGEST", DIGEST);
    place("frame.json", has(0), sidecar.as_bytes());
    place("frame.depth.exr", has(2), depth);
    // The other image name is removed, so only one image is on disk.
    place(if has(3) { "frame.png" } else { "frame.exr" }, false, &[]);
    let path = place(image_name, has(1), image);
    let found = frame_on_disk(&path, frame, &[Aov::Depth], DIGEST, size);
    match found {
        FrameOnDisk::Missing => assert!(!has(1), "the image is there, yet the frame is missing"),
        FrameOnDisk::Stale => assert!(has(1), "the image is not there, yet the frame is stale"),
        FrameOnDisk::Current => {
            assert!(
                has(0) && has(1) && has(2),
                "a frame kept without all its files: {present:#b}"
            );
            let s: serde_json::Value = serde_json::from_str(&sidecar).expect("a kept frame's sidecar is JSON");
            assert_eq!(s["sequence"]["scene_hash"].as_str(), Some(DIGEST));
            assert_eq!(s["sequence"]["frame"].as_u64(), Some(u64::from(frame)));
            assert_eq!(
                (s["width"].as_u64(), s["height"].as_u64()),
                (Some(size.0.into()), Some(size.1.into()))
            );
            assert_eq!(s["files"][image_name].as_str(), Some(image_sum.as_str()), "{sidecar}");
            assert_eq!(
                s["files"]["frame.depth.exr"].as_str(),
                Some(depth_sum.as_str()),
                "{sidecar}"
            );
            if !has(3) {
                let decoded = image::ImageReader::new(std::io::Cursor::new(image))
                    .with_guessed_format()
                    .ok()
                    .and_then(|r| r.into_dimensions().ok());
                assert_eq!(decoded, Some(size), "a kept PNG frame of another size");
            }
        }
    }
});
