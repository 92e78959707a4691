//! The stages import only the stages before them, as the crate's documentation declares: every
//! `crate::` path outside a `#[cfg(test)]` module is checked against the order in `src/lib.rs`.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// The stage order `src/lib.rs` declares between `stages:` and `<!-- end of stages -->`: one
/// numbered line a rank, the modules of a line separated by commas; a module may use those of
/// earlier lines.
fn declared_ranks(lib: &str) -> HashMap<String, usize> {
    let start = lib
        .find("//! stages:")
        .expect("src/lib.rs declares its stages after `//! stages:`");
    let end = lib[start..]
        .find("<!-- end of stages -->")
        .expect("and ends them with `<!-- end of stages -->`")
        + start;
    let mut ranks = HashMap::new();
    let lines = lib[start..end]
        .lines()
        .skip(1)
        .map(|l| l.trim_start_matches("//!").trim());
    for (rank, line) in lines.filter(|l| !l.is_empty()).enumerate() {
        let modules = line.split_once(". ").map_or(line, |(_, m)| m);
        for name in modules.split(',') {
            let name = name.trim().trim_matches('`');
            assert!(
                ranks.insert(name.to_string(), rank).is_none(),
                "{name} is declared twice"
            );
        }
    }
    ranks
}

/// Every `.rs` file below `dir`.
fn sources(dir: &Path, files: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            sources(&path, files);
        } else if path.extension().is_some_and(|e| e == "rs") {
            files.push(path);
        }
    }
}

/// The text of `source` without its `#[cfg(test)]` modules and comments, line by line.
fn code_lines(source: &str) -> Vec<(usize, String)> {
    let mut lines = Vec::new();
    let mut skip_depth: Option<i32> = None;
    let mut depth = 0;
    let mut pending_test = false;
    for (i, line) in source.lines().enumerate() {
        let code = line.split("//").next().unwrap_or("");
        let opens = code.matches('{').count() as i32;
        let closes = code.matches('}').count() as i32;
        if code.trim_start().starts_with("#[cfg(test)]") {
            pending_test = true;
            continue;
        }
        if pending_test && opens == 0 && code.trim_end().ends_with(';') {
            // A `#[cfg(test)]` item of one line (`use`, `mod x;`).
            pending_test = false;
            continue;
        }
        if pending_test && opens > 0 {
            skip_depth = Some(depth);
            pending_test = false;
        }
        depth += opens - closes;
        if let Some(d) = skip_depth {
            if depth <= d {
                skip_depth = None;
            }
            continue;
        }
        lines.push((i + 1, code.to_string()));
    }
    lines
}

/// The stages a line names through `crate::` (`crate::paint::x`, `use crate::{field, paint::y}`).
fn named_stages(code: &str) -> Vec<String> {
    let mut names = Vec::new();
    let mut rest = code;
    while let Some(at) = rest.find("crate::") {
        rest = &rest[at + "crate::".len()..];
        if let Some(group) = rest.strip_prefix('{') {
            let inner = &group[..group.find('}').unwrap_or(group.len())];
            for item in inner.split(',') {
                let name: String = item
                    .trim()
                    .chars()
                    .take_while(|c| c.is_alphanumeric() || *c == '_')
                    .collect();
                names.push(name);
            }
        } else {
            names.push(rest.chars().take_while(|c| c.is_alphanumeric() || *c == '_').collect());
        }
    }
    names
}

/// A module's stage: the first folder or file under `src/`.
fn stage_of(src: &Path, file: &Path) -> String {
    let first = file.strip_prefix(src).unwrap().components().next().unwrap();
    first.as_os_str().to_string_lossy().trim_end_matches(".rs").to_string()
}

/// The wrong arrows in `src`: each file and line that uses a stage declared after its own.
fn wrong_arrows(src: &Path) -> Vec<String> {
    let ranks = declared_ranks(&std::fs::read_to_string(src.join("lib.rs")).unwrap());
    let mut files = Vec::new();
    sources(src, &mut files);
    files.sort();
    let mut wrong = Vec::new();
    for file in files {
        let stage = stage_of(src, &file);
        // The binary (`main.rs`, `cli/`) uses the library as `impasto::`; `lib.rs` lists the stages.
        if ["main", "cli", "lib"].contains(&stage.as_str()) {
            continue;
        }
        let Some(&own) = ranks.get(&stage) else {
            wrong.push(format!(
                "{}: stage `{stage}` is not declared in src/lib.rs",
                file.display()
            ));
            continue;
        };
        for (line, code) in code_lines(&std::fs::read_to_string(&file).unwrap()) {
            for used in named_stages(&code) {
                if used == stage || used.is_empty() || used.chars().next().is_some_and(char::is_uppercase) {
                    continue;
                }
                match ranks.get(&used) {
                    Some(&rank) if rank < own => {}
                    Some(_) => wrong.push(format!(
                        "{}:{line}: `{stage}` uses `{used}`, which src/lib.rs declares at or after it",
                        file.display()
                    )),
                    None => wrong.push(format!("{}:{line}: `{used}` is not a declared stage", file.display())),
                }
            }
        }
    }
    wrong
}

#[test]
fn every_stage_uses_only_earlier_ones() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let wrong = wrong_arrows(&src);
    assert!(
        wrong.is_empty(),
        "imports against the declared stages:\n{}",
        wrong.join("\n")
    );
}

#[test]
fn a_wrong_arrow_is_caught_with_its_file_and_line() {
    let dir = std::env::temp_dir().join(format!("impasto-layering-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(dir.join("late")).unwrap();
    std::fs::write(
        dir.join("lib.rs"),
        "//! stages:\n//! 1. early\n//! 2. late\n//!\n//! <!-- end of stages -->\n",
    )
    .unwrap();
    std::fs::write(dir.join("late/mod.rs"), "use crate::early::X;\n").unwrap();
    std::fs::write(
        dir.join("early.rs"),
        "//! doc\nuse crate::late::Y;\n#[cfg(test)]\nmod tests {\n    use crate::late::Z;\n}\n",
    )
    .unwrap();
    let wrong = wrong_arrows(&dir);
    std::fs::remove_dir_all(&dir).unwrap();
    assert_eq!(wrong.len(), 1, "{wrong:?}");
    assert!(
        wrong[0].ends_with("early.rs:2: `early` uses `late`, which src/lib.rs declares at or after it"),
        "{wrong:?}"
    );
}
