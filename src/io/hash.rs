//! Content hashes (XXH3-64 and the length): of bytes read (`hash_of`), and
//! of a file read in pieces (`hash_pieces`: a video). Nothing is cached:
//! each read of a file is counted (`hash_reads`, by `count_read`), so a
//! test can see that an input was read once.

use crate::error::{Error, Result};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// An input read whole to be parsed (a table, a text file, an image) is at
/// most this long (bytes): larger is not one of this tool's inputs.
pub const INPUT_MAX: u64 = 256 << 20;

/// How many times this process has read each file (by absolute path).
static READS: Mutex<BTreeMap<PathBuf, usize>> = Mutex::new(BTreeMap::new());

/// Counts a read of `path`.
pub(super) fn count_read(path: &Path) {
    let abs = std::path::absolute(path).unwrap_or_else(|_| path.to_path_buf());
    if let Ok(mut reads) = READS.lock() {
        *reads.entry(abs).or_default() += 1;
    }
}

/// How many times this process has read `path` (to parse it or hash it).
pub fn hash_reads(path: &Path) -> usize {
    let abs = std::path::absolute(path).unwrap_or_else(|_| path.to_path_buf());
    READS
        .lock()
        .map_or(0, |reads| reads.get(&abs).copied().unwrap_or(0))
}

/// The content hash of bytes, as `hash_pieces` gives it for a file.
pub fn hash_of(bytes: &[u8]) -> String {
    format!("{:016x}-{}", xxhash_rust::xxh3::xxh3_64(bytes), bytes.len())
}

/// Only a regular file can be read: a device, a pipe or a folder would be
/// read without end.
pub(super) fn regular(path: &Path) -> Result<u64> {
    if let Some(why) = super::not_a_file(path) {
        return Err(Error::bad_file(path, why.why()));
    }
    Ok(std::fs::metadata(path)
        .map_err(|e| Error::io(path, e))?
        .len())
}

/// A file's content hash, read in 1 MiB pieces (a video need not fit in
/// memory); the hash of its bytes at once.
pub(super) fn hash_pieces(path: &Path) -> Result<String> {
    use std::io::Read;
    regular(path)?;
    count_read(path);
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
    Ok(format!("{:016x}-{n_read}", h.digest()))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A file hashed in pieces has the hash of its bytes at once, and the
    /// read is counted.
    #[test]
    fn pieces_and_whole_agree() {
        let dir = std::env::temp_dir().join(format!("tracker-hash-unit-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let big = dir.join("big.bin");
        let bytes: Vec<u8> = (0..(3 << 20) + 12_345)
            .map(|i| (i * 7 % 251) as u8)
            .collect();
        std::fs::write(&big, &bytes).unwrap();
        assert_eq!(hash_pieces(&big).unwrap(), hash_of(&bytes));
        assert_eq!(hash_reads(&big), 1);
        assert!(hash_pieces(&dir).is_err());
        let _ = std::fs::remove_dir_all(&dir);
    }
}
