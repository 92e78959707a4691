//! The input files a render reads, recorded as they are read: each file's path and the checksum
//! of its bytes. `resolve` records everything it reads into one list, so a sequence's digest (and
//! a watcher of the inputs) cannot forget a kind of file: every input is read through the
//! checked reader (`crate::input`), which notes each file it reads (`note_bytes`), and the
//! loaders note the optional files they looked for and did not find (`note_absent`).
//!
//! The record is per thread: `record` collects what its closure reads on the calling thread. The
//! resolve stage reads every file on its own thread, so nothing read for it is missed.

use std::cell::RefCell;
use std::path::{Path, PathBuf};

use crate::rng::mix64;

/// A checksum of bytes, fed in pieces: the bytes as little-endian 64-bit words (the last one
/// zero-padded) through SplitMix64, then the length. Stable across builds and platforms, so a
/// sidecar's checksums stay valid for the files they describe.
#[derive(Debug, Clone)]
pub struct Checksum {
    state: u64,
    /// Bytes of a word not yet complete.
    pending: [u8; 8],
    filled: usize,
    length: u64,
}

impl Default for Checksum {
    fn default() -> Self {
        Checksum {
            state: 0x51_7CC1_B727_220A,
            pending: [0; 8],
            filled: 0,
            length: 0,
        }
    }
}

impl Checksum {
    /// Feeds `bytes`, in order.
    pub fn update(&mut self, mut bytes: &[u8]) {
        self.length += bytes.len() as u64;
        while !bytes.is_empty() {
            let take = (8 - self.filled).min(bytes.len());
            self.pending[self.filled..self.filled + take].copy_from_slice(&bytes[..take]);
            self.filled += take;
            bytes = &bytes[take..];
            if self.filled == 8 {
                self.word(u64::from_le_bytes(self.pending));
                self.filled = 0;
            }
        }
    }

    fn word(&mut self, w: u64) {
        self.state = mix64(self.state ^ mix64(w));
    }

    /// The checksum of everything fed.
    pub fn finish(mut self) -> u64 {
        if self.filled > 0 {
            self.pending[self.filled..].fill(0);
            self.word(u64::from_le_bytes(self.pending));
        }
        let length = self.length;
        self.word(length);
        self.state
    }
}

/// The checksum of `bytes`, as 16 hex digits (how sidecars record it).
pub fn checksum_hex(bytes: &[u8]) -> String {
    let mut sum = Checksum::default();
    sum.update(bytes);
    format!("{:016x}", sum.finish())
}

/// One file read, or looked for: where, and the checksum of the bytes read.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct InputFile {
    /// The path as the reader opened it.
    pub path: PathBuf,
    /// `checksum_hex` of the bytes read; `None` for an optional file that was not there (a
    /// brush's height map, an OBJ's material library), whose arrival changes the render too.
    pub checksum: Option<String>,
}

/// Every file read, in the order first read; a file read twice is listed once, with the
/// checksum of its first read.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Inputs {
    files: Vec<InputFile>,
    /// What reading found that a user may not expect (a material library left behind), once each.
    warnings: Vec<String>,
}

impl Inputs {
    /// The files read, with their checksums.
    pub fn files(&self) -> &[InputFile] {
        &self.files
    }

    /// What reading the files found that a user may not expect, in order, each once.
    pub fn warnings(&self) -> &[String] {
        &self.warnings
    }

    fn warn(&mut self, text: String) {
        if !self.warnings.contains(&text) {
            self.warnings.push(text);
        }
    }

    /// The paths read, in order: what a watcher watches.
    pub fn paths(&self) -> impl Iterator<Item = &Path> {
        self.files.iter().map(|f| f.path.as_path())
    }

    fn add(&mut self, path: &Path, checksum: Option<String>) {
        if !self.files.iter().any(|f| f.path == path) {
            self.files.push(InputFile {
                path: path.to_path_buf(),
                checksum,
            });
        }
    }
}

thread_local! {
    /// The record `record` is collecting on this thread, if any.
    static RECORDING: RefCell<Option<Inputs>> = const { RefCell::new(None) };
}

/// Runs `f`, collecting every file it reads on this thread (through `note_bytes` and
/// `note_absent`). Records nest: an inner one collects its own files and hands them to the outer.
pub fn record<T>(f: impl FnOnce() -> T) -> (T, Inputs) {
    /// Puts the outer record back even if `f` unwinds.
    struct Restore(Option<Inputs>);
    impl Drop for Restore {
        fn drop(&mut self) {
            let outer = self.0.take();
            RECORDING.with(|r| {
                let inner = std::mem::replace(&mut *r.borrow_mut(), outer);
                if let (Some(inner), Some(outer)) = (inner, r.borrow_mut().as_mut()) {
                    for file in inner.files {
                        outer.add(&file.path, file.checksum);
                    }
                    for text in inner.warnings {
                        outer.warn(text);
                    }
                }
            });
        }
    }
    let outer = RECORDING.with(|r| r.borrow_mut().replace(Inputs::default()));
    let restore = Restore(outer);
    let value = f();
    let inputs = RECORDING.with(|r| r.borrow().clone()).unwrap_or_default();
    drop(restore);
    (value, inputs)
}

/// Notes that `path` was read and held `bytes`.
pub(crate) fn note_bytes(path: &Path, bytes: &[u8]) {
    RECORDING.with(|r| {
        if let Some(inputs) = r.borrow_mut().as_mut() {
            inputs.add(path, Some(checksum_hex(bytes)));
        }
    });
}

/// Notes that the optional file `path` was looked for and is not there.
pub(crate) fn note_absent(path: &Path) {
    RECORDING.with(|r| {
        if let Some(inputs) = r.borrow_mut().as_mut() {
            inputs.add(path, None);
        }
    });
}

/// Notes something reading found that a user may not expect, for the run to say.
pub(crate) fn note_warning(text: String) {
    RECORDING.with(|r| {
        if let Some(inputs) = r.borrow_mut().as_mut() {
            inputs.warn(text);
        }
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn checksums_do_not_depend_on_how_the_bytes_are_split() {
        let bytes: Vec<u8> = (0..100u8).collect();
        let whole = checksum_hex(&bytes);
        let mut pieces = Checksum::default();
        for piece in bytes.chunks(7) {
            pieces.update(piece);
        }
        assert_eq!(format!("{:016x}", pieces.finish()), whole);
        // A trailing zero byte and a changed byte both change it.
        assert_ne!(checksum_hex(&bytes[..99]), checksum_hex(&[&bytes[..99], &[0]].concat()));
        assert_ne!(checksum_hex(b"abc"), checksum_hex(b"abd"));
        assert_ne!(checksum_hex(b""), checksum_hex(&[0]));
    }

    /// Calls that read a file's bytes.
    const READS: &[&str] = &[
        "fs::read(",
        "fs::read_to_string(",
        "File::open(",
        "image::open(",
        "ImageReader::open(",
        "image_dimensions(",
    ];

    /// Every library source below `dir` that may read a user's file, outside its tests: all but
    /// the checked reader itself, the command line, `output` (it opens folders only, to lock
    /// them) and `budget` (it reads the machine's `/proc`).
    fn loader_sources(dir: &Path, out: &mut Vec<(PathBuf, String)>) {
        for entry in std::fs::read_dir(dir).unwrap() {
            let path = entry.unwrap().path();
            let name = path.file_name().unwrap_or_default();
            if ["input", "main.rs", "cli", "output", "budget.rs"]
                .iter()
                .any(|n| name == *n)
            {
                continue;
            }
            if path.is_dir() {
                loader_sources(&path, out);
            } else if path.extension().is_some_and(|e| e == "rs") {
                let text = std::fs::read_to_string(&path).unwrap();
                let code = text.split("#[cfg(test)]").next().unwrap_or_default().to_string();
                out.push((path, code));
            }
        }
    }

    #[test]
    fn the_loaders_read_files_only_through_the_checked_reader_which_notes_them() {
        let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
        let mut sources = Vec::new();
        loader_sources(&src, &mut sources);
        let mut raw = Vec::new();
        for (path, code) in &sources {
            for (i, line) in code.lines().enumerate() {
                if !line.trim_start().starts_with("//") && READS.iter().any(|r| line.contains(r)) {
                    raw.push(format!("{}:{}: {}", path.display(), i + 1, line.trim()));
                }
            }
        }
        assert!(
            raw.is_empty(),
            "file reads that `resolve` would not record: read through crate::input, which checks the file and notes it\n{}",
            raw.join("\n")
        );
    }

    #[test]
    fn a_record_collects_reads_once_each_and_passes_them_outward() {
        note_bytes(Path::new("unrecorded"), b"x");
        let ((), outer) = record(|| {
            note_bytes(Path::new("a"), b"1");
            let ((), inner) = record(|| {
                note_bytes(Path::new("b"), b"2");
                note_bytes(Path::new("a"), b"changed");
            });
            assert_eq!(inner.paths().collect::<Vec<_>>(), [Path::new("b"), Path::new("a")]);
        });
        assert_eq!(outer.paths().collect::<Vec<_>>(), [Path::new("a"), Path::new("b")]);
        assert_eq!(outer.files()[0].checksum, Some(checksum_hex(b"1")));
    }
}
