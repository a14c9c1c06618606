//! A run's folder staged beside it: written into whole, then swapped in for
//! the old one by `commit`; dropped without a commit, it is removed and the
//! old folder is untouched.

use crate::error::{Error, Result};
use std::path::{Path, PathBuf};

/// An empty folder `.<name>.partial-<pid>` beside `dir`, to become `dir`.
pub(super) struct Staged {
    tmp: PathBuf,
    dir: PathBuf,
    committed: bool,
}

impl Staged {
    pub(super) fn new(dir: &Path) -> Result<Staged> {
        // A folder named `..` would replace the one above it.
        let name = dir
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .ok_or_else(|| Error::bad_file(dir, "not a folder's own name"))?;
        let tmp = dir.with_file_name(format!(".{name}.partial-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&tmp);
        std::fs::create_dir_all(&tmp).map_err(|e| Error::io(&tmp, e))?;
        Ok(Staged {
            tmp,
            dir: dir.to_path_buf(),
            committed: false,
        })
    }

    /// The staged folder, to write into.
    pub(super) fn path(&self) -> &Path {
        &self.tmp
    }

    /// Replaces the run's folder by the staged one.
    pub(super) fn commit(mut self) -> Result<()> {
        if self.dir.exists() {
            std::fs::remove_dir_all(&self.dir).map_err(|e| Error::io(&self.dir, e))?;
        }
        std::fs::rename(&self.tmp, &self.dir).map_err(|e| Error::io(&self.dir, e))?;
        self.committed = true;
        Ok(())
    }
}

impl Drop for Staged {
    fn drop(&mut self) {
        if !self.committed {
            let _ = std::fs::remove_dir_all(&self.tmp);
        }
    }
}
