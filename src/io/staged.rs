//! Outputs staged: written whole into a hidden folder, then put in place
//! by `commit`; dropped without a commit (an error, a full disk), the
//! staged folder is removed and what was there is untouched. `StagedDir`
//! is a folder that replaces another whole (a run's results folder);
//! `StagedFiles` a set of files that go into a folder beside others (a
//! merge's table, figures and report; a model grid's table and figure).
//! Staged folders left by a killed process are removed by the next one.

use crate::error::{Error, Result};
use std::path::{Path, PathBuf};

/// An empty folder `.<name>.partial-<pid>` beside `dir`, to become `dir`.
pub struct StagedDir {
    tmp: PathBuf,
    dir: PathBuf,
    committed: bool,
}

impl StagedDir {
    pub fn new(dir: &Path) -> Result<StagedDir> {
        // A folder named `..` would replace the one above it.
        let (parent, name) = super::files::parent_and_name(dir)?;
        super::remove_orphans(parent);
        let tmp = dir.with_file_name(super::files::hidden_name(
            &name,
            &format!("partial-{}", std::process::id()),
        ));
        let _ = std::fs::remove_dir_all(&tmp);
        std::fs::create_dir_all(&tmp).map_err(|e| Error::io(&tmp, e))?;
        Ok(StagedDir {
            tmp,
            dir: dir.to_path_buf(),
            committed: false,
        })
    }

    /// The staged folder, to write into.
    pub fn path(&self) -> &Path {
        &self.tmp
    }

    /// Puts the staged folder in the run folder's place. A reader sees the
    /// old folder or the new one, never neither: the two are exchanged in
    /// one step where the file system can, else the old one is moved aside
    /// first; the old one is removed after.
    pub fn commit(mut self) -> Result<()> {
        if !self.dir.exists() {
            std::fs::rename(&self.tmp, &self.dir).map_err(|e| Error::io(&self.dir, e))?;
        } else if exchange(&self.tmp, &self.dir).is_ok() {
            let _ = std::fs::remove_dir_all(&self.tmp);
        } else {
            let mut old = self.tmp.clone().into_os_string();
            old.push(".old");
            let old = PathBuf::from(old);
            std::fs::rename(&self.dir, &old).map_err(|e| Error::io(&self.dir, e))?;
            if let Err(e) = std::fs::rename(&self.tmp, &self.dir) {
                let _ = std::fs::rename(&old, &self.dir);
                return Err(Error::io(&self.dir, e));
            }
            let _ = std::fs::remove_dir_all(&old);
        }
        self.committed = true;
        Ok(())
    }
}

impl Drop for StagedDir {
    fn drop(&mut self) {
        if !self.committed {
            let _ = std::fs::remove_dir_all(&self.tmp);
        }
    }
}

/// An empty folder `.<label>.partial-<pid>` in `out`, whose files are
/// moved into `out` by `commit` (each replacing its namesake in one step).
/// The output set `label` of the held folder is held alone meanwhile.
pub struct StagedFiles {
    tmp: PathBuf,
    out: PathBuf,
    _lock: super::RunLock,
}

impl StagedFiles {
    pub fn new(held: &super::FolderLock, label: &str) -> Result<StagedFiles> {
        let out = held.dir();
        std::fs::create_dir_all(out).map_err(|e| Error::io(out, e))?;
        let lock = held.run(label)?;
        super::remove_orphans(out);
        let tmp = out.join(super::files::hidden_name(
            label,
            &format!("partial-{}", std::process::id()),
        ));
        let _ = std::fs::remove_dir_all(&tmp);
        std::fs::create_dir_all(&tmp).map_err(|e| Error::io(&tmp, e))?;
        Ok(StagedFiles {
            tmp,
            out: out.to_path_buf(),
            _lock: lock,
        })
    }

    /// The staged folder, to write into (files only).
    pub fn path(&self) -> &Path {
        &self.tmp
    }

    /// Moves every staged file into the folder, in name order.
    pub fn commit(self) -> Result<()> {
        let entries = std::fs::read_dir(&self.tmp).map_err(|e| Error::io(&self.tmp, e))?;
        let mut files: Vec<PathBuf> = entries.flatten().map(|e| e.path()).collect();
        files.sort();
        for f in files {
            let to = self.out.join(f.file_name().unwrap_or_default());
            std::fs::rename(&f, &to).map_err(|e| Error::io(&to, e))?;
        }
        std::fs::remove_dir(&self.tmp).map_err(|e| Error::io(&self.tmp, e))
    }
}

impl Drop for StagedFiles {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.tmp);
    }
}

/// Exchanges two paths in one step (Linux's `renameat2` with
/// `RENAME_EXCHANGE`); an error where the file system cannot.
fn exchange(a: &Path, b: &Path) -> std::io::Result<()> {
    use std::ffi::CString;
    use std::os::unix::ffi::OsStrExt;
    let c = |p: &Path| {
        CString::new(p.as_os_str().as_bytes())
            .map_err(|e| std::io::Error::new(std::io::ErrorKind::InvalidInput, e))
    };
    let (a, b) = (c(a)?, c(b)?);
    // SAFETY: both are valid NUL-terminated paths that live across the call.
    let rc = unsafe {
        libc::renameat2(
            libc::AT_FDCWD,
            a.as_ptr(),
            libc::AT_FDCWD,
            b.as_ptr(),
            libc::RENAME_EXCHANGE,
        )
    };
    if rc == 0 {
        Ok(())
    } else {
        Err(std::io::Error::last_os_error())
    }
}
