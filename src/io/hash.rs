//! Content hashes of input files (XXH3-64 and the length) and inputs read
//! whole: `read_input` reads a file's bytes once and returns them as a
//! `Loaded` with their hash, so the parse, the messages and the provenance
//! share one read; a video is hashed in pieces (`hash_pieces`), once, by
//! the `Opened` that names it. Nothing is cached: each read is counted
//! (`hash_reads`), so a test can see that an input was read once.

use super::loaded::{Loaded, Origin};
use crate::error::{Error, Result};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// An input read whole to be parsed (a table, a text file, an image) is at
/// most this long (bytes): larger is not one of this tool's inputs.
pub const INPUT_MAX: u64 = 256 << 20;

/// How many times this process has read each file (by absolute path).
static READS: Mutex<BTreeMap<PathBuf, usize>> = Mutex::new(BTreeMap::new());

fn count_read(path: &Path) {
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
fn regular(path: &Path) -> Result<u64> {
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

/// An input file's bytes, read once, with their hash.
pub fn read_input(path: &Path) -> Result<Loaded<Vec<u8>>> {
    let len = regular(path)?;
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
    count_read(path);
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    let hash = hash_of(&bytes);
    Ok(Loaded::read(bytes, Origin::File(path.to_path_buf()), hash))
}

/// An input text file, read once (as `read_input`).
pub fn read_input_text(path: &Path) -> Result<Loaded<String>> {
    read_input(path)?.try_map(|bytes, _| {
        String::from_utf8(bytes).map_err(|_| Error::bad_file(path, "not a text file (UTF-8)"))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A file hashed in pieces has the hash of its bytes at once, an
    /// opened file is hashed once however often its hash is asked for, and
    /// an input read whole carries the hash of its bytes.
    #[test]
    fn pieces_and_whole_agree_and_a_file_is_read_once() {
        let dir = std::env::temp_dir().join(format!("tracker-hash-unit-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let big = dir.join("big.bin");
        let bytes: Vec<u8> = (0..(3 << 20) + 12_345)
            .map(|i| (i * 7 % 251) as u8)
            .collect();
        std::fs::write(&big, &bytes).unwrap();
        let video = crate::io::Opened::file(&big);
        assert_eq!(video.hash(), Some(hash_of(&bytes).as_str()));
        assert_eq!(
            video.input().hash.as_deref(),
            Some(hash_of(&bytes).as_str())
        );
        assert_eq!(hash_reads(&big), 1);
        let small = dir.join("small.csv");
        std::fs::write(&small, "t_s,v\n0,1\n").unwrap();
        let read = read_input(&small).unwrap();
        assert_eq!(&read[..], b"t_s,v\n0,1\n");
        assert_eq!(read.hash(), Some(hash_of(b"t_s,v\n0,1\n").as_str()));
        assert_eq!(hash_reads(&small), 1);
        assert!(crate::io::Opened::file(&dir).hash().is_none());
        let _ = std::fs::remove_dir_all(&dir);
    }
}
