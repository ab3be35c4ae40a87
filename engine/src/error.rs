//! Errors and warnings: every message names the file, the line where there is one, and the reason.

use std::fmt;

/// Why a load or an evaluation could not be done.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A row of a text file could not be interpreted.
    #[error("{path}:{line}: {reason}")]
    Parse { path: String, line: usize, reason: String },
    /// A file (or zip entry) as a whole is unusable: missing, empty, truncated, inconsistent.
    #[error("{path}: {reason}")]
    File { path: String, reason: String },
    /// The operating system refused a read or a write.
    #[error("{path}: {source}")]
    Io {
        path: String,
        #[source]
        source: std::io::Error,
    },
    /// The user cancelled long work.
    #[error("cancelled")]
    Cancelled,
    /// A calibrator could not run (its helper process, libtorch, or an output that breaks the contract).
    #[error("calibrator: {0}")]
    Torch(String),
}

impl Error {
    pub fn file(path: impl fmt::Display, reason: impl Into<String>) -> Self {
        Error::File { path: path.to_string(), reason: reason.into() }
    }
    pub fn parse(path: impl fmt::Display, line: usize, reason: impl Into<String>) -> Self {
        Error::Parse { path: path.to_string(), line, reason: reason.into() }
    }
    pub fn io(path: impl fmt::Display, source: std::io::Error) -> Self {
        Error::Io { path: path.to_string(), source }
    }
}

/// Result with the engine's [`Error`].
pub type Result<T> = std::result::Result<T, Error>;

/// Something the loader skipped or repaired, said to the user rather than hidden.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Warning {
    /// File (or `archive.zip!entry`) the warning is about.
    pub path: String,
    /// 1-based line number, where the warning is about one line.
    pub line: Option<usize>,
    /// What was seen and what was done about it.
    pub message: String,
}

impl Warning {
    pub(crate) fn new(path: impl fmt::Display, line: Option<usize>, message: impl Into<String>) -> Self {
        Warning { path: path.to_string(), line, message: message.into() }
    }
}

impl fmt::Display for Warning {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.line {
            Some(line) => write!(f, "{}:{}: {}", self.path, line, self.message),
            None => write!(f, "{}: {}", self.path, self.message),
        }
    }
}
