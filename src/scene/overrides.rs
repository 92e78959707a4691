//! The command line over a scene: `--set KEY=VALUE` overrides and the flags that set scene keys,
//! each key remembering the option that set it, for errors.

use super::location::explain;
use super::{Scene, SceneFile};
use crate::error::{Error, Result};
use crate::vocab::UpAxis;

/// What the command line changes in a scene: the `--set KEY=VALUE` overrides in order, then the
/// flags, which win over both the file and the `--set`s.
#[derive(Debug, Clone, Default)]
pub struct Overrides {
    /// `--set KEY=VALUE`s, in order.
    pub sets: Vec<String>,
    /// `--width`, `--height`, `--seed`.
    pub width: Option<u32>,
    /// `--height`.
    pub height: Option<u32>,
    /// `--seed`.
    pub seed: Option<u64>,
    /// `--up`: the camera's `up`.
    pub up: Option<UpAxis>,
    /// Flags that set a scene key, each as the `KEY=VALUE` it sets and the flag as typed
    /// (`("turntable.frames=12", "--frames 12")`), applied after the `--set`s; errors at the key
    /// name the flag.
    pub flags: Vec<(String, String)>,
}

impl Overrides {
    /// Only `--set`s.
    pub fn sets(sets: &[String]) -> Overrides {
        Overrides {
            sets: sets.to_vec(),
            ..Overrides::default()
        }
    }
}

impl Scene {
    /// The command line over the file: `--set`s in order, then the flags; each key it sets
    /// remembers the option, for errors.
    pub(super) fn apply(&mut self, overrides: &Overrides) -> Result<()> {
        self.apply_sets(&overrides.sets)?;
        let mut flag = |key: &str, name: &str| self.origins.push((key.into(), name.into()));
        if let Some(w) = overrides.width {
            self.file.width = w;
            flag("width", "--width");
        }
        if let Some(h) = overrides.height {
            self.file.height = h;
            flag("height", "--height");
        }
        if let Some(s) = overrides.seed {
            self.file.seed = s;
            flag("seed", "--seed");
        }
        if let Some(up) = overrides.up {
            self.file.camera.up = up;
            flag("camera.up", "--up");
        }
        for (set, name) in &overrides.flags {
            self.apply_sets(std::slice::from_ref(set))?;
            if let Some(last) = self.origins.last_mut() {
                last.1 = name.clone();
            }
        }
        Ok(())
    }

    /// `--set` overrides: `seed=3`, `camera.fov=30`, `layer.skin.size=0.02` (a layer by name),
    /// `lighting.preset=short`. A value is TOML (`24`, `[0, 1, 0]`, `"a b"`) with nothing after
    /// it, or a bare word taken as a string (`short`, `#c08040`, `brush.png`).
    fn apply_sets(&mut self, sets: &[String]) -> Result<()> {
        let usage = |s: &str, why: &str| Error::Usage(format!("--set {}: {why}", escaped(s)));
        for set in sets {
            let Some((key, raw)) = set.split_once('=') else {
                return Err(usage(set, "expected KEY=VALUE"));
            };
            let value = set_value(raw).map_err(|why| usage(set, &why))?;
            let path: Vec<&str> = key.trim().split('.').collect();
            if path.iter().any(|p| p.is_empty()) {
                return Err(usage(set, "expected KEY, SECTION.KEY or layer.NAME.KEY"));
            }
            let mut table = toml::Table::try_from(&self.file).map_err(|e| usage(set, &e.to_string()))?;
            // The key path as errors name it, and the table an unknown key is reported in.
            let (at, place) = match path.as_slice() {
                ["layer", name, field] => {
                    let layers = table.get_mut("layer").and_then(|v| v.as_array_mut());
                    let found = layers.and_then(|ls| {
                        ls.iter_mut()
                            .enumerate()
                            .find(|(_, l)| l.get("name").and_then(|n| n.as_str()) == Some(name))
                    });
                    let Some((i, layer)) = found else {
                        let names: Vec<&str> = self.file.layers.iter().map(|l| l.name.as_str()).collect();
                        return Err(usage(
                            set,
                            &format!("no layer named `{name}` (layers: {})", names.join(", ")),
                        ));
                    };
                    let Some(layer) = layer.as_table_mut() else {
                        return Err(usage(set, &format!("layer `{name}` is not a table")));
                    };
                    layer.insert(field.to_string(), value);
                    (format!("layer.{i}.{field}"), Some("[[layer]]".to_string()))
                }
                [field] => {
                    table.insert(field.to_string(), value);
                    (field.to_string(), None)
                }
                [section, field] => {
                    let t = table
                        .entry(section.to_string())
                        .or_insert_with(|| toml::Value::Table(toml::Table::new()));
                    let Some(t) = t.as_table_mut() else {
                        let hint = if *section == "layer" {
                            "; a layer's key is layer.NAME.KEY"
                        } else {
                            ""
                        };
                        return Err(usage(set, &format!("`{section}` is not a table{hint}")));
                    };
                    t.insert(field.to_string(), value);
                    // An unknown section is itself the unknown key, at top level.
                    let place = SceneFile::SECTIONS.contains(section).then(|| format!("[{section}]"));
                    (format!("{section}.{field}"), place)
                }
                _ => return Err(usage(set, "expected KEY, SECTION.KEY or layer.NAME.KEY")),
            };
            self.file = table
                .try_into()
                .map_err(|e: toml::de::Error| usage(set, &explain(e.message(), place.as_deref(), Some(key.trim()))))?;
            self.origins.push((at, format!("--set {}", escaped(set))));
        }
        Ok(())
    }
}

/// A `--set` value: one whole TOML value with nothing after it (`24`, `[0, 1, 0]`, `"a b"`,
/// `nan`), or a bare word, which is a string (`short`, `#c08040`, `../brush.png`). A word that
/// starts like a number or an array but is not one (`24x`) is an error, as is trailing text
/// (`24 # x`, a newline and a second key).
fn set_value(raw: &str) -> std::result::Result<toml::Value, String> {
    let error = match raw.parse::<toml::Value>() {
        Ok(v) => return Ok(v),
        Err(e) => e,
    };
    let numeric = raw
        .trim_start_matches(['+', '-', '.'])
        .starts_with(|c: char| c.is_ascii_digit());
    let structured = raw.starts_with(['[', '{', '"', '\'']);
    let word = !raw.chars().any(|c| c.is_whitespace() || c.is_control());
    if !raw.is_empty() && !numeric && !structured && word {
        return Ok(toml::Value::String(raw.to_string()));
    }
    if raw.is_empty() {
        return Err("no value after `=`".into());
    }
    let start = error.span().map_or(0, |s| s.start).min(raw.len());
    let rest = raw.get(start..).unwrap_or("").trim();
    if error.message().contains("expected nothing") && start > 0 && !rest.is_empty() {
        return Err(format!("unexpected `{}` after the value", escaped(rest)));
    }
    Err(format!(
        "`{}` is not a value ({}): write a number, true or false, an array [..], or a word; quote text with spaces as \"a b\"",
        escaped(raw),
        error.message().trim()
    ))
}

/// `s` with control characters escaped, so an error stays on one line.
fn escaped(s: &str) -> String {
    s.chars()
        .map(|c| {
            if c.is_control() {
                c.escape_default().to_string()
            } else {
                c.to_string()
            }
        })
        .collect()
}
