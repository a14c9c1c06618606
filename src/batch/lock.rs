//! One batch or merge at a time in a results folder.

use crate::error::{Error, Result};
use std::path::{Path, PathBuf};

/// A results folder held by one batch or merge at a time: `.tracker.lock`
/// (holding the process id) while it lives, removed when dropped. A lock
/// left by a process that no longer runs is taken over.
pub struct OutLock {
    path: PathBuf,
}

impl OutLock {
    pub fn acquire(out: &Path) -> Result<OutLock> {
        std::fs::create_dir_all(out).map_err(|e| Error::io(out, e))?;
        let path = out.join(".tracker.lock");
        for _ in 0..2 {
            match std::fs::OpenOptions::new()
                .write(true)
                .create_new(true)
                .open(&path)
            {
                Ok(mut f) => {
                    use std::io::Write;
                    let _ = write!(f, "{}", std::process::id());
                    return Ok(OutLock { path });
                }
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
                    let pid = std::fs::read_to_string(&path).unwrap_or_default();
                    let pid = pid.trim();
                    let alive = !pid.is_empty() && Path::new("/proc").join(pid).exists();
                    if alive {
                        return Err(Error::bad_file(
                            out,
                            format!(
                                "another batch or merge (process {pid}) is writing into this folder; wait for it, or use another --out"
                            ),
                        ));
                    }
                    // Left by a process that died: take it over.
                    let _ = std::fs::remove_file(&path);
                }
                Err(e) => return Err(Error::io(&path, e)),
            }
        }
        Err(Error::bad_file(
            &path,
            "cannot take the results folder's lock",
        ))
    }
}

impl Drop for OutLock {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.path);
    }
}
