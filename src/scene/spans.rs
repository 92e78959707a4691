//! Where each key and value of a scene file is, as the TOML parser saw them, indexed once when
//! the scene is read: errors are placed by walking this index, never by re-reading the text.

use std::ops::Range;

use toml::de::{DeTable, DeValue};

use super::Seg;

/// A step of a key path as the file holds it.
#[derive(Debug, Clone, PartialEq)]
enum Step {
    Key(String),
    Index(usize),
}

/// A key's value, or an element of an array, with the spans the parser gave it.
#[derive(Debug, Clone)]
struct Node {
    path: Vec<Step>,
    /// The key (an array element's own span, as it has no key).
    key: Range<usize>,
    value: Range<usize>,
    /// A table opened by a `[table]` or `[[array]]` header: its span is the header.
    header: bool,
}

/// Every key and array element of a scene file, in the order the parser stored them.
#[derive(Debug, Clone, Default)]
pub(super) struct Spans {
    nodes: Vec<Node>,
}

/// What a byte offset of the file is inside: the governing header and the innermost value.
pub(super) struct Place {
    /// `[camera]` or `[[layer]]`; `None` at top level.
    pub table: Option<String>,
    /// The innermost key or element holding the offset: `camera.fov`, `guide[0].curve[1]`.
    pub path: Option<String>,
    /// The last key of that path (`curve` for a curve point).
    pub key: Option<String>,
}

impl Spans {
    /// The index of `doc`, parsed from `source`.
    pub(super) fn of(doc: &DeTable<'_>, source: &str) -> Spans {
        let mut spans = Spans::default();
        spans.table(doc, source, &[]);
        spans
    }

    fn table(&mut self, table: &DeTable<'_>, source: &str, path: &[Step]) {
        for (key, value) in table.iter() {
            let mut at = path.to_vec();
            at.push(Step::Key(key.get_ref().to_string()));
            self.value(value.get_ref(), key.span(), value.span(), source, at);
        }
    }

    fn value(&mut self, value: &DeValue<'_>, key: Range<usize>, span: Range<usize>, source: &str, path: Vec<Step>) {
        let header = matches!(value, DeValue::Table(_)) && source.get(span.clone()).is_some_and(|s| s.starts_with('['));
        self.nodes.push(Node {
            path: path.clone(),
            key,
            value: span,
            header,
        });
        match value {
            DeValue::Table(t) => self.table(t, source, &path),
            DeValue::Array(a) => {
                for (i, element) in a.iter().enumerate() {
                    let mut at = path.clone();
                    at.push(Step::Index(i));
                    self.value(element.get_ref(), element.span(), element.span(), source, at);
                }
            }
            _ => {}
        }
    }

    /// The span of the key at `at` (of the element, for an index), if the file has it.
    pub(super) fn key(&self, at: &[Seg]) -> Option<Range<usize>> {
        let same = |path: &[Step]| {
            path.len() == at.len()
                && path.iter().zip(at).all(|(step, seg)| match (step, seg) {
                    (Step::Key(k), Seg::Key(s)) => k == s,
                    (Step::Index(i), Seg::Index(j)) => i == j,
                    _ => false,
                })
        };
        self.nodes.iter().find(|n| same(&n.path)).map(|n| n.key.clone())
    }

    /// What `offset` is inside. Its table is the last header at or before it, as a table's
    /// keys follow its header up to the next one.
    pub(super) fn place(&self, offset: usize) -> Place {
        let table = self
            .nodes
            .iter()
            .filter(|n| n.header && n.value.start <= offset)
            .max_by_key(|n| n.value.start)
            .map(|n| header_name(&n.path));
        let holds = |r: &Range<usize>| r.start <= offset && offset < r.end.max(r.start + 1);
        let inner = self
            .nodes
            .iter()
            .filter(|n| holds(&n.key) || holds(&n.value))
            .max_by_key(|n| n.path.len());
        Place {
            table,
            path: inner.map(|n| dotted(&n.path)),
            key: inner.and_then(|n| {
                n.path.iter().rev().find_map(|s| match s {
                    Step::Key(k) => Some(k.clone()),
                    Step::Index(_) => None,
                })
            }),
        }
    }
}

/// `[camera]`, `[lighting.light]`, or `[[layer]]` for an element of an array of tables.
fn header_name(path: &[Step]) -> String {
    let keys: Vec<&str> = path
        .iter()
        .filter_map(|s| match s {
            Step::Key(k) => Some(k.as_str()),
            Step::Index(_) => None,
        })
        .collect();
    match path.last() {
        Some(Step::Index(_)) => format!("[[{}]]", keys.join(".")),
        _ => format!("[{}]", keys.join(".")),
    }
}

/// `guide[0].curve[1]`: a key path as a user reads it.
fn dotted(path: &[Step]) -> String {
    let mut out = String::new();
    for step in path {
        match step {
            Step::Key(k) if out.is_empty() => out.push_str(k),
            Step::Key(k) => {
                out.push('.');
                out.push_str(k);
            }
            Step::Index(i) => out.push_str(&format!("[{i}]")),
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spans(src: &str) -> Spans {
        let (doc, errors) = DeTable::parse_recoverable(src);
        assert!(errors.is_empty(), "{errors:?}");
        Spans::of(doc.get_ref(), src)
    }

    #[test]
    fn places_an_offset_in_its_table_and_key() {
        let src = "seed = 1\n[[mesh]]\nbuiltin = \"head\"\n[[guide]]\ncurve = [\n  [0, 0],\n  [1, 2, 3],\n]\n";
        let s = spans(src);
        let point = s.place(src.find("[1, 2").unwrap());
        assert_eq!(point.table.as_deref(), Some("[[guide]]"));
        assert_eq!(point.key.as_deref(), Some("curve"));
        assert_eq!(point.path.as_deref(), Some("guide[0].curve[1]"));
        let seed = s.place(src.find('1').unwrap());
        assert_eq!((seed.table, seed.key.as_deref()), (None, Some("seed")));
        // A missing key is reported at its table's header: that table, not the one above.
        let guide = src.find("[[guide]]").unwrap();
        assert_eq!(s.place(guide).table.as_deref(), Some("[[guide]]"));
        assert_eq!(s.place(guide - 1).table.as_deref(), Some("[[mesh]]"));
    }

    #[test]
    fn inline_and_dotted_tables_belong_to_their_header() {
        let src = "a.b = 2\n[[layer]]\nshape = { kind = \"y\" }\n[lighting.light]\nx = 1\n";
        let s = spans(src);
        let kind = s.place(src.find("\"y\"").unwrap());
        assert_eq!(kind.table.as_deref(), Some("[[layer]]"));
        assert_eq!(kind.path.as_deref(), Some("layer[0].shape.kind"));
        assert_eq!(s.place(src.find('2').unwrap()).table, None);
        assert_eq!(s.place(src.len() - 2).table.as_deref(), Some("[lighting.light]"));
    }

    #[test]
    fn finds_keys_by_path() {
        let src = "[[layer]]\nname = \"a\"\n[[layer]]\nname = \"b\"\n";
        let s = spans(src);
        let name = s.key(&[Seg::Key("layer"), Seg::Index(1), Seg::Key("name")]).unwrap();
        assert_eq!(&src[name.clone()], "name");
        assert_eq!(name.start, src.rfind("name").unwrap());
        assert!(s.key(&[Seg::Key("camera")]).is_none());
    }
}
