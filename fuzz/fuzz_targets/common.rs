//! The loaders take paths, so each fuzz process writes its inputs into one temp folder of its own
//! and reuses the same file names on every iteration.

use std::path::PathBuf;
use std::sync::OnceLock;

/// Writes `bytes` to `name` in this process's folder and returns the path.
pub fn file(name: &str, bytes: &[u8]) -> PathBuf {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    let dir = DIR.get_or_init(|| {
        let dir = std::env::temp_dir().join(format!("impasto-fuzz-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("create the fuzz temp folder");
        dir
    });
    let path = dir.join(name);
    std::fs::write(&path, bytes).expect("write the fuzz input");
    path
}
