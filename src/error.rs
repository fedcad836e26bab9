//! The library's error type: every failure a stage can report, typed.
//!
//! Errors caused by what the user gave us (a malformed CSV, a factors.json of another version, a
//! parameter out of range, an output path under a file, a run folder another process is
//! writing) are [`Error::is_bad_input`]; the binary maps those to exit code 2 and prints the
//! one-line `Display` form. A write the system refuses (a full disk, a read-only folder) is a
//! failure at run time, exit code 1.

use std::path::PathBuf;

/// Everything that can go wrong in hsg's library.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A file could not be read.
    #[error("{path}: cannot read: {source}")]
    Read {
        /// The file.
        path: PathBuf,
        /// The underlying I/O error.
        source: std::io::Error,
    },
    /// An output file or folder could not be written.
    #[error("{path}: cannot write: {source}")]
    Write {
        /// The file or folder.
        path: PathBuf,
        /// The underlying I/O error.
        source: std::io::Error,
    },
    /// A file's content is not what the stage expects. `location` names the line or field.
    #[error("{path}:{location}: {message}")]
    Malformed {
        /// The file.
        path: PathBuf,
        /// Where in the file: `line 4`, `line 4, column "x"`, or a JSON field such as `factors[1].features`.
        location: String,
        /// What was found and what was expected.
        message: String,
    },
    /// A whole input does not fit (empty file, too short for the window, ...).
    #[error("{path}: {message}")]
    Unusable {
        /// The file.
        path: PathBuf,
        /// What is wrong with it.
        message: String,
    },
    /// A parameter is out of its valid range.
    #[error("invalid parameter {name}: {message}")]
    Parameter {
        /// The parameter's name as the user sees it (flag or config key).
        name: String,
        /// Why it is invalid.
        message: String,
    },
    /// Nothing to work on (no demonstrations given, no features selected).
    #[error("{0}")]
    Usage(String),
    /// Something failed at run time that no input explains.
    #[error("{0}")]
    Failed(String),
    /// The variational mixture could not be fitted.
    #[error(transparent)]
    Mixture(#[from] crate::tsc::dpgmm::DpGmmError),
}

impl Error {
    /// True when the error was caused by the user's input or parameters (exit code 2), false for
    /// failures at run time (exit code 1).
    pub fn is_bad_input(&self) -> bool {
        match self {
            Error::Read { .. }
            | Error::Malformed { .. }
            | Error::Unusable { .. }
            | Error::Parameter { .. }
            | Error::Usage(_) => true,
            Error::Write { .. } | Error::Failed(_) => false,
            Error::Mixture(e) => e.is_bad_input(),
        }
    }

    pub(crate) fn malformed(path: impl Into<PathBuf>, location: impl Into<String>, message: impl Into<String>) -> Self {
        Error::Malformed { path: path.into(), location: location.into(), message: message.into() }
    }

    pub(crate) fn unusable(path: impl Into<PathBuf>, message: impl Into<String>) -> Self {
        Error::Unusable { path: path.into(), message: message.into() }
    }

    pub(crate) fn parameter(name: impl Into<String>, message: impl Into<String>) -> Self {
        Error::Parameter { name: name.into(), message: message.into() }
    }
}

/// hsg's result type.
pub type Result<T, E = Error> = std::result::Result<T, E>;
