//! The one error type: every failure names the file (and where known the line and key) and what was expected.

use std::fmt;
use std::path::{Path, PathBuf};

/// Everything that can go wrong before rendering starts. After loading, stages cannot fail.
#[derive(Debug)]
pub enum Error {
    /// A file could not be read or written.
    Io { path: PathBuf, source: std::io::Error },
    /// A scene value is wrong: `location` is `file:line:column`, or the `--set KEY=VALUE` or flag
    /// that gave the value; `message` says what was expected.
    Scene { location: String, message: String },
    /// A mesh file is malformed or unsupported.
    Mesh { path: PathBuf, message: String },
    /// A brush image could not be used.
    Brush { path: PathBuf, message: String },
    /// A command-line value is wrong.
    Usage(String),
    /// The work asked for exceeds a limit (particles, memory); the message names the source and both figures.
    Budget(String),
}

impl Error {
    pub fn io(path: &Path, source: std::io::Error) -> Self {
        Error::Io {
            path: path.to_path_buf(),
            source,
        }
    }

    pub fn mesh(path: &Path, message: impl Into<String>) -> Self {
        Error::Mesh {
            path: path.to_path_buf(),
            message: message.into(),
        }
    }
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Error::Io { path, source } => write!(f, "{}: {source}", path.display()),
            Error::Scene { location, message } => write!(f, "{location}: {message}"),
            Error::Mesh { path, message } => write!(f, "{}: {message}", path.display()),
            Error::Brush { path, message } => write!(f, "{}: {message}", path.display()),
            Error::Usage(message) | Error::Budget(message) => f.write_str(message),
        }
    }
}

impl std::error::Error for Error {}

pub type Result<T> = std::result::Result<T, Error>;
