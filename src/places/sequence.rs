//! A folder of frames (an image sequence, as a high-speed camera writes
//! it): where its frames' times are when the camera wrote them.

use std::path::PathBuf;

/// A folder of frames.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FrameFolder {
    dir: PathBuf,
}

impl FrameFolder {
    pub fn new(dir: impl Into<PathBuf>) -> FrameFolder {
        FrameFolder { dir: dir.into() }
    }

    /// Each frame's time: `timestamps.csv` (columns `frame`, `t_s`, a row
    /// per frame in the frames' order), when the folder has one.
    pub fn timestamps(&self) -> PathBuf {
        self.dir.join("timestamps.csv")
    }
}
