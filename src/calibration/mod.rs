//! `tracker calibrate`: the camera's intrinsics from every board in every
//! frame, and the motion plane's metric frame from the reference board.
//!
//! Frames come from a folder of stills or a video; each board found in each
//! frame is one view. The lens model is chosen from what the views can
//! support (fixed-rig stills alone pin down far less than a hand-held set),
//! poorly determined parameters are reported in words, and the result is
//! written as OpenCV FileStorage YAML with a JSON twin.

mod corner;
mod detect;
mod file;
mod fit;

pub use detect::{find_boards, BoardView, Refine};
pub use file::{CameraFile, PlaneFix, Uncertainty, ViewRms};
pub use fit::{calibrate, residuals, summary, LensModel, Options};

use crate::error::{Error, Result};
use crate::rig::Rig;
use opencv::core::{Mat, Size};
use opencv::prelude::*;
use opencv::{imgcodecs, imgproc, videoio};
use std::path::{Path, PathBuf};

/// The boards found in one frame.
#[derive(Debug, Clone)]
pub struct FrameBoards {
    pub source: String,
    pub views: Vec<BoardView>,
}

/// Every board found in every frame of a calibration set.
#[derive(Debug, Clone)]
pub struct Detections {
    pub width: u32,
    pub height: u32,
    pub frames: Vec<FrameBoards>,
}

/// The image files of a folder (PNG and JPEG), sorted by name.
pub fn image_files(dir: &Path) -> Result<Vec<PathBuf>> {
    let entries = std::fs::read_dir(dir).map_err(|e| Error::io(dir, e))?;
    let mut files: Vec<PathBuf> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.extension()
                .and_then(|e| e.to_str())
                .map(|e| matches!(e.to_ascii_lowercase().as_str(), "png" | "jpg" | "jpeg"))
                .unwrap_or(false)
        })
        .collect();
    files.sort();
    if files.is_empty() {
        return Err(Error::bad_file(dir, "no PNG or JPEG frames in this folder"));
    }
    Ok(files)
}

/// Reads a frame as 8-bit grey, or says which file is unreadable.
pub fn read_gray(path: &Path) -> Result<Mat> {
    let name = path.to_string_lossy();
    let img = imgcodecs::imread(&*name, imgcodecs::IMREAD_GRAYSCALE)
        .map_err(Error::cv(format!("reading {name}")))?;
    if img.empty() {
        return Err(Error::bad_file(
            path,
            "not a readable image (missing, truncated or not PNG/JPEG)",
        ));
    }
    Ok(img)
}

/// Finds the boards of `rig` in every frame of `input`: a folder of stills,
/// or a video of which every `every`-th frame is used. `progress` is told
/// each frame done.
pub fn detect(
    input: &Path,
    rig: &Rig,
    every: usize,
    refine: &Refine,
    progress: &dyn Fn(u64, u64),
) -> Result<Detections> {
    if let Some(b) = rig
        .boards
        .iter()
        .find(|b| b.inner_corners[0] == b.inner_corners[1])
    {
        return Err(Error::BadValue(format!(
            "board '{}' has a square grid ({} x {} inner corners): its corner order is ambiguous by 90 degrees; \
             use a board with different numbers of columns and rows",
            b.name, b.inner_corners[0], b.inner_corners[1]
        )));
    }
    let mut size: Option<(Size, String)> = None;
    let mut frames = Vec::new();
    let mut add = |source: String, img: Mat| -> Result<()> {
        let s = img.size().map_err(Error::cv("frame size"))?;
        match &size {
            None => size = Some((s, source.clone())),
            Some((first, name)) if *first != s => {
                return Err(Error::bad_file(
                    &source,
                    format!(
                        "frame is {}x{} but {name} is {}x{}: all frames must have one size",
                        s.width, s.height, first.width, first.height
                    ),
                ))
            }
            _ => {}
        }
        let views = find_boards(&img, rig, refine)?;
        frames.push(FrameBoards { source, views });
        Ok(())
    };
    if input.is_dir() {
        let files = image_files(input)?;
        let n = files.len() as u64;
        for (i, f) in files.iter().enumerate() {
            add(f.to_string_lossy().into_owned(), read_gray(f)?)?;
            progress(i as u64 + 1, n);
        }
    } else if input.is_file() {
        let name = input.to_string_lossy();
        let mut cap = videoio::VideoCapture::from_file(&*name, videoio::CAP_ANY)
            .map_err(Error::cv(format!("opening {name}")))?;
        if !cap.is_opened().unwrap_or(false) {
            return Err(Error::bad_file(
                input,
                "not a readable video or folder of frames",
            ));
        }
        let total = cap
            .get(videoio::CAP_PROP_FRAME_COUNT)
            .unwrap_or(0.0)
            .max(0.0) as u64;
        let mut frame = Mat::default();
        let mut gray = Mat::default();
        let mut i = 0u64;
        while cap.read(&mut frame).unwrap_or(false) && !frame.empty() {
            if i.is_multiple_of(every.max(1) as u64) {
                imgproc::cvt_color_def(&frame, &mut gray, imgproc::COLOR_BGR2GRAY)
                    .map_err(Error::cv("converting to grey"))?;
                add(format!("{name}#{i}"), gray.clone())?;
            }
            i += 1;
            progress(i, total.max(i));
        }
        if i == 0 {
            return Err(Error::bad_file(input, "the video has no decodable frame"));
        }
    } else {
        return Err(Error::bad_file(input, "no such folder or video"));
    }
    let (s, _) = size.expect("at least one frame");
    if frames.iter().all(|f| f.views.is_empty()) {
        let grids: Vec<String> = rig
            .boards
            .iter()
            .map(|b| format!("{} ({}x{})", b.name, b.inner_corners[0], b.inner_corners[1]))
            .collect();
        return Err(Error::bad_file(
            input,
            format!(
                "no board of the rig file ({}) was found in any of its {} frames",
                grids.join(", "),
                frames.len()
            ),
        ));
    }
    Ok(Detections {
        width: s.width as u32,
        height: s.height as u32,
        frames,
    })
}
