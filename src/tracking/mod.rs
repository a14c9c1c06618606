//! `tracker analyse`, the measurement: finds the six plate markers by shape
//! in the first usable frame, tracks them frame to frame in small windows
//! (constant-velocity prediction, whole-frame search to re-acquire), maps
//! them into the motion plane through the calibration and turns them into
//! the top plate's pose per frame. A frame with a marker missing or a poor
//! fit is flagged, never filled in.

mod base;
mod geometry;
mod inspect;
mod live;
mod plates;
mod points;
mod poses;
mod table;
mod tracker;

pub use geometry::project_p;
pub use inspect::{table as inspection_table, Inspection, Label, MarkerFinding, MARKERS};
pub use live::{Live, LiveGeometry, LivePose};
pub use points::{MarkerRow, MARKER_NAMES};

use crate::source::{self, Source};

use crate::calibration::CameraFile;
use crate::error::{Error, Result};
use crate::io::{Loaded, Opened, Origin};
use crate::rig::Rig;
use geometry::{geometry, gray};
use opencv::prelude::*;
use serde::{Deserialize, Serialize};
use tracker::Tracker;

/// Tracking options.
#[derive(Debug, Clone, Serialize)]
pub struct Options {
    /// A frame whose top-plate fit residual exceeds this (mm) is flagged.
    pub max_residual_mm: f64,
    /// Frames searched for the markers before giving up.
    pub search_frames: usize,
    /// Frame rate assumed for a folder of stills.
    pub stills_fps: f64,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            max_residual_mm: 0.3,
            search_frames: 30,
            stills_fps: 30.0,
        }
    }
}

/// One frame's result.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Row {
    pub frame: usize,
    pub t_s: f64,
    pub alpha_deg: f64,
    pub x_mm: f64,
    pub y_mm: f64,
    /// One standard deviation of the pose from this frame's own pixel
    /// noise (docs/guide/analyse.md, "Uncertainty"); NaN where the pose is.
    pub alpha_sd_deg: f64,
    pub x_sd_mm: f64,
    pub y_sd_mm: f64,
    pub residual_mm: f64,
    pub markers_found: u32,
    pub ok: bool,
}

impl Row {
    /// A frame's row before anything is measured: flagged, every number NaN.
    fn unmeasured(frame: usize, t_s: f64) -> Row {
        Row {
            frame,
            t_s,
            alpha_deg: f64::NAN,
            x_mm: f64::NAN,
            y_mm: f64::NAN,
            alpha_sd_deg: f64::NAN,
            x_sd_mm: f64::NAN,
            y_sd_mm: f64::NAN,
            residual_mm: f64::NAN,
            markers_found: 0,
            ok: false,
        }
    }
}

/// A whole run's track.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Track {
    pub video: String,
    pub frames: usize,
    #[serde(deserialize_with = "crate::io::nan_if_null")]
    pub fps: f64,
    pub frames_flagged: usize,
    /// Marker sizes expected from the calibration (pixels).
    #[serde(deserialize_with = "crate::io::nan_if_null")]
    pub expected_dot_diameter_px: f64,
    #[serde(deserialize_with = "crate::io::nan_if_null")]
    pub expected_line_length_px: f64,
    /// Marker sizes seen (median over frames, pixels).
    #[serde(deserialize_with = "crate::io::nan_if_null")]
    pub seen_dot_diameter_px: f64,
    #[serde(deserialize_with = "crate::io::nan_if_null")]
    pub seen_line_length_px: f64,
    pub calibration: String,
    #[serde(deserialize_with = "crate::io::nan_if_null")]
    pub base_angle_deg: f64,
    /// The base plate frame P's origin in the reference board's frame (mm).
    pub base_origin_mm: [f64; 2],
    #[serde(deserialize_with = "crate::io::nan_if_null")]
    pub base_residual_mm: f64,
    /// How the base plate was told from the top plate.
    pub identified_by: String,
    #[serde(deserialize_with = "crate::io::nan_if_null")]
    pub processing_s: f64,
    #[serde(deserialize_with = "crate::io::nan_if_null")]
    pub frames_per_second: f64,
    /// Set when the video ended early (truncated): where and why.
    pub stopped: Option<String>,
    /// The tool, command, inputs (video, rig) and calibration.
    pub provenance: crate::io::Provenance,
    /// Systematic angle errors shared by every frame, not in
    /// `alpha_sd_deg` (deg, one sd): the base pose's fixed-pattern part,
    /// and the calibration's own stated angle uncertainty.
    #[serde(deserialize_with = "crate::io::nan_if_null")]
    pub base_alpha_sd_deg: f64,
    #[serde(deserialize_with = "crate::io::nan_if_null")]
    pub calibration_alpha_sd_deg: f64,
    /// The run's first frame against the calibration (the reference
    /// board where the camera file puts it); None for a track written
    /// before the check or by `live`.
    #[serde(default)]
    pub camera_check: Option<crate::calibration::CameraCheck>,
    /// Every frame, from `angles.*` (not in track.json).
    #[serde(skip)]
    pub rows: Vec<Row>,
    /// Eight rows per frame (`MARKER_NAMES`).
    #[serde(skip)]
    pub markers: Vec<MarkerRow>,
}

/// The camera and the rig a video is measured with, each as it was loaded
/// (its origin named in messages and provenance).
#[derive(Debug, Clone, Copy)]
pub struct Setup<'a> {
    pub cam: &'a Loaded<CameraFile>,
    pub rig: &'a Loaded<Rig>,
}

/// Analyses one video or folder of frames.
pub fn analyse(
    video: &Opened,
    setup: &Setup,
    opts: &Options,
    progress: &dyn Fn(usize, usize),
) -> Result<Track> {
    let cam = setup.cam;
    let markers = setup.rig.markers()?;
    let src = Source::open(video.path(), opts.stills_fps)?;
    let info = src.info.clone();
    let (map, expected) = geometry(cam, video.origin(), (info.width, info.height), markers)?;
    let start = std::time::Instant::now();
    let (rx, handle) = src.start();
    let mut tracker = Tracker::new(&map, markers, expected);
    let mut camera_check = None;
    for frame in rx.iter() {
        if tracker.tracks.is_none() && frame.index >= opts.search_frames {
            break;
        }
        if camera_check.is_none() {
            camera_check = Some(crate::calibration::check_camera(
                frame.image(),
                cam,
                setup.rig,
            )?);
        }
        let img = gray(frame.image())?;
        tracker.frame(&img, Row::unmeasured(frame.index, frame.t_s));
        progress(frame.index + 1, info.frames);
    }
    drop(rx);
    let end = handle
        .join()
        .map_err(|_| Error::video(video.path(), "the decoding thread failed"))??;
    if tracker.tracks.is_none() {
        return Err(not_found(video, cam, &tracker, camera_check.as_ref(), &end));
    }
    let p = poses::poses(tracker, video.path(), opts.max_residual_mm)?;
    let elapsed = start.elapsed().as_secs_f64();
    Ok(Track {
        video: video.origin().stored(),
        frames: p.rows.len(),
        fps: info.fps,
        frames_flagged: p.rows.iter().filter(|r| !r.ok).count(),
        expected_dot_diameter_px: 2.0 * expected.dot_radius,
        expected_line_length_px: expected.line_length,
        seen_dot_diameter_px: p.seen_dot_px,
        seen_line_length_px: p.seen_line_px,
        calibration: cam.origin().stored(),
        base_angle_deg: p.base.angle().to_degrees(),
        base_origin_mm: [p.base.t.x, p.base.t.y],
        base_residual_mm: p.base_residual,
        identified_by: p.identified_by.into(),
        processing_s: elapsed,
        frames_per_second: p.rows.len() as f64 / elapsed.max(1e-9),
        stopped: match end {
            source::End::Complete => None,
            source::End::Truncated(why) => Some(why),
        },
        provenance: crate::io::Provenance::new(
            vec![video.input(), setup.rig.input()],
            Some(cam.reference()),
        ),
        base_alpha_sd_deg: p.base_alpha_sd_deg,
        calibration_alpha_sd_deg: cam
            .uncertainty
            .as_ref()
            .map(|u| u.angle_deg)
            .unwrap_or(f64::NAN),
        camera_check,
        rows: p.rows,
        markers: p.markers,
    })
}

/// Why no marker was found in a video's first frames: no frame decoded
/// (why), a camera file whose map puts the reference board elsewhere (the
/// file at fault, not the video), or markers not where the calibration
/// says they are.
fn not_found(
    video: &Opened,
    cam: &Loaded<CameraFile>,
    tracker: &Tracker,
    check: Option<&crate::calibration::CameraCheck>,
    end: &source::End,
) -> Error {
    if let (0, source::End::Truncated(why)) = (tracker.pending.len(), end) {
        return Error::video(video.path(), format!("no frame could be decoded: {why}"));
    }
    if let Some(why) = check.and_then(|c| c.moved()) {
        return Error::camera(
            cam.path(),
            format!(
                "does not describe the camera of {}: the plate markers were not found, and {why}",
                video.origin()
            ),
        );
    }
    let e = tracker.expected;
    Error::video(
        video.path(),
        format!(
            "the plate markers were not found in the first {} frames (expected dots of {:.1} px and lines of {:.1} px from the calibration)",
            tracker.pending.len(),
            2.0 * e.dot_radius,
            e.line_length
        ),
    )
}

/// Inspects one frame of `video` (`tracker inspect`): every dark blob the
/// whole-frame search considered and what became of it, and every marker
/// found or why not (see `inspect`'s module doc).
pub fn inspect_frame(
    frame: &opencv::core::Mat,
    video: &Origin,
    setup: &Setup,
) -> Result<Inspection> {
    let markers = setup.rig.markers()?;
    let size = (frame.cols() as u32, frame.rows() as u32);
    let (map, expected) = geometry(setup.cam, video, size, markers)?;
    Ok(inspect::inspect(&gray(frame)?, &map, markers, expected))
}
