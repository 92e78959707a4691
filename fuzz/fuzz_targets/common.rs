//! The loaders take paths, so each fuzz process writes its inputs into one temp folder of its own
//! and reuses the same file names on every iteration.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// This process's temp folder, made on first use.
pub fn dir() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let dir = std::env::temp_dir().join(format!("impasto-fuzz-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("create the fuzz temp folder");
        dir
    })
}

/// Writes `bytes` to `name` in this process's folder and returns the path.
pub fn file(name: &str, bytes: &[u8]) -> PathBuf {
    let path = dir().join(name);
    std::fs::write(&path, bytes).expect("write the fuzz input");
    path
}
