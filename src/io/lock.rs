//! Who may write into a results folder at once. A batch, a merge or a
//! self-sensing fit holds the folder alone; the commands that write one
//! run (`analyse`, `compliance`, `selfsense predict`, `overlay`, the model's
//! writers) and a batch's shards share it, each holding its own run (or
//! output set) alone, so that two writers of one run never race and a
//! whole-folder job never reads a folder half another's. A run's replace
//! rule is checked under its lock. The locks are the operating system's
//! file locks, released when their holder ends however it ends; their
//! empty files stay (`.tracker.lock`, `.<run>.run-lock`). A `Turn` is a
//! job done once for a folder, which the others wait for.

use super::files::hidden_name;
use crate::error::{Error, Result};
use std::path::{Path, PathBuf};

/// A results folder held, alone or shared.
pub struct FolderLock {
    dir: PathBuf,
    _files: Vec<std::fs::File>,
    /// Whether taking the lock made the folder: a command that then fails
    /// leaves no folder of lock files behind (see `Drop`).
    made: bool,
}

/// One run (or one set of output files) of a held folder, held alone.
pub struct RunLock {
    dir: PathBuf,
    _file: std::fs::File,
}

const FOLDER: &str = ".tracker.lock";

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

/// `<dir>/<name>` locked now, shared or exclusive, or an error about
/// `about` saying `held` when another process holds it.
fn try_hold(
    dir: &Path,
    name: &str,
    shared: bool,
    about: &Path,
    held: &str,
) -> Result<std::fs::File> {
    let file = lock_file(dir, name)?;
    let tried = if shared {
        file.try_lock_shared()
    } else {
        file.try_lock()
    };
    match tried {
        Ok(()) => Ok(file),
        Err(std::fs::TryLockError::WouldBlock) => Err(Error::bad_file(about, held.to_string())),
        Err(std::fs::TryLockError::Error(e)) => Err(Error::io(dir.join(name), e)),
    }
}

impl FolderLock {
    /// The whole folder, for a batch, a merge or a self-sensing fit: no
    /// other writer of any kind writes into it meanwhile.
    pub fn whole(dir: &Path) -> Result<FolderLock> {
        let made = !dir.exists();
        let file = try_hold(
            dir,
            FOLDER,
            false,
            dir,
            "another command (a batch, a merge, a shard or a run's analysis) is writing into this folder; wait for it, or use another --out",
        )?;
        Ok(FolderLock {
            dir: dir.to_path_buf(),
            _files: vec![file],
            made,
        })
    }

    /// The folder shared with other runs' writers and shards, never beside
    /// a whole batch, a merge or a fit.
    pub fn shared(dir: &Path) -> Result<FolderLock> {
        let made = !dir.exists();
        let file = try_hold(
            dir,
            FOLDER,
            true,
            dir,
            "a batch, a merge or a self-sensing fit is writing into this folder; wait for it, or use another --out",
        )?;
        Ok(FolderLock {
            dir: dir.to_path_buf(),
            _files: vec![file],
            made,
        })
    }

    /// Shard `index` of `count` of a batch: the folder shared, the shard
    /// itself held alone (the same shard run twice is refused).
    pub fn shard(dir: &Path, index: usize, count: usize) -> Result<FolderLock> {
        let mut lock = FolderLock::shared(dir)?;
        let own = try_hold(
            dir,
            &format!(".tracker-shard-{index}-of-{count}.lock"),
            false,
            dir,
            &format!("shard {index}/{count} is already running into this folder"),
        )?;
        lock._files.push(own);
        Ok(lock)
    }

    /// The folder held.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// `<dir>/<name>` held alone (its lock file `.<name>.run-lock`), or an
    /// error naming it when another command writes it now.
    pub fn run(&self, name: &str) -> Result<RunLock> {
        let dir = self.dir.join(name);
        let file = try_hold(
            &self.dir,
            &hidden_name(name, "run-lock"),
            false,
            &dir,
            "another command is writing these results now; wait for it, or use another --out",
        )?;
        Ok(RunLock { dir, _file: file })
    }
}

/// Whether a file name is one of the locks' own.
fn is_lock_name(name: &str) -> bool {
    name.starts_with('.') && (name.ends_with(".lock") || name.ends_with(".run-lock"))
}

impl Drop for FolderLock {
    /// A folder this lock made that holds nothing but lock files when its
    /// holder is done (the command failed before writing) is removed, when
    /// no other process holds it: a failure leaves no trace.
    fn drop(&mut self) {
        let Some(folder) = self._files.first() else {
            return;
        };
        if !self.made || folder.try_lock().is_err() {
            return;
        }
        let Ok(entries) = std::fs::read_dir(&self.dir) else {
            return;
        };
        let names: Vec<String> = entries
            .filter_map(|e| e.ok())
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .collect();
        if names.iter().all(|n| is_lock_name(n)) {
            for n in &names {
                let _ = std::fs::remove_file(self.dir.join(n));
            }
            let _ = std::fs::remove_dir(&self.dir);
        }
    }
}

/// A turn at a job done once for a folder (the campaign's calibration,
/// made by the first shard that needs it and then read by the others),
/// held while this lives; apart from the folder's writers' locks.
pub struct Turn {
    _file: std::fs::File,
}

impl Turn {
    /// Waits while another process has its turn in `dir`.
    pub fn wait(dir: &Path) -> Result<Turn> {
        const TURN: &str = ".tracker-turn.lock";
        let file = lock_file(dir, TURN)?;
        file.lock().map_err(|e| Error::io(dir.join(TURN), e))?;
        Ok(Turn { _file: file })
    }
}

/// A run's folder given by its own path (`overlay DIR`): the folder it is
/// in shared, the run held alone.
pub fn hold_run_folder(dir: &Path) -> Result<(FolderLock, RunLock)> {
    let (parent, name) = super::files::parent_and_name(dir)?;
    let folder = FolderLock::shared(parent)?;
    let run = folder.run(&name)?;
    Ok((folder, run))
}

impl RunLock {
    /// The run's results folder (or the output set's folder).
    pub fn dir(&self) -> &Path {
        &self.dir
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("tracker-lock-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        d
    }

    #[test]
    fn shards_and_runs_share_and_a_whole_batch_is_alone() {
        let out = scratch("shards");
        let a = FolderLock::shard(&out, 0, 4).unwrap();
        let b = FolderLock::shard(&out, 1, 4).unwrap();
        let twice = FolderLock::shard(&out, 1, 4).err().unwrap();
        assert!(
            twice.to_string().contains("shard 1/4 is already running"),
            "{twice}"
        );
        let analyse = FolderLock::shared(&out).unwrap();
        let run = analyse.run("trial3").unwrap();
        assert_eq!(run.dir(), out.join("trial3"));
        let again = b.run("trial3").err().unwrap();
        assert!(again.to_string().contains("trial3"), "{again}");
        assert!(again.to_string().contains("another command is writing"));
        let other = b.run("trial4").unwrap();
        let whole = FolderLock::whole(&out).err().unwrap();
        assert!(whole.to_string().contains("another command"), "{whole}");
        drop((a, b, analyse, run, other));
        let whole = FolderLock::whole(&out).unwrap();
        let one = FolderLock::shared(&out).err().unwrap();
        assert!(one.to_string().contains("a batch, a merge"), "{one}");
        // The holder itself takes its runs.
        whole.run("trial3").unwrap();
        drop(whole);
        let _ = std::fs::remove_dir_all(&out);
    }

    #[test]
    fn a_long_run_name_gets_a_lock_of_its_own() {
        let out = scratch("long");
        let held = FolderLock::shared(&out).unwrap();
        let long = "a".repeat(250);
        let longer = format!("{long}b");
        let first = held.run(&long).unwrap();
        let second = held.run(&longer).unwrap();
        assert!(held.run(&long).is_err());
        drop((first, second));
        let _ = std::fs::remove_dir_all(&out);
    }

    #[test]
    fn the_calibration_waits_for_the_first_shard() {
        let dir = scratch("wait");
        let first = Turn::wait(&dir).unwrap();
        let (tx, rx) = std::sync::mpsc::channel();
        let d = dir.clone();
        let other = std::thread::spawn(move || {
            let _l = Turn::wait(&d).unwrap();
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
