//! The library's error type: every failure names the file or value it is about.

use std::path::PathBuf;

/// Errors of the tracker library. The CLI adds context with `anyhow` and
/// exits with code 2 on any of them.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A file could not be read or written.
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// A configuration or data file has a wrong, missing or impossible value.
    #[error("{}: {msg}", path.display())]
    BadFile { path: PathBuf, msg: String },
    /// A value given on the command line (or in a name) does not parse.
    #[error("{0}")]
    BadValue(String),
    /// OpenCV reported an error.
    #[error("{context}: {source}")]
    OpenCv {
        context: String,
        #[source]
        source: opencv::Error,
    },
    /// The model has no prediction for a design.
    #[error(transparent)]
    Model(#[from] ModelError),
    /// A table could not be built or written.
    #[error("{}: {source}", path.display())]
    Table {
        path: PathBuf,
        #[source]
        source: polars::error::PolarsError,
    },
}

/// Why a design has no prediction from the model.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ModelError {
    #[error("{0}: non-physical design: {1}")]
    NonPhysical(String, String),
    #[error("{0}: the solver did not converge at {1} V")]
    NoConvergence(String, f64),
}

/// The library's result type.
pub type Result<T, E = Error> = std::result::Result<T, E>;

impl Error {
    pub(crate) fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Error::Io {
            path: path.into(),
            source,
        }
    }

    pub(crate) fn bad_file(path: impl Into<PathBuf>, msg: impl Into<String>) -> Self {
        Error::BadFile {
            path: path.into(),
            msg: msg.into(),
        }
    }

    pub(crate) fn cv(context: impl Into<String>) -> impl FnOnce(opencv::Error) -> Self {
        let context = context.into();
        move |source| Error::OpenCv { context, source }
    }
}
