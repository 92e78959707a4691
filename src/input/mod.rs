//! Every input file is read here. Only a regular file is opened: a FIFO or a device blocks or
//! never ends, and a folder cannot be read, so each is refused by name before `open`. A file is
//! read only up to the size its reader allows, and an image's size is read from its header and
//! budgeted before its pixels are decoded. Each read is noted in the input record (`record`)
//! that a sequence's digest and a watcher of the inputs use.

mod record;

use std::collections::HashSet;
use std::fs::{File, FileType};
use std::io::{self, Cursor, Read};
use std::path::{Path, PathBuf};
use std::sync::{Mutex, PoisonError};

use image::{DynamicImage, ImageDecoder, ImageReader};

pub use record::{Checksum, InputFile, Inputs, checksum_hex, record};
pub(crate) use record::{note_absent, note_bytes, note_warning};

/// The most bytes of a text input (a scene, a pattern layers file, a sidecar): the largest scene
/// we ship is 6 kB, and a sidecar with 100,000 objects under 30 MB.
pub const MAX_TEXT_BYTES: u64 = 64 << 20;

/// The most bytes of an image file: a 16384² RGBA PNG of noise is about 1.1 GB.
pub const MAX_IMAGE_BYTES: u64 = 2 << 30;

/// `path` opened for reading when it is a regular file (through any symlinks). A FIFO, device,
/// socket or folder is refused unopened, with what it is: "is a FIFO, not a file".
pub fn open(path: &Path) -> io::Result<File> {
    note_read(path);
    let kind = std::fs::metadata(path)?.file_type();
    if !kind.is_file() {
        return Err(io::Error::new(
            io::ErrorKind::InvalidInput,
            format!("is {}, not a file", what(kind)),
        ));
    }
    File::open(path)
}

/// The files opened so far by this process, as given to the reader, each once (in the order
/// first read, and as a set): a process that reads the same files again and again (a resumed
/// sequence's frames, a fuzzer) would otherwise grow the list, and every alias check with it.
static FILES_READ: Mutex<(Vec<PathBuf>, Option<HashSet<PathBuf>>)> = Mutex::new((Vec::new(), None));

/// Notes that the run reads `path`, so that no output of it may replace that file: every read
/// here notes its file; a command notes an input it has not read yet but will.
pub fn note_read(path: &Path) {
    let mut files = FILES_READ.lock().unwrap_or_else(PoisonError::into_inner);
    let (order, seen) = &mut *files;
    if seen.get_or_insert_default().insert(path.to_path_buf()) {
        order.push(path.to_path_buf());
    }
}

/// The files noted by [`note_read`] so far, in the order first read.
pub fn files_read() -> Vec<PathBuf> {
    FILES_READ.lock().unwrap_or_else(PoisonError::into_inner).0.clone()
}

/// What a file that is not a regular file is, for errors.
fn what(kind: FileType) -> &'static str {
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if kind.is_fifo() {
            return "a FIFO";
        }
        if kind.is_socket() {
            return "a socket";
        }
        if kind.is_char_device() || kind.is_block_device() {
            return "a device";
        }
    }
    if kind.is_dir() { "a folder" } else { "a special file" }
}

/// The bytes of the regular file at `path`; one over `limit` bytes is refused unread.
pub fn read(path: &Path, limit: u64) -> io::Result<Vec<u8>> {
    let file = open(path)?;
    let too_large = || {
        io::Error::new(
            io::ErrorKind::FileTooLarge,
            format!("is larger than the {} bytes it may be", limit),
        )
    };
    let len = file.metadata()?.len();
    if len > limit {
        return Err(too_large());
    }
    // A sparse file can claim more than the machine has.
    crate::budget::check_memory(len as f64)
        .map_err(|m| io::Error::new(io::ErrorKind::OutOfMemory, format!("is {len} bytes, which {m}")))?;
    let mut bytes = Vec::with_capacity(len as usize);
    // A file that grows while it is read stops one byte past the limit.
    file.take(limit.saturating_add(1)).read_to_end(&mut bytes)?;
    if bytes.len() as u64 > limit {
        return Err(too_large());
    }
    note_bytes(path, &bytes);
    Ok(bytes)
}

/// The first `length` bytes of the regular file at `path` (fewer if it is shorter): a glTF
/// buffer's file may run on past the buffer.
pub fn read_prefix(path: &Path, length: u64) -> io::Result<Vec<u8>> {
    let mut bytes = Vec::new();
    open(path)?.take(length).read_to_end(&mut bytes)?;
    note_bytes(path, &bytes);
    Ok(bytes)
}

/// The UTF-8 text of the regular file at `path`, at most `limit` bytes.
pub fn read_text(path: &Path, limit: u64) -> io::Result<String> {
    String::from_utf8(read(path, limit)?)
        .map_err(|e| io::Error::new(io::ErrorKind::InvalidData, format!("is not UTF-8 text ({e})")))
}

/// Decodes the image file at `path` ([`decode_image`]).
pub fn image(path: &Path, max_side: u32, extra: u64) -> Result<DynamicImage, String> {
    let bytes = read(path, MAX_IMAGE_BYTES).map_err(|e| e.to_string())?;
    decode_image(&bytes, max_side, extra)
}

/// Decodes image `bytes` of any format `image` reads (guessed from the bytes), refusing from
/// its header, before any pixel is decoded, one with a side over `max_side` pixels or whose
/// pixels, with `extra` bytes a pixel more that the caller will make of them, the process
/// cannot hold.
pub fn decode_image(bytes: &[u8], max_side: u32, extra: u64) -> Result<DynamicImage, String> {
    let mut reader = ImageReader::new(Cursor::new(bytes))
        .with_guessed_format()
        .map_err(|e| e.to_string())?;
    // The budget below replaces the crate's fixed 512 MiB cap on the decoded pixels.
    reader.no_limits();
    let decoder = reader.into_decoder().map_err(|e| e.to_string())?;
    let (w, h) = decoder.dimensions();
    if w > max_side || h > max_side {
        return Err(format!(
            "it is {w}×{h} pixels, more than the {max_side}×{max_side} it may be"
        ));
    }
    let need = decoder.total_bytes() as f64 + (extra as f64) * w as f64 * h as f64 + bytes.len() as f64;
    crate::budget::check_memory(need).map_err(|m| format!("it is {w}×{h} pixels, which {m}"))?;
    DynamicImage::from_decoder(decoder).map_err(|e| e.to_string())
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// A fresh, empty folder for the test files of `name`, in the temp dir and of this process.
    pub(crate) fn scratch(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("impasto-input-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    #[test]
    fn only_regular_files_are_read_and_each_other_kind_is_named() {
        let dir = scratch("kinds");
        let file = dir.join("a.txt");
        std::fs::write(&file, "four").unwrap();
        assert_eq!(read(&file, 4).unwrap(), b"four");
        let e = read(&file, 3).unwrap_err();
        assert_eq!(e.kind(), io::ErrorKind::FileTooLarge);
        assert!(e.to_string().contains("3 bytes"), "{e}");
        assert_eq!(read(&dir, 10).unwrap_err().to_string(), "is a folder, not a file");
        let fifo = dir.join("fifo");
        assert!(
            std::process::Command::new("mkfifo")
                .arg(&fifo)
                .status()
                .unwrap()
                .success()
        );
        assert_eq!(read(&fifo, 10).unwrap_err().to_string(), "is a FIFO, not a file");
        assert_eq!(read(&dir.join("none"), 10).unwrap_err().kind(), io::ErrorKind::NotFound);
        std::fs::write(&file, [0xff, 0xfe]).unwrap();
        assert!(read_text(&file, 10).unwrap_err().to_string().contains("not UTF-8"));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_file_read_again_is_listed_once() {
        let dir = scratch("again");
        let (a, b) = (dir.join("a.txt"), dir.join("b.txt"));
        for path in [&a, &b, &a, &a, &b] {
            note_read(path);
        }
        let listed: Vec<PathBuf> = files_read().into_iter().filter(|p| p.starts_with(&dir)).collect();
        assert_eq!(listed, [a, b]);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn an_image_over_its_side_is_refused_from_its_header() {
        let png = crate::output::encode_rgb_png(&vec![0; 3 * 20_000], 20_000, 1);
        let e = decode_image(&png, 16384, 0).unwrap_err();
        assert!(e.contains("20000×1 pixels") && e.contains("16384×16384"), "{e}");
        assert_eq!(decode_image(&png, 20_000, 0).unwrap().width(), 20_000);
    }
}
