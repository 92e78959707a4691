//! Where a scene error is: `file:line:column` of a key, or the option that set it, and serde's
//! messages turned into the scene's words.

use std::path::Path;

use super::schema::vec3;
use super::spans::Spans;
use super::{Scene, Seg, key_path};
use crate::error::{Error, location};

impl Scene {
    /// Where a key came from, e.g. `&[Key("layer"), Index(2), Key("parts")]`: the `--set` or flag
    /// that last set it (or a table above it), else `file:line:col` in the scene file, else the
    /// file alone.
    pub fn locate(&self, at: &[Seg]) -> String {
        let key = key_path(at);
        let overridden =
            self.origins.iter().rev().find(|(set, _)| {
                key == *set || key.strip_prefix(set.as_str()).is_some_and(|rest| rest.starts_with('.'))
            });
        if let Some((_, origin)) = overridden {
            return origin.clone();
        }
        match self.spans.key(at) {
            Some(s) => location(self.path.as_deref(), &self.source, s.start),
            None => match &self.path {
                Some(p) => p.display().to_string(),
                // A bare mesh's scene: its mesh file is what the user named.
                None => self.file.meshes.iter().find_map(|m| m.path()).unwrap_or("scene").into(),
            },
        }
    }
}

/// A parse error of scene text at its `file:line:column`, in the scene's words: the key and
/// table it is in are looked up in `spans`, the file as far as the parser read it.
pub(super) fn parse_error(e: &toml::de::Error, source: &str, path: Option<&Path>, spans: &Spans) -> Error {
    let at = e.span().map(|s| s.start).unwrap_or(0);
    let place = spans.place(at);
    let table = place.table.as_deref();
    Error::Scene {
        location: location(path, source, at),
        message: match place.key {
            Some(key) if vec3::is_count(e.message()) => explain(&format!("`{key}`: {}", e.message()), table),
            _ => explain(e.message(), table),
        },
    }
}

/// Turns serde's "unknown field `sise`, expected one of `a`, `b`" into "unknown key `sise` in [[layer]]; did you mean `size`?".
pub(super) fn explain(message: &str, table: Option<&str>) -> String {
    let message = message.trim();
    let place = table
        .map(|t| format!(" in {t}"))
        .unwrap_or_else(|| " at top level".into());
    if let Some(rest) = message.strip_prefix("unknown field `") {
        let (key, tail) = rest.split_once('`').unwrap_or((rest, ""));
        let expected: Vec<&str> = tail.split('`').skip(1).step_by(2).collect();
        let best = expected
            .iter()
            .min_by_key(|e| edit_distance(key, e))
            .filter(|e| edit_distance(key, e) <= 2.max(key.len() / 3));
        return match best {
            Some(b) => format!("unknown key `{key}`{place}; did you mean `{b}`?"),
            None => format!("unknown key `{key}`{place}; expected one of {}", expected.join(", ")),
        };
    }
    // The typed tables' own refusals name their table already (`a [[guide]] needs ...`).
    if message.starts_with("a [[") {
        return message.to_string();
    }
    if message.starts_with("missing field") {
        return format!("{}{place}", message.replacen("missing field", "missing key", 1));
    }
    format!("{message}{place}")
}

fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut prev = row[0];
        row[0] = i + 1;
        for (j, cb) in b.iter().enumerate() {
            let cur = row[j + 1];
            row[j + 1] = (prev + (ca != *cb) as usize).min(row[j] + 1).min(cur + 1);
            prev = cur;
        }
    }
    row[b.len()]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn edit_distance_counts_edits() {
        assert_eq!(edit_distance("sise", "size"), 1);
        assert_eq!(edit_distance("", "abc"), 3);
        assert_eq!(edit_distance("flaw", "lawn"), 2);
    }

    #[test]
    fn explains_unknown_fields() {
        let m = explain(
            "unknown field `sise`, expected one of `name`, `size`, `spacing`",
            Some("[[layer]]"),
        );
        assert_eq!(m, "unknown key `sise` in [[layer]]; did you mean `size`?");
    }
}
