//! Where a scene error is: `file:line:column` of a key, or the option that set it, and serde's
//! messages turned into the scene's words.

use std::path::Path;

use super::schema::vec3;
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
        let span = toml::de::DeTable::parse(&self.source).ok().and_then(|doc| {
            let mut value: Option<&toml::de::DeValue> = None;
            let mut table = Some(doc.get_ref());
            let mut span = None;
            for seg in at {
                let next = match (seg, table, value) {
                    (Seg::Key(k), Some(t), _) => t.get_key_value(*k).map(|(key, v)| (key.span(), v)),
                    (Seg::Index(i), _, Some(toml::de::DeValue::Array(a))) => a.get(*i).map(|v| (v.span(), v)),
                    _ => None,
                };
                let (s, v) = next?;
                span = Some(s);
                value = Some(v.get_ref());
                table = match v.get_ref() {
                    toml::de::DeValue::Table(t) => Some(t),
                    _ => None,
                };
            }
            span
        });
        match span {
            Some(s) => location(self.path.as_deref(), &self.source, s.start),
            None => match &self.path {
                Some(p) => p.display().to_string(),
                // A bare mesh's scene: its mesh file is what the user named.
                None => self.file.meshes.iter().find_map(|m| m.path()).unwrap_or("scene").into(),
            },
        }
    }
}

/// A parse error of scene text at its `file:line:column`, in the scene's words.
pub(super) fn parse_error(e: &toml::de::Error, source: &str, path: Option<&Path>) -> Error {
    let at = e.span().map(|s| s.start).unwrap_or(0);
    let table = table_header_at(source, at);
    Error::Scene {
        location: location(path, source, at),
        message: match key_before(source, at) {
            Some(key) if vec3::is_count(e.message()) => explain(&format!("`{key}`: {}", e.message()), table.as_deref()),
            _ => explain(e.message(), table.as_deref()),
        },
    }
}

/// The key whose value holds `offset`: the nearest `KEY =` before it with only array or table
/// openings between (a curve point's key is the `curve` that opens its array, lines above).
fn key_before(source: &str, offset: usize) -> Option<&str> {
    let before = &source[..offset.min(source.len())];
    let mut depth = 0i32;
    for (i, c) in before.char_indices().rev() {
        match c {
            ']' | '}' => depth += 1,
            '[' | '{' => depth -= 1,
            '=' if depth <= 0 => {
                let key = before[..i].trim_end();
                // Past the last character that is not of a key, however many bytes it takes.
                let start = key
                    .char_indices()
                    .rfind(|&(_, c)| !(c.is_alphanumeric() || "_-.\"".contains(c)))
                    .map_or(0, |(n, c)| n + c.len_utf8());
                return Some(&key[start..]).filter(|k| !k.is_empty());
            }
            _ => {}
        }
    }
    None
}

/// The `[table]` or `[[array]]` header that governs `offset`, if any: the header on its line
/// (a missing key is reported at its table's header) or the last one above. Lines that open
/// with `[` inside a multi-line array (`[0.0, 1.0, 0.0],`) are not headers.
fn table_header_at(source: &str, offset: usize) -> Option<String> {
    let offset = offset.min(source.len());
    let end = source[offset..].find('\n').map_or(source.len(), |n| offset + n);
    source[..end]
        .lines()
        .rev()
        .map(str::trim)
        .find(|l| {
            l.trim_start_matches('[')
                .trim_start()
                .starts_with(|c: char| c.is_alphabetic() || c == '_' || c == '"')
                && l.starts_with('[')
        })
        .map(|l| l.split(']').next().unwrap_or(l).to_string() + if l.starts_with("[[") { "]]" } else { "]" })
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

    #[test]
    fn finds_the_governing_header() {
        let src = "seed = 1\n[[mesh]]\nbuiltin = \"head\"\n[[layer]]\ncurve = [\n  [0, 0, 0],\n]\n";
        assert_eq!(table_header_at(src, src.len()), Some("[[layer]]".into()));
        assert_eq!(table_header_at(src, 3), None);
        // A missing key is reported at its table's header: that table, not the one above.
        let layer = src.find("[[layer]]").unwrap();
        assert_eq!(table_header_at(src, layer), Some("[[layer]]".into()));
        assert_eq!(table_header_at(src, layer - 1), Some("[[mesh]]".into()));
    }
}
