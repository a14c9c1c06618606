//! The library's error type: every failure names the file or value it is
//! about, and a file's fault says which kind of input it is (a rig file, a
//! camera file, a logger's file, a video, a campaign, a model file), so a
//! caller can tell the kinds apart without reading the message.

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
    /// A rig file is missing, unreadable or holds a wrong value.
    #[error("{}: {msg}", path.display())]
    Rig { path: PathBuf, msg: String },
    /// A camera file is missing, unreadable, wrong, or not the camera of
    /// the video it is used with.
    #[error("{}: {msg}", path.display())]
    Camera { path: PathBuf, msg: String },
    /// A logger's file (voltages, load cell, capacitances) is unreadable,
    /// wrong, or not the run's it is joined with.
    #[error("{}: {msg}", path.display())]
    Log { path: PathBuf, msg: String },
    /// A video, a folder of frames or a camera device cannot be read, or
    /// shows no plate markers.
    #[error("{}: {msg}", path.display())]
    Video { path: PathBuf, msg: String },
    /// A campaign (its folder, campaign file or protocol file), a results
    /// folder, or a campaign table is not one, or holds a wrong value.
    #[error("{}: {msg}", path.display())]
    Campaign { path: PathBuf, msg: String },
    /// A model parameter file or a self-sensing map holds a wrong value.
    #[error("{}: {msg}", path.display())]
    ModelFile { path: PathBuf, msg: String },
    /// Any other file: an output that cannot be written as asked, a file
    /// this tool wrote that is read back and is not what it wrote.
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

    pub(crate) fn rig(path: impl Into<PathBuf>, msg: impl Into<String>) -> Self {
        Error::Rig {
            path: path.into(),
            msg: msg.into(),
        }
    }

    pub(crate) fn camera(path: impl Into<PathBuf>, msg: impl Into<String>) -> Self {
        Error::Camera {
            path: path.into(),
            msg: msg.into(),
        }
    }

    pub(crate) fn log(path: impl Into<PathBuf>, msg: impl Into<String>) -> Self {
        Error::Log {
            path: path.into(),
            msg: msg.into(),
        }
    }

    pub(crate) fn video(path: impl Into<PathBuf>, msg: impl Into<String>) -> Self {
        Error::Video {
            path: path.into(),
            msg: msg.into(),
        }
    }

    pub(crate) fn campaign(path: impl Into<PathBuf>, msg: impl Into<String>) -> Self {
        Error::Campaign {
            path: path.into(),
            msg: msg.into(),
        }
    }

    pub(crate) fn model_file(path: impl Into<PathBuf>, msg: impl Into<String>) -> Self {
        Error::ModelFile {
            path: path.into(),
            msg: msg.into(),
        }
    }

    /// The same fault, about a file of another kind (a file read as
    /// bytes, then found to be a rig file's, a log's...).
    pub(crate) fn into_kind(self, kind: fn(PathBuf, String) -> Error) -> Self {
        match self {
            Error::BadFile { path, msg } => kind(path, msg),
            other => other,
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
