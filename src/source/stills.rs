//! A folder of still frames, as high-speed cameras and calibration sets
//! write them: PNG (8 or 16-bit), JPEG, TIFF (8, 12 or 16-bit, grey or
//! colour, uncompressed or compressed) and BMP, in the order of the
//! numbers in their names (`frame_9` before `frame_10`), each read as
//! 8-bit grey for detection. A sequence of more than 8 bits is scaled once:
//! the bits its first frame uses (12 bits stored in 16 are 12) set the
//! scale of every frame of it, so the frames keep one brightness.

use crate::error::{Error, Result};
use image::DynamicImage;
use opencv::core::{Mat, CV_8UC1};
use opencv::prelude::*;
use std::cmp::Ordering;
use std::path::{Path, PathBuf};

/// The file extensions read as frames.
const EXTENSIONS: [&str; 6] = ["png", "jpg", "jpeg", "tif", "tiff", "bmp"];

/// The image files of a folder, in the order of the numbers in their
/// names.
pub fn image_files(dir: &Path) -> Result<Vec<PathBuf>> {
    let (files, _) = image_entries(dir)?;
    if files.is_empty() {
        return Err(Error::video(
            dir,
            "no image frames (PNG, JPEG, TIFF or BMP) in this folder",
        ));
    }
    Ok(files)
}

/// The hidden files of a folder named like frames (`._left01.png`, which
/// macOS writes beside files on other disks): skipped, with a note.
pub fn hidden_images(dir: &Path) -> Vec<PathBuf> {
    image_entries(dir).map(|e| e.1).unwrap_or_default()
}

/// A folder's image files, in order: the frames, and the hidden ones.
fn image_entries(dir: &Path) -> Result<(Vec<PathBuf>, Vec<PathBuf>)> {
    let entries = std::fs::read_dir(dir).map_err(|e| Error::io(dir, e))?;
    let (mut hidden, mut files): (Vec<PathBuf>, Vec<PathBuf>) = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.extension()
                .and_then(|e| e.to_str())
                .is_some_and(|e| EXTENSIONS.contains(&e.to_ascii_lowercase().as_str()))
        })
        .partition(|p| crate::io::is_hidden(p));
    files.sort_by(|a, b| natural(a, b));
    hidden.sort_by(|a, b| natural(a, b));
    Ok((files, hidden))
}

/// File names compared with their runs of digits as numbers (`frame_9`
/// before `frame_10`, `f007` equal to `f7` then by its text).
fn natural(a: &Path, b: &Path) -> Ordering {
    let (x, y) = (a.to_string_lossy(), b.to_string_lossy());
    let (mut i, mut j) = (x.char_indices().peekable(), y.char_indices().peekable());
    loop {
        match (i.peek().copied(), j.peek().copied()) {
            (None, None) => return x.cmp(&y),
            (None, Some(_)) => return Ordering::Less,
            (Some(_), None) => return Ordering::Greater,
            (Some((_, c)), Some((_, d))) if c.is_ascii_digit() && d.is_ascii_digit() => {
                let n = digits(&mut i);
                let m = digits(&mut j);
                let by_value = n
                    .trim_start_matches('0')
                    .len()
                    .cmp(&m.trim_start_matches('0').len());
                let order =
                    by_value.then_with(|| n.trim_start_matches('0').cmp(m.trim_start_matches('0')));
                if order != Ordering::Equal {
                    return order;
                }
            }
            (Some((_, c)), Some((_, d))) => {
                if c != d {
                    return c.cmp(&d);
                }
                i.next();
                j.next();
            }
        }
    }
}

/// The run of digits at the iterator's place, taken.
fn digits(it: &mut std::iter::Peekable<std::str::CharIndices<'_>>) -> String {
    let mut s = String::new();
    while let Some((_, c)) = it.peek().copied().filter(|(_, c)| c.is_ascii_digit()) {
        s.push(c);
        it.next();
    }
    s
}

/// Whether an image file's bytes end as a whole PNG (its IEND chunk) or
/// JPEG (its end-of-image marker) does; libjpeg decodes a cut JPEG with
/// only a warning, as grey where the data stops. (A cut TIFF or BMP is
/// refused by its decoder.)
fn complete(bytes: &[u8]) -> bool {
    let tail = &bytes[bytes.len().saturating_sub(64)..];
    if bytes.starts_with(b"\x89PNG") {
        tail.windows(4).any(|w| w == b"IEND")
    } else if bytes.starts_with(&[0xFF, 0xD8]) {
        tail.windows(2).any(|w| w == [0xFF, 0xD9])
    } else {
        true
    }
}

/// Each frame's time from the folder's timestamps file (`frame,t_s`, a
/// row per frame in order, the times finite and increasing), from the
/// first frame's (as a video's), or none when it has none: then
/// frame / fps.
pub(super) fn timestamps(dir: &Path, frames: usize) -> Result<Option<Vec<f64>>> {
    let path = crate::places::FrameFolder::new(dir).timestamps();
    if !crate::io::present(&path) {
        return Ok(None);
    }
    let table = crate::io::read_csv(&path).map_err(|e| e.into_kind(Error::video))?;
    let bad = |msg: String| Error::video(&path, msg);
    let frame =
        crate::io::f64_column(&table, "frame", &path).map_err(|e| e.into_kind(Error::video))?;
    let t = crate::io::f64_column(&table, "t_s", &path).map_err(|e| e.into_kind(Error::video))?;
    if t.len() != frames {
        return Err(bad(format!(
            "{} rows, but the folder has {frames} frames: a row per frame",
            t.len()
        )));
    }
    if let Some(i) = frame.iter().enumerate().position(|(i, f)| *f != i as f64) {
        return Err(bad(format!(
            "row {}: frame {} where frame {i} is expected (the frames in order, from 0)",
            i + 1,
            frame[i]
        )));
    }
    if let Some(i) = (1..t.len()).find(|&i| !(t[i].is_finite() && t[i] > t[i - 1])) {
        return Err(bad(format!(
            "row {}: t_s {} does not come after {}: the times must increase",
            i + 1,
            t[i],
            t[i - 1]
        )));
    }
    if !t.first().is_some_and(|t0| t0.is_finite()) {
        return Err(bad("row 1: t_s is not a number".into()));
    }
    let t0 = t[0];
    Ok(Some(t.into_iter().map(|x| x - t0).collect()))
}

/// How a sequence's samples become 8 bits: the bits it uses (8 for an
/// 8-bit image; for a deeper one the bits its largest sample needs,
/// rounded up to 10, 12, 14 or 16).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) struct Depth {
    bits: u32,
}

impl Depth {
    fn of_image(img: &DynamicImage) -> Depth {
        if !deep(img) {
            return Depth { bits: 8 };
        }
        let max = luma16(img).iter().copied().max().unwrap_or(0);
        let used = 32 - u32::from(max).leading_zeros();
        let bits = [10, 12, 14, 16]
            .into_iter()
            .find(|b| used <= *b)
            .unwrap_or(16);
        Depth { bits }
    }

    /// A deep sample in 8 bits, rounded.
    #[cfg(test)]
    fn scale(self, v: u16) -> u8 {
        super::eight_bits(self.bits)[usize::from(v)]
    }
}

/// Whether an image has more than 8 bits a sample.
fn deep(img: &DynamicImage) -> bool {
    !matches!(
        img,
        DynamicImage::ImageLuma8(_)
            | DynamicImage::ImageLumaA8(_)
            | DynamicImage::ImageRgb8(_)
            | DynamicImage::ImageRgba8(_)
    )
}

/// A deep image's luma at 16 bits (BT.601's weights for colour).
fn luma16(img: &DynamicImage) -> std::borrow::Cow<'_, [u16]> {
    match img {
        DynamicImage::ImageLuma16(g) => std::borrow::Cow::Borrowed(g.as_raw()),
        DynamicImage::ImageLumaA16(_) => img.to_luma16().into_raw().into(),
        _ => img
            .to_rgb16()
            .pixels()
            .map(|p| {
                let [r, g, b] = p.0.map(u64::from);
                ((r * 4899 + g * 9617 + b * 1868 + (1 << 13)) >> 14) as u16
            })
            .collect::<Vec<u16>>()
            .into(),
    }
}

/// An image file decoded, or which file is unreadable or cut.
fn decode(path: &Path) -> Result<DynamicImage> {
    let bytes = crate::io::read_input(path)?;
    if !complete(&bytes) {
        return Err(Error::video(
            path,
            "the image is truncated (its file ends before the image does)",
        ));
    }
    image::load_from_memory(&bytes).map_err(|e| {
        Error::video(
            path,
            format!("not a readable image (missing, truncated or not PNG, JPEG, TIFF or BMP): {e}"),
        )
    })
}

/// Reads a frame as 8-bit grey, a deep one scaled by its own depth.
pub fn read_gray(path: &Path) -> Result<Mat> {
    let img = decode(path)?;
    let depth = Depth::of_image(&img);
    to_mat(path, &img, depth)
}

/// The first frame of a sequence, decoded once: the sequence's depth and
/// the frames' size (width, height).
pub(super) fn probe(path: &Path) -> Result<(Depth, (u32, u32))> {
    let img = decode(path)?;
    Ok((Depth::of_image(&img), (img.width(), img.height())))
}

/// Reads a frame of a sequence as 8-bit grey, scaled by the sequence's
/// depth.
pub(super) fn read_gray_at(path: &Path, depth: Depth) -> Result<Mat> {
    to_mat(path, &decode(path)?, depth)
}

fn to_mat(path: &Path, img: &DynamicImage, depth: Depth) -> Result<Mat> {
    let name = path.to_string_lossy();
    let (w, h) = (img.width() as i32, img.height() as i32);
    let grey: Vec<u8> = if deep(img) {
        let table = super::eight_bits(depth.bits);
        luma16(img).iter().map(|v| table[usize::from(*v)]).collect()
    } else if img.color().has_color() {
        // OpenCV's (and BT.601's) luma weights, in its fixed point.
        img.to_rgb8()
            .pixels()
            .map(|p| {
                let [r, g, b] = p.0.map(u32::from);
                ((r * 4899 + g * 9617 + b * 1868 + (1 << 13)) >> 14) as u8
            })
            .collect()
    } else {
        img.to_luma8().into_raw()
    };
    let mut m = Mat::new_rows_cols_with_default(h, w, CV_8UC1, 0.into())
        .map_err(Error::cv(format!("a frame buffer for {name}")))?;
    m.data_bytes_mut()
        .map_err(Error::cv(format!("a frame buffer for {name}")))?
        .copy_from_slice(&grey);
    Ok(m)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_are_ordered_by_their_numbers() {
        let mut names: Vec<PathBuf> = ["f_10.tif", "f_9.tif", "f_100.tif", "f_1.tif", "f_09.tif"]
            .iter()
            .map(PathBuf::from)
            .collect();
        names.sort_by(|a, b| natural(a, b));
        let order: Vec<String> = names.iter().map(|p| p.display().to_string()).collect();
        assert_eq!(
            order,
            ["f_1.tif", "f_09.tif", "f_9.tif", "f_10.tif", "f_100.tif"]
        );
    }

    #[test]
    fn a_deep_sequence_is_scaled_by_the_bits_it_uses() {
        let twelve = DynamicImage::ImageLuma16(
            image::ImageBuffer::from_raw(2, 1, vec![0u16, 4095]).unwrap(),
        );
        let d = Depth::of_image(&twelve);
        assert_eq!(d, Depth { bits: 12 });
        assert_eq!((d.scale(0), d.scale(4095), d.scale(2048)), (0, 255, 128));
        let sixteen =
            DynamicImage::ImageLuma16(image::ImageBuffer::from_raw(1, 1, vec![65535u16]).unwrap());
        assert_eq!(Depth::of_image(&sixteen).scale(65535), 255);
    }
}
