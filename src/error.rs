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
    /// A value (a setting, a name, a number) that does not parse or is out
    /// of range: what it is, and why it is refused.
    #[error("{what}: {why}")]
    Invalid { what: String, why: String },
    /// The model could not be fitted to a campaign.
    #[error("model fit: {0}")]
    Fit(String),
    /// A figure could not be drawn.
    #[error("drawing a figure: {0}")]
    Draw(String),
    /// A program the tracker ran failed.
    #[error("{command}: {status}")]
    Command { command: String, status: String },
    /// Something that cannot happen did: a decoder's picture or frame not
    /// as the tracker made it, a figure's font missing.
    #[error("internal error: {0}")]
    Internal(String),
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

    pub(crate) fn invalid(what: impl Into<String>, why: impl Into<String>) -> Self {
        Error::Invalid {
            what: what.into(),
            why: why.into(),
        }
    }

    pub(crate) fn cv(context: impl Into<String>) -> impl FnOnce(opencv::Error) -> Self {
        let context = context.into();
        move |source| Error::OpenCv { context, source }
    }
}
