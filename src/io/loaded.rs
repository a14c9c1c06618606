//! An input with where it came from: `Loaded<T>` is a value read from a
//! file, standard input or made by the program itself (the synthetic rig's
//! truth, a camera file built in memory), with the content hash of the
//! bytes it was read from (`read_input` reads a file whole, once, and
//! hashes the same bytes). Messages name its origin, provenance and
//! manifests record its origin and hash; no path travels beside a value.

use super::hash::{count_read, hash_of, hash_pieces, regular, INPUT_MAX};
use super::provenance::Input;
use crate::error::{Error, Result};
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// Where an input came from.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Origin {
    /// A file or a folder, by the name the user gave.
    File(PathBuf),
    /// Standard input, or a stream without a file (a camera, a socket).
    Stream(String),
    /// Made by the program: what it is (for messages).
    Made(String),
}

impl Origin {
    /// The origin as a path, for messages: the file, or the stream's or the
    /// made value's name.
    pub fn path(&self) -> &Path {
        match self {
            Origin::File(p) => p,
            Origin::Stream(s) | Origin::Made(s) => Path::new(s),
        }
    }

    /// The file, when the input is one.
    pub fn file(&self) -> Option<&Path> {
        match self {
            Origin::File(p) => Some(p),
            Origin::Stream(_) | Origin::Made(_) => None,
        }
    }

    /// The origin as an output records it: a file's absolute path
    /// (`io::stored_path`), or the name.
    pub fn stored(&self) -> String {
        match self {
            Origin::File(p) => super::stored_path(p),
            Origin::Stream(s) | Origin::Made(s) => s.clone(),
        }
    }
}

impl std::fmt::Display for Origin {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}", self.path().display())
    }
}

/// A value and where it came from, with its content hash: taken from the
/// bytes the value was parsed from, or (for an input its reader opens
/// itself, a video) on first asking, in pieces, once.
#[derive(Debug)]
pub struct Loaded<T> {
    value: T,
    origin: Origin,
    hash: OnceLock<Option<String>>,
}

/// An input its own reader opens (a video, a folder of frames): known by
/// its origin, hashed when first asked.
pub type Opened = Loaded<()>;

impl<T> Loaded<T> {
    /// A value read from bytes whose hash is `hash`.
    pub fn read(value: T, origin: Origin, hash: String) -> Loaded<T> {
        Loaded {
            value,
            origin,
            hash: OnceLock::from(Some(hash)),
        }
    }

    /// A value the program made itself (no file, no hash).
    pub fn made(value: T, what: &str) -> Loaded<T> {
        Loaded {
            value,
            origin: Origin::Made(what.to_string()),
            hash: OnceLock::from(None),
        }
    }

    /// The value from the same bytes, parsed further.
    pub fn map<U>(self, f: impl FnOnce(T) -> U) -> Loaded<U> {
        Loaded {
            value: f(self.value),
            origin: self.origin,
            hash: self.hash,
        }
    }

    /// Another value from the same input (its origin and hash).
    pub fn same_origin<U>(&self, value: U) -> Loaded<U> {
        Loaded {
            value,
            origin: self.origin.clone(),
            hash: self.hash.clone(),
        }
    }

    /// As `map`, for a parse that can fail.
    pub fn try_map<U, E>(
        self,
        f: impl FnOnce(T) -> std::result::Result<U, E>,
    ) -> std::result::Result<Loaded<U>, E> {
        let value = f(self.value)?;
        Ok(Loaded {
            value,
            origin: self.origin,
            hash: self.hash,
        })
    }

    pub fn origin(&self) -> &Origin {
        &self.origin
    }

    /// The origin as a path, for messages (`Origin::path`).
    pub fn path(&self) -> &Path {
        self.origin.path()
    }

    /// The content hash (XXH3-64 and the length) of what the value was
    /// read from; None for a made value, a stream or a folder.
    pub fn hash(&self) -> Option<&str> {
        self.hash
            .get_or_init(|| hash_pieces(self.origin.file()?).ok())
            .as_deref()
    }

    /// The content hash, or the error that kept it from being taken (the
    /// file read again for its message: a failure is rare).
    pub fn checked_hash(&self) -> Result<&str> {
        if let Some(h) = self.hash() {
            return Ok(h);
        }
        let Some(path) = self.origin.file() else {
            return Err(Error::bad_file(
                self.path(),
                "not a file: it has no content hash",
            ));
        };
        hash_pieces(path)?;
        Err(Error::bad_file(path, "changed while it was read"))
    }

    /// The input as provenance records it.
    pub fn input(&self) -> Input {
        Input {
            path: self.origin.stored(),
            hash: self.hash().map(str::to_string),
        }
    }

    pub fn into_inner(self) -> T {
        self.value
    }
}

impl Opened {
    /// A file or folder its reader opens itself, hashed when first asked.
    pub fn file(path: &Path) -> Opened {
        Loaded {
            value: (),
            origin: Origin::File(path.to_path_buf()),
            hash: OnceLock::new(),
        }
    }
}

impl<T> std::ops::Deref for Loaded<T> {
    type Target = T;
    fn deref(&self) -> &T {
        &self.value
    }
}

impl<T: Clone> Clone for Loaded<T> {
    fn clone(&self) -> Self {
        Loaded {
            value: self.value.clone(),
            origin: self.origin.clone(),
            hash: self.hash.clone(),
        }
    }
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
    read_input(path)?.try_map(|bytes| {
        String::from_utf8(bytes).map_err(|_| Error::bad_file(path, "not a text file (UTF-8)"))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An opened file is hashed once however often its hash is asked for,
    /// an input read whole carries the hash of its bytes, and a folder or
    /// a made value has none.
    #[test]
    fn a_file_is_read_once() {
        let dir = std::env::temp_dir().join(format!("tracker-loaded-unit-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let video = dir.join("v.bin");
        std::fs::write(&video, b"frames").unwrap();
        let opened = Opened::file(&video);
        for _ in 0..3 {
            assert_eq!(opened.hash(), Some(hash_of(b"frames").as_str()));
        }
        assert_eq!(
            opened.input().hash.as_deref(),
            Some(hash_of(b"frames").as_str())
        );
        assert_eq!(super::super::hash_reads(&video), 1);
        let small = dir.join("small.csv");
        std::fs::write(&small, "t_s,v\n0,1\n").unwrap();
        let read = read_input(&small).unwrap();
        assert_eq!(&read[..], b"t_s,v\n0,1\n");
        assert_eq!(read.hash(), Some(hash_of(b"t_s,v\n0,1\n").as_str()));
        assert_eq!(super::super::hash_reads(&small), 1);
        assert!(Opened::file(&dir).hash().is_none());
        assert!(Loaded::made(1, "one").checked_hash().is_err());
        let _ = std::fs::remove_dir_all(&dir);
    }
}
