//! Who may write into a results folder at once: one batch or merge alone,
//! or the shards of a batch side by side (each shard once), never both.
//! The locks are the operating system's file locks, released by the
//! system when their holder ends, however it ends (so a killed batch never
//! leaves the folder locked).

use super::schedule::Shard;
use crate::error::{Error, Result};
use std::path::Path;

/// Locks held while this lives.
pub struct OutLock {
    _files: Vec<std::fs::File>,
}

/// `<dir>/<name>`, created if need be, opened for locking.
fn lock_file(dir: &Path, name: &str) -> Result<std::fs::File> {
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let path = dir.join(name);
    std::fs::OpenOptions::new()
        .create(true)
        .truncate(false)
        .write(true)
        .open(&path)
        .map_err(|e| Error::io(&path, e))
}

/// `<out>/<name>` locked now, shared or exclusive, or an error about `out`
/// saying `held` when another process holds it.
fn try_hold(out: &Path, name: &str, shared: bool, held: &str) -> Result<std::fs::File> {
    let file = lock_file(out, name)?;
    let tried = if shared {
        file.try_lock_shared()
    } else {
        file.try_lock()
    };
    match tried {
        Ok(()) => Ok(file),
        Err(std::fs::TryLockError::WouldBlock) => Err(Error::bad_file(out, held.to_string())),
        Err(std::fs::TryLockError::Error(e)) => Err(Error::io(out.join(name), e)),
    }
}

const FOLDER: &str = ".tracker.lock";

impl OutLock {
    /// The whole folder, for a batch or a merge: no other batch, merge or
    /// shard writes into it meanwhile.
    pub fn acquire(out: &Path) -> Result<OutLock> {
        let file = try_hold(
            out,
            FOLDER,
            false,
            "another batch, shard or merge is writing into this folder; wait for it, or use another --out",
        )?;
        Ok(OutLock { _files: vec![file] })
    }

    /// One shard of a batch: beside the other shards (the folder's lock
    /// shared), never beside a whole batch or a merge, nor beside the same
    /// shard run twice.
    pub fn acquire_shard(out: &Path, shard: Shard) -> Result<OutLock> {
        let folder = try_hold(
            out,
            FOLDER,
            true,
            "a whole batch or a merge is writing into this folder; wait for it, or use another --out",
        )?;
        let own = try_hold(
            out,
            &format!(".tracker-shard-{}-of-{}.lock", shard.index, shard.count),
            false,
            &format!(
                "shard {}/{} is already running into this folder",
                shard.index, shard.count
            ),
        )?;
        Ok(OutLock {
            _files: vec![folder, own],
        })
    }

    /// `dir` for this process alone, waiting while another holds it (the
    /// campaign's calibration, made by the first shard that needs it and
    /// then read by the others).
    pub fn wait(dir: &Path) -> Result<OutLock> {
        let file = lock_file(dir, FOLDER)?;
        file.lock().map_err(|e| Error::io(dir.join(FOLDER), e))?;
        Ok(OutLock { _files: vec![file] })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> std::path::PathBuf {
        let d = std::env::temp_dir().join(format!("tracker-lock-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        d
    }

    #[test]
    fn shards_write_side_by_side_and_a_whole_batch_alone() {
        let out = scratch("shards");
        let shard = |index| Shard { index, count: 4 };
        let a = OutLock::acquire_shard(&out, shard(0)).unwrap();
        let b = OutLock::acquire_shard(&out, shard(1)).unwrap();
        let twice = OutLock::acquire_shard(&out, shard(1)).err().unwrap();
        assert!(
            twice.to_string().contains("shard 1/4 is already running"),
            "{twice}"
        );
        let whole = OutLock::acquire(&out).err().unwrap();
        assert!(
            whole.to_string().contains("another batch, shard or merge"),
            "{whole}"
        );
        drop((a, b));
        let whole = OutLock::acquire(&out).unwrap();
        let one = OutLock::acquire_shard(&out, shard(2)).err().unwrap();
        assert!(
            one.to_string().contains("a whole batch or a merge"),
            "{one}"
        );
        drop(whole);
        let _ = std::fs::remove_dir_all(&out);
    }

    #[test]
    fn the_calibration_waits_for_the_first_shard() {
        let dir = scratch("wait");
        let first = OutLock::wait(&dir).unwrap();
        let (tx, rx) = std::sync::mpsc::channel();
        let d = dir.clone();
        let other = std::thread::spawn(move || {
            let _l = OutLock::wait(&d).unwrap();
            tx.send(()).unwrap();
        });
        std::thread::sleep(std::time::Duration::from_millis(200));
        assert!(rx.try_recv().is_err(), "the second did not wait");
        drop(first);
        rx.recv_timeout(std::time::Duration::from_secs(5)).unwrap();
        other.join().unwrap();
        let _ = std::fs::remove_dir_all(&dir);
    }
}
