//! `tracker calibrate`: the camera's intrinsics from every board in every
//! frame, and the motion plane's metric frame from the reference board.
//!
//! Frames come from a folder of stills or a video; each board found in each
//! frame is one view. The lens model is chosen from what the views can
//! support (fixed-rig stills alone pin down far less than a hand-held set),
//! poorly determined parameters are reported in words, and the result is
//! written as OpenCV FileStorage YAML with a JSON twin.

mod check;
mod corner;
mod covariance;
mod coverage;
mod detect;
mod file;
mod fit;
mod summary;
mod views;

pub use check::{check_camera, CameraCheck, MIN_TOLERANCE_MM, TOLERANCE_SDS};
pub use coverage::{covered_cells, COVERAGE_GRID, COVERAGE_WARNING};
pub use detect::{find_boards, BoardView, Refine};
pub use file::{CameraFile, FixedLens, PlaneFix, Uncertainty, ViewRms};
pub use fit::{calibrate, residuals, LensModel, Options};
pub use summary::summary;

use crate::error::{Error, Result};
use crate::rig::Rig;
use crate::source::{End, Source};
use opencv::core::{Mat, Size};
use opencv::prelude::*;
use std::path::Path;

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
    /// Frames left out, and why (a size other than the first frame's).
    pub left_out: Vec<String>,
}

/// A square grid's corner order is ambiguous by 90 degrees. That does not
/// matter to the lens fit (each view has its own pose), but the reference
/// board fixes the motion plane's axes: a square reference grid is refused.
fn refuse_square_reference(rig: &Rig) -> Result<()> {
    if let Some(b) = rig.boards.iter().find(|b| {
        b.inner_corners[0] == b.inner_corners[1] && b.role == crate::rig::BoardRole::Reference
    }) {
        return Err(Error::invalid(
            format!("the reference board '{}'", b.name),
            format!(
                "it has a square grid ({} x {} inner corners): its corner order, and so the \
                 motion plane's axes, is ambiguous by 90 degrees; use a reference board with different \
                 numbers of columns and rows (square grids are fine for calibration boards)",
                b.inner_corners[0], b.inner_corners[1]
            ),
        ));
    }
    Ok(())
}

/// No board of the rig in any of the `n` frames of `input`: the error names
/// the boards' grids.
fn no_board(input: &Path, rig: &Rig, n: usize) -> Error {
    let grids: Vec<String> = rig
        .boards
        .iter()
        .map(|b| format!("{} ({}x{})", b.name, b.inner_corners[0], b.inner_corners[1]))
        .collect();
    Error::video(
        input,
        format!(
            "no board of the rig file ({}) was found in any of its {n} frames",
            grids.join(", ")
        ),
    )
}

/// A note for each hidden file named like a frame in a folder of stills
/// (`._left01.png`, which macOS writes beside files on other disks),
/// skipped.
fn hidden_notes(input: &Path) -> Vec<String> {
    crate::source::hidden_images(input)
        .iter()
        .map(|h| {
            format!(
                "{}: a hidden file (a macOS `._` twin?); skipped",
                crate::io::stored_path(h)
            )
        })
        .collect()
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
    refuse_square_reference(rig)?;
    let mut size: Option<(Size, String)> = None;
    let mut frames = Vec::new();
    let mut left_out = Vec::new();
    let mut add = |source: String, img: Mat| -> Result<()> {
        let s = img.size().map_err(Error::cv("frame size"))?;
        match &size {
            None => size = Some((s, source.clone())),
            Some((first, name)) if *first != s => {
                // Portrait among landscape, or another camera's: one
                // camera, one size.
                left_out.push(format!(
                    "{source}: {}x{}, not {}x{} as {name}; left out",
                    s.width, s.height, first.width, first.height
                ));
                return Ok(());
            }
            _ => {}
        }
        let views = find_boards(&img, rig, refine)?;
        frames.push(FrameBoards { source, views });
        Ok(())
    };
    if !input.exists() {
        return Err(Error::video(input, "no such folder or video"));
    }
    let src = Source::open(input, 1.0)?;
    let hidden = hidden_notes(input);
    let total = src.info.frames as u64;
    let video = src.is_video();
    let name = crate::io::stored_path(input);
    let (frames_rx, decoder) = src.start();
    let mut seen = 0u64;
    for f in frames_rx {
        seen += 1;
        progress(seen, total.max(seen));
        if video && !(f.index as u64).is_multiple_of(every.max(1) as u64) {
            continue;
        }
        let label = match &f.file {
            Some(p) => crate::io::stored_path(p),
            None => format!("{name}#{}", f.index),
        };
        add(label, f.into_image()?)?;
    }
    match decoder.join() {
        Ok(Ok(End::Complete)) => {}
        Ok(Ok(End::Truncated(why))) => return Err(Error::video(input, why)),
        Ok(Err(e)) => return Err(e),
        Err(_) => return Err(Error::video(input, "the decoding thread failed")),
    }
    if seen == 0 {
        return Err(Error::video(input, "the video has no decodable frame"));
    }
    let (s, _) = size.expect("at least one frame");
    if frames.iter().all(|f| f.views.is_empty()) {
        return Err(no_board(input, rig, frames.len()));
    }
    left_out.extend(hidden);
    Ok(Detections {
        width: s.width as u32,
        height: s.height as u32,
        frames,
        left_out,
    })
}
