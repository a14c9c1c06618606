//! Output files written atomically: into a temporary file beside the
//! target, then renamed over it, so that a reader never sees half a file.

use crate::error::{Error, Result};
use std::path::{Path, PathBuf};

/// Writes an 8-bit image of `w` x `h` pixels as PNG, atomically:
/// `channels` 1 (grey) or 3 (blue, green, red: OpenCV's order).
pub fn write_png(path: &Path, px: &[u8], (w, h): (usize, usize), channels: usize) -> Result<()> {
    use image::codecs::png::{CompressionType, FilterType, PngEncoder};
    use image::{ColorType, ImageEncoder};
    let rgb: Vec<u8>;
    let (px, colour) = match channels {
        1 => (px, ColorType::L8),
        3 => {
            rgb = px
                .chunks_exact(3)
                .flat_map(|p| [p[2], p[1], p[0]])
                .collect();
            (&rgb[..], ColorType::Rgb8)
        }
        n => {
            return Err(Error::bad_file(
                path,
                format!("a PNG of {n} channels: expected 1 or 3"),
            ))
        }
    };
    let mut png = Vec::new();
    PngEncoder::new_with_quality(&mut png, CompressionType::Fast, FilterType::Adaptive)
        .write_image(px, w as u32, h as u32, colour)
        .map_err(|e| Error::bad_file(path, format!("encoding PNG: {e}")))?;
    write_bytes(path, &png)
}

/// A path as an output stores it: absolute (from the current folder when
/// it is relative), so that every command reads it back the same from any
/// working folder. Not resolved through links: the name the user gave.
pub fn stored_path(path: &Path) -> String {
    std::path::absolute(path)
        .unwrap_or_else(|_| path.to_path_buf())
        .to_string_lossy()
        .into_owned()
}

/// Checks, before any work, that `dir` can be an output folder: it is a
/// folder, or the nearest of its ancestors that exists is one, and a file
/// can be made in it.
pub fn check_output_folder(dir: &Path) -> Result<()> {
    let abs = std::path::absolute(dir).unwrap_or_else(|_| dir.to_path_buf());
    match abs.ancestors().find(|a| a.exists()) {
        Some(a) if a.is_dir() => writable(a),
        Some(a) => Err(Error::bad_file(
            dir,
            format!("cannot be an output folder: {} is a file", a.display()),
        )),
        None => Ok(()),
    }
}

/// Whether a file can be made in folder `dir` (its permissions, a
/// read-only mount), tried with a hidden file removed at once: a command
/// that writes at its end (`live --out`) fails before its work, not after.
fn writable(dir: &Path) -> Result<()> {
    let probe = dir.join(format!(".tracker-probe-{}", std::process::id()));
    std::fs::File::create(&probe).map_err(|e| Error::io(dir, e))?;
    let _ = std::fs::remove_file(&probe);
    Ok(())
}

/// A path's folder (`.` for a bare name) and its own name, or an error
/// for a path that names no entry of its own (`..`, `/`).
pub(crate) fn parent_and_name(path: &Path) -> Result<(&Path, String)> {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .ok_or_else(|| Error::bad_file(path, "not a folder's own name"))?;
    let parent = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    Ok((parent, name))
}

/// Why a path is not a regular file to read.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NotAFile {
    Missing,
    /// A symbolic link whose target is gone.
    Dangling,
    Folder,
    /// A FIFO, a device such as /dev/zero, a socket: read without end.
    Special,
}

impl NotAFile {
    /// The reason, as a message says it after the path.
    pub fn why(self) -> &'static str {
        match self {
            NotAFile::Missing => "no such file",
            NotAFile::Dangling => "is a symbolic link to nothing (its target is gone)",
            NotAFile::Folder => "is a folder, not a regular file",
            NotAFile::Special => "is a device, a pipe or a socket, not a regular file",
        }
    }
}

/// Why `path` is not a regular file to read, if it is not.
pub fn not_a_file(path: &Path) -> Option<NotAFile> {
    match std::fs::metadata(path) {
        Ok(m) if m.is_file() => None,
        Ok(m) if m.is_dir() => Some(NotAFile::Folder),
        Ok(_) => Some(NotAFile::Special),
        Err(_) if present(path) => Some(NotAFile::Dangling),
        Err(_) => Some(NotAFile::Missing),
    }
}

/// Whether a name is taken in its folder, by anything: a file, a folder, a
/// device, or a link even to nothing. A camera or rig file that is present
/// but no file to read is an error to report, never a file to do without.
pub fn present(path: &Path) -> bool {
    std::fs::symlink_metadata(path).is_ok()
}

/// Whether a file's name is hidden (a dot-file, such as the `._name`
/// twins macOS writes beside files on other disks): never a frame, a run
/// or a log.
pub fn is_hidden(path: &Path) -> bool {
    path.file_name()
        .and_then(|n| n.to_str())
        .is_some_and(|n| n.starts_with('.'))
}

/// The longest file name the file systems we write to take (ext4, XFS,
/// Btrfs, tmpfs), in bytes.
const NAME_MAX: usize = 255;

/// A hidden name `.<name>.<suffix>` for a file or folder that goes with
/// `name`; where that is longer than a file name can be, the name is cut
/// (at a character) and its hash put after it, so that a name that fits
/// always has a staging name, a temporary name and a lock that fit too,
/// each its own.
pub(crate) fn hidden_name(name: &str, suffix: &str) -> String {
    let plain = format!(".{name}.{suffix}");
    if plain.len() <= NAME_MAX {
        return plain;
    }
    let hash = format!("{:016x}", super::fnv1a(name.as_bytes()));
    let room = NAME_MAX - suffix.len() - hash.len() - 3;
    let mut cut = room.min(name.len());
    while !name.is_char_boundary(cut) {
        cut -= 1;
    }
    format!(".{}~{hash}.{suffix}", &name[..cut])
}

/// A temporary path beside `path`, unique to this process.
fn temp_path(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    path.with_file_name(hidden_name(&name, &format!("{}.tmp", std::process::id())))
}

/// Removes what a process killed while writing into `dir` left there:
/// temporary files (`.<name>.<pid>.tmp`) and staged folders
/// (`.<name>.partial-<pid>`, `.old` twins) whose process no longer runs.
pub fn remove_orphans(dir: &Path) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        if !name.starts_with('.') {
            continue;
        }
        let (pid, folder) = if let Some((_, rest)) = name.rsplit_once(".partial-") {
            (rest.trim_end_matches(".old"), true)
        } else if let Some(n) = name.strip_suffix(".tmp") {
            (n.rsplit_once('.').map_or("", |x| x.1), false)
        } else {
            continue;
        };
        let numeric = !pid.is_empty() && pid.bytes().all(|b| b.is_ascii_digit());
        let ours = pid == std::process::id().to_string();
        if !numeric || ours || Path::new("/proc").join(pid).exists() {
            continue;
        }
        let _ = if folder {
            std::fs::remove_dir_all(e.path())
        } else {
            std::fs::remove_file(e.path())
        };
    }
}

/// Writes a file by calling `write` on a temporary file beside it, then
/// renaming it into place: a reader never sees a half-written file.
pub fn write_atomic<F>(path: &Path, write: F) -> Result<()>
where
    F: FnOnce(&Path) -> Result<()>,
{
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    }
    let tmp = temp_path(path);
    let result =
        write(&tmp).and_then(|()| std::fs::rename(&tmp, path).map_err(|e| Error::io(path, e)));
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// Writes bytes atomically.
pub fn write_bytes(path: &Path, bytes: &[u8]) -> Result<()> {
    write_atomic(path, |tmp| {
        std::fs::write(tmp, bytes).map_err(|e| Error::io(path, e))
    })
}

/// Writes a value as pretty JSON, atomically.
pub fn write_json<T: serde::Serialize>(path: &Path, value: &T) -> Result<()> {
    let text = serde_json::to_string_pretty(value).expect("plain data serialises");
    write_bytes(path, format!("{text}\n").as_bytes())
}
