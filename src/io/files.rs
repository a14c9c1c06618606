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

/// A temporary path beside `path`, unique to this process.
fn temp_path(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    path.with_file_name(format!(".{name}.{}.tmp", std::process::id()))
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
