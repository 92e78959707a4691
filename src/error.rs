//! The one error type: every failure names the file (and where known the line and key) and what was expected.

use std::fmt;
use std::path::{Path, PathBuf};

/// Everything that can go wrong before rendering starts. After loading, stages cannot fail.
///
/// `Display` gives the whole one-line message the command prints: the place first (a path, or a
/// `file:line:column` location), then what is wrong and what was expected.
#[derive(Debug)]
pub enum Error {
    /// A file could not be read or written.
    Io {
        /// The file.
        path: PathBuf,
        /// What the system said.
        source: std::io::Error,
    },
    /// A scene value is wrong.
    Scene {
        /// `file:line:column`, or the `--set KEY=VALUE` or flag that gave the value.
        location: String,
        /// What is wrong and what was expected.
        message: String,
    },
    /// A mesh file, or an image or buffer it refers to, is malformed or unsupported.
    Mesh {
        /// The mesh file.
        path: PathBuf,
        /// What is wrong, naming the line, accessor, node, material, buffer or image.
        message: String,
    },
    /// An input image of the pattern mode (a colour, flow or mask map, a brush) is unreadable or
    /// does not fit the pattern it is for.
    Image {
        /// The image file.
        path: PathBuf,
        /// What is wrong, with the sizes involved.
        message: String,
    },
    /// A frame of a rendered sequence read back (its image, an AOV or its sidecar) is missing or
    /// does not hold what a render writes.
    Sequence {
        /// The file.
        path: PathBuf,
        /// What is wrong and what was expected.
        message: String,
    },
    /// A command-line value is wrong.
    Usage(String),
    /// The work asked for exceeds a limit (particles, memory); the message names the source and both figures.
    Budget(String),
}

impl Error {
    /// An I/O failure on `path`.
    pub fn io(path: &Path, source: std::io::Error) -> Self {
        Error::Io {
            path: path.to_path_buf(),
            source,
        }
    }

    /// A problem with the mesh file `path`.
    pub fn mesh(path: &Path, message: impl Into<String>) -> Self {
        Error::Mesh {
            path: path.to_path_buf(),
            message: message.into(),
        }
    }

    /// A problem with the input image `path`.
    pub fn image(path: &Path, message: impl Into<String>) -> Self {
        Error::Image {
            path: path.to_path_buf(),
            message: message.into(),
        }
    }

    /// A problem with `path`, a frame of a rendered sequence or a file beside it.
    pub fn sequence(path: &Path, message: impl Into<String>) -> Self {
        Error::Sequence {
            path: path.to_path_buf(),
            message: message.into(),
        }
    }
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let line = match self {
            Error::Io { path, source } => format!("{}: {source}", path.display()),
            Error::Scene { location, message } => format!("{location}: {message}"),
            Error::Mesh { path, message } | Error::Image { path, message } | Error::Sequence { path, message } => {
                format!("{}: {message}", path.display())
            }
            Error::Usage(message) | Error::Budget(message) => message.clone(),
        };
        f.write_str(&one_line(&line))
    }
}

/// `text` with its control characters escaped as Rust writes them (`\n`, `\t`, `\u{1b}`): a
/// file or part name may hold any of them, and an error must stay one line that cannot move the
/// terminal's cursor.
pub fn one_line(text: &str) -> std::borrow::Cow<'_, str> {
    if !text.chars().any(char::is_control) {
        return text.into();
    }
    text.chars()
        .map(|c| {
            if c.is_control() {
                c.escape_debug().to_string()
            } else {
                c.to_string()
            }
        })
        .collect::<String>()
        .into()
}

impl std::error::Error for Error {}

/// `file:line:column` of byte `offset` in `source` (`scene` when there is no file).
pub fn location(path: Option<&Path>, source: &str, offset: usize) -> String {
    let before = &source[..offset.min(source.len())];
    let line = before.matches('\n').count() + 1;
    let col = before.rsplit('\n').next().map(|l| l.chars().count()).unwrap_or(0) + 1;
    let file = path.map(|p| p.display().to_string()).unwrap_or_else(|| "scene".into());
    format!("{file}:{line}:{col}")
}

/// The result of everything that can fail in impasto.
pub type Result<T> = std::result::Result<T, Error>;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn control_characters_in_names_stay_on_one_line() {
        let e = Error::io(
            Path::new("in/a\nb\tc\u{1b}[2J.toml"),
            std::io::Error::new(std::io::ErrorKind::InvalidInput, "is a FIFO, not a file"),
        );
        assert_eq!(e.to_string(), "in/a\\nb\\tc\\u{1b}[2J.toml: is a FIFO, not a file");
        assert_eq!(one_line("plain é"), "plain é");
    }
}
