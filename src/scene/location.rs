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
            Some(key) if vec3::is_count(e.message()) => explain(&format!("`{key}`: {}", e.message()), table, None),
            _ => explain(e.message(), table, place.path.as_deref()),
        },
    }
}

/// Turns serde's "unknown field `sise`, expected one of `a`, `b`" into "unknown key `sise` in
/// [[layer]]; did you mean `size`?", and its "invalid type: string "abc", expected f32" at `key`
/// into "camera.fov: expected a number, got "abc"".
pub(super) fn explain(message: &str, table: Option<&str>, key: Option<&str>) -> String {
    let message = message.trim();
    let place = table
        .map(|t| format!(" in {t}"))
        .unwrap_or_else(|| " at top level".into());
    if let Some(wrong) = mistyped(message) {
        return match key {
            Some(k) => format!("{k}: {wrong}"),
            None => format!("{wrong}{place}"),
        };
    }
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

/// serde's "invalid type: FOUND, expected TYPE" (or an integer out of its type's range, "invalid
/// value: ...") as "expected WORDS, got VALUE", in the scene's words rather than Rust's types.
fn mistyped(message: &str) -> Option<String> {
    let (range, rest) = match message.strip_prefix("invalid type: ") {
        Some(rest) => (false, rest),
        None => (true, message.strip_prefix("invalid value: ")?),
    };
    let (found, expected) = rest.rsplit_once(", expected ")?;
    // An integer of the wrong size, however serde words it, is out of its type's range.
    let integer = found.starts_with("integer ");
    let expected = match (whole(expected), range) {
        (Some((lo, hi)), _) if range || integer => format!("a whole number from {lo} to {hi}"),
        (Some(_), _) => "a whole number".into(),
        (None, true) => return None,
        (None, false) => match expected {
            "f32" | "f64" => "a number".into(),
            "a boolean" => "true or false".into(),
            "a string" | "a borrowed string" | "a character" => "a string".into(),
            "a sequence" => "an array".into(),
            "a map" => "a table".into(),
            e if e.starts_with("struct ") => "a table".into(),
            e => match e.strip_prefix("an array of length ") {
                Some(n) => format!("an array of {n} values"),
                None => e.into(),
            },
        },
    };
    let found = match found {
        "sequence" => "an array",
        "map" => "a table",
        f => f.strip_prefix("string ").unwrap_or_else(|| {
            // `integer `3``, `floating point `1.5``, `boolean `true``: the value alone.
            f.split('`').nth(1).unwrap_or(f)
        }),
    };
    Some(format!("expected {expected}, got {found}"))
}

/// The range of an integer type serde names (`u32`), as a scene's whole numbers are bounded.
fn whole(name: &str) -> Option<(i128, i128)> {
    let bounds = |lo: i128, hi: i128| Some((lo, hi));
    match name {
        "u8" => bounds(0, u8::MAX.into()),
        "u16" => bounds(0, u16::MAX.into()),
        "u32" => bounds(0, u32::MAX.into()),
        "u64" | "usize" => bounds(0, u64::MAX.into()),
        "i8" => bounds(i8::MIN.into(), i8::MAX.into()),
        "i16" => bounds(i16::MIN.into(), i16::MAX.into()),
        "i32" => bounds(i32::MIN.into(), i32::MAX.into()),
        "i64" | "isize" => bounds(i64::MIN.into(), i64::MAX.into()),
        _ => None,
    }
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
            None,
        );
        assert_eq!(m, "unknown key `sise` in [[layer]]; did you mean `size`?");
    }

    #[test]
    fn explains_types_in_words() {
        let at = |m: &str| explain(m, Some("[camera]"), Some("camera.fov"));
        assert_eq!(
            at("invalid type: string \"abc\", expected f32"),
            "camera.fov: expected a number, got \"abc\""
        );
        assert_eq!(
            at("invalid type: boolean `true`, expected u32"),
            "camera.fov: expected a whole number, got true"
        );
        assert_eq!(
            at("invalid type: integer `3`, expected a boolean"),
            "camera.fov: expected true or false, got 3"
        );
        assert_eq!(
            at("invalid type: floating point `1.5`, expected a string"),
            "camera.fov: expected a string, got 1.5"
        );
        assert_eq!(
            at("invalid type: map, expected a sequence"),
            "camera.fov: expected an array, got a table"
        );
        assert_eq!(
            at("invalid type: sequence, expected struct CameraSpec"),
            "camera.fov: expected a table, got an array"
        );
        assert_eq!(
            at("invalid value: integer `-1`, expected u8"),
            "camera.fov: expected a whole number from 0 to 255, got -1"
        );
        assert_eq!(
            at("invalid type: integer `300` as i128, expected u8"),
            "camera.fov: expected a whole number from 0 to 255, got 300"
        );
        assert_eq!(
            explain("invalid type: string \"x\", expected f32", Some("[camera]"), None),
            "expected a number, got \"x\" in [camera]"
        );
    }
}
