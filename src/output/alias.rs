//! Outputs never alias: every file a run reads is noted as it is opened, and before anything is
//! written each output is resolved (through `..` and symbolic links, the way the OS will open it)
//! and refused when it is one of those inputs or another output of the same run. Outputs may not
//! exist yet, so a path is resolved as its folder's canonical form plus its file name.
//!
//! The inputs are the files `crate::input` has opened ([`crate::input::files_read`]): every input
//! is read there, so a new input kind cannot be forgotten by the check.

use std::collections::HashMap;
use std::path::{Component, Path, PathBuf};

use crate::error::{Error, Result};

/// One output of a run: what the command line calls it (`-o`, `--displacement`, `the depth AOV`)
/// and its path as given.
#[derive(Debug, Clone)]
pub struct Output {
    /// The flag or role that names it, for the error.
    pub role: String,
    /// The path as the user gave it (or as derived from it).
    pub path: PathBuf,
}

impl Output {
    /// An output named `role` at `path`.
    pub fn new(role: impl Into<String>, path: impl Into<PathBuf>) -> Output {
        Output {
            role: role.into(),
            path: path.into(),
        }
    }
}

/// Refuses the first output that resolves to a file this run has read ([`crate::input::files_read`]) or to an
/// earlier output, naming both paths as given. Run before anything is written.
pub fn refuse_aliases(outputs: &[Output]) -> Result<()> {
    check(outputs, &crate::input::files_read())
}

/// [`refuse_aliases`] against `inputs`.
fn check(outputs: &[Output], inputs: &[PathBuf]) -> Result<()> {
    let mut folders = HashMap::new();
    let mut read: HashMap<PathBuf, &Path> = HashMap::new();
    for input in inputs {
        read.entry(resolved(input, &mut folders)).or_insert(input);
    }
    let mut written: HashMap<PathBuf, &Output> = HashMap::new();
    for out in outputs {
        let at = resolved(&out.path, &mut folders);
        if let Some(input) = read.get(&at) {
            return Err(Error::Usage(format!(
                "{} {}: is the input {}, which this run reads: an output never replaces an input; write it elsewhere",
                out.role,
                out.path.display(),
                input.display()
            )));
        }
        if let Some(first) = written.get(&at) {
            return Err(Error::Usage(format!(
                "{} {}: is the same file as {} {}: each output needs its own file",
                out.role,
                out.path.display(),
                first.role,
                first.path.display()
            )));
        }
        written.insert(at, out);
    }
    Ok(())
}

/// Where `path` leads: its final symbolic links followed (a dangling one to the file it names),
/// then its folder made canonical (resolving `..` and links), with the file name appended.
/// `folders` caches the canonical folders, as a sequence's thousands of files share a few.
pub fn resolved(path: &Path, folders: &mut HashMap<PathBuf, PathBuf>) -> PathBuf {
    let target = super::follow_links(path).unwrap_or_else(|_| path.to_path_buf());
    match (target.parent(), target.file_name()) {
        (Some(folder), Some(name)) => {
            let folder = folders
                .entry(folder.to_path_buf())
                .or_insert_with(|| canonical_folder(folder))
                .clone();
            folder.join(name)
        }
        _ => canonical_folder(&target),
    }
}

/// `dir` made canonical; a folder that does not exist yet is its nearest existing ancestor's
/// canonical form with the rest appended, `..` taken lexically there.
fn canonical_folder(dir: &Path) -> PathBuf {
    let dir = if dir.as_os_str().is_empty() {
        Path::new(".")
    } else {
        dir
    };
    if let Ok(canonical) = dir.canonicalize() {
        return canonical;
    }
    let mut rest = Vec::new();
    let mut ancestor = dir;
    let base = loop {
        match (ancestor.parent(), ancestor.components().next_back()) {
            (Some(parent), Some(last)) => {
                rest.push(last);
                let top = parent.as_os_str().is_empty();
                ancestor = if top { Path::new(".") } else { parent };
                match ancestor.canonicalize() {
                    Ok(canonical) => break canonical,
                    Err(_) if top => return dir.to_path_buf(),
                    Err(_) => {}
                }
            }
            _ => return dir.to_path_buf(),
        }
    };
    rest.into_iter().rev().fold(base, |mut p, c| {
        match c {
            Component::ParentDir => {
                p.pop();
            }
            Component::CurDir => {}
            other => p.push(other),
        }
        p
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::input::tests::scratch;

    #[test]
    fn dots_links_and_missing_folders_resolve_to_one_path() {
        let dir = scratch("resolve");
        std::fs::create_dir(dir.join("sub")).unwrap();
        std::fs::write(dir.join("map.png"), b"x").unwrap();
        std::os::unix::fs::symlink("map.png", dir.join("link.png")).unwrap();
        std::os::unix::fs::symlink(".", dir.join("here")).unwrap();
        let mut cache = HashMap::new();
        let map = resolved(&dir.join("map.png"), &mut cache);
        for same in ["sub/../map.png", "link.png", "here/map.png", "./here/link.png"] {
            assert_eq!(resolved(&dir.join(same), &mut cache), map, "{same}");
        }
        // Not there yet: resolved from the nearest folder that is.
        assert_eq!(
            resolved(&dir.join("new/deeper/../x.png"), &mut cache),
            resolved(&dir.join("new/x.png"), &mut cache)
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn an_output_onto_an_input_or_another_output_is_refused_naming_both() {
        let dir = scratch("refuse");
        std::fs::write(dir.join("colour.png"), b"x").unwrap();
        let colour = dir.join("colour.png");
        let onto_input = [Output::new("-o", dir.join("./colour.png"))];
        let e = check(&onto_input, std::slice::from_ref(&colour))
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with(&format!(
                "-o {}/./colour.png: is the input {}",
                dir.display(),
                colour.display()
            )),
            "{e}"
        );
        let twice = [
            Output::new("-o", dir.join("p.png")),
            Output::new("--displacement", dir.join("sub/../p.png")),
        ];
        std::fs::create_dir(dir.join("sub")).unwrap();
        let e = check(&twice, &[]).unwrap_err().to_string();
        assert!(
            e.contains("--displacement") && e.contains("is the same file as -o") && e.contains("p.png"),
            "{e}"
        );
        let apart = [
            Output::new("-o", dir.join("p.png")),
            Output::new("--normal", dir.join("n.png")),
        ];
        assert!(check(&apart, &[colour]).is_ok());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
