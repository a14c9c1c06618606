//! Content hashes of input files (XXH3-64 and the length), computed once
//! per file in a process: every manifest and provenance record that names
//! a file shares the one hash, and an input read to be parsed is hashed
//! from the same bytes (`read_input`). A small file hashed before it is
//! parsed (a batch manifest's check comes first) keeps its bytes until
//! `read_input` takes them, so it is not read twice; a video is hashed in
//! pieces and read by its decoder.

use crate::error::{Error, Result};
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::{Mutex, OnceLock};
use std::time::SystemTime;

/// Files up to this size keep their bytes after `hash_file` (bytes).
const KEEP_BYTES: u64 = 16 << 20;

/// At most this many bytes are kept at once; past it a file is read again
/// when it is parsed.
const KEPT_MAX: u64 = 256 << 20;

/// An input read whole to be parsed (a table, a text file, an image) is at
/// most this long (bytes): larger is not one of this tool's inputs.
pub const INPUT_MAX: u64 = 256 << 20;

/// A file hashed in this process: what it was when hashed, its hash, its
/// bytes until they are parsed, and how many times it was read.
struct Hashed {
    len: u64,
    modified: Option<SystemTime>,
    hash: String,
    bytes: Option<Vec<u8>>,
    reads: usize,
}

/// The files hashed, and how many bytes they keep in all.
#[derive(Default)]
struct Cache {
    files: HashMap<PathBuf, Hashed>,
    kept: u64,
}

fn cache() -> std::sync::MutexGuard<'static, Cache> {
    static CACHE: OnceLock<Mutex<Cache>> = OnceLock::new();
    CACHE
        .get_or_init(Default::default)
        .lock()
        .expect("not poisoned")
}

/// The cache's key: the path made absolute (`a/b` and `./a/b` are one
/// file), with its length and modification time now. Only a regular file
/// has one: a device, a pipe or a folder would be read without end.
fn key(path: &Path) -> Result<(PathBuf, u64, Option<SystemTime>)> {
    if let Some(why) = super::not_a_file(path) {
        return Err(Error::bad_file(path, why.why()));
    }
    let meta = std::fs::metadata(path).map_err(|e| Error::io(path, e))?;
    let abs = std::path::absolute(path).unwrap_or_else(|_| path.to_path_buf());
    Ok((abs, meta.len(), meta.modified().ok()))
}

/// The content hash of bytes, as `hash_file` gives it for a file.
pub fn hash_of(bytes: &[u8]) -> String {
    format!("{:016x}-{}", xxhash_rust::xxh3::xxh3_64(bytes), bytes.len())
}

/// A video, which its decoder reads: its bytes are never kept.
fn is_video(path: &Path) -> bool {
    path.extension().and_then(|e| e.to_str()).is_some_and(|e| {
        matches!(
            e.to_ascii_lowercase().as_str(),
            "mp4" | "avi" | "mov" | "mkv" | "m4v" | "webm"
        )
    })
}

impl Cache {
    /// Records a read of `abs` and its hash (and its bytes, to keep).
    fn remember(
        &mut self,
        abs: PathBuf,
        (len, modified): (u64, Option<SystemTime>),
        hash: String,
        bytes: Option<Vec<u8>>,
    ) {
        let old = self.files.remove(&abs);
        let reads = old.as_ref().map_or(0, |h| h.reads) + 1;
        if let Some(b) = old.and_then(|h| h.bytes) {
            self.kept -= b.len() as u64;
        }
        self.kept += bytes.as_ref().map_or(0, |b| b.len() as u64);
        let entry = Hashed {
            len,
            modified,
            hash,
            bytes,
            reads,
        };
        self.files.insert(abs, entry);
    }

    /// The entry of a file unchanged since it was hashed.
    fn fresh(&mut self, abs: &Path, len: u64, modified: Option<SystemTime>) -> Option<&mut Hashed> {
        self.files
            .get_mut(abs)
            .filter(|h| h.len == len && h.modified == modified)
    }
}

/// A file's content hash as manifests and provenance record it: XXH3-64
/// of its bytes and its length. Read once per process while the file's
/// length and modification time stay the same.
pub fn hash_file(path: &Path) -> Result<String> {
    let (abs, len, modified) = key(path)?;
    if let Some(h) = cache().fresh(&abs, len, modified) {
        return Ok(h.hash.clone());
    }
    let keep = len <= KEEP_BYTES && !is_video(path) && cache().kept + len <= KEPT_MAX;
    if keep {
        let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
        let hash = hash_of(&bytes);
        cache().remember(abs, (len, modified), hash.clone(), Some(bytes));
        return Ok(hash);
    }
    // In 1 MiB pieces: a video need not fit in memory.
    use std::io::Read;
    let mut f = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
    let mut h = xxhash_rust::xxh3::Xxh3::new();
    let mut buf = vec![0u8; 1 << 20];
    let mut n_read = 0u64;
    loop {
        let n = f.read(&mut buf).map_err(|e| Error::io(path, e))?;
        if n == 0 {
            break;
        }
        h.update(&buf[..n]);
        n_read += n as u64;
    }
    let hash = format!("{:016x}-{n_read}", h.digest());
    cache().remember(abs, (len, modified), hash.clone(), None);
    Ok(hash)
}

/// An input file's bytes, read once: its hash is taken from them (and
/// remembered for `hash_file`); a file whose bytes were kept when it was
/// hashed is not read again.
pub fn read_input(path: &Path) -> Result<Vec<u8>> {
    let (abs, len, modified) = key(path)?;
    if len > INPUT_MAX {
        return Err(Error::bad_file(
            path,
            format!(
                "is {} MiB: an input read whole is at most {} MiB",
                len >> 20,
                INPUT_MAX >> 20
            ),
        ));
    }
    {
        let mut c = cache();
        let kept = c.fresh(&abs, len, modified).and_then(|h| h.bytes.take());
        if let Some(b) = kept {
            c.kept -= b.len() as u64;
            return Ok(b);
        }
    }
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    cache().remember(abs, (len, modified), hash_of(&bytes), None);
    Ok(bytes)
}

/// An input text file, read once (as `read_input`).
pub fn read_input_text(path: &Path) -> Result<String> {
    String::from_utf8(read_input(path)?)
        .map_err(|_| Error::bad_file(path, "not a text file (UTF-8)"))
}

/// How many times this process has read `path` to hash it.
pub fn hash_reads(path: &Path) -> usize {
    let abs = std::path::absolute(path).unwrap_or_else(|_| path.to_path_buf());
    cache().files.get(&abs).map_or(0, |h| h.reads)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A large file hashed in pieces has the hash of its bytes at once (the
    /// hash of a small one), and a file read to be parsed after it was
    /// hashed is not read again.
    #[test]
    fn pieces_and_whole_agree_and_a_small_file_is_read_once() {
        let dir = std::env::temp_dir().join(format!("tracker-hash-unit-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let big = dir.join("big.bin");
        let bytes: Vec<u8> = (0..(KEEP_BYTES as usize + 12_345))
            .map(|i| (i * 7 % 251) as u8)
            .collect();
        std::fs::write(&big, &bytes).unwrap();
        assert_eq!(hash_file(&big).unwrap(), hash_of(&bytes));
        let small = dir.join("small.csv");
        std::fs::write(&small, "t_s,v\n0,1\n").unwrap();
        let h = hash_file(&small).unwrap();
        assert_eq!(read_input(&small).unwrap(), b"t_s,v\n0,1\n");
        assert_eq!(hash_file(&small).unwrap(), h);
        assert_eq!(hash_reads(&small), 1);
        let _ = std::fs::remove_dir_all(&dir);
    }
}
