//! One batch or merge at a time in a results folder.

use crate::error::{Error, Result};
use std::path::Path;

/// A results folder held by one batch or merge at a time: an exclusive
/// lock of the operating system on `.tracker.lock`, held while this lives
/// and released by the system when its holder ends, however it ends (so a
/// killed batch never leaves the folder locked).
pub struct OutLock {
    _file: std::fs::File,
}

impl OutLock {
    pub fn acquire(out: &Path) -> Result<OutLock> {
        std::fs::create_dir_all(out).map_err(|e| Error::io(out, e))?;
        let path = out.join(".tracker.lock");
        let file = std::fs::OpenOptions::new()
            .create(true)
            .truncate(false)
            .write(true)
            .open(&path)
            .map_err(|e| Error::io(&path, e))?;
        match file.try_lock() {
            Ok(()) => Ok(OutLock { _file: file }),
            Err(std::fs::TryLockError::WouldBlock) => Err(Error::bad_file(
                out,
                "another batch or merge is writing into this folder; wait for it, or use another --out",
            )),
            Err(std::fs::TryLockError::Error(e)) => Err(Error::io(&path, e)),
        }
    }
}
